"""The strategy registry: built-in facts, one-line errors, and a toy strategy used through `vantage study`."""

import json

import pytest
from pydantic import ValidationError

from toy_strategy import DiagonalStrategy, diagonal_view
from vantage.cli.main import main
from vantage.errors import VantageError
from vantage.optim.strategies import (
    Strategy,
    StrategyConfig,
    make_strategy,
    register_strategy,
    strategy_class,
    strategy_names,
    table_strategies,
)
from vantage.pipeline.config import config_from_dict
from vantage.viewpoints import Viewpoint


def test_builtin_strategies_carry_their_facts() -> None:
    built_in = ("vantage", "random", "grid", "default", "vr", "grid_set", "vantage_set", "vantage_cover", "plan_search")
    assert set(strategy_names()) >= set(built_in)
    facts = {name: strategy_class(name) for name in built_in}
    assert [n for n, c in facts.items() if c.grouped] == ["vr", "grid_set"]
    assert [n for n, c in facts.items() if c.single_round] == ["default", "vr", "grid_set"]
    assert [n for n, c in facts.items() if c.needs_budget] == ["grid"]
    assert [n for n, c in facts.items() if c.builds_set] == ["vantage_set", "vantage_cover"]
    assert [n for n, c in facts.items() if c.final_round] == ["vantage_cover"]
    assert [n for n, c in facts.items() if c.builds_set and c.set_stages == "one"] == ["vantage_cover"]
    assert [n for n, c in facts.items() if c.surrogate] == ["vantage", "vantage_set", "vantage_cover"]
    assert [n for n, c in facts.items() if c.plans] == ["plan_search"]
    several = ["vr", "grid_set", "vantage_set", "vantage_cover", "plan_search"]
    assert [n for n, c in facts.items() if c.trains_on_several()] == several
    assert [n for n, c in facts.items() if c.choice_rule("posterior_mean") == "best_observed"] == [
        "vr", "grid_set", "plan_search"]  # fmt: skip
    assert strategy_class("random").column_label() == "standard"
    assert table_strategies("table1")[-1] == "vantage" and table_strategies("table1")[:2] == ("grid", "random")
    assert table_strategies("table2") == ("vr", "grid_set", "vantage_set", "vantage_cover", "plan_search", "vantage")


def test_each_strategy_says_how_a_run_drives_it() -> None:
    """Rounds a run asks of it and the budget keys it takes: behaviour of the class, read by the run config."""
    rounds = {name: strategy_class(name).rounds_in_run(rounds=2, set_size=3) for name in strategy_names()}
    assert rounds["vantage"] == rounds["random"] == rounds["grid"] == 3 and rounds["vr"] == rounds["default"] == 1
    assert rounds["vantage_set"] == 9 and rounds["vantage_cover"] == 4  # 3 stages × 3; one search + the set
    assert strategy_class("grid").settings_from_study(12, 8, 3) == {"budget": 12}
    assert strategy_class("vr").settings_from_study(12, 8, 3) == {"vr_views": 8}
    assert strategy_class("vantage_cover").settings_from_study(12, 8, 3) == {"set_size": 3, "stage_budget": 12}
    assert strategy_class("vantage").settings_from_study(12, 8, 3) == {}
    assert strategy_class("plan_search").settings_from_study(12, 8, 3) == {"set_size": 3}
    assert rounds["plan_search"] == 3  # the design, then two rounds of q plans
    run = config_from_dict(
        {
            "study": {"n_init": 2, "rounds": 1, "q": 2, "set_size": 2},
            "compare": [{"name": "s", "strategy": "vantage_set"}, {"name": "v", "strategy": "vr"}],
        }
    )
    assert [run.rounds_of(e) for e in run.entries()] == [4, 1]
    assert run.strategy_config(run.entries()[0]).stage_budget == 4


def test_unknown_strategy_is_one_line_naming_the_choices() -> None:
    with pytest.raises(VantageError, match=r"unknown strategy 'bayes': choose one of vantage, random"):
        strategy_class("bayes")
    with pytest.raises(ValidationError, match="unknown strategy 'bayes'"):
        StrategyConfig(strategy="bayes")
    with pytest.raises(VantageError, match="unknown strategy 'bayes'"):
        config_from_dict({"study": {"strategy": "bayes"}})


def test_a_taken_name_is_refused() -> None:
    class Impostor(Strategy):
        name = "vantage"

        def _propose(self, q: int, seed: int) -> list[Viewpoint]:
            return []

    with pytest.raises(VantageError, match="strategy name 'vantage' is taken by VantageStrategy"):
        register_strategy(Impostor)
    assert strategy_class("vantage") is not Impostor


def test_a_registered_toy_strategy_is_known_to_configs_and_study_without_other_edits(tmp_path, capsys) -> None:
    assert strategy_class("diagonal") is DiagonalStrategy
    toy = make_strategy(StrategyConfig(strategy="diagonal", q=2))
    assert toy.ask() == [diagonal_view(0), diagonal_view(1)]
    assert config_from_dict({"study": {"strategy": "diagonal"}}).entries()[0].strategy == "diagonal"

    store = str(tmp_path / "S.db")
    assert main(["study", "create", "--store", store, "--task", "Lift", "--strategy", "diagonal", "--q", "2"]) == 0
    capsys.readouterr()
    assert main(["study", "suggest", "--store", store, "--json"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert [tuple(r["view"]) for r in records] == [tuple(diagonal_view(k).as_list()) for k in (0, 1)]
    for rec, successes in zip(records, (7, 12), strict=True):
        assert (
            main(
                [
                    "study",
                    "observe",
                    "--store",
                    store,
                    "--id",
                    str(rec["id"]),
                    "--successes",
                    str(successes),
                    "--trials",
                    "20",
                ]
            )
            == 0
        )
    capsys.readouterr()
    assert main(["study", "suggest", "--store", store, "--json"]) == 0
    assert [tuple(r["view"]) for r in json.loads(capsys.readouterr().out)] == [
        tuple(diagonal_view(k).as_list()) for k in (2, 3)
    ]
    assert main(["study", "best", "--store", store, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["view"] == diagonal_view(1).as_list()
    assert main(["study", "status", "--store", store, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["stopping"]["rule"] is None  # no surrogate: no UCB/LCB verdict
