"""What each kind of artifact means, as a version number that the code bumps when the meaning changes.

Every artifact (the demonstrations, a rendered Dθ, a trained or fine-tuned policy, an evaluation)
is found again by a key over its inputs. A change to the code that makes the same inputs give a
different artifact (another expert, another image pipeline, a training fix, another evaluation
protocol) must bump its kind's version here. The keys then change, so artifacts made the old way
are no longer found, and a run folder made under older versions is reported on ``--resume``
(``vantage run --recompute-stale`` recomputes what is stale) instead of being mixed into one table.

Version 1 is every artifact made before versions existed; it adds nothing to a key, so their keys
stand.
"""

from __future__ import annotations

from collections.abc import Mapping

#: kind → (version, what it covers)
PROTOCOLS: dict[str, tuple[int, str]] = {
    "demos": (1, "the scripted experts and the recorded demonstrations"),
    "render": (1, "re-rendering demonstrations from a view (images, their profile and format)"),
    "policy": (1, "training π0 and fine-tuning it (losses, schedules, checkpoints)"),
    "evaluation": (2, "the evaluation protocol (scenes per camera and rollout since 2, first frame, horizon)"),
    "checkpoint": (
        2,
        "a given π0 checkpoint's part of every key: its weights' digest since 2, its folder's path before",
    ),
}

#: the evaluation version whose scenes ``evaluation.scenes: shared`` reproduces (one scene per rollout
#: index at every camera): shared-scene evaluations keep that version's keys, so those made before
#: per-view scenes are found again. A later change to evaluation besides its scenes bumps both.
SHARED_SCENES_EVALUATION = 1


def version(kind: str) -> int:
    """The current protocol version of artifacts of ``kind``."""
    return PROTOCOLS[kind][0]


def current() -> dict[str, int]:
    """Every kind's current version, as a run folder records it."""
    return {kind: v for kind, (v, _) in PROTOCOLS.items()}


def key_parts(kind: str) -> list[str]:
    """What a key of a ``kind`` artifact adds for its protocol: nothing at version 1."""
    v = version(kind)
    return [] if v == 1 else [f"{kind} protocol {v}"]


def stale(recorded: Mapping[str, int] | None) -> dict[str, tuple[int, int]]:
    """Kinds whose recorded version differs from the current one: kind → (recorded, current).

    A record without versions (a run folder from before they existed) counts as version 1 throughout.
    """
    recorded = recorded or {}
    return {kind: (int(recorded.get(kind, 1)), v) for kind, v in current().items() if int(recorded.get(kind, 1)) != v}


def evaluation_key_parts(scenes: str) -> list[str]:
    """What an evaluation's key adds for its protocol under scene design ``scenes`` (per_view or shared)."""
    v = version("evaluation") if scenes == "per_view" else SHARED_SCENES_EVALUATION
    return [] if v == 1 else [f"evaluation protocol {v}"]
