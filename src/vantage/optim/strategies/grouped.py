"""Several views in one fine-tune, laid out at once: viewpoint randomization (``vr``) and grid-K
(``grid_set``)."""

from __future__ import annotations

from vantage.optim.strategies.base import Strategy
from vantage.optim.strategies.registry import register_strategy
from vantage.viewpoints import Viewpoint


@register_strategy
class VRStrategy(Strategy):
    """Viewpoint randomization: each ask is one fine-tune on ``vr_views`` random views at once (q is ignored)."""

    name = "vr"
    grouped = True
    single_round = True
    tables = ("table2",)
    table_order = 10

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return self._random_views(self.n_suggested, self.config.vr_views)


@register_strategy
class GridSetStrategy(Strategy):
    """Grid-K: one fine-tune on ``vr_views`` space-filling views at once (the candidates, or Θ's cell-centred
    grid, in farthest-point order from the centre); VR-K's fair twin at equal views (q is ignored)."""

    name = "grid_set"
    grouped = True
    single_round = True
    tables = ("table2",)
    table_order = 11

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return self._space_filling(self.config.vr_views)

    def exhausted(self) -> bool:
        return self.n_suggested > 0  # asked again, it would lay out the same views: the same fine-tune
