import json

import h5py
import numpy as np
import pytest

from vantage.data.collect import collect_demos, episode_seed
from vantage.data.demos import Episode, write_demos
from vantage.data.hdf5 import LOW_DIM_KEYS, demo_names, info, read_mask
from vantage.errors import VantageError
from vantage.sim.tasks import get_task


def test_file_has_the_robomimic_layout(lift_raw):
    with h5py.File(lift_raw) as f:
        data = f["data"]
        meta = json.loads(data.attrs["env_args"])
        assert meta["env_name"] == "Lift" and meta["type"] == 1
        controller = meta["env_kwargs"]["controller_configs"]
        assert controller["type"] == "BASIC" and controller["body_parts"]["right"]["type"] == "OSC_POSE"
        names = demo_names(f)
        assert names == ["demo_0", "demo_1", "demo_2"]
        total = 0
        for name in names:
            demo = data[name]
            steps = demo.attrs["num_samples"]
            total += steps
            assert demo["states"].shape[0] == demo["actions"].shape[0] == steps
            assert demo["actions"].shape[1] == 7 and np.abs(demo["actions"][()]).max() <= 1.0
            assert demo["rewards"].shape == demo["dones"].shape == (steps,)
            assert demo["dones"][-1] == 1 and demo["dones"][()].sum() == 1
            assert set(demo["obs"]) == set(LOW_DIM_KEYS)
            assert demo["obs/object"].shape == (steps, 10)
            assert "<mujoco" in demo.attrs["model_file"]
        assert data.attrs["total"] == total
        assert data.attrs["vantage_attempted"] == 3 and data.attrs["vantage_kept"] == 3
        listed = read_mask(f, "train") + read_mask(f, "valid")
        assert sorted(listed) == sorted(names)


def test_states_replay_to_the_recorded_actions(lift_raw):
    """robomimic's contract: states[t] is the state that actions[t] was taken from."""
    from vantage.sim.env import ViewpointEnv

    with h5py.File(lift_raw) as f, ViewpointEnv("Lift", seed=0, images=False) as env:
        demo = f["data/demo_1"]
        states, actions = demo["states"][()], demo["actions"][()]
        env.reset(seed=int(demo.attrs["vantage_seed"]))
        env.set_state(states[0])
        for t in range(len(actions) - 1):
            env.step(actions[t])
            assert np.allclose(env.get_state()[1:], states[t + 1][1:], atol=1e-6)
        env.step(actions[-1])
        assert env.is_success()


def test_collection_is_the_same_for_any_number_of_workers(tmp_path, lift_raw):
    two = collect_demos("Lift", 3, 0, tmp_path / "two.hdf5", workers=2, progress=False)[0]
    with h5py.File(lift_raw) as a, h5py.File(two) as b:
        for name in demo_names(a):
            for key in ("states", "actions"):
                assert np.array_equal(a["data"][name][key][()], b["data"][name][key][()])


def test_a_killed_collection_goes_on_where_it_stopped(tmp_path, lift_raw):
    """SIGKILL once an episode is kept; the same command again records only the rest, and the file is the
    one an unbroken collection writes."""
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "demos.hdf5"
    command = [sys.executable, "-m", "vantage.cli.main", "demos", "--task", "Lift", "--episodes", "3", "--seed", "0",
               "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    spool = tmp_path / ".demos.hdf5.partial"
    deadline = time.monotonic() + 300
    while not list(spool.glob("*.npz")) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    kept = len(list(spool.glob("*.npz")))
    assert 0 < kept < 3 and not out.exists(), "killed before its first episode, or after the end"
    again = subprocess.run(command, capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert f"going on with {kept} of 3 eps kept by a run that stopped" in again.stderr
    assert not spool.exists()
    with h5py.File(lift_raw) as a, h5py.File(out) as b:
        assert demo_names(a) == demo_names(b)
        for name in demo_names(a):
            for key in ("states", "actions", "rewards"):
                assert np.array_equal(a["data"][name][key][()], b["data"][name][key][()])


def test_episode_seeds_do_not_overlap_between_collections():
    assert {episode_seed(0, i) for i in range(1000)}.isdisjoint({episode_seed(1, i) for i in range(1000)})


def test_only_successful_episodes_are_kept(tmp_path):
    def episode(seed: int, success: bool) -> Episode:
        steps = 4
        return Episode(
            seed=seed,
            states=np.zeros((steps, 5)),
            actions=np.zeros((steps, 7)),
            rewards=np.zeros(steps),
            dones=np.eye(steps)[-1],
            obs={k: np.zeros((steps, 3)) for k in LOW_DIM_KEYS},
            model_xml="<mujoco/>",
            success=success,
        )

    path = write_demos(
        tmp_path / "d.hdf5",
        get_task("Lift"),
        [episode(0, True), episode(1, False), episode(2, True)],
        attempted=3,
        seed=0,
    )
    summary = info(path)
    assert (summary.demos, summary.attempted, summary.kept) == (2, 3, 2)
    with h5py.File(path) as f:
        assert [f["data"][n].attrs["vantage_seed"] for n in demo_names(f)] == [0, 2]


def test_a_noisy_collection_is_its_own_dataset_and_says_so(tmp_path, lift_raw):
    """DART noise (``action_noise``) gives other states than the plain collection, the same ones again
    for the same σ, and the file records its σ."""
    noisy = [collect_demos("Lift", 2, 0, tmp_path / f"{n}.hdf5", action_noise=0.2, progress=False)[0] for n in "ab"]
    with h5py.File(lift_raw) as plain, h5py.File(noisy[0]) as a, h5py.File(noisy[1]) as b:
        assert a["data"].attrs["vantage_action_noise"] == 0.2 and "vantage_action_noise" not in plain["data"].attrs
        for name in demo_names(a):
            assert np.array_equal(a["data"][name]["states"][()], b["data"][name]["states"][()])
            assert a["data"][name]["states"].shape != plain["data"][name]["states"].shape or not np.allclose(
                a["data"][name]["states"][()], plain["data"][name]["states"][()]
            )


def test_bad_collection_arguments(tmp_path):
    for kwargs in ({"episodes": 0, "seed": 0}, {"episodes": 2, "seed": -1}):
        with pytest.raises(VantageError):
            collect_demos("Lift", kwargs["episodes"], kwargs["seed"], tmp_path / "x.hdf5", progress=False)
    with pytest.raises(VantageError, match=r"action_noise = 1\.5: give a σ between 0 and 1"):
        collect_demos("Lift", 2, 0, tmp_path / "x.hdf5", action_noise=1.5, progress=False)
    with pytest.raises(VantageError, match="unknown task"):
        collect_demos("Stack", 2, 0, tmp_path / "x.hdf5", progress=False)
    assert not (tmp_path / "x.hdf5").exists()
