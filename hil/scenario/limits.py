"""The bounds the ICD sets on a scenario: what its frames can carry."""

from __future__ import annotations

from hil.icd.database import message


def _signal_limit(frame: str, signal: str) -> float:
    return float(message(frame).get_signal_by_name(signal).maximum or 0.0)


VOLTAGE_LIMIT = _signal_limit("WHEEL_CMD", "voltage_1")  # V: the most a wheel command can carry
TACH_LIMIT = _signal_limit("TACH_1", "speed_1")  # rad/s: the fastest wheel speed the ICD can report
T_FINAL_LIMIT = _signal_limit("AP_STATUS", "t_final")  # s: the latest arrival AP_STATUS can announce
PERIOD_LIMIT = _signal_limit("SYNC", "period_us") * 1e-6  # s: the longest control period SYNC can carry
SEED_LIMIT = 2**31 - 1  # the FMU's seed is an fmi2Integer
