"""The HTML report, the markdown tables and loading results.json."""

from __future__ import annotations

import copy
import html
import json
import re
from pathlib import Path
from typing import Any

import pytest
from PIL import Image
from report_data import make_results

from vantage.errors import VantageError
from vantage.pipeline.run_results import RunResults
from vantage.report import load_results, tables_markdown, write_report
from vantage.report.notes import missing_parts
from vantage.report.tables import format_cell, format_duration


def _img_sources(page: str) -> list[str]:
    return re.findall(r'<img src="([^"]+)"', page)


def _check_pngs(report: Path) -> list[str]:
    """Every <img src> of the page is a relative link to a valid, sensibly sized PNG beside it."""
    page = report.read_text(encoding="utf-8")
    sources = _img_sources(page)
    for src in sources:
        assert not src.startswith(("/", "http:", "https:", "data:")), src
        path = report.parent / src
        assert path.is_file(), src
        with Image.open(path) as img:
            assert img.format == "PNG"
            width, height = img.size
            img.verify()
        assert 400 <= width <= 3000 and 250 <= height <= 3000, (src, img.size)
    return sources


@pytest.fixture(scope="module")
def full_report(tmp_path_factory) -> tuple[Path, str]:
    report = write_report(make_results(), tmp_path_factory.mktemp("run"))
    return report, report.read_text(encoding="utf-8")


def test_write_report_links_every_figure(full_report) -> None:
    report, _ = full_report
    assert report.name == "report.html" and report.parent.name == "report"
    sources = _check_pngs(report)
    assert sources == ["headline_map.png", "success_map.png", "bo_progression.png", "convergence.png",
                       "gp_rounds_vantage.png"]  # fmt: skip
    assert sorted(p.name for p in report.parent.iterdir()) == sorted([*sources, "report.html"])  # no temp files left


def test_report_is_self_contained(full_report) -> None:
    _, page = full_report
    assert page.startswith("<!DOCTYPE html>")
    assert "<script" not in page and "<link" not in page and "http://" not in page and "https://" not in page
    assert "<details><summary>resolved run config</summary><pre>" in page
    assert "budget: 8" in page  # the config, as YAML


def test_header_shows_name_task_and_wall_time(full_report) -> None:
    _, page = full_report
    assert "<h1>Vantage run: lift-bc-demo</h1>" in page
    assert "<b>task</b> Lift" in page and "2025-01-02T03:04:05+00:00" in page
    assert "<b>wall time</b> 1 h 02 min" in page


def _table_rows(page: str, heading: str) -> dict[str, list[str]]:
    """Row label → cell texts (tags stripped) of the first table after ``heading``."""
    start = page.index(heading)
    table = page[start : page.index("</table>", start)]
    rows = {}
    for row in re.findall(r"<tr>(.*?)</tr>", table.split("<tbody>")[1]):
        texts = [re.sub(r"<[^>]+>", "", c) for c in re.findall(r"<t[hd]>(.*?)</t[hd]>", row)]
        rows[texts[0]] = texts[1:]
    return rows


def test_table_cells_are_percent_mean_and_ci(full_report) -> None:
    _, page = full_report
    rows = _table_rows(page, "<h3>Table 1: Lift, BC: success by camera setting</h3>")
    assert list(rows) == ["Default", "Θ", "Dynamic"]
    assert rows["Θ"] == ["58.0 ± 13.7", "62.0 [48.2, 74.1]", "80.0 [67.0, 88.8]"]  # an old cell: ± half-width
    assert rows["Dynamic"] == ["20.0 [7.0, 45.2]", "33.3 [15.2, 58.3]", "—"]
    assert "<strong>80.0 [67.0, 88.8]</strong>" in page  # best of the Θ row
    assert "<strong>58.0 ± 13.7</strong>" not in page
    assert 'title="29/50 successes"' in page
    assert _table_rows(page, "<h3>Table 2: Augmentation strategies</h3>") == {"Lift (BC)": ["—", "80.0 [67.0, 88.8]"]}


def test_trials_tables_list_every_trial(full_report) -> None:
    _, page = full_report
    rows = _table_rows(page, "<h3>vantage <small>(vantage)</small></h3>")
    assert list(rows) == ["1", "2", "3", "4", "5 ★", "6", "7"]
    assert rows["5 ★"] == ["3", "(20, 25)", "done", "16/20", "80.0"]
    assert rows["6"] == ["3", "(0, 40)", "failed", "—", "—"]
    vr = _table_rows(page, "<h3>vr2 <small>(vr)</small></h3>")
    assert vr["1"] == ["1", "(10, 10), (-70, -20)", "done", "7/20", "35.0"]


def test_report_names_what_is_incomplete(full_report) -> None:
    _, page = full_report
    assert "Strategy vr2 has no final evaluation of its best trial yet." in page
    assert "Strategy vantage: 1 trial still pending." in page


@pytest.mark.parametrize(
    ("cell", "text"),
    [
        ({"successes": 29, "trials": 50, "mean": 0.58, "ci95": 0.137}, "58.0 ± 13.7"),
        ({"successes": 1, "trials": 1, "mean": 1.0, "ci95": 0.0}, "100.0 ± 0.0"),
        ({"successes": 2, "trials": 2, "mean": 1.0, "low": 0.3424, "high": 1.0}, "100.0 [34.2, 100.0]"),
        ({"successes": 2, "trials": 2, "mean": 1.0, "low": None, "high": 1.0, "ci95": 0.0}, "100.0 ± 0.0"),
        ({"successes": 1, "trials": 4}, "25.0"),
        (None, "—"),
        ({"mean": float("nan"), "ci95": 0.1}, "—"),
    ],
)
def test_format_cell(cell: dict[str, Any] | None, text: str) -> None:
    assert format_cell(cell) == text


def test_format_duration() -> None:
    texts = [format_duration(s) for s in (None, 12.34, 245, 3725)]
    assert texts == ["not recorded", "12.3 s", "4 min 05 s", "1 h 02 min"]


def test_text_from_results_is_escaped(tmp_path: Path) -> None:
    results = make_results(name="<script>alert('run')</script>")
    results["task"] = "Lift & <b>Can</b>"
    results["strategies"][1]["name"] = "<script>x</script>"
    results["tables"]["table1"]["rows"][0] = "<img src=x onerror=alert(1)>"
    report = write_report(results, tmp_path)
    page = report.read_text(encoding="utf-8")
    assert "<script" not in page and "<img src=x" not in page and "<b>Can</b>" not in page
    assert "&lt;script&gt;alert(&#x27;run&#x27;)&lt;/script&gt;" in page
    assert "Lift &amp; &lt;b&gt;Can&lt;/b&gt;" in page
    assert "gp_rounds_script-x-script.png" in _check_pngs(report)


def _bare(results: dict[str, Any]) -> dict[str, Any]:
    """Results of a run still in progress: no finals, tables, snapshots, wall time or config."""
    bare = copy.deepcopy(results)
    bare.update(wall_seconds=None, config={}, tables={"table1": None, "table2": None})
    bare["base"]["final"] = None
    for strat in bare["strategies"]:
        strat.update(final=None, snapshots=[])
    bare["strategies"][2].update(trials=[], best=None)
    return bare


def test_report_without_finals_tables_or_snapshots(results, tmp_path: Path) -> None:
    report = write_report(_bare(results), tmp_path)
    page = report.read_text(encoding="utf-8")
    assert _check_pngs(report) == ["bo_progression.png", "convergence.png"]
    assert not (report.parent / "success_map.png").exists()
    for text in [
        "Wall time is not recorded",
        "The base π0 policy has no final evaluation yet.",
        "Strategy vantage has no final evaluation of its best trial yet.",
        "Strategy vantage has no usable GP snapshots yet.",
        "Strategy vr2 has no trials yet.",
        "Table 1 is not in the results yet",
        "Table 2 is not in the results yet",
        "the success map over Θ is omitted",
        "The run config is not recorded.",
    ]:
        assert text in page, text


def test_gp_note_without_gp_strategies(results) -> None:
    results["strategies"] = [s for s in results["strategies"] if s["strategy"] != "vantage"]
    notes = missing_parts(results)
    assert "No GP snapshots: no strategy of this run fits a GP, so there are no GP-round figures." in notes
    assert not any("GP" in note for note in missing_parts(make_results()))


def test_report_of_empty_results(tmp_path: Path) -> None:
    report = write_report({"format": "vantage-run", "version": 1}, tmp_path)
    page = report.read_text(encoding="utf-8")
    assert _img_sources(page) == []
    assert "No figures: the results hold no trials or evaluations yet." in page
    assert "The results hold no strategies" in page


def test_missing_parts_of_complete_results(results) -> None:
    for strat in results["strategies"]:
        strat["trials"] = [t for t in strat["trials"] if t["state"] == "done"]
        strat["final"] = strat["final"] or results["base"]["final"]
    assert missing_parts(results) == []


def test_tables_markdown(results) -> None:
    results["tables"]["table1"]["rows"][2] = "Dynamic | moving"
    lines = tables_markdown(results).splitlines()
    start = lines.index("|  | Base | Grid | Vantage |")
    assert lines[start - 2].startswith("**Table 1.** Lift, BC: success by camera setting")
    assert lines[start + 1] == "|---|---:|---:|---:|"
    assert lines[start + 2 : start + 5] == [
        "| Default | **100.0 [72.2, 100.0]** | **100.0 [72.2, 100.0]** | **100.0 [72.2, 100.0]** |",
        "| Θ | 58.0 ± 13.7 | 62.0 [48.2, 74.1] | **80.0 [67.0, 88.8]** |",
        "| Dynamic \\| moving | 20.0 [7.0, 45.2] | **33.3 [15.2, 58.3]** | — |",
    ]
    assert "| Lift (BC) | — | 80.0 [67.0, 88.8] |" in lines
    assert "|  | VR (2 views) | Vantage (1 view) |" in lines


def test_tables_markdown_without_tables(results) -> None:
    results["tables"] = {"table1": None, "table2": None}
    pending = "is not in the results yet (it is built once the final evaluations are done)."
    assert tables_markdown(results) == f"*Table 1 {pending}*\n\n*Table 2 {pending}*\n"


def test_a_table_without_its_strategies_says_what_to_add(results) -> None:
    results["strategies"] = [s for s in results["strategies"] if s["strategy"] != "vr"]
    results["tables"] = {"table1": results["tables"]["table1"], "table2": None}
    assert (
        "*Table 2 needs a vr / grid_set / vantage_set / vantage_cover / plan_search strategy in the run "
        "(add one to `compare`).*" in tables_markdown(results)
    )


def test_load_results_round_trip(results, tmp_path: Path) -> None:
    (tmp_path / "results.json").write_text(json.dumps(results))
    loaded = load_results(tmp_path)
    assert isinstance(loaded, RunResults) and loaded == load_results(tmp_path / "results.json")
    assert loaded.strategies[1].best.views == [(20.0, 25.0)] and loaded.tables.table1.cells[1][0].ci95 == 0.137
    again = tmp_path / "again"
    again.mkdir()
    (again / "results.json").write_text(json.dumps(loaded.as_json()))
    assert load_results(again) == loaded  # what the model writes reads back the same


def test_load_results_keeps_unknown_keys_and_fills_missing_ones(results, tmp_path: Path) -> None:
    """An older or newer writer's extra keys survive; a file without later fields still loads."""
    results["strategies"][0]["trials"][0]["note"] = "kept"
    del results["tables"], results["wall_seconds"], results["strategies"][2]["snapshots"]
    (tmp_path / "results.json").write_text(json.dumps(results))
    loaded = load_results(tmp_path)
    assert loaded.tables.table1 is None and loaded.wall_seconds is None and loaded.strategies[2].snapshots == []
    assert loaded.as_json()["strategies"][0]["trials"][0]["note"] == "kept"


def test_load_results_names_a_malformed_field(results, tmp_path: Path) -> None:
    results["strategies"][1]["trials"][0]["successes"] = "many"
    (tmp_path / "results.json").write_text(json.dumps(results))
    with pytest.raises(VantageError, match=r"strategies\.1\.trials\.0\.successes: .*rerun `vantage run`") as info:
        load_results(tmp_path)
    assert "\n" not in str(info.value)


def test_load_results_missing_file(tmp_path: Path) -> None:
    with pytest.raises(VantageError, match=r"no results file .*run/results\.json: run `vantage run`") as info:
        load_results(tmp_path / "run")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("payload", "match"),
    [
        ('{"format": "vantage-study", "version": 1}', r"is not a vantage-run results file \(format 'vantage-study'\)"),
        ("[1, 2]", r"is not a vantage-run results file \(format None\)"),
        ('{"format": "vantage-run", "version": 2}', r"results version 2, this vantage reads version 1"),
        ("{not json", r"is not readable JSON"),
    ],
)
def test_load_results_rejects_other_files(tmp_path: Path, payload: str, match: str) -> None:
    path = tmp_path / "results.json"
    path.write_text(payload)
    with pytest.raises(VantageError, match=match) as info:
        load_results(tmp_path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


def test_the_report_leads_with_the_answer(full_report) -> None:
    """One sentence first: the best selection over Θ against π0 with both intervals and the paired
    difference; then the success maps; what the run lacks comes last."""
    _, page = full_report
    answer = html.unescape(re.search(r'<section id="headline"><p class="answer">(.*?)</p>', page).group(1))
    assert answer.startswith("Over Θ (8 views × 10 rollouts on held-out scenes, a scene per view and rollout)")
    assert re.search(r"vantage reached [\d.]+% \[[\d.]+, [\d.]+\] against π0's [\d.]+% \[[\d.]+, [\d.]+\]", answer)
    assert re.search(r"[+-][\d.]+ points \[[+-][\d.]+, [+-][\d.]+\] paired, a difference this run establishes", answer)
    head = page.index('id="headline"')
    assert head < page.index('src="headline_map.png"') < page.index("<h2>Summary") < page.index('class="notes"')
    assert page.index("<h2>Summary") < page.index('src="success_map.png"')  # every policy's map: with the figures


def test_the_headline_and_its_maps_fit_the_first_screen_in_a_browser(full_report) -> None:
    from chromium import find_chromium, load_page

    binary = find_chromium()
    if binary is None:
        pytest.skip("no Chromium on this machine (scripts/install_system_packages.sh installs it)")
    report, _ = full_report
    seen = load_page(report, binary)
    assert seen.errors == [] and seen.broken_images == []
    assert seen.headline is not None and "vantage reached" in seen.headline["text"]
    maps = [i for i in seen.images if i["src"] == "headline_map.png"]
    assert seen.headline["bottom"] <= 1000 and maps and maps[0]["bottom"] <= 1000, (seen.headline, maps)
