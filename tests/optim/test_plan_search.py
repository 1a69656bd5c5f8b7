"""plan_search: whole plans of K views per suggestion, a GP over the plans' features, ask/tell and its store."""

import json

import numpy as np
import pytest

from vantage.optim.plan_family import parameter_points, plan_features, plan_key, plan_views
from vantage.optim.strategies import make_strategy, preset_config
from vantage.sim.tasks import get_task
from vantage.study import RigConfig, Study, StudyConfig
from vantage.viewpoints import Viewpoint

CANDIDATES = [(h, v) for h in (-77.14, -51.43, -25.71, 0.0, 25.71, 51.43, 77.14) for v in (-30.0, 0.0, 30.0)]


def _success(plan) -> float:
    """A plan landscape: best centred right of the middle (ν_h 0.7) with a spread of at least 36°."""
    h, v, spread = plan_features(plan)
    return 0.15 + 0.7 * float(np.exp(-((h - 0.7) ** 2 + (v - 0.5) ** 2) / 0.04)) * min(1.0, spread / 0.4)


def _config(**changes):
    values = {"strategy": "plan_search", "set_size": 4, "n_init": 4, "q": 4, "seed": 0, **changes}
    return preset_config("vantage", **values)


def _play(strategy, rounds: int, seed: int = 0, trials: int = 104) -> list[tuple[tuple, float]]:
    """Ask and tell ``rounds`` rounds; every plan asked (its views) with its true success."""
    rng = np.random.default_rng(seed)
    history = []
    for _ in range(rounds):
        views = strategy.ask()
        for view, context in zip(views, strategy.last_contexts, strict=True):
            plan = (*context, view)
            p = _success(plan)
            strategy.tell(view, int(rng.binomial(trials, p)), trials)
            history.append((plan, p))
    return history


def test_every_suggestion_is_a_distinct_plan_of_k_distinct_candidates_and_is_seeded() -> None:
    strategy = make_strategy(_config(candidates=CANDIDATES))
    history = _play(strategy, rounds=3)
    plans = [plan for plan, _ in history]
    assert len(plans) == 12 and len({plan_key(p) for p in plans}) == 12  # never the same fine-tune twice
    allowed = {Viewpoint(h, v) for h, v in CANDIDATES}
    assert all(len(set(p)) == 4 and set(p) <= allowed for p in plans)
    design = [plan_views(x, 4, [Viewpoint(h, v) for h, v in CANDIDATES]) for x in parameter_points(256, 0)]
    firsts = []
    for plan in design:  # the first four distinct plans along the seeded design
        if plan_key(plan) not in {plan_key(p) for p in firsts}:
            firsts.append(plan)
    assert [plan_key(p) for p in plans[:4]] == [plan_key(p) for p in firsts[:4]]
    again = [plan for plan, _ in _play(make_strategy(_config(candidates=CANDIDATES)), rounds=3)]
    assert again == plans  # the same seed and results: the same plans, the GP fits included
    other = [plan for plan, _ in _play(make_strategy(_config(candidates=CANDIDATES, seed=1)), rounds=1)]
    assert {plan_key(p) for p in other} != {plan_key(p) for p in plans[:4]}
    assert strategy.best().rate == max(o.rate for o in strategy.observations)


def test_the_search_finds_better_plans_than_the_family_drawn_at_random() -> None:
    """On a landscape over plans, the GP's rounds ask better plans than random plans of the family (3 seeds)."""
    searched, drawn = [], []
    for seed in range(3):
        history = _play(make_strategy(_config(seed=seed)), rounds=4, seed=seed)
        searched += [p for _, p in history[4:]]
        rng = np.random.default_rng(100 + seed)
        drawn += [_success(plan_views(x, 4)) for x in rng.random((12, 3))]
    assert np.mean(searched) > np.mean(drawn) + 0.1  # measured: 0.51 against 0.36


def test_asking_before_the_results_are_in_gives_other_plans_also_from_a_reopened_store(tmp_path) -> None:
    rig = RigConfig.from_rig(get_task("Lift").rig)
    config = StudyConfig(task="Lift", rig=rig, optimizer=_config(q=2, n_init=2, candidates=CANDIDATES))
    study = Study.create(tmp_path / "plans.db", config)
    first = study.suggest()
    assert len(first) == 2 and all(len(t.finetune_views) == 4 for t in first)
    study.observe_many([{"id": t.id, "successes": 10 + 20 * i, "trials": 104} for i, t in enumerate(first)])
    second = study.suggest()  # the design is spent and two results are in: the GP's first plans
    study.close()
    reopened = Study.open(tmp_path / "plans.db")
    strategy = reopened.strategy()
    assert [plan_key(p) for p in strategy.pending_plans()] == [plan_key(t.finetune_views) for t in second]
    third = reopened.suggest()  # asked while the second round is out: two more, none of them pending
    keys = [plan_key(t.finetune_views) for t in [*first, *second, *third]]
    assert len(third) == 2 and len(set(keys)) == 6
    assert len({t.view for t in [*second, *third]}) == 4  # each pending plan is told by a view of its own
    reopened.observe_many([{"id": t.id, "successes": 90, "trials": 104} for t in second])
    chosen, _, rule = reopened.selection("posterior_mean")
    assert rule == "best_observed" and chosen.id == second[0].id  # a model of single views cannot rank plans
    reopened.close()


def test_a_plan_study_through_the_cli_prints_each_plan_as_its_fine_tune(tmp_path, cli) -> None:
    store = str(tmp_path / "plans.db")
    created = cli("study", "create", "--store", store, "--task", "Lift", "--strategy", "plan_search", "--set-size",
                  "3", "--init", "2", "--q", "2", "--candidates", "grid:5x3")  # fmt: skip
    assert "2 sobol initial plans of 3 views" in created
    asked = json.loads(cli("study", "suggest", "--store", store, "--json"))
    assert len(asked) == 2
    for row in asked:
        assert len(row["context"]) == 2 and row["finetune_views"] == [*row["context"], row["view"]]
    text = cli("study", "suggest", "--store", store)
    assert text.count("fine-tune π0 on D0 plus the data of:") == 2


def test_one_view_plans_are_single_views() -> None:
    strategy = make_strategy(_config(set_size=1))
    history = _play(strategy, rounds=2)
    assert all(len(plan) == 1 for plan, _ in history) and strategy.last_contexts == [(), (), (), ()]


@pytest.mark.parametrize("k", [2, 3])
def test_plans_of_other_sizes_keep_their_k(k: int) -> None:
    history = _play(make_strategy(_config(set_size=k, candidates=CANDIDATES)), rounds=2)
    assert all(len(set(plan)) == k for plan, _ in history)


def test_a_plan_larger_than_the_candidate_set_is_refused_in_one_line() -> None:
    from vantage.errors import VantageError

    with pytest.raises(VantageError, match="a plan of 4 views needs as many candidates, and there are 3") as err:
        make_strategy(_config(candidates=CANDIDATES[:3]))
    assert "\n" not in str(err.value)
