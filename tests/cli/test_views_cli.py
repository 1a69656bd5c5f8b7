"""`vantage pose`, `vantage views`, `vantage snapshot` as a user types them."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vantage.cli.main import join_negative_values, main
from vantage.sim.tasks import get_task
from vantage.viewpoints import Viewpoint, grid67


def run_cli(*args: str) -> subprocess.CompletedProcess:
    """The installed console entry point, in a fresh process."""
    return subprocess.run(
        [sys.executable, "-m", "vantage.cli.main", *args], capture_output=True, text=True, env=os.environ.copy()
    )


def test_pose_json(capsys):
    assert main(["pose", "--task", "Lift", "--view", "30,15", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert set(record) == {"task", "view", "pos", "quat_wxyz"}
    assert record["task"] == "Lift" and record["view"] == [30.0, 15.0]
    expected = get_task("Lift").rig.pose_for(Viewpoint(30, 15))
    assert np.allclose(record["pos"], expected.pos) and np.allclose(record["quat_wxyz"], expected.quat_wxyz)
    assert len(record["pos"]) == 3 and len(record["quat_wxyz"]) == 4


@pytest.mark.parametrize("argv", [["--view", "-90,-45"], ["--view=-90,-45"]])
def test_negative_views_are_typed_as_users_type_them(argv, capsys):
    assert main(["pose", "--task", "Lift", *argv, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["view"] == [-90.0, -45.0]


def test_join_negative_values_leaves_other_tokens_alone():
    assert join_negative_values(["--view", "-90,-45", "--json"]) == ["--view=-90,-45", "--json"]
    assert join_negative_values(["--set", "-30,0;0,0"]) == ["--set=-30,0;0,0"]
    assert join_negative_values(["-h"]) == ["-h"]
    assert join_negative_values(["--seed=1", "-5"]) == ["--seed=1", "-5"]


@pytest.mark.parametrize(
    "spec,count",
    [("grid67", 67), ("grid:5x3", 15), ("random:8", 8), ("0,0;30,15", 2), ("default", 1), ("-30,0;0,-45", 2)],
)
def test_views_sets(spec, count, capsys):
    assert main(["views", "--set", spec, "--seed", "0", "--json"]) == 0
    views = json.loads(capsys.readouterr().out)
    assert len(views) == count and all(len(v) == 2 for v in views)
    if spec == "grid67":
        assert views == [v.as_list() for v in grid67()]


def test_random_views_follow_the_seed(capsys):
    outputs = []
    for seed in ("0", "0", "1"):
        main(["views", "--set", "random:4", "--seed", seed, "--json"])
        outputs.append(capsys.readouterr().out)
    assert outputs[0] == outputs[1] != outputs[2]


@pytest.mark.parametrize(
    "args,needle",
    [
        (["pose", "--task", "Stack", "--view", "0,0"], "unknown task"),
        (["pose", "--task", "Lift", "--view", "0,60"], "outside"),
        (["pose", "--task", "Lift", "--view", "0;0"], "malformed view"),
        (["views", "--set", "grid:3"], "unknown view set"),
        (["pose", "--task", "Lift"], "required"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, needle):
    result = run_cli(*args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], result.stderr
    assert "Traceback" not in result.stderr


def test_snapshot_writes_a_labelled_sheet(tmp_path: Path):
    out = tmp_path / "sheet.png"
    result = run_cli("snapshot", "--task", "Lift", "--views", "0,0;30,15;-90,-45", "--out", str(out), "--size", "48")
    assert result.returncode == 0, result.stderr
    sheet = np.asarray(Image.open(out).convert("RGB"))
    assert sheet.shape[0] > 3 * 48 / 2 and sheet.shape[1] > 2 * 48
    # three different tiles: the sheet is not blank
    assert sheet.std() > 20
    assert [p.name for p in tmp_path.iterdir()] == ["sheet.png"]  # no temporary file left behind


def test_snapshot_bad_task_writes_nothing(tmp_path: Path):
    out = tmp_path / "sheet.png"
    result = run_cli("snapshot", "--task", "Nope", "--views", "grid67", "--out", str(out))
    assert result.returncode == 2 and not out.exists()


def test_a_recording_schedule_is_the_plan_that_render_draws():
    from vantage.data.camera_plans import CameraPlan, draw_cameras
    from vantage.sim.tasks import get_task

    result = run_cli("plan", "--task", "Lift", "--cameras", "stair", "--demos", "5", "--views-per-demo", "3",
                     "--seed", "2", "--json")  # fmt: skip
    assert result.returncode == 0, result.stderr
    schedule = json.loads(result.stdout)
    drawn = draw_cameras(CameraPlan("stair", 5, 3, 2), get_task("Lift").rig)
    assert [[c["view"] for c in d["cameras"]] for d in schedule["demos"]] == [
        [p.view.as_list() for p in demo] for demo in drawn
    ]
    text = run_cli("plan", "--task", "Lift", "--cameras", "peer", "--demos", "2")
    assert text.returncode == 0 and "demo    1  pos (" in text.stdout, text.stderr
    bad = run_cli("plan", "--task", "Lift", "--cameras", "uniform", "--demos", "0")
    assert bad.returncode == 2 and bad.stderr.strip().splitlines() == ["vantage: error: --demos 0: give at least 1"]


def test_a_run_configs_camera_plan_column_gives_its_recording_schedule(tmp_path, capsys):
    import yaml

    from run_records import TINY

    config = tmp_path / "run.yaml"
    stair = {"name": "stair", "cameras": "stair", "demos": 2, "views_per_demo": 2}
    config.write_text(yaml.safe_dump({**TINY, "camera_plans": [stair], "seeds": [0, 3]}))
    assert main(["plan", "--config", str(config), "--column", "stair-s3", "--json"]) == 0
    asked = json.loads(capsys.readouterr().out)
    assert asked["task"] == "Lift" and asked["plan"] == {"kind": "stair", "demos": 2, "views_per_demo": 2, "seed": 3}
    assert main(["plan", "--task", "Lift", "--cameras", "stair", "--demos", "2", "--views-per-demo", "2", "--seed",
                 "3", "--json"]) == 0  # fmt: skip
    assert json.loads(capsys.readouterr().out) == asked  # the column's draw is the one its seed names
    assert main(["plan", "--config", str(config), "--column", "stair"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"vantage: error: --column stair: not a camera_plans column of {config}: use stair-s0, stair-s3"
    )
    assert main(["plan", "--task", "Lift"]) == 2
    assert "give --demos (or --config RUN.yaml --column NAME)" in capsys.readouterr().err


def test_the_default_schedule_is_a_camera_per_demonstration_uniform_over_theta(tmp_path, capsys):
    import yaml

    from run_records import TINY
    from vantage.pipeline.config import load_config

    assert main(["plan", "--task", "Lift", "--demos", "2", "--seed", "4", "--json"]) == 0
    schedule = json.loads(capsys.readouterr().out)
    assert schedule["plan"] == {"kind": "uniform", "demos": 2, "views_per_demo": 1, "seed": 4}
    assert [len(d["cameras"]) for d in schedule["demos"]] == [1, 1]
    config = tmp_path / "run.yaml"
    config.write_text(yaml.safe_dump({**TINY, "camera_plans": [{"name": "spread", "demos": 2}]}))
    (column,) = load_config(config).plan_entries()
    assert column.plan(4).as_dict() == schedule["plan"]  # a column that names no cameras draws the same
