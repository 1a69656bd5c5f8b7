"""experiments/run.py: every experiment is a folder with its config and README, and the one entry point builds
each one's command from its config, checked by the script's own argument parser."""

from __future__ import annotations

import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = ROOT / "experiments"
#: folders that were there before the entry point and run their own way (their README says how)
OWN_WAY = {"plans_lift_act", "plans_lift_bc", "rollout_allocation"}


def run(*args: str, entry: Path = EXPERIMENTS / "run.py") -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(entry), *args], cwd=ROOT, capture_output=True, text=True, timeout=300, check=False
    )


def experiments() -> list[Path]:
    return sorted(p for p in EXPERIMENTS.iterdir() if p.is_dir() and not p.name.startswith(("_", ".")))


def test_every_experiment_has_its_config_script_and_readme() -> None:
    folders = [p for p in experiments() if not (p.name in OWN_WAY and not (p / "experiment.yaml").exists())]
    assert len(folders) >= 16
    for folder in folders:
        assert (folder / "README.md").is_file(), folder.name
        spec = yaml.safe_load((folder / "experiment.yaml").read_text())
        assert spec.get("description"), folder.name
        if "script" in spec:
            assert (folder / spec["script"]).is_file(), folder.name
        else:
            assert (folder / spec["run"]).is_file() or (ROOT / spec["run"]).is_file(), folder.name
        assert f"experiments/run.py {folder.name}" in (folder / "README.md").read_text(), folder.name


def test_benchmarks_hold_no_experiment_and_no_page_names_one_there() -> None:
    moved = sorted(script.name for script in EXPERIMENTS.glob("*/*.py"))
    assert "finetune.py" in moved and "per_view_landscapes.py" in moved
    pages = [ROOT / "README.md", ROOT / "mkdocs.yml", *ROOT.glob("docs/**/*.md"), *ROOT.glob("configs/*.yaml")]
    for name in moved:
        assert not (ROOT / "benchmarks" / name).exists(), name
        assert [page for page in pages if f"benchmarks/{name}" in page.read_text()] == [], name


def test_a_script_experiment_runs_its_script_with_its_settings_and_variant() -> None:
    result = run("table1", "--variant", "can", "--dry-run")
    assert result.returncode == 0, result.stderr
    python, command = result.stdout.strip().split(" ", 1)
    assert Path(python).name.startswith("python")
    assert command == "experiments/table1/table1.py --config configs/can_cpu_table1.yaml --out runs/can_cpu_table1"


def test_set_changes_a_setting_true_is_a_flag_and_a_repeated_key_is_a_list() -> None:
    result = run("finetune", "--set", "workers=1", "--set", "probe=true", "--set", "rollouts=null", "--dry-run")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("experiments/finetune/finetune.py --base-rollouts 50 --workers 1 --probe")
    twice = run("scene_design", "--variant", "summary", "--set", "policy=a=x", "--set", "policy=b=y", "--dry-run")
    assert twice.returncode == 0, twice.stderr
    assert twice.stdout.startswith("MUJOCO_GL=egl OMP_NUM_THREADS=1 ")
    assert twice.stdout.strip().endswith("scene_design.py --policy a=x --policy b=y --summary")


@pytest.fixture
def copied(tmp_path: Path) -> Path:
    """The entry point in a repository of its own, whose one experiment is a run config in its folder."""
    (tmp_path / "experiments" / "demo").mkdir(parents=True)
    shutil.copy(EXPERIMENTS / "run.py", tmp_path / "experiments" / "run.py")
    (tmp_path / "experiments" / "demo" / "experiment.yaml").write_text(
        "description: d\nrun: demo.yaml\nsettings: {workers: 2}\n"
    )
    (tmp_path / "experiments" / "demo" / "demo.yaml").write_text("name: demo\n")
    return tmp_path / "experiments" / "run.py"


def test_a_run_config_experiment_is_vantage_run_in_its_own_run_folder(copied: Path) -> None:
    result = run("demo", "--dry-run", entry=copied)
    assert result.returncode == 0, result.stderr
    vantage, command = result.stdout.strip().split(" ", 1)
    assert Path(vantage).name == "vantage"
    assert command == "run experiments/demo/demo.yaml --out runs/demo --resume --workers 2"
    refused = run("demo", "--set", "bogus=1", "--dry-run", entry=copied)
    assert refused.returncode == 2 and refused.stdout == ""
    assert len(refused.stderr.strip().splitlines()) == 1 and "bogus" in refused.stderr


@pytest.mark.parametrize(
    "args",
    [
        ["no_such_experiment"],
        ["_shared"],
        ["../experiments/finetune"],
        ["finetune", "--set", "bogus=1"],  # the script's parser has no --bogus
        ["finetune", "--set", "roll=5"],  # argparse would take --roll for --rollouts: refused all the same
        ["finetune", "--variant", "no_such_variant"],
        ["finetune", "--set", "rollouts"],
    ],
)
def test_bad_input_is_one_line_and_exit_2(args: list[str]) -> None:
    result = run(*args, "--dry-run")
    assert result.returncode == 2
    assert result.stdout == ""
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr


def test_every_experiment_and_variant_is_read_by_its_script() -> None:
    """Each config's command (every variant too) passes its script's parser: the whole set in one process."""
    code = textwrap.dedent(
        """
        import sys
        from pathlib import Path
        import yaml
        sys.path.insert(0, "experiments")
        import run
        for path in sorted(Path("experiments").glob("*/experiment.yaml")):
            variants = yaml.safe_load(path.read_text()).get("variants") or {}
            for variant in [None, *variants]:
                run.main([path.parent.name, "--dry-run", *(["--variant", variant] if variant else [])])
        """
    )
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    expected = sum(
        1 + len(yaml.safe_load(path.read_text()).get("variants") or {})
        for path in EXPERIMENTS.glob("*/experiment.yaml")
    )
    assert len(result.stdout.strip().splitlines()) == expected
