"""Does an image encoder trained from scratch stay alive? A short training and its image reliance.

Trains one policy from scratch (``vantage.training.train``, the family's ``cpu`` preset with ``--steps`` and
``--lr``) on D0 alone or on D0 plus the Lift table's four views (the files the camera-input run rendered in
``--run``), then measures on D0's frames how far its actions move when its image is another frame's
(:mod:`vantage.training.reliance`: 0 is a dead encoder). Each probe is appended to ``--json``.

    .venv/bin/python experiments/camera_input/encoder_probe.py --run runs/camera_input --data views4 \\
        --family bc --lr 1e-3 --steps 1500 --seed 0 --json experiments/camera_input/encoder_probe.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from vantage.fileio import write_json
from vantage.training import load_policy, train
from vantage.training.reliance import reliance_of

VIEWS4 = ("77.14_m30", "m25.71_0", "m77.14_m30", "25.71_0")
SETTINGS = ("family", "data", "learning_rate", "steps", "seed")


def probe_files(run: Path, data: str) -> list[Path]:
    """D0 (the default view's file) and, for ``views4``, the four views' first-50 files of the run."""
    folders = {p.parent for p in run.glob("data/*/view_0_0.hdf5")}
    if len(folders) != 1:
        raise SystemExit(f"{run}: {len(folders)} rendered D0 files: give the camera-input run folder")
    (folder,) = folders
    d0 = folder / "view_0_0.hdf5"
    return [d0] if data == "d0" else [d0, *sorted(folder / f"view_{v}_first50.hdf5" for v in VIEWS4)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", type=Path, required=True, help="the camera-input run folder (its rendered views)")
    parser.add_argument("--data", choices=("d0", "views4"), required=True)
    parser.add_argument("--family", default="bc")
    parser.add_argument("--lr", type=float, required=True)
    parser.add_argument("--steps", type=int, required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, required=True, help="results file, appended to")
    args = parser.parse_args()
    files = probe_files(args.run, args.data)
    name = f"{args.family}_{args.data}_lr{args.lr:g}_{args.steps}_seed{args.seed}"
    out = args.run / "probes" / name
    ckpt = train(args.family, "cpu", files, out, seed=args.seed, progress=True,
                 overrides={"steps": args.steps, "learning_rate": args.lr})  # fmt: skip
    policy, _ = load_policy(out)
    image = reliance_of(policy, files[0])[0]
    row = {"family": args.family, "data": args.data, "learning_rate": args.lr, "steps": args.steps,
           "seed": args.seed, "image_reliance": image.ratio, "final_loss": ckpt.meta["final_loss"]}  # fmt: skip
    rows = json.loads(args.json.read_text()) if args.json.exists() else []
    same = [r for r in rows if all(r[k] == row[k] for k in SETTINGS)]  # a probe run again replaces its row
    write_json(args.json, [r for r in rows if r not in same] + [row])
    print(json.dumps(row))


if __name__ == "__main__":
    main()
