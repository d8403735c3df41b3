"""The regulator gains the flight software is loaded with (hil.flight.gains): computed on the ground by
the firmware's own regulator_gain and kept in the bench's cache to the bit; a damaged cache is computed
again, never trusted; with the gains kept, the flight software's configuration imports no scipy."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from firmware_model.regulator import loaded_gain, regulator_gain
from hil.flight.config import autopilot_config, firmware_record
from hil.flight.gains import CACHE_FILE, ground_gains
from tests.support.bench import ROOT


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HIL_CACHE_DIR", str(tmp_path))
    return tmp_path / CACHE_FILE


def test_kept_gains_are_the_firmwares_own_to_the_bit(cache):
    computed = ground_gains(0.1, (0.3, 1.0))
    assert cache.exists()
    kept = ground_gains(0.1, (0.3, 1.0))
    for bandwidth in (0.3, 1.0):
        assert np.array_equal(computed[bandwidth], regulator_gain(0.1, bandwidth))
        assert np.array_equal(kept[bandwidth], computed[bandwidth]) and kept[bandwidth].shape == (1, 2)
    assert len(json.loads(cache.read_text())) == 2
    ground_gains(0.05, (0.3,))  # another period is another gain, kept beside the others
    assert len(json.loads(cache.read_text())) == 3


@pytest.mark.parametrize("damage", ["not json", "[1, 2]", "bad hexes", "one float"])
def test_a_damaged_cache_is_computed_again_and_repaired(cache, damage):
    ground_gains(0.1, (0.3,))
    kept = json.loads(cache.read_text())
    (key,) = kept
    text = {"not json": "{", "[1, 2]": "[1, 2]", "bad hexes": json.dumps({key: ["x", "y"]}),
            "one float": json.dumps({key: [kept[key][0]]})}[damage]
    cache.write_text(text)
    assert np.array_equal(ground_gains(0.1, (0.3,))[0.3], regulator_gain(0.1, 0.3))
    assert json.loads(cache.read_text()) == kept


def test_the_flight_software_is_loaded_with_its_gains_and_the_log_says_which(cache, paper):
    config = autopilot_config(paper)
    assert set(config.regulator_gains) == {(paper.period, config.regulator_bandwidth),
                                           (paper.period, config.hold_bandwidth)}
    record = firmware_record(paper)
    assert record["regulator_gain[1.0]"] == repr(regulator_gain(paper.period, 1.0)[0].tolist())


def test_a_configuration_at_another_period_is_not_flown_with_the_first_periods_gains(cache, paper):
    """The gains are the period's: a configuration replaced with another period (as a retarget replaces
    the target) has its gains computed for that period, not those loaded for the first."""
    config = dataclasses.replace(autopilot_config(paper), period=paper.period / 2)
    for bandwidth in (config.regulator_bandwidth, config.hold_bandwidth):
        assert np.array_equal(loaded_gain(config.regulator_gains, config.period, bandwidth),
                              regulator_gain(config.period, bandwidth))


def test_with_the_gains_kept_the_flight_configuration_imports_no_scipy(tmp_path):
    code = ("import sys\nfrom hil.flight.config import autopilot_config\n"
            "from hil.scenario.library import library, load_scenario\n"
            "autopilot_config(load_scenario(library()['vadali_junkins_100deg']))\n"
            "print('scipy' in sys.modules)")
    env = {**os.environ, "HIL_CACHE_DIR": str(tmp_path)}
    first, second = (subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                                    cwd=ROOT, env=env).stdout.strip() for _ in range(2))
    assert (first, second) == ("True", "False")
