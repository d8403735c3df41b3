"""Every bad input to the FMU gives fmi2Error and a log message naming the variable or call."""

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from hil.plant.plant import Plant, PlantError


@pytest.mark.parametrize(
    ("parameters", "named"),
    [
        ({"R": 0.0}, "R must be positive"),
        ({"k_m": -0.01}, "k_m must be positive"),
        ({"i_max": 0.0}, "i_max must be positive"),
        ({"IA[2]": 0.0}, "IA[2] must be positive"),
        ({"I0[1,2]": 0.5}, "I0 must be symmetric: I0[1,2]"),
        ({"I0[3,3]": -1.0}, "I0 must be positive definite"),
        ({"IA[1]": 90.0}, "IA leaves I0 - IA not positive definite"),
        ({"friction_viscous": -1e-3}, "friction_viscous must be non-negative"),
        ({"st_noise": -1.0}, "st_noise must be non-negative"),
        ({"h_step": 0.0}, "h_step must be positive"),
        ({"beta0_init": 0.0}, "beta_init the initial quaternion must have unit norm"),
        ({"omega_init[2]": float("nan")}, "omega_init[2] must be finite"),
        ({"I0[2,1]": float("inf")}, "I0[2,1] must be finite"),
        ({"T_ext[3]": float("nan")}, "T_ext[3] must be finite"),
    ],
)
def test_bad_parameters_are_refused_by_name(fmu_path, parameters, named):
    with pytest.raises(PlantError, match=named.replace("[", r"\[").replace("]", r"\]")):
        Plant(fmu_path, parameters)


def test_nan_input_during_stepping_is_refused(fmu_path):
    with Plant(fmu_path) as plant:
        with pytest.raises(PlantError, match=r"V\[2\] must be finite"):
            plant.step(np.array([0.0, np.nan, 0.0]))


def test_parameters_cannot_change_after_initialisation(fmu_path):
    with Plant(fmu_path) as plant:
        with pytest.raises(PlantError, match="R cannot be set after initialization"):
            plant.set_real("R", 3.0)


@pytest.fixture
def raw_fmu(fmu_path, tmp_path):
    """An FMU2Slave with a logger that keeps what the FMU said, for call-sequence tests."""
    md = read_model_description(str(fmu_path))
    unzipdir = extract(str(fmu_path), unzipdir=str(tmp_path / "unzipped"))
    plant = Plant.__new__(Plant)
    plant.messages = []
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="Spacecraft")
    fmu.instantiate(callbacks=Plant._logging_callbacks(plant))
    yield fmu, plant.messages
    fmu.freeInstance()


def test_do_step_before_initialisation_is_an_illegal_sequence(raw_fmu):
    fmu, messages = raw_fmu
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, 0.1)
    assert "fmi2DoStep: illegal call sequence" in messages[-1]


def test_exit_initialisation_without_enter_is_illegal(raw_fmu):
    fmu, messages = raw_fmu
    fmu.setupExperiment(startTime=0.0)
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    assert "fmi2ExitInitializationMode: illegal call sequence" in messages[-1]


def test_unexpected_communication_point_is_refused(raw_fmu):
    fmu, messages = raw_fmu
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 0.1)
    with pytest.raises(FMICallException):
        fmu.doStep(0.3, 0.1)
    assert "currentCommunicationPoint 0.29999999999999999 is not the expected 0.10000000000000001" in messages[-1]


def test_unknown_value_reference_is_refused(raw_fmu):
    fmu, messages = raw_fmu
    with pytest.raises(FMICallException):
        fmu.getReal([9999])
    assert "unknown value reference 9999" in messages[-1]
