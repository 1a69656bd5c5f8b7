"""LeRobot v3.0 folders in and out: the round trip keeps every array, a rig's folder imports, bad
folders are refused in one line and leave nothing behind."""

import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pyarrow.parquet as pq
import pytest

from cli_runs import assert_one_line_error, vantage
from lerobot_rig import rig_episodes_from, write_rig_folder
from vantage.data.camera_records import camera_records
from vantage.data.hdf5 import demo_names, read_mask
from vantage.data.lerobot import export_lerobot, import_lerobot
from vantage.errors import VantageError


def _arrays(path: Path) -> dict[str, np.ndarray]:
    out = {}
    with h5py.File(path, "r") as f:
        for name in demo_names(f):
            f["data"][name].visititems(
                lambda key, item, name=name: (
                    out.__setitem__(f"{name}/{key}", item[()]) if isinstance(item, h5py.Dataset) else None
                )
            )
    return out


@pytest.mark.parametrize("images", ["png", "video"])
def test_round_trip_keeps_every_array(lift_default: Path, tmp_path: Path, images: str):
    folder = export_lerobot(lift_default, tmp_path / "lerobot", images=images)
    back = import_lerobot(folder, tmp_path / "back.hdf5")
    assert back.written_by_vantage and back.camera == "observation.images.agentview" and back.fps == 20
    before, after = _arrays(lift_default), _arrays(back.path)
    assert before.keys() == after.keys()
    for key, value in before.items():
        assert after[key].dtype == value.dtype and after[key].shape == value.shape, key
        if key.endswith("agentview_image") and images == "video":
            diff = np.abs(after[key].astype(int) - value.astype(int))
            assert diff.mean() < 3.0, (key, diff.mean())  # H.264 at the default quality: ~1.5 grey levels
        else:
            np.testing.assert_array_equal(after[key], value, err_msg=key)
    with h5py.File(lift_default) as a, h5py.File(back.path) as b:
        for name in demo_names(a):
            assert dict(a["data"][name].attrs).keys() <= dict(b["data"][name].attrs).keys()
            assert a["data"][name].attrs["model_file"] == b["data"][name].attrs["model_file"]
        for key, value in a["data"].attrs.items():
            assert b["data"].attrs[key] == value, key
        assert read_mask(a, "train") == read_mask(b, "train") and read_mask(a, "valid") == read_mask(b, "valid")


def test_export_is_a_lerobot_v3_folder(lift_default: Path, tmp_path: Path):
    folder = export_lerobot(lift_default, tmp_path / "lerobot")
    info = json.loads((folder / "meta/info.json").read_text())
    with h5py.File(lift_default) as f:
        lengths = [f["data"][n]["actions"].shape[0] for n in demo_names(f)]
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == len(lengths)
    assert info["total_frames"] == sum(lengths)
    assert info["features"]["observation.images.agentview"]["dtype"] == "video"
    state_names = info["features"]["observation.state"]["names"]
    assert state_names[:3] == ["robot0_eef_pos.0", "robot0_eef_pos.1", "robot0_eef_pos.2"]
    data = pq.read_table(folder / "data/chunk-000/file-000.parquet")
    assert data.num_rows == sum(lengths) and data["index"].to_pylist() == list(range(sum(lengths)))
    episodes = pq.read_table(folder / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [e["length"] for e in episodes] == lengths
    assert [e["dataset_to_index"] - e["dataset_from_index"] for e in episodes] == lengths
    assert episodes[1]["videos/observation.images.agentview/from_timestamp"] == lengths[0] / 20
    tasks = pq.read_table(folder / "meta/tasks.parquet")
    assert tasks["task"].to_pylist() == ["Lift"]
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]  # pandas' own reading
    stats = json.loads((folder / "meta/stats.json").read_text())
    assert np.array(stats["observation.images.agentview"]["mean"]).shape == (3, 1, 1)
    assert len(stats["action"]["mean"]) == 7
    # the camera of every frame: the pose per frame, the field of view beside the frames
    camera = camera_records(lift_default)["demo_0"]
    assert info["features"]["observation.camera_pose"]["names"] == ["x", "y", "z", "qw", "qx", "qy", "qz"]
    assert info["features"]["observation.images.agentview"]["info"]["camera.fovy_deg"] == camera.fovy_deg
    first = np.array(data["observation.camera_pose"][0].as_py())
    np.testing.assert_allclose(first, [*camera.pose.pos, *camera.pose.quat_wxyz], atol=1e-6)


def test_a_foreign_folder_with_camera_poses_imports_them_as_camera_records(lift_default: Path, tmp_path: Path):
    folder = export_lerobot(lift_default, tmp_path / "lerobot", images="png")
    info_path = folder / "meta/info.json"
    info = json.loads(info_path.read_text())
    del info["vantage"]  # as if another tool wrote it: no Vantage metadata, only LeRobot's features
    info_path.write_text(json.dumps(info))
    episodes = folder / "meta/episodes/chunk-000/file-000.parquet"
    table = pq.read_table(episodes)
    pq.write_table(table.drop([c for c in table.column_names if c.startswith("vantage/")]), episodes)
    out = import_lerobot(folder, tmp_path / "imported.hdf5").path
    expected = camera_records(lift_default)
    got = camera_records(out)
    assert len(got) == len(expected)
    for name, record in zip(got, expected.values(), strict=True):
        assert got[name] is not None and got[name].fovy_deg == record.fovy_deg
        np.testing.assert_allclose(got[name].pose.pos, record.pose.pos, atol=1e-6)


@pytest.mark.e2e  # 17 s or more on 2 cores: make test-e2e and CI run it, make test leaves it out
def test_a_rigs_folder_imports_the_named_camera(lift_default: Path, tmp_path: Path):
    episodes = rig_episodes_from(lift_default)
    rig = write_rig_folder(tmp_path / "rig", episodes)
    out = tmp_path / "d0.hdf5"
    result = vantage("dataset", "import", str(rig), "--out", str(out), "--camera", "front", "--size", "48")
    assert result.returncode == 0 and "no simulator states" in result.stdout, result.stderr
    with h5py.File(out) as f:
        names = demo_names(f)
        assert len(names) == len(episodes)
        assert json.loads(f["data"].attrs["vantage_low_dim_keys"]) == ["state"]
        assert json.loads(f["data"].attrs["env_args"])["env_name"] == "pick up the cube"
        assert sorted(read_mask(f, "train") + read_mask(f, "valid")) == sorted(names)
        with h5py.File(lift_default) as source:
            for name, episode in zip(names, episodes, strict=True):
                demo = f["data"][name]
                assert "states" not in demo and "effort" not in demo["obs"]
                np.testing.assert_allclose(demo["obs/state"][()], episode["state"].astype(np.float32))
                np.testing.assert_allclose(demo["actions"][()], episode["action"].astype(np.float32))
                front = demo["obs/agentview_image"][()].astype(int)  # the padding cropped away again
                original = source["data"][name]["obs/agentview_image"][()].astype(int)
                assert front.shape == original.shape and np.abs(front - original).mean() < 3.0
    wrist = vantage("dataset", "import", str(rig), "--out", str(tmp_path / "w.hdf5"), "--camera",
                    "observation.images.wrist")  # fmt: skip
    assert wrist.returncode == 0, wrist.stderr
    with h5py.File(tmp_path / "w.hdf5") as f:
        assert f["data"][names[0]]["obs/agentview_image"].shape[1:] == (48, 48, 3)
    assert_one_line_error(vantage("dataset", "import", str(rig), "--out", str(tmp_path / "x.hdf5")), "--camera")
    unknown = vantage("dataset", "import", str(rig), "--out", str(tmp_path / "x.hdf5"), "--camera", "side")
    assert_one_line_error(unknown, "no camera 'side': choose one of observation.images.front")
    square = vantage("dataset", "import", str(rig), "--out", str(tmp_path / "x.hdf5"), "--camera", "front")
    assert_one_line_error(square, "not square: give --size")
    assert not (tmp_path / "x.hdf5").exists()


def _break_missing_info(root: Path) -> str:
    (root / "meta/info.json").unlink()
    return "not a LeRobot dataset folder"


def _break_missing_video(root: Path) -> str:
    (root / "videos/observation.images.agentview/chunk-000/file-000.mp4").unlink()
    return "file-000.mp4: missing"


def _break_episode_length(root: Path) -> str:
    path = root / "meta/episodes/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    lengths = table["length"].to_pylist()
    lengths[1] += 1
    pq.write_table(table.set_column(table.column_names.index("length"), "length", [lengths]), path)
    return "episode 1 has"


def _break_version(root: Path) -> str:
    path = root / "meta/info.json"
    info = json.loads(path.read_text())
    path.write_text(json.dumps({**info, "codebase_version": "v2.1"}))
    return "convert_dataset_v21_to_v30"


@pytest.mark.parametrize("damage", [_break_missing_info, _break_missing_video, _break_episode_length, _break_version])
def test_a_bad_folder_is_one_line_and_writes_nothing(lift_default: Path, tmp_path: Path, damage):
    folder = export_lerobot(lift_default, tmp_path / "lerobot")
    needle = damage(folder)
    out = tmp_path / "out" / "d.hdf5"
    out.parent.mkdir()
    assert_one_line_error(vantage("dataset", "import", str(folder), "--out", str(out)), needle)
    assert list(out.parent.iterdir()) == []  # no file, no temporary file


def test_export_refuses_an_existing_folder_and_leaves_no_partial_one(lift_default: Path, tmp_path: Path):
    (tmp_path / "taken").mkdir()
    assert_one_line_error(vantage("dataset", "export", str(lift_default), "--out", str(tmp_path / "taken")),
                          "already exists")  # fmt: skip
    assert_one_line_error(vantage("dataset", "export", str(lift_default), "--out", str(tmp_path / "p"), "--images",
                                  "png", "--crf", "3"), "--crf is for --images video")  # fmt: skip
    with pytest.raises(VantageError):
        export_lerobot(tmp_path / "missing.hdf5", tmp_path / "new")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"]


def test_commands_that_need_simulator_states_say_so(lift_default: Path, tmp_path: Path):
    rig = write_rig_folder(tmp_path / "rig", rig_episodes_from(lift_default))
    real = tmp_path / "real.hdf5"
    assert (
        vantage("dataset", "import", str(rig), "--out", str(real), "--camera", "front", "--size", "48").returncode == 0
    )
    render = vantage("render", "--dataset", str(real), "--view", "30,0", "--out", str(tmp_path / "r.hdf5"))
    assert_one_line_error(render, "has no 'states': this needs simulator states")
    info = vantage("dataset", "info", str(real), "--json")
    assert info.returncode == 0 and json.loads(info.stdout)["obs"]["state"] == [9]
    shutil.rmtree(rig)


def test_a_moving_cameras_poses_go_out_and_come_back_per_frame(lift_raw: Path, tmp_path: Path):
    from vantage.data.camera_records import per_step_poses
    from vantage.data.render_moving import render_moving
    from vantage.viewpoints import CameraPath

    moving = render_moving(lift_raw, CameraPath(0.5, 1.0), tmp_path / "moving.hdf5", size=32, demos=2,
                           progress=False).path  # fmt: skip
    folder = export_lerobot(moving, tmp_path / "lerobot", images="png")
    info = json.loads((folder / "meta/info.json").read_text())
    assert info["features"]["observation.environment_state"]["shape"] == [10]  # the pose is not a state
    data = pq.read_table(folder / "data/chunk-000/file-000.parquet")
    exported = np.array(data["observation.camera_pose"].to_pylist())
    track = per_step_poses(moving)
    np.testing.assert_allclose(exported, np.concatenate([track[n] for n in sorted(track)]), atol=1e-12)
    back = per_step_poses(import_lerobot(folder, tmp_path / "back.hdf5").path)
    assert sorted(back) == sorted(track)
    for name in track:
        np.testing.assert_allclose(back[name], track[name], atol=1e-6)
