"""`vantage landscape show | replay | record` as a user runs them, on the shipped Lift landscape."""

from __future__ import annotations

import json
from pathlib import Path

from cli_runs import assert_one_line_error, vantage

ROOT = Path(__file__).resolve().parents[2]
LIFT = ROOT / "landscapes" / "lift_bc_cpu_v2.json"


def test_show_prints_the_grid_and_the_best_mount() -> None:
    result = vantage("landscape", "show", str(LIFT))
    assert result.returncode == 0, result.stderr
    head, *table = result.stdout.splitlines()
    assert head.startswith("lift_bc_cpu_v2: Lift, bc/cpu, 21 mounts, best [51.43, 30.0] 24/104")
    assert len(table) == 2 + 3 and "24/104" in table[-1]  # header, rule, the rows v = −30, 0, 30


def test_replay_writes_its_curves_and_picture_and_repeats_by_seed(tmp_path) -> None:
    args = ["landscape", "replay", str(LIFT), "--arms", "vantage,random", "--seeds", "2", "--budget", "4", "--q", "2"]
    first = vantage(*args, "--json", str(tmp_path / "a.json"), "--png", str(tmp_path / "a.png"))
    assert first.returncode == 0, first.stderr
    again = vantage(*args, "--json", str(tmp_path / "b.json"))
    runs = json.loads((tmp_path / "a.json").read_text())["runs"]
    assert runs == json.loads((tmp_path / "b.json").read_text())["runs"]
    assert [r["mounts"] for r in runs] == [False, True] and set(runs[0]["arms"]) == {"vantage", "random"}
    assert (tmp_path / "a.png").read_bytes()[:4] == b"\x89PNG"
    assert "| all of Θ, nearest recorded view | vantage |" in first.stdout and first.stdout == again.stdout


def test_bad_input_is_one_line_with_the_fix(tmp_path) -> None:
    assert_one_line_error(vantage("landscape", "replay", str(LIFT), "--seeds", "0"), "--seeds 0: give 1 or more")
    assert_one_line_error(vantage("landscape", "replay", str(LIFT), "--arms", "vantage,bogus"),
                          "--arms bogus: not a replay arm")  # fmt: skip
    other = tmp_path / "run.json"
    other.write_text(json.dumps({"format": "vantage-run"}))
    assert_one_line_error(vantage("landscape", "show", str(other)), "not a landscape file")
    assert_one_line_error(
        vantage("landscape", "record", str(ROOT / "configs" / "quickstart.yaml"), "--to", str(tmp_path / "l.json")),
        "vantage: error: study.optimizer.candidates is empty",
    )
    assert not (tmp_path / "l.json").exists()
