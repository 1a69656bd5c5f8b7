"""A robosuite task whose ``agentview`` camera sits at a viewpoint θ, or moves along a path.

:class:`ViewpointEnv` wraps a robosuite 1.5 environment (Panda, BASIC composite controller
with an OSC_POSE arm) and owns three things robosuite gets wrong for Vantage:

* the camera: a pose written to ``model.cam_pos/cam_quat`` is re-applied after every
  ``reset()`` (a hard reset rebuilds the model and loses it), and the first observation of
  an episode is rendered *after* the camera is placed, so it already shows θ;
* seeding: robosuite's placement samplers keep the generator they were built with, so
  reseeding ``env.rng`` alone does nothing; :func:`seed_robosuite_env` reseeds them all;
* speed: images come from :class:`~vantage.sim.render.FastRenderer` (or, for checks,
  from robosuite's own camera observation with ``renderer="robosuite"``), and the control
  substeps between actions from :mod:`vantage.sim.lean_control` (the same arithmetic as
  robosuite's controller, about half its Python overhead).

It also offers the few readings of privileged state the scripted experts act on
(:class:`~vantage.sim.readings.PrivilegedReadings`: the grip site's pose and velocity, the fingers'
opening, a body's pose, a site's position, a pick-and-place goal) and computes only the observations
a policy reads (:class:`~vantage.sim.observables.KeptObservables`), so that these modules are the ones
that know robosuite's robot and task fields.

Whatever acts in it (a scripted expert, a trained policy) is an :class:`Actor`.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from typing import Any, Literal, Protocol

import mujoco
import numpy as np

from vantage.cameras import CAMERA_KEY, pose_vector
from vantage.errors import VantageError
from vantage.sim.lean_control import install_lean_control
from vantage.sim.meshes import DEFAULT_RENDER_PROFILE, ROBOSUITE_PROFILE, check_profile
from vantage.sim.observables import KeptObservables
from vantage.sim.readings import PrivilegedReadings
from vantage.sim.render import FastRenderer, load_triton_before_gl, robosuite_flips_images, same_scenery
from vantage.sim.scenery import FIXED_SCENERY, Scenery
from vantage.sim.tasks import TaskSpec, get_task
from vantage.viewpoints import DEFAULT_VIEW, CameraPath, CameraPose, Viewpoint

IMAGE_KEY_SUFFIX = "_image"
RendererName = Literal["fast", "robosuite"]
ControlPath = Literal["lean", "robosuite"]


class Actor(Protocol):
    """What acts in an environment, one episode at a time: recorded demonstrators and evaluated policies.

    ``reset`` starts an episode (after the environment's own reset); ``act`` maps its observation
    to the next action. A scripted expert is bound to its environment when it is made, so it reads
    privileged state there; a policy sees only the observation.
    """

    def reset(self) -> None: ...

    def act(self, obs: dict[str, Any]) -> np.ndarray: ...


def make_robosuite_env(task: TaskSpec, *, seed: int, image_size: int | None, hard_reset: bool = False) -> Any:
    """Build the robosuite environment of ``task``; with ``image_size`` robosuite renders camera obs."""
    import robosuite
    from robosuite.controllers import load_composite_controller_config

    controller = load_composite_controller_config(controller="BASIC", robot=task.robot)
    camera_kwargs: dict[str, Any] = {"use_camera_obs": False, "has_offscreen_renderer": False}
    if image_size is not None:
        camera_kwargs = {
            "use_camera_obs": True,
            "has_offscreen_renderer": True,
            "camera_names": task.camera,
            "camera_heights": image_size,
            "camera_widths": image_size,
        }
    return robosuite.make(
        task.env_name,
        robots=task.robot,
        controller_configs=controller,
        has_renderer=False,
        reward_shaping=False,
        control_freq=task.control_freq,
        horizon=task.horizon,
        ignore_done=True,
        hard_reset=hard_reset,
        seed=seed,
        **camera_kwargs,
        **task.env_kwargs,
    )


def _samplers(initializer: Any) -> Iterator[Any]:
    """The placement sampler and, for a composite one, every sampler inside it."""
    if initializer is None:
        return
    yield initializer
    for child in getattr(initializer, "samplers", {}).values():
        yield from _samplers(child)


def seed_robosuite_env(env: Any, seed: int) -> None:
    """Seed every generator robosuite 1.5 draws an initial scene from.

    ``env.rng`` feeds robot initialization noise and object choice; the placement
    initializer and its samplers hold their own reference, taken when the model was built.
    """
    env.rng = np.random.default_rng(seed)
    for sampler in _samplers(getattr(env, "placement_initializer", None)):
        sampler.rng = env.rng


class ViewpointEnv(KeptObservables, PrivilegedReadings):
    """A task whose camera observation comes from viewpoint θ, or from a moving camera.

    Args:
        task: a registered task name or :class:`TaskSpec`.
        camera: a :class:`Viewpoint` (static) or a :class:`CameraPath` (moves every step).
        seed: seeds the model (e.g. Lift's cube size) and, unless ``reset`` gets one, the scenes.
        image_size: square image size of ``obs["agentview_image"]``.
        renderer: ``"fast"`` (:class:`FastRenderer`) or ``"robosuite"`` (its own camera obs).
        hard_reset: rebuild the model on every reset (robosuite's default; slow, rarely needed).
        images: put the camera image into observations; False for state-only work such as
            recording demonstrations (``render()`` still works).
        profile: the fast renderer's render profile (:mod:`vantage.sim.meshes`; ``full``: robosuite's meshes).
        control: ``"lean"`` runs the control substeps between actions through
            :mod:`vantage.sim.lean_control` (bit-identical physics, fewer lookups) where robosuite's
            controller allows it; ``"robosuite"`` keeps robosuite's own code (the baseline of speed checks).
        culling: the fast renderer skips mesh geoms wholly outside the view (the same images;
            :class:`~vantage.sim.render.FrustumCuller`); False draws every one (the old renderer, for checks).
        scenery: how scenes look (:mod:`vantage.sim.scenery`): ``randomized`` redraws the arena's textures
            and lights at every reset, the look drawn from the episode's scene seed (the fast renderer's).
    """

    def __init__(
        self,
        task: str | TaskSpec,
        *,
        camera: Viewpoint | CameraPath = DEFAULT_VIEW,
        seed: int = 0,
        image_size: int = 84,
        renderer: RendererName = "fast",
        hard_reset: bool = False,
        images: bool = True,
        profile: str | None = None,
        control: ControlPath = "lean",
        culling: bool = True,
        scenery: Scenery = FIXED_SCENERY,
    ) -> None:
        self.task = get_task(task) if isinstance(task, str) else task
        if profile is None:
            profile = ROBOSUITE_PROFILE if renderer == "robosuite" else DEFAULT_RENDER_PROFILE
        check_profile(profile)
        if profile != ROBOSUITE_PROFILE and renderer == "robosuite":
            raise VantageError(f"render profile {profile!r} is the fast renderer's: use renderer='fast'")
        self.profile = profile
        if renderer not in ("fast", "robosuite"):
            raise VantageError(f"unknown renderer {renderer!r}: use fast or robosuite")
        if renderer == "robosuite" and not images:
            raise VantageError("renderer='robosuite' draws camera images: use renderer='fast' with images=False")
        if control not in ("lean", "robosuite"):
            raise VantageError(f"unknown control path {control!r}: use lean or robosuite")
        if image_size < 1:
            raise VantageError(f"image size {image_size} is not positive: give e.g. 84")
        if scenery.randomized and renderer == "robosuite":
            raise VantageError("a randomized scenery is drawn by the fast renderer: use renderer='fast'")
        self.scenery = scenery
        self.renderer_name = renderer
        self.culling = culling
        self.images = images
        self.image_size = image_size
        self.image_key = self.task.camera + IMAGE_KEY_SUFFIX
        if renderer == "robosuite":
            load_triton_before_gl()  # robosuite makes its GL context while building the env
        self.env = make_robosuite_env(
            self.task, seed=seed, image_size=image_size if renderer == "robosuite" else None, hard_reset=hard_reset
        )
        self.control = "lean" if control == "lean" and install_lean_control(self.env) else "robosuite"
        self._seed = seed
        self._episode = 0
        self._kept_observations: set[str] | None = None  # None: all of robosuite's (keep_observations)
        self.timing: dict[str, float] = {}  # seconds spent rendering observations, for cost splits
        self._renderer: FastRenderer | None = None
        self._renderer_model: Any = None
        self._renderer_owner: ViewpointEnv | None = None  # share_renderer
        self._shared_models: tuple[Any, Any] | None = None  # (this model, the owner's) last found alike
        self._camera: Viewpoint | CameraPath = camera
        self._believed: Viewpoint | None = None
        self._pose: CameraPose = self._first_pose()
        self.steps = 0
        self._apply_pose(self._pose)

    # ----------------------------------------------------------------- camera

    @property
    def sim(self) -> Any:
        return self.env.sim

    @property
    def camera(self) -> Viewpoint | CameraPath:
        return self._camera

    @property
    def camera_pose(self) -> CameraPose:
        """The pose the simulator's camera has now (read back from the model)."""
        cid = self._camera_id()
        model = self.sim.model._model
        return CameraPose(tuple(float(x) for x in model.cam_pos[cid]), tuple(float(x) for x in model.cam_quat[cid]))

    def set_camera(self, camera: Viewpoint | CameraPath, believed: Viewpoint | None = None) -> None:
        """Place the camera at a viewpoint or the start of a path; it stays there across resets.

        ``believed``: the view the rig believes its camera is at (a calibration error's nominal view),
        which the ``camera_pose`` observation reports instead of the true pose."""
        self._camera = camera
        self._believed = believed
        self._pose = self._first_pose()
        self._apply_pose(self._pose)

    def _first_pose(self) -> CameraPose:
        if isinstance(self._camera, CameraPath):
            return self._camera.first_pose(self.task.rig)
        return self.task.rig.pose_for(self._camera)

    def _camera_id(self) -> int:
        cid = self.sim.model.camera_name2id(self.task.camera)
        if int(self.sim.model._model.cam_bodyid[cid]) != 0:
            raise VantageError(f"camera {self.task.camera!r} is attached to a moving body: use a world-fixed camera")
        return cid

    def _apply_pose(self, pose: CameraPose) -> None:
        cid = self._camera_id()
        model, data = self.sim.model._model, self.sim.data._data
        model.cam_pos[cid] = pose.pos
        model.cam_quat[cid] = pose.quat_wxyz
        mujoco.mj_camlight(model, data)  # cam_xpos/xmat from cam_pos/quat; needs current kinematics

    # ----------------------------------------------------------------- images

    def render(self) -> np.ndarray:
        """The upright camera image (H, W, 3) uint8 of the current state."""
        if self.renderer_name == "robosuite":
            self._robosuite_context_current()
            raw = self.sim.render(camera_name=self.task.camera, width=self.image_size, height=self.image_size)
            return np.ascontiguousarray(raw[::-1])  # the GL buffer is bottom-up
        model = self.sim.model._model
        data = self.sim.data._data
        # After mj_step the kinematics describe the state before the last substep; bring them up to
        # the current qpos so the image is the one a re-render of this state gives.
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)
        return self._fast_renderer().render(data)

    def share_renderer(self, owner: ViewpointEnv) -> None:
        """Draw this environment's images with ``owner``'s renderer while their models hold the same scenery.

        Environments stepped side by side in one process are built from one task and seed: one GL
        context and one upload of the meshes serve them all, instead of one each (on a CPU's llvmpipe
        a renderer costs about a second to build, and its copy of the meshes memory and cache). The
        image is the same: the renderer draws this environment's own state and camera pose from a
        model whose meshes, geoms, materials, lights and cameras equal this one's (checked; where they
        do not, e.g. another seed's cube size, this environment builds its own).
        """
        if owner is self or owner.renderer_name != "fast" or self.renderer_name != "fast":
            return
        if self.scenery.randomized or owner.scenery.randomized:
            return  # every episode has a look of its own: each environment draws its own
        self._renderer_owner = owner

    @property
    def _drawing(self) -> tuple[int, str, bool]:
        """What a fast renderer of this environment is built with besides the model: size, profile, culling."""
        return self.image_size, self.profile, self.culling

    def _fast_renderer(self) -> FastRenderer:
        """The renderer for the current model: the owner's if this env shares one and the scenery matches."""
        model = self.sim.model._model
        owner = self._renderer_owner
        if owner is not None and owner._drawing == self._drawing:
            owner_model = owner.sim.model._model
            if self._shared_models != (model, owner_model):
                self._shared_models = (model, owner_model) if same_scenery(model, owner_model) else None
            if self._shared_models is not None:
                return owner._fast_renderer()
        if self._renderer is None or self._renderer_model is not model:
            if self._renderer is not None:
                self._renderer.close()
            size = self.image_size
            self._renderer = FastRenderer(
                model, self.task.camera, size, size, profile=self.profile, culling=self.culling,
                restylable=self.scenery.randomized,
            )  # fmt: skip
            self._renderer_model = model
        return self._renderer

    def _robosuite_context_current(self) -> None:
        """robosuite renders into whichever GL context is current; make it its own."""
        if self.renderer_name == "robosuite":
            self.sim._render_context_offscreen.gl_ctx.make_current()

    def believed_pose(self) -> CameraPose:
        """The camera pose the rig reports: the believed view's, else the true current one (a moving
        camera's at every step)."""
        return self._pose if self._believed is None else self.task.rig.pose_for(self._believed)

    def _observe(self, obs: dict[str, Any], *, refresh: bool = False) -> dict[str, Any]:
        """Add the camera's pose (:data:`~vantage.cameras.CAMERA_KEY`, as the rig believes it) and image;
        robosuite's own image (re-rendered at the current pose if ``refresh``)."""
        pose = self.believed_pose()
        obs = {**obs, CAMERA_KEY: pose_vector(pose.pos, pose.quat_wxyz)}
        if not self.images:
            return {k: v for k, v in obs.items() if k != self.image_key}
        if self.renderer_name == "robosuite":
            if refresh:
                self._robosuite_context_current()
                obs = self.env._get_observations(force_update=True)
            obs = dict(obs)
            if robosuite_flips_images():
                obs[self.image_key] = np.ascontiguousarray(obs[self.image_key][::-1])
            return obs
        obs = dict(obs)
        start = time.perf_counter()
        obs[self.image_key] = self.render()
        self.timing["render"] = self.timing.get("render", 0.0) + time.perf_counter() - start
        return obs

    # ----------------------------------------------------------------- episode

    def reset(self, seed: int | None = None) -> dict[str, Any]:
        """Start an episode; its scene is drawn from ``seed`` (default: env seed + episode index), and so is
        its look under a randomized scenery.

        The camera is placed before the first observation is rendered, so it shows θ.
        """
        scene_seed = self._seed + self._episode if seed is None else seed
        self._episode += 1
        seed_robosuite_env(self.env, scene_seed)
        self._robosuite_context_current()
        obs = self.env.reset()
        self._apply_kept_observations()
        self.sim.forward()
        self._pose = self._first_pose()
        self._apply_pose(self._pose)
        self.steps = 0
        if self.scenery.randomized:
            self._fast_renderer().restyle(self.scenery.look(scene_seed))
        return self._observe(obs, refresh=True)

    def step(self, action: np.ndarray) -> tuple[dict[str, Any], float, bool, dict[str, Any]]:
        """One control step; a moving camera advances by its (dv, dh) before the step is taken."""
        action = np.asarray(action, dtype=float)
        if action.shape != (self.action_dim,):
            raise VantageError(f"action has shape {action.shape}: {self.task.name} takes {self.action_dim} numbers")
        if isinstance(self._camera, CameraPath):
            self._pose = self._camera.next_pose(self.task.rig, self._pose)
            self._apply_pose(self._pose)
        self._robosuite_context_current()
        obs, reward, done, info = self.env.step(action)
        self.steps += 1
        done = bool(done) or self.steps >= self.task.horizon
        return self._observe(obs), float(reward), done, info

    def is_success(self) -> bool:
        return bool(self.env._check_success())

    @property
    def action_dim(self) -> int:
        return int(self.env.action_dim)

    # ----------------------------------------------------------------- states

    def get_state(self) -> np.ndarray:
        """The flattened simulator state (robomimic's ``states``)."""
        return np.asarray(self.sim.get_state().flatten())

    def set_state(self, state: np.ndarray) -> None:
        """Restore a flattened state and refresh kinematics and the camera."""
        self.sim.set_state_from_flattened(np.asarray(state))
        self.sim.forward()
        self._apply_pose(self._pose)

    def _controllers_from_state(self) -> None:
        """Give the controllers the current posture as the one they start from, as a reset does.

        robosuite builds each controller at a reset from that scene's start: the operational-space
        controller pulls its nullspace towards the start posture (which carries the scene's joint
        noise) and sets its goal there. Over another scene's reset, a restored state would be driven
        with that scene's references and drift off its recording within ten steps (up to 2 cm of the
        hand on NutAssemblySquare, enough to miss the nut).
        """
        for robot in self.env.robots:
            controllers = robot.composite_controller
            controllers.update_state()
            for arm in robot.arms:  # a gripper's controller is built before its reset posture is set, as here
                part = controllers.part_controllers[arm]
                part.update(force=True)
                part.update_initial_joints(part.joint_pos)
            controllers.reset()

    def reset_to(self, state: np.ndarray, seed: int | None = None) -> dict[str, Any]:
        """Start an episode from a recorded simulator state (a demonstration's ``states[0]``).

        Give the ``seed`` of the scene the state was recorded in (a Vantage demo's ``vantage_seed``)
        and the reset draws that scene and builds the controllers as the recording did: the recorded
        actions, stepped from here, give the recorded states exactly. Without it, the state replaces
        another scene's and the robot's controllers are given its posture as their reference
        (:meth:`_controllers_from_state`); the first steps then differ from the recording by about
        1e-6, which contact can grow. The returned observation is of ``state``, from the current camera.
        """
        self.reset(seed)
        self.set_state(state)
        if seed is None:
            self._controllers_from_state()
        self._robosuite_context_current()
        return self._observe(self.env._get_observations(force_update=True))

    def close(self) -> None:
        """Free the renderer and the simulation now (idempotent).

        robosuite's own ``close`` ends in a full ``gc.collect()`` (``MjSim.free``): with torch loaded that
        is about 0.3 s per environment, 2.5 s for a worker closing 8. The simulation's render context,
        data and model are released as robosuite releases them; Python's collector frees whatever cycle
        is left in its own time.
        """
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.env._destroy_viewer()
        sim, self.env.sim = self.env.sim, None
        if sim is not None:
            for name in ("_render_context_offscreen", "data", "model"):
                if hasattr(sim, name):
                    delattr(sim, name)

    def __enter__(self) -> ViewpointEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
