"""What a strategy is told: successes out of trials of a fine-tune, in all and per objective view."""

from __future__ import annotations

from dataclasses import dataclass, field

from vantage.viewpoints import Viewpoint


@dataclass(frozen=True)
class ViewResult:
    """Successes out of trials of one fine-tune at one objective view φ."""

    view: Viewpoint
    successes: int
    trials: int

    def as_dict(self) -> dict[str, object]:
        """The result as JSON-able data, as ``vantage study observe --from`` takes it."""
        return {"view": self.view.as_list(), "successes": self.successes, "trials": self.trials}


@dataclass(frozen=True)
class Observation:
    """``successes`` out of ``trials`` rollouts of the policy fine-tuned on ``view``.

    ``per_view`` holds the same rollouts split by objective view φ when they were told that way
    (its sums are successes and trials); the composite model needs it, the scalar one ignores it.
    ``context`` holds the views the fine-tune trained on besides ``view`` (a set strategy's S: it
    fine-tuned on D0 ∪ D_S ∪ D_view); empty for a fine-tune on one view.
    """

    view: Viewpoint
    successes: int
    trials: int
    per_view: tuple[ViewResult, ...] = field(default=())
    context: tuple[Viewpoint, ...] = field(default=())

    @property
    def rate(self) -> float:
        """The observed success rate successes / trials."""
        return self.successes / self.trials
