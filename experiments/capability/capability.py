"""Can each family solve the task? π0 of every family (``cpu`` preset) on 200 scripted Lift demos at (0, 0).

For each family in ``--families``: train π0 on the capability dataset (the one ``policies.py`` and
``finetune.py`` use: collection seed 0, rendered at (0, 0), 84 × 84), then evaluate ``--rollouts``
seeded rollouts at (0, 0) and 2 rollouts at each view of the 26-view subset of grid67 the Lift
comparison uses (its Base column). π0s are found again by key and every evaluation is its own file,
so a stopped run resumes; families run one after another, and each finished family is merged into
``benchmarks/results/capability.json`` and its table in docs/benchmarks/policies.md at once.

    .venv/bin/python experiments/capability/capability.py --families diffusion,act [--rollouts 50]

A probe changes the preset: ``--set learning_rate=1e-3 --set epochs=30 --label "lr 1e-3, 30 epochs"``
trains its own π0 (``runs/capability/<family>-<label>``) and goes into the "tried" table, not the main one.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "finetune"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "policies"))
from _report import RESULTS, merge_result, update_section
from finetune import DATA, OTHER_PI0S, fmt, pi0_of, subset26, success
from finetune import WORK as EVALUATED  # evaluations are keyed by the policy: BC's π0 is evaluated there
from policies import lift_default_dataset
from vantage.cli.pairs import key_values
from vantage.errors import VantageError
from vantage.policies import BUILT_IN_FAMILIES, get_family
from vantage.training import train
from vantage.viewpoints import DEFAULT_VIEW

WORK = OTHER_PI0S
TARGET = 0.8


def label_slug(label: str) -> str:
    """A preset change's label as a folder-name part (``"lr 1e-3, 30 epochs"`` → ``lr_1e_3_30_epochs``)."""
    return re.sub(r"[^A-Za-z0-9.]+", "_", label).strip("_")


def pi0_folder(name: str, label: str | None = None):
    if label:
        return WORK / f"{name}-{label_slug(label)}"
    return pi0_of(name)  # BC's π0 is the fine-tune benchmark's


def family_capability(name: str, rollouts: int, overrides: dict[str, Any], label: str | None) -> dict:
    d0 = lift_default_dataset(DATA, 200)
    started = time.perf_counter()
    checkpoint = train(name, "cpu", [d0], pi0_folder(name, label), overrides=overrides, seed=0, progress=False)
    wall = time.perf_counter() - started
    meta = checkpoint.meta
    config = get_family(name).config("cpu", overrides)
    shown = {"epochs", "learning_rate", *overrides}
    return {
        "family": name,
        "preset": "cpu",
        "overrides": overrides,
        "label": label,
        "settings": {k: v for k, v in config.model_dump(mode="json").items() if k in shown},
        "steps": meta["steps"],
        "train_minutes": round(meta["train_seconds"] / 60, 1),
        "samples_per_s": meta["samples_per_s"],
        "final_loss": meta["final_loss"],
        "reused": checkpoint.reused,
        "wall_minutes_this_run": round(wall / 60, 1),
        "default view": success(checkpoint.path, [DEFAULT_VIEW], rollouts, EVALUATED),
        "subset26": success(checkpoint.path, subset26(), 2, EVALUATED),
    }


def parse_overrides(pairs: list[str]) -> dict[str, Any]:
    """``key=value`` pairs, each value read as YAML (``1e-3`` a float, ``[64, 128]`` a list)."""
    try:
        return key_values(pairs, "--set")
    except VantageError as exc:
        raise SystemExit(str(exc)) from None


def add_preset_change(parser: argparse.ArgumentParser) -> None:
    """``--set key=value`` (repeated) changes the ``cpu`` preset; ``--label`` names the change."""
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="change the cpu preset")
    parser.add_argument("--label", help="the change's name in the results (needed with --set)")


def preset_change(args: argparse.Namespace) -> dict[str, Any]:
    """The overrides of ``--set``; a change without a ``--label`` is refused in one line."""
    overrides = parse_overrides(args.set)
    if overrides and not args.label:
        raise SystemExit('--set needs --label, the change\'s name in the results, e.g. --label "lr 1e-3"')
    return overrides


def tried_markdown(probes: dict[str, dict]) -> str:
    """The probes: each family's preset changes with what they measured."""
    if not probes:
        return ""
    rows = [
        f"| `{r['family']}` | {r['label']} | {r['steps']} | {r['train_minutes']:.1f} | {fmt(r['default view'])} |"
        f" {fmt(r['subset26'])} |"
        for r in sorted(probes.values(), key=lambda r: (r["family"], r["label"]))
    ]
    return f"""
Tried on the way (the `cpu` preset with the changes shown, same data, seeds and evaluation; the
command of each is `capability.py --families F --set key=value … --label "…"`):

| family | change to the `cpu` preset | steps | training minutes | at (0, 0) | over the 26 views × 2 |
|---|---|---:|---:|---|---|
{chr(10).join(rows)}
"""


def markdown(results: dict[str, dict], probes: dict[str, dict], command: str) -> str:
    rows = []
    for name in BUILT_IN_FAMILIES:
        if name not in results:
            rows.append(f"| `{name}` | – | – | – | not measured yet | – |")
            continue
        r = results[name]
        rate = r["default view"]["successes"] / r["default view"]["trials"]
        mark = "" if rate >= TARGET else " (below the 80% target)"
        rows.append(
            f"| `{name}` | {r['preset']} ({r['steps']} steps) | {r['train_minutes']:.1f} | {r['samples_per_s']:.0f} |"
            f" {fmt(r['default view'])}{mark} | {fmt(r['subset26'])} |"
        )
    return f"""## Policies: every family on Lift

π0 of each family with its `cpu` preset, trained on 200 scripted Lift demonstrations rendered at (0, 0)
(84 × 84, one torch thread, 2 shared cores), evaluated on evaluation seed 0 (never a demonstration's
scene): 50 rollouts at (0, 0), and 2 at each view of the 26-view subset of grid67 the Lift comparison
uses (its Base column). Success with its 95% Wilson interval; target ≥ 80% at (0, 0).

The 26 views × 2 meet the same two scenes at every view (common random numbers), so a policy that
ignores the camera and solves one of those two scenes scores about 50% there; read that column with
the default view's.

| family | preset | training minutes | samples/s | at (0, 0) | over the 26 views × 2 |
|---|---|---:|---:|---|---|
{chr(10).join(rows)}

{tried_markdown(probes)}
Reproduce: `{command}` (merges into `benchmarks/results/capability.json`).
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", default=",".join(BUILT_IN_FAMILIES))
    parser.add_argument("--rollouts", type=int, default=50)
    add_preset_change(parser)
    args = parser.parse_args()
    overrides = preset_change(args)
    path = RESULTS / "capability.json"
    for name in args.families.split(","):
        try:  # an unknown name or key is a one-line error before any work
            get_family(name).config("cpu", overrides)
        except VantageError as exc:
            raise SystemExit(f"error: {exc}") from None
    for name in args.families.split(","):
        measured = family_capability(name, args.rollouts, overrides, args.label)
        measured["command"] = " ".join(
            [
                ".venv/bin/python experiments/capability/capability.py",
                f"--families {name}",
                f"--rollouts {args.rollouts}",
            ]
            + [f"--set {pair}" for pair in args.set]
            + ([f'--label "{args.label}"'] if args.label else [])
        )
        group, key = ("probes", f"{name}: {args.label}") if args.label else ("families", name)
        stored = merge_result(path, group, key, measured)
        command = ".venv/bin/python experiments/capability/capability.py"  # every family, the cpu presets
        update_section("capability", markdown(stored.get("families", {}), stored.get("probes", {}), command))
        print(json.dumps(measured), flush=True)


if __name__ == "__main__":
    main()
