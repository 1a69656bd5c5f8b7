"""Rendering with a camera per demonstration: the same pixels as a one-view render from that camera, each
copy's camera recorded, masks following the source demos, found again by key, resumed after a stop."""

import json

import h5py
import numpy as np
import pytest

from vantage.cameras import CameraRecord
from vantage.data.camera_plans import CameraPlan, draw_cameras
from vantage.data.camera_records import camera_records, require_cameras
from vantage.data.hdf5 import IMAGE_KEY, demo_names, info, read_mask, write_masks
from vantage.data.render import render_dataset, render_with_cameras
from vantage.errors import VantageError
from vantage.sim.tasks import get_task
from vantage.viewpoints import Viewpoint

PLAN = CameraPlan("uniform", demos=2, views_per_demo=2, seed=3)


@pytest.fixture(scope="module")
def per_demo(lift_raw, tmp_path_factory):
    out = tmp_path_factory.mktemp("cameras") / "uniform.hdf5"
    result = render_with_cameras(lift_raw, PLAN, out, size=48, progress=False)
    return result, out


def test_each_copy_is_its_source_demo_seen_from_its_own_camera(lift_raw, per_demo, tmp_path):
    result, out = per_demo
    assert not result.reused and result.demos == 4
    placements = [p for demo in draw_cameras(PLAN, get_task("Lift").rig) for p in demo]
    with h5py.File(lift_raw) as raw, h5py.File(out) as f:
        names = demo_names(f)
        assert names == ["demo_0", "demo_1", "demo_2", "demo_3"]
        sources = [f["data"][n].attrs["vantage_source_demo"] for n in names]
        assert sources == ["demo_0", "demo_0", "demo_1", "demo_1"]
        for name, source, placement in zip(names, sources, placements, strict=True):
            group = f["data"][name]
            assert np.array_equal(group["actions"][()], raw["data"][source]["actions"][()])
            assert list(group.attrs["vantage_view"]) == placement.view.as_list()
            record = CameraRecord.from_dict(json.loads(group.attrs["vantage_camera"]))
            assert record.as_dict() == CameraRecord(placement.pose, 45.0, 48, 48).as_dict()
        assert json.loads(f["data"].attrs["vantage_camera_plan"]) == PLAN.as_dict()
        third = f["data"]["demo_2"]["obs"][IMAGE_KEY][()]
    # the third copy (demo_1 from its first camera) is what a one-view render from that view draws
    alone = render_dataset(lift_raw, placements[2].view, tmp_path / "alone.hdf5", size=48, demos=2, progress=False)
    with h5py.File(alone.path) as f:
        assert np.array_equal(f["data"]["demo_1"]["obs"][IMAGE_KEY][()], third)


def test_copies_follow_their_source_demos_masks(lift_raw, tmp_path):
    source = tmp_path / "masked.hdf5"
    with h5py.File(lift_raw) as raw, h5py.File(source, "w") as f:
        for name in raw:
            raw.copy(raw[name], f, name=name)
        write_masks(f, {"train": ["demo_0", "demo_2"], "valid": ["demo_1"]})
    out = render_with_cameras(source, PLAN, tmp_path / "out.hdf5", size=48, progress=False).path
    with h5py.File(out) as f:
        assert read_mask(f, "train") == ["demo_0", "demo_1"] and read_mask(f, "valid") == ["demo_2", "demo_3"]


def test_a_repeated_render_is_found_and_another_seed_is_not(lift_raw, per_demo, tmp_path):
    _, out = per_demo
    assert render_with_cameras(lift_raw, PLAN, out, size=48, progress=False).reused
    other = CameraPlan("uniform", demos=2, views_per_demo=2, seed=4)
    assert not render_with_cameras(lift_raw, other, out.with_name("other.hdf5"), size=48, progress=False).reused


def test_peer_cameras_are_recorded_without_a_view(lift_raw, tmp_path):
    plan = CameraPlan("peer", demos=1, seed=0)
    out = render_with_cameras(lift_raw, plan, tmp_path / "peer.hdf5", size=48, progress=False).path
    (placement,) = draw_cameras(plan, get_task("Lift").rig)[0]
    with h5py.File(out) as f:
        assert "vantage_view" not in f["data"]["demo_0"].attrs
        assert json.loads(f["data"].attrs["vantage_views"]) == []
    assert require_cameras(out)["demo_0"].pose.as_dict() == placement.pose.as_dict()
    assert info(out).demos == 1


def test_one_view_files_have_their_camera_derived_from_the_view(lift_view):
    records = camera_records(lift_view)
    expected = CameraRecord(get_task("Lift").rig.pose_for(Viewpoint(30, 15)), 45.0, 48, 48)
    assert set(records.values()) == {expected}


def test_files_without_images_or_with_damaged_records_are_refused_in_one_line(lift_raw, lift_view, tmp_path):
    with pytest.raises(VantageError, match="no camera record") as err:
        require_cameras(lift_raw)  # states only: nothing drew these demos yet
    assert "\n" not in str(err.value)
    short_position = {"pos": [0, 0], "quat_wxyz": [1, 0, 0, 0], "fovy_deg": 45, "width": 8, "height": 8}
    nan_position = {**short_position, "pos": [float("nan"), 0, 1]}
    for damage in ("not json", json.dumps(short_position), json.dumps(nan_position)):
        broken = tmp_path / "broken.hdf5"
        broken.write_bytes(lift_view.read_bytes())
        with h5py.File(broken, "a") as f:
            f["data"]["demo_1"].attrs["vantage_camera"] = damage
        with pytest.raises(VantageError, match="demo_1") as err:
            camera_records(broken)
        assert "\n" not in str(err.value)


def test_a_plan_asking_for_more_demos_than_the_file_has_is_refused(lift_raw, tmp_path):
    with pytest.raises(VantageError, match="has 3 demos, not 50: ask for at most 3"):
        render_with_cameras(lift_raw, CameraPlan("uniform", demos=50), tmp_path / "x.hdf5", size=48, progress=False)


def test_a_stopped_render_goes_on_with_the_copies_it_had(lift_raw, per_demo, tmp_path, monkeypatch):
    import vantage.data.render as render

    real, calls = render._render_demo_at, []

    def stops_at_the_third(source, renderer, item):
        calls.append(item[0])
        if len(calls) == 3:
            raise KeyboardInterrupt  # a stop: the two copies before it are kept
        return real(source, renderer, item)

    out = tmp_path / "stopped.hdf5"
    monkeypatch.setattr(render, "_render_demo_at", stops_at_the_third)
    with pytest.raises(KeyboardInterrupt):
        render_with_cameras(lift_raw, PLAN, out, size=48, progress=False)
    assert not out.exists()
    calls.clear()
    render_with_cameras(lift_raw, PLAN, out, size=48, progress=False)
    assert calls == ["demo_1", "demo_1"]  # only the copies not kept
    with h5py.File(out) as a, h5py.File(per_demo[1]) as b:
        for name in demo_names(b):
            assert np.array_equal(a["data"][name]["obs"][IMAGE_KEY][()], b["data"][name]["obs"][IMAGE_KEY][()])
            assert a["data"][name].attrs["vantage_camera"] == b["data"][name].attrs["vantage_camera"]
