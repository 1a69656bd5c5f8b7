"""Contact sheets: one seeded scene seen from many viewpoints, a labelled tile per view.

Views that lie on a lattice (like grid67) are laid out as a map of Θ: columns are h
(left to right, -90 … 90) and rows are v (top to bottom, -45 = from above … 45 = level).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from vantage.fileio import atomic_path
from vantage.sim.env import ViewpointEnv
from vantage.sim.scenery import FIXED_SCENERY, Scenery
from vantage.sim.tasks import TaskSpec
from vantage.viewpoints import Viewpoint

_BACKGROUND = (255, 255, 255)
_INK = (30, 30, 30)
_MIN_TILE = 120  # tiles are upscaled (nearest) to at least this many pixels


def images_over_views(task: TaskSpec, views: Sequence[Viewpoint], *, seed: int, size: int,
                      scenery: Scenery = FIXED_SCENERY) -> list[np.ndarray]:  # fmt: skip
    """Images of the scene of ``reset(seed)`` (in its look, under a randomized scenery) from each view, in order."""
    with ViewpointEnv(task, seed=seed, image_size=size, scenery=scenery) as env:
        env.reset(seed=seed)
        images = []
        for view in views:
            env.set_camera(view)
            images.append(env.render())
    return images


def sheet_layout(views: Sequence[Viewpoint]) -> tuple[int, int, list[tuple[int, int]]]:
    """(rows, cols, cell of each view): a map of Θ when the views fill a lattice well, else a grid."""
    hs = sorted({view.h for view in views})
    vs = sorted({view.v for view in views})
    if len(hs) * len(vs) <= 2 * len(views) and len(set(views)) == len(views):
        return len(vs), len(hs), [(vs.index(view.v), hs.index(view.h)) for view in views]
    cols = math.ceil(math.sqrt(len(views)))
    rows = math.ceil(len(views) / cols)
    return rows, cols, [divmod(i, cols) for i in range(len(views))]


def _font(size: int) -> ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):
        return ImageFont.load_default()


def title_font(draw: ImageDraw.ImageDraw, title: str, width: int, largest: int = 18) -> ImageFont.ImageFont:
    """The largest font, down to 8 px, in which ``title`` fits ``width`` pixels (a sheet of few tiles is narrow)."""
    for size in range(largest, 8, -1):
        font = _font(size)
        if draw.textlength(title, font=font) <= width:
            return font
    return _font(8)


def contact_sheet(images: Sequence[np.ndarray], views: Sequence[Viewpoint], title: str) -> Image.Image:
    """Compose labelled tiles into one picture."""
    rows, cols, cells = sheet_layout(views)
    scale = max(1, math.ceil(_MIN_TILE / images[0].shape[0]))
    tile_h, tile_w = images[0].shape[0] * scale, images[0].shape[1] * scale
    label_h, title_h, pad = 18, 30, 4
    sheet = Image.new(
        "RGB", (cols * (tile_w + pad) + pad, title_h + rows * (tile_h + label_h + pad) + pad), _BACKGROUND
    )
    draw = ImageDraw.Draw(sheet)
    draw.text((pad, 6), title, fill=_INK, font=title_font(draw, title, sheet.width - 2 * pad))
    label_font = _font(13)
    for image, view, (row, col) in zip(images, views, cells, strict=True):
        x = pad + col * (tile_w + pad)
        y = title_h + row * (tile_h + label_h + pad)
        tile = Image.fromarray(image).resize((tile_w, tile_h), Image.NEAREST)
        sheet.paste(tile, (x, y))
        draw.text((x + 2, y + tile_h + 2), f"h={view.h:g} v={view.v:g}", fill=_INK, font=label_font)
    return sheet


def write_contact_sheet(
    task: TaskSpec,
    views: Sequence[Viewpoint],
    out: str | os.PathLike[str],
    *,
    seed: int = 0,
    size: int = 84,
    scenery: Scenery = FIXED_SCENERY,
) -> Path:
    """Render ``views`` of one seeded scene of ``task`` and write the sheet as PNG (atomically)."""
    images = images_over_views(task, views, seed=seed, size=size, scenery=scenery)
    looks = f", {scenery.kind} scenery (seed {scenery.seed})" if scenery.randomized else ""
    title = f"{task.name}: {len(views)} viewpoints (h, v in degrees), scene seed {seed}{looks}, {size}x{size} px"
    sheet = contact_sheet(images, views, title)
    with atomic_path(out) as tmp:
        sheet.save(tmp, format="PNG")
    return Path(out)
