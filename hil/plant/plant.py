"""The plant FMU stepped through fmpy's FMU2Slave or FMU3Slave (whichever FMI version the FMU is), with
value references resolved once."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import calloc, free, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Slave, fmi3LogMessageCallback
from fmpy.logging import addLoggerProxy
from fmpy.model_description import ModelDescription

from hil.errors import BenchError
from hil.plant.build import unpacked


class PlantError(BenchError):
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
    st_beta: np.ndarray  # the star-tracker fix last delivered
    st_time: float  # s: its exposure (the time tag), st_latency before its delivery
    gyro_bias: np.ndarray  # the gyro's bias now (truth)
    st_valid: bool
    saturated: tuple[bool, bool, bool]
    energy: dict[str, float]


def vector(name: str, n: int = 3) -> list[str]:
    """The FMU's names of a vector's components: name[1] ... name[n]."""
    return [f"{name}[{i}]" for i in range(1, n + 1)]


ENERGIES = ("E_electrical", "E_resistive", "E_friction", "E_kinetic")
REAL_OUTPUTS: dict[str, list[str]] = {  # PlantSample field: the FMU's Real outputs it holds, in order
    "beta": ["beta0", *vector("beta")],
    **{name: vector(name) for name in ("omega", "Omega", "tau", "i_motor", "h_body", "h_inertial", "V_applied",
                                       "gyro", "tach")},
    "st_beta": ["st_beta0", *vector("st_beta")],
    "st_time": ["st_time"],
    "gyro_bias": vector("gyro_bias_now"),
    "energy": list(ENERGIES),
}
BOOLEAN_OUTPUTS = [*vector("saturated"), "st_valid"]


@functools.cache
def _model_description(unzipdir: Path) -> ModelDescription:
    return read_model_description(str(unzipdir))


class Plant:
    """One instance of Spacecraft.fmu: set parameters, initialise, then step with voltages."""

    def __init__(self, fmu: Path | bytes, parameters: Mapping[str, float] | None = None, seed: int = 1,
                 step: float = 0.1, start_time: float = 0.0, integers: Mapping[str, int] | None = None) -> None:
        unzipdir = unpacked(fmu)
        description = _model_description(unzipdir)
        self.vr = {v.name: v.valueReference for v in description.modelVariables}
        self.messages: list[str] = []
        self.fmi_version = description.fmiVersion
        self._fmu = _Slave.of(description, unzipdir, self.messages.append)
        self.step_size = step
        self.time = start_time
        self._steps = 0
        self._start = start_time
        self._in_vr = [self.vr[n] for n in vector("V") + vector("T_ext")]
        self._inputs = np.zeros(6)
        self._real_vr = [self.vr[n] for names in REAL_OUTPUTS.values() for n in names]
        bounds = np.cumsum([0] + [len(names) for names in REAL_OUTPUTS.values()])
        self._slices = {field: slice(a, b) for field, a, b in zip(REAL_OUTPUTS, bounds, bounds[1:])}
        self._bool_vr = [self.vr[n] for n in BOOLEAN_OUTPUTS]
        self._failed = False  # a refused step leaves the instance to be freed, not terminated
        try:
            self._call(self._fmu.enter_initialization, start_time)
            for name, number in {"seed": seed, **(integers or {})}.items():
                self._call(self._fmu.set_integer, [self.vr[name]], [int(number)])
            for name, value in (parameters or {}).items():
                self.set_real(name, value)
            self._call(self._fmu.fmu.exitInitializationMode)
        except PlantError:
            self._fmu.fmu.freeInstance()
            raise

    def _call(self, function: Callable, *args: object, **kwargs: object) -> object:
        logged = len(self.messages)
        try:
            return function(*args, **kwargs)
        except FMICallException as error:
            self._failed = True
            detail = "; ".join(self.messages[logged:]) or str(error)
            raise PlantError(f"the plant FMU refused: {detail}") from error

    def set_real(self, name: str, value: float) -> None:
        if name not in self.vr:
            raise PlantError(f"the FMU has no variable {name!r}")
        self._call(self._fmu.set_real, [self.vr[name]], [float(value)])

    def read(self, names: list[str]) -> list[float]:
        """Real variables by name, as the FMU holds them now (parameters included)."""
        unknown = [n for n in names if n not in self.vr]
        if unknown:
            raise PlantError(f"the FMU has no variable {unknown[0]!r}")
        return list(self._call(self._fmu.get_real, [self.vr[n] for n in names]))  # type: ignore[call-overload]

    def step(self, voltages: np.ndarray, external_torque: np.ndarray | None = None) -> PlantSample:
        """Apply V[1..3] (and T_ext) for one communication step and return the outputs at its end."""
        self._inputs[:3] = voltages
        self._inputs[3:] = 0.0 if external_torque is None else external_torque
        self._call(self._fmu.set_real, self._in_vr, list(self._inputs))
        self._do_step()
        return self.sample()

    def _do_step(self) -> None:
        """One communication step of the FMU from where the last one ended."""
        self._call(self._fmu.fmu.doStep, currentCommunicationPoint=self.time, communicationStepSize=self.step_size)
        self._steps += 1
        self.time = self._start + self._steps * self.step_size

    def sample(self) -> PlantSample:
        r = np.asarray(self._fmu.get_real(self._real_vr))
        *saturated, st_valid = (bool(b) for b in self._fmu.fmu.getBoolean(self._bool_vr))
        fields = {name: r[s] for name, s in self._slices.items()}
        energy = dict(zip(ENERGIES, fields.pop("energy").tolist()))
        st_time = float(fields.pop("st_time")[0])
        return PlantSample(time=self.time, st_valid=st_valid, st_time=st_time,
                           saturated=tuple(saturated), energy=energy, **fields)  # type: ignore[arg-type]

    def close(self) -> None:
        try:
            if not self._failed:
                self._fmu.fmu.terminate()
        finally:
            self._fmu.fmu.freeInstance()

    def __enter__(self) -> Plant:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Slave:
    """fmpy's slave of either FMI version, with the calls whose names or arguments differ between FMI 2.0
    and 3.0 under one name; `fmu` for the rest (exitInitializationMode, doStep, getBoolean, terminate,
    freeInstance), which are the same."""

    def __init__(self, fmu: FMU2Slave | FMU3Slave, keep: Callable[[str], None], event_mode: bool = False) -> None:
        self.fmu = fmu
        self.fmi3 = isinstance(fmu, FMU3Slave)
        if self.fmi3:
            self._logger = fmi3LogMessageCallback(lambda _env, _status, _category, message: keep(
                message.decode("utf-8", "replace")))
            fmu.instantiate(loggingOn=False, logMessage=self._logger, eventModeUsed=event_mode)
        else:
            self._callbacks = logging_callbacks(keep)
            fmu.instantiate(loggingOn=False, callbacks=self._callbacks)
        self.set_real = fmu.setFloat64 if self.fmi3 else fmu.setReal
        self.get_real = fmu.getFloat64 if self.fmi3 else fmu.getReal
        self.set_integer = fmu.setInt32 if self.fmi3 else fmu.setInteger

    @classmethod
    def of(cls, description: ModelDescription, unzipdir: Path, keep: Callable[[str], None]) -> _Slave:
        common = {"unzipDirectory": str(unzipdir), "modelIdentifier": description.coSimulation.modelIdentifier,
                  "instanceName": "spacecraft"}
        if description.fmiVersion.startswith("3."):  # a network FMU (event mode) is instantiated to use it
            return cls(FMU3Slave(guid=description.instantiationToken, **common), keep,
                       description.coSimulation is not None and description.coSimulation.hasEventMode)
        return cls(FMU2Slave(guid=description.guid, **common), keep)

    def enter_initialization(self, start_time: float) -> None:
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=start_time)
        else:
            self.fmu.setupExperiment(startTime=start_time)
            self.fmu.enterInitializationMode()


def logging_callbacks(keep: Callable[[str], None]) -> fmi2CallbackFunctions:
    """FMI callbacks whose logger hands each message the FMU logs to `keep`."""

    def log(_env, _name, _status, _category, message: bytes) -> None:
        keep(message.decode("utf-8", "replace"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(callbacks))  # formats the variadic message before it reaches Python
    return callbacks
