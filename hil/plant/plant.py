"""The plant FMU stepped through fmpy's FMU2Slave, with value references resolved once."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Mapping
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

TRUTH_VECTORS = ("omega", "Omega", "tau", "i_motor", "h_body", "h_inertial", "V_applied")
SENSOR_VECTORS = ("gyro", "tach")
ENERGIES = ("E_electrical", "E_resistive", "E_friction", "E_kinetic")


class PlantError(RuntimeError):
    """The FMU refused a call; the message carries what it logged."""


@dataclass(frozen=True)
class PlantSample:
    """Truth and sensor outputs at one communication point."""

    time: float
    beta: np.ndarray  # scalar first
    omega: np.ndarray
    Omega: np.ndarray
    tau: np.ndarray
    i_motor: np.ndarray
    h_body: np.ndarray
    h_inertial: np.ndarray
    V_applied: np.ndarray
    gyro: np.ndarray
    tach: np.ndarray
    st_beta: np.ndarray
    st_valid: bool
    saturated: tuple[bool, bool, bool]
    energy: dict[str, float]


def _vector(name: str, n: int = 3) -> list[str]:
    return [f"{name}[{i}]" for i in range(1, n + 1)]


class Plant:
    """One instance of Spacecraft.fmu: set parameters, initialise, then step with voltages."""

    def __init__(self, fmu_path: str | Path, parameters: Mapping[str, float] | None = None,
                 seed: int = 1, step: float = 0.1, start_time: float = 0.0) -> None:
        self.fmu_path = Path(fmu_path)
        self.model_description = read_model_description(str(self.fmu_path))
        self.vr = {v.name: v.valueReference for v in self.model_description.modelVariables}
        self._unzipdir = extract(str(self.fmu_path), unzipdir=tempfile.mkdtemp(prefix="spacecraft-fmu-"))
        self.messages: list[str] = []
        self._fmu = FMU2Slave(guid=self.model_description.guid, unzipDirectory=str(Path(self._unzipdir).resolve()),
                              modelIdentifier=self.model_description.coSimulation.modelIdentifier,
                              instanceName="spacecraft")
        self._callbacks = self._logging_callbacks()
        self._fmu.instantiate(loggingOn=False, callbacks=self._callbacks)
        self.step_size = step
        self.time = start_time
        self._steps = 0
        self._start = start_time
        self._in_vr = [self.vr[n] for n in _vector("V") + _vector("T_ext")]
        self._inputs = np.zeros(6)
        vectors = [n for v in TRUTH_VECTORS + SENSOR_VECTORS for n in _vector(v)]
        self._real_names = ["beta0", *_vector("beta"), *vectors, "st_beta0", *_vector("st_beta"), *ENERGIES]
        self._real_vr = [self.vr[n] for n in self._real_names]
        self._bool_vr = [self.vr[n] for n in _vector("saturated") + ["st_valid"]]
        self._call(self._fmu.setupExperiment, startTime=start_time)
        self._call(self._fmu.enterInitializationMode)
        self._fmu.setInteger([self.vr["seed"]], [int(seed)])
        for name, value in (parameters or {}).items():
            self.set_real(name, value)
        self._call(self._fmu.exitInitializationMode)

    def _logging_callbacks(self) -> fmi2CallbackFunctions:
        def log(_env, _name, _status, _category, message: bytes) -> None:
            self.messages.append(message.decode("utf-8", "replace"))

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))  # formats the variadic message before it reaches Python
        return callbacks

    def _call(self, function, *args, **kwargs):
        logged = len(self.messages)
        try:
            return function(*args, **kwargs)
        except FMICallException as error:
            detail = "; ".join(self.messages[logged:]) or str(error)
            raise PlantError(detail) from error

    def set_real(self, name: str, value: float) -> None:
        if name not in self.vr:
            raise PlantError(f"the FMU has no variable {name!r}")
        self._call(self._fmu.setReal, [self.vr[name]], [float(value)])

    def step(self, voltages: np.ndarray, external_torque: np.ndarray | None = None) -> PlantSample:
        """Apply V[1..3] (and T_ext) for one communication step and return the outputs at its end."""
        self._inputs[:3] = voltages
        self._inputs[3:] = 0.0 if external_torque is None else external_torque
        self._call(self._fmu.setReal, self._in_vr, list(self._inputs))
        self._call(self._fmu.doStep, currentCommunicationPoint=self.time, communicationStepSize=self.step_size)
        self._steps += 1
        self.time = self._start + self._steps * self.step_size
        return self.sample()

    def sample(self) -> PlantSample:
        r = np.asarray(self._fmu.getReal(self._real_vr))
        b = self._fmu.getBoolean(self._bool_vr)
        vectors = {name: r[4 + 3 * k: 7 + 3 * k] for k, name in enumerate(TRUTH_VECTORS + SENSOR_VECTORS)}
        return PlantSample(time=self.time, beta=r[0:4], st_beta=r[31:35], st_valid=bool(b[3]),
                           saturated=(bool(b[0]), bool(b[1]), bool(b[2])),
                           energy=dict(zip(ENERGIES, r[35:39].tolist())), **vectors)

    def close(self) -> None:
        try:
            self._fmu.terminate()
        finally:
            self._fmu.freeInstance()
            shutil.rmtree(self._unzipdir, ignore_errors=True)

    def __enter__(self) -> Plant:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
