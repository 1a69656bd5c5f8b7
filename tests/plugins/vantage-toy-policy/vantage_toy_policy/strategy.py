"""A viewpoint-search strategy from outside Vantage: views along Θ's horizontal axis, in a fixed order."""

from __future__ import annotations

from vantage.optim.strategies import Strategy
from vantage.viewpoints import Viewpoint


class SweepStrategy(Strategy):
    """View k is (−80 + 40k mod 160, 0): a sweep across the table at the default height."""

    name = "toy_sweep"
    tables = ("table1",)

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return [Viewpoint(-80.0 + (40.0 * k) % 160.0, 0.0) for k in range(self.n_suggested, self.n_suggested + q)]
