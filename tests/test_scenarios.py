"""Every scenario in the library is a HIL test: it runs through the whole bench on a virtual CAN bus and
meets its pass criteria."""

import pytest

from hil.runner import run_scenario
from hil.scenario import load_scenario
from tests.conftest import LIBRARY


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(LIBRARY))
def test_scenario_passes_on_virtual_bus(name, tmp_path, fmu_path):
    result = run_scenario(load_scenario(LIBRARY[name]), tmp_path, source=LIBRARY[name])
    assert result.summary["passed"], result.summary["failures"]
    assert result.summary["frames_logged"] == result.summary["frames_sent"]
