"""BC, BC-RNN, BCQ and BC-Transformer through robomimic 0.3.0's own algorithms (not re-implemented).

robomimic builds the networks (``algo_factory``), trains them (``process_batch_for_training``,
``postprocess_batch_for_training``, ``train_on_batch``) and acts (``get_action``, as its
``RolloutPolicy`` does, on a batch of episodes); this module maps a typed Vantage config onto
robomimic's config, feeds it robomimic batches, and keeps the per-episode state robomimic's rollout
loop would keep, once per slot: BC-Transformer's frame stack, BC-RNN's hidden state and its reset
every ``rnn_horizon`` steps, and, for the families that sample their action (BCQ, GMM heads), the
random stream.

Presets: ``cpu`` (robomimic's ShallowConv encoder, small heads; minutes here) and ``paper``
(robomimic's published image settings: ResNet-18 conv + spatial softmax with 32 keypoints,
64-d features, 76×76 random crops of 84×84 images, learning rate 1e-4, batch 16).
"""

from __future__ import annotations

import collections
import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
import torch
from pydantic import Field, model_validator

from vantage.cameras import CAMERA_KEY
from vantage.errors import VantageError
from vantage.policies.base import Family, ObsSpec, Policy, PolicyConfig, eval_mode
from vantage.policies.batches import quiet_stdout
from vantage.policies.camera_input import RAY_CHANNELS, with_rays


class RobomimicConfig(PolicyConfig):
    """Image encoder and head settings shared by the robomimic families."""

    encoder: Literal["shallow_conv", "resnet18"] = "shallow_conv"
    feature_dim: int = Field(64, ge=1)
    keypoints: int = Field(32, ge=1, description="spatial-softmax keypoints")
    crop: int | None = Field(None, ge=8, description="random-crop size during training (robomimic CropRandomizer)")
    actor_layers: tuple[int, ...] = (256, 256)


class BCConfig(RobomimicConfig):
    gmm: bool = False


class BCRNNConfig(RobomimicConfig):
    seq_length: int = Field(10, ge=2, description="RNN horizon")
    rnn_hidden: int = Field(400, ge=1)
    rnn_layers: int = Field(2, ge=1)
    gmm: bool = False


class BCTransformerConfig(RobomimicConfig):
    frame_stack: int = Field(10, ge=2, description="transformer context length")
    embed_dim: int = Field(128, ge=8)
    layers: int = Field(2, ge=1)
    heads: int = Field(4, ge=1)
    gmm: bool = False


class BCQConfig(RobomimicConfig):
    seq_length: int = Field(2, description="2: the step and the next one (for the critic target)")
    critic_layers: tuple[int, ...] = (256, 256)
    discount: float = Field(0.99, gt=0, le=1)
    rollout_samples: int = Field(
        100, ge=1, description="candidate actions the VAE proposes per control step, the critic picks one"
    )

    @model_validator(mode="after")
    def _two_steps(self) -> BCQConfig:
        if self.seq_length != 2:
            raise ValueError("bcq reads (s, a, r, s') pairs: seq_length must be 2")
        return self


def robomimic_config(algo: str, cfg: RobomimicConfig, spec: ObsSpec):
    """A robomimic config for ``algo`` with Vantage's settings written in."""
    from robomimic.config import config_factory

    config = config_factory(algo)
    with config.values_unlocked():
        obs = config.observation
        obs.modalities.obs.low_dim = list(spec.low_dim_keys) + ([CAMERA_KEY] if spec.camera == "pose" else [])
        obs.modalities.obs.rgb = [spec.image_key]
        backbone = "ShallowConv" if cfg.encoder == "shallow_conv" else "ResNet18Conv"
        backbone_kwargs = {} if backbone == "ShallowConv" else {"pretrained": False, "input_coord_conv": False}
        obs.encoder.rgb.core_class = "VisualCore"
        obs.encoder.rgb.core_kwargs = {
            "feature_dimension": cfg.feature_dim,
            "backbone_class": backbone,
            "backbone_kwargs": backbone_kwargs,
            "pool_class": "SpatialSoftmax",
            "pool_kwargs": {"num_kp": cfg.keypoints, "learnable_temperature": False, "temperature": 1.0},
        }
        if cfg.crop is not None:
            # robomimic's eval-time centre crop takes 1 or 3 channels; an image with its ray map has 9
            obs.encoder.rgb.obs_randomizer_class = "CropRandomizer" if spec.camera != "plucker" else _any_channel_crop()
            obs.encoder.rgb.obs_randomizer_kwargs = {
                "crop_height": cfg.crop,
                "crop_width": cfg.crop,
                "num_crops": 1,
                "pos_enc": False,
            }
        config.train.batch_size = cfg.batch_size
        config.train.seq_length = cfg.seq_length
        config.train.frame_stack = cfg.frame_stack
        algo_cfg = config.algo
        if algo == "bcq":
            algo_cfg.optim_params.critic.learning_rate.initial = cfg.learning_rate
            algo_cfg.optim_params.actor.learning_rate.initial = cfg.learning_rate
            algo_cfg.optim_params.action_sampler.learning_rate.initial = cfg.learning_rate
            algo_cfg.critic.layer_dims = list(cfg.critic_layers)
            algo_cfg.actor.layer_dims = list(cfg.actor_layers)
            algo_cfg.action_sampler.vae.encoder_layer_dims = list(cfg.actor_layers)
            algo_cfg.action_sampler.vae.decoder_layer_dims = list(cfg.actor_layers)
            algo_cfg.discount = cfg.discount
            algo_cfg.critic.num_action_samples_rollout = cfg.rollout_samples
        else:
            algo_cfg.optim_params.policy.learning_rate.initial = cfg.learning_rate
            algo_cfg.actor_layer_dims = list(cfg.actor_layers)
            algo_cfg.gmm.enabled = bool(getattr(cfg, "gmm", False))
        if isinstance(cfg, BCRNNConfig):
            algo_cfg.rnn.enabled = True
            algo_cfg.rnn.horizon = cfg.seq_length
            algo_cfg.rnn.hidden_dim = cfg.rnn_hidden
            algo_cfg.rnn.num_layers = cfg.rnn_layers
            algo_cfg.actor_layer_dims = []
        if isinstance(cfg, BCTransformerConfig):
            algo_cfg.transformer.enabled = True
            algo_cfg.transformer.context_length = cfg.frame_stack
            algo_cfg.transformer.embed_dim = cfg.embed_dim
            algo_cfg.transformer.num_layers = cfg.layers
            algo_cfg.transformer.num_heads = cfg.heads
            algo_cfg.actor_layer_dims = []
    return config


@functools.cache
def _any_channel_crop() -> str:
    """The name of robomimic's ``CropRandomizer`` with a centre crop at eval time for any number of channels
    (an image with its ray map stacked on), registered with robomimic once per process."""
    from robomimic.models.obs_core import CropRandomizer

    class AnyChannelCropRandomizer(CropRandomizer):  # robomimic registers every subclass by its name
        def _forward_in_eval(self, inputs: torch.Tensor) -> torch.Tensor:
            top = (inputs.shape[-2] - self.crop_height) // 2
            left = (inputs.shape[-1] - self.crop_width) // 2
            return inputs[..., top : top + self.crop_height, left : left + self.crop_width]

    return AnyChannelCropRandomizer.__name__


@dataclass
class _Episode:
    """One slot's rollout state: its frame stack, its random stream, BC-RNN's hidden state and step count."""

    history: collections.deque[dict[str, torch.Tensor]]
    rng: torch.Tensor
    rnn_state: Any = None
    step: int = 0


class RobomimicPolicy(Policy):
    """A robomimic algorithm behind Vantage's Policy interface."""

    algo_name: ClassVar[str]
    dataset_keys: ClassVar[tuple[str, ...]] = ("actions",)
    #: ``plucker``: the ray map joins the image's channels before robomimic's encoder, so its crop randomizer
    #: crops image and map together (early fusion); ``pose``: the 7 numbers join the low-dim input its MLP reads
    camera_inputs = frozenset({"plucker", "pose"})

    def __init__(self, config: RobomimicConfig, spec: ObsSpec, device: str = "cpu") -> None:
        super().__init__(config, spec, device)
        if config.crop is not None and config.crop >= spec.image_size:
            raise VantageError(
                f"{self.family}: crop {config.crop} px does not fit {spec.image_size} px images: "
                f"render the data at a larger --size or use a smaller crop"
            )
        with quiet_stdout():  # robomimic prints a macro-file notice on import
            import robomimic.utils.obs_utils as ObsUtils
            from robomimic.algo import algo_factory

        self._rm_config = robomimic_config(self.algo_name, config, spec)
        with quiet_stdout():
            ObsUtils.initialize_obs_utils_with_config(self._rm_config)
        channels = 3 + (RAY_CHANNELS if spec.camera == "plucker" else 0)
        shapes = {spec.image_key: [channels, spec.image_size, spec.image_size], **{k: [d] for k, d in spec.low_dim}}
        if spec.camera == "pose":
            shapes[CAMERA_KEY] = [7]
        self.algo = algo_factory(
            algo_name=self.algo_name,
            config=self._rm_config,
            obs_key_shapes=shapes,
            ac_dim=spec.action_dim,
            device=self.device,
        )
        # convolution weights in NHWC order: the same network, 6–9% faster training steps on a CPU
        # (docs/benchmarks/policies.md, "a training step's memory format"); the optimizer keeps its parameters
        self.algo.nets.to(memory_format=torch.channels_last)
        self._epoch = 0
        self.reset()

    # ----------------------------------------------------------------- training

    def _robomimic_batch(self, batch: dict[str, Any]) -> dict[str, Any]:
        batch = dict(batch)
        batch["obs"] = {k: v.float() for k, v in batch["obs"].items()}
        batch = self.algo.process_batch_for_training(batch)  # each algorithm's own steps of the window
        if self.spec.camera != "plucker":
            return self.algo.postprocess_batch_for_training(batch, obs_normalization_stats=None)
        # the pose is no robomimic observation: set it aside, let robomimic make the images float CHW,
        # then stack each frame's ray map on its image (a next_obs without poses: its obs' camera)
        poses = batch["obs"].pop(CAMERA_KEY)
        next_obs = batch.get("next_obs")
        next_poses = next_obs.pop(CAMERA_KEY, poses) if next_obs else None
        batch = self.algo.postprocess_batch_for_training(batch, obs_normalization_stats=None)
        batch["obs"][self.spec.image_key] = self._with_rays(batch["obs"][self.spec.image_key], poses)
        if next_poses is not None:
            batch["next_obs"][self.spec.image_key] = self._with_rays(batch["next_obs"][self.spec.image_key], next_poses)
        return batch

    def _with_rays(self, images: torch.Tensor, poses: torch.Tensor) -> torch.Tensor:
        """Float images (..., 3, H, W) with their cameras' ray maps stacked on: (..., 9, H, W)."""
        lead = images.shape[:-3]
        flat = with_rays(images.reshape(-1, *images.shape[-3:]), poses.reshape(-1, 7), self.spec.camera_fovy)
        return flat.reshape(*lead, *flat.shape[-3:])

    def train_step(self, batch: dict[str, Any]) -> float:
        self.algo.set_train()
        info = self.algo.train_on_batch(self._robomimic_batch(batch), self._epoch, validate=False)
        log = self.algo.log_info(info)
        self.loss_terms = {k.replace("/", "_"): float(v) for k, v in log.items() if "loss" in k.lower()}
        return self._loss_of(info)

    def loss(self, batch: dict[str, Any]) -> float:
        self.algo.set_eval()
        with torch.random.fork_rng():
            torch.manual_seed(0)  # samplers inside some losses (BCQ's VAE) draw noise
            info = self.algo.train_on_batch(self._robomimic_batch(batch), self._epoch, validate=True)
        return self._loss_of(info)

    def _loss_of(self, info: dict[str, Any]) -> float:
        log = self.algo.log_info(info)
        if "Loss" in log:
            return float(log["Loss"])
        return float(sum(v for k, v in log.items() if k.endswith("Loss") or k.endswith("/loss")))

    # ----------------------------------------------------------------- acting

    @property
    def samples_actions(self) -> bool:
        """Whether an action is drawn at random in eval mode (BCQ's candidates, a GMM head's mode)."""
        return bool(self._rm_config.algo.gmm.enabled) if "gmm" in self._rm_config.algo else False

    def new_episode(self) -> _Episode:
        # the random stream starts from torch's global one, as robomimic's rollout loop draws from it
        return _Episode(collections.deque(maxlen=self.config.frame_stack), torch.get_rng_state())

    def _processed(self, obs: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        """One step's observations (slots, ...) as the network's float inputs (images CHW in [0, 1])."""
        import robomimic.utils.obs_utils as ObsUtils

        if self.spec.camera != "none" and CAMERA_KEY not in obs:
            raise VantageError(f"this {self.family} policy takes the camera: give the {CAMERA_KEY} observation")
        image = np.asarray(obs[self.spec.image_key])
        out = {self.spec.image_key: torch.from_numpy(ObsUtils.process_obs(image, obs_key=self.spec.image_key))}
        for key in self.spec.low_dim_keys + ((CAMERA_KEY,) if self.spec.camera == "pose" else ()):
            out[key] = torch.as_tensor(np.asarray(obs[key], dtype=np.float32))
        out = {k: v.float().to(self.device) for k, v in out.items()}
        if self.spec.camera == "plucker":
            poses = torch.as_tensor(np.asarray(obs[CAMERA_KEY], dtype=np.float32), device=self.device)
            out[self.spec.image_key] = self._with_rays(out[self.spec.image_key], poses)
        return out

    def _stacked(self, current: dict[str, torch.Tensor], episodes: list[_Episode]) -> dict[str, torch.Tensor]:
        """Each slot's last ``frame_stack`` observations (slots, frame_stack, ...); padded at its start."""
        for i, episode in enumerate(episodes):
            step = {k: v[i] for k, v in current.items()}
            if not episode.history:
                episode.history.extend([step] * self.config.frame_stack)  # pad like the dataset does
            episode.history.append(step)
        return {k: torch.stack([torch.stack([f[k] for f in e.history]) for e in episodes]) for k in current}

    def _actions(self, obs: dict[str, torch.Tensor], episodes: list[_Episode]) -> torch.Tensor:
        """robomimic's actions for the given slots' observations at once (the stateless families)."""
        return self.algo.get_action(obs_dict=obs)

    def _sampled_actions(self, obs: dict[str, torch.Tensor], episodes: list[_Episode]) -> torch.Tensor:
        """One slot at a time, each from its own random stream: a slot draws what it would alone."""
        actions = []
        for i, episode in enumerate(episodes):
            with torch.random.fork_rng(devices=[]):
                torch.set_rng_state(episode.rng)
                actions.append(self._actions({k: v[i : i + 1] for k, v in obs.items()}, [episode]))
                episode.rng = torch.get_rng_state()
        return torch.cat(actions)

    @torch.no_grad()
    def act_episodes(self, obs: dict[str, np.ndarray], episodes: list[_Episode]) -> np.ndarray:
        eval_mode(self.algo.nets)  # robomimic's set_eval(), without walking the networks at every step
        current = self._processed(obs)
        if self.config.frame_stack > 1:
            current = self._stacked(current, episodes)
        sample = self.samples_actions
        actions = self._sampled_actions(current, episodes) if sample else self._actions(current, episodes)
        return np.clip(actions.cpu().numpy().astype(np.float64), -1.0, 1.0)

    # ----------------------------------------------------------------- weights

    def optimizers(self) -> list[torch.optim.Optimizer]:
        """robomimic's optimizers by network name (BCQ: critic ensemble, actor, action sampler)."""
        found: list[torch.optim.Optimizer] = []
        for name in sorted(self.algo.optimizers):
            value = self.algo.optimizers[name]
            found.extend(value if isinstance(value, list | tuple) else [value])
        return found

    def state_dict(self) -> dict[str, Any]:
        return {"robomimic": self.algo.serialize(), "epoch": self._epoch}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.algo.deserialize(state["robomimic"])
        self._epoch = int(state.get("epoch", 0))


class BCPolicy(RobomimicPolicy):
    family = "bc"
    algo_name = "bc"
    config_class = BCConfig


class BCRNNPolicy(RobomimicPolicy):
    """robomimic's BC-RNN. Its recurrent layers run in float32 under bf16 too: oneDNN has no bfloat16
    LSTM on CPUs without AVX-512 BF16 ("could not create a primitive descriptor"), and one arithmetic
    for them on every CPU keeps a bf16 run the same run wherever it trains."""

    family = "bc_rnn"
    algo_name = "bc"
    config_class = BCRNNConfig

    def __init__(self, config: RobomimicConfig, spec: ObsSpec, device: str = "cpu") -> None:
        super().__init__(config, spec, device)
        for module in self.algo.nets.modules():
            if isinstance(module, torch.nn.RNNBase):
                module.forward = _in_float32(module.forward, self.device.type)

    def _actions(self, obs: dict[str, torch.Tensor], episodes: list[_Episode]) -> torch.Tensor:
        """One recurrent step for the given slots, each with its own hidden state, which (as robomimic's
        ``BC_RNN.get_action``) restarts from zeros every ``rnn_horizon`` steps of its episode."""
        net = self.algo.nets["policy"]
        horizon = self._rm_config.algo.rnn.horizon
        for episode in episodes:
            if episode.rnn_state is None or episode.step % horizon == 0:
                episode.rnn_state = _as_tuple(net.get_rnn_init_state(batch_size=1, device=self.device))
            episode.step += 1
        parts = zip(*(e.rnn_state for e in episodes), strict=True)
        joined = tuple(torch.cat(part, dim=1) for part in parts)  # each (layers, slots, hidden)
        actions, state = net.forward_step(obs, rnn_state=joined if len(joined) > 1 else joined[0])
        for i, episode in enumerate(episodes):
            episode.rnn_state = tuple(part[:, i : i + 1] for part in _as_tuple(state))
        return actions


def _in_float32(forward: Callable[..., Any], device_type: str) -> Callable[..., Any]:
    """``forward`` outside autocast, its bfloat16 tensor arguments (nested in tuples) made float32."""

    def as_float(value: Any) -> Any:
        if isinstance(value, torch.Tensor) and value.dtype == torch.bfloat16:
            return value.float()
        if isinstance(value, tuple):
            return tuple(as_float(v) for v in value)
        return value

    @functools.wraps(forward)
    def run(*args: Any, **kwargs: Any) -> Any:
        with torch.autocast(device_type, enabled=False):
            return forward(*as_float(args), **{k: as_float(v) for k, v in kwargs.items()})

    return run


def _as_tuple(state: torch.Tensor | tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, ...]:
    """An RNN state as a tuple: an LSTM's (h, c), or a GRU's h alone."""
    return state if isinstance(state, tuple) else (state,)


class BCTransformerPolicy(RobomimicPolicy):
    family = "bc_transformer"
    algo_name = "bc"
    config_class = BCTransformerConfig


class BCQPolicy(RobomimicPolicy):
    family = "bcq"
    algo_name = "bcq"
    config_class = BCQConfig
    dataset_keys = ("actions", "rewards", "dones")
    samples_actions = True  # candidate actions from the VAE, the critic picks one

    def _robomimic_batch(self, batch: dict[str, Any]) -> dict[str, Any]:
        # (s, a, r, s'): the dataset gives two consecutive steps; the second is the next observation.
        batch = dict(batch)
        batch["next_obs"] = {k: v[:, 1:] for k, v in batch["obs"].items()}
        batch["obs"] = {k: v[:, :1] for k, v in batch["obs"].items()}
        for key in ("actions", "rewards", "dones"):
            batch[key] = batch[key][:, :1]
        batch["next_obs"] = {k: v.float() for k, v in batch["next_obs"].items()}
        return super()._robomimic_batch(batch)


# tiny: a network of a few thousand weights for 48 px images, for tests and smoke runs (the contract test
# trains it to memorize a few demonstrations); never a benchmark's preset
_TINY = {"encoder": "shallow_conv", "feature_dim": 16, "keypoints": 8, "crop": 40, "learning_rate": 1e-3,
         "batch_size": 8, "actor_layers": (32, 32)}  # fmt: skip
_PAPER_ENCODER = {"encoder": "resnet18", "feature_dim": 64, "keypoints": 32, "crop": 76, "learning_rate": 1e-4}
_CPU_ENCODER = {"encoder": "shallow_conv", "feature_dim": 64, "keypoints": 32, "crop": None, "learning_rate": 1e-4}

FAMILIES: dict[str, Family] = {
    "bc": Family(
        "bc",
        BCPolicy,
        {
            # measured on 200 Lift demos at (0, 0) (docs/benchmarks/policies.md): lr 1e-3 with 76 px crops reaches
            # 29/50 in 10 epochs and 47/50 in 30; lr 1e-4 for 30 epochs on 50 demos reached 0/20
            "cpu": {**_CPU_ENCODER, "batch_size": 32, "epochs": 30, "learning_rate": 1e-3, "crop": 76},
            "paper": {**_PAPER_ENCODER, "batch_size": 16, "epochs": 600, "actor_layers": (1024, 1024)},
            "tiny": _TINY,
        },
        finetune_presets={
            # measured on 200 Lift demos (docs/benchmarks/fine-tuning.md): 500 steps at a constant 1e-3 kept
            # 20/30 at (0, 0) after D0 ∪ Dθ (π0: 29/30); warm-up + cosine over 3 epochs kept 28/30 and
            # learnt θ as well (26/30); carrying π0's Adam moments did not help (20/30 at θ)
            "cpu": {"learning_rate": 1e-3, "warmup_steps": 100, "schedule": "cosine", "epochs": 3},
            "paper": {"epochs": 50},  # the paper's fine-tune length
        },
    ),
    "bc_rnn": Family(
        "bc_rnn",
        BCRNNPolicy,
        {
            # a sample is a 10-step sequence, so one epoch sees every frame ten times
            "cpu": {**_CPU_ENCODER, "batch_size": 16, "epochs": 3, "seq_length": 10, "rnn_hidden": 200},
            "paper": {**_PAPER_ENCODER, "batch_size": 16, "epochs": 600, "seq_length": 10, "rnn_hidden": 1000},
            "tiny": {**_TINY, "seq_length": 4, "rnn_hidden": 32, "rnn_layers": 1},
        },
    ),
    "bc_transformer": Family(
        "bc_transformer",
        BCTransformerPolicy,
        {
            "cpu": {**_CPU_ENCODER, "batch_size": 16, "epochs": 10, "frame_stack": 4, "embed_dim": 64, "layers": 2},
            "paper": {
                **_PAPER_ENCODER,
                "batch_size": 16,
                "epochs": 600,
                "frame_stack": 10,
                "embed_dim": 512,
                "layers": 6,
                "heads": 8,
                "gmm": True,
            },
            # batch 32: memorizes 3 Lift demos in 1,000 steps (batch 8: 1 of 3)
            "tiny": {**_TINY, "batch_size": 32, "frame_stack": 3, "embed_dim": 32, "layers": 1, "heads": 2},
        },
    ),
    "bcq": Family(
        "bcq",
        BCQPolicy,
        {
            # cpu departs from robomimic in one more place: 10 candidate actions per step instead of 100 (each
            # candidate runs the critic's image encoder; with 100 a rollout step took 0.4-0.8 s here)
            "cpu": {**_CPU_ENCODER, "batch_size": 16, "epochs": 2, "actor_layers": (128, 128), "rollout_samples": 10},
            "paper": {**_PAPER_ENCODER, "batch_size": 16, "epochs": 600, "actor_layers": (300, 400)},
            "tiny": {**_TINY, "critic_layers": (32, 32), "rollout_samples": 10},
        },
    ),
}
