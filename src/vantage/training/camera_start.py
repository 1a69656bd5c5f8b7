"""A camera-aware policy started from a camera-blind π0: π0's weights, the ray map's input at zero.

A camera-aware policy (``camera: plucker``) stacks its camera's 6-channel Plücker ray map onto the image
before its first convolution (:mod:`vantage.policies.camera_input`): it has every weight of the blind
policy of its family and preset, except that its first convolution takes 9 input channels instead of 3.
Copying π0's weights and giving the 6 new channels zero weights makes a policy that acts exactly as π0
does (the map meets zeros) and that a fine-tune can teach to read the camera; the zero-initialized added
input of ControlNet (Zhang et al., ICCV 2023) is the same idea. So a lab with a camera-blind π0 gets a
camera-aware policy for the cost of a fine-tune, not of training from scratch.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from vantage.errors import VantageError
from vantage.policies import get_family
from vantage.policies.base import Policy
from vantage.policies.batches import policy_spec

#: the ways a camera-blind π0 can be widened to (late fusion would add new weights, not widen old ones)
WIDENED_INPUTS = frozenset({"plucker"})


def widened_state(blind: Any, aware: Any, where: str = "state") -> Any:
    """``aware``'s state (nested mappings of tensors) filled from ``blind``'s: a tensor of the same shape
    is copied; one with more input channels (dim 1, every other dimension equal) gets the blind one's values
    in its first channels and zeros in the rest; any other difference is a one-line error."""
    if isinstance(aware, Mapping):
        if not isinstance(blind, Mapping) or set(aware) != set(blind):
            extra = sorted(set(aware) ^ set(blind if isinstance(blind, Mapping) else {}))[:3]
            raise VantageError(f"{where}: the camera-aware policy's weights are not the blind one's ({extra}): "
                               "start it from a π0 of the same family and preset")  # fmt: skip
        return type(aware)((key, widened_state(blind[key], value, f"{where}.{key}")) for key, value in aware.items())
    if not torch.is_tensor(aware):
        return blind
    if aware.shape == blind.shape:
        return blind.clone()
    wider = aware.dim() >= 2 and aware.shape[0] == blind.shape[0] and aware.shape[2:] == blind.shape[2:]
    if not wider or aware.shape[1] <= blind.shape[1]:
        raise VantageError(f"{where}: shape {tuple(blind.shape)} cannot widen to {tuple(aware.shape)}: start the "
                           "camera-aware policy from a π0 of the same family and preset")  # fmt: skip
    out = torch.zeros_like(aware)
    out[:, : blind.shape[1]] = blind
    return out


def camera_aware_start(policy: Policy, camera: str, d0: str | Path) -> Policy:
    """The camera-aware policy (``camera``) of ``policy``'s family and config, acting as ``policy`` does:
    its weights widened by :func:`widened_state`, its camera's field of view read from D0's camera records."""
    if camera not in WIDENED_INPUTS:
        raise VantageError(f"camera {camera!r}: a camera-blind π0 widens to camera: plucker only (its ray map "
                           "joins the image's channels); train from scratch for another")  # fmt: skip
    if policy.spec.camera != "none":
        raise VantageError(f"π0 already takes the camera ({policy.spec.camera}): leave the fine-tune's camera unset")
    family = get_family(policy.family)
    config = policy.config_class(**{**policy.config.model_dump(), "camera": camera})
    spec = policy_spec(d0, camera)
    aware = family.policy_class(config, spec, policy.device)
    aware.load_state_dict(widened_state(policy.state_dict(), aware.state_dict()))
    return aware
