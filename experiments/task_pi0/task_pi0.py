"""π0 for the paper's other tasks at CPU scale: can a family learn PickPlaceCan / NutAssemblySquare here?

The gate before those tasks' Table 1 rows: π0 at the default view over ``--rollouts`` seeded
rollouts (evaluation seed 0, never a demonstration's scene) must reach 70% on PickPlaceCan and 50%
on NutAssemblySquare. For one task and family:

1. ``--episodes`` scripted demonstrations (collection seed 0) in ``data/<task><episodes>/demos.hdf5``;
   with ``--action-noise σ``, recorded with DART's noise injection in ``data/<task><episodes>-dart<σ>/``;
2. rendered at the default view, 84 px, with the default render profile (``faces50``);
3. π0 trained with the family's ``cpu`` preset (``--set key=value`` changes it, ``--label`` names
   the change) in ``runs/task_pi0/<task>[<episodes>]_<family>[-<label>]``; with ``--continue-from FOLDER`` (a finished
   π0 of the same task and family) and ``--set epochs=N``, that π0 is trained on to N epochs instead
   (``vantage.training.continuation``: the same run as N epochs from step 0 where the π0 kept its end state);
4. evaluated at the default view, 8 environments in lockstep, on evaluation seed 0 (the gate's) and
   on each further scene seed of ``--eval-seeds`` (for example ``0,1``: success swings between nearby
   ends of training, so a gate decision near its line should rest on more than one set of scenes);
   with ``--demo-starts N``, also from
   the initial states of its first N training demonstrations (``success_from_demo_starts``): a π0
   that fails its own scenes has not fitted its data (train longer or larger), one that only fails
   new scenes does not generalise (more demonstrations).

Every step is found again on a rerun (the demos and the render by file, π0 by key, the evaluations
by file) and training goes on from its last saved pass, so a stopped command, started again, goes
on where it stopped. Each result is merged into ``benchmarks/results/task_pi0.json`` and its
table in docs/benchmarks/policies.md as soon as it is measured.

    .venv/bin/python experiments/task_pi0/task_pi0.py --task PickPlaceCan --family act [--episodes 200] [--rollouts 50]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "capability"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "finetune"))
from _report import RESULTS, ROOT, merge_result, update_section
from capability import add_preset_change, label_slug, preset_change
from finetune import fmt, success
from vantage.cli.pairs import key_values
from vantage.data.collect import collect_demos
from vantage.data.render import render_dataset
from vantage.errors import VantageError
from vantage.evaluation import success_from_demo_starts
from vantage.fileio import write_json
from vantage.pipeline.artifacts import content_key
from vantage.policies import get_family
from vantage.sim.tasks import get_task
from vantage.training import acting_config, load_policy, read_checkpoint, train
from vantage.training.continuation import train_longer
from vantage.viewpoints import DEFAULT_VIEW

WORK = ROOT / "runs" / "task_pi0"
RESULT = RESULTS / "task_pi0.json"
#: success at the default view each task's π0 must reach before its Table 1 row is worth running
GATES = {"PickPlaceCan": 0.7, "NutAssemblySquare": 0.5}
SHORT = {"PickPlaceCan": "can", "NutAssemblySquare": "square"}
#: demonstrations per task unless ``--episodes`` says otherwise (the count a π0's folder leaves unnamed)
EPISODES = 200


def dart_suffix(action_noise: float) -> str:
    """The name part of a collection with DART noise σ (none without)."""
    return f"-dart{action_noise:g}" if action_noise > 0 else ""


def default_view_dataset(task: str, episodes: int, action_noise: float = 0.0) -> tuple[Path, dict[str, Any]]:
    """The task's demonstrations rendered at the default view (collected first if missing)."""
    folder = ROOT / "data" / f"{SHORT[task]}{episodes}{dart_suffix(action_noise)}"
    demos = folder / "demos.hdf5"
    facts: dict[str, Any] = {}
    if not demos.exists():
        started = time.perf_counter()
        _, attempted, kept = collect_demos(task, episodes, 0, demos, progress=True, action_noise=action_noise)
        facts.update(collect_minutes=round((time.perf_counter() - started) / 60, 1), attempted=attempted, kept=kept)
    started = time.perf_counter()
    rendered = render_dataset(demos, DEFAULT_VIEW, folder / "view_0_0.hdf5", workers=1, progress=True)
    if not rendered.reused:
        facts["render_minutes"] = round((time.perf_counter() - started) / 60, 1)
    facts["frames"] = rendered.frames
    return rendered.path, facts


def success_from_own_scenes(policy: Path, d0: Path, task: str, count: int, acting: dict) -> dict[str, int]:
    """π0 started from its first ``count`` training demonstrations' initial states; the result is a
    file under the evaluations, found again on a rerun."""
    key = json.loads((policy / "policy.json").read_text())["key"]
    scenes = "recorded scene seeds"  # since reset_to(state, seed): each start is exactly the recorded one
    path = WORK / "evaluations" / f"{content_key(key, 'demo starts', count, sorted(acting.items()), scenes)}.json"
    if not path.exists():
        actor, _ = load_policy(policy, acting=acting)
        wins = success_from_demo_starts(actor, d0, task, DEFAULT_VIEW, limit=count)
        write_json(path, {"policy": key, "demo starts": count, "successes": sum(wins), "trials": len(wins)})
    record = json.loads(path.read_text())
    return {"successes": record["successes"], "trials": record["trials"]}


def policy_folder(
    task: str, family: str, label: str | None, action_noise: float = 0.0, episodes: int = EPISODES
) -> Path:
    """π0's folder: ``<task>[<episodes>]_<family>[-<label>][-dart<σ>]``, the count named unless it is the default."""
    name = f"{SHORT[task]}{'' if episodes == EPISODES else episodes}_{family}"
    if label:
        name += f"-{label_slug(label)}"
    return WORK / (name + dart_suffix(action_noise))


def task_pi0(
    task: str,
    family: str,
    episodes: int,
    rollouts: int,
    overrides: dict,
    label: str | None,
    acting: dict,
    continue_from: Path | None = None,
    threads: int = 1,
    demo_starts: int = 0,
    action_noise: float = 0.0,
    eval_seeds: tuple[int, ...] = (0,),
) -> dict:
    d0, data_facts = default_view_dataset(task, episodes, action_noise)
    out = policy_folder(task, family, label, action_noise, episodes)
    if continue_from is not None:
        checkpoint = train_longer(
            continue_from, [d0], out, epochs=overrides.get("epochs"), steps=overrides.get("steps"), threads=threads
        )
    else:
        checkpoint = train(family, "cpu", [d0], out, overrides=overrides, seed=0, threads=threads)
    meta = checkpoint.meta
    started = time.perf_counter()
    how = tuple(sorted(acting.items()))
    by_seed = {
        seed: success(checkpoint.path, [DEFAULT_VIEW], rollouts, WORK, seed=seed, task=task, envs=8, acting=how)
        for seed in eval_seeds
    }
    evaluate_minutes = round((time.perf_counter() - started) / 60, 1)
    at_default = by_seed[0]
    rate = at_default["successes"] / at_default["trials"]
    own_scenes = success_from_own_scenes(checkpoint.path, d0, task, demo_starts, acting) if demo_starts else None
    return {
        "task": task,
        "family": family,
        "preset": "cpu",
        "overrides": overrides,
        "label": label,
        "acting": acting,
        "episodes": episodes,
        "action_noise": action_noise,
        "samples": meta["samples"],
        "steps": meta["steps"],
        "train_minutes": round(meta["train_seconds"] / 60, 1),
        "samples_per_s": meta["samples_per_s"],
        "final_loss": meta["final_loss"],
        "continued_from": meta.get("continued_from"),
        "data": data_facts,
        "evaluate_minutes_this_run": evaluate_minutes,
        "default view": at_default,
        "default view by seed": {str(seed): count for seed, count in by_seed.items()},
        "demo starts": own_scenes,
        "gate": GATES[task],
        "passes": rate >= GATES[task],
    }


def other_seeds(by_seed: dict[str, dict[str, int]]) -> str:
    """The table cell of the evaluations on scene seeds other than 0, and of all seeds pooled."""
    others = {seed: count for seed, count in by_seed.items() if seed != "0"}
    if not others:
        return "—"
    pooled = {k: sum(count[k] for count in by_seed.values()) for k in ("successes", "trials")}
    cells = [f"seed {seed}: {fmt(count)}" for seed, count in sorted(others.items(), key=lambda kv: int(kv[0]))]
    return "; ".join([*cells, f"all: {fmt(pooled)}"])


def eval_seeds_from(text: str) -> tuple[int, ...]:
    """``--eval-seeds``: comma-separated scene seeds ≥ 0, seed 0 (the gate's) among them, each once."""
    try:
        seeds = tuple(int(part) for part in text.split(","))
    except ValueError:
        raise SystemExit(f"error: --eval-seeds {text}: give comma-separated integers, for example 0,1") from None
    if 0 not in seeds or min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise SystemExit(f"error: --eval-seeds {text}: give distinct seeds ≥ 0 that include 0 (the gate's), e.g. 0,1")
    return (0, *(seed for seed in seeds if seed != 0))


def markdown(runs: dict[str, dict]) -> str:
    rows = []
    for r in sorted(runs.values(), key=lambda r: (r["task"], r["family"], r["label"] or "")):
        change = r["label"] or "the `cpu` preset"
        if r.get("continued_from"):
            went_on = r["continued_from"]
            change += (
                f" (trained on from the π0 of {went_on['steps']} steps"
                + ("" if went_on["exact"] else ", reseeded")
                + ")"
            )
        if r.get("acting"):
            change += ", acting with " + ", ".join(f"`{k}={v}`" for k, v in r["acting"].items())
        verdict = "meets the gate" if r["passes"] else "below the gate"
        own = fmt(r["demo starts"]) if r.get("demo starts") else "—"
        others = other_seeds(r.get("default view by seed", {}))
        dart = f", DART σ {r['action_noise']:g}" if r.get("action_noise") else ""
        demos = f"{r['episodes']} ({r['samples']} samples{dart})"
        rows.append(
            f"| {r['task']} | `{r['family']}` | {change} | {demos} | {r['steps']} |"
            f" {r['train_minutes']:.1f} | {fmt(r['default view'])} | {others} | {own} |"
            f" ≥ {100 * r['gate']:.0f}%: {verdict} |"
        )
    return f"""## Policies: π0 for PickPlaceCan and NutAssemblySquare

Scripted demonstrations (collection seed 0) rendered at the default view (0, 0), 84 × 84, render
profile `faces50`; π0 with the family's `cpu` preset (or the change shown), one torch thread on 2
shared cores; evaluated at (0, 0) on evaluation seed 0 (never a demonstration's scene), horizon 400.
Success with its 95% Wilson interval against the gate a task's π0 must meet before its Table 1 row
is worth running. "Own scenes": started from its first training demonstrations' initial states
(`--demo-starts`, horizon twice the longest of them), the check of whether π0 fits its data at all.
"DART σ": recorded with noise N(0, σ²) on the expert's executed translation, its own action recorded
(`--action-noise`), so the data shows its corrections from off its path. "Other scene seeds": the
same evaluation on further evaluation seeds (`--eval-seeds`), and all seeds pooled; the gate is
judged on seed 0.

| task | family | preset | demos | steps | training minutes | at (0, 0) | other scene seeds | own scenes | gate |
|---|---|---|---|---:|---:|---|---|---|---|
{chr(10).join(rows)}

Reproduce: `.venv/bin/python experiments/task_pi0/task_pi0.py --task TASK --family FAMILY [--set key=value --label "…"]
[--acting key=value]` (merges into `benchmarks/results/task_pi0.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", required=True, choices=sorted(GATES))
    parser.add_argument("--family", default="act")
    parser.add_argument("--episodes", type=int, default=EPISODES)
    parser.add_argument("--rollouts", type=int, default=50)
    add_preset_change(parser)
    parser.add_argument(
        "--acting", action="append", default=[], metavar="KEY=VALUE", help="evaluate π0 acting so (weights unchanged)"
    )
    parser.add_argument(
        "--continue-from", type=Path, metavar="FOLDER", help="a finished π0 to train on to --set epochs=N"
    )
    parser.add_argument("--threads", type=int, default=1, help="torch threads of the training (not part of its key)")
    parser.add_argument(
        "--demo-starts", type=int, default=0, metavar="N", help="also run π0 from its first N demonstrations' scenes"
    )
    parser.add_argument(
        "--action-noise", type=float, default=0.0, metavar="SIGMA", help="record the demonstrations with DART noise σ"
    )
    parser.add_argument(
        "--eval-seeds", default="0", metavar="SEEDS", help="scene seeds of the default-view evaluation (0 first)"
    )
    args = parser.parse_args()
    eval_seeds = eval_seeds_from(args.eval_seeds)
    overrides = preset_change(args)
    if args.demo_starts < 0:
        raise SystemExit(f"error: --demo-starts {args.demo_starts}: give a count ≥ 0 of demonstrations")
    if args.continue_from and set(overrides) - {"epochs", "steps"}:
        raise SystemExit("--continue-from: only --set epochs=N or steps=N may change (the rest is the π0's own)")
    try:  # an unknown family, key or task is a one-line error before any work
        acting = key_values(args.acting, "--acting")
        config = get_family(args.family).config("cpu", overrides)
        acting_config({"family": args.family, "config": config.model_dump()}, acting)
        get_task(args.task)
        if args.continue_from:
            read_checkpoint(args.continue_from)
    except VantageError as exc:
        raise SystemExit(f"error: {exc}") from None
    measured = task_pi0(
        args.task, args.family, args.episodes, args.rollouts, overrides, args.label, acting, args.continue_from,
        args.threads, args.demo_starts, args.action_noise, eval_seeds,
    )  # fmt: skip
    measured["command"] = " ".join(
        [".venv/bin/python experiments/task_pi0/task_pi0.py", f"--task {args.task}", f"--family {args.family}"]
        + [f"--episodes {args.episodes}", f"--rollouts {args.rollouts}"]
        + [f"--set {pair}" for pair in args.set]
        + ([f'--label "{args.label}"'] if args.label else [])
        + [f"--acting {pair}" for pair in args.acting]
        + ([f"--continue-from {args.continue_from}"] if args.continue_from else [])
        + ([f"--demo-starts {args.demo_starts}"] if args.demo_starts else [])
        + ([f"--action-noise {args.action_noise:g}"] if args.action_noise else [])
        + ([f"--eval-seeds {','.join(map(str, eval_seeds))}"] if len(eval_seeds) > 1 else [])
    )
    name = f"{args.task}/{args.family}" + (f": {args.label}" if args.label else "") + f"/{args.episodes}"
    name += f" action_noise={args.action_noise:g}" if args.action_noise else ""
    name += "".join(f" {k}={v}" for k, v in sorted(acting.items()))
    stored = merge_result(RESULT, "runs", name, measured)
    update_section("task_pi0", markdown(stored["runs"]))
    print(json.dumps(measured), flush=True)


if __name__ == "__main__":
    main()
