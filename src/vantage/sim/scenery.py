"""What a scene looks like: robosuite's fixed arena, or its table, floor, walls and lights randomized.

An unconditioned policy trained in one fixed arena can read the camera's pose off the static
background (the table's edge, the wall's corner), a shortcut that breaks when the room changes.
A ``randomized`` scenery redraws the arena's textures and colours and the lights for every
episode or rendered demonstration with robosuite's own domain-randomization modders
(:class:`~robosuite.utils.mjmod.TextureModder` with its wrapper's texture and material settings,
colours drawn uniformly, limited to the arena's geoms, and
:class:`~robosuite.utils.mjmod.LightingModder` with its defaults), so the robot and the task's
objects keep their looks. Each look is drawn from a seed: the scenery's seed and the draw's name
(a rollout's scene seed, a demo's name), so the same draw always gets the same look. Only the
renderer's copy of the model changes; physics never does.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
from dataclasses import dataclass
from typing import Any, Literal, get_args

import mujoco
import numpy as np

from vantage.errors import SettingError

SceneryKind = Literal["fixed", "randomized"]
SCENERY_KINDS: tuple[str, ...] = get_args(SceneryKind)

#: the model fields a look is made of (everything the two modders write)
LOOK_FIELDS = (
    "geom_rgba", "mat_rgba", "mat_reflectance", "mat_shininess", "mat_specular", "tex_data",
    "light_pos", "light_dir", "light_specular", "light_ambient", "light_diffuse", "light_active",
)  # fmt: skip

#: the arena's geoms a randomized scenery redraws (robosuite's table arena names them so)
ARENA_PREFIXES = ("floor", "wall", "table")


@dataclass(frozen=True)
class Scenery:
    """How scenes look: ``fixed`` (robosuite's arena as it is) or ``randomized`` (a look per draw from ``seed``)."""

    kind: SceneryKind = "fixed"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.kind not in SCENERY_KINDS:
            raise SettingError("scenery", self.kind, f"use one of {', '.join(SCENERY_KINDS)}")

    @property
    def randomized(self) -> bool:
        return self.kind == "randomized"

    def look(self, draw: int | str) -> int:
        """The look seed of one draw (a scene seed or a demo's name): a 32-bit digest of (seed, draw)."""
        digest = hashlib.sha256(f"scenery|{self.seed}|{draw}".encode()).digest()
        return int.from_bytes(digest[:4], "big")

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "seed": self.seed}

    def record_fields(self) -> dict[str, Any]:
        """What a key or a settings record adds for this scenery: nothing for the fixed arena (so every key
        and record made before sceneries stays), else ``{"scenery": …}``."""
        return {"scenery": self.as_dict()} if self.randomized else {}


FIXED_SCENERY = Scenery()


def arena_geom_names(model: mujoco.MjModel) -> list[str]:
    """The named visual geoms of the arena (table, floor, walls); collision geoms are never drawn."""
    names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in range(model.ngeom))
    return [n for n in names if n and n.startswith(ARENA_PREFIXES) and not n.endswith("_collision")]


def _modder_model(model: mujoco.MjModel) -> Any:
    """robosuite's model wrapper for ``model``, with two texture fields as robosuite's modders know them.

    robosuite 1.5's :class:`TextureModder` was written for MuJoCo 2: it reads ``tex_rgb``, which MuJoCo 3
    calls ``tex_data`` (three channels for every texture robosuite's arenas load; checked in
    :class:`SceneryStyler`), and one texture per material in ``mat_texid``, which MuJoCo 3 keeps per
    texture role (the colour's is ``mjTEXROLE_RGB``)."""
    from robosuite.utils.binding_utils import MjModel

    class _TexDataModel(MjModel):
        @property
        def tex_rgb(self) -> np.ndarray:
            return self._model.tex_data

        @property
        def mat_texid(self) -> np.ndarray:
            return self._model.mat_texid[:, mujoco.mjtTextureRole.mjTEXROLE_RGB]

    return _TexDataModel(model)


class _ModderHost:
    """What robosuite's modders need of a simulation: its model, and a render context that exists (so a
    modder uploads nothing itself: :meth:`SceneryStyler.restyle` uploads to the renderer that draws)."""

    def __init__(self, model: Any) -> None:
        self.model = model
        self._render_context_offscreen = object()


class SceneryStyler:
    """Redraws the look of one model (a renderer's own copy) and says which textures to upload again."""

    def __init__(self, model: mujoco.MjModel) -> None:
        from robosuite.utils.mjmod import LightingModder, TextureModder

        # robosuite.wrappers prints a notice about gym's wrapper (unused here) to stdout on import
        with contextlib.redirect_stdout(io.StringIO()):
            from robosuite.wrappers.domain_randomization_wrapper import DEFAULT_COLOR_ARGS, DEFAULT_LIGHTING_ARGS

        if np.any(model.tex_nchannel != 3):
            raise SettingError("scenery", "randomized", "this model has textures that are not RGB: use fixed")
        self.model = model
        host = _ModderHost(_modder_model(model))
        # colours drawn over the whole cube (the modder's own default), not within 20% of the originals as
        # robosuite's wrapper does: a nearby colour leaves the background as readable as before
        colours = {**DEFAULT_COLOR_ARGS, "geom_names": arena_geom_names(model), "randomize_local": False}
        self._textures = TextureModder(host, random_state=np.random.RandomState(0), **colours)
        self._lights = LightingModder(host, random_state=np.random.RandomState(0), **DEFAULT_LIGHTING_ARGS)
        self._defaults = {field: getattr(model, field).copy() for field in LOOK_FIELDS}
        self._arena_textures = sorted(
            {int(t) for g in self._geom_ids() for t in model.mat_texid[model.geom_matid[g]] if t >= 0}
            | {int(t) for t in np.flatnonzero(model.tex_type == mujoco.mjtTexture.mjTEXTURE_SKYBOX)}
        )

    def _geom_ids(self) -> list[int]:
        ids = (mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in self._textures.geom_names)
        return [g for g in ids if self.model.geom_matid[g] >= 0]

    def restyle(self, look: int | None) -> list[int]:
        """The model's look drawn from seed ``look`` (None: robosuite's own); the ids of the textures
        the model now holds new bitmaps for (a renderer uploads them before its next frame)."""
        for field, value in self._defaults.items():  # the modders' own restore leaves materials whitened
            getattr(self.model, field)[...] = value
        if look is not None:
            for modder in (self._textures, self._lights):
                modder.random_state = np.random.RandomState(look)
                modder.randomize()
        return list(self._arena_textures)
