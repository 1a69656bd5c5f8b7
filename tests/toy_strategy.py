"""A strategy that no module of the package knows: registering it is all it takes to use it everywhere."""

from __future__ import annotations

import numpy as np

from vantage.optim.space import unit_to_views
from vantage.optim.strategies import Strategy, register_strategy
from vantage.viewpoints import Viewpoint


def diagonal_view(k: int) -> Viewpoint:
    """View k of the toy: ν = ((2k + 1)/16 mod 1)·(1, 1), a walk along Θ's diagonal."""
    return unit_to_views(np.array([[((2 * k + 1) / 16) % 1.0] * 2]))[0]


@register_strategy
class DiagonalStrategy(Strategy):
    """Views along the diagonal of Θ, in a fixed order; a Table 1 column before the method's."""

    name = "diagonal"
    tables = ("table1",)
    table_order = 3

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return [diagonal_view(k) for k in range(self.n_suggested, self.n_suggested + q)]
