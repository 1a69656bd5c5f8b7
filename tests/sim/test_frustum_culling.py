"""The fast renderer's frustum culling: the same images with fewer meshes drawn, and only where that holds."""

import mujoco
import numpy as np
import pytest

from vantage.sim.env import ViewpointEnv
from vantage.sim.render import FastRenderer
from vantage.viewpoints import REFERENCE_PATHS, Viewpoint, grid67


def scenes(env: ViewpointEnv, views: list[Viewpoint], rng: np.random.Generator):
    """For each view: a seeded scene stepped a few random actions, its kinematics current."""
    model, data = env.sim.model._model, env.sim.data._data
    for index, view in enumerate(views):
        env.set_camera(view)
        env.reset(seed=index)
        for _ in range(int(rng.integers(1, 20))):
            env.step(rng.uniform(-1, 1, env.action_dim))
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        yield data


@pytest.mark.parametrize("task", ["Lift", "PickPlaceCan", "NutAssemblySquare"])
def test_culled_frames_equal_frames_that_draw_every_geom(task):
    env = ViewpointEnv(task, images=False)
    model = env.sim.model._model
    culling = FastRenderer(model, env.task.camera, 84, 84)
    drawing_all = FastRenderer(model, env.task.camera, 84, 84, culling=False)
    assert culling.culler is not None and drawing_all.culler is None
    skipped = []
    with env:
        for data in scenes(env, grid67()[::6], np.random.default_rng(0)):
            image = culling.render(data)
            skipped.append(len(culling.culler.outside(culling._renderer.scene, data)))
            assert np.array_equal(image, drawing_all.render(data))
    culling.close()
    drawing_all.close()
    assert max(skipped) > 0, "no view skipped a mesh: the culler does nothing"


def test_a_moving_camera_sees_the_same_frames_with_and_without_culling():
    path = REFERENCE_PATHS[0]
    culled = ViewpointEnv("Lift", camera=path, seed=0)
    every = ViewpointEnv("Lift", camera=path, seed=0, culling=False)
    action = np.full(culled.action_dim, 0.2)
    with culled, every:
        assert np.array_equal(culled.reset(seed=3)[culled.image_key], every.reset(seed=3)[every.image_key])
        for _ in range(8):
            assert np.array_equal(culled.step(action)[0][culled.image_key], every.step(action)[0][every.image_key])


def test_culling_is_off_where_outside_geoms_could_show_inside_the_view():
    env = ViewpointEnv("Lift", images=False)
    with env:
        model = env.sim.model._model
        reflecting = FastRenderer(model, env.task.camera, 32, 32, fast=False)  # reflections on
        assert reflecting.culler is None
        reflecting.close()
        shadowed = mujoco.MjModel.from_xml_string("""
            <mujoco><worldbody>
              <light pos="0 0 3" castshadow="true"/><camera name="agentview" pos="0 -2 1" xyaxes="1 0 0 0 0.5 1"/>
              <geom type="box" size="1 1 0.1"/>
            </worldbody></mujoco>""")
        renderer = FastRenderer(shadowed, "agentview", 32, 32)
        assert renderer.culler is None, "a shadow-casting light: a geom outside the view casts into it"
        renderer.close()
