"""Keeping π0's default view: the plans run's VR-4 fine-tune again with settings that forget less.

Every K-view fine-tune measured here lost points at the default view (0, 0) against π0 (6–42 points on
Lift, 50 rollouts), against a target of at most 5. This re-makes one column's fine-tune (by default the
run's ``vr4``: the same views, demonstrations and seed) under each ``--variant`` of the fine-tune settings
(a larger share of D0 in every batch, a shorter or gentler fine-tune) and evaluates it with the run's own
jobs in the run's folder: the default view with its ``final_default_rollouts``, the final views and the
moving paths on the held-out scenes, so each variant is paired scene for scene with π0 (``vs_base``) and
with the column's own fine-tune (``vs_column``). Training π0 from scratch on D0 ∪ the plan is the other
fix; ``experiments/camera_input`` measures it (its ``none`` cells).

    .venv/bin/python experiments/default_view_kept/default_view_kept.py \\
        --config experiments/plans_lift_bc/seed1.yaml --out runs/plans_lift_bc --column vr4 \\
        --variant base_fraction=0.75 --variant epochs=1 --variant learning_rate=3e-4

A variant is ``KEY=VALUE[,KEY=VALUE…]`` of the run config's ``finetune`` section. ``--arm uniform:200x1``
instead of ``--column`` re-makes a camera plan's fine-tune (a camera per demonstration, as
``experiments/camera_plans`` makes it, found by key in the same folder).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "camera_plans"))
from camera_plans import column_choices, final_records, parse_arm, plan_policy
from vantage.cli.pairs import key_values
from vantage.fileio import write_json
from vantage.pipeline import results as res
from vantage.pipeline.artifacts import RunDir
from vantage.pipeline.config import RunConfig, config_from_dict, load_config
from vantage.pipeline.jobs import BaseJob, CandidateJob, DemosJob
from vantage.viewpoints import Viewpoint


def with_finetune(cfg: RunConfig, variant: str) -> RunConfig:
    """The run's config with the variant's ``finetune`` keys (validated as a config file's would be)."""
    changes = key_values(variant.split(","), "--variant")
    data = cfg.model_dump(mode="json")
    data["finetune"] = {**data["finetune"], **changes}
    return config_from_dict(data, f"--variant {variant}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", required=True, help="the plans run's config of one seed")
    parser.add_argument("--out", required=True, help="its run folder (finished for that seed)")
    parser.add_argument("--column", default="vr4", help="the run's column whose fine-tune is re-made")
    parser.add_argument("--arm", help="instead of --column: a camera plan KIND:DEMOSxVIEWS whose fine-tune is re-made")
    parser.add_argument("--variant", action="append", required=True, help="finetune KEY=VALUE[,…] (repeat)")
    parser.add_argument("--results", help="results file (default: beside this script, results_seed<S>.json)")
    args = parser.parse_args()
    cfg = load_config(args.config)
    run = RunDir(args.out)
    d0 = DemosJob(cfg, str(run.root)).run()
    base = BaseJob(cfg, str(run.root), d0).run()
    if args.arm:
        name, plan = parse_arm(args.arm, cfg.seed)
        what: dict = {"column": name, "cameras": plan.as_dict()}

        def remake(config: RunConfig) -> str:
            return plan_policy(config, run, base, d0, plan)

        own_policy = remake(cfg)  # the arm's own fine-tune, found by key
    else:
        chosen = column_choices(cfg, run).get(args.column)
        if chosen is None:
            raise SystemExit(f"default_view_kept.py: {args.out} holds no finished column {args.column!r} of seed "
                             f"{cfg.seed}: finish the plans run's seed first")  # fmt: skip
        views = tuple(Viewpoint(float(h), float(v)) for h, v in chosen[1])
        what = {"column": args.column, "views": [v.as_list() for v in views]}
        own_policy = chosen[0]

        def remake(config: RunConfig) -> str:
            return CandidateJob(config, str(run.root), base, d0, views, objective=False).run()["policy"]

    scenes = cfg.evaluation.scenes
    pi0, own = final_records(cfg, run, base), final_records(cfg, run, own_policy)
    record: dict = {"config": args.config, "seed": cfg.seed, **what,
                    "base": res.final_summary(*pi0, scenes=scenes).as_json(),
                    "own": res.final_summary(*own, scenes=scenes, base=pi0).as_json(), "variants": {}}  # fmt: skip
    out = Path(args.results or Path(__file__).parent / f"results_seed{cfg.seed}.json")
    for variant in args.variant:
        varied = with_finetune(cfg, variant)
        policy = remake(varied)
        mine = final_records(varied, run, policy)
        cell = {"finetune": varied.finetune.model_dump(exclude_none=True), "policy": run.relative(policy),
                "final": res.final_summary(*mine, scenes=scenes, base=pi0).as_json(),
                "vs_column": res.final_summary(*mine, scenes=scenes, base=own).as_json()["vs_base"]}  # fmt: skip
        record["variants"][variant] = cell
        default = cell["final"]["default"]
        print(f"{variant}: default view {default['successes']}/{default['trials']}, "
              f"over Θ {cell['final']['views']['successes']}/{cell['final']['views']['trials']}")  # fmt: skip
        write_json(out, record)  # after every variant: a stopped run keeps the ones it finished
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
