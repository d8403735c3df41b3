from pathlib import Path

import pytest

from hil.fmu_build import build_fmu

PAPER_BETA = (0.64278761, 0.44227597, 0.44227597, 0.44227597)
PAPER_OMEGA = (0.01, 0.005, 0.001)
PAPER_I0 = ((87.212, -0.2237, -0.2237), (-0.2237, 86.067, -0.2237), (-0.2237, -0.2237, 114.562))


@pytest.fixture(scope="session")
def fmu_path() -> Path:
    return build_fmu()


def paper_initial_state() -> dict[str, float]:
    names = ["beta0_init", "beta_init[1]", "beta_init[2]", "beta_init[3]"]
    state = dict(zip(names, PAPER_BETA))
    state.update({f"omega_init[{i + 1}]": w for i, w in enumerate(PAPER_OMEGA)})
    return state
