"""Does a family reproduce its own demonstrations? Train on a few demos, start from their initial states.

The contract test's memorization check, measured: for each family, π0 with ``--preset`` trained
for each of ``--steps`` on the first ``--demos`` scripted Lift demonstrations (collection seed 0)
rendered at (0, 0) and ``--size`` px, then run from each demonstration's own initial state
(``success_from_demo_starts``). ``--samplers`` evaluates the same Diffusion Policy weights with
each reverse-diffusion sampler. Results merge into ``benchmarks/results/memorize.json`` (one row
per setting) and its table in docs/benchmarks/policies.md; checkpoints are found again by key under runs/memorize.

    .venv/bin/python experiments/memorize/memorize.py --families act,diffusion --steps 1000
    .venv/bin/python experiments/memorize/memorize.py --families diffusion --preset cpu --demos 10 --size 84 \\
        --steps 1500 --samplers ddpm,ddim
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))  # _report.py
from _report import RESULTS, ROOT, machine, reproduce_command, update_section
from vantage.data.collect import collect_demos
from vantage.data.render import render_dataset
from vantage.evaluation import success_from_demo_starts
from vantage.fileio import write_json
from vantage.pipeline.artifacts import content_key
from vantage.policies import get_family
from vantage.training import load_policy, train
from vantage.viewpoints import DEFAULT_VIEW

WORK = ROOT / "runs" / "memorize"


def dataset(demos: int, size: int):
    folder = WORK / f"lift{demos}"
    raw = folder / "demos.hdf5"
    if not raw.exists():
        collect_demos("Lift", demos, 0, raw, workers=1, progress=False)
    return render_dataset(
        raw, DEFAULT_VIEW, folder / f"view_0_0_{size}.hdf5", size=size, profile="full", workers=1, progress=False
    ).path


def measure(name: str, preset: str, steps: int, overrides: dict, data, samplers: list[str]) -> list[dict]:
    settings = {"steps": steps, **overrides}
    folder = WORK / "runs" / content_key(name, preset, settings, data.name)
    started = time.perf_counter()
    checkpoint = train(name, preset, [data], folder, seed=0, overrides=settings, progress=False)
    minutes = (time.perf_counter() - started) / 60
    base, _ = load_policy(checkpoint.path)
    rows = []
    for sampler in samplers or [None]:
        policy = base
        if sampler is not None:  # the same weights, another reverse-diffusion sampler
            config = base.config.model_copy(update={"sampler": sampler})
            policy = get_family(name).policy_class(config, base.spec)
            policy.load_state_dict(base.state_dict())
        wins = success_from_demo_starts(policy, data, "Lift", DEFAULT_VIEW)
        rows.append({
            "family": name, "preset": preset, "data": f"{data.parent.name}/{data.name}", "overrides": settings,
            "sampler": sampler,
            "successes": sum(wins), "starts": len(wins), "final_loss": checkpoint.meta["final_loss"],
            "train_minutes": None if checkpoint.reused else round(minutes, 1),
        })  # fmt: skip
    return rows


def moved(command: str) -> str:
    """A row's command naming this script where it lives now (rows recorded before the move name benchmarks/)."""
    here = Path(__file__).resolve()
    return command.replace(f"benchmarks/{here.name}", here.relative_to(ROOT).as_posix())


def markdown(rows: list[dict]) -> str:
    lines = [
        f"| `{r['family']}` | {r['preset']} | {r['data']} | {json.dumps(r['overrides'])} | {r['sampler'] or '–'} |"
        f" {r['final_loss']:.3f} | {r['successes']}/{r['starts']} |"
        for r in rows
    ]
    return f"""## Policies: memorizing their own demonstrations

Each family trained on the first few scripted Lift demonstrations (collection seed 0, rendered at (0, 0);
data `liftN/view_0_0_S.hdf5`: N demos at S px)
and started from those demonstrations' own initial states, at (0, 0), for twice the longest demo's
length: a policy whose normalization or action path is broken fails here however low its loss.

| family | preset | data | settings | sampler | final loss | successes / starts |
|---|---|---|---|---|---:|---:|
{chr(10).join(lines)}

Reproduce (each command adds its rows to `benchmarks/results/memorize.json`):

{chr(10).join(f"- `{c}`" for c in dict.fromkeys(moved(r["command"]) for r in rows))}
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--families", default="act,diffusion")
    parser.add_argument("--preset", default="tiny")
    parser.add_argument("--demos", type=int, default=3)
    parser.add_argument("--size", type=int, default=48)
    parser.add_argument("--steps", default="1000", help="comma-separated step counts")
    parser.add_argument("--overrides", default="{}", help="JSON config overrides for every family")
    parser.add_argument("--samplers", default="", help="Diffusion Policy only: e.g. ddpm,ddim")
    args = parser.parse_args()
    data = dataset(args.demos, args.size)
    path = RESULTS / "memorize.json"
    stored = json.loads(path.read_text()) if path.exists() else {"rows": []}
    samplers = [s for s in args.samplers.split(",") if s]
    command = reproduce_command("memorize.py", parser, args).replace(
        f"--overrides {args.overrides}", f"--overrides {shlex.quote(args.overrides)}"
    )
    for name in args.families.split(","):
        for steps in map(int, args.steps.split(",")):
            for row in measure(name, args.preset, steps, json.loads(args.overrides), data, samplers):
                row["command"] = command
                same = {k: row[k] for k in ("family", "preset", "data", "overrides", "sampler")}
                stored["rows"] = [r for r in stored["rows"] if {k: r[k] for k in same} != same] + [row]
                print(json.dumps(row), flush=True)
    stored["machine"] = machine()
    write_json(path, stored)
    update_section("memorize", markdown(stored["rows"]))


if __name__ == "__main__":
    main()
