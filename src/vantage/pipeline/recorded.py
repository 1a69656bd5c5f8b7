"""Search answers from a recorded landscape: single-view fine-tunes measured before, read instead of run.

A landscape file (``vantage-landscape`` version 2, ``benchmarks/lift_landscape.py``) holds, for each
candidate mount θ, the objective's counts per view of π0 fine-tuned on D0 ∪ Dθ. Its ``fingerprint``
is :func:`landscape_fingerprint` of the config that recorded it: every setting the counts depend on.
When it equals the run's, a search job for one recorded θ is the very job the recording ran (same
demonstrations, π0, fine-tune, scenes and protocol versions), so ``vantage run`` takes its counts
instead of spending some twenty CPU-minutes making them again. The fine-tune itself is not on disk:
a strategy whose final choice is such a view gets it made before the final evaluation.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vantage import protocols
from vantage.errors import VantageError
from vantage.pipeline.artifacts import content_key
from vantage.pipeline.config import RunConfig
from vantage.viewpoints import Viewpoint

#: the landscape file version that keeps each view's per-view counts (version 1 kept the sums only)
PER_VIEW_VERSION = 2


#: settings added after the first fingerprints were written, with the value that does what the code did
#: before them: at that value they leave a fingerprint as it was, so older landscapes stay usable
LATER_SETTINGS: dict[tuple[str, ...], Any] = {
    ("demos", "action_noise"): 0.0,
    ("evaluation", "final_default_rollouts"): None,
    ("finetune", "precision"): None,
    ("evaluation", "scenes"): "shared",  # every landscape before per-view scenes was recorded on shared ones
    ("seeds",): None,
    ("reference",): None,
    ("pi0_seed",): None,
}
LATER_FINETUNE_SETTINGS: dict[tuple[str, ...], Any] = {("precision",): None}


def _without_later_defaults(settings: dict[str, Any], later: dict[tuple[str, ...], Any]) -> dict[str, Any]:
    for (*parents, name), default in later.items():
        section = settings
        for part in parents:
            section = section.get(part, {})
        if name in section and section[name] == default:
            del section[name]
    return settings


def landscape_fingerprint(cfg: RunConfig) -> str:
    """What a view's recorded counts depend on, free of paths: the config less how work is spread
    (execution, lockstep environments) and what the study searches, π0's weights when π0 is a given
    checkpoint, the fine-tune settings and every artifact kind's protocol version."""
    from vantage.training import read_checkpoint

    settings = cfg.model_dump(mode="json", exclude={"name": True, "execution": True, "study": True,
                                                    "compare": True, "evaluation": {"envs"}})  # fmt: skip
    if cfg.policy.checkpoint:
        settings["policy"]["checkpoint"] = read_checkpoint(cfg.policy.checkpoint).meta["weights_sha256"]
    finetune = _without_later_defaults(cfg.finetune_settings().model_dump(mode="json"), LATER_FINETUNE_SETTINGS)
    protocol = [part for kind in protocols.PROTOCOLS if kind != "evaluation" for part in protocols.key_parts(kind)]
    protocol += protocols.evaluation_key_parts(cfg.evaluation.scenes)
    return content_key(_without_later_defaults(settings, LATER_SETTINGS), finetune, *protocol)


def _view_key(view: Viewpoint | list[float]) -> tuple[float, float]:
    h, v = view.as_list() if isinstance(view, Viewpoint) else view
    return round(float(h), 2), round(float(v), 2)


@dataclass(frozen=True)
class RecordedAnswers:
    """The counts of a landscape's views, for a run whose fingerprint is the landscape's."""

    path: str
    by_view: dict[tuple[float, float], dict[str, Any]]

    @classmethod
    def load(cls, path: str | Path, cfg: RunConfig) -> RecordedAnswers:
        """Read ``path`` for ``cfg`` (an entry's own config: demonstrations per view change the counts);
        a file that is not a per-view landscape, or one recorded under other settings, is refused."""
        file = Path(path)
        try:
            data = json.loads(file.read_text())
        except (OSError, ValueError) as exc:
            raise VantageError(f"study.recorded {path}: cannot read it ({exc}): give a landscape file") from None
        if data.get("format") != "vantage-landscape" or data.get("version", 1) < PER_VIEW_VERSION:
            raise VantageError(
                f"study.recorded {path}: not a per-view landscape (format {data.get('format')!r}, version "
                f"{data.get('version')!r}): record one with benchmarks/lift_landscape.py"
            )
        recorded, wanted = data.get("fingerprint"), landscape_fingerprint(cfg)
        if recorded != wanted:
            raise VantageError(
                f"study.recorded {path} was recorded under other settings (fingerprint {recorded}, this run "
                f"{wanted}): its counts are not this run's; remove study.recorded to make them here"
            )
        if data.get("task") != cfg.task:  # a fingerprint covers it; said plainly in case of a hand-made file
            raise VantageError(f"study.recorded {path} is a {data.get('task')} landscape, the run is {cfg.task}")
        return cls(str(path), {_view_key(r["view"]): r for r in data["views"]})

    def answer(self, views: tuple[Viewpoint, ...]) -> dict[str, Any] | None:
        """A candidate job's result for a fine-tune on ``views``, or None when it is not recorded
        (several views, or one the landscape lacks). The ``policy`` is None: no fine-tune on disk."""
        if len(views) != 1 or (record := self.by_view.get(_view_key(views[0]))) is None:
            return None
        per_view = [{"view": r["view"], "successes": r["successes"], "trials": r["trials"]} for r in record["per_view"]]
        return {
            "policy": None,
            "successes": record["successes"],
            "trials": record["trials"],
            "per_view": per_view,
        }
