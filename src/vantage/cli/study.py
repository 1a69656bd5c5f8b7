"""``vantage study create|suggest|observe|status|best|export``: ask/tell viewpoint search for a real rig.

A person creates a study, asks for camera poses, collects demonstrations and fine-tunes at them,
and days later tells the success rates; every step is one short process on one SQLite file.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import warnings
from pathlib import Path
from types import ModuleType

from vantage.errors import VantageError, validation_message


def _load() -> ModuleType:
    """Import the study store (torch, BoTorch) without their import-time deprecation noise on stderr."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=FutureWarning)
        from vantage import study
    return study


def _floats(text: str, n: int, what: str, example: str) -> tuple[float, ...]:
    parts = [p.strip() for p in str(text).strip().strip("()[]").split(",")]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(x) for x in values):
        raise VantageError(f"malformed {what} {text!r}: give {n} comma-separated numbers, e.g. {example}")
    return values


def register(subparsers: argparse._SubParsersAction) -> None:
    study = subparsers.add_parser("study", help="durable ask/tell viewpoint search (for a real robot or any loop)")
    sub = study.add_subparsers(dest="study_command", metavar="STUDY_COMMAND", parser_class=type(study))
    sub.required = True

    create = sub.add_parser("create", help="create a new study file")
    create.add_argument("--store", required=True, help="SQLite file of the study (must not exist)")
    create.add_argument("--task", help="a registered task (its default camera and pivots), e.g. Lift")
    create.add_argument("--camera-pos", help="default camera position x,y,z (world frame, metres)")
    create.add_argument("--camera-quat", help="default camera orientation w,x,y,z (MuJoCo convention)")
    create.add_argument("--pivot-v", help="pivot of the vertical rotation x,y,z (default 0,0,0.85)")
    create.add_argument("--pivot-h", help="pivot of the horizontal rotation x,y,z (default 0,0,1.35)")
    create.add_argument("--preset", default="vantage", help="settings to start from: vantage (default) or paper")
    create.add_argument(
        "--strategy", help="search strategy: vantage (default) or a baseline; an unknown name lists the registered ones"
    )
    create.add_argument("--q", type=int, help="views per round")
    create.add_argument("--init", type=int, help="views of the initial design")
    create.add_argument("--init-design", choices=("sobol", "random"), help="initial design")
    create.add_argument("--beta", type=float, help="q-UCB exploration weight β")
    create.add_argument("--acquisition", choices=("qucb", "qlognei"), help="the batch acquisition (default qucb)")
    create.add_argument("--noise", choices=("binomial", "learned"), help="GP noise model")
    create.add_argument("--noise-deg", type=float, help="camera placement noise σ in degrees (input-noise kernel)")
    create.add_argument("--seed", type=int, help="seed of every random choice (default 0)")
    create.add_argument("--budget", type=int, help="total evaluations (needed by --strategy grid)")
    create.add_argument("--vr-views", type=int, help="views per fine-tune for --strategy vr or grid_set")
    create.add_argument(
        "--set-size",
        type=int,
        help="K, the views of a set (vantage_set, vantage_cover) or plan (plan_search); default 2",
    )
    create.add_argument(
        "--stage-budget", type=int, help="fine-tunes per stage of vantage_set (of the one search of vantage_cover)"
    )
    create.add_argument(
        "--coverage",
        choices=["max", "noisy_or"],
        help="how vantage_cover predicts a set from its members' per-view results (default max)",
    )
    create.add_argument(
        "--stage-start",
        choices=["design", "previous"],
        help="a later stage of vantage_set begins with its own design (default) or the stage before's best views",
    )
    create.add_argument("--candidates", help="restrict to a finite set of views: grid67, grid:NxM or 'h,v;h,v;…'")
    create.add_argument(
        "--objective-views",
        help="the views each candidate is evaluated at (grid67, grid:NxM or 'h,v;h,v;…'): results may then be "
        "told per view (observe --from a JSON list with per_view)",
    )
    create.add_argument(
        "--selection",
        choices=("best_observed", "posterior_mean", "posterior_lcb"),
        help="the final choice among observed views",
    )
    create.add_argument(
        "--model",
        choices=("scalar", "composite"),
        help="the surrogate: a GP on each result's mean (scalar) or on its per-view counts (composite; "
        "needs --objective-views and per-view results)",
    )
    create.add_argument("--stop-eps", type=float, help="stopping: improvement that counts as progress")
    create.add_argument("--stop-patience", type=int, help="stopping: rounds without progress")
    create.add_argument("--json", action="store_true", help="print the stored config as JSON")
    create.set_defaults(func=run_create)

    suggest = sub.add_parser("suggest", help="ask for the next views (they stay pending until observed)")
    suggest.add_argument("--store", required=True)
    suggest.add_argument("-q", "--q", type=int, help="how many views (default: the study's q)")
    suggest.add_argument("--json", action="store_true", help="print JSON")
    suggest.set_defaults(func=run_suggest)

    observe = sub.add_parser("observe", help="record success rates of fine-tuned policies")
    observe.add_argument("--store", required=True)
    observe.add_argument("--id", help="suggestion id")
    observe.add_argument("--view", help="h,v of a view you chose yourself (instead of --id)")
    observe.add_argument("--successes", help="successful trials")
    observe.add_argument("--trials", help="trials")
    observe.add_argument("--failed", action="store_true", help="mark --id failed (it could not be evaluated)")
    observe.add_argument(
        "--from",
        dest="from_file",
        help="a .csv (columns id,successes,trials) or .json list of {id, successes, trials} or {id, per_view}",
    )
    observe.set_defaults(func=run_observe)

    status = sub.add_parser("status", help="every trial, the best so far and the stopping rules' state")
    status.add_argument("--store", required=True)
    status.add_argument("--json", action="store_true", help="print JSON")
    status.set_defaults(func=run_status)

    best = sub.add_parser("best", help="the best view so far and its camera pose")
    best.add_argument("--store", required=True)
    best.add_argument("--json", action="store_true", help="print JSON")
    best.set_defaults(func=run_best)

    export = sub.add_parser("export", help="write the study to JSON or CSV")
    export.add_argument("--store", required=True)
    export.add_argument("--out", required=True, help="a .json or .csv file")
    export.add_argument("--format", choices=("json", "csv"), help="override the format the suffix implies")
    export.set_defaults(func=run_export)


# ---------------------------------------------------------------------- create


def _rig_config(args: argparse.Namespace):
    from vantage.sim.tasks import get_task

    RigConfig = _load().RigConfig

    custom = [args.camera_pos, args.camera_quat]
    if args.task and any(x is not None for x in (*custom, args.pivot_v, args.pivot_h)):
        raise VantageError("give either --task or --camera-pos/--camera-quat (with optional pivots), not both")
    if args.task:
        return get_task(args.task).rig, RigConfig.from_rig(get_task(args.task).rig)
    if not all(custom):
        raise VantageError("give --task NAME, or --camera-pos x,y,z and --camera-quat w,x,y,z of the default camera")
    quat = _floats(args.camera_quat, 4, "--camera-quat", "0.653,0.271,0.271,0.653")
    if math.sqrt(sum(x * x for x in quat)) < 1e-9:
        raise VantageError("--camera-quat is zero: give a unit quaternion w,x,y,z")
    kwargs = {
        "pos": _floats(args.camera_pos, 3, "--camera-pos", "0.5,0,1.35"),
        "quat_wxyz": quat,
    }
    if args.pivot_v:
        kwargs["pivot_v"] = _floats(args.pivot_v, 3, "--pivot-v", "0,0,0.85")
    if args.pivot_h:
        kwargs["pivot_h"] = _floats(args.pivot_h, 3, "--pivot-h", "0,0,1.35")
    rc = RigConfig(**kwargs)
    return rc.rig(), RigConfig.from_rig(rc.rig())


def _optimizer_config(args: argparse.Namespace):
    from pydantic import ValidationError

    _load()
    from vantage.optim.strategies import preset_config
    from vantage.viewpoints import resolve_view_set

    over: dict[str, object] = {}
    for key, value in (
        ("strategy", args.strategy),
        ("q", args.q),
        ("n_init", args.init),
        ("init", args.init_design),
        ("seed", args.seed),
        ("budget", args.budget),
        ("vr_views", args.vr_views),
        ("set_size", args.set_size),
        ("stage_budget", args.stage_budget),
        ("stage_start", args.stage_start),
        ("coverage", args.coverage),
        ("selection", args.selection),
        ("model", args.model),
    ):
        if value is not None:
            over[key] = value
    acquisition = {k: v for k, v in (("beta", args.beta), ("kind", args.acquisition)) if v is not None}
    if acquisition:
        over["acquisition"] = acquisition
    gp = {k: v for k, v in (("noise", args.noise), ("noise_deg", args.noise_deg)) if v is not None}
    if gp:
        over["gp"] = gp
    stop = {k: v for k, v in (("eps", args.stop_eps), ("patience", args.stop_patience)) if v is not None}
    if stop:
        over["stopping"] = stop
    if args.candidates:
        over["candidates"] = [tuple(v.as_list()) for v in resolve_view_set(args.candidates, seed=args.seed or 0)]
    try:
        return preset_config(args.preset, **over)
    except ValidationError as exc:
        raise VantageError(f"invalid setting {validation_message(exc)}") from None


def run_create(args: argparse.Namespace) -> int:
    store = _load()
    Study, StudyConfig = store.Study, store.StudyConfig

    from pydantic import ValidationError

    from vantage.viewpoints import resolve_view_set

    _, rig = _rig_config(args)
    objective = None
    if args.objective_views:
        objective = [tuple(v.as_list()) for v in resolve_view_set(args.objective_views, seed=args.seed or 0)]
    try:
        config = StudyConfig(task=args.task, rig=rig, optimizer=_optimizer_config(args), objective_views=objective)
    except ValidationError as exc:
        raise VantageError(f"invalid setting {validation_message(exc)}") from None
    with Study.create(args.store, config) as study:
        opt = study.config.optimizer
        if args.json:
            print(study.config.model_dump_json())
        else:
            print(
                f"created study {args.store}: strategy {opt.strategy}, q = {opt.q}, "
                f"{opt.n_init} {opt.init} initial {_suggestions_of(study)}, β = {opt.acquisition.beta:g}, "
                f"noise {opt.gp.noise}, seed {opt.seed}" + (f", {len(objective)} objective views" if objective else "")
            )
    return 0


def _suggestions_of(study) -> str:
    """What one suggestion of the study's strategy is: a view, or a plan of K views."""
    return f"plans of {study.config.optimizer.set_size} views" if study.strategy_class.plans else "views"


# ---------------------------------------------------------------------- suggest / observe


def run_suggest(args: argparse.Namespace) -> int:
    Study = _load().Study

    with Study.open(args.store) as study:
        trials = study.suggest(args.q)
        grouped = study.strategy_class.grouped
        records = []
        for t in trials:
            rec: dict[str, object] = {
                "id": t.id,
                "view": t.view.as_list(),
                "camera": study.rig.pose_for(t.view).as_dict(),
            }
            if grouped:
                rec["group"] = t.group
            if study.strategy_class.builds_set or study.strategy_class.plans:  # which fine-tune to run
                rec["context"] = [c.as_list() for c in t.context]
                rec["finetune_views"] = [c.as_list() for c in t.finetune_views]
            records.append(rec)
        waiting = not records and any(t.state == "pending" for t in study.trials())
    if args.json:
        print(json.dumps(records))
    elif waiting:
        print("nothing to suggest until the pending results are in (a stage ends when all its results are)")
    elif not records:
        print("no more views: this strategy has nothing left to suggest")
    else:
        for rec in records:
            cam = rec["camera"]
            pos = ", ".join(f"{x:.4f}" for x in cam["pos"])  # type: ignore[index]
            quat = ", ".join(f"{x:.4f}" for x in cam["quat_wxyz"])  # type: ignore[index]
            h, v = rec["view"]  # type: ignore[misc]
            print(f"id {rec['id']}: view ({h:g}, {v:g})  pos = ({pos})  quat_wxyz = ({quat})")
            if "finetune_views" in rec:
                views = "; ".join(f"{a:g},{b:g}" for a, b in rec["finetune_views"])  # type: ignore[union-attr]
                print(f"        fine-tune π0 on D0 plus the data of: {views}")
    return 0


def _read_rows(path: str) -> list[dict[str, object]]:
    file = Path(path)
    if not file.is_file():
        raise VantageError(f"no file {path}: give a .csv (id,successes,trials) or .json list of results")
    text = file.read_text()
    if file.suffix.lower() == ".json":
        try:
            rows = json.loads(text)
        except json.JSONDecodeError as exc:
            raise VantageError(f"{path} is not valid JSON ({exc.msg}, line {exc.lineno})") from None
        if not isinstance(rows, list):
            raise VantageError(f"{path} must hold a JSON list of {{id, successes, trials}} objects")
        return rows
    if file.suffix.lower() == ".csv":
        reader = csv.DictReader(text.splitlines())
        missing = {"id", "successes", "trials"} - set(reader.fieldnames or [])
        if missing:
            raise VantageError(
                f"{path} lacks column(s) {', '.join(sorted(missing))}: the header is id,successes,trials"
            )
        return [{k: (row[k] or "").strip() for k in ("id", "successes", "trials")} for row in reader]
    raise VantageError(f"cannot read results from {file.name!r}: use a .csv or .json file")


def run_observe(args: argparse.Namespace) -> int:
    store = _load()
    Study, parse_count = store.Study, store.parse_count

    single = any(x is not None for x in (args.id, args.view, args.successes, args.trials))
    if args.from_file and (single or args.failed):
        raise VantageError("give either --from FILE or --id/--successes/--trials, not both")
    if args.failed:
        if args.id is None or any(x is not None for x in (args.view, args.successes, args.trials)):
            raise VantageError("--failed takes only --id: vantage study observe --store S.db --id 3 --failed")
        rows = None
    elif args.from_file:
        rows = _read_rows(args.from_file)
    else:
        if (args.id is None) == (args.view is None) or args.successes is None or args.trials is None:
            raise VantageError("give --id (or --view h,v) with --successes and --trials, or --from results.csv")
        row: dict[str, object] = {"successes": args.successes, "trials": args.trials}
        row["id" if args.id is not None else "view"] = args.id if args.id is not None else args.view
        rows = [row]
    with Study.open(args.store) as study:
        if rows is None:
            trial = study.fail(parse_count(args.id, "id"))
            print(f"suggestion {trial.id} at ({trial.view}) marked failed")
            return 0
        changed = study.observe_many(rows)
    print(f"recorded {len(changed)} observation(s)" + ("" if changed else " (all were already recorded)"))
    return 0


# ---------------------------------------------------------------------- status / best / export


def _fmt_rate(rate: float | None) -> str:
    return "-" if rate is None else f"{rate:.3f}"


def run_status(args: argparse.Namespace) -> int:
    Study = _load().Study

    with Study.open(args.store, write=False) as study:
        summary = study.summary()
    if args.json:
        print(json.dumps(summary))
        return 0
    opt = summary["config"]["optimizer"]  # type: ignore[index]
    counts = summary["counts"]
    print(f"study {args.store}: strategy {opt['strategy']}, {counts['done']} done, {counts['pending']} pending, "
          f"{counts['failed']} failed")  # fmt: skip
    print(f"{'id':>4} {'round':>5} {'h':>8} {'v':>8} {'state':>8} {'succ/trials':>12} {'rate':>6}")
    for t in summary["trials"]:  # type: ignore[union-attr]
        st = "" if t["trials"] is None else f"{t['successes']}/{t['trials']}"
        h, v = t["view"]
        extends = "  with " + "; ".join(f"{a:g},{b:g}" for a, b in t["context"]) if t.get("context") else ""
        print(
            f"{t['id']:>4} {t['round']:>5} {h:>8g} {v:>8g} {t['state']:>8} {st:>12} {_fmt_rate(t['success_rate']):>6}"
            + extends  # a set study: the views this fine-tune also trained on
        )
    best = summary["best"]
    if best:
        h, v = best["view"]
        print(f"best: id {best['id']} at ({h:g}, {v:g}) with {_fmt_rate(best['success_rate'])}")
    stop = summary["stopping"]
    verdict = f"stop ({stop['rule']})" if stop["stop"] else "continue"
    print(f"stopping: {verdict}: {stop['message']}")
    return 0


def run_best(args: argparse.Namespace) -> int:
    Study = _load().Study

    with Study.open(args.store, write=False) as study:
        chosen = study.selection()
        if chosen is None:
            raise VantageError(f"{args.store} has no observations yet: record one with `vantage study observe`")
        best, estimate, rule = chosen
        record = {**best.as_dict(study.rig), "estimate": estimate, "rule": rule}
    if args.json:
        print(json.dumps(record))
    else:
        cam = record["camera"]
        pos = ", ".join(f"{x:.4f}" for x in cam["pos"])  # type: ignore[index]
        quat = ", ".join(f"{x:.4f}" for x in cam["quat_wxyz"])  # type: ignore[index]
        print(
            f"best: id {best.id} view ({best.view}) success {best.successes}/{best.trials} = "
            f"{_fmt_rate(best.success_rate)}, estimate {_fmt_rate(estimate)} ({rule})  "
            f"pos = ({pos})  quat_wxyz = ({quat})"
        )
    return 0


def run_export(args: argparse.Namespace) -> int:
    Study = _load().Study

    out = Path(args.out)
    fmt = (args.format or out.suffix.lstrip(".")).lower()
    if fmt not in ("json", "csv"):
        raise VantageError(f"cannot export to {out.name!r}: use a .json or .csv file (or --format json|csv)")
    with Study.open(args.store, write=False) as study:
        study.export(out, fmt)
    print(f"wrote {out}")
    return 0
