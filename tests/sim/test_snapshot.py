import numpy as np
import pytest

from vantage.sim.snapshot import contact_sheet, sheet_layout
from vantage.viewpoints import Viewpoint, grid67, random_views


def test_grid67_is_laid_out_as_a_map_of_theta():
    views = grid67()
    rows, cols, cells = sheet_layout(views)
    assert (rows, cols) == (8, 13)
    assert len(set(cells)) == 67
    # top row is v = -45 (from above), left column is h = -90
    assert cells[views.index(Viewpoint(0, -45))] == (0, 6)
    assert cells[views.index(Viewpoint(-90, 45))] == (7, 0)


def test_scattered_views_fall_back_to_a_plain_grid():
    views = random_views(10, seed=0)
    rows, cols, cells = sheet_layout(views)
    assert rows * cols >= 10 and cols == 4
    assert cells == [divmod(i, 4) for i in range(10)]


def test_contact_sheet_places_each_tile():
    views = [Viewpoint(0, 0), Viewpoint(90, 0)]
    red = np.zeros((10, 10, 3), np.uint8)
    red[..., 0] = 255
    blue = np.zeros((10, 10, 3), np.uint8)
    blue[..., 2] = 255
    sheet = np.asarray(contact_sheet([red, blue], views, "t"))
    reds = np.argwhere((sheet[..., 0] == 255) & (sheet[..., 2] == 0))
    blues = np.argwhere((sheet[..., 2] == 255) & (sheet[..., 0] == 0))
    assert len(reds) >= 120 * 120 and len(blues) >= 120 * 120  # upscaled to readable tiles
    assert reds[:, 1].max() < blues[:, 1].min()  # h = 0 left of h = 90


def test_a_long_title_fits_a_narrow_sheet():
    """The title's ink stays inside the sheet; before, a 3-tile-wide sheet cut its end off."""
    views = [Viewpoint(h, 0) for h in (-45, 0, 45)]
    tiles = [np.full((10, 10, 3), 128, np.uint8)] * 3
    title = "PickPlaceCan: 9 viewpoints (h, v in degrees), scene seed 0, 168x168 px"  # what was cut off
    sheet = np.asarray(contact_sheet(tiles, views, title))
    band = sheet[:28]  # the title's band, above the tiles
    ink_columns = np.flatnonzero((band < 100).all(axis=2).any(axis=0))
    assert ink_columns.size and ink_columns.max() < sheet.shape[1] - 2
    short = np.asarray(contact_sheet(tiles, views, "t"))
    assert (short[:28] < 100).all(axis=2).any()  # a short title is still drawn


@pytest.mark.sim
def test_a_sheet_in_randomized_scenery_shows_one_look_from_every_view():
    from vantage.sim.scenery import Scenery
    from vantage.sim.snapshot import images_over_views
    from vantage.sim.tasks import get_task
    from vantage.viewpoints import Viewpoint

    views, lift = [Viewpoint(0, 0), Viewpoint(45, 15)], get_task("Lift")
    fixed = images_over_views(lift, views, seed=3, size=32)
    looks = images_over_views(lift, views, seed=3, size=32, scenery=Scenery("randomized", 1))
    again = images_over_views(lift, views, seed=3, size=32, scenery=Scenery("randomized", 1))
    assert all(np.array_equal(a, b) for a, b in zip(looks, again, strict=True))
    assert all(not np.array_equal(a, b) for a, b in zip(looks, fixed, strict=True))
