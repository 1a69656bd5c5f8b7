"""The camera as policy input: a per-step camera pose observation and its Plücker ray map in torch.

A camera-aware policy (config ``camera: plucker``) reads one more observation, ``camera_pose``: the
pose of the camera that drew the frame, (x, y, z, qw, qx, qy, qz) in the world frame (MuJoCo's
convention). In training it comes from the datasets' camera records (:mod:`vantage.data.camera_records`,
the same pose at every step of a demo), or from a moving camera's per-step poses (``obs/camera_pose``,
:mod:`vantage.data.render_moving`); in evaluation from the environment, which reports the pose
the rig *believes* it has (the nominal one, when a calibration error moves the true camera). The
policy turns it into the 6-channel ray map of :func:`vantage.cameras.plucker_map` and stacks it onto
the image's channels before its random crop, so image and map are cropped together (``plucker``: early
fusion, as arXiv 2510.02268 does for its conv encoders; every family: in the robomimic ones the map
joins the image before robomimic's encoder and crop randomizer), or takes the 7 numbers as one more
low-dim input beside the robot state (``pose``: late fusion through the policy's MLP; the robomimic
families).
"""

from __future__ import annotations

import math
import os
from typing import Any, Literal

import numpy as np
import torch
from torch.utils.data import Dataset

from vantage.cameras import CAMERA_KEY, pose_vector
from vantage.errors import VantageError

CameraInput = Literal["none", "plucker", "pose"]
#: channels the ray map adds to the image's 3
RAY_CHANNELS = 6


def _rotation_matrices(quat_wxyz: torch.Tensor) -> torch.Tensor:
    """(N, 4) unit quaternions (w, x, y, z) -> (N, 3, 3) rotations from camera to world axes."""
    q = quat_wxyz / quat_wxyz.norm(dim=-1, keepdim=True)
    w, x, y, z = q.unbind(-1)
    rows = [
        1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
        2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
        2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
    ]  # fmt: skip
    return torch.stack(rows, dim=-1).reshape(*q.shape[:-1], 3, 3)


def plucker_rays(poses: torch.Tensor, fovy_deg: float, height: int, width: int) -> torch.Tensor:
    """The Plücker ray maps (N, 6, H, W) of cameras ``poses`` (N, 7): unit ray directions d, then moments
    o × d, for every pixel centre (row 0 at the top), as :func:`vantage.cameras.plucker_map` computes them."""
    poses = poses.to(torch.float32)
    tan_half = math.tan(math.radians(fovy_deg) / 2)
    device = poses.device
    cols = (2 * (torch.arange(width, device=device) + 0.5) / width - 1) * tan_half * width / height
    rows = (1 - 2 * (torch.arange(height, device=device) + 0.5) / height) * tan_half
    y, x = torch.meshgrid(rows, cols, indexing="ij")
    local = torch.stack([x, y, -torch.ones_like(x)], dim=-1).reshape(-1, 3)  # (H·W, 3)
    world = torch.einsum("nij,pj->npi", _rotation_matrices(poses[:, 3:]), local)
    d = world / world.norm(dim=-1, keepdim=True)
    m = torch.cross(poses[:, None, :3].expand_as(d), d, dim=-1)
    return torch.cat([d, m], dim=-1).reshape(-1, height, width, 6).permute(0, 3, 1, 2)


def with_rays(images: torch.Tensor, poses: torch.Tensor, fovy_deg: float) -> torch.Tensor:
    """Float images (N, 3, H, W) with their cameras' ray maps stacked on: (N, 9, H, W)."""
    _, _, height, width = images.shape
    rays = plucker_rays(poses.reshape(-1, 7).to(images.device), fovy_deg, height, width)
    return torch.cat([images, rays.to(images.dtype)], dim=1)


def check_camera_input(camera: str, family: str, supported: frozenset[str]) -> None:
    """A family refuses a way of taking the camera it does not have, in one line."""
    if camera != "none" and camera not in supported:
        ways = " or ".join(sorted(supported | {"none"}))
        raise VantageError(f"{family}: camera input {camera!r} is not built for this family: use camera: {ways}")


class WithCameraPoses(Dataset):
    """A robomimic ``SequenceDataset`` whose samples carry ``obs/camera_pose`` (L, 7): each demo's camera
    record at every step of the window, or a moving camera's pose at each of the window's steps."""

    def __init__(self, dataset: Any, poses: dict[str, np.ndarray]) -> None:
        self.dataset = dataset
        self.poses = poses

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, index: int) -> dict[str, Any]:
        sample = self.dataset[index]
        demo = self.dataset._index_to_demo_id[index]
        poses = self.poses[demo]
        steps = max(value.shape[0] for value in sample["obs"].values())
        if poses.ndim == 1:
            sample["obs"][CAMERA_KEY] = np.broadcast_to(poses, (steps, 7)).copy()
        else:
            sample["obs"][CAMERA_KEY] = poses[self._window(index, steps, len(poses))].copy()
        return sample

    def _window(self, index: int, steps: int, length: int) -> np.ndarray:
        """The demo steps of sample ``index``'s window, as robomimic draws it: from ``frame_stack − 1`` before
        its step, ``steps`` long, the first and last step repeated where the window runs past the demo."""
        ds = self.dataset
        demo = ds._index_to_demo_id[index]
        offset = 0 if ds.pad_frame_stack else ds.n_frame_stack - 1
        at = index - ds._demo_id_to_start_indices[demo] + offset
        return np.clip(np.arange(at - (ds.n_frame_stack - 1), at - (ds.n_frame_stack - 1) + steps), 0, length - 1)


def dataset_camera_poses(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], float]:
    """Each demo's camera pose vector (7,), or (T, 7) for a moving camera, and the file's one field of view;
    a file without camera records, or with several fields of view, is one line."""
    from vantage.data.camera_records import per_step_poses, require_cameras

    records = require_cameras(path)
    fovs = {round(r.fovy_deg, 6) for r in records.values()}
    if len(fovs) != 1:
        raise VantageError(f"{path}: its demos' cameras have {len(fovs)} fields of view: a policy takes one")
    moving = per_step_poses(path)
    poses = {name: moving.get(name, pose_vector(r.pose.pos, r.pose.quat_wxyz)) for name, r in records.items()}
    return poses, fovs.pop()
