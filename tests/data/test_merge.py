import h5py
import numpy as np
import pytest

from vantage.data.hdf5 import demo_names, read_mask, write_masks
from vantage.data.merge import merge_datasets
from vantage.errors import VantageError


def test_merge_lists_every_demo_of_every_part_exactly_once(lift_default, lift_view, tmp_path):
    merged = merge_datasets([lift_default, lift_view], tmp_path / "merged.hdf5")
    with h5py.File(merged) as f, h5py.File(lift_default) as a, h5py.File(lift_view) as b:
        names = demo_names(f)
        assert names == [f"demo_{i}" for i in range(len(demo_names(a)) + len(demo_names(b)))]
        train, valid = read_mask(f, "train"), read_mask(f, "valid")
        assert sorted(train + valid) == sorted(names) and not set(train) & set(valid)
        sources = [(f["data"][n].attrs["vantage_source"], f["data"][n].attrs["vantage_source_demo"]) for n in names]
        assert len(set(sources)) == len(names)
        # the merged demos carry the images of their part
        for name in names:
            part = a if f["data"][name].attrs["vantage_source"] == lift_default.name else b
            old = f["data"][name].attrs["vantage_source_demo"]
            got = f["data"][name]["obs/agentview_image"][()]
            assert np.array_equal(got, part["data"][old]["obs/agentview_image"][()])
        assert f["data"].attrs["total"] == sum(f["data"][n]["actions"].shape[0] for n in names)
        assert f["data"].attrs["vantage_views"] == "[[0.0, 0.0], [30.0, 15.0]]"


def test_valid_demos_stay_valid(lift_default, lift_view, tmp_path):
    part = tmp_path / "with_valid.hdf5"
    with h5py.File(lift_view) as src, h5py.File(part, "w") as dst:
        for key in src:
            src.copy(src[key], dst, name=key)
        write_masks(dst, {"train": ["demo_0", "demo_2"], "valid": ["demo_1"]})
    merged = merge_datasets([lift_default, part], tmp_path / "m.hdf5")
    with h5py.File(merged) as f:
        valid = read_mask(f, "valid")
        assert len(valid) == 1 and f["data"][valid[0]].attrs["vantage_source_demo"] == "demo_1"


def test_merge_refuses_mismatched_parts(lift_raw, lift_default, tmp_path):
    out = tmp_path / "m.hdf5"
    with pytest.raises(VantageError, match="render every part"):
        merge_datasets([lift_default, lift_raw], out)
    with pytest.raises(VantageError, match="at least two"):
        merge_datasets([lift_default], out)
    other_task = tmp_path / "can.hdf5"
    with h5py.File(lift_default) as src, h5py.File(other_task, "w") as dst:
        for key in src:
            src.copy(src[key], dst, name=key)
        dst["data"].attrs["env_args"] = src["data"].attrs["env_args"].replace('"Lift"', '"PickPlaceCan"')
    with pytest.raises(VantageError, match="task PickPlaceCan, not Lift"):
        merge_datasets([lift_default, other_task], out)
    assert not out.exists()
