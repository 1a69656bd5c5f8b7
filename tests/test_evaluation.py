"""The evaluator: known expert success, reproducibility across workers and runs, the protocol."""

from dataclasses import dataclass

import numpy as np
import pytest

from vantage.errors import VantageError
from vantage.evaluation import (
    EvaluationProtocol,
    ExpertPolicy,
    PlacementNoise,
    evaluate,
    scene_seed,
    success_from_demo_starts,
)
from vantage.viewpoints import REFERENCE_PATHS, Viewpoint

VIEWS = [Viewpoint(0, 0), Viewpoint(45, 15)]


@dataclass
class Recorder:
    """A policy that records what the evaluator shows it (in-process runs only); it does nothing, or
    always takes ``action`` (another policy, for the scenes' pairing)."""

    log: list
    action: float = 0.0

    def build(self, env):
        return _RecordingActor(env, self.log, self.action)

    def describe(self) -> str:
        return f"recorder {self.action}"


class _RecordingActor:
    def __init__(self, env, log, action=0.0):
        self.env, self.log, self.action = env, log, action

    def reset(self):
        self.log.append({"frames": [], "poses": [], "object": None})

    def act(self, obs):
        episode = self.log[-1]
        if episode["object"] is None:
            episode["object"] = np.array(obs["object-state"])
        episode["frames"].append(obs[self.env.image_key].copy())
        episode["poses"].append(self.env.camera_pose)
        return np.full(7, self.action)


def test_the_expert_reaches_its_known_success():
    result = evaluate(
        ExpertPolicy("Lift"), [Viewpoint(0, 0)], EvaluationProtocol("Lift", rollouts=3, horizon=80), progress=False
    )
    assert result.cameras[0].successes == 3 and result.mean == 1.0 and result.stderr == 0.0


def test_first_frame_comes_from_the_target_view_and_each_view_has_scenes_of_its_own():
    from vantage.sim.env import ViewpointEnv

    log: list = []
    evaluate(Recorder(log), VIEWS, EvaluationProtocol("Lift", rollouts=2, horizon=2), progress=False)
    assert len(log) == 4  # jobs run rollout-major: (view 0, r0), (view 1, r0), (view 0, r1), (view 1, r1)
    # a source that names no render profile is shown robosuite's full meshes, as a file without a record is
    with ViewpointEnv("Lift", seed=0, camera=VIEWS[1], profile="full") as env:
        expected = env.reset(seed=scene_seed(0, 0, VIEWS[1]))[env.image_key]
    assert np.array_equal(log[1]["frames"][0], expected)
    # per-view scenes: two views of one rollout index start from different scenes, as do two rollouts
    assert not np.array_equal(log[0]["object"], log[1]["object"])
    assert not np.array_equal(log[0]["object"], log[2]["object"])
    # common random numbers: another policy at the same (view, rollout) starts from the same scene,
    # whichever other views it is evaluated with (a camera is named by its view, not its place in the list)
    other: list = []
    evaluate(
        Recorder(other, 0.5),
        [VIEWS[1], Viewpoint(-30, 0)],
        EvaluationProtocol("Lift", rollouts=2, horizon=2),
        progress=False,
    )
    assert np.array_equal(other[0]["object"], log[1]["object"]) and np.array_equal(other[2]["object"], log[3]["object"])


def test_shared_scenes_repeat_rollout_i_at_every_view():
    log: list = []
    evaluate(Recorder(log), VIEWS, EvaluationProtocol("Lift", rollouts=2, scenes="shared", horizon=1), progress=False)
    assert np.array_equal(log[0]["object"], log[1]["object"])  # the protocol before per-view scenes
    assert not np.array_equal(log[0]["object"], log[2]["object"])
    assert scene_seed(3, 5, scenes="shared") == scene_seed(3, 5, VIEWS[1], scenes="shared") == 1_000_300_005
    with pytest.raises(VantageError, match="use per_view or shared"):
        evaluate(Recorder([]), VIEWS, EvaluationProtocol("Lift", rollouts=1, scenes="mixed", horizon=1), progress=False)


def test_per_view_scene_seeds_are_distinct_and_never_a_demonstrations():
    views = [Viewpoint(h, v) for h in (-90, 0, 45) for v in (0, 15)]
    seeds = {scene_seed(s, i, view) for s in range(3) for i in range(10) for view in views}
    seeds |= {scene_seed(0, i, path) for i in range(10) for path in REFERENCE_PATHS}
    assert len(seeds) == 3 * 10 * 3 * 2 + 10 * len(REFERENCE_PATHS)
    assert min(seeds) >= 1_000_000_000 and max(seeds) < 2**31


def test_a_moving_camera_moves_every_step():
    log: list = []
    evaluate(Recorder(log), [REFERENCE_PATHS[2]], EvaluationProtocol("Lift", rollouts=1, horizon=6), progress=False)
    positions = [tuple(np.round(p.pos, 9)) for p in log[0]["poses"]]
    assert len(positions) == 6 and len(set(positions)) == 6


def test_placement_noise_is_seeded_and_moves_the_camera():
    noise = PlacementNoise(3.0)
    a = [noise.perturb(Viewpoint(0, 0), np.random.default_rng([0, i, 0])) for i in range(20)]
    b = [noise.perturb(Viewpoint(0, 0), np.random.default_rng([0, i, 0])) for i in range(20)]
    assert a == b and len(set(a)) == 20
    assert 1.0 < np.std([v.h for v in a]) < 6.0
    edge = PlacementNoise(5.0, "uniform").perturb(Viewpoint(90, 45), np.random.default_rng(1))
    assert edge.h <= 90 and edge.v <= 45  # clipped to Θ
    log: list = []
    evaluate(
        Recorder(log), [Viewpoint(0, 0)], EvaluationProtocol("Lift", rollouts=2, horizon=1, noise=noise), progress=False
    )
    assert not np.array_equal(log[0]["frames"][0], log[1]["frames"][0])


def test_bad_settings():
    with pytest.raises(VantageError, match="rollouts = 0"):
        EvaluationProtocol("Lift", rollouts=0)
    with pytest.raises(VantageError, match="horizon = 0"):
        EvaluationProtocol("Lift", rollouts=1, horizon=0)
    with pytest.raises(VantageError, match="workers = 0"):
        evaluate(ExpertPolicy("Lift"), VIEWS, EvaluationProtocol("Lift", rollouts=1), workers=0, progress=False)
    with pytest.raises(VantageError):
        PlacementNoise(-1.0)
    with pytest.raises(VantageError, match="unknown task"):
        evaluate(ExpertPolicy("Lift"), VIEWS, EvaluationProtocol("Stack", rollouts=1), progress=False)


def test_write_video_leaves_only_the_video(tmp_path):
    import imageio.v2 as imageio

    from vantage.evaluation import write_video

    frames = [np.full((16, 16, 3), 40 * i, np.uint8) for i in range(5)]
    path = write_video(frames, tmp_path / "v" / "clip.mp4")
    assert [p.name for p in path.parent.iterdir()] == ["clip.mp4"]
    assert len(imageio.mimread(path)) == 5


class _DemoReplay:
    """Replays the recorded actions of the demos in order, one demo per episode."""

    def __init__(self, dataset):
        import h5py

        from vantage.data.hdf5 import demo_names

        with h5py.File(dataset) as f:
            self.demos = [f[f"data/{n}/actions"][:] for n in demo_names(f)]
        self.episode, self.t = -1, 0

    def reset(self):
        self.episode, self.t = self.episode + 1, 0

    def act(self, obs):
        actions = self.demos[self.episode]
        self.t += 1
        return actions[min(self.t - 1, len(actions) - 1)]


class _Still:
    def reset(self):
        pass

    def act(self, obs):
        return np.zeros(7)


def test_success_from_demo_starts_replays_each_demos_own_scene(lift_default):
    assert success_from_demo_starts(_DemoReplay(lift_default), lift_default, "Lift", Viewpoint(0, 0)) == [True] * 3
    assert success_from_demo_starts(_Still(), lift_default, "Lift", Viewpoint(0, 0)) == [False] * 3


def test_success_from_demo_starts_keeps_the_first_limit_demos(lift_default):
    replay = _DemoReplay(lift_default)
    assert success_from_demo_starts(replay, lift_default, "Lift", Viewpoint(0, 0), limit=2) == [True] * 2
    assert replay.episode == 1  # the third demonstration's scene was never started


@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
def test_a_randomized_scenery_gives_each_rollout_the_look_of_its_scene():
    """Every first frame is the one an environment alone shows after a reset to that rollout's scene; the
    fixed arena's frames are not."""
    from vantage.sim.env import ViewpointEnv
    from vantage.sim.scenery import Scenery

    looks = Scenery("randomized", seed=3)
    log: list = []
    protocol = EvaluationProtocol("Lift", rollouts=2, horizon=1, scenery=looks)
    result = evaluate(Recorder(log), VIEWS, protocol, progress=False)
    assert result.settings["scenery"] == {"kind": "randomized", "seed": 3}
    jobs = [(view, rollout) for rollout in range(2) for view in VIEWS]
    with (
        ViewpointEnv("Lift", seed=0, profile="full", scenery=looks) as alone,
        ViewpointEnv("Lift", profile="full") as fixed,
    ):
        for (view, rollout), episode in zip(jobs, log, strict=True):
            alone.set_camera(view)
            fixed.set_camera(view)
            seed = scene_seed(0, rollout, view)
            assert np.array_equal(episode["frames"][0], alone.reset(seed=seed)[alone.image_key])
            assert not np.array_equal(episode["frames"][0], fixed.reset(seed=seed)[fixed.image_key])


@pytest.mark.e2e  # 35 s or more on 2 cores: make test-e2e and CI run it, make test leaves it out
def test_lockstep_environments_give_the_results_of_one_for_any_workers():
    """One against two workers (one environment each), and three environments in lockstep (slots refilled
    as rollouts of different lengths end) on two workers: the same successes and steps for every rollout."""
    expert, protocol = ExpertPolicy("Lift"), EvaluationProtocol("Lift", rollouts=4, horizon=70)
    runs = {
        (envs, workers): evaluate(expert, VIEWS, protocol, envs=envs, workers=workers, progress=False)
        for envs, workers in ((1, 1), (1, 2), (3, 2))
    }
    tables = {key: ([c.as_dict() for c in run.cameras], run.rollouts) for key, run in runs.items()}
    assert tables[(1, 1)] == tables[(1, 2)] == tables[(3, 2)]
    assert len({r["steps"] for r in runs[(1, 1)].rollouts}) > 1  # episodes of different lengths
    assert runs[(3, 2)].settings["envs"] == 3


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
def test_a_stopped_evaluation_with_a_spool_runs_only_the_rest(tmp_path, monkeypatch):
    """Stopped on its second lockstep group, an evaluation kept the first; started again it runs only the
    others, and its results are an unbroken evaluation's."""
    from vantage.evaluation import Rollout, rollout_chunks
    from vantage.evaluation.lockstep import LockstepEvaluator
    from vantage.spool import spooled

    expert, protocol = ExpertPolicy("Lift"), EvaluationProtocol("Lift", rollouts=4, horizon=70)
    settings = {"envs": 1, "progress": False}
    whole = evaluate(expert, VIEWS, protocol, **settings)
    groups = len(rollout_chunks([Rollout(c, i) for i in range(4) for c in range(len(VIEWS))], 1))
    assert groups > 1
    real_run, calls = LockstepEvaluator.run, []

    def stopping_run(self, chunk):
        calls.append(chunk)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_run(self, chunk)

    monkeypatch.setattr(LockstepEvaluator, "run", stopping_run)
    out = tmp_path / "eval.json"
    with pytest.raises(KeyboardInterrupt), spooled(out, "expert at two views") as spool:
        evaluate(expert, VIEWS, protocol, spool=spool, **settings)
    calls.clear()
    with spooled(out, "expert at two views") as spool:
        again = evaluate(expert, VIEWS, protocol, spool=spool, **settings)
    assert len(calls) == groups - 1
    assert [c.as_dict() for c in again.cameras] == [c.as_dict() for c in whole.cameras]
    assert again.rollouts == whole.rollouts


def test_rollout_chunks_depend_on_the_environments_only():
    from vantage.evaluation import ROLLOUTS_PER_SLOT, Rollout, rollout_chunks

    jobs = [Rollout(c, i) for i in range(7) for c in range(3)]
    chunks = rollout_chunks(jobs, 2)
    assert [len(c) for c in chunks] == [2 * ROLLOUTS_PER_SLOT] * 2 + [21 - 4 * ROLLOUTS_PER_SLOT]
    assert [job for chunk in chunks for job in chunk] == jobs  # in order, none lost
    with pytest.raises(VantageError, match="envs = 0: give at least 1"):
        evaluate(ExpertPolicy("Lift"), VIEWS, EvaluationProtocol("Lift", rollouts=1), envs=0, progress=False)


@dataclass
class LoggedCheckpoint:
    """A trained checkpoint whose batched actions are logged per episode, in the order episodes start."""

    path: str
    log: list

    def build(self, env):
        from vantage.training import load_policy

        return _LoggedPolicy(load_policy(self.path)[0], self.log)

    def describe(self) -> str:
        return self.path


class _LoggedPolicy:
    def __init__(self, policy, log):
        self.policy, self.log, self.spec, self.current = policy, log, policy.spec, {}

    def reset(self, slots=1):
        self.policy.reset(slots)

    def reset_slot(self, slot):
        self.policy.reset_slot(slot)
        self.current[slot] = []
        self.log.append(self.current[slot])

    def act_batch(self, obs, slots=None):
        actions = self.policy.act_batch(obs, slots)
        for slot, action in zip(slots, actions, strict=True):
            self.current[slot].append(action)
        return actions


@pytest.mark.parametrize("family", ["bc_rnn", "diffusion"])
def test_a_policy_acts_on_the_batch_of_environments_as_on_each_alone(family, lift_default, tmp_path):
    """Four environments in lockstep, one network call per step: each rollout's actions are those it
    gets alone (to rounding), for a recurrent family and one with an action queue and sampling noise."""
    from vantage.training import train

    pi0 = train(family, "tiny", [lift_default], tmp_path / "pi0", overrides={"steps": 5}, progress=False)
    logs = {envs: [] for envs in (1, 4)}
    for envs, log in logs.items():
        evaluate(
            LoggedCheckpoint(str(pi0.path), log),
            VIEWS,
            EvaluationProtocol("Lift", rollouts=3, horizon=9, image_size=48),
            envs=envs,
            progress=False,
        )
    assert len(logs[1]) == len(logs[4]) == 6
    for alone, batched in zip(logs[1], logs[4], strict=True):
        np.testing.assert_allclose(np.stack(batched), np.stack(alone), atol=1e-5)


@dataclass
class EnvsSeen(LoggedCheckpoint):
    """A trained checkpoint that remembers the environments it was built in."""

    envs: list

    def build(self, env):
        self.envs.append(env)
        return super().build(env)


def test_the_lean_path_computes_only_what_the_policy_reads_and_it_acts_the_same(lift_default, tmp_path):
    from vantage.training import train

    pi0 = train("bc", "tiny", [lift_default], tmp_path / "pi0", overrides={"steps": 3}, progress=False)
    actions, enabled = {}, {}
    for control in ("lean", "robosuite"):
        seen = EnvsSeen(str(pi0.path), actions.setdefault(control, []), [])
        evaluate(
            seen,
            VIEWS[:1],
            EvaluationProtocol("Lift", rollouts=2, horizon=6, image_size=48, control=control),
            envs=2,
            progress=False,
        )
        (env,) = seen.envs  # built once, in the first environment, for the batch
        enabled[control] = {name for name, o in env.env._observables.items() if o.is_enabled()}
    assert enabled["lean"] == {"robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos"}
    assert {"cube_pos", "robot0_joint_pos"} <= enabled["robosuite"]
    for lean, stock in zip(actions["lean"], actions["robosuite"], strict=True):
        np.testing.assert_array_equal(np.stack(lean), np.stack(stock))


def test_an_evaluation_leaves_no_environment_behind():
    """Each evaluation's environments are collected when it ends (robosuite's hold reference cycles that
    Python's collector may keep for long: a process evaluating again and again grew by about 1 GB per
    8 environments of every evaluation)."""
    import gc

    from vantage.sim.env import ViewpointEnv

    def alive() -> int:
        return sum(isinstance(o, ViewpointEnv) for o in gc.get_objects())

    before = alive()
    for _ in range(2):
        evaluate(ExpertPolicy("Lift"), VIEWS, EvaluationProtocol("Lift", rollouts=1, horizon=2), envs=3, progress=False)
    assert alive() <= before
