"""Scripted experts: they succeed, stay in the action box, are deterministic, and record replayable episodes."""

import numpy as np
import pytest

from vantage.data.demos import Episode, record_episode
from vantage.data.hdf5 import LOW_DIM_KEYS
from vantage.errors import VantageError
from vantage.sim.env import ViewpointEnv
from vantage.sim.experts import make_expert, nearest_equivalent

OBJECT_KEY = "object"

SEEDS = (0, 1, 2)


@pytest.fixture(scope="module", params=["Lift", "PickPlaceCan", "NutAssemblySquare"])
def recorded(request) -> tuple[ViewpointEnv, dict[int, Episode]]:
    """One environment per task and its expert's episodes on a few seeds (shared: episodes cost seconds)."""
    env = ViewpointEnv(request.param, seed=0, images=False)
    expert = make_expert(request.param, env)
    records = {seed: record_episode(env, expert, seed) for seed in SEEDS}
    yield env, records
    env.close()


def test_expert_succeeds_within_the_horizon(recorded):
    env, records = recorded
    for seed, record in records.items():
        assert record.success, f"{env.task.name} seed {seed} failed"
        assert len(record) < env.task.horizon
        env.reset(seed=seed)
        assert not env.is_success(), "the task must not be solved before the expert acts"


def test_actions_stay_in_the_box(recorded):
    _, records = recorded
    for record in records.values():
        assert record.actions.shape[1] == 7
        assert np.all(np.isfinite(record.actions))
        assert np.abs(record.actions).max() <= 1.0


def test_record_arrays_have_consistent_lengths(recorded):
    env, records = recorded
    for record in records.values():
        t = len(record)
        assert record.states.shape == (t, env.get_state().shape[0])
        assert record.rewards.shape == (t,) and record.dones.shape == (t,)
        assert record.dones[-1] == 1 and record.dones[:-1].sum() == 0
        assert record.rewards[-1] == 1.0, "the episode ends on the step that reaches success"
        assert set(record.obs) == set(LOW_DIM_KEYS)
        for key, values in record.obs.items():
            assert len(values) == t, key
        assert record.obs["robot0_eef_pos"].shape == (t, 3)
        assert record.obs["robot0_eef_quat"].shape == (t, 4)
        assert record.obs["robot0_gripper_qpos"].shape == (t, 2)
        assert record.model_xml.lstrip().startswith("<mujoco")


def test_recorded_state_and_obs_come_before_each_action(recorded):
    env, records = recorded
    record = records[SEEDS[0]]
    first_obs = env.reset(seed=record.seed)
    assert np.array_equal(record.states[0], env.get_state())
    assert np.allclose(record.obs["robot0_eef_pos"][0], first_obs["robot0_eef_pos"])
    assert np.allclose(record.obs[OBJECT_KEY][0], first_obs["object-state"])


def test_same_seed_gives_identical_actions_and_states(recorded):
    env, records = recorded
    again = record_episode(env, make_expert(env.task.name, env), SEEDS[0])
    first = records[SEEDS[0]]
    assert np.array_equal(again.actions, first.actions)
    assert np.array_equal(again.states, first.states)


def test_different_seeds_give_different_scenes(recorded):
    _, records = recorded
    a, b = records[SEEDS[0]], records[SEEDS[1]]
    assert not np.allclose(a.obs[OBJECT_KEY][0], b.obs[OBJECT_KEY][0])


def test_replaying_actions_from_the_first_state_reproduces_the_states(recorded):
    """robomimic's playback: restore states[0], step the recorded actions, compare every state."""
    env, records = recorded
    record = records[SEEDS[1]]
    env.reset(seed=record.seed)
    env.set_state(record.states[0])
    errors = []
    for t, action in enumerate(record.actions):
        errors.append(np.abs(env.get_state() - record.states[t]).max())
        env.step(action)
    assert max(errors) < 1e-6
    assert env.is_success()


class HoldStill:
    """An actor that never moves: what it records must be its own zeros, whatever noise moved the arm."""

    def reset(self) -> None:
        pass

    def act(self, obs) -> np.ndarray:
        return np.zeros(7)


def test_dart_noise_moves_the_arm_and_records_the_actors_own_actions():
    with ViewpointEnv("Lift", seed=0, images=False) as env:
        still = record_episode(env, HoldStill(), 0)
        pushed = record_episode(env, HoldStill(), 0, action_noise=0.2)
        again = record_episode(env, HoldStill(), 0, action_noise=0.2)
    assert np.all(pushed.actions == 0.0)
    drift = np.abs(pushed.obs["robot0_eef_pos"] - still.obs["robot0_eef_pos"]).max()
    assert drift > 0.01, "the executed noise should have moved the hand"
    assert np.array_equal(pushed.states, again.states)  # the noise is seeded by the episode's seed


def replay_errors(env: ViewpointEnv, record: Episode, steps: int | None = None) -> list[float]:
    """Step the recorded actions from where ``env`` is; each step's largest state error against the record."""
    errors = []
    for t, action in enumerate(record.actions[:steps]):
        errors.append(float(np.abs(env.get_state() - record.states[t]).max()))
        env.step(action)
    return errors


def test_an_episode_restored_with_its_seed_replays_its_recording_exactly(recorded):
    env, records = recorded
    record = records[SEEDS[1]]
    env.reset(seed=SEEDS[2])
    env.reset_to(record.states[0], seed=record.seed)
    assert max(replay_errors(env, record)) < 1e-9
    assert env.is_success()


def test_an_episode_restored_over_another_scenes_reset_starts_with_its_own_controller_references(recorded):
    """Without the seed, ``reset_to`` follows another scene's reset: the controllers must still start
    from the restored posture (not the drawn scene's), so the first steps stay on the recording."""
    env, records = recorded
    record = records[SEEDS[1]]
    env.reset(seed=SEEDS[2])
    env.reset_to(record.states[0])
    assert max(replay_errors(env, record, steps=10)) < 1e-5  # the other scene's references: about 0.1


def test_expert_holds_still_after_success(recorded):
    env, records = recorded
    expert = make_expert(env.task.name, env)
    record = record_episode(env, expert, SEEDS[2], hold=5)
    assert len(record) == len(records[SEEDS[2]]) + 5
    assert np.all(record.actions[-5:, :6] == 0.0)
    assert env.is_success()


def test_an_empty_grasp_goes_back_to_approach(recorded):
    """Closing on nothing (here: in the air, far above the object) must not carry on to lift."""
    env, _ = recorded
    expert = make_expert(env.task.name, env)
    obs = env.reset(seed=SEEDS[0])
    expert.reset()
    expert._goto("grasp")
    phases = []
    for _ in range(expert.grasp_steps + 1):
        obs, *_ = env.step(expert.act(obs))
        phases.append(expert.phase)
    assert phases[-1] == "approach"
    assert "lift" not in phases


def test_unknown_task_is_a_vantage_error():
    with pytest.raises(VantageError, match=r"unknown task 'Stack': choose one of Lift, PickPlaceCan"):
        make_expert("Stack", None)


def test_nearest_equivalent_picks_the_closest_symmetric_angle():
    assert nearest_equivalent(0.1, np.pi / 2, np.pi / 2) == pytest.approx(0.1 + np.pi / 2)
    assert nearest_equivalent(-3.0, 0.0, 2 * np.pi) == pytest.approx(-3.0)
    assert nearest_equivalent(3.0, -3.0, 2 * np.pi) == pytest.approx(3.0 - 2 * np.pi)


def test_experts_read_the_scene_only_through_the_envs_readings():
    """No robosuite field in the experts: the env's readings are the one place that knows them."""
    import inspect

    from vantage.sim import experts

    source = inspect.getsource(experts)
    for field in ("env.sim", "env.env", "_ref_", "robots[", "body_id", "getattr("):
        assert field not in source, f"sim/experts.py reaches past the env's readings: {field!r}"


def test_env_readings_match_robosuites_own_fields(recorded):
    env, _ = recorded
    env.reset(seed=SEEDS[0])
    robot = env.env.robots[0]
    fingers = env.sim.data.qpos[robot._ref_gripper_joint_pos_indexes["right"]]
    assert env.finger_opening() == pytest.approx(float(fingers[0] - fingers[1]), abs=0)
    pos, rot = env.grip_site_pose()
    site = env.sim.model.site_name2id("gripper0_right_grip_site")
    assert np.array_equal(pos, env.sim.data.site_xpos[site]) and np.allclose(rot @ rot.T, np.eye(3))
    pos[0] += 1.0  # a copy: editing it leaves the simulation alone
    assert not np.allclose(env.grip_site_pose()[0], pos)
    if env.task.name == "PickPlaceCan":
        assert env.placement_goal("can").shape == (3,)
    else:
        with pytest.raises(VantageError, match="has no placement goals"):
            env.placement_goal("can")
