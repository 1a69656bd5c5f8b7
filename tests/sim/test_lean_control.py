"""The lean control substeps: bit-identical physics to robosuite's controller, and really in use."""

import numpy as np
import pytest
from robosuite.controllers.parts.arm.osc import OperationalSpaceController

from vantage.errors import VantageError
from vantage.sim.env import ViewpointEnv
from vantage.sim.experts import make_expert
from vantage.sim.lean_control import as_slice, install_lean_control, lean_control_supported
from vantage.sim.tasks import TASKS


def stock_and_lean(task: str, **kwargs) -> tuple[ViewpointEnv, ViewpointEnv]:
    stock = ViewpointEnv(task, seed=3, images=False, control="robosuite", **kwargs)
    lean = ViewpointEnv(task, seed=3, images=False, control="lean", **kwargs)
    assert (stock.control, lean.control) == ("robosuite", "lean")
    return stock, lean


def assert_same(stock: ViewpointEnv, lean: ViewpointEnv, obs_a: dict, obs_b: dict) -> None:
    assert np.array_equal(stock.get_state(), lean.get_state())
    assert np.array_equal(stock.sim.data.ctrl, lean.sim.data.ctrl)
    assert obs_a.keys() == obs_b.keys()
    for key in obs_a:
        assert np.array_equal(obs_a[key], obs_b[key]), key


@pytest.mark.parametrize("task", list(TASKS))
def test_random_actions_give_bit_identical_states_over_two_episodes(task):
    """Two episodes: the second runs on the controllers robosuite rebuilds at reset."""
    stock, lean = stock_and_lean(task)
    actions = np.random.default_rng(7).uniform(-1, 1, (60, stock.action_dim))
    with stock, lean:
        for episode in range(2):
            assert_same(stock, lean, stock.reset(seed=episode), lean.reset(seed=episode))
            for action in actions:
                obs_a, reward_a, _, _ = stock.step(action)
                obs_b, reward_b, _, _ = lean.step(action)
                assert reward_a == reward_b
                assert_same(stock, lean, obs_a, obs_b)


def test_a_scripted_grasp_and_lift_is_bit_identical_and_succeeds_in_both():
    """Contact, a closing gripper and a lifted cube: the states robosuite's controller is most sensitive to."""
    stock, lean = stock_and_lean("Lift")
    with stock, lean:
        obs_a, obs_b = stock.reset(seed=0), lean.reset(seed=0)
        expert = make_expert("Lift", stock)
        expert.reset()
        for _ in range(stock.task.horizon):
            action = expert.act(obs_a)
            obs_a, *_ = stock.step(action)
            obs_b, *_ = lean.step(action)
            assert_same(stock, lean, obs_a, obs_b)
            if stock.is_success():
                break
        assert stock.is_success() and lean.is_success()


def test_a_hard_reset_rebuilds_the_plan_on_the_new_model():
    stock, lean = stock_and_lean("Lift", hard_reset=True)
    actions = np.random.default_rng(1).uniform(-1, 1, (20, stock.action_dim))
    with stock, lean:
        for episode in range(2):
            stock.reset(seed=episode)
            lean.reset(seed=episode)
            for action in actions:
                stock.step(action)
                lean.step(action)
            assert np.array_equal(stock.get_state(), lean.get_state())


def test_the_lean_path_replaces_robosuites_arm_controller_between_actions(monkeypatch):
    calls = {"n": 0}
    stock_run = OperationalSpaceController.run_controller

    def counted(self):
        calls["n"] += 1
        return stock_run(self)

    monkeypatch.setattr(OperationalSpaceController, "run_controller", counted)
    steps = 4
    per_step = {}
    for control in ("robosuite", "lean"):
        with ViewpointEnv("Lift", seed=0, images=False, control=control) as env:
            env.reset(seed=0)
            calls["n"] = 0
            for _ in range(steps):
                env.step(np.zeros(env.action_dim))
            per_step[control] = calls["n"] / steps
    substeps = int(env.env.control_timestep / env.env.model_timestep)
    assert per_step == {"robosuite": substeps, "lean": 1}  # only the substep a new action arrives at


def test_an_unsupported_controller_is_left_to_robosuite():
    with ViewpointEnv("Lift", seed=0, images=False, control="robosuite") as env:
        assert lean_control_supported(env.env)
        env.env.lite_physics = False  # full physics forwards the model inside the controller's update
        assert not lean_control_supported(env.env)
        assert install_lean_control(env.env) is False
        assert "_pre_action" not in vars(env.env)


def test_an_unknown_control_path_is_one_line():
    with pytest.raises(VantageError, match="unknown control path 'fast'"):
        ViewpointEnv("Lift", images=False, control="fast")


def test_consecutive_indices_become_a_slice_and_others_stay_as_given():
    assert as_slice(np.arange(3, 10)) == slice(3, 10)
    assert as_slice([0, 1, 2]) == slice(0, 3)
    gaps = np.array([0, 2, 3])
    assert as_slice(gaps) is gaps
    descending = np.array([2, 1, 0])
    assert as_slice(descending) is descending
    assert as_slice(np.array([], dtype=int)).size == 0
    data = np.arange(20.0)
    for index in (np.arange(4, 11), np.array([1, 5, 6])):
        assert np.array_equal(data[as_slice(index)], data[index])
