"""Every `vantage run` config an experiment ships validates, and the π0 it names is in the repository."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from vantage.pipeline.config import load_config

ROOT = Path(__file__).resolve().parents[2]
RUN_CONFIGS = sorted(
    p for p in (ROOT / "experiments").glob("*/*.yaml") if "task" in (yaml.safe_load(p.read_text()) or {})
)


@pytest.mark.parametrize("path", RUN_CONFIGS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_experiment_run_configs_validate_and_name_a_shipped_pi0(path: Path) -> None:
    cfg = load_config(path)
    assert cfg.entries() or cfg.plan_entries()
    if cfg.policy.checkpoint:
        assert (ROOT / cfg.policy.checkpoint / "policy.json").is_file(), cfg.policy.checkpoint


def test_the_can_plans_run_pairs_every_plan_with_vr4_over_three_seeds() -> None:
    cfg = load_config(ROOT / "experiments" / "plans_can_act" / "plans.yaml")
    assert cfg.seeds == [0, 1, 2] and cfg.reference == "vr4"
    names = {e.name for e in cfg.entries()} | {e.name for e in cfg.plan_entries()}
    assert {f"{c}-s{s}" for c in ("vr4", "cover4", "uniform_200x1", "stair_50x4") for s in (0, 1, 2)} == names
    spec = yaml.safe_load((ROOT / "experiments" / "plans_can_act" / "experiment.yaml").read_text())
    first = cfg.only(spec["settings"]["only"].split(","))
    assert first.reference == "vr4" and [e.name for e in first.entries()] == ["vr4-s0", "vr4-s1", "vr4-s2"]
