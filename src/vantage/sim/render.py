"""A fast offscreen renderer for one camera, equivalent to robosuite's camera observation.

robosuite renders camera observations through its own ``MjRenderContextOffscreen`` with
multisampling and reflections; on a CPU (llvmpipe) that costs ~55–67 ms per 84×84 frame.
:class:`FastRenderer` draws the same scene with ``mujoco.Renderer``, with reflections and
multisample anti-aliasing off, and only the visual geoms (geom group 0 holds robosuite's
collision geoms and is hidden, as robosuite hides it). Images follow robosuite's
images are upright (row 0 at the top), the convention of robomimic's datasets, whose
environment wrapper flips robosuite's bottom-up ``"opengl"`` images the same way.
"""

from __future__ import annotations

import atexit
import copy
import functools
import importlib.util
import weakref

import mujoco
import numpy as np

from vantage.errors import VantageError
from vantage.sim.meshes import DEFAULT_RENDER_PROFILE, render_model
from vantage.sim.scenery import SceneryStyler


@functools.cache
def load_triton_before_gl() -> None:
    """Import triton, if installed, before the first GL context of the process is made.

    Triton (torch's GPU compiler, bundled with CUDA builds of torch) ships its own LLVM. Loaded
    after Mesa's llvmpipe has started, the two clash and the process dies with a segmentation
    fault on ``import torchvision`` (seen here: torch 2.14.1, Mesa 22.3). In this order both work.
    """
    if importlib.util.find_spec("triton") is not None:
        importlib.import_module("triton")


def robosuite_flips_images() -> bool:
    """True when robosuite's camera observations are bottom-up (its default ``"opengl"`` convention)."""
    from robosuite import macros

    return macros.IMAGE_CONVENTION == "opengl"


#: the model fields a frame is drawn from, besides the state (poses come from the data)
SCENERY_FIELDS = (
    "geom_type", "geom_dataid", "geom_matid", "geom_group", "geom_size", "geom_rgba",
    "mat_rgba", "mat_texid", "mat_emission", "mat_specular", "mat_shininess", "mat_reflectance",
    "mesh_vertadr", "mesh_vertnum", "mesh_faceadr", "mesh_facenum", "mesh_vert", "mesh_face",
    "tex_type", "tex_height", "tex_width", "tex_adr", "tex_data",
    "light_type", "light_directional", "light_castshadow",
    "light_ambient", "light_diffuse", "light_specular", "light_attenuation",
    "cam_fovy", "cam_ipd", "site_group",
)  # fmt: skip


def _visual_settings(model: mujoco.MjModel) -> tuple:
    """The model's settings of how a scene looks (not the offscreen buffer's size, which each renderer
    sets on its own copy)."""
    looks = (repr(getattr(model.vis, part)) for part in ("headlight", "map", "rgba", "quality"))
    return (model.stat.extent, model.vis.global_.fovy, model.vis.global_.ipd, *looks)


def same_scenery(a: mujoco.MjModel, b: mujoco.MjModel) -> bool:
    """Whether a renderer built from model ``a`` draws model ``b``'s states as ``b``'s own would: the same
    meshes, geoms, materials, textures, lights and cameras, and the same visual settings."""
    if a is b:
        return True
    for field in SCENERY_FIELDS:
        x, y = getattr(a, field, None), getattr(b, field, None)
        if (x is None) != (y is None) or (x is not None and not np.array_equal(x, y)):
            return False
    return _visual_settings(a) == _visual_settings(b)


#: renderers not closed yet (weakly held): closed at exit, see _close_open_renderers
_open_renderers: weakref.WeakSet[FastRenderer] = weakref.WeakSet()


def _close_open_renderers() -> None:
    """Close the renderers a program left open, while EGL can still free their contexts: mujoco's own
    finalizers run later, during the interpreter's teardown, and print a traceback for each context."""
    for renderer in list(_open_renderers):
        renderer.close()


@functools.cache
def _close_open_renderers_at_exit() -> None:
    """Registered after the first GL context exists: exit handlers run last-registered first, and the
    GL backend's own handler (EGL's terminate, registered when it is first loaded) must run after ours."""
    atexit.register(_close_open_renderers)


class FrustumCuller:
    """Skips the mesh geoms of a scene that lie wholly outside the camera's view: the same image, fewer triangles.

    On a CPU (llvmpipe) a frame's cost is mostly its triangles, and every one is transformed and
    clipped even when no pixel shows it: at Lift's default view about 60% of the robot's simplified
    mesh faces (its upper links, above the image) lie outside the view. Each mesh geom is bounded by a
    sphere around its frame's origin (the farthest of its vertices, which MuJoCo stores in the geom's
    frame); a sphere wholly behind the camera or beyond one of the four side planes of the view
    pyramid cannot touch a pixel, and its geom is marked as drawing nothing (``mjGEOM_NONE``) in the
    scene just built, never in the model. Only valid where nothing outside the view shows up inside it:
    no reflections and no shadow-casting lights (:meth:`applies`).
    """

    def __init__(self, model: mujoco.MjModel, camera_id: int, width: int, height: int) -> None:
        radius = np.full(model.ngeom, np.inf)  # only meshes are culled: primitives are a few triangles
        for geom in np.flatnonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_MESH):
            mesh = model.geom_dataid[geom]
            start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
            vertices = model.mesh_vert[start : start + count]
            radius[geom] = np.linalg.norm(vertices, axis=1).max() * (1 + 1e-6) + 1e-6 if count else np.inf
        self.radius = radius
        tan_v = np.tan(np.deg2rad(model.cam_fovy[camera_id]) / 2)
        self.tan = (tan_v * width / height, tan_v)  # half-extents of the view at unit depth
        self.secant = (np.hypot(1, self.tan[0]), np.hypot(1, self.tan[1]))
        self._scene_meshes: tuple[int, np.ndarray, np.ndarray] | None = None  # (ngeom, scene slots, geom ids)

    @staticmethod
    def applies(model: mujoco.MjModel, scene: mujoco.MjvScene) -> bool:
        """Whether geoms outside the view can change no pixel: no reflections, no light casting shadows."""
        shadows = scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] and bool(np.any(model.light_castshadow))
        return not shadows and not scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION]

    def _meshes_in(self, scene: mujoco.MjvScene) -> tuple[np.ndarray, np.ndarray]:
        """The scene's slots holding model mesh geoms, and those geoms' ids (kept while the scene's size is)."""
        if self._scene_meshes is None or self._scene_meshes[0] != scene.ngeom:
            slots, ids = [], []
            for slot in range(scene.ngeom):
                geom = scene.geoms[slot]
                if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.type == mujoco.mjtGeom.mjGEOM_MESH:
                    slots.append(slot)
                    ids.append(geom.objid)
            self._scene_meshes = (scene.ngeom, np.array(slots, dtype=int), np.array(ids, dtype=int))
        return self._scene_meshes[1], self._scene_meshes[2]

    def outside(self, scene: mujoco.MjvScene, data: mujoco.MjData) -> np.ndarray:
        """The scene slots of the mesh geoms that no pixel of the view can show."""
        slots, ids = self._meshes_in(scene)
        if not len(slots):
            return slots
        # a mono frame is drawn from the mean of the scene's two eye cameras (each sits ipd / 2 aside)
        camera = mujoco.mjv_averageCamera(scene.camera[0], scene.camera[1])
        forward, up = np.asarray(camera.forward, dtype=float), np.asarray(camera.up, dtype=float)
        offset = data.geom_xpos[ids] - np.asarray(camera.pos, dtype=float)
        depth, across, above = offset @ forward, offset @ np.cross(forward, up), offset @ up
        radius = self.radius[ids]
        out = depth < -radius
        out |= (np.abs(across) - self.tan[0] * depth) > radius * self.secant[0]
        out |= (np.abs(above) - self.tan[1] * depth) > radius * self.secant[1]
        return slots[out]


class FastRenderer:
    """Render one named camera of a MuJoCo model at a fixed size.

    Args:
        model: the ``mujoco.MjModel`` to draw (robosuite: ``env.sim.model._model``).
        camera: camera name in the model.
        height, width: image size in pixels.
        visual_only: hide geom group 0 (robosuite's collision geoms).
        fast: turn off reflections and multisampling (the speed-up; a small pixel difference).
        profile: the render profile (:mod:`vantage.sim.meshes`; default ``faces50``): ``full`` draws
            robosuite's meshes, ``faces50`` / ``faces25`` / ``faces10`` simplified ones (physics untouched: only the
            renderer's copy of the model changes).
        culling: skip the mesh geoms wholly outside the view (:class:`FrustumCuller`; the same image) where
            nothing outside the view can show inside it; False draws every geom (the old renderer, for checks).
        restylable: draw from a copy of the model of the renderer's own, so :meth:`restyle` can change its
            look (a simplified profile draws from a copy anyway; ``full`` would draw the simulator's own).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        camera: str = "agentview",
        height: int = 84,
        width: int = 84,
        *,
        visual_only: bool = True,
        fast: bool = True,
        profile: str = DEFAULT_RENDER_PROFILE,
        culling: bool = True,
        restylable: bool = False,
    ) -> None:
        if height < 1 or width < 1:
            raise VantageError(f"image size {width}x{height} is empty: give a positive size, e.g. 84")
        load_triton_before_gl()
        drawn = render_model(model, profile)
        model = copy.deepcopy(drawn) if restylable and drawn is model else drawn
        self._styler: SceneryStyler | None = None
        self.restylable = restylable
        self.profile = profile
        self.camera_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if self.camera_id < 0:
            raise VantageError(f"camera {camera!r} is not in the model: use one of its cameras, e.g. agentview")
        # The framebuffer must hold the image; multisampling is fixed when the context is made.
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        saved_samples = model.vis.quality.offsamples
        if fast:
            model.vis.quality.offsamples = 0
        try:
            self._renderer = mujoco.Renderer(model, height=height, width=width)
        finally:
            model.vis.quality.offsamples = saved_samples
        if fast:
            self._renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
        self._option = mujoco.MjvOption()
        if visual_only:
            self._option.geomgroup[0] = 0
            # Sites are markers, not scenery: robosuite hides them by zeroing their alpha at reset,
            # which a model rebuilt from a demo's saved XML does not do.
            self._option.sitegroup[:] = 0
        self.height, self.width = height, width
        applies = culling and FrustumCuller.applies(model, self._renderer.scene)
        self.culler = FrustumCuller(model, self.camera_id, width, height) if applies else None
        _open_renderers.add(self)
        _close_open_renderers_at_exit()

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """The upright camera image (H, W, 3) uint8 of ``data`` (its kinematics must be current; the data
        of the simulator's model, which a profile's copy matches in every size)."""
        self._renderer.update_scene(data, camera=self.camera_id, scene_option=self._option)
        if self.culler is not None:
            scene = self._renderer.scene
            for slot in self.culler.outside(scene, data):
                scene.geoms[slot].type = mujoco.mjtGeom.mjGEOM_NONE
        return self._renderer.render()

    def restyle(self, look: int | None) -> None:
        """Draw the next frames with look ``look`` of a randomized scenery (:mod:`vantage.sim.scenery`;
        None: the model's own), its changed textures uploaded to this renderer's GL context."""
        if not self.restylable:
            raise VantageError("this renderer draws the simulator's own model: make it with restylable=True")
        if self._styler is None:
            if look is None:
                return  # the model's own look, never changed
            self._styler = SceneryStyler(self._renderer.model)
        changed = self._styler.restyle(look)
        self._renderer._gl_context.make_current()  # mujoco.Renderer keeps its context private
        for texture in changed:
            mujoco.mjr_uploadTexture(self._renderer.model, self._renderer._mjr_context, texture)

    def close(self) -> None:
        """Free the GL context now (idempotent)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        _open_renderers.discard(self)
