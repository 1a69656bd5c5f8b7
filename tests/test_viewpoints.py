import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vantage.errors import VantageError
from vantage.sim.tasks import TASKS
from vantage.viewpoints import (
    REFERENCE_PATHS,
    CameraPath,
    CameraPose,
    CameraRig,
    Viewpoint,
    grid67,
    parse_path,
    parse_views,
    random_views,
    resolve_view_set,
    rotate_about,
    uniform_grid,
)


def forward(pose: CameraPose) -> np.ndarray:
    """World direction the camera looks along (MuJoCo cameras look down their -z axis)."""
    w, x, y, z = pose.quat_wxyz
    return Rotation.from_quat([x, y, z, w]).apply([0.0, 0.0, -1.0])


def test_normalization_round_trip():
    rng = np.random.default_rng(0)
    for nu in rng.random((200, 2)):
        view = Viewpoint.from_unit(nu)
        assert np.allclose(view.to_unit(), nu, atol=1e-12)
        again = Viewpoint.from_unit(view.to_unit())
        assert math.isclose(again.h, view.h, abs_tol=1e-9) and math.isclose(again.v, view.v, abs_tol=1e-9)


def test_normalization_matches_design_formula():
    assert Viewpoint.from_unit((0, 0)) == Viewpoint(-90, -45)
    assert Viewpoint.from_unit((1, 1)) == Viewpoint(90, 45)
    assert Viewpoint.from_unit((0.5, 0.5)) == Viewpoint(0, 0)
    assert Viewpoint(45, -22.5).to_unit() == pytest.approx((0.75, 0.25))


@pytest.mark.parametrize("h,v", [(-90.5, 0), (91, 0), (0, 45.01), (0, -46), (float("nan"), 0), (0, float("inf"))])
def test_views_outside_theta_are_refused(h, v):
    with pytest.raises(VantageError, match=r"outside|finite"):
        Viewpoint(h, v)


def test_grid67_is_the_reference_set():
    views = grid67()
    assert len(views) == 67 and len(set(views)) == 67
    assert all(-90 <= v.h <= 90 and -45 <= v.v <= 45 for v in views)
    rows = {}
    for view in views:
        rows.setdefault(view.v, []).append(view.h)
    assert sorted(rows) == [-45, -40, -30, -15, 0, 15, 30, 45]
    assert rows[-45] == [0] and rows[-40] == [-90, 90]
    assert rows[-30] == [-90, -45, 0, 45, 90]
    assert rows[-15] == list(range(-90, 91, 30))
    for v in (0, 15, 30, 45):
        assert rows[v] == list(range(-90, 91, 15))


def test_uniform_grid_spans_theta():
    views = uniform_grid(5, 3)
    assert len(views) == 15
    assert {v.h for v in views} == {-90, -45, 0, 45, 90}
    assert {v.v for v in views} == {-45, 0, 45}
    assert uniform_grid(1, 1) == [Viewpoint(0, 0)]
    with pytest.raises(VantageError):
        uniform_grid(0, 3)


def test_random_views_are_seeded_and_inside():
    a, b, c = random_views(16, seed=3), random_views(16, seed=3), random_views(16, seed=4)
    assert a == b and a != c
    assert len(set(a)) == 16


def test_parse_views_and_named_sets():
    assert parse_views("0,0; 30,15;-90,-45") == [Viewpoint(0, 0), Viewpoint(30, 15), Viewpoint(-90, -45)]
    assert resolve_view_set("default") == [Viewpoint(0, 0)]
    assert len(resolve_view_set("grid67")) == 67
    assert len(resolve_view_set("grid:4x2")) == 8
    assert resolve_view_set("random:5", seed=1) == random_views(5, seed=1)
    for bad in ["grid:axb", "nonsense", "1,2,3", "30", "a,b", ";"]:
        with pytest.raises(VantageError):
            resolve_view_set(bad)


def test_pose_of_default_view_is_the_default_camera():
    for task in TASKS.values():
        pose = task.rig.pose_for(Viewpoint(0, 0))
        assert np.allclose(pose.pos, task.rig.default.pos, atol=1e-12)
        q0 = np.asarray(task.rig.default.quat_wxyz) / np.linalg.norm(task.rig.default.quat_wxyz)
        assert np.allclose(pose.quat_wxyz, q0, atol=1e-12)


def test_each_rotation_keeps_distance_to_its_pivot_and_turns_the_view_with_it():
    rig = TASKS["Lift"].rig
    rng = np.random.default_rng(1)
    for h, v in rng.uniform([-90, -45], [90, 45], size=(25, 2)):
        after_v = rotate_about(rig.default, rig.pivot_v, (0, 1, 0), v)
        d0 = np.linalg.norm(np.subtract(rig.default.pos, rig.pivot_v))
        assert np.linalg.norm(np.subtract(after_v.pos, rig.pivot_v)) == pytest.approx(d0, abs=1e-12)
        after_h = rotate_about(after_v, rig.pivot_h, (0, 0, 1), h)
        d1 = np.linalg.norm(np.subtract(after_v.pos, rig.pivot_h))
        assert np.linalg.norm(np.subtract(after_h.pos, rig.pivot_h)) == pytest.approx(d1, abs=1e-12)
        # rigid: the viewing direction turns by the same rotation as the position
        rot = Rotation.from_rotvec(np.radians(h) * np.array([0, 0, 1])) * Rotation.from_rotvec(
            np.radians(v) * np.array([0, 1, 0])
        )
        assert np.allclose(forward(rig.pose_for(Viewpoint(h, v))), rot.apply(forward(rig.default)), atol=1e-9)


def test_convention_v_minus_45_looks_down_and_plus_45_looks_level():
    rig = TASKS["Lift"].rig
    down = rig.pose_for(Viewpoint(0, -45))
    assert np.allclose(down.pos[:2], [0, 0], atol=1e-3) and down.pos[2] > 1.5
    assert forward(down) @ np.array([0, 0, -1]) > 0.999
    level = rig.pose_for(Viewpoint(0, 45))
    assert level.pos[2] == pytest.approx(0.85, abs=1e-3)
    assert abs(forward(level)[2]) < 5e-3  # the default quaternion is given to 3 decimals
    # positive h turns the camera counter-clockwise seen from above: from +x towards +y
    assert rig.pose_for(Viewpoint(90, 0)).pos[1] > 0.49


def test_dynamic_path_composes_increments():
    rig = TASKS["Lift"].rig
    path = REFERENCE_PATHS[2]
    poses = path.poses(rig, 4)
    assert poses[0] == rig.pose_for(Viewpoint(0, 0))
    assert poses[1] == rig.rotate(poses[0], 0.1, 0.2)
    assert poses[3] == rig.rotate(rig.rotate(poses[1], 0.1, 0.2), 0.1, 0.2)
    assert len({p.pos for p in poses}) == 4


def test_reference_paths_and_custom_paths():
    steps = [(p.dv, p.dh) for p in REFERENCE_PATHS]
    assert steps == [(0.1, 0.0), (0.0, 0.2), (0.1, 0.2), (-0.1, 0.2), (0.1, -0.2), (-0.1, -0.2)]
    custom = parse_path("-0.5,0.25@30,15")
    assert (custom.dv, custom.dh, custom.start) == (-0.5, 0.25, Viewpoint(30, 15))
    with pytest.raises(VantageError):
        parse_path("fast")
    with pytest.raises(VantageError):
        CameraPath(0.0, 0.0)


def test_custom_rig_pivots_are_used():
    rig = CameraRig(CameraPose((1.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0)), pivot_v=(0, 0, 1), pivot_h=(0, 0, 0))
    pose = rig.pose_for(Viewpoint(90, 0))
    assert np.allclose(pose.pos, (0.0, 1.0, 1.0), atol=1e-12)
