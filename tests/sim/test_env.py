"""The simulator camera: placed at θ, kept across resets, moved along paths; seeding; robosuite parity."""

import numpy as np
import pytest

from vantage.errors import VantageError
from vantage.sim.env import ViewpointEnv
from vantage.sim.tasks import TASKS, get_task
from vantage.viewpoints import REFERENCE_PATHS, Viewpoint

ZERO = np.zeros(7)


def mad(a: np.ndarray, b: np.ndarray) -> float:
    """Mean absolute pixel difference in 0–255 units."""
    return float(np.abs(a.astype(float) - b.astype(float)).mean())


@pytest.fixture(scope="module")
def fast_env():
    with ViewpointEnv("Lift", seed=0) as env:
        yield env


@pytest.fixture(scope="module")
def robosuite_env():
    with ViewpointEnv("Lift", seed=0, renderer="robosuite") as env:
        yield env


def assert_camera_at(env: ViewpointEnv, view: Viewpoint) -> None:
    expected = env.task.rig.pose_for(view)
    assert np.allclose(env.camera_pose.pos, expected.pos, atol=1e-9)
    assert np.allclose(env.camera_pose.quat_wxyz, expected.quat_wxyz, atol=1e-9)


@pytest.mark.parametrize("name", list(TASKS))
def test_registry_matches_the_live_default_camera(name):
    task = get_task(name)
    with ViewpointEnv(task, seed=0) as env:
        env.set_camera(Viewpoint(0, 0))
        raw = env.env.sim.model
        cid = raw.camera_name2id("agentview")
        # the live model was built by robosuite, not by us: the registry must describe it
        assert np.allclose(raw.cam_pos[cid], task.rig.default.pos, atol=1e-6)
        assert np.allclose(raw.cam_quat[cid], task.rig.default.quat_wxyz, atol=2e-3)
        obs = env.reset(seed=0)
        assert obs["agentview_image"].shape == (84, 84, 3)
        assert env.action_dim == 7


def test_fast_image_matches_robosuite_camera_observation(fast_env, robosuite_env):
    rng = np.random.default_rng(0)
    fast_env.set_camera(Viewpoint(0, 0))
    robosuite_env.set_camera(Viewpoint(0, 0))
    first_fast, first_rs = fast_env.reset(seed=5), robosuite_env.reset(seed=5)
    diffs = [mad(first_fast["agentview_image"], first_rs["agentview_image"])]
    for _ in range(8):
        action = rng.uniform(-1, 1, 7)
        obs_fast, *_ = fast_env.step(action)
        obs_rs, *_ = robosuite_env.step(action)
        assert np.array_equal(fast_env.get_state(), robosuite_env.get_state())
        diffs.append(mad(obs_fast["agentview_image"], obs_rs["agentview_image"]))
    assert max(diffs) < 4.0, diffs  # same scene; only anti-aliasing and reflections differ
    # the tolerance is meaningful: another state or view is far further away than that
    other = fast_env.reset(seed=6)
    fast_env.set_camera(Viewpoint(30, 15))
    assert mad(fast_env.render(), first_rs["agentview_image"]) > 10 * max(diffs)
    assert mad(other["agentview_image"], first_fast["agentview_image"]) > 0


def test_images_at_different_views_differ(fast_env):
    fast_env.reset(seed=1)
    images = []
    for view in [Viewpoint(0, 0), Viewpoint(30, 15), Viewpoint(-60, -30), Viewpoint(0, 45)]:
        fast_env.set_camera(view)
        images.append(fast_env.render())
    for i in range(len(images)):
        for j in range(i + 1, len(images)):
            assert mad(images[i], images[j]) > 5.0


@pytest.mark.parametrize("renderer", ["fast", "robosuite"])
def test_camera_survives_reset_and_first_observation_shows_the_view(renderer, fast_env, robosuite_env):
    env = fast_env if renderer == "fast" else robosuite_env
    view = Viewpoint(45, 30)
    env.set_camera(Viewpoint(0, 0))
    default_first = env.reset(seed=2)["agentview_image"]
    env.set_camera(view)
    for _ in range(2):
        first = env.reset(seed=2)["agentview_image"]
        assert_camera_at(env, view)
        assert mad(first, default_first) > 5.0
        assert mad(first, env.render()) < 1e-9  # the first frame is the camera at θ, not a stale one


def test_camera_survives_a_hard_reset_that_rebuilds_the_model():
    view = Viewpoint(-30, 15)
    with ViewpointEnv("Lift", seed=0, camera=view, hard_reset=True) as env:
        model_before = env.sim.model._model
        first = env.reset(seed=0)["agentview_image"]
        assert env.sim.model._model is not model_before  # robosuite really rebuilt it
        assert_camera_at(env, view)
        assert mad(first, env.render()) < 1e-9
        env.set_camera(Viewpoint(0, 0))
        assert mad(first, env.render()) > 5.0


def test_dynamic_path_moves_the_camera_every_step(fast_env):
    path = REFERENCE_PATHS[3]
    fast_env.set_camera(path)
    fast_env.reset(seed=0)
    expected = path.poses(fast_env.task.rig, 6)
    seen = [fast_env.camera_pose]
    for _ in range(5):
        obs, *_ = fast_env.step(ZERO)
        seen.append(fast_env.camera_pose)
        assert mad(obs["agentview_image"], fast_env.render()) < 1e-9
    for got, want in zip(seen, expected, strict=True):
        assert np.allclose(got.pos, want.pos, atol=1e-9)
    assert len({tuple(np.round(p.pos, 9)) for p in seen}) == 6
    # a reset starts the path over
    fast_env.reset(seed=0)
    assert np.allclose(fast_env.camera_pose.pos, expected[0].pos, atol=1e-9)


def test_seeding_really_seeds_the_scene(fast_env):
    fast_env.set_camera(Viewpoint(0, 0))
    states = {}
    for seed in (0, 1, 0, 1):
        fast_env.reset(seed=seed)
        cube = fast_env.env.sim.data.body_xpos[fast_env.env.cube_body_id].copy()
        if seed in states:
            assert np.allclose(cube, states[seed], atol=1e-12)
        states[seed] = cube
    assert not np.allclose(states[0], states[1])
    with ViewpointEnv("Lift", seed=0) as twin:
        twin.reset(seed=1)
        assert np.array_equal(twin.get_state(), fast_env.get_state())  # a separate env, the same scene
        assert np.allclose(twin.env.sim.data.body_xpos[twin.env.cube_body_id], states[1], atol=1e-12)


def test_episodes_without_a_seed_follow_the_env_seed():
    with ViewpointEnv("Lift", seed=7) as a, ViewpointEnv("Lift", seed=7) as b:
        for _ in range(2):
            assert np.array_equal(a.reset()["object-state"], b.reset()["object-state"])


def test_set_state_restores_the_image(fast_env):
    fast_env.set_camera(Viewpoint(15, 0))
    fast_env.reset(seed=3)
    state, image = fast_env.get_state(), fast_env.render()
    for _ in range(5):
        fast_env.step(np.array([0, 0, -1, 0, 0, 0, 1.0]))
    assert mad(fast_env.render(), image) > 0
    fast_env.set_state(state)
    assert mad(fast_env.render(), image) < 1e-9


def test_reset_to_starts_from_a_recorded_state(fast_env):
    fast_env.set_camera(Viewpoint(15, 0))
    first = fast_env.reset(seed=4)
    state = fast_env.get_state()
    fast_env.reset(seed=5)  # another scene
    obs = fast_env.reset_to(state)
    assert np.array_equal(fast_env.get_state(), state)
    assert np.allclose(obs["object-state"], first["object-state"])
    assert mad(obs[fast_env.image_key], first[fast_env.image_key]) < 1e-9
    assert fast_env.steps == 0


def test_bad_inputs(fast_env):
    with pytest.raises(VantageError, match="unknown task"):
        ViewpointEnv("Stack")
    with pytest.raises(VantageError, match="renderer"):
        ViewpointEnv("Lift", renderer="gpu")
    fast_env.reset(seed=0)
    with pytest.raises(VantageError, match="action"):
        fast_env.step(np.zeros(3))


def test_torchvision_imports_after_rendering():
    """Mesa's llvmpipe and triton's LLVM clash unless triton loads first (a segfault otherwise)."""
    import subprocess
    import sys

    script = (
        "import vantage, mujoco\n"
        "from vantage.sim.render import FastRenderer\n"
        "m = mujoco.MjModel.from_xml_string(\"<mujoco><worldbody><camera name='agentview' pos='0 0 1'/>"
        "<geom size='1 1 0.1' type='box'/></worldbody></mujoco>\")\n"
        "r = FastRenderer(m, height=16, width=16); d = mujoco.MjData(m); mujoco.mj_forward(m, d)\n"
        "r.render(d); r.close()\n"
        "import torchvision.models\n"
        "print('ok')\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr[-500:]


def test_a_program_that_leaves_an_environment_open_exits_without_a_traceback():
    """An environment held by a module-level name lives until the interpreter's teardown, where mujoco's
    GL finalizers run after EGL is gone and each printed a traceback; open renderers are closed at exit."""
    import subprocess
    import sys

    script = "from vantage.sim.env import ViewpointEnv\nenv = ViewpointEnv('Lift')\nenv.reset(seed=0)\nprint('ok')\n"
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0 and result.stdout.strip() == "ok", result.stderr[-500:]
    assert "Traceback" not in result.stderr and "Exception ignored" not in result.stderr, result.stderr[-800:]


KEPT = {
    "Lift": ("robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos", "robot0_joint_pos_cos"),
    # a pose relative to the gripper: its sensor reads three others, and its sibling reads what it writes
    "PickPlaceCan": ("robot0_eef_pos", "robot0_gripper_qpos", "Can_to_robot0_eef_quat"),
    "NutAssemblySquare": ("robot0_eef_pos", "SquareNut_to_robot0_eef_pos", "robot0_proprio-state"),
}


@pytest.mark.parametrize("task", list(TASKS))
def test_kept_observations_have_the_numbers_they_have_with_all_of_them(task):
    """Two episodes of random actions: the kept observations bit-identical to an env computing all of them."""
    every = ViewpointEnv(task, seed=2, images=False)
    kept = ViewpointEnv(task, seed=2, images=False)
    kept.keep_observations(KEPT[task])
    actions = np.random.default_rng(5).uniform(-1, 1, (25, every.action_dim))
    with every, kept:
        for episode in range(2):
            pairs = [(every.reset(seed=episode), kept.reset(seed=episode))]
            pairs += [(every.step(a)[0], kept.step(a)[0]) for a in actions]
            for obs_all, obs_kept in pairs:
                for key in KEPT[task]:
                    assert np.array_equal(obs_all[key], obs_kept[key]), key
            enabled = {name for name, o in kept.env._observables.items() if o.is_enabled()}
            assert set(KEPT[task]) - {"robot0_proprio-state"} <= enabled < set(every.env._observables)
            assert np.array_equal(every.get_state(), kept.get_state())


def test_keeping_an_observation_the_task_lacks_is_one_line():
    with ViewpointEnv("Lift", images=False) as env, pytest.raises(VantageError, match="'Can_pos' is not one of Lift's"):
        env.keep_observations(["robot0_eef_pos", "Can_pos"])


def test_environments_sharing_a_renderer_see_their_own_scene_and_camera():
    owner = ViewpointEnv("Lift", seed=0, camera=Viewpoint(30, 15))
    sharer = ViewpointEnv("Lift", seed=0, camera=Viewpoint(-45, 20))
    alone = ViewpointEnv("Lift", seed=0, camera=Viewpoint(-45, 20))
    other_seed = ViewpointEnv("Lift", seed=1, camera=Viewpoint(-45, 20))  # another cube size
    other_alone = ViewpointEnv("Lift", seed=1, camera=Viewpoint(-45, 20))
    sharer.share_renderer(owner)
    other_seed.share_renderer(owner)
    action = np.full(owner.action_dim, 0.3)
    with owner, sharer, alone, other_seed, other_alone:
        owner.reset(seed=4)
        for env in (sharer, alone, other_seed, other_alone):
            env.reset(seed=9)
        for _ in range(3):
            images = [env.step(action)[0][env.image_key] for env in (owner, sharer, alone, other_seed, other_alone)]
            assert np.array_equal(images[1], images[2])
            assert np.array_equal(images[3], images[4])
            assert not np.array_equal(images[0], images[1])
        assert sharer._renderer is None, "the sharer built a renderer of its own"
        assert other_seed._renderer is not None, "a model with other scenery must not use the owner's renderer"


@pytest.mark.parametrize("renderer", ["fast", "robosuite"])
def test_closing_frees_the_simulation_without_a_full_garbage_collection(renderer, monkeypatch):
    import gc

    env = ViewpointEnv("Lift", seed=0, renderer=renderer)
    env.reset(seed=0)
    env.step(ZERO)
    sim = env.sim
    collections = []
    monkeypatch.setattr(gc, "collect", lambda *args: collections.append(args) or 0)
    env.close()
    env.close()  # a second close is harmless
    assert collections == [], "robosuite's close runs a full collection (0.3 s an environment with torch loaded)"
    assert env.env.sim is None and env._renderer is None
    for name in ("_render_context_offscreen", "data", "model"):
        assert not hasattr(sim, name), f"the closed simulation still holds its {name}"
