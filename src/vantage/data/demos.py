"""Record demonstrations as simulator states and write them as a robomimic HDF5 file.

Only states, actions and low-dim observations are recorded; camera images are rendered later
from any viewpoint (:mod:`vantage.data.render`). Only successful episodes are kept, and the file
records how many were attempted and kept.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from vantage.data.hdf5 import FORMAT_VERSION, LOW_DIM_KEYS, ROBOSUITE_ENV_TYPE, train_valid_split, write_masks
from vantage.fileio import atomic_path
from vantage.sim.tasks import TaskSpec

# robosuite's observation name for each dataset key that differs
_OBS_SOURCE = {"object": "object-state"}


@dataclass
class Episode:
    """One recorded rollout: T actions and the T states they were taken from (robomimic convention)."""

    seed: int
    states: np.ndarray  # (T, D)
    actions: np.ndarray  # (T, A)
    rewards: np.ndarray  # (T,)
    dones: np.ndarray  # (T,)
    obs: dict[str, np.ndarray]  # key -> (T, ...), the observation each action was chosen from
    model_xml: str
    success: bool

    def __len__(self) -> int:
        return len(self.actions)


def low_dim(obs: dict[str, Any]) -> dict[str, np.ndarray]:
    """The dataset's low-dim keys from a robosuite observation."""
    return {key: np.asarray(obs[_OBS_SOURCE.get(key, key)], dtype=np.float64) for key in LOW_DIM_KEYS}


def record_episode(env: Any, policy: Any, seed: int, *, hold: int = 0, action_noise: float = 0.0) -> Episode:
    """Roll out ``policy`` (an :class:`~vantage.sim.env.Actor` acting in ``env``, e.g. a scripted
    expert) in a :class:`~vantage.sim.env.ViewpointEnv` from the scene of ``seed``.

    The episode ends at success (after ``hold`` more steps, so the success is stable in the
    data) or at the task horizon. ``action_noise`` σ > 0 injects noise as DART does (Laskey et al.,
    2017, "DART: Noise Injection for Robust Imitation Learning"): the action executed is the
    expert's with N(0, σ²) added to its translation components (clipped to [-1, 1]), the action
    recorded is the expert's own. The data then holds the expert's corrections from states off its
    own path, the states a learner's small errors lead to; the noise is seeded by ``seed``.
    """
    obs = env.reset(seed=seed)
    policy.reset()
    xml = env.sim.model.get_xml()
    noise = np.random.default_rng([seed, 0xDA27]) if action_noise > 0 else None
    states, actions, rewards, dones, observed = [], [], [], [], []
    success, after = False, 0
    for _ in range(env.task.horizon):
        action = np.asarray(policy.act(obs), dtype=np.float64)
        states.append(env.get_state())
        observed.append(low_dim(obs))
        executed = action
        if noise is not None:
            executed = action.copy()
            executed[:3] = np.clip(action[:3] + noise.normal(0.0, action_noise, 3), -1.0, 1.0)
        obs, reward, done, _ = env.step(executed)
        actions.append(action)
        rewards.append(reward)
        success = success or env.is_success()
        after += int(success)
        finished = done or (success and after > hold)
        dones.append(float(finished))
        if finished:
            break
    return Episode(
        seed=seed,
        states=np.asarray(states),
        actions=np.asarray(actions),
        rewards=np.asarray(rewards, dtype=np.float64),
        dones=np.asarray(dones, dtype=np.float64),
        obs={key: np.asarray([o[key] for o in observed]) for key in LOW_DIM_KEYS},
        model_xml=xml,
        success=success,
    )


def env_args_for(task: TaskSpec) -> dict[str, Any]:
    """robomimic's ``env_args``: what a reader needs to rebuild the environment."""
    import robosuite
    from robosuite.controllers import load_composite_controller_config

    return {
        "env_name": task.env_name,
        "type": ROBOSUITE_ENV_TYPE,
        "env_type": ROBOSUITE_ENV_TYPE,
        "env_version": robosuite.__version__,
        "env_kwargs": {
            "robots": [task.robot],
            "controller_configs": load_composite_controller_config(controller="BASIC", robot=task.robot),
            "control_freq": task.control_freq,
            "reward_shaping": False,
            "ignore_done": True,
            "use_object_obs": True,
            "camera_names": [task.camera],
            **task.env_kwargs,
        },
    }


def write_demos(
    path: str | os.PathLike[str],
    task: TaskSpec,
    episodes: Sequence[Episode],
    *,
    attempted: int,
    seed: int,
    valid_fraction: float = 0.1,
    action_noise: float = 0.0,
) -> Path:
    """Write successful ``episodes`` as demo_0 … demo_{n-1}, atomically (temporary path, rename);
    ``action_noise``: the σ they were recorded with (:func:`record_episode`), kept in the file's attributes."""
    kept = [ep for ep in episodes if ep.success]
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as f:
        data = f.create_group("data")
        names = []
        for index, ep in enumerate(kept):
            name = f"demo_{index}"
            names.append(name)
            group = data.create_group(name)
            group.create_dataset("states", data=ep.states)
            group.create_dataset("actions", data=ep.actions)
            group.create_dataset("rewards", data=ep.rewards)
            group.create_dataset("dones", data=ep.dones)
            for key, values in ep.obs.items():
                group.create_dataset(f"obs/{key}", data=values)
            group.attrs["num_samples"] = len(ep)
            group.attrs["model_file"] = ep.model_xml
            group.attrs["vantage_seed"] = ep.seed
        data.attrs["total"] = int(sum(len(ep) for ep in kept))
        data.attrs["env_args"] = json.dumps(env_args_for(task))
        data.attrs["vantage_task"] = task.name
        data.attrs["vantage_attempted"] = attempted
        data.attrs["vantage_kept"] = len(kept)
        data.attrs["vantage_seed"] = seed
        data.attrs["vantage_format"] = FORMAT_VERSION
        data.attrs["vantage_views"] = "[]"
        if action_noise > 0:  # the recorded actions are the expert's, not the ones executed
            data.attrs["vantage_action_noise"] = float(action_noise)
        write_masks(f, train_valid_split(names, valid_fraction, seed))
    return Path(path)
