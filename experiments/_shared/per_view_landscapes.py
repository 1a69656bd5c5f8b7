"""Per-view success landscapes: the success at objective view φ of π0 fine-tuned at view θ.

A generative model of fine-tuning, for replaying strategies that see per-view counts (the composite
model) as well as the mean (the scalar model). Success at φ after fine-tuning at θ is π0's own success
at φ, raised towards 1 by the fine-tune where θ is close to φ:

    f(θ, φ) = b(φ) + (1 − b(φ)) · g · q(θ) · exp(−½ d(θ, φ)² / r²)
    b(φ)    = b_min + (b_max − b_min) · exp(−½ d(φ, 0)² / w²)          π0: good near its own view (0, 0)
    q(θ)    = 1 − depth · (1 − exp(−½ d(θ, θ*)² / s²))                  how much a fine-tune at θ can teach

with d the distance in degrees. The objective of a fine-tune at θ is J(θ) = mean_j f(θ, φ_j) over the
objective views; an evaluation draws Binomial(rollouts, f(θ, φ_j)) at each of them. The parameter
sets below cover a narrow reach (a fine-tune helps only views within ~15°), a medium and a broad
reach, and a flat case (fine-tunes barely change anything, so no strategy can do much).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from vantage.errors import VantageError
from vantage.viewpoints import Viewpoint

ROOT = Path(__file__).resolve().parents[2]
#: The Lift CPU run's 26 objective views (a 5 × 5 grid over Θ at v = −30 … 30 plus (0, −45)).
LIFT_OBJECTIVE = ROOT / "landscapes" / "lift_bc_cpu.json"


def _dist2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return ((a[..., None, :] - b[None, ...]) ** 2).sum(-1)


@dataclass(frozen=True)
class FineTuneModel:
    """The generative model's parameters (module docstring); degrees and success rates."""

    reach: float  # r: how far from θ a fine-tune still helps
    gain: float  # g: how far towards 1 it lifts the views it helps
    best_at: tuple[float, float]  # θ*: where the data teach the most
    spread: float  # s: how quickly teaching falls off away from θ*
    depth: float = 0.6  # how much worse the data are far from θ*
    base_min: float = 0.05
    base_max: float = 0.9
    base_width: float = 20.0  # w: π0's own reach around the default view


#: The documented synthetic landscapes (module docstring).
MODELS: dict[str, FineTuneModel] = {
    "narrow": FineTuneModel(reach=15.0, gain=0.85, best_at=(50.0, 20.0), spread=35.0),
    "medium": FineTuneModel(reach=30.0, gain=0.7, best_at=(-45.0, -15.0), spread=40.0),
    "broad": FineTuneModel(reach=55.0, gain=0.6, best_at=(30.0, -25.0), spread=50.0),
    "flat": FineTuneModel(reach=30.0, gain=0.08, best_at=(0.0, 0.0), spread=60.0),
}


class PerViewLandscape:
    """True per-view success f(θ, φ_j) at fixed objective views, from a :class:`FineTuneModel`."""

    def __init__(self, name: str, model: FineTuneModel, objective: list[Viewpoint], rollouts: int) -> None:
        self.name, self.model, self.rollouts = name, model, rollouts
        self.objective = objective
        self.mounts: list[Viewpoint] | None = None  # any view of Θ may be asked
        self._phi = np.array([[v.h, v.v] for v in objective])
        m = model
        self._base = m.base_min + (m.base_max - m.base_min) * np.exp(-0.5 * (self._phi**2).sum(-1) / m.base_width**2)
        hs, vs = np.linspace(-90, 90, 73), np.linspace(-45, 45, 37)
        grid = np.array([[h, v] for h in hs for v in vs])
        self.optimum = float(self.objective_at(grid).max())

    def rates(self, theta: np.ndarray) -> np.ndarray:
        """f(θ, φ_j) for θ (n × 2, degrees) → (n × M)."""
        m = self.model
        theta = np.atleast_2d(theta)
        teach = 1.0 - m.depth * (1.0 - np.exp(-0.5 * ((theta - np.array(m.best_at)) ** 2).sum(-1) / m.spread**2))
        lift = m.gain * teach[:, None] * np.exp(-0.5 * _dist2(theta, self._phi) / m.reach**2)
        return self._base + (1.0 - self._base) * lift

    def objective_at(self, theta: np.ndarray) -> np.ndarray:
        """J(θ) = mean_j f(θ, φ_j) for θ (n × 2) → (n,)."""
        return self.rates(theta).mean(-1)

    def true(self, view: Viewpoint) -> float:
        """J at one view."""
        return float(self.objective_at(np.array([[view.h, view.v]]))[0])

    def draw(self, view: Viewpoint, rng: np.random.Generator) -> list[tuple[Viewpoint, int, int]]:
        """One evaluation: Binomial(rollouts, f(θ, φ_j)) successes at every objective view."""
        p = self.rates(np.array([[view.h, view.v]]))[0]
        counts = rng.binomial(self.rollouts, p)
        return [(phi, int(s), self.rollouts) for phi, s in zip(self.objective, counts, strict=True)]

    def describe(self) -> dict:
        """The landscape's parameters and facts, for the results file."""
        return {"name": self.name, **asdict(self.model), "views": len(self.objective), "rollouts": self.rollouts,
                "optimum": round(self.optimum, 4)}  # fmt: skip


def lift_objective_views() -> list[Viewpoint]:
    """The Lift CPU run's objective views, as recorded with its landscape."""
    data = json.loads(LIFT_OBJECTIVE.read_text())
    if data.get("format") != "vantage-landscape":
        raise VantageError(f"{LIFT_OBJECTIVE}: not a landscape file")
    return [Viewpoint(h, v) for h, v in data["objective"]["views"]]


def synthetic_landscapes(rollouts: int = 4) -> dict[str, PerViewLandscape]:
    """Every documented synthetic landscape at the Lift run's objective views, ``rollouts`` per view."""
    views = lift_objective_views()
    return {name: PerViewLandscape(name, model, views, rollouts) for name, model in MODELS.items()}


def describe_true_maps() -> str:
    """One line per landscape: its best J, where, and the spread of J over Θ (for the docs)."""
    lines = []
    for name, land in synthetic_landscapes().items():
        hs, vs = np.linspace(-90, 90, 37), np.linspace(-45, 45, 19)
        grid = np.array([[h, v] for h in hs for v in vs])
        j = land.objective_at(grid)
        best = grid[int(np.argmax(j))]
        lines.append(f"{name}: best J {j.max():.3f} at ({best[0]:g}, {best[1]:g}), median {np.median(j):.3f}, "
                     f"worst {j.min():.3f}")  # fmt: skip
    return "\n".join(lines)


class RecordedPerViewLandscape:
    """A recorded landscape of format 2: per mount θ, the counts at every objective view.

    A replayed fine-tune at a mount is answered by Binomial(rollouts, p_j) at each view, p_j the
    recorded rate of that view; the strategies search only the recorded mounts (a finite candidate set).
    """

    def __init__(self, name: str, records: list[dict], rollouts: int) -> None:
        if not records or any("per_view" not in r for r in records):
            raise VantageError(
                f"{name}: a per-view replay needs a landscape of format 2 (per-view counts in every record): "
                "record it again with `vantage landscape record`"
            )
        self.name, self.rollouts = name, rollouts
        self.objective = [Viewpoint(*item["view"]) for item in records[0]["per_view"]]
        self.mounts = [Viewpoint(*r["view"]) for r in records]
        order = {tuple(v.as_list()): j for j, v in enumerate(self.objective)}
        self._rates = np.zeros((len(records), len(self.objective)))
        for i, r in enumerate(records):
            for item in r["per_view"]:
                self._rates[i, order[tuple(Viewpoint(*item["view"]).as_list())]] = item["successes"] / item["trials"]
        self.optimum = float(self._rates.mean(-1).max())
        self.model = None

    @classmethod
    def load(cls, path: str | Path, rollouts: int) -> RecordedPerViewLandscape:
        data = json.loads(Path(path).read_text())
        if data.get("format") != "vantage-landscape":
            raise VantageError(f"{path}: not a landscape file (format {data.get('format')!r})")
        return cls(Path(path).stem, data["views"], rollouts)

    def _index(self, view: Viewpoint) -> int:
        return self.mounts.index(Viewpoint(view.h, view.v))

    def true(self, view: Viewpoint) -> float:
        """The recorded mean over the objective views at a mount."""
        return float(self._rates[self._index(view)].mean())

    def draw(self, view: Viewpoint, rng: np.random.Generator) -> list[tuple[Viewpoint, int, int]]:
        """One evaluation at a mount: Binomial(rollouts, recorded rate) at every objective view."""
        counts = rng.binomial(self.rollouts, self._rates[self._index(view)])
        return [(phi, int(s), self.rollouts) for phi, s in zip(self.objective, counts, strict=True)]

    def describe(self) -> dict:
        """The landscape's facts, for the results file."""
        return {"name": self.name, "recorded": True, "mounts": len(self.mounts), "views": len(self.objective),
                "rollouts": self.rollouts, "optimum": round(self.optimum, 4)}  # fmt: skip
