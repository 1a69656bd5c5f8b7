"""The units of work of a run, each a small picklable dataclass with ``run()``.

A job finds its artifact by key before doing anything, so running a finished job again costs a
file lookup; every job that does real work logs it to ``work.jsonl`` (a resume test counts these).
Jobs run in whatever process the executor gives them (a local worker or a Ray task) and take one
torch thread: several jobs side by side use the cores better than one job with several threads.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vantage import protocols
from vantage.errors import VantageError
from vantage.fileio import file_digest, read_sealed_json, seal, verified, write_sealed_json
from vantage.pipeline.artifacts import Camera, RunDir, camera_spec, content_key, sorted_views, timed_work
from vantage.pipeline.config import RunConfig
from vantage.policies.base import key_values
from vantage.sim.meshes import ROBOSUITE_PROFILE
from vantage.sim.scenery import FIXED_SCENERY, Scenery
from vantage.spool import spooled
from vantage.viewpoints import DEFAULT_VIEW, Viewpoint


def execute(job: Any) -> Any:
    """The one function executors run: ``job.run()`` (module level, so it pickles by reference)."""
    return job.run()


def demos_key(cfg: RunConfig) -> str:
    """Key of the demonstrations: the expert settings, or the imported file's SHA-256."""
    if cfg.demos.source:
        return content_key("import", file_digest(cfg.demos.source), *protocols.key_parts("demos"))
    noise = [{"action_noise": cfg.demos.action_noise}] if cfg.demos.action_noise > 0 else []  # old keys stay
    return content_key("expert", cfg.task, cfg.demos.episodes, cfg.demos.seed, *protocols.key_parts("demos"), *noise)


def given_weights_digest(checkpoint: str | Path) -> str:
    """The weights digest a given checkpoint's ``policy.json`` records (read once per file version)."""
    path = Path(checkpoint).resolve()
    meta = path / "policy.json"
    return _recorded_digest(str(path), meta.stat().st_mtime_ns if meta.is_file() else 0)


@functools.lru_cache(maxsize=64)
def _recorded_digest(path: str, _version: int) -> str:
    from vantage.training import read_checkpoint

    digest = read_checkpoint(path).meta.get("weights_sha256")
    if not digest:
        raise VantageError(f"policy.checkpoint {path}: its policy.json records no weights_sha256: train π0 again "
                           "with `vantage train`, or convert it with `vantage checkpoint convert`")  # fmt: skip
    return str(digest)


def base_key(cfg: RunConfig) -> str:
    """Key of π0: the demos, image size, render profile, family, preset, overrides, length and seed.

    A given checkpoint is keyed by its weights (the digest its ``policy.json`` records and the run checks)
    *and* the run's data (demos, image size, render profile): every fine-tune and evaluation key derives
    from this one, and both depend on how D0, Dθ and the evaluation frames are drawn even when π0 itself
    was trained elsewhere. Its weights, not its folder: a clone of the repository elsewhere, or a moved
    checkpoint, finds the same run folder's work.
    """
    p = cfg.policy
    profile = [cfg.render_profile] if cfg.render_profile != ROBOSUITE_PROFILE else []  # keys from before profiles stay
    looks = cfg.training_scenery_key_parts()  # D0 and every Dθ drawn in randomized scenery: other data, other keys
    if p.checkpoint:
        return content_key("checkpoint", given_weights_digest(p.checkpoint), demos_key(cfg), cfg.image_size, *profile,
                           *protocols.key_parts("render"), *protocols.key_parts("checkpoint"), *looks)  # fmt: skip
    return content_key(demos_key(cfg), cfg.image_size, *profile, p.family, p.preset, p.overrides, p.epochs, p.steps,
                       cfg.base_seed(), *protocols.key_parts("render"), *protocols.key_parts("policy"),
                       *looks)  # fmt: skip


def finetune_key(cfg: RunConfig, views: list[Viewpoint]) -> str:
    """Key of the fine-tune of π0 on D0 ∪ D(``views``): π0's key, the views, the fine-tune settings, the seed."""
    views = sorted_views(views)
    settings = key_values(cfg.finetune_settings())
    subset = [] if cfg.demos.per_view is None else [{"demos_per_view": cfg.demos.per_view}]  # old keys stay
    return content_key(base_key(cfg), [v.as_list() for v in views], settings, cfg.seed, *subset)


def finetune_dir(run: RunDir, cfg: RunConfig, views: list[Viewpoint]) -> Path:
    """Where the fine-tune from π0 on D0 ∪ D(views) lives in ``run``."""
    return run.policy("ft", finetune_key(cfg, views))


def evaluation_key(cfg: RunConfig, policy_key: str, camera: Camera, rollouts: int, seed: int) -> str:
    """The key of ``rollouts`` evaluation rollouts of a policy from one camera, scenes seeded by ``seed``."""
    return content_key(policy_key, camera_spec(camera), rollouts, seed, cfg.evaluation.horizon, cfg.image_size,
                       *protocols.evaluation_key_parts(cfg.evaluation.scenes),
                       *cfg.evaluation.scenery_key_parts())  # fmt: skip


@dataclass(frozen=True)
class DemosJob:
    """Record (or import) the demonstrations and render D0 at the default view; returns D0's path."""

    cfg: RunConfig
    run_dir: str
    workers: int = 1

    def run(self) -> str:
        """Record or import the demos (unless found whole) and render D0; D0's path."""
        from vantage.data.collect import collect_demos
        from vantage.data.legacy import import_dataset

        run, cfg = RunDir(self.run_dir), self.cfg
        key = demos_key(cfg)
        demos = run.demos(key)
        if not verified(demos, unsealed_ok=_readable_dataset):
            with timed_work(run, "demos", key):
                demos.parent.mkdir(parents=True, exist_ok=True)
                if cfg.demos.source:
                    import_dataset(cfg.demos.source, demos)
                    _check_task(demos, cfg.task, cfg.demos.source)
                else:
                    _, attempted, kept = collect_demos(cfg.task, cfg.demos.episodes, cfg.demos.seed, demos,
                                                       workers=self.workers, progress=False,
                                                       action_noise=cfg.demos.action_noise)  # fmt: skip
                    if kept == 0:
                        demos.unlink()
                        raise VantageError(f"the {cfg.task} expert kept 0 of {attempted} demos: check the task")
                seal(demos)
        return str(render_view(run, key, demos, DEFAULT_VIEW, cfg.image_size, cfg.render_profile, self.workers,
                               scenery=cfg.training_scenery()))  # fmt: skip


def _readable_dataset(path: Path) -> bool:
    from vantage.data.hdf5 import demo_names, open_dataset

    try:
        with open_dataset(path) as f:
            return bool(demo_names(f))
    except (OSError, KeyError, VantageError):
        return False


def _check_task(path: Path, task: str, source: str) -> None:
    from vantage.data.hdf5 import env_args, open_dataset

    with open_dataset(path) as f:
        found = env_args(f)["env_name"]
    if found != task:
        path.unlink()
        raise VantageError(f"demos.source {source} holds {found} demos, not {task}: set task: {found}")


def scenery_tag(scenery: Scenery) -> str:
    """What a rendered file's name adds for its scenery: nothing for the fixed arena (old names stay)."""
    return f"{scenery.kind}{scenery.seed}" if scenery.randomized else ""


def rendered_path(run: RunDir, cfg: RunConfig, view: Viewpoint, first: int | None = None) -> Path:
    """Where the run's demos rendered from ``view`` (the ``first`` N, if given) in its training scenery live."""
    return run.render(demos_key(cfg), view, first, scenery_tag(cfg.training_scenery()))


def render_view(
    run: RunDir,
    key: str,
    demos: Path,
    view: Viewpoint,
    size: int,
    profile: str,
    workers: int = 1,
    first: int | None = None,
    scenery: Scenery = FIXED_SCENERY,
) -> Path:
    """Dθ: the demos (the ``first`` N, if given) re-rendered from ``view`` with ``profile`` in ``scenery``
    (found by its render key when done already)."""
    from vantage.data.render import render_dataset

    out = run.render(key, view, first, scenery_tag(scenery))
    started = time.perf_counter()
    result = render_dataset(demos, view, out, size=size, profile=profile, workers=workers, progress=False,
                            demos=first, scenery=scenery)  # fmt: skip
    if not result.reused:
        run.log_work("render", f"{key}/{out.name}", time.perf_counter() - started)
    return result.path


@dataclass(frozen=True)
class RenderJob:
    """Dθ of one view for the run's demos (the config's ``demos.per_view`` of them), found by its render key
    when done already; returns its path. A fine-tune on several views renders them one after another
    inside its one job, so a round holding such a fine-tune renders its views as jobs of their own first."""

    cfg: RunConfig
    run_dir: str
    view: Viewpoint

    def run(self) -> str:
        """Render the view (unless found whole); the file's path."""
        cfg, run = self.cfg, RunDir(self.run_dir)
        key = demos_key(cfg)
        return str(render_view(run, key, run.demos(key), self.view, cfg.image_size, cfg.render_profile,
                               first=cfg.demos.per_view, scenery=cfg.training_scenery()))  # fmt: skip


@dataclass(frozen=True)
class BaseJob:
    """π0: trained on D0 (or a checkpoint given in the config, checked); returns its folder."""

    cfg: RunConfig
    run_dir: str
    d0: str

    def run(self) -> str:
        """Train π0 (unless found whole) or check the configured checkpoint; its folder."""
        from vantage.policies import get_family
        from vantage.training import checkpoint_intact, read_checkpoint, train
        from vantage.training.continuation import shorter_run, train_longer

        cfg, run = self.cfg, RunDir(self.run_dir)
        if cfg.policy.checkpoint:
            ckpt = read_checkpoint(cfg.policy.checkpoint)
            if ckpt.meta.get("base") is not None:
                raise VantageError(f"policy.checkpoint {cfg.policy.checkpoint} is a fine-tune: give π0 itself")
            if not checkpoint_intact(ckpt.path):
                raise VantageError(
                    f"policy.checkpoint {cfg.policy.checkpoint}: its weights do not match the digest in its "
                    "policy.json (truncated or edited): restore the folder, or train π0 again with `vantage train`"
                )
            return _warned_if_image_blind(str(ckpt.path))
        key = base_key(cfg)
        out = run.policy("pi0", key)
        if checkpoint_intact(out):
            return _warned_if_image_blind(str(out))
        p = cfg.policy
        overrides = p.training_overrides()
        config = get_family(p.family).config(p.preset, overrides)
        shorter = shorter_run(run.root / "policies", p.family, p.preset, config, [Path(self.d0)], cfg.base_seed())
        with timed_work(run, "train", key):
            if shorter is not None:  # the same run stopped earlier (a config asking for more epochs): go on from it
                train_longer(
                    shorter, [self.d0], out, epochs=config.epochs, steps=config.steps, device=p.device, progress=False
                )
            else:
                train(
                    p.family, p.preset, [self.d0], out, seed=cfg.base_seed(), device=p.device, overrides=overrides,
                    progress=False,
                )  # fmt: skip
        return _warned_if_image_blind(str(out))


def _warned_if_image_blind(pi0: str) -> str:
    """``pi0``, after a line on stderr if its recorded reliance says it ignores its image (a dead encoder):
    every fine-tune of the study would start from a policy that cannot see."""
    from vantage.training import read_checkpoint
    from vantage.training.reliance import warn_if_image_blind

    warn_if_image_blind(read_checkpoint(pi0))
    return pi0


@dataclass(frozen=True)
class CandidateJob:
    """One BO evaluation: render Dθ for each view, fine-tune π0 on D0 ∪ Dθ…, evaluate the objective.

    Returns ``{"policy", "successes", "trials", "per_view"}`` where successes/trials are summed over
    the objective's views × rollouts (the binomial observation the study stores). With ``objective``
    false it only makes the fine-tune (one whose counts were recorded before) and returns ``{"policy"}``.
    """

    cfg: RunConfig
    run_dir: str
    base: str
    d0: str
    views: tuple[Viewpoint, ...]
    objective: bool = True

    def run(self) -> dict[str, Any]:
        """Render each view, fine-tune (unless found whole) and evaluate the objective; the observation."""
        from vantage.training import checkpoint_intact
        from vantage.training.finetune import finetune

        cfg, run = self.cfg, RunDir(self.run_dir)
        parts = [Path(self.d0)] + [Path(RenderJob(cfg, self.run_dir, v).run()) for v in sorted_views(self.views)]
        ft_key = finetune_key(cfg, list(self.views))
        out = run.policy("ft", ft_key)  # = finetune_dir(run, cfg, views); the key also names the logged work
        if not checkpoint_intact(out):
            with timed_work(run, "finetune", ft_key, views=[v.as_list() for v in self.views]):
                # D0 ∪ Dθ: the trainer takes the union of the files' train masks (what `dataset merge` writes),
                # without a copy of D0 per candidate on disk
                finetune(
                    self.base, parts, out, seed=cfg.seed, overrides=cfg.finetune.overrides(),
                    device=cfg.policy.device, progress=False,
                )  # fmt: skip
        if not self.objective:
            return {"policy": str(out)}
        cameras = cfg.evaluation.objective_views()
        results = EvaluationJob(
            cfg, self.run_dir, str(out), tuple(cameras), cfg.evaluation.rollouts, cfg.evaluation.seed
        ).run()
        return {
            "policy": str(out),
            "successes": sum(r["successes"] for r in results),
            "trials": sum(r["trials"] for r in results),
            "per_view": results,
        }


@dataclass(frozen=True)
class EvaluationJob:
    """Success of one policy from each of ``cameras``, scenes seeded by ``seed``; one result file per camera.

    ``work_kind`` is the kind its work-log line gets: ``evaluate`` for the run's own jobs (a strategy's
    budget counts them), another (``measure``) for a later measurement that reuses the run's keyed files
    without being part of any strategy's cost."""

    cfg: RunConfig
    run_dir: str
    policy: str
    cameras: tuple[Camera, ...]
    rollouts: int
    seed: int
    work_kind: str = "evaluate"

    def run(self) -> list[dict[str, Any]]:
        """Each camera's record, evaluating only the cameras without a whole one."""
        from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, evaluate
        from vantage.training import read_checkpoint

        cfg, run = self.cfg, RunDir(self.run_dir)
        policy_key = read_checkpoint(self.policy).key
        paths = [run.evaluation(evaluation_key(cfg, policy_key, c, self.rollouts, self.seed)) for c in self.cameras]
        records = [read_sealed_json(p) for p in paths]
        todo = [i for i, r in enumerate(records) if r is None]
        if todo:
            missing = [self.cameras[i] for i in todo]
            work = content_key([paths[i].stem for i in todo])
            # logged once every camera's file is written: a job killed half-way is not counted as done;
            # its finished rollouts are kept for the same job started again, in one folder per job (named
            # by all its cameras) whose key is the cameras still to do and the lockstep count that groups
            # their rollouts
            spool_at = run.evaluation(content_key([p.stem for p in paths]))
            spool_key = content_key(work, cfg.evaluation.envs)
            with timed_work(run, self.work_kind, work, cameras=len(todo), policy=Path(self.policy).name), \
                    spooled(spool_at, spool_key) as spool:  # fmt: skip
                ev = evaluate(
                    CheckpointPolicy(self.policy, cfg.policy.device),
                    missing,
                    EvaluationProtocol(
                        cfg.task,
                        rollouts=self.rollouts,
                        seed=self.seed,
                        scenes=cfg.evaluation.scenes,
                        horizon=cfg.evaluation.horizon,
                        image_size=cfg.image_size,
                        scenery=cfg.evaluation.scenery_look(),
                    ),
                    workers=1,
                    envs=cfg.evaluation.envs,
                    progress=False,
                    spool=spool,
                )
                for j, i in enumerate(todo):
                    record = ev.cameras[j].as_dict()
                    record["rollouts"] = [r for r in ev.rollouts if r["camera"] == j]
                    record["spec"] = camera_spec(self.cameras[i])
                    write_sealed_json(paths[i], record)
                    records[i] = read_sealed_json(paths[i])
        return records
