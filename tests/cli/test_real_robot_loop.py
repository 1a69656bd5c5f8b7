"""The README's real-robot loop, end to end, with project-written data standing in for the rig:
D0 recorded in LeRobot format → import → train π0 → study create / suggest → record Dθ at the
suggested pose → import → fine-tune on D0 ∪ Dθ → evaluate on the rig → observe per view → best."""

import json
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from lerobot_rig import rig_episodes_from, write_rig_folder


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "vantage.cli.main", *args], capture_output=True, text=True)


def vantage(*args: str) -> str:
    result = run(*args)
    assert result.returncode == 0, (args, result.stderr)
    return result.stdout


@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
def test_the_real_robot_loop_from_lerobot_folders(lift_default: Path, lift_view: Path, tmp_path: Path):
    # the rig's recorder wrote D0 at the default pose, in LeRobot v3.0
    rig_d0 = write_rig_folder(tmp_path / "rig_d0", rig_episodes_from(lift_default))
    d0 = tmp_path / "d0.hdf5"
    vantage("dataset", "import", str(rig_d0), "--out", str(d0), "--camera", "front", "--size", "48")
    pi0 = tmp_path / "pi0"
    vantage("train", "--policy", "bc", "--preset", "tiny", "--dataset", str(d0), "--out", str(pi0), "--steps", "20")
    assert json.loads((pi0 / "policy.json").read_text())["spec"]["low_dim"] == [["state", 9]]
    in_sim = run("evaluate", "--policy", str(pi0), "--task", "Lift", "--views", "0,0", "--rollouts", "1",
                 "--size", "48")  # fmt: skip
    lines = in_sim.stderr.strip().splitlines()
    assert in_sim.returncode == 2 and "the simulator does not give" in lines[-1], in_sim.stderr
    assert sum("error" in line for line in lines) == 1  # one line, no traceback

    store = tmp_path / "rig.db"
    vantage("study", "create", "--store", str(store), "--task", "Lift", "--q", "1", "--init", "1",
            "--objective-views", "0,0;30,15", "--seed", "0")  # fmt: skip
    suggestion = json.loads(vantage("study", "suggest", "--store", str(store), "--json"))[0]
    assert set(suggestion["camera"]) == {"pos", "quat_wxyz"}

    # the camera goes to the suggested pose and the rig records Dθ there
    rig_dt = write_rig_folder(tmp_path / "rig_dt", rig_episodes_from(lift_view))
    dt = tmp_path / "dt.hdf5"
    vantage("dataset", "import", str(rig_dt), "--out", str(dt), "--camera", "front", "--size", "48")
    ft = tmp_path / "ft"
    out = vantage("finetune", "--base", str(pi0), "--dataset", str(d0), "--dataset", str(dt), "--out", str(ft),
                  "--steps", "10")  # fmt: skip
    assert "D0" in out  # the forgetting check against π0 is reported
    meta = json.loads((ft / "policy.json").read_text())
    assert meta["base"] is not None and meta["spec"]["low_dim"] == [["state", 9]]

    # the lab evaluates the fine-tune from the two objective views on the rig and reports per view
    results = tmp_path / "per_view.json"
    results.write_text(json.dumps([{"id": suggestion["id"], "per_view": [
        {"view": [0, 0], "successes": 3, "trials": 4}, {"view": [30, 15], "successes": 1, "trials": 4}]}]))  # fmt: skip
    vantage("study", "observe", "--store", str(store), "--from", str(results))
    best = json.loads(vantage("study", "best", "--store", str(store), "--json"))
    assert best["id"] == suggestion["id"] and best["view"] == suggestion["view"]
    assert best["estimate"] == 0.5 and best["rule"] == "best_observed"
    with h5py.File(dt) as f:
        assert "states" not in f["data/demo_0"]  # nothing from the simulator was needed
