"""Search answers from a recorded landscape: single-view fine-tunes measured before, read instead of run.

A landscape file (:mod:`vantage.landscapes.recorded`, written by ``vantage landscape record``) holds,
for each candidate mount θ, the objective's counts per view of π0 fine-tuned on D0 ∪ Dθ. When its
fingerprint equals the run's, a search job for one recorded θ is the very job the recording ran (same
demonstrations, π0, fine-tune, scenes and protocol versions), so ``vantage run`` takes its counts
instead of spending some twenty CPU-minutes making them again. The fine-tune itself is not on disk:
a strategy whose final choice is such a view gets it made before the final evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vantage.errors import VantageError
from vantage.landscapes.recorded import VERSION, landscape_fingerprint, read_landscape
from vantage.pipeline.config import RunConfig
from vantage.viewpoints import Viewpoint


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
        try:
            data = read_landscape(path, min_version=VERSION)
        except VantageError as exc:
            raise VantageError(f"study.recorded {exc}") from None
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
