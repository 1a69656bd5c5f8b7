"""The report figures: each writes a valid PNG atomically, edge cases included, and the helpers behind them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.figure import Figure
from PIL import Image
from report_data import base_success, final, snapshot, trial

from vantage.pipeline.run_results import RunResults, StrategyResult, TrialResult, ViewCount
from vantage.report import figures
from vantage.viewpoints import uniform_grid


def _trials(*records: dict[str, Any]) -> list[TrialResult]:
    return [TrialResult.model_validate(r) for r in records]


def _per_view(rows: list[dict[str, Any]]) -> list[ViewCount]:
    return [ViewCount.model_validate(r) for r in rows]


def _is_png(path: Path, min_size: tuple[int, int] = (300, 200)) -> tuple[int, int]:
    with Image.open(path) as img:
        assert img.format == "PNG"
        size = img.size
        img.verify()
    assert size[0] >= min_size[0] and size[1] >= min_size[1], size
    return size


def _calls(results: dict[str, Any], out: Path) -> dict[str, tuple]:
    """Every figure function with its arguments (target path first)."""
    typed = RunResults.of(results)
    strategies = typed.strategies
    vantage = strategies[1]
    per_view = {"base π0": typed.base.final.per_view, "vantage": vantage.final.per_view}
    return {
        "success_map": (figures.success_map, per_view, out / "success.png"),
        "bo_progression": (figures.bo_progression, vantage.trials, out / "bo.png", "vantage"),
        "bo_progression_grid": (figures.bo_progression_grid, strategies, out / "bo_grid.png"),
        "convergence": (figures.convergence, strategies, out / "conv.png", 0.2),
        "gp_rounds": (figures.gp_rounds, vantage.snapshots, vantage.trials, out / "gp.png"),
    }


def _target(args: tuple) -> Path:
    return next(a for a in args if isinstance(a, Path))


@pytest.mark.parametrize("name", ["success_map", "bo_progression", "bo_progression_grid", "convergence", "gp_rounds"])
def test_figure_writes_png(results, tmp_path: Path, name: str) -> None:
    func, *args = _calls(results, tmp_path)[name]
    assert func(*args) == _target(tuple(args))
    _is_png(_target(tuple(args)))
    assert [p.name for p in tmp_path.iterdir()] == [_target(tuple(args)).name]


@pytest.mark.parametrize("name", ["success_map", "bo_progression", "bo_progression_grid", "convergence", "gp_rounds"])
def test_failed_plot_leaves_no_file(results, tmp_path: Path, monkeypatch, name: str) -> None:
    def broken_savefig(self, fname, *args, **kwargs) -> None:
        Path(fname).write_bytes(b"\x89PNG half an image")
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    func, *args = _calls(results, tmp_path)[name]
    with pytest.raises(RuntimeError, match="disk full"):
        func(*args)
    assert list(tmp_path.iterdir()) == []  # neither the target nor a temporary file


def test_failed_plot_keeps_the_old_file(results, tmp_path: Path, monkeypatch) -> None:
    target = tmp_path / "conv.png"
    target.write_bytes(b"old")
    monkeypatch.setattr(Figure, "savefig", lambda self, fname, **kw: (_ for _ in ()).throw(RuntimeError("boom")))
    with pytest.raises(RuntimeError):
        figures.convergence(RunResults.of(results).strategies, target)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["conv.png"]


def test_figures_are_independent(results, tmp_path: Path) -> None:
    """Colour scales are not shared between figures (a shared norm once broke the second figure)."""
    per_view = {"base": RunResults.of(results).base.final.per_view}
    figures.success_map(per_view, tmp_path / "s0.png")
    figures.gp_rounds(results["strategies"][1]["snapshots"][:1], [], tmp_path / "g0.png")
    figures.success_map(per_view, tmp_path / "s1.png")
    assert all(_is_png(p) for p in tmp_path.iterdir())


def test_edge_cases_still_draw(tmp_path: Path) -> None:
    overhead = [(float(v.h), float(v.v)) for v in uniform_grid(5, 3)]  # five views share the overhead point
    cases = [
        figures.success_map({}, tmp_path / "no_policy.png"),
        figures.success_map({"one view": _per_view(final([(0, 0)], base_success)["per_view"])}, tmp_path / "one.png"),
        figures.success_map(
            {"line": _per_view(final([(0, 0), (30, 0), (60, 0)], base_success)["per_view"])}, tmp_path / "l.png"
        ),
        figures.success_map({"grid": _per_view(final(overhead, base_success)["per_view"])}, tmp_path / "overhead.png"),
        figures.bo_progression([], tmp_path / "no_trials.png", "nothing yet"),
        figures.bo_progression(_trials(trial(1, 1, [(0, 0)], None)), tmp_path / "pending.png", "pending only"),
        figures.bo_progression_grid([], tmp_path / "no_strategies.png"),
        figures.convergence([], tmp_path / "no_curves.png"),
        figures.convergence(
            [StrategyResult(name="x", trials=_trials(trial(1, 1, [(0, 0)], None, state="failed")))], tmp_path / "f.png"
        ),
        figures.gp_rounds([], [], tmp_path / "no_snaps.png"),
        figures.gp_rounds(
            [{"round": 1, "grid_h": [0, 1], "grid_v": [0, 1], "mean": [0.5], "std": [0.1]}],
            [],
            tmp_path / "malformed.png",
        ),
    ]
    for path in cases:
        _is_png(path, min_size=(200, 150))


def test_gp_rounds_caps_the_rows(tmp_path: Path) -> None:
    snaps = [snapshot(r, r) for r in range(1, 11)]
    few = _is_png(figures.gp_rounds(snaps[:2], [], tmp_path / "two.png"))
    many = _is_png(figures.gp_rounds(snaps, [], tmp_path / "ten.png", max_rows=4))
    assert many[1] > few[1] * 1.6  # four rows, not ten, not two
    assert many[1] < few[1] * 2.5
    assert [s["round"] for s in figures.rounds_to_show(snaps, 4)] == [1, 4, 7, 10]


def test_snapshot_arrays_are_v_major() -> None:
    snap = {"grid_h": [-90, 0, 90], "grid_v": [-45, 45], "mean": [0, 1, 2, 3, 4, 5], "std": [0] * 6}
    _, _, mean, _ = figures.snapshot_arrays(snap)
    assert mean.shape == (2, 3) and mean[1, 0] == 3  # index = iv * n_h + ih
    assert figures.snapshot_arrays({**snap, "mean": [0] * 5}) is None
    assert figures.snapshot_arrays({"grid_h": [0, 1]}) is None


def test_hemisphere_projection_orientation() -> None:
    x, y = figures.hemisphere_xy(np.array([0, 0, 0, 90, -90, 30]), np.array([0, -45, 45, 45, 45, 0]))
    np.testing.assert_allclose(x[:5], [0, 0, 0, 90, -90], atol=1e-9)
    np.testing.assert_allclose(y[:5], [0, 45, -45, 0, 0], atol=1e-9)  # overhead at the top, level at the bottom
    assert x[5] > 0  # +h to the right, as on the (h, v) maps
    ox, oy = figures.hemisphere_xy(np.array([-90, 0, 90]), np.full(3, -45))
    np.testing.assert_allclose(ox, 0, atol=1e-9)  # every h at v = −45 is the one overhead point
    np.testing.assert_allclose(oy, 45, atol=1e-9)


def test_theta_axes_put_overhead_on_top() -> None:
    ax = Figure().subplots()
    figures.theta_axes(ax, "t")
    bottom, top = ax.get_ylim()
    assert bottom > 45 and top < -45  # v grows downwards: −45 (overhead) is at the top
    assert ax.get_xlim()[0] < -90 < 90 < ax.get_xlim()[1]
    assert "overhead" in ax.get_ylabel() and "°" in ax.get_xlabel()


def test_best_so_far_skips_unfinished_trials() -> None:
    trials = _trials(
        trial(1, 1, [(0, 0)], 4),
        trial(2, 1, [(0, 0)], None, state="failed"),
        trial(3, 2, [(0, 0)], 2),
        trial(4, 2, [(0, 0)], 10),
        trial(5, 3, [(0, 0)], None),
    )
    assert figures.best_so_far(trials) == [(1, 0.2), (2, 0.2), (3, 0.5)]
    assert figures.best_trial(trials).id == 4
    assert figures.best_so_far([]) == [] and figures.best_trial([]) is None


def test_per_view_rates_pool_repeated_views() -> None:
    rows = [
        {"view": [0, 0], "successes": 3, "trials": 10},
        {"view": [0, 0], "successes": 5, "trials": 10},
        {"view": [30, 15], "successes": 1, "trials": 4},
        {"view": [60, 0], "successes": 0, "trials": 0},
    ]
    views, rates = figures.per_view_rates(_per_view(rows))
    assert views.tolist() == [[0, 0], [30, 15]]
    assert rates.tolist() == [0.4, 0.25]


def test_strategy_colours_are_distinct() -> None:
    strategies = [StrategyResult(strategy=s) for s in ("vantage", "vantage", "random", "default", "toy_sweep")]
    colours = figures.strategy_colours(strategies)
    assert colours[0] == "tab:red" and colours[2] == "tab:blue"
    assert len(set(colours)) == 5 and colours[4] in figures.common.SPARE_COLOURS  # a plugin's: a spare one


def _share_of_colour(path: Path, rgb: tuple[int, int, int], tol: int = 30) -> float:
    pixels = np.asarray(Image.open(path).convert("RGB")).astype(int)
    return float((np.abs(pixels - np.array(rgb)).max(axis=2) <= tol).mean())


def test_success_map_fills_a_map_where_every_view_succeeds(tmp_path: Path) -> None:
    """All-success views must be coloured in, not left as bare dots (contour levels end at 1)."""
    views = [[h, v] for h in (-60, 0, 60) for v in (-20, 0, 20)]
    ones = [{"view": view, "successes": 2, "trials": 2} for view in views]
    zeros = [{"view": view, "successes": 0, "trials": 2} for view in views]
    top, bottom = (253, 231, 37), (68, 1, 84)  # viridis at 1 and at 0
    full = figures.success_map({"all succeed": _per_view(ones)}, tmp_path / "ones.png")
    empty = figures.success_map({"all fail": _per_view(zeros)}, tmp_path / "zeros.png")
    assert _share_of_colour(full, top) > 0.05
    assert _share_of_colour(empty, bottom) > 0.05
