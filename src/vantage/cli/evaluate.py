"""``vantage evaluate``: success over a view set, under the moving-camera paths, with placement noise."""

from __future__ import annotations

import argparse

from vantage.cli.scenery_options import add_scenery_options, scenery_from
from vantage.sim.tasks import TASKS
from vantage.viewpoints import VIEW_SET_HELP


def register(subparsers: argparse._SubParsersAction) -> None:
    ev = subparsers.add_parser("evaluate", help="success rates by rollouts over views and moving cameras")
    ev.add_argument("--policy", required=True, help="checkpoint folder, or 'expert' for the scripted expert")
    ev.add_argument("--task", required=True, help=f"one of {', '.join(TASKS)}")
    ev.add_argument("--views", default="grid67", help=VIEW_SET_HELP)
    ev.add_argument("--rollouts", type=int, default=2, help="rollouts per view (and per path)")
    ev.add_argument("--workers", type=int, default=1, help="parallel processes (results do not depend on it)")
    ev.add_argument("--envs", type=int, default=1, help="environments per process in lockstep, one batched policy call")
    ev.add_argument("--seed", type=int, default=0, help="evaluation seed: fixes every initial scene")
    ev.add_argument(
        "--scenes",
        default="per_view",
        choices=("per_view", "shared"),
        help="per_view: a scene of its own per view and rollout (independent rollouts); shared: rollout i starts "
        "from the same scene at every view (the views of a few scenes; its interval is clustered by scene)",
    )
    ev.add_argument("--dynamic", action="store_true", help="also the six moving-camera reference paths")
    ev.add_argument("--path", action="append", default=[], help="custom moving camera dv,dh[@h,v]; repeatable")
    ev.add_argument("--noise-deg", type=float, default=0.0, help="placement noise on (h, v), degrees")
    ev.add_argument("--noise", default="gaussian", help="gaussian (σ = --noise-deg) or uniform (±)")
    add_scenery_options(ev)
    ev.add_argument("--horizon", type=int, help="steps per rollout (default: the task's)")
    ev.add_argument("--size", type=int, default=84, help="image size the policy was trained on")
    ev.add_argument("--device", default="cpu", help="cpu or cuda")
    ev.add_argument(
        "--acting",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a setting of how the trained policy acts (ACT: temporal_ensemble, ensemble_m; Diffusion Policy: "
        "action_horizon, n_inference_steps, sampler, inference_seed); repeatable; the weights are unchanged",
    )
    ev.add_argument("--video", help="folder for mp4s of the first rollout of each view")
    ev.add_argument("--json", help="write the results here")
    ev.set_defaults(func=run_evaluate)


def run_evaluate(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from vantage.cli.pairs import key_values
    from vantage.errors import VantageError
    from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, ExpertPolicy, PlacementNoise, Videos, evaluate
    from vantage.fileio import write_json
    from vantage.training import acting_config, read_checkpoint
    from vantage.viewpoints import REFERENCE_PATHS, parse_path, resolve_view_set

    if args.policy == "expert":
        if args.acting:
            raise VantageError("--acting sets how a trained checkpoint acts: give --policy a checkpoint folder")
        source = ExpertPolicy(args.task)
    else:
        acting = key_values(args.acting, "--acting")
        acting_config(read_checkpoint(args.policy).meta, acting)  # a clear error before any worker starts
        source = CheckpointPolicy(args.policy, args.device, tuple(sorted(acting.items())))
    views = resolve_view_set(args.views, seed=args.seed)
    noise = PlacementNoise(args.noise_deg, args.noise) if args.noise_deg else None
    protocol = EvaluationProtocol(args.task, args.rollouts, seed=args.seed, scenes=args.scenes, horizon=args.horizon,
                                  image_size=args.size, scenery=scenery_from(args))  # fmt: skip
    common = {"workers": args.workers, "envs": args.envs}
    videos = Videos(str(args.video)) if args.video else None
    static = evaluate(source, views, replace(protocol, noise=noise), videos=videos, label="views", **common)
    report = {"views": static.as_dict()}
    print(f"success over {len(views)} views: {_with_interval(static)}")
    paths = ([*REFERENCE_PATHS] if args.dynamic else []) + [parse_path(p) for p in args.path]
    if paths:
        moving = evaluate(source, paths, protocol, label="paths", **common)
        report["dynamic"] = moving.as_dict()
        print(f"success under {len(paths)} moving cameras: {_with_interval(moving)}")
    if args.json:
        write_json(args.json, report)
        print(f"wrote {args.json}")
    return 0


def _with_interval(evaluation) -> str:
    """``0.312 [0.230, 0.409] (s.e. 0.045, wilson, 104 draws)``: the mean with its design's interval."""
    iv = evaluation.interval()
    return f"{iv.mean:.3f} [{iv.low:.3f}, {iv.high:.3f}] (s.e. {iv.stderr:.3f}, {iv.method}, {iv.clusters} draws)"
