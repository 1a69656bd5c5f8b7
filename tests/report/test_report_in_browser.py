"""A small run's report.html opened in a real browser (headless Chromium): every image loads, the
tables are there, and the page logs no error. Skipped, saying why, where Chromium is not installed
(`make setup` installs Debian's ``chromium`` package when it can)."""

import shutil
from pathlib import Path

import pytest
from chromium import find_chromium, load_page

BINARY = find_chromium()
needs_chromium = pytest.mark.skipif(
    BINARY is None, reason="headless Chromium not found: install Debian's chromium package (make setup does)"
)


@needs_chromium
def test_the_report_of_a_run_loads_whole_in_chromium(tiny_run):
    out, results = tiny_run
    report = load_page(out / "report" / "report.html", BINARY)
    assert report.errors == []
    assert len(report.images) >= 3 and report.broken_images == []
    assert all(image["width"] >= 400 for image in report.images)
    assert report.tables >= 2 and report.rows > len(results.strategies)
    assert results.name in report.title


@needs_chromium
def test_a_missing_picture_is_seen_by_the_browser(tiny_run, tmp_path):
    """The check can fail: the same report with one picture removed shows a broken image and an error."""
    out, _ = tiny_run
    copy = Path(shutil.copytree(out / "report", tmp_path / "report"))
    missing = sorted(copy.glob("*.png"))[0]
    missing.unlink()
    report = load_page(copy / "report.html", BINARY)
    assert report.broken_images == [missing.name]
    assert any("ERR_FILE_NOT_FOUND" in error and missing.name in error for error in report.errors)
