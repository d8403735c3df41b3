"""The plant FMU through a co-simulation importer we did not write: libcosim (the Open Simulation
Platform's C++ master, through libcosimpy) flies the FMI 2.0 FMU beside fmpy, constant wheel voltages
for 100 s at the 0.1 s step, and every output state agrees at every step (measured: 3.2e-14 at most,
the wheels at 20 rad/s by the end)."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.slow
VOLTAGES = {1: 1.0, 2: -0.5, 3: 0.3}  # V[1..3]
STATES = list(range(100, 110))  # beta0, beta[1..3], omega[1..3], Omega[1..3]
STEP, STEPS = 0.1, 1000


def through_fmpy(fmu: str) -> np.ndarray:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    description = read_model_description(fmu)
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(fmu),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="plant")
    slave.instantiate()
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal(list(VOLTAGES), list(VOLTAGES.values()))
        slave.exitInitializationMode()
        rows = []
        for k in range(STEPS):
            slave.doStep(currentCommunicationPoint=k * STEP, communicationStepSize=STEP)
            rows.append(slave.getReal(STATES))
        slave.terminate()
    finally:
        slave.freeInstance()
    return np.array(rows)


def through_libcosim(fmu: str) -> np.ndarray:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)  # not FMI Library's every call
    execution = CosimExecution.from_step_size(round(STEP * 1e9))  # ns
    plant = execution.add_local_slave(CosimLocalSlave(fmu_path=fmu, instance_name="plant"))
    for reference, volts in VOLTAGES.items():
        assert execution.real_initial_value(plant, reference, volts)
    observer = CosimObserver.create_last_value()
    assert execution.add_observer(observer)
    rows = []
    for _ in range(STEPS):
        assert execution.step()
        rows.append(observer.last_real_values(plant, STATES))
    return np.array(rows)


def test_libcosim_flies_the_fmu_as_fmpy_does(fmu_path):
    ours, theirs = through_fmpy(str(fmu_path)), through_libcosim(str(fmu_path))
    assert ours.shape == theirs.shape == (STEPS, len(STATES))
    assert np.abs(ours[:, 4:]).max() > 1e-3  # the wheels and the body moved
    assert np.abs(ours - theirs).max() <= 1e-12
