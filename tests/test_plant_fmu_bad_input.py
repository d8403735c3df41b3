"""Every bad input to the FMU gives fmi2Error and a log message naming the variable or call; nothing an
importer does wrong crashes the process."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

from hil.plant.build import unpacked
from hil.plant.plant import Plant, PlantError, logging_callbacks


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
        ({"st_rate": -1.0}, "st_rate must be non-negative"),
        ({"h_step": 0.0}, "h_step must be from 1e-06 to 1 s"),
        ({"h_step": 1e-300}, "h_step must be from 1e-06 to 1 s"),
        ({"h_step": 1e-9}, "h_step must be from 1e-06 to 1 s"),  # would take 22 s a step
        ({"beta0_init": 0.0}, "beta_init the initial quaternion must have unit norm"),
        ({"omega_init[2]": float("nan")}, "omega_init[2] must be finite"),
        ({"I0[2,1]": float("inf")}, "I0[2,1] must be finite"),
        ({"T_ext[3]": float("nan")}, "T_ext[3] must be finite"),
        ({"omega[1]": 1.0}, "omega[1] cannot be set (not an input or parameter)"),  # an output, by its name
    ],
)
def test_bad_parameters_are_refused_by_name(fmu_path, parameters, named):
    with pytest.raises(PlantError, match=named.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")
                       .replace(")", r"\)")):
        Plant(fmu_path, parameters)


def test_nan_input_during_stepping_is_refused(fmu_path):
    with Plant(fmu_path) as plant:
        with pytest.raises(PlantError, match=r"V\[2\] must be finite"):
            plant.step(np.array([0.0, np.nan, 0.0]))


def test_a_state_that_stops_being_finite_is_an_error_naming_it(fmu_path):
    with Plant(fmu_path) as plant:
        with pytest.raises(PlantError, match=r"fmi2DoStep: \w+(\[\d\])? is no longer finite after the step from t = 0"):
            plant.step(np.zeros(3), np.array([1e308, 0.0, 0.0]))


def test_a_communication_step_too_long_for_the_solver_is_refused_with_the_reason(fmu_path):
    with Plant(fmu_path, step=1e9) as plant:
        with pytest.raises(PlantError, match="communicationStepSize 1e.09 s would take 1e.12 sub-steps of h_step = "
                                             "0.001 s, more than the 100000 allowed"):
            plant.step(np.zeros(3))


def test_parameters_cannot_change_after_initialisation(fmu_path):
    with Plant(fmu_path) as plant:
        with pytest.raises(PlantError, match="R cannot be set after initialization"):
            plant.set_real("R", 3.0)


@pytest.fixture
def raw_fmu(fmu_path):
    """An FMU2Slave with a logger that keeps what the FMU said, for call-sequence tests."""
    unzipdir = unpacked(fmu_path)
    md = read_model_description(str(unzipdir))
    messages: list[str] = []
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir), modelIdentifier="Spacecraft")
    fmu.instantiate(callbacks=logging_callbacks(messages.append))
    yield fmu, messages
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


def test_null_arrays_a_second_free_and_calls_on_a_freed_instance_do_not_crash(fmu_path):
    """Run in a process of its own: a crash there fails this test instead of ending the test run."""
    script = textwrap.dedent(f"""
        import ctypes
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave, fmi2Error
        from hil.plant.build import unpacked
        from hil.plant.plant import logging_callbacks

        unzipdir = unpacked(open({str(fmu_path)!r}, "rb").read())
        md = read_model_description(str(unzipdir))
        said = []
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir), modelIdentifier="Spacecraft")
        fmu.instantiate(callbacks=logging_callbacks(said.append))
        c, raw = fmu.component, fmu.dll  # the library's own functions, not fmpy's raising wrappers
        statuses = [getattr(raw, f)(c, None, 3, None) for f in ("fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean",
                                                                "fmi2SetReal", "fmi2SetInteger", "fmi2GetString")]
        assert statuses == [fmi2Error] * 6, statuses
        assert all("a NULL array for 3 values" in s for s in said[-6:]), said
        raw.fmi2FreeInstance(c)
        raw.fmi2FreeInstance(c)  # a second free: nothing happens
        assert raw.fmi2DoStep(c, 0.0, 0.1, 1) == fmi2Error  # a freed instance is refused, not touched
        raw.fmi2FreeInstance(None)
        print("survived")
    """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and "survived" in run.stdout, run.stderr
