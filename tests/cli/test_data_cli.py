"""`vantage demos`, `vantage render`, `vantage dataset …` as a user runs them."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import pytest

from cli_runs import assert_one_line_error, vantage


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "demos.hdf5"
    result = vantage("demos", "--task", "Lift", "--episodes", "2", "--seed", "3", "--out", str(out), check=True)
    assert "2 of 2 episodes kept" in result.stdout
    return out


@pytest.mark.e2e  # 28 s or more on 2 cores: make test-e2e and CI run it, make test leaves it out
def test_demos_render_merge_info(demos: Path):
    folder = demos.parent

    def render(view: str, name: str) -> subprocess.CompletedProcess:
        return vantage("render", "--dataset", str(demos), "--view", view, "--out", str(folder / name), "--size", "32")

    first = render("-30,15", "v.hdf5")
    assert first.returncode == 0 and first.stdout.startswith("wrote"), first.stderr
    assert render("-30,15", "v.hdf5").stdout.startswith("found existing")
    assert render("0,0", "d0.hdf5").returncode == 0
    merged = folder / "merged.hdf5"
    vantage("dataset", "merge", str(folder / "d0.hdf5"), str(folder / "v.hdf5"), "--out", str(merged), check=True)
    summary = json.loads(vantage("dataset", "info", str(merged), "--json", check=True).stdout)
    assert summary["task"] == "Lift" and summary["demos"] == 4
    assert summary["views"] == [[0.0, 0.0], [-30.0, 15.0]]
    assert summary["obs"]["agentview_image"] == [32, 32, 3]
    assert len(summary["cameras"]) == 4 and len({json.dumps(c) for c in summary["cameras"]}) == 2
    text = vantage("dataset", "info", str(demos), check=True).stdout
    assert "kept 2 of 2 attempted" in text and "none rendered" in text and "cameras   none recorded" in text


@pytest.mark.e2e  # 20 s or more on 2 cores: make test-e2e and CI run it, make test leaves it out
def test_render_with_a_camera_per_demo(demos: Path):
    out = demos.parent / "stair.hdf5"
    args = ("render", "--dataset", str(demos), "--cameras", "stair", "--views-per-demo", "2", "--seed", "1",
            "--out", str(out), "--size", "32")  # fmt: skip
    result = vantage(*args, check=True)
    assert result.stdout.startswith("wrote") and "4 demos" in result.stdout and "stair cameras" in result.stdout
    assert vantage(*args).stdout.startswith("found existing")
    text = vantage("dataset", "info", str(out), check=True).stdout
    # stair order with 2 cameras: the second demo keeps one camera of the first and moves the other
    assert "cameras   4 of 4 demos, 3 distinct (fovy 45°, 32x32); stair plan, seed 1" in text
    assert "scenery   fixed" in text
    bad = vantage("render", "--dataset", str(demos), "--cameras", "uniform", "--views-per-demo", "0", "--out",
                  str(demos.parent / "bad.hdf5"))  # fmt: skip
    assert_one_line_error(bad, "--views-per-demo 0: give at least 1")


@pytest.mark.e2e  # two renders through the CLI (10 s or more): make test-e2e and CI run it
def test_render_in_randomized_scenery_and_along_a_path(demos: Path):
    looks = demos.parent / "looks.hdf5"
    args = ("render", "--dataset", str(demos), "--cameras", "uniform", "--seed", "1", "--out", str(looks), "--size",
            "32", "--scenery", "randomized", "--scenery-seed", "4")  # fmt: skip
    assert vantage(*args, check=True).stdout.startswith("wrote")
    assert "scenery   randomized (seed 4)" in vantage("dataset", "info", str(looks), check=True).stdout
    moving = demos.parent / "moving.hdf5"
    result = vantage("render", "--dataset", str(demos), "--path", "0.1,0.2@30,0", "--out", str(moving), "--size", "32",
                     check=True)  # fmt: skip
    assert "2 demos," in result.stdout and "from a camera moving 0.1,0.2@30,0" in result.stdout
    assert "2 moving (a pose per step)" in vantage("dataset", "info", str(moving), check=True).stdout


def test_dataset_info_reads_the_file_once(demos: Path, monkeypatch, capsys):
    import argparse

    from vantage.cli.data import run_info

    opened: list[str] = []
    real = h5py.File

    def counting(name, *args, **kwargs):
        opened.append(str(name))
        return real(name, *args, **kwargs)

    monkeypatch.setattr(h5py, "File", counting)
    assert run_info(argparse.Namespace(file=str(demos), json=True)) == 0
    assert opened == [str(demos)]
    assert json.loads(capsys.readouterr().out)["demos"] == 2


def test_bad_datasets_give_one_line_and_exit_2(demos: Path, tmp_path: Path):
    missing_key = tmp_path / "missing.hdf5"
    with h5py.File(demos) as src, h5py.File(missing_key, "w") as dst:
        src.copy(src["data"], dst, name="data")
        del dst["data/demo_1/actions"]
    assert_one_line_error(vantage("dataset", "info", str(missing_key)), "has no 'actions'")

    corrupt = tmp_path / "corrupt.hdf5"
    corrupt.write_bytes(demos.read_bytes()[:4096])
    assert_one_line_error(vantage("dataset", "info", str(corrupt)), "truncated or corrupt")

    not_hdf5 = tmp_path / "notes.hdf5"
    not_hdf5.write_text("hello")
    out = tmp_path / "out.hdf5"
    assert_one_line_error(vantage("render", "--dataset", str(not_hdf5), "--view", "0,0", "--out", str(out)), "HDF5")
    assert_one_line_error(vantage("render", "--dataset", str(demos), "--view", "0,99", "--out", str(out)), "outside")
    assert_one_line_error(vantage("dataset", "info", str(tmp_path / "nope.hdf5")), "no such file")
    assert not out.exists()


def test_an_interrupted_demos_run_leaves_no_complete_looking_file(tmp_path: Path):
    out = tmp_path / "demos.hdf5"
    cmd = [sys.executable, "-m", "vantage.cli.main", "demos", "--task", "PickPlaceCan", "--episodes", "50"]
    proc = subprocess.Popen(
        [*cmd, "--out", str(out)],
        stderr=subprocess.PIPE,
        env=os.environ.copy(),
        # a shell's background job (e.g. CI started with `&`) ignores SIGINT, and Python keeps an inherited
        # SIG_IGN: give the child the default disposition so that Ctrl-C reaches it as it would a user's run
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    # Drain stderr in raw chunks on a thread: the progress bar redraws with "\r", never "\n", so a line
    # reader would wait for the end of the run, and an undrained pipe would block the child.
    chunks: list[bytes] = []

    def drain() -> None:
        while chunk := os.read(proc.stderr.fileno(), 4096):
            chunks.append(chunk)

    reader = threading.Thread(target=drain)
    reader.start()
    deadline = time.monotonic() + 180
    while b"demos PickPlaceCan" not in b"".join(chunks):  # recording has started: the bar is drawn
        assert proc.poll() is None and time.monotonic() < deadline, b"".join(chunks).decode()[-2000:]
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    proc.wait(timeout=180)
    reader.join(timeout=60)
    assert proc.returncode != 0
    assert not out.exists()
    assert [p for p in tmp_path.iterdir() if p.suffix == ".hdf5"] == []
