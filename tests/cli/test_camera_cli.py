"""`vantage camera board|calibrate` and `dataset import --camera-record`, as a lab with a tripod runs them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import h5py
import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cli_runs import assert_one_line_error, vantage
from lerobot_rig import rig_episodes_from, write_rig_folder
from test_calibration import FOVY, HEIGHT, WIDTH, board_pose, scene_xml
from vantage.data.camera_records import camera_records


@pytest.mark.e2e  # 20 s or more on 2 cores: make test-e2e and CI run it, make test leaves it out
def test_print_the_board_photograph_it_and_calibrate(tmp_path: Path):
    board = tmp_path / "board.png"
    made = vantage("camera", "board", "--out", str(board), "--pixels-per-square", "160")
    assert made.returncode == 0 and "20 x 28 cm" in made.stdout, made.stderr
    assert cv2.imread(str(board), cv2.IMREAD_GRAYSCALE).shape == (7 * 160, 5 * 160)
    # the printed board, photographed: MuJoCo draws it from the "oblique" camera of the calibration tests
    model = mujoco.MjModel.from_xml_string(scene_xml(str(board)))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, HEIGHT, WIDTH) as renderer:
        renderer.update_scene(data, camera="oblique")
        photo = renderer.render()
    cv2.imwrite(str(tmp_path / "photo.png"), cv2.cvtColor(photo, cv2.COLOR_RGB2BGR))
    pose = board_pose()
    out = tmp_path / "camera.json"
    result = vantage("camera", "calibrate", str(tmp_path / "photo.png"), "--fovy", str(FOVY), "--out", str(out),
                     "--board-pose", ",".join(map(str, [*pose.pos, *pose.quat_wxyz])))  # fmt: skip
    assert result.returncode == 0, result.stderr
    record = json.loads(out.read_text())
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "oblique")
    assert math.dist(record["pos"], data.cam_xpos[cid]) < 0.01
    assert (record["width"], record["height"], record["fovy_deg"]) == (WIDTH, HEIGHT, FOVY)
    wrong = vantage("camera", "calibrate", str(tmp_path / "photo.png"), "--fovy", "45", "--out", str(tmp_path / "x"),
                    "--board-pose", "0,0,0,1,0,0,0", "--squares", "6x6")  # fmt: skip
    assert_one_line_error(wrong, "corners in this image")
    assert_one_line_error(vantage("camera", "calibrate", str(board), "--fovy", "45", "--out", "x", "--board-pose",
                                  "1,2,3"), "give 7 comma-separated numbers")  # fmt: skip
    assert not (tmp_path / "x").exists()


def test_an_import_gives_every_demo_the_calibrated_camera(lift_default: Path, tmp_path: Path):
    rig = write_rig_folder(tmp_path / "rig", rig_episodes_from(lift_default))
    x, y, z, w = Rotation.from_euler("xyz", [30, 0, 90], degrees=True).as_quat()
    record = {"pos": [1.0, 0.1, 1.4], "quat_wxyz": [w, x, y, z], "fovy_deg": 50.0, "width": 48, "height": 48}
    (tmp_path / "cam.json").write_text(json.dumps(record))
    out = tmp_path / "d0.hdf5"
    args = ("dataset", "import", str(rig), "--out", str(out), "--camera", "front", "--size", "48")
    result = vantage(*args, "--camera-record", str(tmp_path / "cam.json"))
    assert result.returncode == 0 and "gave 3 demos the camera" in result.stdout, result.stderr
    records = camera_records(out)
    assert len(records) == 3
    for got in records.values():
        np.testing.assert_allclose(got.pose.pos, record["pos"])
        assert got.fovy_deg == 50.0
    (tmp_path / "cam.json").write_text(json.dumps({**record, "width": 640, "height": 480}))
    bigger = vantage("dataset", "import", str(rig), "--out", str(tmp_path / "e.hdf5"), "--camera", "front",
                     "--size", "48", "--camera-record", str(tmp_path / "cam.json"))  # fmt: skip
    assert_one_line_error(bigger, "calibrate from an image of the size you import")
    with h5py.File(out) as f:  # the first import stands as it was written
        assert "vantage_camera" in f["data"][sorted(f["data"])[0]].attrs
