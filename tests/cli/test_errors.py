"""Errors fit their caller: the library names the setting, the CLI names its flag."""

import pytest

from vantage.cli.main import main
from vantage.errors import SettingError
from vantage.evaluation import EvaluationProtocol, ExpertPolicy, PlacementNoise, evaluate
from vantage.viewpoints import Viewpoint


def test_the_library_names_the_setting_and_the_cli_its_flag(tmp_path, capsys):
    with pytest.raises(SettingError, match=r"^rollouts = 0: give at least 1$"):
        evaluate(ExpertPolicy("Lift"), [Viewpoint(0, 0)], EvaluationProtocol("Lift", rollouts=0), progress=False)
    with pytest.raises(SettingError, match=r"^noise_deg = -1\.0: give a non-negative"):
        PlacementNoise(-1.0)
    expert = ["evaluate", "--policy", "expert", "--task", "Lift", "--views", "0,0"]
    cases = [
        ([*expert, "--rollouts", "0"], "--rollouts 0: give at least 1"),
        ([*expert, "--noise-deg", "-2"], "--noise-deg -2.0: give"),
        (["demos", "--task", "Lift", "--episodes", "2", "--action-noise", "1.5", "--out", str(tmp_path / "d.hdf5")],
         "--action-noise 1.5: give a σ between 0 and 1"),
    ]  # fmt: skip
    for argv, said in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err == [f"vantage: error: {err[0].removeprefix('vantage: error: ')}"] and said in err[0], err
    assert not (tmp_path / "d.hdf5").exists()


def test_a_library_setting_error_is_named_as_the_callers_flag(lift_default, tmp_path, capsys) -> None:
    """The library says ``device = tpu``; `vantage train` names its flag, with the fix, in one line."""
    from vantage.cli.main import main

    code = main(["train", "--policy", "bc", "--preset", "tiny", "--dataset", str(lift_default), "--out",
                 str(tmp_path / "pi0"), "--device", "tpu"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and err == ["vantage: error: --device tpu: use cpu, cuda or auto"]
