"""Shared fixtures: the built FMU and the paper's scenario (what else the tests share is in tests.support);
the hypothesis profiles."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import settings

from hil.plant.build import build_fmu
from hil.scenario.library import load_scenario
from hil.scenario.schema import Scenario
from tests.support.bench import PAPER_FILE

# property-based tests: 60 examples each in CI; `--hypothesis-profile=campaign` for the runs made by hand. No
# deadline: an example's wall-clock time is the machine's load, not a property (a loaded machine failed one)
settings.register_profile("ci", max_examples=60, deadline=None)
settings.register_profile("campaign", max_examples=2000, deadline=None)
settings.load_profile("ci")


@pytest.fixture(scope="session")
def fmu_path() -> Path:
    return build_fmu()


@pytest.fixture(scope="session")
def paper_3s(tmp_path_factory, fmu_path) -> Path:
    """The first 3 s of the paper's slew, flown once for the tests that only read a finished run (it fails
    its terminal criteria, as 3 s of a 100 s slew should)."""
    from hil.cli import main

    out = tmp_path_factory.mktemp("paper_3s") / "run"
    assert main(["run", str(PAPER_FILE), "--duration", "3", "--out", str(out)]) == 1
    return out


@pytest.fixture
def paper() -> Scenario:
    return load_scenario(PAPER_FILE)
