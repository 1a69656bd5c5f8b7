"""The evaluator: known expert success, reproducibility across workers and runs, the protocol."""

from dataclasses import dataclass

import numpy as np
import pytest

from vantage.errors import VantageError
from vantage.evaluation import ExpertPolicy, PlacementNoise, evaluate, scene_seed, success_from_demo_starts
from vantage.viewpoints import REFERENCE_PATHS, Viewpoint

VIEWS = [Viewpoint(0, 0), Viewpoint(45, 15)]


@dataclass
class Recorder:
    """A do-nothing policy that records what the evaluator shows it (in-process runs only)."""

    log: list

    def build(self, env):
        return _RecordingActor(env, self.log)

    def describe(self) -> str:
        return "recorder"


class _RecordingActor:
    def __init__(self, env, log):
        self.env, self.log = env, log

    def reset(self):
        self.log.append({"frames": [], "poses": [], "object": None})

    def act(self, obs):
        episode = self.log[-1]
        if episode["object"] is None:
            episode["object"] = np.array(obs["object-state"])
        episode["frames"].append(obs[self.env.image_key].copy())
        episode["poses"].append(self.env.camera_pose)
        return np.zeros(7)


def test_the_expert_reaches_its_known_success():
    result = evaluate(ExpertPolicy("Lift"), "Lift", [Viewpoint(0, 0)], rollouts=3, horizon=80, progress=False)
    assert result.cameras[0].successes == 3 and result.mean == 1.0 and result.stderr == 0.0


def test_results_are_identical_for_one_and_two_workers_and_repeated_runs():
    runs = [
        evaluate(ExpertPolicy("Lift"), "Lift", VIEWS, rollouts=2, horizon=70, workers=w, progress=False)
        for w in (1, 2, 1)
    ]
    tables = [([c.as_dict() for c in run.cameras], run.rollouts) for run in runs]
    assert tables[0] == tables[1] == tables[2]
    # the comparison is not trivial: episode lengths differ between scenes
    assert len({r["steps"] for r in runs[0].rollouts}) > 1


def test_first_frame_comes_from_the_target_view_and_scenes_do_not_depend_on_it():
    from vantage.sim.env import ViewpointEnv

    log: list = []
    evaluate(Recorder(log), "Lift", VIEWS, rollouts=2, horizon=2, progress=False)
    assert len(log) == 4  # jobs run rollout-major: (view 0, r0), (view 1, r0), (view 0, r1), (view 1, r1)
    with ViewpointEnv("Lift", seed=0, camera=VIEWS[1]) as env:
        expected = env.reset(seed=scene_seed(0, 0))[env.image_key]
    assert np.array_equal(log[1]["frames"][0], expected)
    assert not np.array_equal(log[0]["frames"][0], log[1]["frames"][0])
    # common random numbers: rollout i starts from the same scene at every view
    assert np.array_equal(log[0]["object"], log[1]["object"])
    assert not np.array_equal(log[0]["object"], log[2]["object"])


def test_a_moving_camera_moves_every_step():
    log: list = []
    evaluate(Recorder(log), "Lift", [REFERENCE_PATHS[2]], rollouts=1, horizon=6, progress=False)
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
    evaluate(Recorder(log), "Lift", [Viewpoint(0, 0)], rollouts=2, horizon=1, noise=noise, progress=False)
    assert not np.array_equal(log[0]["frames"][0], log[1]["frames"][0])


def test_bad_settings():
    for kwargs in ({"rollouts": 0}, {"rollouts": 1, "workers": 0}):
        with pytest.raises(VantageError):
            evaluate(ExpertPolicy("Lift"), "Lift", VIEWS, progress=False, **kwargs)
    with pytest.raises(VantageError):
        PlacementNoise(-1.0)
    with pytest.raises(VantageError, match="unknown task"):
        evaluate(ExpertPolicy("Lift"), "Stack", VIEWS, rollouts=1, progress=False)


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
