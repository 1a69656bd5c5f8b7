"""Render profiles: the same scene drawn with fewer triangles, physics untouched.

On a CPU (llvmpipe) a Lift frame's cost is in its triangles, not its pixels: the robot's visual
meshes hold about 167,000 of them, and ``mjr_render`` costs about the same at 84, 168 and 336 px.
A profile other than ``full`` draws every untextured visual mesh of more than ``MIN_FACES``
triangles simplified by quadric edge collapse (Garland & Heckbert, 1997, through the
``fast-simplification`` package), keeping ``1 − reduction`` of its faces.

The simplification is applied to a *copy* of the model that only the renderer sees: bodies, joints,
collision geoms and every physics quantity stay the simulator's own, and the renderer reads the
simulator's ``MjData`` (the copy has the same sizes), so a profile changes pixels and nothing else.
A simplified mesh is written into its own slots of the copy's vertex, face and normal arrays (it
never has more vertices or faces than the original), with per-vertex normals recomputed from its
faces; its texture coordinates are dropped, which is why textured meshes are left whole.
Simplified meshes are cached per process by their content, so a worker that rebuilds its model at a
hard reset pays once.
"""

from __future__ import annotations

import copy
import hashlib
from typing import Literal

import mujoco
import numpy as np

from vantage.errors import VantageError

RenderProfileName = Literal["full", "faces50", "faces25", "faces10"]
#: profile -> share of each simplified mesh's faces removed (``facesN`` keeps about N% of them;
#: ``full``: robosuite's meshes as they are)
RENDER_PROFILES: dict[str, float] = {"full": 0.0, "faces50": 0.5, "faces25": 0.75, "faces10": 0.9}
#: the profile new images are drawn with: the fastest whose images stay within 3 grey levels (mean absolute
#: difference) of robosuite's own, measured by ``benchmarks/render_profiles.py`` (docs/benchmarks/rendering-and-data.md)
DEFAULT_RENDER_PROFILE: RenderProfileName = "faces50"
#: the profile of images Vantage did not draw or drew before profiles existed: robosuite's meshes
ROBOSUITE_PROFILE: RenderProfileName = "full"
#: meshes with at most this many faces are drawn whole (a gripper pad, a screw): too few to matter
MIN_FACES = 200

_cache: dict[tuple[str, float], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def check_profile(name: str) -> float:
    """The reduction of a named profile; an unknown name is a one-line error."""
    if name not in RENDER_PROFILES:
        raise VantageError(f"unknown render profile {name!r}: use one of {', '.join(RENDER_PROFILES)}")
    return RENDER_PROFILES[name]


def visual_meshes(model: mujoco.MjModel) -> list[int]:
    """Ids of the meshes drawn by visual geoms (group ≠ 0) whose materials carry no texture."""
    drawn, textured = set(), set()
    for g in range(model.ngeom):
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        mesh = int(model.geom_dataid[g])
        if model.geom_group[g] != 0:
            drawn.add(mesh)
        material = int(model.geom_matid[g])
        if material >= 0 and (np.asarray(model.mat_texid[material]) >= 0).any():
            textured.add(mesh)
    return sorted(drawn - textured)


def triangles(model: mujoco.MjModel, meshes: list[int] | None = None) -> int:
    """Faces of the given meshes (default: every visual mesh): what a frame draws."""
    ids = visual_meshes(model) if meshes is None else meshes
    return int(sum(int(model.mesh_facenum[i]) for i in ids))


def welded(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One vertex per position (meshes store a copy per corner along sharp edges), degenerate faces dropped.

    Without it an edge collapse sees a seam as two open borders and tears the surface open there.
    """
    unique, inverse = np.unique(np.round(vertices, 7), axis=0, return_inverse=True)
    merged = inverse.reshape(-1)[faces]
    keep = (merged[:, 0] != merged[:, 1]) & (merged[:, 1] != merged[:, 2]) & (merged[:, 0] != merged[:, 2])
    return unique, merged[keep]


def simplify_mesh(vertices: np.ndarray, faces: np.ndarray, reduction: float) -> tuple[np.ndarray, np.ndarray]:
    """Quadric edge collapse of the welded mesh keeping about ``1 − reduction`` of its faces: (vertices, faces)."""
    import fast_simplification

    points, faces = welded(vertices, faces)
    points, kept = fast_simplification.simplify(
        np.ascontiguousarray(points, dtype=np.float32), np.ascontiguousarray(faces, dtype=np.int32), reduction
    )
    return np.asarray(points, dtype=np.float64), np.asarray(kept, dtype=np.int64)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit per-vertex normals: the area-weighted sum of the faces around each vertex."""
    v0, v1, v2 = (vertices[faces[:, j]] for j in range(3))
    face_normals = np.cross(v1 - v0, v2 - v0)
    normals = np.zeros_like(vertices)
    for j in range(3):
        np.add.at(normals, faces[:, j], face_normals)
    return normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)


def _simplified(model: mujoco.MjModel, mesh: int, reduction: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    va, nv = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    fa, nf = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
    vertices = np.array(model.mesh_vert[va : va + nv], dtype=np.float64)
    faces = np.array(model.mesh_face[fa : fa + nf], dtype=np.int64)
    key = (hashlib.sha256(vertices.tobytes() + faces.tobytes()).hexdigest(), reduction)
    if key not in _cache:
        points, kept = simplify_mesh(vertices, faces, reduction)
        _cache[key] = (points, kept, vertex_normals(points, kept))
    return _cache[key]


def render_model(model: mujoco.MjModel, profile: str = "full") -> mujoco.MjModel:
    """The model a renderer with ``profile`` draws: ``model`` itself for ``full``, else a copy whose
    untextured visual meshes are simplified (see the module docstring)."""
    reduction = check_profile(profile)
    if reduction == 0:
        return model
    light = copy.deepcopy(model)
    for mesh in visual_meshes(model):
        if int(model.mesh_facenum[mesh]) <= MIN_FACES:
            continue
        points, faces, normals = _simplified(model, mesh, reduction)
        room = min(int(model.mesh_vertnum[mesh]), int(model.mesh_normalnum[mesh]))
        if not len(faces) or len(points) > room or len(faces) > int(model.mesh_facenum[mesh]):
            continue  # never happens for an edge collapse; kept whole if it did
        va, fa, na = int(light.mesh_vertadr[mesh]), int(light.mesh_faceadr[mesh]), int(light.mesh_normaladr[mesh])
        light.mesh_vert[va : va + len(points)] = points
        light.mesh_normal[na : na + len(points)] = normals
        light.mesh_face[fa : fa + len(faces)] = faces
        light.mesh_facenormal[fa : fa + len(faces)] = faces  # one normal per vertex, indexed like it
        light.mesh_vertnum[mesh] = len(points)
        light.mesh_normalnum[mesh] = len(points)
        light.mesh_facenum[mesh] = len(faces)
        light.mesh_texcoordadr[mesh] = -1  # untextured: its texture coordinates are never drawn
    return light
