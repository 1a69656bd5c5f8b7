"""Seeds in `vantage run`: every column repeated per training and strategy seed, paired on the same scenes,
summarized over seeds against a reference column."""

import pytest

from run_records import TINY, done_work, finals, observed
from vantage.errors import VantageError
from vantage.pipeline.config import config_from_dict
from vantage.pipeline.jobs import base_key, finetune_key
from vantage.pipeline.results import seed_summary
from vantage.pipeline.run import run_pipeline
from vantage.pipeline.run_results import Cell, FinalSummary, StrategyResult
from vantage.viewpoints import Viewpoint

TWO = {**TINY, "compare": [{"name": "vr", "strategy": "vr", "vr_views": 2}, {"name": "grid", "strategy": "grid"}]}


def test_seeds_repeat_every_column_with_its_own_fine_tune_and_strategy_seed_and_one_pi0() -> None:
    plain, seeded = config_from_dict(TWO), config_from_dict({**TWO, "seeds": [0, 3]})
    assert [e.name for e in seeded.entries()] == ["vr-s0", "vr-s3", "grid-s0", "grid-s3"]
    assert [(e.column, e.seed) for e in seeded.entries()][:2] == [("vr", 0), ("vr", 3)]
    view = [Viewpoint(45.0, 15.0)]
    at = {e.name: seeded.for_entry(e) for e in seeded.entries()}
    # seed 0 is the run's own: the very keys of a run without seeds; seed 3 fine-tunes the same π0 apart
    assert finetune_key(at["vr-s0"], view) == finetune_key(plain, view) != finetune_key(at["vr-s3"], view)
    assert base_key(at["vr-s3"]) == base_key(plain)
    assert seeded.strategy_config(seeded.entries()[1]).seed == 3 and at["vr-s3"].study.seed == 3
    assert seeded.reference_column() == "vr" and config_from_dict({**TWO, "seeds": [0], "reference": "grid"})
    with pytest.raises(VantageError, match="reference 'random' is not a compare entry: choose one of vr, grid"):
        config_from_dict({**TWO, "seeds": [0, 1], "reference": "random"})
    with pytest.raises(VantageError, match="seeds: give distinct non-negative seeds"):
        config_from_dict({**TWO, "seeds": [1, 1]})


def _column(name: str, seed: int, rate: float) -> StrategyResult:
    final = FinalSummary(views=Cell(successes=round(rate * 100), trials=100, mean=rate))
    return StrategyResult(name=f"{name}-s{seed}", strategy="vr", final=final, column=name, seed=seed)


def test_the_summary_over_seeds_takes_each_seed_as_one_draw_and_pairs_columns_within_a_seed() -> None:
    rates = {"ref": [0.30, 0.40, 0.50], "plan": [0.40, 0.52, 0.58]}  # +0.10, +0.12, +0.08 over the reference
    strategies = [_column(name, s, r) for name, rs in rates.items() for s, r in zip((0, 1, 2), rs, strict=True)]
    summary = seed_summary(strategies, "ref", [0, 1, 2])
    ref, plan = summary.columns
    assert ref.column == "ref" and ref.vs_reference is None and ref.over_seeds.mean == pytest.approx(0.40)
    assert ref.over_seeds.low == pytest.approx(0.40 - 4.302653 * 0.1 / 3**0.5, abs=1e-5)  # t(2) = 4.30
    assert plan.vs_reference_per_seed == pytest.approx([0.10, 0.12, 0.08])
    diff = plan.vs_reference
    assert diff.mean == pytest.approx(0.10) and diff.low > 0 and diff.p_value < 0.05  # a consistent gain holds
    missing = seed_summary(strategies[:-1], "ref", [0, 1, 2])  # plan's seed 2 not evaluated yet
    assert missing.columns[1].per_seed[2] is None and missing.columns[1].vs_reference.clusters == 2


@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
def test_a_run_with_seeds_evaluates_every_column_on_the_same_scenes_and_summarizes_them(tmp_path) -> None:
    results = run_pipeline(config_from_dict({**TWO, "seeds": [0, 1]}), tmp_path / "run", progress=False)
    names = [s.name for s in results.strategies]
    assert names == ["vr-s0", "vr-s1", "grid-s0", "grid-s1"]
    vr0, vr1 = results.strategies[:2]
    assert vr0.best.views != vr1.best.views or vr0.best.policy != vr1.best.policy  # its own draw or fine-tune
    scenes = {s.name: [v.view for v in s.final.per_view] for s in results.strategies}
    assert len({tuple(map(tuple, v)) for v in scenes.values()}) == 1  # the same final cameras for all
    summary = results.seeds
    assert summary.reference == "vr" and [c.column for c in summary.columns] == ["vr", "grid"]
    assert len(summary.columns[1].vs_reference_per_seed) == 2 and summary.columns[1].vs_reference is not None
    report = (tmp_path / "run" / "report" / "report.html").read_text()
    assert "<h3>Across seeds</h3>" in report


@pytest.mark.e2e  # three tiny runs: make test-e2e and CI run it
def test_a_run_with_seeds_stopped_in_its_second_seed_resumes_to_the_results_of_one_never_stopped(tmp_path, monkeypatch):
    from vantage.pipeline import jobs

    one_worker = {**TWO, "seeds": [0, 1], "execution": {"executor": "local", "workers": 1}}  # in-process: the patch
    whole = run_pipeline(config_from_dict(one_worker), tmp_path / "whole", progress=False)
    real, started = jobs.CandidateJob.run, []

    def stops_in_seed_1(self):
        if self.cfg.seed == 1:
            started.append(self.views)
            if len(started) == 2:  # seed 1's second fine-tune: its first is done and kept
                raise KeyboardInterrupt
        return real(self)

    cfg, out = config_from_dict(one_worker), tmp_path / "stopped"
    with monkeypatch.context() as patch:
        patch.setattr(jobs.CandidateJob, "run", stops_in_seed_1)
        with pytest.raises(KeyboardInterrupt):
            run_pipeline(cfg, out, progress=False)
    before = done_work(out)
    assert sum(kind == "finetune" for kind, _ in before) >= 3  # seed 0's fine-tunes and seed 1's first
    resumed = run_pipeline(cfg, out, resume=True, progress=False)
    assert observed(resumed) == observed(whole) and finals(resumed) == finals(whole)
    assert resumed.seeds == whole.seeds
    assert all(count == 1 for count in done_work(out).values())  # nothing done twice across the stop


def test_the_seeds_flag_overrides_the_config_and_a_bad_list_is_one_line(tmp_path, capsys) -> None:
    import yaml

    from vantage.cli.main import main

    config = tmp_path / "two.yaml"
    config.write_text(yaml.safe_dump(TWO))
    assert main(["run", str(config), "--check", "--seeds", "0,2"]) == 0
    assert "vr-s0 (vr, 1 round(s)), vr-s2 (vr, 1 round(s)), grid-s0" in capsys.readouterr().out
    assert main(["run", str(config), "--check", "--seeds", "0,two"]) == 2
    assert capsys.readouterr().err.strip() == (
        "vantage: error: --seeds 0,two: give comma-separated non-negative integers, e.g. 0,1,2"
    )
