"""Render profiles: fewer triangles for the renderer only, close pixels, the same physics."""

import mujoco
import numpy as np
import pytest

from vantage.errors import VantageError
from vantage.sim.env import ViewpointEnv
from vantage.sim.meshes import RENDER_PROFILES, render_model, triangles, visual_meshes, welded
from vantage.viewpoints import Viewpoint


@pytest.fixture(scope="module")
def env():
    with ViewpointEnv("Lift", seed=0, camera=Viewpoint(30, 15)) as env:
        env.reset(seed=3)
        yield env


def test_welding_joins_the_copies_of_a_corner():
    # a unit quad stored as two triangles with their own copies of the shared corners, plus a sliver
    vertices = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    faces = np.array([[0, 1, 2], [3, 4, 5], [0, 3, 1]])
    points, kept = welded(vertices, faces)
    assert len(points) == 4 and len(kept) == 2  # the sliver (two corners at one point) is dropped
    assert {tuple(points[i]) for i in kept.ravel()} == {(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)}


def test_full_is_the_model_itself_and_unknown_profiles_are_refused(env):
    model = env.sim.model._model
    assert render_model(model, "full") is model
    with pytest.raises(VantageError, match="unknown render profile 'fast'"):
        render_model(model, "fast")
    with pytest.raises(VantageError, match="renderer='fast'"):
        ViewpointEnv("Lift", renderer="robosuite", profile="faces25")


def test_a_profile_draws_fewer_triangles_and_leaves_the_simulator_model_alone(env):
    model = env.sim.model._model
    before = (model.mesh_facenum.copy(), model.mesh_vert.copy())
    light = render_model(model, "faces25")
    meshes = visual_meshes(model)
    assert triangles(light, meshes) < 0.35 * triangles(model, meshes)
    assert np.array_equal(model.mesh_facenum, before[0]) and np.array_equal(model.mesh_vert, before[1])
    collision_only = {int(model.geom_dataid[g]) for g in range(model.ngeom) if model.geom_group[g] == 0} - set(meshes)
    for mesh in collision_only:  # meshes no visual geom draws keep every face
        assert light.mesh_facenum[mesh] == model.mesh_facenum[mesh]
    assert light.nbody == model.nbody and light.ngeom == model.ngeom


@pytest.mark.parametrize("profile", [p for p in RENDER_PROFILES if p != "full"])
def test_simplified_images_stay_close_and_the_physics_is_identical(profile):
    """Two environments, full and simplified, stepped with the same actions: the same states, images
    a little different (the profile changes pixels) and close (mean under 4 grey levels)."""
    actions = np.random.default_rng(0).uniform(-1, 1, (8, 7))
    runs = {}
    for name in ("full", profile):
        with ViewpointEnv("Lift", seed=0, camera=Viewpoint(30, 15), profile=name) as env:
            frames, states = [env.reset(seed=5)[env.image_key]], []
            for action in actions:
                obs, *_ = env.step(action)
                frames.append(obs[env.image_key])
                states.append(env.get_state())
            runs[name] = (np.stack(frames), np.stack(states))
    (full_frames, full_states), (frames, states) = runs["full"], runs[profile]
    assert np.array_equal(states, full_states)
    difference = np.abs(frames.astype(int) - full_frames.astype(int)).mean()
    assert 0 < difference < 4.0, difference


def test_the_renderer_reads_the_simulators_data_and_camera(env):
    """A profile renders the live camera pose: moving the camera changes its image as it changes full's."""
    from vantage.sim.render import FastRenderer

    model, data = env.sim.model._model, env.sim.data._data
    renderers = {name: FastRenderer(model, "agentview", 48, 48, profile=name) for name in ("full", "faces25")}
    try:
        images = {}
        for view in (Viewpoint(30, 15), Viewpoint(-60, 30)):
            env.set_camera(view)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)
            images[view] = {name: r.render(data).astype(int) for name, r in renderers.items()}
        a, b = images.values()
        assert np.abs(a["full"] - b["full"]).mean() > 10  # the views differ a lot
        for view_images in (a, b):  # each view's simplified image is close to its full one
            assert np.abs(view_images["full"] - view_images["faces25"]).mean() < 4.0
    finally:
        for r in renderers.values():
            r.close()
