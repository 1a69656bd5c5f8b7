"""Camera distributions for training data: seeded, inside Θ where they should be, stair order, the peer's ranges."""

import itertools

import numpy as np
import pytest

from vantage.cameras import CameraRecord, project
from vantage.data.camera_plans import (
    PEER_DISTANCE_M,
    PEER_ELEVATION_DEG,
    PEER_LOOK_AT_CUBE_M,
    CameraPlan,
    draw_cameras,
    look_at,
)
from vantage.errors import VantageError
from vantage.sim.tasks import get_task

RIG = get_task("Lift").rig


def views_of(placements):
    return [[tuple(p.view.as_list()) for p in demo] for demo in placements]


def test_a_plan_is_a_function_of_its_seed():
    plan = CameraPlan("uniform", demos=20, views_per_demo=2, seed=4)
    assert views_of(draw_cameras(plan, RIG)) == views_of(draw_cameras(plan, RIG))
    other = CameraPlan("uniform", demos=20, views_per_demo=2, seed=5)
    assert views_of(draw_cameras(plan, RIG)) != views_of(draw_cameras(other, RIG))


def test_uniform_views_cover_theta_and_their_poses_are_the_rigs():
    placements = draw_cameras(CameraPlan("uniform", demos=400, seed=0), RIG)
    assert all(len(demo) == 1 for demo in placements)
    hs = np.array([demo[0].view.h for demo in placements])
    vs = np.array([demo[0].view.v for demo in placements])
    # uniform over [-90, 90] × [-45, 45]: every sixth of each range holds about a sixth of the draws
    assert np.histogram(hs, bins=6, range=(-90, 90))[0].min() > 40
    assert np.histogram(vs, bins=6, range=(-45, 45))[0].min() > 40
    first = placements[0][0]
    assert first.pose == RIG.pose_for(first.view)


def test_stair_order_moves_one_camera_between_consecutive_demos():
    placements = views_of(draw_cameras(CameraPlan("stair", demos=12, views_per_demo=4, seed=1), RIG))
    for before, after in itertools.pairwise(placements):
        assert len(set(before) & set(after)) == 3
    assert len({v for demo in placements for v in demo}) == 4 + 11  # a new view at every step


def test_peer_cameras_look_at_the_workspace_from_the_peers_ranges():
    placements = draw_cameras(CameraPlan("peer", demos=200, seed=2), RIG)
    centre = np.asarray(RIG.pivot_v)
    reach = np.sqrt(3) * PEER_LOOK_AT_CUBE_M / 2  # the farthest a jittered look-at point lies from the centre
    for demo in placements:
        (placement,) = demo
        assert placement.view is None
        pos = np.asarray(placement.pose.pos)
        assert PEER_DISTANCE_M[0] - reach <= np.linalg.norm(pos - centre) <= PEER_DISTANCE_M[1] + reach
        axis = -CameraRecord(placement.pose, 45, 8, 8).rotation()[:, 2]  # the camera looks along its −z
        elevation = np.degrees(np.arcsin(-axis[2]))
        assert PEER_ELEVATION_DEG[0] - 15 < elevation < PEER_ELEVATION_DEG[1] + 15
        assert pos[0] - centre[0] > -reach  # within 90° of the default camera's azimuth (+x here)
    azimuths = [np.degrees(np.arctan2(d[0].pose.pos[1], d[0].pose.pos[0])) for d in placements]
    assert min(azimuths) < -60 and max(azimuths) > 60


def test_look_at_puts_the_target_at_the_image_centre_with_level_rows():
    target = np.array([0.1, -0.2, 0.9])
    pose = look_at(np.array([0.8, 0.5, 1.6]), target)
    camera = CameraRecord(pose, 45, 64, 48)
    row, col = project(camera, target)
    assert row == pytest.approx(24) and col == pytest.approx(32)
    assert abs(camera.rotation()[2, 0]) < 1e-9  # the camera's x axis is horizontal


def test_bad_plans_are_refused_in_one_line():
    for kind, demos, per in (("spiral", 10, 1), ("uniform", 0, 1), ("stair", 10, 0)):
        with pytest.raises(VantageError) as err:
            CameraPlan(kind, demos=demos, views_per_demo=per)
        assert "\n" not in str(err.value)
