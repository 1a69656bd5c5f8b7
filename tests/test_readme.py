"""README's first screen: what Vantage does, the two commands, and the quickstart's measured result."""

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIRST_SCREEN = 40


def test_the_first_screen_holds_the_two_commands_and_the_quickstarts_measured_numbers() -> None:
    lines = (ROOT / "README.md").read_text().splitlines()
    screen = "\n".join(lines[:FIRST_SCREEN])
    assert re.search(r"^make demo ", screen, re.M) and re.search(r"^make test ", screen, re.M)
    image = re.search(r"!\[[^]]*\]\((docs/quickstart/[^)]+\.png)\)", screen)
    assert image and (ROOT / image.group(1)).is_file()
    record = json.loads((ROOT / "benchmarks" / "results" / "quickstart.json").read_text())
    for column in record["columns"]:  # every column's over-Θ count, as measured, not as remembered
        cell = column["over_theta"]
        assert f"{cell['successes']}/{cell['trials']}" in screen, column["name"]
    assert f"{record['wall_s'] / 60:.0f} minutes" in screen
