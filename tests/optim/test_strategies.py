import pytest
from pydantic import ValidationError

from vantage.errors import VantageError
from vantage.optim.space import grid_shape, space_filling_grid
from vantage.optim.strategies import PRESETS, StrategyConfig, make_strategy, preset_config
from vantage.viewpoints import DEFAULT_VIEW, Viewpoint


def _f(view: Viewpoint) -> float:
    return 0.2 + 0.6 * max(0.0, 1 - ((view.h - 30) / 90) ** 2 - ((view.v - 10) / 45) ** 2)


def _tell_all(strategy, views, trials=50):
    for v in views:
        strategy.tell(v, round(_f(v) * trials), trials)


def _min_dist_deg(a, b):
    return min(((x.h - y.h) ** 2 + (x.v - y.v) ** 2) ** 0.5 for x in a for y in b)


def test_presets_paper_has_the_paper_settings():
    paper = preset_config("paper")
    assert (paper.init, paper.n_init, paper.q, paper.acquisition.beta) == ("random", 4, 4, 0.3)
    assert paper.gp.noise == "learned"
    assert set(PRESETS) >= {"vantage", "paper"}
    assert preset_config("paper", q=8, acquisition={"num_restarts": 3}).acquisition.beta == 0.3
    with pytest.raises(VantageError):
        preset_config("nope")


def test_config_validation():
    with pytest.raises(ValidationError):
        StrategyConfig(strategi="vantage")
    with pytest.raises(ValidationError):
        StrategyConfig(strategy="grid")  # needs a budget
    with pytest.raises(VantageError, match="outside"):
        StrategyConfig(candidates=[(0, 0), (120, 0)])


@pytest.mark.parametrize("name", ["random", "vantage"])
def test_seeded_and_seed_dependent(name):
    a = make_strategy(StrategyConfig(strategy=name, seed=1)).ask(4)
    b = make_strategy(StrategyConfig(strategy=name, seed=1)).ask(4)
    c = make_strategy(StrategyConfig(strategy=name, seed=2)).ask(4)
    assert a == b and a != c
    assert len(set(a)) == 4


def test_vantage_initial_design_then_bo_with_pending_views_differing():
    strat = make_strategy(StrategyConfig(seed=0, q=4, n_init=4))
    init = strat.ask()
    assert len(init) == 4 and strat.last_fit is None
    _tell_all(strat, init)
    first = strat.ask(3)
    assert strat.last_fit is not None and strat.last_fit["n_obs"] == 4
    second = strat.ask(3)  # first is still pending
    assert len(strat.pending) == 6
    assert _min_dist_deg(first, second) > 2.0


def test_vantage_without_data_extends_the_design():
    strat = make_strategy(StrategyConfig(seed=0, n_init=4))
    a, b = strat.ask(4), strat.ask(4)
    assert strat.last_fit is None
    assert len(set(a) | set(b)) == 8


def test_restore_reproduces_the_next_ask():
    cfg = StrategyConfig(seed=5, q=3, n_init=3)
    live = make_strategy(cfg)
    views = live.ask()
    _tell_all(live, views[:2])
    live.fail(views[2])
    more = live.ask()
    _tell_all(live, more[:1])
    rebuilt = make_strategy(cfg)
    rebuilt.restore(live.observations, live.pending, live.n_suggested)
    assert rebuilt.ask() == live.ask()


@pytest.mark.parametrize("strategy", ["vantage", "random"])
def test_candidates_are_not_repeated_until_all_are_used(strategy: str):
    cands = [(-60.0, 0.0), (-30.0, 15.0), (0.0, 0.0), (30.0, 15.0), (60.0, 0.0), (0.0, -30.0), (45.0, 30.0)]
    strat = make_strategy(StrategyConfig(strategy=strategy, seed=1, q=2, n_init=2, candidates=cands))
    seen = []
    for _ in range(3):
        views = strat.ask()
        seen += views
        # one view succeeds far more than the rest: plain q-UCB would come back to it
        for view in views:
            strat.tell(view, 19 if view == Viewpoint(0.0, 0.0) else 1, 20)
    assert len(seen) == 6 and len(set(seen)) == 6
    last = strat.ask(2)  # one unused candidate left: it comes first, then the set is open again
    assert len(last) >= 1 and last[0] not in seen


def test_candidates_restrict_every_view():
    cands = [(-60.0, 0.0), (-30.0, 15.0), (0.0, 0.0), (30.0, 15.0), (60.0, 0.0), (0.0, -30.0), (45.0, 30.0)]
    allowed = {Viewpoint(h, v) for h, v in cands}
    strat = make_strategy(StrategyConfig(seed=0, q=2, n_init=3, candidates=cands))
    seen = []
    for _ in range(3):
        views = strat.ask()
        assert set(views) <= allowed
        seen += views
        _tell_all(strat, views)
    assert len(set(seen[:3])) == 3


def test_grid_fills_the_budget_then_stops():
    assert grid_shape(24) == (6, 4)
    assert grid_shape(8) == (4, 2)
    grid = space_filling_grid(12)
    assert len(set(grid)) == 12
    strat = make_strategy(StrategyConfig(strategy="grid", budget=12, q=5))
    got = strat.ask() + strat.ask() + strat.ask()
    assert got == grid
    # a prefix is spread out: the first 4 views are far apart
    assert _min_dist_deg(got[:1], got[1:4]) > 40
    with pytest.raises(VantageError, match="budget"):
        strat.ask()


def test_default_and_vr():
    default = make_strategy(StrategyConfig(strategy="default"))
    assert default.ask(4) == [DEFAULT_VIEW]
    assert default.ask(4) == []
    vr = make_strategy(StrategyConfig(strategy="vr", vr_views=8, seed=3))
    views = vr.ask(1)
    assert len(set(views)) == 8
    assert vr.ask(1) != views


def test_tell_rejects_impossible_results_and_best_picks_highest_rate():
    strat = make_strategy(StrategyConfig(strategy="random"))
    a, b = strat.ask(2)
    with pytest.raises(VantageError):
        strat.tell(a, 6, 5)
    strat.tell(a, 3, 10)
    strat.tell(b, 4, 10)
    assert strat.best().view == b and strat.pending == []
