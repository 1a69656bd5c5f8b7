"""One interface for every policy family: train on robomimic batches, act on one observation.

A family is a :class:`Policy` subclass plus a typed config whose presets (``cpu``, ``paper``)
are plain dictionaries of overrides. The training loop (:mod:`vantage.training`) is shared:
it draws batches from robomimic's ``SequenceDataset`` with the family's ``frame_stack`` and
``seq_length`` and calls :meth:`Policy.train_step`; nothing else in Vantage knows which family
it runs.

Batches (from ``torch.utils.data.DataLoader`` over ``SequenceDataset``)::

    batch["obs"][image_key]   (B, L, H, W, 3) uint8, upright        L = frame_stack - 1 + seq_length
    batch["obs"][low_dim_key] (B, L, d) float64
    batch["actions"]          (B, L, action_dim) float64 in [-1, 1]

Index ``t`` of the time axis is one step: ``actions[:, t]`` was taken at ``obs[:, t]``. The current
step is ``t = frame_stack - 1``; earlier indices are history (padded by repeating the first
frame at an episode's start), later ones the future actions to predict (padded at its end).
A family whose loss sees no image after the current step (an action-chunking policy: ACT,
Diffusion Policy) sets ``future_images = False`` and gets only the first ``frame_stack`` frames
of ``obs[image_key]`` (L = frame_stack there), the others never decoded from the file.

Observations given to :meth:`Policy.act` are one environment step of the same keys, without
the batch and time axes (image (H, W, 3) uint8). :meth:`Policy.act_batch` acts for several episodes
side by side ("slots", started by :meth:`Policy.reset` and restarted one at a time by
:meth:`Policy.reset_slot`): the observations carry a leading slot axis, and each slot keeps its own
frame stack, recurrent state, action queue and random stream, so a slot's actions are those it would
get alone, up to floating-point rounding.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field

from vantage.errors import VantageError, validation_message


@dataclass(frozen=True)
class ObsSpec:
    """What a policy sees and does; a checkpoint refuses an environment with another spec."""

    image_key: str = "agentview_image"
    image_size: int = 84
    low_dim: tuple[tuple[str, int], ...] = (("robot0_eef_pos", 3), ("robot0_eef_quat", 4), ("robot0_gripper_qpos", 2))
    action_dim: int = 7
    #: how the images were drawn (:mod:`vantage.sim.meshes`); evaluation renders the same way
    render_profile: str = "full"
    #: the camera as input (:mod:`vantage.policies.camera_input`): ``none``, ``plucker`` (the ray map of the
    #: ``camera_pose`` observation, for a camera of vertical field of view ``camera_fovy``) or ``pose``
    camera: str = "none"
    camera_fovy: float = 45.0

    @property
    def low_dim_keys(self) -> tuple[str, ...]:
        """The low-dim observation keys, in order."""
        return tuple(key for key, _ in self.low_dim)

    @property
    def file_keys(self) -> tuple[str, ...]:
        """The observation keys read from a dataset's demos: the image, then the low-dim keys."""
        return (self.image_key, *self.low_dim_keys)

    @property
    def obs_keys(self) -> tuple[str, ...]:
        """Every observation key the policy reads: the file's, then the camera pose if it takes the camera."""
        from vantage.cameras import CAMERA_KEY

        return (*self.file_keys, CAMERA_KEY) if self.camera != "none" else self.file_keys

    def as_dict(self) -> dict[str, Any]:
        """The spec as JSON-able data (a checkpoint's ``spec``); a camera-blind spec is written as before
        the camera input existed, so its checkpoints keep their keys."""
        data: dict[str, Any] = {
            "image_key": self.image_key,
            "image_size": self.image_size,
            "low_dim": [list(item) for item in self.low_dim],
            "action_dim": self.action_dim,
            "render_profile": self.render_profile,
        }
        if self.camera != "none":
            data.update(camera=self.camera, camera_fovy=self.camera_fovy)
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ObsSpec:
        """The spec stored by :meth:`as_dict`."""
        return cls(
            image_key=data["image_key"],
            image_size=int(data["image_size"]),
            low_dim=tuple((str(k), int(d)) for k, d in data["low_dim"]),
            action_dim=int(data["action_dim"]),
            render_profile=str(data.get("render_profile", "full")),  # checkpoints from before profiles
            camera=str(data.get("camera", "none")),
            camera_fovy=float(data.get("camera_fovy", 45.0)),
        )


Precision = Literal["fp32", "bf16"]
PRECISION_HELP = (
    "arithmetic of the training steps: fp32, or bf16 (mixed precision: weights, optimizer state and "
    "losses stay fp32; matrix products and convolutions run in bfloat16 under torch.autocast)"
)
#: settings added after content keys were in use: each enters a key only when set away from its default,
#: so everything trained or fine-tuned before it (a shipped π0 included) keeps its key
KEYED_WHEN_SET = frozenset({"precision", "camera"})


def key_values(model: BaseModel) -> dict[str, Any]:
    """``model``'s values as they enter a content key (``KEYED_WHEN_SET`` left out at their default)."""
    values = model.model_dump(mode="json")
    for name in KEYED_WHEN_SET & values.keys():
        if values[name] == type(model).model_fields[name].default:
            del values[name]
    return values


class PolicyConfig(BaseModel):
    """Settings every family has; families subclass it. Unknown keys are errors (locked config)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    batch_size: int = Field(16, ge=1)
    learning_rate: float = Field(1e-4, gt=0)
    epochs: int = Field(10, ge=1, description="passes over the training demos (used when steps is None)")
    steps: int | None = Field(None, ge=1, description="gradient steps; overrides epochs")
    frame_stack: int = Field(1, ge=1, description="observations per sample (history)")
    seq_length: int = Field(1, ge=1, description="actions per sample (chunk / prediction horizon)")
    num_workers: int = Field(0, ge=0, description="DataLoader worker processes")
    precision: Precision = Field("fp32", description=PRECISION_HELP)
    camera: Literal["none", "plucker", "pose"] = Field(
        "none",
        description="the camera as input: none, plucker (its per-pixel ray map stacked on the image: act, "
        "diffusion) or pose (its 7-number pose joins the low-dim input: the robomimic families)",
    )


class FinetuneSettings(BaseModel):
    """How a fine-tune from π0 on D0 ∪ Dθ trains; each family's presets set these (locked, like the config).

    The learning rate follows a linear warm-up from 0 over ``warmup_steps``, then stays at
    ``learning_rate`` (``constant``) or decays to 0 by the last step (``cosine``, Loshchilov & Hutter,
    2017). A fresh Adam's first steps move every weight by about the full rate (its moment estimates
    are one gradient old); the warm-up keeps those steps small. The probe of docs/benchmarks/fine-tuning.md measured
    warm-up + cosine against the old constant rate, not the warm-up on its own.
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    learning_rate: float | None = Field(None, gt=0, description="peak learning rate (default: π0's)")
    warmup_steps: int = Field(0, ge=0, description="linear warm-up from 0 to learning_rate")
    schedule: Literal["constant", "cosine"] = Field("constant", description="after the warm-up")
    epochs: int = Field(5, ge=1, description="passes over D0 ∪ Dθ (used when steps is None)")
    steps: int | None = Field(None, ge=1, description="gradient steps; overrides epochs")
    base_fraction: float | None = Field(
        None, ge=0, le=1, description="share of each batch drawn from D0 (the first dataset); default: by size"
    )
    optimizer_state: Literal["fresh", "base"] = Field(
        "fresh", description="fresh optimizer, or start from π0's saved moments (Adam's m and v)"
    )
    precision: Precision | None = Field(None, description="the fine-tune's (default: π0's); " + PRECISION_HELP)
    camera: Literal["none", "plucker"] = Field(
        "none",
        description="plucker: the fine-tune takes the camera as input from a camera-blind π0 (its weights, the "
        "ray map's new input channels at zero: vantage.training.camera_start)",
    )

    def describe(self) -> str:
        """A short human summary, e.g. ``lr 0.001, warm-up 100, cosine, 3 epochs``."""
        parts = [f"lr {self.learning_rate:g}" if self.learning_rate else "π0's lr"]
        if self.warmup_steps:
            parts.append(f"warm-up {self.warmup_steps}")
        parts.append(self.schedule)
        parts.append(f"{self.steps} steps" if self.steps else f"{self.epochs} epoch" + "s" * (self.epochs != 1))
        if self.base_fraction is not None:
            parts.append(f"D0 share {self.base_fraction:g}")
        if self.optimizer_state == "base":
            parts.append("π0's optimizer state")
        if self.precision is not None:
            parts.append(self.precision)
        if self.camera != "none":
            parts.append(f"camera {self.camera}")
        return ", ".join(parts)


class Policy(ABC):
    """A trainable visuomotor policy. Subclasses set ``family`` and ``config_class``."""

    family: ClassVar[str]
    config_class: ClassVar[type[PolicyConfig]] = PolicyConfig
    #: whether :meth:`train_step` reads images of steps after the current one (a sequence model does)
    future_images: ClassVar[bool] = True
    #: config fields that change only how a trained policy acts, never what it learns: an evaluation may
    #: set them on a checkpoint (``vantage evaluate --acting key=value``) without training again
    acting_settings: ClassVar[frozenset[str]] = frozenset()
    #: the ways the family can take the camera as input (``camera: plucker`` or ``pose``), none by default
    camera_inputs: ClassVar[frozenset[str]] = frozenset()

    def __init__(self, config: PolicyConfig, spec: ObsSpec, device: str = "cpu") -> None:
        from vantage.policies.camera_input import check_camera_input

        check_camera_input(spec.camera, self.family, self.camera_inputs)
        self.config = config
        self.spec = spec
        self.device = torch.device(device)
        #: the named terms of the last :meth:`train_step`'s loss (training curves), e.g. ACT's l1 and kl
        self.loss_terms: dict[str, float] = {}

    @abstractmethod
    def train_step(self, batch: dict[str, Any]) -> float:
        """One gradient step on a batch; returns the training loss before the step."""

    @abstractmethod
    def loss(self, batch: dict[str, Any]) -> float:
        """The training loss on a batch without updating anything (eval mode, deterministic)."""

    # ----------------------------------------------------------------- acting

    def reset(self, slots: int = 1) -> None:
        """Start ``slots`` episodes side by side: clear frame stacks, action chunks, recurrent state."""
        if slots < 1:
            raise VantageError(f"{self.family}: reset needs at least one slot, got {slots}")
        self._slots = [self.new_episode() for _ in range(slots)]

    def reset_slot(self, slot: int) -> None:
        """Start a new episode in one slot (the others go on): a finished rollout hands its slot on."""
        self._slots[slot] = self.new_episode()

    @property
    def slots(self) -> int:
        """How many episodes :meth:`act_batch` acts for."""
        return len(self._slots)

    @abstractmethod
    def new_episode(self) -> Any:
        """The per-episode state of one slot at its first step (history, queues, random stream)."""

    def act_batch(self, obs: dict[str, np.ndarray], slots: Sequence[int] | None = None) -> np.ndarray:
        """The actions (n, action_dim) in [-1, 1] for one observation per slot (leading axis n): for every
        slot, or for the listed ones (row i is slot ``slots[i]``; the others wait, their state untouched)."""
        episodes = self._slots if slots is None else [self._slots[i] for i in slots]
        return self.act_episodes(obs, episodes)

    @abstractmethod
    def act_episodes(self, obs: dict[str, np.ndarray], episodes: list[Any]) -> np.ndarray:
        """:meth:`act_batch` for the given slots' episode states (row i of ``obs`` is ``episodes[i]``'s)."""

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The action (action_dim,) in [-1, 1] for one environment observation (one slot)."""
        if self.slots != 1:
            raise VantageError(f"{self.family}: act() is for one episode; {self.slots} are running: use act_batch")
        return self.act_batch({k: np.asarray(obs[k])[None] for k in self.spec.obs_keys})[0]

    @abstractmethod
    def optimizers(self) -> list[torch.optim.Optimizer]:
        """The optimizers :meth:`train_step` steps, in a fixed order (their state is saved with π0,
        and a fine-tune sets their learning rate before every step)."""

    @abstractmethod
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to restore the weights (and EMA / normalization) with load_state_dict."""

    @abstractmethod
    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`state_dict` returned."""

    def training_state(self) -> dict[str, Any]:
        """What training needs beyond :meth:`state_dict` to go on exactly where it stopped (an
        interrupted run's resume state): the optimizers' state; a family adds its schedules."""
        return {"optimizers": [optimizer.state_dict() for optimizer in self.optimizers()]}

    def load_training_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`training_state` returned (after :meth:`load_state_dict`)."""
        for optimizer, saved in zip(self.optimizers(), state["optimizers"], strict=True):
            optimizer.load_state_dict(saved)


@dataclass(frozen=True)
class Family:
    """A registered policy family: its class and its named presets (config overrides)."""

    name: str
    policy_class: type[Policy]
    presets: dict[str, dict[str, Any]]
    finetune_presets: dict[str, dict[str, Any]] = field(default_factory=dict)

    def config(self, preset: str, overrides: dict[str, Any] | None = None) -> PolicyConfig:
        """The family's config for a preset, with optional overrides; typos are one-line errors."""
        self._check_preset(preset)
        values = {**self.presets[preset], **(overrides or {})}
        return _validated(self.policy_class.config_class, values, f"{self.name} config")

    def finetune_settings(self, preset: str, overrides: dict[str, Any] | None = None) -> FinetuneSettings:
        """The fine-tune settings of a preset (the family's measured choice), with optional overrides."""
        self._check_preset(preset)
        values = {**self.finetune_presets.get(preset, {}), **(overrides or {})}
        return _validated(FinetuneSettings, values, f"{self.name} fine-tune")

    def _check_preset(self, preset: str) -> None:
        if preset not in self.presets:
            raise VantageError(f"unknown preset {preset!r} for {self.name}: choose one of {', '.join(self.presets)}")


def _validated(model: type[BaseModel], values: dict[str, Any], what: str) -> Any:
    """``model(**values)``, a validation error as one line naming the key."""
    try:
        return model(**values)
    except ValueError as exc:  # pydantic.ValidationError
        raise VantageError(f"{what}: {validation_message(exc)}") from None


def eval_mode(module: torch.nn.Module) -> torch.nn.Module:
    """``module`` in eval mode, switched only when it is in train mode: ``eval()`` walks every submodule,
    0.14 ms for BC's networks on one CPU core (6% of an action), which acting would pay at every step."""
    if module.training:
        module.eval()
    return module
