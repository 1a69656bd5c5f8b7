"""The encoder probe trains on the camera-input run's own files: D0, or D0 and the table's four views."""

from __future__ import annotations

import pytest

from experiment_scripts import load_script

probe = load_script("camera_input", "encoder_probe")


def test_the_probe_finds_d0_and_the_four_views_in_the_run(tmp_path):
    folder = tmp_path / "data" / "abc"
    folder.mkdir(parents=True)
    names = ["view_0_0.hdf5", *(f"view_{v}_first50.hdf5" for v in probe.VIEWS4), "view_45_15.hdf5"]
    for name in names:
        (folder / name).touch()
    assert probe.probe_files(tmp_path, "d0") == [folder / "view_0_0.hdf5"]
    files = probe.probe_files(tmp_path, "views4")
    assert files[0].name == "view_0_0.hdf5" and len(files) == 5 and "view_45_15.hdf5" not in {f.name for f in files}
    assert files[1:] == sorted(files[1:])  # the order the probes were measured in
    with pytest.raises(SystemExit, match="0 rendered D0 files"):
        probe.probe_files(tmp_path / "elsewhere", "d0")  # no rendered D0 there
