"""Fine-tunes that keep π0's view and learn θ: BC ``cpu`` π0 on 200 scripted Lift demos (the capability benchmark's).

Two parts, one command each (both resume: fine-tunes are found by key, every evaluation is its own file):

* ``--probe``: the fine-tune settings side by side, on the same π0, data and evaluation scenes.
  Each arm fine-tunes on D0 ∪ D0 (nothing new: does it keep the default view?) and on D0 ∪ Dθ at
  θ = (25.71, 0) (does it learn θ and keep (0, 0)?), evaluated with ``--rollouts`` each.
* the default: the preset's fine-tune settings. π0 at (0, 0) and the D0 ∪ D0 fine-tune with
  ``--base-rollouts`` each (the two-proportion test of "keeps the default view"); five views spread
  over Θ, each fine-tuned on D0 ∪ Dθ and evaluated at θ, at (0, 0) and over the 26-view subset of
  grid67 that the Lift comparison's objective uses (× 2 rollouts), with π0 over the same subset.

* ``--ceiling``: how well the family learns each of the five views at all. BC ``cpu`` trained from
  scratch on Dθ alone (θ's 200 demos, π0's preset and seed), evaluated at θ: the fine-tune's target
  "θ ≥ 80% of π0 at (0, 0)" assumes θ can be learnt as well as (0, 0) can; this measures whether it can.
  Views run one after another, farthest first, each merged into the results as it finishes.

Results go to ``benchmarks/results/finetune[_probe|_ceiling].json`` and docs/benchmarks/fine-tuning.md; evaluation
scenes are seed 0 (never a demonstration's scene), the same for every arm.

    .venv/bin/python experiments/finetune/finetune.py --probe [--rollouts 30]
    .venv/bin/python experiments/finetune/finetune.py --ceiling [--rollouts 30]
    .venv/bin/python experiments/finetune/finetune.py [--rollouts 30] [--base-rollouts 50] [--epochs 6] \\
        [--base-fraction 0.25]
"""

from __future__ import annotations

import argparse
import concurrent.futures as futures
import json
import multiprocessing
import sys
import time
from pathlib import Path
from typing import Any

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "policies"))
from _report import RESULTS, ROOT, fmt, machine, reproduce_command, two_proportion_z, update_section
from policies import lift_default_dataset, lift_demos
from vantage.data.render import render_dataset
from vantage.errors import VantageError
from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, evaluate
from vantage.fileio import write_json
from vantage.pipeline.artifacts import content_key, view_name
from vantage.policies import get_family
from vantage.policies.base import FinetuneSettings
from vantage.training import load_policy, train
from vantage.training.finetune import d0_batches, finetune, mean_loss
from vantage.viewpoints import DEFAULT_VIEW, Viewpoint, resolve_view_set

WORK = ROOT / "runs" / "finetune_bench"
DATA = ROOT / "data" / "lift200"
PI0 = ROOT / "runs" / "lift_bc0"
#: π0 of every other family: the capability benchmark's (``capability.py`` trains it there)
OTHER_PI0S = ROOT / "runs" / "capability"
PROBE_VIEW = Viewpoint(25.71, 0)
#: five views spread over Θ, cell centres of the Lift comparison's 7 × 3 mounts
VIEWS = [Viewpoint(-51.43, 0), Viewpoint(25.71, 0), Viewpoint(0, -30), Viewpoint(-25.71, 30), Viewpoint(77.14, 30)]
OLD = {"learning_rate": 1e-3, "warmup_steps": 0, "schedule": "constant", "epochs": 5, "steps": 500}
WARM_COSINE = {"learning_rate": 1e-3, "warmup_steps": 100, "schedule": "cosine"}
#: the probe's arms: fine-tune settings, every one spelt out (a later preset change must not alter an arm)
ARMS: dict[str, dict[str, Any]] = {
    "lr 1e-3, 500 steps (the old run configs)": OLD,
    "lr 1e-3, 500 steps, π0's Adam moments": {**OLD, "optimizer_state": "base"},
    "lr 1e-4, warm-up 100, 3 epochs": {"learning_rate": 1e-4, "warmup_steps": 100, "schedule": "constant", "epochs": 3},
    "lr 1e-3, warm-up 100, cosine, 3 epochs": {**WARM_COSINE, "epochs": 3},
}
#: far from the default view the 3 epochs were not enough: the length probed at this view
FAR_VIEW = Viewpoint(-51.43, 0)
FAR_ARMS: dict[str, dict[str, Any]] = {
    "lr 1e-3, warm-up 100, cosine, 3 epochs": {**WARM_COSINE, "epochs": 3},
    "lr 1e-3, warm-up 100, cosine, 6 epochs": {**WARM_COSINE, "epochs": 6},
}


def pi0_of(family: str) -> Path:
    """The capability benchmark's π0 of ``family`` (BC's is this benchmark's own)."""
    return PI0 if family == "bc" else OTHER_PI0S / family


def family_of(policy: Path) -> str:
    return json.loads((policy / "policy.json").read_text())["family"]


def subset26() -> list[Viewpoint]:
    """The Lift comparison's objective: 26 views of grid67 (configs/lift_cpu_table1.yaml)."""
    config = yaml.safe_load((ROOT / "configs" / "lift_cpu_table1.yaml").read_text())
    return resolve_view_set(config["evaluation"]["views"])


def render(view: Viewpoint) -> Path:
    out = DATA / f"{view_name(view)}.hdf5"
    return render_dataset(DATA / "demos.hdf5", view, out, profile="full", workers=1, progress=False).path  # as D0


def success(
    policy: Path,
    views: list[Viewpoint],
    rollouts: int,
    work: Path,
    seed: int = 0,
    task: str = "Lift",
    envs: int = 1,
    acting: tuple[tuple[str, Any], ...] = (),
) -> dict[str, int]:
    """Successes summed over ``views`` × ``rollouts`` (``envs`` environments in lockstep; ``acting``: the
    checkpoint's settings of how it acts); each view's result is a file, found again on a rerun."""
    key = json.loads((policy / "policy.json").read_text())["key"]
    total = {"successes": 0, "trials": 0}
    for view in views:
        parts = (key, view.as_list(), rollouts, seed) + ((list(map(list, acting)),) if acting else ())
        path = work / "evaluations" / f"{content_key(*parts)}.json"
        if not path.exists():
            result = evaluate(
                CheckpointPolicy(str(policy), acting=acting),
                [view],
                EvaluationProtocol(task, rollouts=rollouts, seed=seed),
                workers=1,
                envs=envs,
                progress=False,
            )
            camera = result.cameras[0]
            write_json(path, {"policy": key, "view": view.as_list(), "successes": camera.successes,
                              "trials": camera.trials, "seed": seed})  # fmt: skip
        record = json.loads(path.read_text())
        total["successes"] += record["successes"]
        total["trials"] += record["trials"]
    return total


def arm(
    name: str, view: Viewpoint | None, overrides: dict[str, Any], evaluations: dict[str, tuple], pi0: Path, work: Path
) -> dict:
    """Fine-tune π0 on D0 ∪ Dθ (D0 ∪ D0 when ``view`` is None) with ``overrides``, then evaluate."""
    d0 = DATA / f"{view_name(DEFAULT_VIEW)}.hdf5"
    second = d0 if view is None else render(view)
    family = family_of(pi0)
    settings = get_family(family).finetune_settings("cpu", overrides)
    # named by what it trains on and how: a probe arm that equals the preset is the same fine-tune
    name_key = content_key(None if view is None else view.as_list(), settings.model_dump(mode="json"))
    folder = work / "ft" / (name_key if family == "bc" else f"{family}-{name_key}")
    started = time.perf_counter()
    checkpoint = finetune(pi0, [d0, second], folder, seed=0, overrides=overrides, progress=False)
    minutes = (time.perf_counter() - started) / 60
    result = {
        "arm": name,
        "data": "D0 ∪ D0" if view is None else f"D0 ∪ D{view.as_list()}",
        "view": None if view is None else view.as_list(),
        "overrides": overrides,
        "settings": checkpoint.meta["finetune"],
        "steps": checkpoint.meta["steps"],
        "d0_loss": d0_loss_ratios(checkpoint.path, pi0, d0),
        "finetune_minutes": None if checkpoint.reused else round(minutes, 1),
    }
    for label, (views, rollouts) in evaluations.items():
        result[label] = success(checkpoint.path, views, rollouts, work)
    return result


def d0_loss_ratios(tuned: Path, pi0: Path, d0: Path) -> dict[str, float]:
    """The fine-tune's eval-mode loss over π0's on D0's held-out (valid) and training demos."""
    policies = [load_policy(tuned)[0], load_policy(pi0)[0]]
    ratios = {}
    for split in ("valid", "train"):
        batches = d0_batches(policies[0], d0, split)
        ft, base = (mean_loss(p, batches) for p in policies)
        ratios[split] = ft / base
    return ratios


def base_result(evaluations: dict[str, tuple], pi0: Path, work: Path) -> dict:
    result = {"arm": "π0", "data": "D0"}
    for label, (views, rollouts) in evaluations.items():
        result[label] = success(pi0, views, rollouts, work)
    return result


def run_parallel(jobs: list[tuple], workers: int, pi0: Path = PI0) -> list[dict]:
    """``arm(*job)`` (``base_result`` for π0) for every job on ``workers`` spawned processes, in order."""
    context = multiprocessing.get_context("spawn")
    with futures.ProcessPoolExecutor(workers, mp_context=context) as pool:
        return list(pool.map(_arm_or_base, [(*job, pi0, WORK) for job in jobs]))


def _arm_or_base(job: tuple) -> dict:
    return base_result(*job[1:]) if job[0] == "π0" else arm(*job)


def probe(args: argparse.Namespace) -> dict:
    n = args.rollouts
    jobs: list[tuple] = [("π0", {"default view": ([DEFAULT_VIEW], n), "at θ": ([PROBE_VIEW], n)})]
    for name, overrides in ARMS.items():
        jobs.append((name, None, overrides, {"default view": ([DEFAULT_VIEW], n)}))
        jobs.append((name, PROBE_VIEW, overrides, {"at θ": ([PROBE_VIEW], n), "default view": ([DEFAULT_VIEW], n)}))
    far = {"at θ": ([FAR_VIEW], n), "default view": ([DEFAULT_VIEW], n)}
    jobs.extend((name, FAR_VIEW, overrides, far) for name, overrides in FAR_ARMS.items())
    done = run_parallel(jobs, args.workers)
    split = 1 + 2 * len(ARMS)
    return {"probe_view": PROBE_VIEW.as_list(), "far_view": FAR_VIEW.as_list(), "rollouts": n,
            "arms": done[:split], "far_arms": done[split:]}  # fmt: skip


def preset_run(args: argparse.Namespace) -> dict:
    overrides = variant(args)
    n, nb = args.rollouts, args.base_rollouts
    subset = subset26()
    jobs: list[tuple] = [
        ("π0", {"default view": ([DEFAULT_VIEW], nb), "subset26": (subset, 2)}),
        ("preset", None, overrides, {"default view": ([DEFAULT_VIEW], nb)}),
    ]
    for view in VIEWS:
        evaluations = {"at θ": ([view], n), "default view": ([DEFAULT_VIEW], n)}
        if not args.skip_subset:
            evaluations["subset26"] = (subset, 2)
        jobs.append(("preset", view, overrides, evaluations))
    arms = run_parallel(jobs, args.workers, pi0_of(args.family))
    base, same = arms[0], arms[1]
    z = two_proportion_z(same["default view"], base["default view"])
    return {"family": args.family, "rollouts": n, "base_rollouts": nb, "epochs": args.epochs,
            "overrides": overrides, "arms": arms, "z_d0_d0": z}  # fmt: skip


#: the five views, those the preset's fine-tune learnt worst first (16, 20, 22, 26, 26 of 30 at θ)
CEILING_ORDER = [VIEWS[4], VIEWS[0], VIEWS[2], VIEWS[1], VIEWS[3]]


def ceiling_run(args: argparse.Namespace) -> dict:
    """BC ``cpu`` from scratch on each view's own 200 demos, evaluated there; merged view by view. A view
    already in the results file is not trained again (delete its entry to measure it anew)."""
    path = RESULTS / "finetune_ceiling.json"
    stored = json.loads(path.read_text()) if path.exists() else {"rollouts": args.rollouts, "views": {}}
    lift_demos(DATA, 200)  # each view's data is drawn from D0's demonstrations
    for view in CEILING_ORDER:
        if view_name(view) in stored["views"]:
            continue
        started = time.perf_counter()
        checkpoint = train("bc", "cpu", [render(view)], WORK / "scratch" / view_name(view), seed=0, progress=False)
        row = {
            "view": view.as_list(),
            "train_minutes": round(checkpoint.meta["train_seconds"] / 60, 1),
            "steps": checkpoint.meta["steps"],
            "reused": checkpoint.reused,
            "wall_minutes_this_run": round((time.perf_counter() - started) / 60, 1),
            "at θ": success(checkpoint.path, [view], args.rollouts, WORK),
        }
        stored["views"][view_name(view)] = row
        stored["machine"] = machine()
        write_json(path, stored)
        update_section("finetune_ceiling", ceiling_markdown(stored))
        print(json.dumps(row), flush=True)
    return stored


def ceiling_markdown(result: dict) -> str:
    preset = json.loads((RESULTS / "finetune.json").read_text())
    tuned = {tuple(a["view"]): a["at θ"] for a in preset["arms"][2:]}
    base = preset["arms"][0]["default view"]
    bar = 0.8 * base["successes"] / base["trials"]
    rows = []
    for row in result["views"].values():
        view = tuple(row["view"])
        scratch, ft = row["at θ"], tuned.get(view)
        rows.append(f"| {view} | {fmt(scratch)} | {fmt(ft)} | {row['train_minutes']:.1f} |")
    return f"""## Fine-tuning: can θ be learnt at all? BC from scratch at each view

BC `cpu` (π0's preset, seed and 30 epochs) trained from scratch on θ's own 200 demos, evaluated at θ
(evaluation seed 0, {result["rollouts"]} rollouts), beside the preset's fine-tune of π0 on D0 ∪ Dθ at θ.
The fine-tune's target at θ is 80% of π0's success at (0, 0): {100 * bar:.0f}% ({fmt(base)} × 0.8).

| θ | from scratch on Dθ, at θ | fine-tune on D0 ∪ Dθ, at θ | training minutes (scratch) |
|---|---|---|---:|
{chr(10).join(rows)}

Reproduce: `.venv/bin/python experiments/finetune/finetune.py --ceiling`
(writes `benchmarks/results/finetune_ceiling.json`).
"""


def _ratios(arm_result: dict) -> str:
    ratios = arm_result["d0_loss"]
    return f"{ratios['valid']:.2f} / {ratios['train']:.2f}"


def probe_markdown(result: dict, command: str) -> str:
    arms = result["arms"]
    base = arms[0]
    rows = []
    for i in range(1, len(arms), 2):
        same, view = arms[i], arms[i + 1]
        rows.append(
            f"| {same['arm']} | {fmt(same['default view'])} | {_ratios(same)} | "
            f"{fmt(view['at θ'])} | {fmt(view['default view'])} | {_ratios(view)} |"
        )
    theta = tuple(result["probe_view"])
    far = "\n".join(
        f"| {a['arm']} | {a['steps']} | {fmt(a['at θ'])} | {fmt(a['default view'])} | {_ratios(a)} |"
        for a in result["far_arms"]
    )
    return f"""## Fine-tuning: the settings probed side by side

π0 = BC `cpu` preset on 200 scripted Lift demos (the capability benchmark's); each arm fine-tunes from
π0 on D0 ∪ D0 and on D0 ∪ Dθ, θ = {theta}; {result["rollouts"]} rollouts per cell on evaluation seed 0
(the same scenes for every arm); success with its 95% Wilson interval; "D0 loss ×" is the
fine-tune's eval-mode loss over π0's on D0's 20 held-out demos / on its 180 training demos (the
held-out one is the forgetting check of `vantage finetune`).

π0: {fmt(base["default view"])} at (0, 0), {fmt(base["at θ"])} at θ.

| arm | D0 ∪ D0: at (0, 0) | D0 loss × held-out / train | D0 ∪ Dθ: at θ | D0 ∪ Dθ: at (0, 0) | D0 loss × |
|---|---|---:|---|---|---:|
{chr(10).join(rows)}

Fine-tune length at a view far from the default, θ = {tuple(result["far_view"])} (the preset's learning-rate settings
otherwise; D0 ∪ Dθ, the same evaluation scenes):

| arm | steps | at θ | at (0, 0) | D0 loss × held-out / train |
|---|---:|---|---|---:|
{far}

Reproduce: `{command}` (writes `benchmarks/results/finetune_probe.json`).
"""


def preset_markdown(result: dict, command: str) -> str:
    arms = result["arms"]
    base, same = arms[0], arms[1]
    settings, n = same["settings"], result["rollouts"]
    rows = [
        f"| {tuple(a['view'])} | {fmt(a['at θ'])} | {fmt(a['default view'])} | {fmt(a.get('subset26'))} |"
        f" {_ratios(a)} |"
        for a in arms[2:]
    ]
    overrides = stored_overrides(result)
    title = (
        "the preset with " + ", ".join(f"{k} {v}" for k, v in overrides.items())
        if overrides
        else "the preset's settings"
    )
    family = result.get("family", "bc")
    heading = title if family == "bc" else f"{family}, {title}"
    return f"""## Fine-tuning: {heading} on five views

`{family}` `cpu` preset fine-tune settings ({FinetuneSettings(**settings).describe()}),
π0 of the capability benchmark (`{family}` `cpu`, 200 scripted Lift demos). Evaluation seed 0, success with its
95% Wilson interval.

- π0 at (0, 0): {fmt(base["default view"])}; over the 26-view subset × 2: {fmt(base["subset26"])}.
- Fine-tune on D0 ∪ D0 at (0, 0): {fmt(same["default view"])} (D0 loss × held-out / train {_ratios(same)});
  two-proportion z against π0: {result["z_d0_d0"]:+.2f}.

| θ | D0 ∪ Dθ at θ ({n}) | at (0, 0) ({n}) | over the 26-view subset × 2 | D0 loss × held-out / train |
|---|---|---|---|---:|
{chr(10).join(rows)}

Reproduce: `{command}` (writes `benchmarks/results/{results_name(overrides, family)}.json`).
"""


def variant(args: argparse.Namespace) -> dict[str, Any]:
    """The fine-tune settings this five-view run changes from the preset's."""
    overrides: dict[str, Any] = {}
    if args.epochs is not None:
        overrides["epochs"] = args.epochs
    if args.base_fraction is not None:
        overrides["base_fraction"] = args.base_fraction
    return overrides


def stored_overrides(result: dict) -> dict[str, Any]:
    if "overrides" in result:
        return result["overrides"]
    return {} if result.get("epochs") is None else {"epochs": result["epochs"]}  # results written before


def results_name(overrides: dict[str, Any], family: str = "bc") -> str:
    parts = ["finetune"] if family == "bc" else ["finetune", family]
    if "epochs" in overrides:
        parts.append(f"epochs{overrides['epochs']}")
    if "base_fraction" in overrides:
        parts.append(f"d0share{overrides['base_fraction']:g}")
    return "_".join(parts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--probe", action="store_true", help="compare the fine-tune settings (ARMS)")
    parser.add_argument("--ceiling", action="store_true", help="BC from scratch at each of the five views")
    parser.add_argument("--rollouts", type=int, default=30)
    parser.add_argument("--base-rollouts", type=int, default=50, help="π0 and D0 ∪ D0 at (0, 0)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--epochs", type=int, help="the five views with this fine-tune length instead of the preset's")
    parser.add_argument("--base-fraction", type=float, help="the five views with this share of D0 in every batch")
    parser.add_argument("--skip-subset", action="store_true", help="no 26-view evaluation of the five fine-tunes")
    parser.add_argument("--family", default="bc", help="the five views with this family's π0 and fine-tune preset")
    args = parser.parse_args()
    if args.family != "bc" and (args.probe or args.ceiling):
        raise SystemExit("--family: the probe and the ceiling are BC's; drop --probe/--ceiling or --family")
    try:
        get_family(args.family)
    except VantageError as exc:
        raise SystemExit(f"error: {exc}") from None
    if args.ceiling:  # from scratch: no π0 involved
        ceiling_run(args)
        return
    d0 = lift_default_dataset(DATA, 200)
    # the capability benchmark's π0 (found by key, trained here if missing)
    train(args.family, "cpu", [d0], pi0_of(args.family), seed=0, progress=False)
    result = probe(args) if args.probe else preset_run(args)
    result["machine"] = machine()
    command = reproduce_command("finetune.py", parser, args)
    name = "finetune_probe" if args.probe else results_name(variant(args), args.family)
    write_json(RESULTS / f"{name}.json", result)
    markdown = (probe_markdown if args.probe else preset_markdown)(result, command)
    update_section(name, markdown)
    print(markdown)


if __name__ == "__main__":
    main()
