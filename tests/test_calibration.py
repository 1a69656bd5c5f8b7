"""A camera's pose from one image of a ChArUco board: MuJoCo draws the board at a known place from known
cameras, and the estimate lands within 1 cm and 1° of each."""

from __future__ import annotations

import math

import cv2
import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vantage.calibration import BoardSpec, calibrate_camera, rotation_error_deg
from vantage.errors import VantageError
from vantage.viewpoints import CameraPose

BOARD = BoardSpec(squares_x=5, squares_y=7, square_m=0.04, marker_m=0.03)
#: the board's centre and its turn about the vertical, in the world
CENTRE, TURN_DEG = np.array([0.3, -0.1, 0.8]), 20.0
CAMERAS = {  # name: (position, a point it looks at)
    "above": ((0.35, -0.05, 1.35), (0.3, -0.1, 0.8)),
    "oblique": ((0.85, 0.25, 1.2), (0.28, -0.12, 0.8)),
    "side": ((-0.15, -0.45, 1.25), (0.32, -0.08, 0.8)),
}
WIDTH, HEIGHT, FOVY = 640, 480, 45.0


def board_pose() -> CameraPose:
    """The board frame (origin at its top-left corner, x right, y down the print, z into it) in the world:
    MuJoCo lays a plane's texture with the image's top-left at (−W/2, +H/2) and its rows along −y."""
    turn = Rotation.from_euler("z", TURN_DEG, degrees=True)
    width, height = BOARD.size_m
    origin = CENTRE + turn.apply([-width / 2, height / 2, 0.0])
    axes = turn * Rotation.from_matrix(np.diag([1.0, -1.0, -1.0]))
    x, y, z, w = axes.as_quat()
    return CameraPose(tuple(origin), (w, x, y, z))


def scene_xml(texture: str) -> str:
    width, height = BOARD.size_m
    cameras = "".join(
        f'<camera name="{name}" pos="{" ".join(map(str, pos))}" mode="targetbody" target="look_{name}" fovy="{FOVY}"/>'
        f'<body name="look_{name}" pos="{" ".join(map(str, at))}"/>'
        for name, (pos, at) in CAMERAS.items()
    )
    return f"""<mujoco><asset><texture name="board" type="2d" file="{texture}"/>
      <material name="board" texture="board" texrepeat="1 1" texuniform="false"/></asset>
      <visual><global offwidth="{WIDTH}" offheight="{HEIGHT}"/>
        <headlight ambient="1 1 1" diffuse="0 0 0" specular="0 0 0"/></visual>
      <worldbody><geom type="plane" size="{width / 2} {height / 2} 0.01" material="board"
        pos="{" ".join(map(str, CENTRE))}" euler="0 0 {TURN_DEG}"/>{cameras}</worldbody></mujoco>"""


@pytest.fixture(scope="module")
def views(tmp_path_factory):
    """Each camera's image of the board and its true pose (MuJoCo's, read back from the data)."""
    texture = tmp_path_factory.mktemp("board") / "board.png"
    cv2.imwrite(str(texture), BOARD.image(pixels_per_square=160))
    model = mujoco.MjModel.from_xml_string(scene_xml(str(texture)))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    renderer = mujoco.Renderer(model, HEIGHT, WIDTH)
    out = {}
    for name in CAMERAS:
        renderer.update_scene(data, camera=name)
        cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
        x, y, z, w = Rotation.from_matrix(data.cam_xmat[cid].reshape(3, 3)).as_quat()
        out[name] = (renderer.render().copy(), CameraPose(tuple(data.cam_xpos[cid]), (w, x, y, z)))
    renderer.close()
    return out


@pytest.mark.parametrize("name", list(CAMERAS))
def test_the_estimated_pose_is_within_a_centimetre_and_a_degree(views, name):
    image, truth = views[name]
    record = calibrate_camera(image, BOARD, board_pose(), FOVY)
    error_m = math.dist(record.pose.pos, truth.pos)
    assert error_m < 0.01, error_m
    assert rotation_error_deg(record.pose, truth) < 1.0
    assert (record.width, record.height, record.fovy_deg) == (WIDTH, HEIGHT, FOVY)


def test_an_image_without_the_board_is_refused_in_one_line(views):
    image, _ = views["above"]
    with pytest.raises(VantageError, match="shows 0 corners") as err:
        calibrate_camera(np.full_like(image, 128), BOARD, board_pose(), FOVY)
    assert "\n" not in str(err.value)
    with pytest.raises(VantageError, match="marker"):
        BoardSpec(marker_m=0.05)
