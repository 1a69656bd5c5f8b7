"""Set strategies: vantage_set's stages (each θ fine-tuned with the views chosen so far), grid_set."""

import itertools
import json

import numpy as np
import pytest
from pydantic import ValidationError

from vantage.cli.main import main
from vantage.optim.strategies import StrategyConfig, make_strategy, preset_config
from vantage.viewpoints import Viewpoint

CANDIDATES = [(h, v) for h in (-60.0, -30.0, 0.0, 30.0, 60.0) for v in (-30.0, 0.0, 30.0)]


def _coverage(views: list[Viewpoint]) -> float:
    """A set landscape: success grows with how much of Θ the fine-tune's views cover (0 … 1)."""
    hs = {round(v.h / 30) for v in views}
    return min(1.0, 0.15 + 0.2 * len(hs) + 0.05 * len({round(v.v / 30) for v in views}))


def _play(strategy, trials: int = 40, seed: int = 0) -> list[tuple[tuple, Viewpoint, int]]:
    """Ask and tell until the strategy stops; every (context, view, successes) it saw."""
    rng = np.random.default_rng(seed)
    history = []
    while views := strategy.ask():
        context = strategy.last_context
        for view in views:
            successes = int(rng.binomial(trials, _coverage([*context, view])))
            strategy.tell(view, successes, trials)
            history.append((context, view, successes))
    return history


def _set_config(**changes) -> StrategyConfig:
    values = {"strategy": "vantage_set", "set_size": 3, "stage_budget": 5, "n_init": 3, "q": 2,
              "candidates": CANDIDATES, "seed": 0, **changes}  # fmt: skip
    return preset_config("vantage", **values)


def test_each_stage_extends_the_set_by_the_previous_stages_best():
    strategy = make_strategy(_set_config())
    history = _play(strategy)
    assert len(history) == 15  # three stages of five fine-tunes
    stages = [history[i : i + 5] for i in range(0, 15, 5)]
    chosen: list[Viewpoint] = []
    for stage in stages:
        assert {context for context, _, _ in stage} == {tuple(chosen)}  # one set per stage, the choices so far
        assert all(view not in chosen for _, view, _ in stage)  # a view already in S is not tried again
        best = max(range(5), key=lambda i: (stage[i][2], -i))
        chosen.append(stage[best][1])
    assert strategy.observations[-1].context == tuple(chosen[:2])
    pool = strategy.final_pool(strategy.observations)
    assert pool == list(range(10, 15))  # the final choice is among the fine-tunes on K views
    assert strategy.ask() == []  # the budget of K stages is spent


def test_a_stage_can_begin_with_the_best_views_of_the_stage_before():
    """stage_start=previous: stage k's first n_init fine-tunes are stage k−1's best views, less the one S took."""
    strategy = make_strategy(_set_config(stage_start="previous"))
    history = _play(strategy)
    stages = [history[i : i + 5] for i in range(0, 15, 5)]
    for before, stage in itertools.pairwise(stages):
        chosen = stage[0][0][-1]  # the view the stage before added to S
        ranked = sorted(range(5), key=lambda i: (-before[i][2], i))
        expected = [before[i][1] for i in ranked if before[i][1] != chosen][:3]
        assert [view for _, view, _ in stage[:3]] == expected
    fresh = _play(make_strategy(_set_config()))
    assert [v for _, v, _ in fresh[5:8]] != [v for _, v, _ in history[5:8]]  # the default keeps its own design
    assert [v for _, v, _ in fresh[:5]] == [v for _, v, _ in history[:5]]  # the first stage is the same


def test_a_stage_ends_only_when_its_results_are_in_and_rounds_stop_at_its_end():
    strategy = make_strategy(_set_config(q=4))
    first = strategy.ask()
    assert len(first) == 4 and strategy.last_context == ()
    second = strategy.ask()
    assert len(second) == 1  # capped at the stage's five
    assert strategy.ask() == []  # the stage's results are not in: its choice is not known yet
    for view in first + second:
        strategy.tell(view, 10 if view == second[0] else 2, 20)
    third = strategy.ask()
    assert strategy.last_context == (second[0],) and len(third) == 4 and second[0] not in third


def test_the_same_history_gives_the_same_asks_and_stages_are_seeded_apart():
    a, b = make_strategy(_set_config()), make_strategy(_set_config())
    assert _play(a) == _play(b)
    other = make_strategy(_set_config(seed=1))
    assert [v for _, v, _ in _play(other)] != [v for _, v, _ in _play(make_strategy(_set_config()))]


def test_grid_set_lays_out_k_space_filling_views_in_one_fine_tune():
    strategy = make_strategy(preset_config("vantage", strategy="grid_set", vr_views=4, candidates=CANDIDATES))
    views = strategy.ask()
    assert views[0] == Viewpoint(0, 0) and len(set(views)) == 4
    assert min(abs(a.h - b.h) + abs(a.v - b.v) for i, a in enumerate(views) for b in views[i + 1 :]) >= 30
    free = make_strategy(StrategyConfig(strategy="grid_set", vr_views=3)).ask()
    assert len(set(free)) == 3


def test_a_set_strategy_needs_its_stage_budget():
    with pytest.raises(ValidationError, match="needs a stage_budget"):
        StrategyConfig(strategy="vantage_set")
    with pytest.raises(ValidationError, match="set_size"):
        StrategyConfig(strategy="vantage_set", stage_budget=3, set_size=0)


@pytest.fixture
def cli(capsys):
    """Run ``vantage ARGS…`` in-process; its standard output (it must exit 0)."""

    def run(*args: str) -> str:
        assert main(list(args)) == 0
        return capsys.readouterr().out

    return run


def test_a_set_study_through_the_cli_says_which_fine_tune_to_run(tmp_path, cli):
    store = str(tmp_path / "set.db")

    cli("study", "create", "--store", store, "--task", "Lift", "--strategy", "vantage_set", "--set-size", "2",
        "--stage-budget", "2", "--init", "2", "--q", "2", "--candidates", "grid:5x3")  # fmt: skip
    stage_one = json.loads(cli("study", "suggest", "--store", store, "--json"))
    assert [s["context"] for s in stage_one] == [[], []]
    assert [s["finetune_views"] for s in stage_one] == [[s["view"]] for s in stage_one]
    for s, successes in zip(stage_one, (3, 1), strict=True):
        cli("study", "observe", "--store", store, "--id", str(s["id"]), "--successes", str(successes), "--trials", "4")
    stage_two = json.loads(cli("study", "suggest", "--store", store, "--json"))
    assert all(s["context"] == [stage_one[0]["view"]] for s in stage_two)
    assert all(s["finetune_views"] == [stage_one[0]["view"], s["view"]] for s in stage_two)
    text = cli("study", "suggest", "--store", store)
    assert "nothing to suggest until the pending results are in" in text
    for s in stage_two:
        cli("study", "observe", "--store", store, "--id", str(s["id"]), "--successes", "2", "--trials", "4")
    status = cli("study", "status", "--store", store).splitlines()
    h, v = stage_one[0]["view"]
    assert sum(line.endswith(f"with {h:g},{v:g}") for line in status) == len(stage_two)
    best = json.loads(cli("study", "best", "--store", store, "--json"))
    assert best["id"] == stage_two[0]["id"] and best["finetune_views"] == stage_two[0]["finetune_views"]


def test_stage_start_previous_through_the_cli(tmp_path, cli):
    store = str(tmp_path / "set.db")

    cli("study", "create", "--store", store, "--task", "Lift", "--strategy", "vantage_set", "--set-size", "2",
        "--stage-budget", "3", "--init", "2", "--q", "3", "--candidates", "grid:5x3",
        "--stage-start", "previous")  # fmt: skip
    stage_one = json.loads(cli("study", "suggest", "--store", store, "--json"))
    for s, successes in zip(stage_one, (1, 4, 3), strict=True):
        cli("study", "observe", "--store", store, "--id", str(s["id"]), "--successes", str(successes), "--trials", "4")
    stage_two = json.loads(cli("study", "suggest", "--store", store, "--json"))
    assert all(s["context"] == [stage_one[1]["view"]] for s in stage_two)  # 4/4 joined S
    assert [s["view"] for s in stage_two[:2]] == [stage_one[2]["view"], stage_one[0]["view"]]  # 3/4, then 1/4
