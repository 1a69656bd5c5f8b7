import pytest
import torch


@pytest.fixture(autouse=True, scope="session")
def _one_torch_thread():
    """Small GP problems run fastest on one thread, and the CI machine is shared (docs/benchmarks/optimizer.md)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture
def cli(capsys):
    """Run ``vantage ARGS…`` in-process; its standard output (it must exit 0)."""
    from vantage.cli.main import main

    def run(*args: str) -> str:
        assert main(list(args)) == 0
        return capsys.readouterr().out

    return run
