"""What a LeRobot round trip costs: Vantage HDF5 → LeRobot v3.0 folder → Vantage HDF5, per image format.

For each arm (PNG frames in the parquet, or H.264 at several CRF values) the script exports a rendered
dataset, imports it back, checks that every non-image array is identical, and measures the frames'
error (mean and 99th percentile of the absolute difference, grey levels 0–255), the folder's size and
the export / import times.

    .venv/bin/python benchmarks/lerobot_roundtrip.py [--dataset data/lift200/view_0_0.hdf5] [--demos 50]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from _report import ROOT, machine, publish
from vantage.data.hdf5 import demo_names
from vantage.data.lerobot import export_lerobot, import_lerobot


def _subset(source: Path, demos: int, out: Path) -> Path:
    """The first ``demos`` demos of ``source`` (a copy; masks say train)."""
    with h5py.File(source) as src, h5py.File(out, "w") as dst:
        data = dst.create_group("data")
        for key, value in src["data"].attrs.items():
            data.attrs[key] = value
        for name in demo_names(src)[:demos]:
            src.copy(src["data"][name], data, name=name)
    return out


def _folder_mb(path: Path) -> float:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) / 1e6


def measure(dataset: Path, images: str, crf: int | None, work: Path) -> dict:
    folder, back = work / f"lr_{images}_{crf}", work / f"back_{images}_{crf}.hdf5"
    started = time.perf_counter()
    export_lerobot(dataset, folder, images=images, **({"crf": crf} if crf is not None else {}))
    exported = time.perf_counter()
    import_lerobot(folder, back)
    imported = time.perf_counter()
    errors, identical = [], True
    with h5py.File(dataset) as a, h5py.File(back) as b:
        for name in demo_names(a):
            for key in ("actions", "states", "rewards", "dones"):
                identical &= bool(np.array_equal(a["data"][name][key][()], b["data"][name][key][()]))
            for key in a["data"][name]["obs"]:
                x, y = a["data"][name]["obs"][key][()], b["data"][name]["obs"][key][()]
                if key.endswith("_image"):
                    errors.append(np.abs(x.astype(np.int16) - y.astype(np.int16)).reshape(-1))
                else:
                    identical &= bool(np.array_equal(x, y))
    error = np.concatenate(errors)
    result = {
        "images": images,
        "crf": crf,
        "mean_abs_error": round(float(error.mean()), 3),
        "p99_abs_error": float(np.percentile(error, 99)),
        "max_abs_error": int(error.max()),
        "folder_mb": round(_folder_mb(folder), 2),
        "export_s": round(exported - started, 1),
        "import_s": round(imported - exported, 1),
        "other_arrays_identical": identical,
    }
    shutil.rmtree(folder)
    back.unlink()
    return result


def markdown(result: dict, command: str) -> str:
    lines = [
        "## Data: LeRobot round trip",
        "",
        f"`{result['dataset']}` ({result['demos']} demos, {result['frames']} frames of {result['size']} px, "
        f"{result['hdf5_mb']} MB as HDF5), exported to a LeRobot v3.0 folder and imported back, "
        "one process on a shared core. Errors are absolute differences of the frames in grey levels "
        "(0–255); every other array (actions, simulator states, rewards, dones, low-dim observations) "
        "is compared for equality.",
        "",
        "| frames as | CRF | mean error | 99th pct | max | folder MB | export s | import s | other arrays |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for arm in result["arms"]:
        kind = "PNG in parquet" if arm["images"] == "png" else "H.264 MP4"
        crf = "–" if arm["crf"] is None else arm["crf"]
        lines.append(
            f"| {kind} | {crf}"
            f" | {arm['mean_abs_error']:.2f} | {arm['p99_abs_error']:g} | {arm['max_abs_error']} | {arm['folder_mb']}"
            f" | {arm['export_s']} | {arm['import_s']} | {'identical' if arm['other_arrays_identical'] else 'DIFFER'} |"
        )
    lines += [
        "",
        "H.264 stores colour at half resolution (yuv420p, what LeRobot's decoders expect), so a sharp "
        "colour edge keeps a few large errors at any CRF; the mean falls with the CRF. `vantage dataset "
        "export` uses CRF 10; `--images png` is lossless.",
        "",
        f"Reproduce: `{command}`.",
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", default="data/lift200/view_0_0.hdf5")
    parser.add_argument("--demos", type=int, default=50, help="the first N demos of the dataset")
    parser.add_argument("--crfs", default="0,10,18,23")
    args = parser.parse_args()
    source = ROOT / args.dataset
    if not source.is_file():
        raise SystemExit(f"{source}: missing: make it with python experiments/run.py policies (or give --dataset)")
    with tempfile.TemporaryDirectory(prefix="lerobot-bench-", dir=ROOT / "runs") as tmp:
        work = Path(tmp)
        dataset = _subset(source, args.demos, work / "subset.hdf5")
        with h5py.File(dataset) as f:
            names = demo_names(f)
            frames = sum(f["data"][n]["actions"].shape[0] for n in names)
            size = int(f["data"][names[0]]["obs/agentview_image"].shape[1])
        arms = [measure(dataset, "png", None, work)]
        arms += [measure(dataset, "video", int(crf), work) for crf in args.crfs.split(",")]
        result = {
            "dataset": args.dataset,
            "demos": len(names),
            "frames": int(frames),
            "size": size,
            "hdf5_mb": round(dataset.stat().st_size / 1e6, 2),
            "arms": arms,
            "machine": machine(),
        }
    publish("lerobot_roundtrip", "lerobot_roundtrip.py", result, markdown, parser, args)


if __name__ == "__main__":
    main()
