"""Run configs: locked keys, impossible budgets, one-line errors that name the key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from vantage.cli.main import main
from vantage.errors import VantageError
from vantage.pipeline.config import config_from_dict, load_config

ROOT = Path(__file__).resolve().parents[2]
SHIPPED_PI0 = ROOT / "checkpoints" / "lift_bc_cpu_faces50"


def _error(data: dict) -> str:
    with pytest.raises(VantageError) as info:
        config_from_dict(data)
    message = str(info.value)
    assert "\n" not in message
    return message


@pytest.mark.parametrize("path", sorted((ROOT / "configs").rglob("*.yaml")), ids=lambda p: p.name)
def test_shipped_configs_validate(path: Path) -> None:
    cfg = load_config(path)
    assert cfg.study.budget >= 1
    assert cfg.entries()


def test_the_lift_set_config_reuses_the_lift_tables_fine_tunes_and_gives_each_set_its_rounds() -> None:
    """configs/lift_cpu_sets.yaml shares π0, data, objective and candidates with the Lift table run, so in
    the same run folder every single-view fine-tune (and its evaluation) is found by key."""
    from vantage.pipeline.jobs import evaluation_key, finetune_key
    from vantage.viewpoints import Viewpoint

    table, sets = (load_config(ROOT / "configs" / f"lift_cpu_{n}.yaml") for n in ("table1", "sets"))
    view = Viewpoint(-51.43, -30)
    assert finetune_key(table, [view]) == finetune_key(sets, [view])
    assert evaluation_key(table, "p", view, 4, 0) == evaluation_key(sets, "p", view, 4, 0)
    assert table.study.optimizer["candidates"] == sets.study.optimizer["candidates"]
    entries = {e.name: e for e in sets.entries()}
    per_stage = 1 + sets.study.rounds
    assert sets.rounds_of(entries["cover4"]) == per_stage + 1  # one search, then the set's fine-tune
    assert sets.rounds_of(entries["vset2"]) == 2 * per_stage  # a search per view of the set
    assert sets.strategy_config(entries["cover4"]).set_size == 4
    assert sets.rounds_of(entries["vset1"]) == per_stage  # vantage_cover's search, and its best single view
    for name in ("vr2_100", "grid2_100", "vr4_50", "grid4_50"):  # K views, as many demos in all as vset1's one
        assert entries[name].demos_per_view * entries[name].vr_views == sets.demos.episodes, name


def test_quickstart_compares_the_search_and_a_few_view_plan_on_held_out_per_view_scenes() -> None:
    cfg = load_config(ROOT / "configs" / "quickstart.yaml")
    search, plan = cfg.entries()
    assert (search.strategy, plan.strategy, plan.vr_views) == ("vantage", "vr", 4)
    assert cfg.rounds_of(search) == 1 + cfg.study.rounds and cfg.rounds_of(plan) == 1
    assert [cfg.batch_size(search, r) for r in range(cfg.rounds_of(search))] == [2, 2]  # two workers, two at a time
    assert len(cfg.evaluation.objective_views()) == 8
    ev = cfg.evaluation
    assert ev.scenes == "per_view" and ev.final_scene_seed() != ev.seed  # held-out scenes, a scene per view
    assert len(ev.final_view_list()) * ev.final_rollout_count() >= 100  # enough rollouts to separate the columns


def test_paper_configs_carry_the_papers_settings() -> None:
    cfg = load_config(ROOT / "configs" / "paper" / "lift_bc.yaml")
    assert len(cfg.evaluation.objective_views()) == 67 and cfg.evaluation.rollouts == 10
    assert (cfg.study.q, cfg.study.rounds, cfg.finetune.epochs) == (8, 4, 50)
    vantage = next(e for e in cfg.entries() if e.name == "vantage")
    assert cfg.strategy_config(vantage).acquisition.beta == pytest.approx(0.3)
    assert {e.strategy for e in cfg.entries()} == {"grid", "random", "vantage", "vr"}


def test_unknown_keys_are_named() -> None:
    assert "unknown key 'stdy'" in _error({"stdy": {}})
    assert "unknown key 'evaluation.rolouts'" in _error({"evaluation": {"rolouts": 2}})
    assert "unknown key 'compare.0.stratgy'" in _error({"compare": [{"name": "a", "stratgy": "grid"}]})


def test_wrong_types_and_values() -> None:
    assert "evaluation.rollouts" in _error({"evaluation": {"rollouts": "many"}})
    assert "study.strategy" in _error({"study": {"strategy": "greedy"}})
    assert "unknown task 'Stack'" in _error({"task": "Stack"})
    assert "execution.workers" in _error({"execution": {"workers": 0}})
    assert "evaluation.envs" in _error({"evaluation": {"envs": 0}})
    assert "render_profile" in _error({"render_profile": "half"})


def test_impossible_budgets_and_names() -> None:
    assert "exceeds the budget" in _error({"study": {"n_init": 1, "rounds": 0, "q": 4}})
    assert "share a name" in _error({"compare": [{"name": "a", "strategy": "grid"}, {"name": "a", "strategy": "vr"}]})
    assert "'base'" in _error({"compare": [{"name": "base", "strategy": "grid"}]})


def test_optimizer_and_policy_overrides_are_checked_up_front() -> None:
    assert "strategy vantage" in _error({"study": {"optimizer": {"acquisiton": {"beta": 1}}}})
    with pytest.raises(VantageError, match="family"):
        config_from_dict({"policy": {"family": "gpt"}})
    with pytest.raises(VantageError):
        config_from_dict({"policy": {"overrides": {"learning_rat": 1e-3}}})


def test_view_sets_resolve() -> None:
    cfg = config_from_dict({"evaluation": {"views": [[0, 0], [30, 15]], "final_views": "grid:3x2"}})
    assert [v.as_list() for v in cfg.evaluation.objective_views()] == [[0.0, 0.0], [30.0, 15.0]]
    assert len(cfg.evaluation.final_view_list()) == 6
    with pytest.raises(VantageError, match="outside"):
        config_from_dict({"evaluation": {"views": [[0, 80]]}})


def test_grid_and_vr_get_their_budget() -> None:
    cfg = config_from_dict(
        {
            "study": {"n_init": 2, "rounds": 1, "q": 3},
            "compare": [{"name": "g", "strategy": "grid"}, {"name": "vr1", "strategy": "vr", "vr_views": 1}],
        }
    )
    grid, vr = cfg.entries()
    assert cfg.strategy_config(grid).budget == 5
    assert cfg.strategy_config(vr).vr_views == 1 and cfg.rounds_of(vr) == 1


def test_a_column_can_take_another_optimizer_preset() -> None:
    cfg = config_from_dict(
        {
            "study": {"n_init": 2, "rounds": 1, "q": 2},
            "compare": [{"name": "v", "strategy": "vantage"}, {"name": "vp", "strategy": "vantage", "preset": "paper"}],
        }
    )
    ours, paper = (cfg.strategy_config(e) for e in cfg.entries())
    assert (ours.init, paper.init) == ("sobol", "random")
    assert paper.acquisition.beta == pytest.approx(0.3) and ours.acquisition.beta != pytest.approx(0.3)
    assert (paper.n_init, paper.q) == (2, 2)  # the budget is the study's, whatever the preset says
    with pytest.raises(VantageError, match="unknown optimizer preset 'papr'"):
        config_from_dict({"compare": [{"name": "vp", "strategy": "vantage", "preset": "papr"}]})


def test_load_config_file_errors(tmp_path: Path) -> None:
    with pytest.raises(VantageError, match="no such config file"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("task: [Lift\n")
    with pytest.raises(VantageError, match="not valid YAML at line"):
        load_config(bad)
    listed = tmp_path / "list.yaml"
    listed.write_text("- 1\n- 2\n")
    with pytest.raises(VantageError, match="mapping"):
        load_config(listed)


def test_cli_reports_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "typo.yaml"
    path.write_text(yaml.safe_dump({"task": "Lift", "polcy": {}}))
    assert main(["run", str(path), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "unknown key 'polcy'" in err
    assert not (tmp_path / "run").exists()


def test_cli_check_prints_the_plan(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(ROOT / "configs" / "paper" / "lift_bc.yaml"), "--check", "--workers", "3"]) == 0
    out = capsys.readouterr().out
    assert "budget 40" in out and "vr8 (vr, 1 round(s))" in out


def test_finetune_keys_override_the_presets_settings_and_name_the_finetune() -> None:
    from vantage.pipeline.jobs import finetune_key
    from vantage.policies import get_family
    from vantage.viewpoints import Viewpoint

    preset = get_family("bc").finetune_settings("cpu")
    plain = config_from_dict({"policy": {"family": "bc", "preset": "cpu"}})
    assert plain.finetune_settings() == preset
    tuned = config_from_dict({"finetune": {"learning_rate": 5e-5, "warmup_steps": 7, "schedule": "cosine"}})
    settings = tuned.finetune_settings()
    assert (settings.learning_rate, settings.warmup_steps, settings.schedule) == (5e-5, 7, "cosine")
    assert settings.base_fraction == preset.base_fraction  # unset keys stay the preset's
    views = [Viewpoint(30, 15)]
    assert finetune_key(plain, views) != finetune_key(tuned, views)
    assert "unknown key 'finetune.lr'" in _error({"finetune": {"lr": 1e-4}})
    assert "finetune.schedule" in _error({"finetune": {"schedule": "linear"}})
    assert "finetune.base_fraction" in _error({"finetune": {"base_fraction": 1.5}})
    bf16 = config_from_dict({"finetune": {"precision": "bf16"}})
    assert bf16.finetune_settings().precision == "bf16" and finetune_key(bf16, views) != finetune_key(plain, views)
    assert "finetune.precision" in _error({"finetune": {"precision": "fp16"}})
    assert "precision" in _error({"policy": {"family": "bc", "overrides": {"precision": "half"}}})


def test_a_given_checkpoints_keys_follow_the_runs_data() -> None:
    """π0 from a checkpoint: fine-tunes and evaluations depend on how D0 and Dθ are drawn, so a change
    of render profile or image size must not find the old fine-tune by key."""
    from vantage.pipeline.jobs import base_key, finetune_key
    from vantage.viewpoints import Viewpoint

    def keys(**changes):
        cfg = config_from_dict({"policy": {"checkpoint": str(SHIPPED_PI0)}, **changes})
        return base_key(cfg), finetune_key(cfg, [Viewpoint(30, 15)])

    plain = keys()
    assert keys() == plain  # the same config finds its own work
    for changes in ({"render_profile": "full"}, {"image_size": 64}, {"demos": {"episodes": 7}}):
        base, finetune = keys(**changes)
        assert base != plain[0] and finetune != plain[1], changes


def test_demos_per_view_keys_the_finetune_and_must_fit_the_demos() -> None:
    from vantage.pipeline.jobs import finetune_key
    from vantage.viewpoints import Viewpoint

    views = [Viewpoint(30, 15), Viewpoint(-30, 0)]
    whole = config_from_dict({"demos": {"episodes": 10}})
    half = config_from_dict({"demos": {"episodes": 10, "per_view": 5}})
    assert finetune_key(whole, views) != finetune_key(half, views)
    assert "demos.per_view = 20 exceeds demos.episodes = 10" in _error({"demos": {"episodes": 10, "per_view": 20}})


def test_demos_action_noise_keys_the_demonstrations_and_needs_the_expert(tmp_path) -> None:
    from vantage.pipeline.jobs import demos_key

    plain, noisy = (config_from_dict({"demos": {"episodes": 10, "action_noise": s}}) for s in (0.0, 0.2))
    assert demos_key(plain) != demos_key(noisy)
    assert demos_key(plain) == demos_key(config_from_dict({"demos": {"episodes": 10}}))  # old keys stay
    source = tmp_path / "d.hdf5"
    source.write_bytes(b"")
    assert "demos.action_noise applies to the scripted expert" in _error(
        {"demos": {"source": str(source), "action_noise": 0.2}}
    )
    assert "action_noise" in _error({"demos": {"action_noise": 2}})


def test_a_compare_entry_with_its_own_demos_per_view_runs_with_that_subset_and_must_fit_the_demos() -> None:
    from vantage.pipeline.jobs import finetune_key
    from vantage.viewpoints import Viewpoint

    views = [Viewpoint(30, 15), Viewpoint(-30, 0)]
    compare = [{"name": "vr2", "strategy": "vr", "vr_views": 2},
               {"name": "vr2_half", "strategy": "vr", "vr_views": 2, "demos_per_view": 5}]  # fmt: skip
    cfg = config_from_dict({"demos": {"episodes": 10}, "compare": compare})
    whole, half = (cfg.for_entry(e) for e in cfg.entries())
    assert whole is cfg and half.demos.per_view == 5 and cfg.demos.per_view is None
    same = config_from_dict({"demos": {"episodes": 10, "per_view": 5}})
    assert finetune_key(half, views) == finetune_key(same, views) != finetune_key(whole, views)
    too_many = {"demos": {"episodes": 10}, "compare": [{**compare[1], "demos_per_view": 20}]}
    assert "compare vr2_half: demos_per_view = 20 exceeds demos.episodes = 10" in _error(too_many)
