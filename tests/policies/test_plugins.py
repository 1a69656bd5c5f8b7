"""Policy families and strategies from other packages (entry-point groups ``vantage.policies`` and
``vantage.strategies``): a plugin installed with
pip into a temporary folder appears in `vantage train`, in run configs and in the contract test; a
broken plugin is reported in one line and the built-in families go on working."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

PLUGINS = Path(__file__).resolve().parents[1] / "plugins"
TESTS = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """Both test plugins, installed by pip (no index, no build isolation) into a folder of their own."""
    target, sources = tmp_path_factory.mktemp("plugins"), tmp_path_factory.mktemp("plugin_sources")
    for name in ("vantage-toy-policy", "vantage-broken-policy"):  # built from copies: the tree stays clean
        shutil.copytree(PLUGINS / name, sources / name)
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "--disable-pip-version-check",
            "--target",
            str(target),
            str(sources / "vantage-toy-policy"),
            str(sources / "vantage-broken-policy"),
        ],
        check=True,
        capture_output=True,
    )
    return target


def run(args: list[str], site: Path | None, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if site is not None:
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(site), env.get("PYTHONPATH", "")) if p)
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env, cwd=cwd)


def vantage(*args: str, site: Path | None) -> subprocess.CompletedProcess:
    return run(["-m", "vantage.cli.main", *args], site)


@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
def test_an_installed_plugin_trains_finetunes_and_validates_in_configs(site, lift_default, lift_view, tmp_path):
    pi0 = tmp_path / "pi0"
    trained = vantage("train", "--policy", "toy_mlp", "--preset", "tiny", "--dataset", str(lift_default), "--out",
                      str(pi0), "--steps", "10", site=site)  # fmt: skip
    assert trained.returncode == 0 and "toy_mlp (tiny)" in trained.stdout, trained.stderr
    assert json.loads((pi0 / "policy.json").read_text())["family"] == "toy_mlp"
    tuned = vantage("finetune", "--base", str(pi0), "--dataset", str(lift_default), "--dataset", str(lift_view),
                    "--out", str(tmp_path / "ft"), "--steps", "5", site=site)  # fmt: skip
    assert tuned.returncode == 0, tuned.stderr
    config = tmp_path / "run.yaml"
    config.write_text("name: plugin\npolicy: {family: toy_mlp, preset: tiny, overrides: {hidden: 8}}\n")
    assert vantage("run", str(config), "--check", site=site).returncode == 0
    typo = tmp_path / "typo.yaml"
    typo.write_text("name: plugin\npolicy: {family: toy_mlp, preset: tiny, overrides: {hiden: 8}}\n")
    checked = vantage("run", str(typo), "--check", site=site)
    assert checked.returncode == 2 and "hiden" in checked.stderr  # the plugin's config is locked too
    without = vantage("run", str(config), "--check", site=None)  # not installed: not a family
    assert without.returncode == 2 and "unknown policy family 'toy_mlp'" in without.stderr


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
def test_a_broken_plugin_is_one_line_and_the_built_in_families_still_work(site, lift_default, tmp_path):
    listed = run(["-c", "from vantage.policies import family_names; print(','.join(family_names()))"], site)
    assert listed.returncode == 0 and listed.stdout.strip().endswith(",act,toy_mlp"), listed.stderr
    warning = listed.stderr.strip().splitlines()
    assert len(warning) == 1 and "vantage-broken-policy" in warning[0] and "built-in families still work" in warning[0]
    built_in = vantage("train", "--policy", "bc", "--preset", "tiny", "--dataset", str(lift_default), "--out",
                       str(tmp_path / "bc"), "--steps", "3", site=site)  # fmt: skip
    assert built_in.returncode == 0, built_in.stderr
    asked = vantage("train", "--policy", "broken", "--dataset", str(lift_default), "--out", str(tmp_path / "b"),
                    site=site)  # fmt: skip
    lines = asked.stderr.strip().splitlines()
    assert asked.returncode == 2 and len(lines) == 1, asked.stderr
    assert "package vantage-broken-policy failed to load (ModuleNotFoundError" in lines[0]
    assert not (tmp_path / "b").exists()


@pytest.mark.e2e  # 10 s or more: make test-e2e and CI run it, make test leaves it out
def test_the_contract_test_takes_the_plugin_without_being_edited(site):
    """The registry's contract test, run as it is with the plugin installed, checks the plugin too."""
    contract = ["-m", "pytest", "-q", "-p", "no:cacheprovider", "-k", "toy_mlp", "-m", "not long",
                str(TESTS / "policies" / "test_contract.py")]  # fmt: skip
    collected = run([*contract, "--collect-only"], site, cwd=TESTS.parent)
    cases = [line for line in collected.stdout.splitlines() if "[toy_mlp]" in line]
    assert len(cases) >= 6, collected.stdout[-2000:]  # every contract test parametrized over the registry
    result = run(contract, site, cwd=TESTS.parent)
    assert result.returncode == 0, result.stdout[-2000:]
    assert f"{len(cases)} passed" in result.stdout, result.stdout[-2000:]


@pytest.mark.e2e  # a minute or more: make test-e2e and CI run it, make test leaves it out
def test_an_installed_strategy_plugin_is_known_to_configs_and_studies(site, tmp_path):
    """A strategy registered through ``vantage.strategies`` is a name like any other; a broken one is a line."""
    listed = run(["-c", "from vantage.optim.strategies import strategy_names; print(','.join(strategy_names()))"],
                 site)  # fmt: skip
    assert listed.returncode == 0 and listed.stdout.strip().endswith(",vantage_cover,plan_search,toy_sweep"), (
        listed.stderr
    )
    warnings = [line for line in listed.stderr.splitlines() if "strategy plugin" in line]
    assert len(warnings) == 1 and "'broken_search'" in warnings[0] and "built-in strategies still work" in warnings[0]
    config = tmp_path / "run.yaml"
    config.write_text("name: plugin\nstudy: {strategy: toy_sweep}\n")
    assert vantage("run", str(config), "--check", site=site).returncode == 0
    without = vantage("run", str(config), "--check", site=None)
    assert without.returncode == 2 and "unknown strategy 'toy_sweep'" in without.stderr
    store = str(tmp_path / "S.db")
    created = vantage("study", "create", "--store", store, "--task", "Lift", "--strategy", "toy_sweep", "--q", "3",
                      site=site)  # fmt: skip
    assert created.returncode == 0, created.stderr
    suggested = vantage("study", "suggest", "--store", store, "--json", site=site)
    assert suggested.returncode == 0, suggested.stderr
    assert [tuple(r["view"]) for r in json.loads(suggested.stdout)] == [(-80.0, 0.0), (-40.0, 0.0), (0.0, 0.0)]
    asked = vantage("study", "create", "--store", str(tmp_path / "B.db"), "--task", "Lift", "--strategy",
                    "broken_search", site=site)  # fmt: skip
    assert asked.returncode == 2 and "package vantage-broken-policy failed to load" in asked.stderr.splitlines()[-1]
