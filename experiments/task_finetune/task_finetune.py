"""How long must a task π0's fine-tune on D0 ∪ Dθ be? The preset's 3 epochs against fewer, at one far view.

A Table 1 landscape fine-tunes π0 once per candidate mount, and on PickPlaceCan and NutAssemblySquare
that fine-tune is most of a candidate's cost (3 epochs of D0 ∪ Dθ with a 400-demo D0 is about 10k
ACT steps, 40 minutes on a core). Lift's ACT fine-tunes met every target with 1 epoch; this measures
whether that holds on the task a table is about to be recorded for, before its config is set:

* π0 (``--pi0``, a task π0 that ``task_pi0.py`` trained: its D0 is the file it was trained on) at θ
  and at the default view, ``--rollouts`` each;
* for each of ``--epochs`` (default ``1,3``), π0 fine-tuned with the family's ``cpu`` fine-tune preset
  and that many epochs on D0 ∪ Dθ, where Dθ is the first ``--per-view`` demonstrations re-rendered
  at θ (``faces50``, 84 px: what a Table 1 config's ``demos.per_view`` renders), evaluated at θ and
  at the default view with the same scenes (evaluation seed 0);
* with ``--base-fraction F``, every fine-tune draws that share of each batch from D0 instead of the
  share by size (400 D0 demos beside 200 of Dθ: 2/3), the lever of how much of a step sees θ.

Every step is found again on a rerun (the render by file, each fine-tune by key, each evaluation by
file), so a stopped command, started again, goes on where it stopped; each arm is merged into
``benchmarks/results/task_finetune.json`` and its table in docs/benchmarks/fine-tuning.md as soon as it is measured.

    .venv/bin/python experiments/task_finetune/task_finetune.py --pi0 checkpoints/can400_act_cpu_16epochs \\
        [--view -51.43,0] [--per-view 200] [--epochs 1,3] [--base-fraction 0.25] [--rollouts 30]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "finetune"))
from _report import RESULTS, ROOT, merge_result, update_section
from finetune import fmt, success
from vantage.data.render import render_dataset
from vantage.errors import VantageError
from vantage.fileio import file_digest
from vantage.pipeline.artifacts import content_key, view_name
from vantage.sim.tasks import get_task
from vantage.training import read_checkpoint
from vantage.training.finetune import finetune
from vantage.viewpoints import DEFAULT_VIEW, Viewpoint

WORK = ROOT / "runs" / "task_finetune"
RESULT = RESULTS / "task_finetune.json"


def trained_on(pi0: Path) -> Path:
    """π0's D0: the one default-view file it was trained on, found under ``data/`` by its digest."""
    meta = read_checkpoint(pi0).meta
    if meta.get("base") is not None:
        raise VantageError(f"{pi0}: a fine-tune: give π0 itself")
    files = meta["datasets"]
    if len(files) != 1:
        raise VantageError(f"{pi0}: trained on {len(files)} files: give a π0 trained on its D0 alone")
    for candidate in sorted((ROOT / "data").glob(f"*/{files[0]['name']}")):
        if file_digest(candidate) == files[0]["sha256"]:
            return candidate
    raise VantageError(f"{pi0}: its D0 ({files[0]['name']}) is not under data/: run its task_pi0.py command first")


def view_data(d0: Path, view: Viewpoint, per_view: int) -> Path:
    """Dθ: the first ``per_view`` demonstrations of D0's collection re-rendered at ``view`` (faces50, 84 px)."""
    out = d0.parent / f"{view_name(view)}-first{per_view}.hdf5"
    return render_dataset(d0.parent / "demos.hdf5", view, out, workers=1, progress=False, demos=per_view).path


def finetune_overrides(epochs: int, base_fraction: float | None) -> dict[str, Any]:
    """The arm's changes to the family's ``cpu`` fine-tune preset."""
    return {"epochs": epochs} | ({} if base_fraction is None else {"base_fraction": base_fraction})


def arm(pi0: Path, task: str, d0: Path, view: Viewpoint, per_view: int, epochs: int | None, rollouts: int,
        base_fraction: float | None = None) -> dict:  # fmt: skip
    """π0 itself (``epochs`` None) or its fine-tune of ``epochs`` on D0 ∪ Dθ, evaluated at θ and (0, 0)."""
    result: dict[str, Any] = {"view": view.as_list(), "per_view": per_view, "epochs": epochs}
    policy = pi0
    if epochs is not None:
        overrides = finetune_overrides(epochs, base_fraction)
        # the key of an arm at the share by size is the one it had before the share could be set
        extra = [] if base_fraction is None else [base_fraction]
        folder = WORK / "ft" / content_key(read_checkpoint(pi0).key, view.as_list(), per_view, epochs, *extra)
        started = time.perf_counter()
        tuned = finetune(pi0, [d0, view_data(d0, view, per_view)], folder, seed=0, overrides=overrides,
                         progress=False)  # fmt: skip
        result["base_fraction"] = base_fraction
        policy = tuned.path
        meta = tuned.meta
        result.update(steps=meta["steps"], d0_loss_ratio=round(meta["d0_loss"]["ratio"], 3))
        result["finetune_minutes"] = None if tuned.reused else round((time.perf_counter() - started) / 60, 1)
        result["finetune_seconds_recorded"] = meta.get("train_seconds")
    for label, where in (("at θ", view), ("at (0, 0)", DEFAULT_VIEW)):
        result[label] = success(policy, [where], rollouts, WORK, task=task, envs=8)
    return result


def arm_name(pi0: Path, view: Viewpoint, per_view: int, epochs: int | None, base_fraction: float | None = None) -> str:
    what = "π0" if epochs is None else f"D0 ∪ Dθ, {epochs} epochs"
    share = "" if epochs is None or base_fraction is None else f", D0 share {base_fraction:g}"
    return f"{read_checkpoint(pi0).key} {view.as_list()} first {per_view}: {what}{share}"


def arm_order(r: dict) -> tuple:
    """Table order: by π0, view, length, then D0's share (by size first)."""
    return r["pi0"], r["view"], r["epochs"] or 0, -1 if r.get("base_fraction") is None else r["base_fraction"]


def markdown(stored: dict) -> str:
    rows = []
    for r in sorted(stored["arms"].values(), key=arm_order):
        what = "π0" if r["epochs"] is None else f"{r['epochs']}"
        fraction = r.get("base_fraction")
        share = "—" if r["epochs"] is None else "by size" if fraction is None else f"{fraction:g}"
        steps = r.get("steps", "—")
        minutes = r.get("finetune_seconds_recorded")
        minutes = "—" if minutes is None else f"{minutes / 60:.1f}"
        ratio = r.get("d0_loss_ratio", "—")
        rows.append(
            f"| {r['task']} | `{r['pi0']}` | {tuple(r['view'])} | {r['per_view']} | {what} | {share} | {steps} |"
            f" {minutes} | {ratio} | {fmt(r['at θ'])} | {fmt(r['at (0, 0)'])} |"
        )
    return f"""## Fine-tuning: how long on a task π0? Epochs of D0 ∪ Dθ at one far view

π0 of `experiments/task_pi0/task_pi0.py` (its D0: the default view, 84 px, `faces50`); each fine-tune uses the
family's `cpu` fine-tune preset with the epochs shown, on D0 ∪ Dθ where Dθ is the first "Dθ demos"
demonstrations re-rendered at θ; one torch thread. "D0 share": the share of each batch drawn from D0
(by size: D0's samples over D0 ∪ Dθ's). Evaluated at θ and at (0, 0) on evaluation seed 0, the same
scenes for every row; success with its 95% Wilson interval. "D0 loss ratio": the fine-tune's loss on
D0's held-out demos over π0's (the forgetting check).

| task | π0 | θ | Dθ demos | epochs | D0 share | steps | fine-tune minutes | D0 loss ratio | at θ | at (0, 0) |
|---|---|---|---:|---|---|---:|---:|---:|---|---|
{chr(10).join(rows)}

Reproduce: `.venv/bin/python experiments/task_finetune/task_finetune.py --pi0 PI0 --task TASK [--view H,V]
[--per-view N] [--epochs 1,3] [--base-fraction F] [--rollouts 30]` (merges into
`benchmarks/results/task_finetune.json`).
"""


def positive_ints(text: str, flag: str) -> list[int]:
    try:
        values = [int(part) for part in text.split(",")]
    except ValueError:
        raise SystemExit(f"error: {flag} {text}: give comma-separated counts, for example 1,3") from None
    if min(values) < 1:
        raise SystemExit(f"error: {flag} {text}: every count must be ≥ 1")
    return values


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pi0", type=Path, required=True, help="a task π0 folder (experiments/task_pi0/task_pi0.py's)")
    parser.add_argument("--task", required=True, help="the task π0 was trained on")
    parser.add_argument("--view", default="-51.43,0", metavar="H,V", help="θ: azimuth, elevation in degrees")
    parser.add_argument("--per-view", type=int, default=200, metavar="N", help="demonstrations in Dθ")
    parser.add_argument("--epochs", default="1,3", metavar="E,…", help="fine-tune lengths to compare")
    parser.add_argument("--base-fraction", type=float, metavar="F", help="D0's share of each batch (default: by size)")
    parser.add_argument("--rollouts", type=int, default=30)
    args = parser.parse_args()
    epochs = positive_ints(args.epochs, "--epochs")
    if args.base_fraction is not None and not 0 <= args.base_fraction < 1:
        raise SystemExit(f"error: --base-fraction {args.base_fraction}: give D0's share of a batch, 0 ≤ F < 1")
    try:
        view = Viewpoint.parse(args.view)
    except VantageError as exc:
        raise SystemExit(f"error: --view {args.view}: {exc}") from None
    if args.per_view < 1 or args.rollouts < 1:
        raise SystemExit("error: --per-view and --rollouts must be ≥ 1")
    try:
        get_task(args.task)
        d0 = trained_on(args.pi0)
    except VantageError as exc:
        raise SystemExit(f"error: {exc}") from None
    for length in [None, *epochs]:
        measured = arm(args.pi0, args.task, d0, view, args.per_view, length, args.rollouts, args.base_fraction)
        measured.update(task=args.task, pi0=str(args.pi0))
        name = arm_name(args.pi0, view, args.per_view, length, args.base_fraction)
        stored = merge_result(RESULT, "arms", name, measured)
        update_section("task_finetune", markdown(stored))
        print(json.dumps(measured), flush=True)


if __name__ == "__main__":
    main()
