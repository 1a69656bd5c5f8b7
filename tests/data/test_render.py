import h5py
import numpy as np
import pytest

from vantage.data.hdf5 import IMAGE_KEY, demo_names
from vantage.data.render import render_dataset
from vantage.errors import VantageError
from vantage.sim.env import ViewpointEnv
from vantage.viewpoints import Viewpoint


def images(path, name="demo_0"):
    with h5py.File(path) as f:
        return f["data"][name]["obs"][IMAGE_KEY][()]


def test_rendered_images_are_what_the_live_camera_sees(lift_raw, lift_view):
    """Re-rendering a state from its saved model gives the pixels the camera at θ showed live."""
    with h5py.File(lift_raw) as f:
        seed = int(f["data/demo_0"].attrs["vantage_seed"])
        actions = f["data/demo_0/actions"][()]
    rendered = images(lift_view)
    assert rendered.shape == (len(actions), 48, 48, 3) and rendered.dtype == np.uint8
    with ViewpointEnv("Lift", seed=0, camera=Viewpoint(30, 15), image_size=48) as env:
        live = [env.reset(seed=seed)[env.image_key]]
        for action in actions[:5]:
            live.append(env.step(action)[0][env.image_key])
    for t, frame in enumerate(live[:6]):
        assert np.array_equal(frame, rendered[t]), t


def test_views_give_different_images_and_keep_the_rest(lift_raw, lift_default, lift_view):
    a, b = images(lift_default).astype(float), images(lift_view).astype(float)
    assert np.abs(a - b).mean() > 5
    with h5py.File(lift_raw) as raw, h5py.File(lift_view) as out:
        assert out["data"].attrs["vantage_views"] == "[[30.0, 15.0]]"
        for name in demo_names(raw):
            assert np.array_equal(raw["data"][name]["states"][()], out["data"][name]["states"][()])
            assert np.array_equal(raw["data"][name]["actions"][()], out["data"][name]["actions"][()])


def test_rendering_is_deterministic_for_any_number_of_workers(lift_raw, lift_view, tmp_path):
    again = render_dataset(lift_raw, Viewpoint(30, 15), tmp_path / "again.hdf5", size=48, workers=2, progress=False)
    assert not again.reused
    with h5py.File(lift_raw) as f:
        assert again.frames == sum(f["data"][n]["states"].shape[0] for n in demo_names(f))
    with h5py.File(lift_view) as a, h5py.File(again.path) as b:
        for name in demo_names(a):
            assert np.array_equal(a["data"][name]["obs"][IMAGE_KEY][()], b["data"][name]["obs"][IMAGE_KEY][()])


def test_a_repeated_render_finds_the_existing_result(lift_raw, lift_view):
    before = lift_view.stat().st_mtime_ns
    result = render_dataset(lift_raw, Viewpoint(30, 15), lift_view, size=48, progress=False)
    assert result.reused and lift_view.stat().st_mtime_ns == before
    # other inputs are not mistaken for the same job
    other = render_dataset(lift_raw, Viewpoint(30, 15), lift_view.with_name("other.hdf5"), size=32, progress=False)
    assert not other.reused


def test_states_that_do_not_fit_the_model_are_refused(lift_raw, tmp_path):
    broken = tmp_path / "broken.hdf5"
    with h5py.File(lift_raw) as src, h5py.File(broken, "w") as dst:
        for key in src:
            src.copy(src[key], dst, name=key)
        states = dst["data/demo_0/states"][()]
        del dst["data/demo_0/states"]
        dst["data/demo_0"].create_dataset("states", data=states[:, :-3])
    out = tmp_path / "out.hdf5"
    with pytest.raises(VantageError, match="do not fit"):
        render_dataset(broken, Viewpoint(0, 0), out, size=32, progress=False)
    assert not out.exists() and list(tmp_path.iterdir()) == [broken]
