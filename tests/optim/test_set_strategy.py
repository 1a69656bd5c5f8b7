"""Set strategies: vantage_set's stages (each θ fine-tuned with the views chosen so far), grid_set."""

import itertools
import json

import numpy as np
import pytest
from pydantic import ValidationError

from vantage.errors import VantageError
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


# ---------------------------------------------------------------- vantage_cover: one search, then the covering set

OBJECTIVE = [Viewpoint(h, v) for h in (-60.0, 0.0, 60.0) for v in (-30.0, 30.0)]


def _per_view(views: list[Viewpoint], rng: np.random.Generator, trials: int = 8):
    """Each view's data teach the objective views within 40° of it; π0 alone gets 1 in 8 everywhere."""
    from vantage.optim.observations import ViewResult

    rates = [0.9 if any(abs(v.h - phi.h) + abs(v.v - phi.v) <= 40 for v in views) else 0.125 for phi in OBJECTIVE]
    return tuple(ViewResult(phi, int(rng.binomial(trials, p)), trials) for phi, p in zip(OBJECTIVE, rates, strict=True))


def _play_per_view(strategy, seed: int = 0) -> list[tuple[tuple, Viewpoint, int]]:
    rng = np.random.default_rng(seed)
    history = []
    while views := strategy.ask():
        context = strategy.last_context
        for view in views:
            per_view = _per_view([*context, view], rng)
            successes = sum(r.successes for r in per_view)
            strategy.tell(view, successes, sum(r.trials for r in per_view), per_view)
            history.append((context, view, successes))
    return history


def test_vantage_cover_searches_once_then_fine_tunes_the_set_that_covers_most():
    config = _set_config(strategy="vantage_cover", set_size=3, stage_budget=6, n_init=3, q=3)
    strategy = make_strategy(config)
    history = _play_per_view(strategy)
    assert len(history) == 7  # six single-view fine-tunes and the set's
    assert all(context == () for context, _, _ in history[:6])
    context, view, _ = history[6]
    chosen = [*context, view]
    assert len(set(chosen)) == 3 and set(chosen) <= {v for _, v, _ in history[:6]}
    singles = strategy.observations[:6]
    from vantage.optim.coverage import greedy_cover, per_view_rates

    _, rates = per_view_rates(singles)
    assert chosen == [singles[i].view for i in greedy_cover(rates, 3, "max")]
    assert strategy.final_pool(strategy.observations) == [6]  # the final choice is the set's fine-tune
    assert strategy.ask() == []
    # its search is vantage_set's first stage: told the same results, it asks the same views (in one
    # run the two share those fine-tunes)
    first_stage = _play_per_view(make_strategy(_set_config(set_size=3, stage_budget=6, n_init=3, q=3)))[:6]
    assert first_stage == history[:6]


def test_vantage_cover_asks_for_the_set_only_when_the_search_is_in_and_rebuilds_from_its_records():
    config = _set_config(strategy="vantage_cover", set_size=2, stage_budget=4, n_init=2, q=2)
    strategy = make_strategy(config)
    rng = np.random.default_rng(3)
    asked = strategy.ask() + strategy.ask()
    assert len(asked) == 4 and strategy.ask() == []  # the search is spent; its results are not in
    for view in asked[:3]:
        per_view = _per_view([view], rng)
        strategy.tell(view, sum(r.successes for r in per_view), 48, per_view)
    assert strategy.ask() == []  # one result is still out
    per_view = _per_view([asked[3]], rng)
    strategy.tell(asked[3], sum(r.successes for r in per_view), 48, per_view)
    reopened = make_strategy(config)
    reopened.restore(strategy.observations, strategy.pending, strategy.n_suggested)
    final = strategy.ask()
    assert len(final) == 1 and len(strategy.last_context) == 1 and final[0] not in strategy.last_context
    assert reopened.ask() == final and reopened.last_context == strategy.last_context
    with pytest.raises(VantageError, match="needs per-view results"):
        bare = make_strategy(config)
        for view in bare.ask() + bare.ask():
            bare.tell(view, 2, 8)
        bare.ask()


def test_vantage_cover_with_the_composite_posterior_and_k_of_one():
    config = _set_config(strategy="vantage_cover", set_size=2, stage_budget=4, n_init=2, q=2, model="composite",
                         coverage="noisy_or")  # fmt: skip
    history = _play_per_view(make_strategy(config))
    assert len(history) == 5 and len(history[4][0]) == 1
    assert history == _play_per_view(make_strategy(config))  # seeded, the GP fit included
    one = make_strategy(_set_config(strategy="vantage_cover", set_size=1, stage_budget=3, n_init=3, q=3))
    assert len(_play_per_view(one)) == 3  # K = 1: the search's own choice, nothing more to fine-tune
    with pytest.raises(ValidationError, match="coverage"):
        _set_config(strategy="vantage_cover", coverage="union")


def test_a_cover_study_through_the_cli_takes_per_view_results_and_suggests_the_set(tmp_path, cli):
    store = str(tmp_path / "cover.db")
    cli("study", "create", "--store", store, "--task", "Lift", "--strategy", "vantage_cover", "--set-size", "2",
        "--stage-budget", "3", "--init", "3", "--q", "3", "--candidates", "grid:5x3", "--coverage", "max",
        "--objective-views", "-60,0;60,0")  # fmt: skip
    search = json.loads(cli("study", "suggest", "--store", store, "--json"))
    assert len(search) == 3 and all(s["context"] == [] for s in search)
    # the first teaches the left view, the second the right one, the third nothing much
    counts = [(4, 0), (1, 3), (2, 2)]
    rows = [{"id": s["id"], "per_view": [{"view": [-60, 0], "successes": a, "trials": 4},
                                         {"view": [60, 0], "successes": b, "trials": 4}]}
            for s, (a, b) in zip(search, counts, strict=True)]  # fmt: skip
    results = tmp_path / "per_view.json"
    results.write_text(json.dumps(rows))
    cli("study", "observe", "--store", store, "--from", str(results))
    (final,) = json.loads(cli("study", "suggest", "--store", store, "--json"))
    assert final["finetune_views"] == [search[0]["view"], search[1]["view"]]  # 4/4 left + 3/4 right, not 2+2
    assert json.loads(cli("study", "suggest", "--store", store, "--json")) == []
    assert "stopping: continue" in cli("study", "status", "--store", store)  # the set's result is not in yet
    cli("study", "observe", "--store", store, "--id", str(final["id"]), "--successes", "7", "--trials", "8")
    assert "stopping: stop (budget)" in cli("study", "status", "--store", store)
