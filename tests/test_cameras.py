"""Camera records and Plücker ray maps, checked against MuJoCo's own projection: a marker rendered at a
known world point lies on the ray of the pixel where it appears."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vantage.cameras import CameraRecord, distance_to_ray, pixel_directions, plucker_map, project
from vantage.errors import VantageError
from vantage.viewpoints import CameraPose

#: a tilted, rolled camera with a non-square image (a wrong aspect or axis would show)
POS = (0.9, -0.6, 1.4)
QUAT = tuple(np.roll(Rotation.from_euler("xyz", [50, 10, 35], degrees=True).as_quat(), 1))  # w, x, y, z
FOVY, WIDTH, HEIGHT = 50.0, 96, 64
SCENE = """
<mujoco>
  <visual><global offwidth="200" offheight="200"/><headlight ambient="1 1 1" diffuse="0 0 0" specular="0 0 0"/></visual>
  <worldbody>
    <camera name="cam" pos="{pos}" quat="{quat}" fovy="{fovy}"/>
    <geom name="marker" type="sphere" size="0.03" pos="{marker}" rgba="1 0 0 1"/>
  </worldbody>
</mujoco>
"""


def render_marker(marker: np.ndarray) -> np.ndarray:
    xml = SCENE.format(pos=" ".join(map(str, POS)), quat=" ".join(map(str, QUAT)), fovy=FOVY,
                       marker=" ".join(map(str, marker)))  # fmt: skip
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, height=HEIGHT, width=WIDTH) as renderer:
        renderer.update_scene(data, camera="cam")
        return renderer.render()


def camera() -> CameraRecord:
    return CameraRecord(CameraPose(POS, QUAT), FOVY, WIDTH, HEIGHT)


@pytest.mark.parametrize("offset", [(0.0, 0.0), (0.5, 0.3), (-0.7, -0.4)])
def test_a_rendered_marker_lies_on_the_ray_of_the_pixel_where_it_appears(offset) -> None:
    cam = camera()
    forward = -cam.rotation()[:, 2]  # the camera looks along its −z
    right, up = cam.rotation()[:, 0], cam.rotation()[:, 1]
    marker = np.asarray(POS) + 1.5 * forward + 1.5 * np.tan(np.radians(FOVY / 2)) * (offset[0] * right + offset[1] * up)
    image = render_marker(marker)
    red = (image[..., 0] > 150) & (image[..., 1] < 80)
    assert red.sum() >= 4, "the marker is not in view"
    rows, cols = np.nonzero(red)
    centre = rows.mean() + 0.5, cols.mean() + 0.5  # pixel centres sit at .5
    expected = project(cam, marker)
    assert expected is not None and np.hypot(centre[0] - expected[0], centre[1] - expected[1]) < 0.75
    row, col = int(centre[0]), int(centre[1])
    pixel_angle = np.radians(FOVY) / HEIGHT
    assert distance_to_ray(cam, row, col, marker) < 1.5 * pixel_angle * np.linalg.norm(marker - np.asarray(POS))


def test_the_ray_map_holds_unit_directions_and_their_moments() -> None:
    cam = camera()
    rays = plucker_map(cam)
    assert rays.shape == (6, HEIGHT, WIDTH) and rays.dtype == np.float32
    d, m = rays[:3].astype(float), rays[3:].astype(float)
    assert np.allclose(np.linalg.norm(d, axis=0), 1, atol=1e-6)
    assert np.allclose((d * m).sum(axis=0), 0, atol=1e-5)  # a moment is orthogonal to its direction
    # the moment does not depend on where along the ray the origin sits
    along = CameraRecord(CameraPose(tuple(np.asarray(POS) + 0.3 * d[:, 10, 20]), QUAT), FOVY, WIDTH, HEIGHT)
    assert np.allclose(plucker_map(along)[3:, 10, 20], m[:, 10, 20], atol=1e-5)
    centre = pixel_directions(CameraRecord(cam.pose, FOVY, 2, 2)).mean(axis=(0, 1))
    assert np.allclose(centre / np.linalg.norm(centre), -cam.rotation()[:, 2], atol=1e-9)  # the optical axis


def test_a_record_round_trips_and_a_bad_one_is_one_line() -> None:
    cam = camera()
    assert CameraRecord.from_dict(cam.as_dict()).as_dict() == cam.as_dict()
    with pytest.raises(VantageError, match=r"not a camera record .*fovy_deg"):
        CameraRecord.from_dict({"pos": [0, 0, 0], "quat_wxyz": [1, 0, 0, 0]})
    with pytest.raises(VantageError, match="fovy 180"):
        CameraRecord(cam.pose, 180.0, 4, 4)
    assert project(cam, np.asarray(POS) + cam.rotation()[:, 2]) is None  # behind the camera
