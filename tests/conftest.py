from pathlib import Path

import pytest

from hil.plant.build import build_fmu
from tests.reference_plant import PAPER_BETA, PAPER_OMEGA


@pytest.fixture(scope="session")
def fmu_path() -> Path:
    return build_fmu()


def paper_initial_state() -> dict[str, float]:
    names = ["beta0_init", "beta_init[1]", "beta_init[2]", "beta_init[3]"]
    state = dict(zip(names, PAPER_BETA))
    state.update({f"omega_init[{i + 1}]": w for i, w in enumerate(PAPER_OMEGA)})
    return state
