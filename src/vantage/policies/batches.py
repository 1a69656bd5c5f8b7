"""Training batches for every family, from robomimic's own ``SequenceDataset``.

Several datasets (D0 and one or more Dθ) are concatenated without copying; each is checked
for the policy's observation keys first, so a missing image key is a one-line error.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import h5py
import torch
from torch.utils.data import ConcatDataset, DataLoader, Dataset, WeightedRandomSampler

from vantage.data.hdf5 import demo_names, low_dim_keys_of, open_dataset, read_mask, render_profile_of, validate
from vantage.errors import VantageError
from vantage.policies.base import ObsSpec


@contextlib.contextmanager
def quiet_stdout():
    """Silence robomimic's prints (stdout only; warnings and errors still show)."""
    with open(os.devnull, "w") as sink, contextlib.redirect_stdout(sink):
        yield


def init_robomimic_obs(spec: ObsSpec) -> None:
    """Tell robomimic which keys are images and which low-dim (it keeps this in module state)."""
    import robomimic.utils.obs_utils as ObsUtils

    low_dim = [*spec.low_dim_keys, *(spec.obs_keys[len(spec.file_keys) :])]  # and the camera pose, if read
    ObsUtils.initialize_obs_utils_with_obs_specs({"obs": {"low_dim": low_dim, "rgb": [spec.image_key]}})


def spec_of_dataset(path: str | os.PathLike[str], image_key: str = "agentview_image") -> ObsSpec:
    """The observation spec a dataset supports (image size, low-dim sizes, action size)."""
    base = ObsSpec(image_key=image_key)
    with open_dataset(path) as f:
        validate(f, path, states=False)
        demo = f["data"][demo_names(f)[0]]
        obs = demo.get("obs", {})
        if image_key not in obs:
            raise VantageError(f"{path}: no obs/{image_key}: render the dataset at a view first (`vantage render`)")
        size = int(obs[image_key].shape[1])
        keys = low_dim_keys_of(f) or base.low_dim_keys
        missing = [key for key in keys if key not in obs]
        if missing:
            raise VantageError(f"{path}: no obs/{missing[0]}: record demos with `vantage demos`")
        low_dim = tuple((key, int(obs[key].shape[1])) for key in keys)
        return ObsSpec(image_key, size, low_dim, int(demo["actions"].shape[1]), render_profile_of(f))


def policy_spec(path: str | os.PathLike[str], camera: str = "none") -> ObsSpec:
    """The spec of a policy trained on ``path`` that takes the camera as ``camera`` (none or plucker):
    the dataset's, with its cameras' field of view where the camera is an input."""
    spec = spec_of_dataset(path)
    if camera == "none":
        return spec
    from vantage.policies.camera_input import dataset_camera_poses

    _, fovy = dataset_camera_poses(path)
    return replace(spec, camera=camera, camera_fovy=fovy)


def check_compatible(path: str | os.PathLike[str], spec: ObsSpec) -> None:
    got = replace(spec_of_dataset(path, spec.image_key), camera=spec.camera, camera_fovy=spec.camera_fovy)
    if got.render_profile != spec.render_profile:
        raise VantageError(
            f"{path}: rendered with profile {got.render_profile!r}, the policy's images with "
            f"{spec.render_profile!r}: re-render it with `vantage render --profile {spec.render_profile}`"
        )
    if got != spec:
        raise VantageError(
            f"{path}: observations {got.image_size}px / actions {got.action_dim} do not match the policy's "
            f"{spec.image_size}px / {spec.action_dim}: render the dataset at --size {spec.image_size}"
        )


def _has_split(path: Path, split: str) -> bool:
    with h5py.File(path, "r") as f:
        return bool(read_mask(f, split))


def training_dataset(
    paths: Sequence[str | os.PathLike[str]],
    spec: ObsSpec,
    *,
    frame_stack: int,
    seq_length: int,
    split: str = "train",
    dataset_keys: tuple[str, ...] = ("actions",),
    future_images: bool = True,
) -> Dataset:
    """The union of ``paths``' demos in ``split`` (all demos where a file has no such mask); with
    ``future_images=False`` a window's images stop at its current step (:mod:`vantage.policies.windows`)."""
    from robomimic.utils.dataset import SequenceDataset

    from vantage.policies.windows import ImagesToTheCurrentStep

    trimmed = not future_images and seq_length > 1
    dataset_class = ImagesToTheCurrentStep if trimmed else SequenceDataset
    extra = {"image_key": spec.image_key} if trimmed else {}
    if not paths:
        raise VantageError("no dataset given: give at least one dataset")
    parts = []
    for path in map(Path, paths):
        check_compatible(path, spec)
    with quiet_stdout():  # robomimic prints its set-up and a loading bar per file
        init_robomimic_obs(spec)
        for path in map(Path, paths):
            parts.append(
                dataset_class(
                    hdf5_path=str(path),
                    obs_keys=spec.file_keys,
                    dataset_keys=dataset_keys,
                    load_next_obs=False,
                    frame_stack=frame_stack,
                    seq_length=seq_length,
                    pad_frame_stack=True,
                    pad_seq_length=True,
                    get_pad_mask=False,
                    goal_mode=None,
                    hdf5_cache_mode="low_dim",
                    hdf5_use_swmr=True,
                    hdf5_normalize_obs=False,
                    filter_by_attribute=split if _has_split(path, split) else None,
                    **extra,
                )
            )
    if spec.camera != "none":
        parts = [with_camera_poses(part, path, spec) for part, path in zip(parts, map(Path, paths), strict=True)]
    return parts[0] if len(parts) == 1 else ConcatDataset(parts)


def with_camera_poses(part: Dataset, path: Path, spec: ObsSpec) -> Dataset:
    """``part``'s samples with each demo's camera pose, for a camera-aware policy (its cameras must have
    the policy's field of view)."""
    from vantage.policies.camera_input import WithCameraPoses, dataset_camera_poses

    poses, fovy = dataset_camera_poses(path)
    if abs(fovy - spec.camera_fovy) > 1e-6:
        raise VantageError(f"{path}: its cameras' field of view is {fovy:g}°, the policy's {spec.camera_fovy:g}°")
    return WithCameraPoses(part, poses)


def batch_loader(
    dataset: Dataset, batch_size: int, seed: int, num_workers: int = 0, weights: torch.Tensor | None = None
) -> DataLoader:
    """A shuffled loader whose order depends only on ``seed``; with per-sample ``weights``, an epoch
    is ``len(dataset)`` draws with replacement in proportion to them."""
    generator = torch.Generator().manual_seed(seed)
    sampler = None
    if weights is not None:
        sampler = WeightedRandomSampler(weights, num_samples=len(dataset), replacement=True, generator=generator)
    return DataLoader(
        dataset,
        batch_size=batch_size,
        shuffle=sampler is None,
        sampler=sampler,
        generator=generator,
        num_workers=num_workers,
        drop_last=len(dataset) >= batch_size,
        persistent_workers=num_workers > 0,
    )


def infinite_batches(loader: DataLoader):
    """Batches forever, epoch after epoch (the loader reshuffles each epoch from its generator)."""
    while True:
        yield from loader
