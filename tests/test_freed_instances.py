"""Every FMU here refuses a call on a freed instance instead of following the pointer: the plant's FMI 2.0
and FMI 3.0 builds, its network build and the flight computer's FMU (the one FMI 3.0 glue and the FMI 2.0
glue share the live-instance table, hil/fmi/lifecycle.c). The libraries' own C functions are called
through ctypes in a process of their own, so that a crash fails the test instead of ending the run."""

from __future__ import annotations

import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest

from hil.flight.fmu import build_flight_fmu
from hil.plant.build import build_fmu
from tests.support.bench import PAPER_FILE, ROOT

FMI2 = """
    from fmpy.fmi2 import FMU2Slave, fmi2Error
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier)
    fmu.instantiate(callbacks=None)
    c, raw = fmu.component, fmu.dll
    raw.fmi2FreeInstance(c)
    vr, value = (ctypes.c_uint * 1)(1), (ctypes.c_double * 1)()
    refused = [raw.fmi2DoStep(c, ctypes.c_double(0.0), ctypes.c_double(0.1), 1), raw.fmi2GetReal(c, vr, 1, value),
               raw.fmi2SetReal(c, vr, 1, value), raw.fmi2EnterInitializationMode(c), raw.fmi2Terminate(c),
               raw.fmi2Reset(c)]
    assert refused == [fmi2Error] * len(refused), refused
    raw.fmi2FreeInstance(c)  # a second free: nothing happens
"""
FMI3 = """
    from fmpy.fmi3 import FMU3Slave, fmi3Error
    said = []
    fmu = FMU3Slave(guid=md.instantiationToken, unzipDirectory=folder,
                    modelIdentifier=md.coSimulation.modelIdentifier)
    fmu.instantiate(eventModeUsed=md.coSimulation.hasEventMode,
                    logMessage=lambda _env, _status, _category, text: said.append(text.decode()))
    c, raw = fmu.component, fmu.dll
    raw.fmi3FreeInstance(c)
    vr, value, flag = (ctypes.c_uint * 1)(0), (ctypes.c_double * 1)(), (ctypes.c_bool * 4)()
    zero = ctypes.c_double(0.0)
    refused = [raw.fmi3DoStep(c, zero, ctypes.c_double(0.1), 0, flag, flag, flag, value),
               raw.fmi3GetFloat64(c, vr, 1, value, 1), raw.fmi3SetFloat64(c, vr, 1, value, 1),
               raw.fmi3EnterInitializationMode(c, 0, zero, zero, 0, zero), raw.fmi3Terminate(c), raw.fmi3Reset(c),
               raw.fmi3EnterEventMode(c), raw.fmi3GetClock(c, vr, 1, flag),
               raw.fmi3GetInt8(c, vr, 1, (ctypes.c_int8 * 1)(), 1), raw.fmi3GetFMUState(c, None)]
    assert refused == [fmi3Error] * len(refused), refused
    assert said == [], said  # nobody to tell: the instance and its logger are gone
    raw.fmi3FreeInstance(c)  # a second free: nothing happens
"""


def flight_fmu() -> Path:
    if not (Path(sysconfig.get_paths()["include"]) / "Python.h").exists():
        pytest.skip("no Python C headers on this machine: the flight computer's FMU cannot be built")
    return build_flight_fmu(PAPER_FILE)


@pytest.mark.parametrize(("build", "calls"), [
    pytest.param(lambda: build_fmu(fmi=2), FMI2, id="plant-fmi2"),
    pytest.param(lambda: build_fmu(fmi=3), FMI3, id="plant-fmi3"),
    pytest.param(lambda: build_fmu(fmi=3, network=True), FMI3, id="plant-network"),
    pytest.param(flight_fmu, FMI3, id="flight"),
])
def test_a_call_on_a_freed_instance_is_refused(build, calls, tmp_path):
    fmu = build()
    script = textwrap.dedent(f"""
        import ctypes
        from fmpy import extract, read_model_description
        folder = extract({str(fmu)!r}, {str(tmp_path / "unzipped")!r})
        md = read_model_description(folder)
    """) + textwrap.dedent(calls) + "print('refused')\n"
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert run.returncode == 0 and run.stdout.strip() == "refused", run.stdout + run.stderr
