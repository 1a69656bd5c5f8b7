"""Success rates by rollouts: over a set of views, under a moving camera, under placement noise.

Protocol (fair between policies, reproducible):

* the first observation of every rollout is rendered from the target camera;
* policy and environment are built once per worker process, not once per rollout;
* the initial scene of rollout *i* from camera *c* depends on (seed, *c*, *i*) and nothing else
  (:func:`scene_seed`): the same for every policy — common random numbers, so two policies meet the
  same initial states — but a scene of its own at every camera, so K views × n rollouts are K·n
  independent draws and not n scenes seen K times (``scenes="shared"`` keeps one scene per rollout
  index at every camera, the protocol before version 2, for a study of the views of one scene);
  a camera is named by its view (or its path), never by its place in a list, so a camera's outcomes
  do not depend on which other cameras were evaluated with it; placement noise follows the scene;
* torch is seeded with the scene seed before each rollout, so stochastic policies repeat;
* a rollout stops at success or at the task horizon.

Each worker steps ``envs`` environments in lockstep and runs the policy once per step on the batch
of their observations (:meth:`vantage.policies.base.Policy.act_batch`, one slot per environment); a
rollout that ends hands its slot to the next rollout of the worker's chunk. Rollouts are cut into
chunks of ``ROLLOUTS_PER_SLOT × envs`` in a fixed order and a chunk always runs the same way, so which
rollouts share a batch depends on ``envs`` only: results are identical for any number of workers at
a given ``envs`` (and agree with ``envs = 1`` up to the floating-point rounding of batched inference).

The mean over a view set weighs views equally; its standard error and interval are those of the scene
design (:mod:`vantage.intervals`).

One module per part: :mod:`.scenes` (scene seeds, camera identity, placement noise), :mod:`.sources`
(what acts), :mod:`.lockstep` (environments in lockstep), :mod:`.results` (counts and intervals),
:mod:`.protocol` (what an evaluation measures, one object), :mod:`.success` (:func:`evaluate`,
:func:`success_from_demo_starts`).
"""

from vantage.evaluation.lockstep import ROLLOUTS_PER_SLOT, Rollout, RolloutResult, rollout_chunks, write_video
from vantage.evaluation.protocol import EvaluationProtocol, Videos
from vantage.evaluation.results import CameraResult, Evaluation
from vantage.evaluation.scenes import EVAL_SEED_BASE, Camera, PlacementNoise, camera_identity, scene_seed
from vantage.evaluation.sources import CheckpointPolicy, ExpertPolicy, PolicySource, RewrittenObservations
from vantage.evaluation.success import evaluate, success_from_demo_starts

__all__ = [
    "EVAL_SEED_BASE",
    "ROLLOUTS_PER_SLOT",
    "Camera",
    "CameraResult",
    "CheckpointPolicy",
    "Evaluation",
    "EvaluationProtocol",
    "ExpertPolicy",
    "PlacementNoise",
    "PolicySource",
    "RewrittenObservations",
    "Rollout",
    "RolloutResult",
    "Videos",
    "camera_identity",
    "evaluate",
    "rollout_chunks",
    "scene_seed",
    "success_from_demo_starts",
    "write_video",
]
