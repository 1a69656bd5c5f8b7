"""Randomized scenery: robosuite's modders redraw the arena and lights of a renderer's copy of the model,
a look per seed, the same look for the same seed, and robosuite's own look back when asked."""

import copy

import mujoco
import numpy as np
import pytest

from vantage.errors import VantageError
from vantage.evaluation import EvaluationProtocol
from vantage.sim.env import ViewpointEnv
from vantage.sim.render import FastRenderer
from vantage.sim.scenery import LOOK_FIELDS, Scenery, SceneryStyler, arena_geom_names

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def lift_env():
    with ViewpointEnv("Lift", seed=0, image_size=48) as env:
        env.reset(seed=5)
        yield env


def _fields(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    return {field: getattr(model, field).copy() for field in LOOK_FIELDS}


def test_a_look_redraws_the_arena_and_lights_only_and_comes_back(lift_env):
    model = copy.deepcopy(lift_env.sim.model._model)
    own = _fields(model)
    styler = SceneryStyler(model)
    changed = styler.restyle(7)
    arena = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in arena_geom_names(model)}
    moved = set(np.flatnonzero(np.any(model.geom_rgba != own["geom_rgba"], axis=1)).tolist())
    assert moved and moved <= arena  # the robot's and the cube's colours are kept
    assert not np.array_equal(model.light_diffuse, own["light_diffuse"])
    cube = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXTURE, "cube_redwood")
    start, size = model.tex_adr[cube], model.tex_height[cube] * model.tex_width[cube] * 3
    assert cube not in changed
    assert np.array_equal(model.tex_data[start : start + size], own["tex_data"][start : start + size])
    assert not np.array_equal(model.tex_data, own["tex_data"])
    seven = _fields(model)
    styler.restyle(8)
    assert not np.array_equal(model.tex_data, seven["tex_data"])
    styler.restyle(7)  # the same seed, the same look
    assert all(np.array_equal(getattr(model, f), v) for f, v in seven.items())
    styler.restyle(None)  # robosuite's own look, every field as it was
    assert all(np.array_equal(getattr(model, f), v) for f, v in own.items())


def test_a_restyled_renderer_draws_each_look_the_same_way_every_time(lift_env):
    model, data = lift_env.sim.model._model, lift_env.sim.data._data
    plain = FastRenderer(model, "agentview", 48, 48)
    styled = FastRenderer(model, "agentview", 48, 48, restylable=True, profile="full")
    try:
        own = plain.render(data)
        assert np.array_equal(
            styled.render(data), FastRenderer(model, "agentview", 48, 48, profile="full").render(data)
        )
        styled.restyle(3)
        three = styled.render(data)
        styled.restyle(4)
        four = styled.render(data)
        styled.restyle(3)
        assert np.array_equal(styled.render(data), three)
        assert np.abs(three.astype(int) - four.astype(int)).mean() > 5
        with pytest.raises(VantageError, match="restylable=True"):
            plain.restyle(3)
        assert np.array_equal(plain.render(data), own)  # the simulator's model was never touched
    finally:
        plain.close()
        styled.close()


def test_an_environment_draws_a_look_per_scene_and_keeps_its_physics():
    randomized = Scenery("randomized", seed=1)
    with (
        ViewpointEnv("Lift", seed=0, image_size=48, scenery=randomized) as env,
        ViewpointEnv("Lift", seed=0, image_size=48) as fixed,
    ):
        first = env.reset(seed=11)
        again = env.reset(seed=11)
        other = env.reset(seed=12)
        plain = fixed.reset(seed=11)
        image = env.image_key
        assert np.array_equal(first[image], again[image])
        assert not np.array_equal(first[image], other[image])
        assert not np.array_equal(first[image], plain[image])
        assert np.array_equal(first["robot0_eef_pos"], plain["robot0_eef_pos"])
        env.reset(seed=11)
        for _ in range(3):
            step, *_ = env.step(np.zeros(env.action_dim))
            base, *_ = fixed.step(np.zeros(fixed.action_dim))
        assert np.array_equal(step["robot0_eef_pos"], base["robot0_eef_pos"])
    with ViewpointEnv("Lift", seed=0, image_size=48, scenery=randomized) as other:
        other.share_renderer(env)  # side by side, each draws its own episode's look
        assert other._renderer_owner is None
    with pytest.raises(VantageError, match="renderer='fast'"):
        ViewpointEnv("Lift", renderer="robosuite", scenery=randomized)


def test_looks_are_named_by_seed_and_draw_and_bad_kinds_are_one_line():
    a = Scenery("randomized", seed=0)
    assert a.look(5) == Scenery("randomized", seed=0).look(5)
    assert len({a.look(5), a.look(6), Scenery("randomized", seed=1).look(5), a.look("demo_5")}) == 4
    with pytest.raises(VantageError, match="scenery = sunny: use one of fixed, randomized"):
        Scenery("sunny")


def test_a_randomized_protocol_says_so_and_a_fixed_one_keeps_its_record():
    fixed = EvaluationProtocol("Lift", 2)
    assert "scenery" not in fixed.record()
    randomized = EvaluationProtocol("Lift", 2, scenery=Scenery("randomized", seed=4))
    assert randomized.record()["scenery"] == {"kind": "randomized", "seed": 4}
