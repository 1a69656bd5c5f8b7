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


def assert_as_live(live: np.ndarray, rendered: np.ndarray) -> None:
    """Re-rendered = live, up to the odd edge pixel: the saved model's geom poses differ from the live one's
    in the 7th digit (robosuite writes rounded XML), which now and then moves a pixel by one grey level."""
    difference = np.abs(live.astype(int) - rendered.astype(int))
    assert difference.max() <= 1 and (difference > 0).mean() < 0.002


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
        assert_as_live(frame, rendered[t])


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


def test_a_stopped_render_goes_on_where_it_stopped(lift_raw, lift_view, tmp_path, monkeypatch):
    """A render that fails on its second demo keeps the first; started again it renders only the rest, and
    the file equals an unbroken render's."""
    from vantage.data.render import DemoRenderer

    real_render, calls, failed = DemoRenderer.render, [], []

    def failing_render(self, name, xml, states):
        calls.append(name)
        if len(calls) == 2 and not failed:
            failed.append(name)
            raise RuntimeError("stopped")
        return real_render(self, name, xml, states)

    monkeypatch.setattr(DemoRenderer, "render", failing_render)
    out = tmp_path / "view.hdf5"
    with pytest.raises(RuntimeError, match="stopped"):
        render_dataset(lift_raw, Viewpoint(30, 15), out, size=48, progress=False)
    assert not out.exists() and (tmp_path / ".view.hdf5.partial").is_dir()
    calls.clear()
    result = render_dataset(lift_raw, Viewpoint(30, 15), out, size=48, progress=False)
    with h5py.File(lift_raw) as f:
        names = demo_names(f)
    assert calls == names[1:] and not result.reused  # demo_0 was kept
    assert not (tmp_path / ".view.hdf5.partial").exists()
    for name in names:
        assert np.array_equal(images(lift_view, name), images(out, name))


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


@pytest.fixture(scope="module")
def lift_light(lift_raw, tmp_path_factory):
    """The demos at (30, 15), 48 px, drawn with the faces25 render profile."""
    out = tmp_path_factory.mktemp("faces25") / "view_30_15_faces25.hdf5"
    return render_dataset(lift_raw, Viewpoint(30, 15), out, size=48, profile="faces25", progress=False).path


def test_a_profile_is_recorded_and_its_images_are_the_live_cameras(lift_raw, lift_view, lift_light):
    """A faces25 file says so, has its own key, holds what a faces25 live camera shows, and is close to
    the default profile's images."""
    from vantage.policies.batches import spec_of_dataset

    with h5py.File(lift_light) as f, h5py.File(lift_view) as g:
        assert f["data"].attrs["vantage_render_profile"] == "faces25"
        assert g["data"].attrs["vantage_render_profile"] == "faces50"
        assert f["data"].attrs["vantage_render_key"] != g["data"].attrs["vantage_render_key"]
        seed = int(f["data/demo_0"].attrs["vantage_seed"])
    assert spec_of_dataset(lift_light).render_profile == "faces25"
    light, default = images(lift_light), images(lift_view)
    assert 0 < np.abs(light.astype(int) - default.astype(int)).mean() < 4.0
    with ViewpointEnv("Lift", seed=0, camera=Viewpoint(30, 15), image_size=48, profile="faces25") as env:
        live = env.reset(seed=seed)[env.image_key].astype(int)
    assert_as_live(live, light[0])
    with pytest.raises(VantageError, match="unknown render profile"):
        render_dataset(lift_raw, Viewpoint(30, 15), lift_light.with_name("x.hdf5"), size=48, profile="half",
                       progress=False)  # fmt: skip


def test_datasets_of_two_profiles_are_never_mixed(lift_default, lift_light, tmp_path):
    """Merging, training on both, and fine-tuning a full-profile π0 on a faces25 Dθ are refused in one line;
    a policy trained on faces25 images is evaluated with faces25 frames."""
    from vantage.data.merge import merge_datasets
    from vantage.evaluation import CheckpointPolicy, EvaluationProtocol, evaluate
    from vantage.training import train
    from vantage.training.finetune import finetune

    with pytest.raises(VantageError, match="render profile 'faces25', not 'faces50'"):
        merge_datasets([lift_default, lift_light], tmp_path / "merged.hdf5")
    with pytest.raises(VantageError, match=r"profile 'faces25'.*--profile faces50"):
        train("bc", "tiny", [lift_default, lift_light], tmp_path / "both", overrides={"steps": 1}, progress=False)
    pi0 = train("bc", "tiny", [lift_default], tmp_path / "pi0", overrides={"steps": 1}, progress=False)
    with pytest.raises(VantageError, match="profile 'faces25'"):
        finetune(pi0.path, [lift_default, lift_light], tmp_path / "ft", overrides={"steps": 1}, progress=False)
    light = train("bc", "tiny", [lift_light], tmp_path / "light", overrides={"steps": 1}, progress=False)
    source = CheckpointPolicy(str(light.path))
    assert source.render_profile == "faces25" and CheckpointPolicy(str(pi0.path)).render_profile == "faces50"
    result = evaluate(
        source, [Viewpoint(30, 15)], EvaluationProtocol("Lift", rollouts=1, horizon=2, image_size=48), progress=False
    )
    assert result.settings["profile"] == "faces25"


def test_a_subset_render_keeps_the_first_demos_with_their_masks(lift_raw, tmp_path):
    """``demos=N``: a view's share of a demonstration budget (K views × N demos against one view × all)."""
    from vantage.data.hdf5 import read_mask

    whole = render_dataset(lift_raw, Viewpoint(30, 15), tmp_path / "all.hdf5", size=32, progress=False)
    part = render_dataset(lift_raw, Viewpoint(30, 15), tmp_path / "two.hdf5", size=32, progress=False, demos=2)
    assert (whole.demos, part.demos) == (3, 2)
    with h5py.File(whole.path) as a, h5py.File(part.path) as b:
        assert demo_names(b) == demo_names(a)[:2]
        for name in demo_names(b):
            assert (a["data"][name]["obs/agentview_image"][()] == b["data"][name]["obs/agentview_image"][()]).all()
        assert set(read_mask(b, "train") + read_mask(b, "valid")) == set(demo_names(b))
        assert b["data"].attrs["total"] == sum(b["data"][n]["actions"].shape[0] for n in demo_names(b))
        assert a["data"].attrs["vantage_render_key"] != b["data"].attrs["vantage_render_key"]
    with pytest.raises(VantageError, match="has 3 demos, not 5"):
        render_dataset(lift_raw, Viewpoint(30, 15), tmp_path / "five.hdf5", size=32, progress=False, demos=5)
