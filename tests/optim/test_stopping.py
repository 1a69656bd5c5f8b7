import torch

from vantage.optim.models import GPConfig, fit_gp
from vantage.optim.stopping import StoppingConfig, best_by_round, check_stopping


def test_best_by_round_is_a_running_max():
    assert best_by_round([[0.2, 0.4], [], [0.3], [0.5]]) == [0.4, 0.4, 0.4, 0.5]


def test_no_improvement_rule_waits_for_patience():
    cfg = StoppingConfig(eps=0.01, patience=2)
    assert not check_stopping([[0.4], [0.405]], cfg).stop
    state = check_stopping([[0.4], [0.405], [0.41]], cfg)
    assert state.stop and state.rule == "no_improvement"
    assert not check_stopping([[0.4], [0.405], [0.5]], cfg).stop
    assert check_stopping([], cfg).rule is None


def test_ucb_below_lcb_rule_fires_only_when_the_model_is_sure():
    g = torch.linspace(0, 1, 9, dtype=torch.double)
    X = torch.cartesian_prod(g, g)
    p = 0.3 + 0.4 * torch.exp(-((X - 0.5) ** 2).sum(-1) / 0.3)
    dom = torch.cartesian_prod(
        torch.linspace(0, 1, 21, dtype=torch.double), torch.linspace(0, 1, 21, dtype=torch.double)
    )
    cfg = StoppingConfig(eps=0.05, patience=5, kappa=2.0)
    sure = fit_gp(X, torch.round(p * 1e5), torch.full((81,), 1e5, dtype=torch.double), GPConfig(yvar_floor=1e-7))
    state = check_stopping([[0.5]], cfg, sure, X, dom)
    assert state.stop and state.rule == "ucb_below_lcb"
    assert state.max_ucb < state.best_lcb + 0.05
    few = X[[0, 80]]
    unsure = fit_gp(few, torch.tensor([3.0, 4.0]), torch.tensor([10.0, 10.0]), GPConfig())
    assert not check_stopping([[0.4]], cfg, unsure, few, dom).stop
