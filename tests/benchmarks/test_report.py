"""The benchmark scripts' shared results file (a merge keeps what other runs wrote meanwhile) and their
sections of the benchmark pages (replaced on the page that holds them, new ones appended to their topic's)."""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

from _report import PAGE_OF_SECTION, merge_result, page_of_section, reproduce_command, update_section  # noqa: E402


def test_a_merge_keeps_other_runs_results_and_replaces_its_own(tmp_path: Path) -> None:
    path = tmp_path / "results.json"
    merge_result(path, "arms", "a", {"successes": 1})
    # another run merged into the same file while this one measured
    merge_result(path, "arms", "b", {"successes": 2})
    merge_result(path, "probes", "c", {"successes": 3})
    stored = merge_result(path, "arms", "a", {"successes": 4})
    assert stored == json.loads(path.read_text())
    assert stored["arms"] == {"a": {"successes": 4}, "b": {"successes": 2}}
    assert stored["probes"] == {"c": {"successes": 3}}
    assert stored["machine"]["cpu_count"] >= 1
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"], "a temporary file was left behind"


def _pages(tmp_path: Path) -> Path:
    """Two topic pages, each holding a block set inside the page's own prose (one as a sub-section)."""
    pages = tmp_path / "benchmarks"
    pages.mkdir()
    (pages / "optimizer.md").write_text(
        "# Optimizer\n\nHand-written opening.\n\n<!-- composite_step:begin -->\n## One step\n\nold 5.72 s\n"
        "<!-- composite_step:end -->\n\nHand-written conclusion.\n"
    )
    (pages / "evaluation.md").write_text(
        "# Evaluation\n\n## Evaluation engine\n\n<!-- engine:begin -->\n### Engine\n\nold 0.080\n"
        "<!-- engine:end -->\n\n<!-- engine_quiet:begin -->\n### Quiet\n\n0.189\n<!-- engine_quiet:end -->\n"
    )
    return pages


def test_a_section_is_replaced_on_the_page_that_holds_it_and_nothing_else_changes(tmp_path: Path) -> None:
    pages = _pages(tmp_path)
    evaluation = (pages / "evaluation.md").read_text()
    update_section("composite_step", "## One step\n\nnew 5.01 s\n\n![figure](docs/composite_replay.png)", pages=pages)
    text = (pages / "optimizer.md").read_text()
    assert "old 5.72 s" not in text and "new 5.01 s" in text
    assert text.startswith("# Optimizer\n\nHand-written opening.\n\n<!-- composite_step:begin -->\n## One step\n")
    assert text.endswith("<!-- composite_step:end -->\n\nHand-written conclusion.\n")
    assert "![figure](../composite_replay.png)" in text, "a link into docs/ is made relative to the page"
    assert (pages / "evaluation.md").read_text() == evaluation
    assert sorted(p.name for p in pages.iterdir()) == ["evaluation.md", "optimizer.md"], "a temporary file was left"


def test_a_replaced_section_keeps_the_heading_level_its_page_gives_it(tmp_path: Path) -> None:
    pages = _pages(tmp_path)
    update_section("engine", "## Engine\n\nnew 0.108\n\n```bash\n# a comment, not a heading\n```", pages=pages)
    text = (pages / "evaluation.md").read_text()
    assert "<!-- engine:begin -->\n### Engine\n\nnew 0.108\n\n```bash\n# a comment, not a heading\n```\n" in text
    assert "old 0.080" not in text
    assert "<!-- engine_quiet:begin -->\n### Quiet\n\n0.189\n<!-- engine_quiet:end -->" in text, "a neighbour kept"


def test_a_new_section_is_appended_to_the_page_its_name_maps_to(tmp_path: Path) -> None:
    pages = _pages(tmp_path)
    optimizer = (pages / "optimizer.md").read_text()
    update_section("engine_gpu", "## Engine on a GPU\n\n1.5×", pages=pages)  # by the prefix "engine"
    update_section("finetune_epochs2", "## Fine-tuning: 2 epochs\n\n26/30", pages=pages)  # a page not made yet
    evaluation = (pages / "evaluation.md").read_text()
    assert evaluation.endswith(
        "<!-- engine_quiet:end -->\n\n<!-- engine_gpu:begin -->\n## Engine on a GPU\n\n1.5×\n<!-- engine_gpu:end -->\n"
    )
    assert (pages / "fine-tuning.md").read_text() == (
        "<!-- finetune_epochs2:begin -->\n## Fine-tuning: 2 epochs\n\n26/30\n<!-- finetune_epochs2:end -->\n"
    )
    assert (pages / "optimizer.md").read_text() == optimizer
    # appended once, then replaced where it now is
    update_section("engine_gpu", "## Engine on a GPU\n\n1.7×", pages=pages)
    evaluation = (pages / "evaluation.md").read_text()
    assert evaluation.count("<!-- engine_gpu:begin -->") == 1 and "1.7×" in evaluation and "1.5×" not in evaluation


def test_the_mapping_picks_the_longest_prefix_and_defaults_to_the_index() -> None:
    assert page_of_section("landscape_replay") == "optimizer.md"
    assert page_of_section("landscape_lift_bc_cpu_v3") == "tasks.md"
    assert page_of_section("task_finetune") == "fine-tuning.md" and page_of_section("task_pi0") == "policies.md"
    assert page_of_section("finetune_act_epochs2") == "fine-tuning.md"
    assert page_of_section("something_new") == "index.md"
    real = ROOT / "docs" / "benchmarks"
    assert {page for page in PAGE_OF_SECTION.values()} <= {p.name for p in real.glob("*.md")}


def test_every_section_on_the_real_pages_is_on_the_page_its_name_maps_to() -> None:
    """So a section removed and written again lands where it was (read only: the real pages are not written)."""
    for page in sorted((ROOT / "docs" / "benchmarks").glob("*.md")):
        for name in re.findall(r"<!-- (\S+):begin -->", page.read_text()):
            assert page_of_section(name) == page.name, name


def test_a_section_on_two_pages_is_refused(tmp_path: Path) -> None:
    pages = _pages(tmp_path)
    (pages / "tasks.md").write_text("<!-- engine:begin -->\n### Engine\n<!-- engine:end -->\n")
    before = {p.name: p.read_text() for p in pages.iterdir()}
    with pytest.raises(ValueError, match="more than one page"):
        update_section("engine", "## Engine\n\nnew", pages=pages)
    assert {p.name: p.read_text() for p in pages.iterdir()} == before


def test_a_reproduce_command_names_the_script_where_it_lives() -> None:
    """An experiment's script is run from its folder of experiments/, a timing script from benchmarks/."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--probe", action="store_true")
    parser.add_argument("--rollouts", type=int, default=30)
    command = reproduce_command("finetune.py", parser, parser.parse_args(["--probe"]))
    assert command == ".venv/bin/python experiments/finetune/finetune.py --probe"
    assert reproduce_command("render.py", parser, parser.parse_args([])) == ".venv/bin/python benchmarks/render.py"
