"""What checkpoints act on, without a rollout: their reliance on image and camera, and how loud a ray map is.

For each checkpoint, its reliance on its image (and, camera-aware, on its camera) on a dataset's frames
(:mod:`vantage.training.reliance`, as ``vantage checkpoint check`` reports it; the camera's needs a file whose
demos have several cameras, e.g. a camera plan's), and for a camera-aware one (``camera: plucker``) the first
convolution's weights on the ray map's six channels against those on the image's three (root mean square).

    .venv/bin/python experiments/camera_input/map_reliance.py CKPT [CKPT …] --data plan.hdf5 [--json out.json]
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from vantage.fileio import write_json
from vantage.training import load_policy
from vantage.training.reliance import reliance_of


def ray_map_weights(state: Any) -> torch.Tensor | None:
    """The weights (out, 9, k, k) of the convolution that takes the image with its ray map stacked on, in a
    policy's state (nested mappings of tensors; one module reached by two names counted once); None for a
    camera-blind policy."""
    found: dict[int, torch.Tensor] = {}

    def walk(node: Any) -> None:
        if isinstance(node, Mapping):
            for value in node.values():
                walk(value)
        elif torch.is_tensor(node) and node.dim() == 4 and node.shape[1] == 9:
            found[node.data_ptr()] = node

    walk(state)
    if len(found) > 1:
        raise SystemExit(f"found {len(found)} convolutions taking 9 channels: which one takes the ray map?")
    return next(iter(found.values()), None)


def map_weight_ratio(weight: torch.Tensor | None) -> float | None:
    """RMS of the weights on the ray map's channels over the RMS of those on the image's (None: no map)."""
    if weight is None:
        return None
    w = weight.detach().float()
    return float(w[:, 3:].pow(2).mean().sqrt() / w[:, :3].pow(2).mean().sqrt())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", help="checkpoint folders")
    parser.add_argument("--data", type=Path, required=True, help="a rendered dataset with camera records")
    parser.add_argument("--frames", type=int, default=64, help="frames drawn from it (default 64)")
    parser.add_argument("--json", type=Path, help="also write the numbers here")
    args = parser.parse_args()
    rows = []
    for path in args.checkpoints:
        policy, _ = load_policy(path)
        row = {"checkpoint": path, "map_weight_ratio": map_weight_ratio(ray_map_weights(policy.state_dict()))}
        row.update({f"reliance_{r.key}": r.ratio for r in reliance_of(policy, args.data, args.frames)})
        print(", ".join(f"{k} {v:.4f}" if isinstance(v, float) else f"{k} {v}" for k, v in row.items()))
        rows.append(row)
    if args.json:
        write_json(args.json, rows)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
