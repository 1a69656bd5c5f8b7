"""Intervals for success over a set of views that fit how the rollouts were drawn.

An over-views number is the mean over K cameras of each camera's success rate,
μ̂ = (1/K) Σ_j (1/n_j) Σ_i y_ij, with y_ij ∈ {0, 1} the outcome of rollout i at camera j. How far μ̂
can be from the policy's true mean depends on which initial scenes the rollouts started from
(:func:`vantage.evaluation.scene_seed`):

* **per-view scenes** (the default): every (camera, rollout) starts from a scene of its own, so the
  K·n outcomes are independent draws. Var μ̂ = Σ_j p_j(1 − p_j)/n_j / K², which with equal rollouts per
  camera is at most p̄(1 − p̄)/(K·n), the pooled binomial variance: the standard error reported is
  that bound (the plug-in of the per-camera sum, with n_j = 4, is biased low: a camera at 0/4 or 4/4
  adds nothing), and the 95% interval is Wilson's on the pooled count (Wilson, 1927; Brown, Cai &
  DasGupta, 2001), which does not collapse at 0% or 100%.
* **shared scenes** (``scenes: shared``): rollout i starts from the same scene at every camera, so the
  K outcomes of one scene are correlated and μ̂ = (1/n) Σ_i m_i is a mean of n scene means
  m_i = (1/K) Σ_j y_ij. The draws are the scenes: Var μ̂ = Var(m)/n, estimated by the sample variance
  of the m_i (the cluster-robust estimate, clusters = scenes; Cameron & Miller, 2015), floored at the
  binomial variance, with Student's t on n − 1 degrees of freedom, and never narrower than the Wilson
  interval of the pooled count (so 0 of K·n is not reported as [0, 0]): with 2–8 scenes a normal quantile or
  a percentile bootstrap over scenes (which has only C(2n−1, n) distinct resamples and shrinks the
  variance by (n − 1)/n) would under-cover.

A paired difference of two policies evaluated on the same cameras, rollouts and scenes (common random
numbers) uses the same clusters: d_g = mean of y^A − y^B over cluster g (a scene under shared scenes,
one (camera, rollout) under per-view scenes), and the interval d̄ ± t_{G−1} · sd(d)/√G.

The GP of a search is fed the matching variance (:func:`vantage.optim.models.fit_gp`'s ``draws``):
under per-view scenes an objective value over K·n rollouts is K·n binomial draws; under shared scenes
it is n draws at most, since Var(m_i) ≤ p(1 − p) for any m_i ∈ [0, 1] with mean p.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

SceneDesign = Literal["per_view", "shared"]
SCENE_DESIGNS: tuple[str, ...] = ("per_view", "shared")

#: The two-sided 95% normal quantile.
Z95 = 1.959963984540054


@dataclass(frozen=True)
class Interval:
    """An estimate with its standard error and 95% interval; ``clusters``: the independent draws behind it."""

    mean: float
    stderr: float
    low: float
    high: float
    clusters: int
    method: str
    #: for a difference: the two-sided p-value of "no difference" (Student's t on clusters − 1 d.f.)
    p_value: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return {"mean": self.mean, "stderr": self.stderr, "low": self.low, "high": self.high,
                "clusters": self.clusters, "method": self.method, "p_value": self.p_value}  # fmt: skip


def check_design(scenes: str) -> SceneDesign:
    """``scenes`` as a design name, or a one-line error naming both."""
    if scenes not in SCENE_DESIGNS:
        raise ValueError(f"unknown scene design {scenes!r}: use per_view or shared")
    return scenes  # type: ignore[return-value]


def wilson_interval(rate: float, trials: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial rate observed over ``trials``.

    (p̂ + z²/2n ± z·√(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n).
    """
    if trials < 1:
        raise ValueError(f"trials must be at least 1, got {trials}")
    z2n = z * z / trials
    centre = (rate + z2n / 2) / (1 + z2n)
    half = z * math.sqrt(rate * (1 - rate) / trials + z2n / (4 * trials)) / (1 + z2n)
    low = 0.0 if rate <= 0 else max(0.0, centre - half)  # exact at the edges (no rounding residue)
    high = 1.0 if rate >= 1 else min(1.0, centre + half)
    return low, high


def t_quantile(df: int) -> float:
    """The two-sided 95% quantile of Student's t with ``df`` degrees of freedom (normal for df ≥ 1000)."""
    if df < 1:
        raise ValueError(f"degrees of freedom must be at least 1, got {df}")
    if df >= 1000:
        return Z95
    from scipy.stats import t

    return float(t.ppf(0.975, df))


Outcomes = Mapping[Any, Mapping[int, float]]  # camera → rollout index → outcome (1/0, or a difference)


def _per_camera_means(outcomes: Outcomes) -> list[float]:
    return [sum(rows.values()) / len(rows) for rows in outcomes.values()]


def binomial_stderr(outcomes: Outcomes) -> float:
    """√(p̄(1−p̄)/N) over the N pooled rollouts: with equal rollouts per camera, a bound on the standard
    error of the mean over cameras of independent rollouts, √(Σ_j p_j(1−p_j)/n_j) / K."""
    mean = sum(_per_camera_means(outcomes)) / len(outcomes)
    trials = sum(len(rows) for rows in outcomes.values())
    return math.sqrt(max(0.0, mean * (1 - mean)) / trials)


def _clusters(outcomes: Outcomes, scenes: SceneDesign) -> list[float]:
    """The cluster means: one per scene (shared) or one per (camera, rollout) (per-view).

    Under shared scenes a scene's mean is over the cameras that ran it; each camera's outcomes are
    weighed so that the clusters' mean is the mean over cameras when every camera ran every scene.
    """
    if scenes == "per_view":
        return [float(y) for rows in outcomes.values() for y in rows.values()]
    by_scene: dict[int, list[float]] = {}
    for rows in outcomes.values():
        for rollout, y in rows.items():
            by_scene.setdefault(rollout, []).append(float(y))
    return [sum(ys) / len(ys) for _, ys in sorted(by_scene.items())]


def _t_interval(values: Sequence[float], floor: float = 0.0) -> tuple[float, float, float]:
    """(mean, stderr, half-width) of the mean of ``values`` with Student's t; stderr floored at ``floor``."""
    g = len(values)
    mean = sum(values) / g
    if g < 2:
        return mean, max(floor, float("inf")), float("inf")
    var = sum((v - mean) ** 2 for v in values) / (g - 1)
    stderr = max(math.sqrt(var / g), floor)
    return mean, stderr, t_quantile(g - 1) * stderr


def over_views(outcomes: Outcomes, scenes: SceneDesign) -> Interval:
    """Success over cameras with the interval of its scene design (see the module docstring).

    ``outcomes``: camera → {rollout index: 1 or 0}; every camera with at least one rollout.
    """
    check_design(scenes)
    if not outcomes or any(not rows for rows in outcomes.values()):
        raise ValueError("every camera needs at least one rollout")
    mean = sum(_per_camera_means(outcomes)) / len(outcomes)
    binomial = binomial_stderr(outcomes)
    trials = sum(len(rows) for rows in outcomes.values())
    if scenes == "per_view":
        low, high = wilson_interval(mean, trials)
        return Interval(mean, binomial, low, high, trials, "wilson")
    clusters = _clusters(outcomes, scenes)
    _, stderr, half = _t_interval(clusters, floor=binomial)
    wilson_low, wilson_high = wilson_interval(mean, trials)  # never narrower than independent rollouts' interval
    low, high = min(wilson_low, max(0.0, mean - half)), max(wilson_high, min(1.0, mean + half))
    return Interval(mean, stderr, low, high, len(clusters), "scene-clustered t")


def paired_difference(a: Outcomes, b: Outcomes, scenes: SceneDesign) -> Interval:
    """μ̂_A − μ̂_B of two policies on the same cameras, rollouts and scenes, with its clustered t interval.

    Only (camera, rollout) pairs present in both enter; a camera without a common rollout is an error.
    """
    check_design(scenes)
    diff: dict[Any, dict[int, float]] = {}
    for camera, rows in a.items():
        other = b.get(camera, {})
        common = sorted(set(rows) & set(other))
        if not common:
            raise ValueError(f"camera {camera!r} has no rollout in both evaluations: pair them on the same scenes")
        diff[camera] = {i: float(rows[i]) - float(other[i]) for i in common}
    if set(b) - set(a):
        raise ValueError(f"camera {sorted(set(b) - set(a))[0]!r} is in one evaluation only")
    mean = sum(_per_camera_means(diff)) / len(diff)
    clusters = _clusters(diff, scenes)
    _, stderr, half = _t_interval(clusters)
    method = "paired t over scenes" if scenes == "shared" else "paired t over rollouts"
    return Interval(mean, stderr, max(-1.0, mean - half), min(1.0, mean + half), len(clusters), method,
                    _two_sided_p(mean, stderr, len(clusters) - 1))  # fmt: skip


def _two_sided_p(mean: float, stderr: float, df: int) -> float:
    """P(|T| ≥ |mean / stderr|) for Student's t with ``df`` degrees of freedom (1 without evidence)."""
    if df < 1 or not math.isfinite(stderr):
        return 1.0
    if stderr == 0:
        return 1.0 if mean == 0 else 0.0
    from scipy.stats import t

    return float(2 * t.sf(abs(mean / stderr), df))


def over_repeats(values: Sequence[float]) -> Interval:
    """The mean of independent repeats (training seeds) with Student's t interval on n − 1 degrees of
    freedom, and the two-sided p-value of "the mean is 0" (for a mean of paired differences). Each value
    is one repeat's whole measurement, so the interval holds across repeats however each was drawn."""
    if not values:
        raise ValueError("no repeats to average")
    mean, stderr, half = _t_interval([float(v) for v in values])
    return Interval(mean, stderr, mean - half, mean + half, len(values), "t over seeds",
                    _two_sided_p(mean, stderr, len(values) - 1))  # fmt: skip


def rollout_outcomes(rollouts: Iterable[Mapping[str, Any]]) -> dict[Any, dict[int, float]]:
    """An evaluation's per-rollout records (each with its ``camera``, ``rollout`` and ``success``) as camera →
    {rollout: outcome}."""
    out: dict[Any, dict[int, float]] = {}
    for record in rollouts:
        out.setdefault(record["camera"], {})[int(record["rollout"])] = float(bool(record["success"]))
    return out


def outcomes_of(records: Iterable[Mapping[str, Any]]) -> dict[Any, dict[int, float]]:
    """Per-camera evaluation records (each with its ``rollouts`` list) as camera → {rollout: outcome}.

    The camera is named by the record's ``camera`` label; a record without per-rollout outcomes is an error.
    """
    out: dict[Any, dict[int, float]] = {}
    for record in records:
        rollouts = record.get("rollouts")
        if not rollouts:
            raise ValueError(f"camera {record.get('camera')!r}: no per-rollout outcomes to form an interval from")
        out[record.get("camera")] = {int(r["rollout"]): float(bool(r["success"])) for r in rollouts}
    return out


def independent_draws(trials: int, cameras: int, scenes: SceneDesign) -> float:
    """How many independent draws an objective over ``cameras`` × (``trials`` / cameras) rollouts holds:
    all of them under per-view scenes, the scenes (rollouts per camera) under shared ones."""
    check_design(scenes)
    return float(trials) if scenes == "per_view" else float(trials) / max(1, cameras)
