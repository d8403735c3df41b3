"""The FMI 3.0 co-simulation build of the plant: the same model_do_step behind fmi3.c, its description
written from the FMI 2.0 one and valid against the FMI 3.0 schema, the FMI 3.0 error semantics (illegal
sequences, NULL outputs and arrays, sizes, event mode refused), and through the whole bench the same
states bit for bit and the same frames as the FMI 2.0 FMU over the paper's case."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave

from hil.log.reader import read_run
from hil.plant.build import build_fmu, unpacked
from hil.plant.plant import Plant
from hil.reviewing.comparison import first_frame_difference
from hil.running.runner import run_scenario


@pytest.fixture(scope="module")
def fmu3():
    return build_fmu(fmi=3)


def test_the_description_is_fmi3_with_one_independent_variable_and_the_fmi2_token(fmu3, fmu_path):
    md3 = read_model_description(str(fmu3), validate=True)  # fmpy checks it against the FMI 3.0 schema
    md2 = read_model_description(str(fmu_path))
    assert md3.fmiVersion == "3.0" and md3.instantiationToken == md2.guid and md3.coSimulation is not None
    independent = [v for v in md3.modelVariables if v.causality == "independent"]
    assert [(v.name, v.valueReference, v.type) for v in independent] == [("time", 0, "Float64")]
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    assert [(v.name, v.valueReference, types[v.type], v.causality, v.start) for v in md2.modelVariables] == \
        [(v.name, v.valueReference, v.type, v.causality, v.start) for v in md3.modelVariables[1:]]
    assert [o.variable.name for o in md3.outputs] == [o.variable.name for o in md2.outputs]


@pytest.fixture
def slave(fmu3):
    """An FMU3Slave with a logger that keeps what the FMU said, for call-sequence tests."""
    unzipdir = unpacked(fmu3)
    md = read_model_description(str(unzipdir))
    messages: list[str] = []
    fmu = FMU3Slave(guid=md.instantiationToken, unzipDirectory=str(unzipdir), modelIdentifier="Spacecraft")
    fmu.instantiate(logMessage=lambda _env, _status, _category, text: messages.append(text.decode()))
    yield fmu, messages
    fmu.freeInstance()


def test_sequences_steps_and_variables_are_checked_as_fmi3_says(slave):
    fmu, messages = slave
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, 0.1)
    assert "fmi3DoStep: illegal call sequence" in messages[-1]
    fmu.reset()  # from the failed state it was left in, back to instantiated
    fmu.enterInitializationMode(startTime=0.0)
    fmu.setFloat64([1], [2.0])
    fmu.exitInitializationMode()
    assert fmu.doStep(0.0, 0.1) == (False, False, False, pytest.approx(0.1))  # no events, no early return
    assert fmu.getFloat64([0]) == [pytest.approx(0.1)]  # the independent variable
    with pytest.raises(FMICallException):
        fmu.doStep(0.3, 0.1)
    assert "currentCommunicationPoint 0.29999999999999999 is not the expected 0.10000000000000001" in messages[-1]
    for call, args, said in ((fmu.getFloat64, ([9999],), "unknown value reference 9999"),
                             (fmu.setFloat64, ([29], [1.0]), "IA[1] cannot be set after initialization"),
                             (fmu.setFloat64, ([104], [1.0]), "omega[1] cannot be set (not an input or parameter)"),
                             (fmu.getInt8, ([1],), "the model has no Int8 variables"),
                             (fmu.enterEventMode, (), "not supported by this FMU")):
        with pytest.raises(FMICallException):
            call(*args)
        assert said in messages[-1], (said, messages[-1])


def test_null_outputs_sizes_event_mode_and_freed_instances_do_not_crash(fmu3):
    """Run in a process of its own: a crash there fails this test instead of ending the test run."""
    script = textwrap.dedent(f"""
        import ctypes
        from fmpy import read_model_description
        from fmpy.fmi3 import (FMU3Slave, fmi3Error, fmi3Float64, fmi3IntermediateUpdateCallback,
                                fmi3LogMessageCallback, fmi3ValueReference)
        from hil.plant.build import unpacked

        unzipdir = unpacked(open({str(fmu3)!r}, "rb").read())
        md = read_model_description(str(unzipdir))
        said = []
        logger = fmi3LogMessageCallback(lambda env, status, category, text: said.append(text.decode()))
        fmu = FMU3Slave(guid=md.instantiationToken, unzipDirectory=str(unzipdir), modelIdentifier="Spacecraft")
        fmu.instantiate(logMessage=logger)
        c, raw = fmu.component, fmu.dll  # the library's own functions, not fmpy's raising wrappers
        raw.fmi3EnterInitializationMode(c, 0, ctypes.c_double(0.0), ctypes.c_double(0.0), 0, ctypes.c_double(0.0))
        raw.fmi3ExitInitializationMode(c)
        statuses = [getattr(raw, f)(c, None, 3, None, 3) for f in ("fmi3GetFloat64", "fmi3GetInt32", "fmi3GetBoolean",
                                                                   "fmi3SetFloat64")]
        assert statuses == [fmi3Error] * 4, statuses
        assert all("a NULL array for 3 values" in s for s in said[-4:]), said
        vr, value = (fmi3ValueReference * 1)(1), (fmi3Float64 * 2)()
        assert raw.fmi3GetFloat64(c, vr, 1, value, 2) == fmi3Error and "2 values for 1 value references" in said[-1]
        step = raw.fmi3DoStep(c, ctypes.c_double(0.0), ctypes.c_double(0.1), 0, None, None, None, None)
        assert step == fmi3Error and "a NULL output argument" in said[-1], said[-1]
        raw.fmi3FreeInstance(c)
        raw.fmi3FreeInstance(c)  # a second free: nothing happens
        assert raw.fmi3Terminate(c) == fmi3Error  # a freed instance is refused, not touched
        raw.fmi3FreeInstance(None)
        none = fmi3IntermediateUpdateCallback()
        made = raw.fmi3InstantiateCoSimulation(b"x", md.instantiationToken.encode(), b"", 0, 0, 1, 0, None, 0,
                                               None, logger, none)
        assert not made and "event mode asked for" in said[-1], said[-1]
        made = raw.fmi3InstantiateCoSimulation(b"x", b"{{not-it}}", b"", 0, 0, 0, 0, None, 0, None, logger, none)
        assert not made and "does not match" in said[-1], said[-1]
        print("survived")
    """)
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and "survived" in run.stdout, run.stdout + run.stderr


def test_the_plant_reads_the_same_through_either_version(fmu3, fmu_path):
    with Plant(fmu_path) as two, Plant(fmu3) as three:
        assert (two.fmi_version, three.fmi_version) == ("2.0", "3.0")
        for k in range(50):
            volts = np.array([1.0, -0.5, 0.3]) * np.cos(0.1 * k)
            a, b = two.step(volts), three.step(volts)
            assert np.array_equal(a.beta, b.beta) and np.array_equal(a.Omega, b.Omega)
            assert np.array_equal(a.gyro, b.gyro) and a.st_valid == b.st_valid


@pytest.mark.slow
def test_the_papers_case_flies_the_same_on_fmi3_bit_for_bit(fmu3, fmu_path, paper, tmp_path):
    runs = {version: run_scenario(paper, tmp_path / f"fmi{version}", fmu=path, log="all")
            for version, path in ((2, fmu_path), (3, fmu3))}
    for field in ("beta", "omega", "Omega", "tau", "voltage"):
        assert np.array_equal(np.array(getattr(runs[2].history, field)), np.array(getattr(runs[3].history, field)))
    assert runs[3].summary["terminal_attitude_error_rad"] == runs[2].summary["terminal_attitude_error_rad"]
    logs = [read_run(tmp_path / f"fmi{v}" / "run.mcap") for v in (2, 3)]
    assert logs[0].frame_count == logs[1].frame_count and first_frame_difference(*logs) is None

