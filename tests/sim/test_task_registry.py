"""Tasks by name: each owns its expert, a new task is one file, and a taken name or a missing expert is a line."""

import h5py
import pytest

from toy_task import PATIENT_LIFT
from vantage.data.collect import collect_demos
from vantage.errors import VantageError
from vantage.pipeline.config import config_from_dict
from vantage.sim.env import ViewpointEnv
from vantage.sim.experts import make_expert
from vantage.sim.tasks import TASKS, TaskSpec, get_task, register_task


def test_every_built_in_task_names_an_expert_that_acts_in_it() -> None:
    for name in ("Lift", "PickPlaceCan", "NutAssemblySquare"):
        with ViewpointEnv(name, seed=0) as env:
            env.reset(seed=0)
            expert = make_expert(name, env)
            assert type(expert).__name__ == get_task(name).expert.split(":")[1]
            assert expert.act({}).shape == (env.action_dim,)


def test_a_task_registered_in_one_file_records_demonstrations_and_validates_in_configs(tmp_path) -> None:
    assert get_task("PatientLift") is PATIENT_LIFT and "PatientLift" in TASKS
    lengths = {}
    for name in ("Lift", "PatientLift"):  # the same scene (seed 0), each task's own expert
        path, attempted, kept = collect_demos(name, 1, 0, tmp_path / f"{name}.hdf5", progress=False)
        assert (attempted, kept) == (1, 1)
        with h5py.File(path) as f:
            lengths[name] = len(f["data/demo_0/actions"])
    assert lengths["PatientLift"] > lengths["Lift"] + 5, lengths  # it lifted slower: its own expert acted
    assert config_from_dict({"task": "PatientLift"}).task == "PatientLift"


def test_a_taken_name_and_a_task_without_expert_are_refused_in_one_line(tmp_path) -> None:
    with pytest.raises(VantageError, match="task name 'Lift' is taken"):
        register_task(TaskSpec("Lift", "Lift", get_task("Lift").rig, horizon=10))
    register_task(TaskSpec("BareLift", "Lift", get_task("Lift").rig, horizon=10))
    with pytest.raises(VantageError, match="no scripted expert for task 'BareLift': choose one of Lift, "):
        collect_demos("BareLift", 1, 0, tmp_path / "bare.hdf5", progress=False)
    assert not (tmp_path / "bare.hdf5").exists()
