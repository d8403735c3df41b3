"""Every scenario in the library is a HIL test: it runs through the whole bench on a virtual CAN bus and
meets its pass criteria."""

import pytest

from hil.running.runner import run_scenario
from hil.scenario.library import load_scenario
from tests.support.bench import LIBRARY


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(LIBRARY))
def test_scenario_passes_on_virtual_bus(name, tmp_path, fmu_path):
    result = run_scenario(load_scenario(LIBRARY[name]), tmp_path, source=LIBRARY[name])
    assert result.summary["passed"], result.summary["failures"]
    assert result.summary["frames_logged"] == result.summary["frames_sent"]
    crash = load_scenario(LIBRARY[name]).faults.autopilot_crash_at
    if crash is not None:  # the injected crash is in the summary, apart from an unplanned death
        assert result.summary["autopilot_crashed_at_s"] == pytest.approx(crash, abs=0.11)
        assert result.summary["autopilot_died"] is None
