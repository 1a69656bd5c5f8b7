"""``key=value`` options: values read as YAML, a pair without ``=`` refused in one line."""

import pytest

from vantage.cli.pairs import key_values
from vantage.errors import VantageError


def test_values_are_read_as_yaml_with_exponents_as_floats():
    values = key_values(["temporal_ensemble=false", "learning_rate=1e-3", "layers=[64, 128]", "name=ddim"], "--x")
    assert values == {"temporal_ensemble": False, "learning_rate": 1e-3, "layers": [64, 128], "name": "ddim"}
    assert isinstance(values["learning_rate"], float)


@pytest.mark.parametrize("pair", ["temporal_ensemble", "=false"])
def test_a_pair_without_a_key_and_an_equals_sign_names_the_option(pair):
    with pytest.raises(VantageError, match=f"--acting '{pair}': write it as key=value"):
        key_values([pair], "--acting")
