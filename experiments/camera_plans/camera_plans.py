"""Collection plans with a camera per demonstration, beside the plans run's VR-4, grid-4 and cover-4.

Each arm renders the run's demonstrations from a seeded camera plan (``vantage render --cameras``:
``uniform`` over Θ, ``stair`` order, or the ``peer`` distribution), fine-tunes the run's π0 on
D0 ∪ that file with the run's fine-tune settings and seed, and evaluates it on the run's own final
cameras, rollouts and held-out scenes: the same jobs, found by key in the same run folder, so every
arm is paired with π0 and with the run's columns scene for scene. One call is one seed (the run
config's ``seed``); the plan's draw takes that seed too.

    .venv/bin/python experiments/camera_plans/camera_plans.py \\
        --config experiments/plans_lift_bc/seed0.yaml --out runs/plans_lift_bc \\
        --arm uniform:200x1 --arm stair:50x4 [--results experiments/camera_plans/results_seed0.json]

An arm is ``KIND:DEMOSxVIEWS``: 200x1 is 200 demos from a camera each, 50x4 is 50 demos from 4 cameras
each; both add 200 rendered demonstrations, the plans run's 4 views × 50.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from vantage.data.camera_plans import CAMERA_PLANS, CameraPlan
from vantage.fileio import write_json
from vantage.pipeline import results as res
from vantage.pipeline.artifacts import RunDir, camera_spec
from vantage.pipeline.config import RunConfig, load_config
from vantage.pipeline.final import final_cameras_with_their_rollouts
from vantage.pipeline.jobs import BaseJob, DemosJob, EvaluationJob
from vantage.pipeline.plan_columns import PlanJob
from vantage.viewpoints import DEFAULT_VIEW, Viewpoint

ARM = re.compile(r"^(?P<kind>[a-z]+):(?P<demos>\d+)x(?P<views>\d+)$")


def parse_arm(text: str, seed: int) -> tuple[str, CameraPlan]:
    """``uniform:200x1`` → its name and plan (drawn with ``seed``)."""
    match = ARM.match(text)
    if match is None or match["kind"] not in CAMERA_PLANS:
        raise SystemExit(f"camera_plans.py: arm {text!r}: give KIND:DEMOSxVIEWS, KIND one of {', '.join(CAMERA_PLANS)}")
    plan = CameraPlan(match["kind"], int(match["demos"]), int(match["views"]), seed)
    return text.replace(":", "_"), plan


def plan_policy(cfg: RunConfig, run: RunDir, base: str, d0: str, plan: CameraPlan) -> str:
    """π0 fine-tuned on D0 ∪ the plan's rendering: a run's camera-plan column's job (each found by key when
    made already, here or by a run with the same ``camera_plans`` entry)."""
    return PlanJob(cfg, str(run.root), base, d0, plan).run()


def final_records(cfg: RunConfig, run: RunDir, policy: str) -> res.FinalRecords:
    """The policy's records on the run's final cameras: default view, final views, moving paths."""
    seed, rollouts = cfg.evaluation.final_scene_seed(), cfg.evaluation.final_rollout_count()
    cameras, final_views = final_cameras_with_their_rollouts(cfg), cfg.evaluation.final_view_list()
    records = EvaluationJob(cfg, str(run.root), policy, tuple(cameras), rollouts, seed).run()
    by_spec = {str(camera_spec(c)): r for c, r in zip(cameras, records, strict=True)}
    (default,) = EvaluationJob(
        cfg, str(run.root), policy, (DEFAULT_VIEW,), cfg.evaluation.final_default_rollout_count(), seed
    ).run()
    views = [by_spec[str(camera_spec(v))] for v in final_views]
    paths = [by_spec[str(camera_spec(c))] for c in cameras if not isinstance(c, Viewpoint)]
    return default, views, paths


def column_choices(cfg: RunConfig, run: RunDir) -> dict[str, tuple[str, list[list[float]]]]:
    """The run's own columns' chosen fine-tunes and their views, from this seed's results: ``results.json``
    when it holds them, else the copy a seeds script keeps beside it (``results_seed<S>.json``, as the
    plans' run.sh does)."""
    for path in (run.results, run.root / f"results_seed{cfg.seed}.json"):
        if not path.exists():
            continue
        results = json.loads(path.read_text())
        if results.get("config", {}).get("seed") == cfg.seed:  # else the folder's last results are another seed's
            return {e["name"]: (str(run.root / e["best"]["policy"]), e["best"]["views"])
                    for e in results["strategies"] if e.get("best")}  # fmt: skip
    return {}


def column_policies(cfg: RunConfig, run: RunDir) -> dict[str, str]:
    """The run's own columns' chosen fine-tunes (:func:`column_choices`), by name."""
    return {name: policy for name, (policy, _) in column_choices(cfg, run).items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True, help="the plans run's config of one seed")
    parser.add_argument("--out", required=True, help="the plans run's folder")
    parser.add_argument("--arm", action="append", required=True, help="KIND:DEMOSxVIEWS, e.g. uniform:200x1")
    parser.add_argument("--reference", default="vr4", help="the run column to pair the arms with")
    parser.add_argument("--results", help="results file (default: experiments/camera_plans/results_seed<S>.json)")
    args = parser.parse_args()
    cfg = load_config(args.config)
    arms = [parse_arm(a, cfg.seed) for a in args.arm]
    run = RunDir(args.out)
    d0 = DemosJob(cfg, str(run.root)).run()
    base = BaseJob(cfg, str(run.root), d0).run()
    scenes = cfg.evaluation.scenes
    pi0 = final_records(cfg, run, base)
    reference = column_policies(cfg, run).get(args.reference)
    against = final_records(cfg, run, reference) if reference else None
    record: dict = {"config": args.config, "seed": cfg.seed, "reference": args.reference if against else None,
                    "base": res.final_summary(*pi0, scenes=scenes).as_json(), "arms": {}}  # fmt: skip
    for name, plan in arms:
        mine = final_records(cfg, run, plan_policy(cfg, run, base, d0, plan))
        arm = {"plan": plan.as_dict(), "final": res.final_summary(*mine, scenes=scenes, base=pi0).as_json()}
        if against is not None:
            arm["vs_reference"] = res.final_summary(*mine, scenes=scenes, base=against).as_json()["vs_base"]
        record["arms"][name] = arm
        views = arm["final"]["views"]
        print(f"{name}: over Θ {views['successes']}/{views['trials']}")
    out = Path(args.results or Path(__file__).parent / f"results_seed{cfg.seed}.json")
    write_json(out, record)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
