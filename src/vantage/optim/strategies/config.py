"""A strategy's settings: :class:`StrategyConfig` (validated, locked) and the named presets."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from vantage.errors import VantageError
from vantage.optim.acquisition import AcquisitionConfig
from vantage.optim.coverage import CoverageRule
from vantage.optim.models import GPConfig
from vantage.optim.space import VIEW_DECIMALS
from vantage.optim.stopping import StoppingConfig
from vantage.optim.strategies.registry import strategy_class
from vantage.optim.surrogate import SelectionRule, SurrogateName
from vantage.viewpoints import Viewpoint


class StrategyConfig(BaseModel):
    """Everything that decides which views a study suggests (validated; unknown keys are an error)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    strategy: str = Field("vantage", description="a registered strategy's name (strategy_names())")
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
    selection: SelectionRule = Field(
        "best_observed",
        description="the final choice: best_observed (the paper's), posterior_mean or posterior_lcb (the GP's)",
    )
    model: SurrogateName = Field(
        "scalar", description="scalar: a GP on each fine-tune's mean success; composite: a GP on its per-view counts"
    )
    set_size: int = Field(2, ge=1, le=16, description="K, the views a set strategy chooses (vantage_set)")
    stage_budget: int | None = Field(None, ge=1, description="fine-tunes per stage of a set strategy (vantage_set)")
    stage_start: Literal["design", "previous"] = Field(
        "design",
        description="how a set strategy's stage after the first begins: its own space-filling design of n_init "
        "views, or the n_init best views of the stage before (vantage_set)",
    )
    coverage: CoverageRule = Field(
        "max",
        description="how vantage_cover predicts a set's per-view success from its members': max (each view as "
        "its best member) or noisy_or (members lift a view independently)",
    )

    @field_validator("strategy")
    @classmethod
    def _registered(cls, value: str) -> str:
        try:
            strategy_class(value)
        except VantageError as exc:
            raise ValueError(str(exc)) from None
        return value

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
        cls = strategy_class(self.strategy)
        if cls.needs_budget and self.budget is None:
            raise ValueError(f"strategy {self.strategy} needs a budget (the number of views it lays out)")
        if cls.builds_set and self.stage_budget is None:
            raise ValueError(f"strategy {self.strategy} needs a stage_budget (the fine-tunes each of its stages gets)")
        return self


#: Named presets. ``paper``: the paper's exact settings (4 random initial views, β = 0.3, q = 4,
#: a learned homoskedastic noise as in the reference code). ``vantage``: this toolkit's defaults,
#: chosen with ``experiments/sample_efficiency/sample_efficiency.py`` (see docs/optimizer.md).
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
