"""Viewpoint-search strategies behind one ask/tell interface.

``ask(q)`` returns views to fine-tune on (and marks them pending); ``tell(view, successes,
trials)`` records the success of the policy fine-tuned on that view. A strategy's state is only
its observations, its pending views and how many views it has suggested, so a study store can
rebuild it exactly (:meth:`Strategy.restore`); every random choice is seeded by
``(config.seed, number of views suggested so far)``, so the same history gives the same asks.

Strategies (the paper's method and its baselines, Sec. IV):

* ``vantage``: an initial design (seeded random views as in the paper, or scrambled Sobol), then
  a GP with SE kernel and batch q-UCB with the pending views as ``X_pending``.
* ``random``: seeded uniform random views (the paper's "standard" fine-tuning).
* ``grid``: a cell-centred grid with as many views as the budget, in space-filling order.
* ``default``: the default view only (the base policy π0, nothing to search).
* ``vr``: viewpoint randomization: each ask is one fine-tune on ``vr_views`` random views at once.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import torch
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from scipy.stats import qmc

from vantage.errors import VantageError
from vantage.execution import torch_threads
from vantage.optim.acquisition import AcquisitionConfig, optimize_qucb
from vantage.optim.models import GPConfig, fit_gp, hyperparameters, posterior_mean_std
from vantage.optim.stopping import StoppingConfig
from vantage.viewpoints import DEFAULT_VIEW, Viewpoint

STRATEGIES = ("vantage", "random", "grid", "default", "vr")
VIEW_DECIMALS = 2  # views are rounded to 0.01° so that they print, store and replay exactly


class StrategyConfig(BaseModel):
    """Everything that decides which views a study suggests (validated; unknown keys are an error)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    strategy: Literal["vantage", "random", "grid", "default", "vr"] = "vantage"
    q: int = Field(4, ge=1, le=64, description="views per round")
    n_init: int = Field(4, ge=1, le=256, description="views of the initial design (vantage)")
    init: Literal["random", "sobol"] = "sobol"
    seed: int = Field(0, ge=0)
    budget: int | None = Field(None, ge=1, description="total evaluations (needed by grid)")
    vr_views: int = Field(8, ge=1, le=256, description="views per fine-tune (vr)")
    candidates: list[tuple[float, float]] | None = Field(None, description="finite set of views (h, v) in degrees")
    gp: GPConfig = GPConfig()
    acquisition: AcquisitionConfig = AcquisitionConfig()
    stopping: StoppingConfig = StoppingConfig()
    torch_threads: int | None = Field(
        1, ge=1, description="torch threads while fitting and optimizing (None: leave torch's setting)"
    )

    @field_validator("candidates")
    @classmethod
    def _candidates_in_theta(cls, value: list[tuple[float, float]] | None) -> list[tuple[float, float]] | None:
        if value is None:
            return None
        if not value:
            raise ValueError("candidates is empty: give at least one view or leave it out")
        views = [Viewpoint(h, v) for h, v in value]  # raises on a view outside Θ
        return [(round(x.h, VIEW_DECIMALS), round(x.v, VIEW_DECIMALS)) for x in views]

    @model_validator(mode="after")
    def _grid_needs_budget(self) -> StrategyConfig:
        if self.strategy == "grid" and self.budget is None:
            raise ValueError("strategy grid needs a budget (the number of grid views)")
        return self


#: Named presets. ``paper``: the paper's exact settings (4 random initial views, β = 0.3, q = 4,
#: a learned homoskedastic noise as in the reference code). ``vantage``: this toolkit's defaults,
#: chosen with ``benchmarks/sample_efficiency.py`` (see docs/optimizer.md).
PRESETS: dict[str, dict[str, object]] = {
    "vantage": {},
    "paper": {"init": "random", "n_init": 4, "q": 4, "gp": {"noise": "learned"}, "acquisition": {"beta": 0.3}},
}


def preset_config(name: str, **overrides: object) -> StrategyConfig:
    """A :class:`StrategyConfig` from a named preset, with ``overrides`` (nested dicts merge)."""
    if name not in PRESETS:
        raise VantageError(f"unknown preset {name!r}: choose one of {', '.join(PRESETS)}")
    merged: dict[str, object] = {k: dict(v) if isinstance(v, dict) else v for k, v in PRESETS[name].items()}
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}  # type: ignore[dict-item]
        else:
            merged[key] = value
    return StrategyConfig.model_validate(merged)


@dataclass(frozen=True)
class Observation:
    view: Viewpoint
    successes: int
    trials: int

    @property
    def rate(self) -> float:
        return self.successes / self.trials


def round_view(view: Viewpoint) -> Viewpoint:
    return Viewpoint(round(view.h, VIEW_DECIMALS), round(view.v, VIEW_DECIMALS))


def derived_seed(*parts: int) -> int:
    """A 31-bit seed derived from integers (numpy SeedSequence: independent streams per tuple)."""
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1)[0] & 0x7FFFFFFF)


def unit_to_views(nu: np.ndarray) -> list[Viewpoint]:
    return [round_view(Viewpoint.from_unit(np.clip(row, 0.0, 1.0))) for row in np.asarray(nu, dtype=float)]


def views_to_unit(views: Sequence[Viewpoint]) -> torch.Tensor:
    return torch.tensor([v.to_unit() for v in views], dtype=torch.double).reshape(-1, 2)


def design_points(kind: str, n: int, seed: int) -> np.ndarray:
    """The first n points (n × 2 in [0, 1]²) of a seeded random or scrambled-Sobol sequence; prefixes agree."""
    if kind == "sobol":
        m = max(1, math.ceil(math.log2(max(n, 1))))
        return qmc.Sobol(d=2, scramble=True, seed=seed).random_base2(m)[:n]
    return np.random.default_rng(seed).random((n, 2))


def grid_shape(budget: int) -> tuple[int, int]:
    """n_h × n_v ≥ budget with cells as square in degrees as possible (h spans 180°, v 90°)."""
    best: tuple[float, int, int] | None = None
    for n_v in range(1, budget + 1):
        n_h = math.ceil(budget / n_v)
        waste = n_h * n_v - budget
        aspect = abs(math.log((180.0 / n_h) / (90.0 / n_v)))
        score = waste / budget + aspect
        if best is None or score < best[0]:
            best = (score, n_h, n_v)
    assert best is not None
    return best[1], best[2]


def farthest_point_order(nu: np.ndarray, start: int) -> list[int]:
    """Greedy maximin ordering of points (in degrees-scaled coordinates), starting at index ``start``."""
    pts = np.asarray(nu, dtype=float) * np.array([2.0, 1.0])
    order = [start]
    dist = np.linalg.norm(pts - pts[start], axis=1)
    while len(order) < len(pts):
        nxt = int(np.argmax(dist))
        order.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(pts - pts[nxt], axis=1))
    return order


def space_filling_grid(budget: int) -> list[Viewpoint]:
    """A cell-centred grid of ``budget`` views, ordered so that every prefix is spread over Θ."""
    n_h, n_v = grid_shape(budget)
    hs = (np.arange(n_h) + 0.5) / n_h
    vs = (np.arange(n_v) + 0.5) / n_v
    nu = np.array([(h, v) for v in vs for h in hs])
    centre = int(np.argmin(np.linalg.norm(nu - 0.5, axis=1)))
    order = farthest_point_order(nu, centre)[:budget]
    return unit_to_views(nu[order])


class Strategy(ABC):
    """One viewpoint-search strategy: ``ask`` views, ``tell`` their success."""

    name: str = ""

    def __init__(self, config: StrategyConfig) -> None:
        self.config = config
        self.observations: list[Observation] = []
        self.pending: list[Viewpoint] = []
        self.n_suggested = 0
        self.last_fit: dict[str, object] | None = None  # GP snapshot of the last BO step, for plots
        self._candidates = [Viewpoint(h, v) for h, v in config.candidates] if config.candidates else None

    # ------------------------------------------------------------------ state

    def restore(self, observations: Sequence[Observation], pending: Sequence[Viewpoint], n_suggested: int) -> None:
        """Rebuild the state of a strategy from a study store's records."""
        self.observations = list(observations)
        self.pending = list(pending)
        self.n_suggested = int(n_suggested)

    def tell(self, view: Viewpoint, successes: int, trials: int) -> None:
        """Record ``successes`` out of ``trials`` for the policy fine-tuned on ``view``."""
        if trials < 1 or successes < 0 or successes > trials:
            raise VantageError(f"impossible result {successes}/{trials}: need 0 ≤ successes ≤ trials, trials ≥ 1")
        self._drop_pending(view)
        self.observations.append(Observation(round_view(view), int(successes), int(trials)))

    def fail(self, view: Viewpoint) -> None:
        """Forget a pending view that could not be evaluated."""
        self._drop_pending(view)

    def _drop_pending(self, view: Viewpoint) -> None:
        view = round_view(view)
        if view in self.pending:
            self.pending.remove(view)

    def ask(self, q: int | None = None) -> list[Viewpoint]:
        """The next views to evaluate (they become pending until told or failed)."""
        q = self.config.q if q is None else int(q)
        if q < 1:
            raise VantageError(f"q = {q} asks for no views: give q ≥ 1")
        seed = derived_seed(self.config.seed, self.n_suggested)
        with torch_threads(self.config.torch_threads):
            views = [round_view(v) for v in self._propose(q, seed)]
        self.pending.extend(views)
        self.n_suggested += len(views)
        return views

    @abstractmethod
    def _propose(self, q: int, seed: int) -> list[Viewpoint]: ...

    # ------------------------------------------------------------------ helpers

    def best(self) -> Observation | None:
        """The observation with the highest success rate (ties: more trials, then earlier)."""
        if not self.observations:
            return None
        return max(self.observations, key=lambda o: (o.rate, o.trials, -self.observations.index(o)))

    def _unused_candidates(self, extra: Sequence[Viewpoint] = ()) -> list[Viewpoint]:
        """The candidates not yet observed or pending (all of them once every one has been used).

        A repeated candidate would spend budget on a view already known: in a run, the same
        fine-tune and the same evaluation seeds, so the same result.
        """
        assert self._candidates is not None
        used = set(self.pending) | {o.view for o in self.observations} | set(extra)
        unused = [c for c in self._candidates if c not in used]
        return unused or list(self._candidates)

    def _random_views(self, start: int, q: int) -> list[Viewpoint]:
        if self._candidates is not None:
            pool = self._unused_candidates()
            rng = np.random.default_rng(derived_seed(self.config.seed, 1, start))
            idx = rng.choice(len(pool), size=min(q, len(pool)), replace=False)
            return [pool[i] for i in idx]
        return unit_to_views(design_points("random", start + q, self.config.seed)[start:])

    def _snap(self, views: Sequence[Viewpoint]) -> list[Viewpoint]:
        """Map views to the nearest unused candidates (identity without a candidate set)."""
        if self._candidates is None:
            return list(views)
        cand = views_to_unit(self._candidates).numpy() * np.array([2.0, 1.0])
        used = {v for v in self.pending} | {o.view for o in self.observations}
        out: list[Viewpoint] = []
        for view in views:
            d = np.linalg.norm(cand - np.array(view.to_unit()) * np.array([2.0, 1.0]), axis=1)
            for i in np.argsort(d, kind="stable"):
                c = self._candidates[int(i)]
                if c not in used or len(used) >= len(self._candidates):
                    out.append(c)
                    used.add(c)
                    break
        return out


class VantageStrategy(Strategy):
    """Initial design, then GP + batch q-UCB with pending views (the paper's Algorithm 1)."""

    name = "vantage"

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        cfg = self.config
        views: list[Viewpoint] = []
        start = self.n_suggested
        if start < cfg.n_init:
            take = min(q, cfg.n_init - start)
            views += self._design(start, take)
        remaining = q - len(views)
        if remaining == 0:
            return views
        if len(self.observations) < 2:
            # Nothing to fit a GP to yet: keep extending the space-filling design.
            return views + self._design(start + len(views), remaining)
        return views + self._bo_batch(remaining, seed, extra_pending=views)

    def _design(self, start: int, n: int) -> list[Viewpoint]:
        nu = design_points(self.config.init, start + n, self.config.seed)[start:]
        return self._snap(unit_to_views(nu))

    def fit_model(self, seed: int = 0):
        """The GP on the current observations (None with fewer than two)."""
        if len(self.observations) < 2:
            return None
        X = views_to_unit([o.view for o in self.observations])
        s = torch.tensor([o.successes for o in self.observations], dtype=torch.double)
        n = torch.tensor([o.trials for o in self.observations], dtype=torch.double)
        with torch_threads(self.config.torch_threads):
            return fit_gp(X, s, n, self.config.gp, seed=seed)

    def _bo_batch(self, q: int, seed: int, extra_pending: Sequence[Viewpoint]) -> list[Viewpoint]:
        model = self.fit_model(seed)
        pending = list(self.pending) + list(extra_pending)
        X_pending = views_to_unit(pending) if pending else None
        candidates = None
        if self._candidates is not None:
            candidates = views_to_unit(self._unused_candidates(extra_pending))
        X, value = optimize_qucb(model, q, self.config.acquisition, seed, X_pending=X_pending, candidates=candidates)
        self.last_fit = snapshot(model, len(self.observations), value)
        return unit_to_views(X.numpy())  # with candidates, X already is a subset of them


def snapshot(model, n_obs: int, acq_value: float | None, n_h: int = 19, n_v: int = 10) -> dict[str, object]:
    """A small JSON-able picture of the GP: hyperparameters and the posterior on an n_h × n_v grid of Θ."""
    hs = np.linspace(0.0, 1.0, n_h)
    vs = np.linspace(0.0, 1.0, n_v)
    grid = torch.tensor([(h, v) for v in vs for h in hs], dtype=torch.double)
    mu, sd = posterior_mean_std(model, grid)
    return {
        "n_obs": n_obs,
        "acq_value": acq_value,
        "hyperparameters": hyperparameters(model),
        "grid_h": [float(x) for x in (hs - 0.5) * 180.0],
        "grid_v": [float(x) for x in (vs - 0.5) * 90.0],
        "mean": [round(float(x), 5) for x in mu],
        "std": [round(float(x), 5) for x in sd],
    }


class RandomStrategy(Strategy):
    """Seeded uniform random views: view k of the stream depends only on (seed, k)."""

    name = "random"

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return self._random_views(self.n_suggested, q)


class GridStrategy(Strategy):
    """A cell-centred grid of ``budget`` views in space-filling order (or the candidates in that order)."""

    name = "grid"

    def _grid(self) -> list[Viewpoint]:
        assert self.config.budget is not None
        if self._candidates is not None:
            nu = views_to_unit(self._candidates).numpy()
            centre = int(np.argmin(np.linalg.norm(nu - 0.5, axis=1)))
            return [self._candidates[i] for i in farthest_point_order(nu, centre)][: self.config.budget]
        return space_filling_grid(self.config.budget)

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        grid = self._grid()
        if self.n_suggested >= len(grid):
            raise VantageError(
                f"the grid's {len(grid)} views are all suggested: create a study with a larger --budget for more"
            )
        return grid[self.n_suggested : self.n_suggested + q]


class DefaultStrategy(Strategy):
    """The base policy π0 at its own view: one evaluation of the default view, then nothing."""

    name = "default"

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return [DEFAULT_VIEW] if self.n_suggested == 0 else []


class VRStrategy(Strategy):
    """Viewpoint randomization: each ask is one fine-tune on ``vr_views`` random views at once (q is ignored)."""

    name = "vr"

    def _propose(self, q: int, seed: int) -> list[Viewpoint]:
        return self._random_views(self.n_suggested, self.config.vr_views)


_CLASSES: dict[str, type[Strategy]] = {
    cls.name: cls for cls in (VantageStrategy, RandomStrategy, GridStrategy, DefaultStrategy, VRStrategy)
}


def make_strategy(config: StrategyConfig) -> Strategy:
    """The strategy object named by ``config.strategy``."""
    return _CLASSES[config.strategy](config)
