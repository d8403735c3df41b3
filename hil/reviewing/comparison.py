"""Two runs side by side (`hil compare A B`): their summaries key by key with the difference and its unit,
the first CAN frame in which they part (its id, time, bytes and decoded signals in each), and the
verdict: they agree when every summary number is within the tolerances asked and the frames are the
same bit for bit. What measures the machine (wall time, step times, latencies, the AP_TIMING frame) is
shown but never compared: the same run on another machine differs there."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can

from hil.errors import BadInputError
from hil.icd.database import database, machine_frame_ids, signals
from hil.log.reader import RunLog, read_run
from hil.reporting.files import SUMMARY_JSON
from hil.summary import NOT_MEASURED, UNCOMPARED, UNITS, base, unit_of


@dataclass(frozen=True)
class Run:
    """One side of the comparison: its log, and its summary.json when there is one beside the log."""

    name: str
    log: RunLog
    summary: dict[str, Any] | None


@dataclass(frozen=True)
class Difference:
    key: str
    a: Any
    b: Any
    unit: str | None
    compared: bool  # False for what measures the machine, or what one of the runs could not measure
    why: str = ""  # why not compared: "machine" or "not measured"


@dataclass(frozen=True)
class FirstDifference:
    """The first frame (in order, machine frames left out) where the runs part."""

    index: int
    a: can.Message | None
    b: can.Message | None


def load(path: str | Path) -> Run:
    """A run directory (its run.mcap or run.partial.mcap, and summary.json) or a log file."""
    path = Path(path)
    if path.is_dir():
        log = next((path / n for n in ("run.mcap", "run.partial.mcap") if (path / n).exists()), None)
        if log is None:
            raise BadInputError(f"{path}: no run.mcap in this directory: give a run's directory or a log")
        summary_path = path / SUMMARY_JSON
    elif path.exists():
        log, summary_path = path, path.with_name(SUMMARY_JSON)
    else:
        raise BadInputError(f"{path}: no such run directory or log")
    summary = None
    if summary_path.exists():
        try:
            summary = json.loads(summary_path.read_text())
        except (ValueError, UnicodeDecodeError):
            raise BadInputError(f"{summary_path}: not a run's summary (not JSON)") from None
        if not isinstance(summary, dict):
            raise BadInputError(f"{summary_path}: not a run's summary (not a JSON object)")
    return Run(str(path), read_run(log, keep_frames=True, keep_truth=True), summary)


def start_time(log: RunLog) -> float:
    """When the log's first frame was stamped: frame times are shown from it."""
    return log.frames[0].timestamp if log.frames else 0.0


def _leaves(value: Any, key: str) -> list[tuple[str, Any]]:
    if isinstance(value, dict):
        return [leaf for k, v in value.items() for leaf in _leaves(v, f"{key}.{k}")]
    if isinstance(value, list):
        return [leaf for i, v in enumerate(value) for leaf in _leaves(v, f"{key}[{i + 1}]")]
    return [(key, value)]


def summary_differences(a: dict[str, Any], b: dict[str, Any], atol: dict[str, float],
                        rtol: float) -> list[Difference]:
    """Every summary entry (vectors and dicts entry by entry) that is not the same, or not within
    atol[key] + rtol |b| for numbers; the machine's entries, and those a run could not measure (its
    `not_measured`), marked not compared."""
    left, right = dict(_leaves(a, "")), dict(_leaves(b, ""))
    unmeasured = {*(a.get(NOT_MEASURED) or []), *(b.get(NOT_MEASURED) or [])}
    out = []
    for key in [*left, *(k for k in right if k not in left)]:
        name = key.lstrip(".")
        x, y = left.get(key), right.get(key)
        key = base(name)
        if key == NOT_MEASURED:
            continue
        if key in UNCOMPARED or key in unmeasured:
            if x != y:
                out.append(Difference(name, x, y, unit_of(name), False,
                                      "machine" if key in UNCOMPARED else "not measured"))
            continue
        if both_numbers(x, y):
            fx, fy = float(x), float(y)  # type: ignore[arg-type]
            limit = atol.get(name.split("[")[0], 0.0) + rtol * abs(fy)
            if not (abs(fx - fy) <= limit or (math.isnan(fx) and math.isnan(fy))):
                out.append(Difference(name, x, y, unit_of(name), True))
        elif x != y:
            out.append(Difference(name, x, y, unit_of(name), True))
    return out


def both_numbers(x: Any, y: Any) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in (x, y))


def first_frame_difference(a: RunLog, b: RunLog) -> FirstDifference | None:
    """Frames compared in order by id, flags and bytes (their time stamps shown, not compared), the
    execution-time monitor's frames left out; None when the two are the same."""
    left, right = compared_frames(a), compared_frames(b)
    for i in range(max(len(left), len(right))):
        x, y = (left[i] if i < len(left) else None), (right[i] if i < len(right) else None)
        if x is None or y is None or not _same_frame(x, y):
            return FirstDifference(i, x, y)
    return None


def compared_frames(log: RunLog) -> list[can.Message]:
    """The frames a comparison looks at: all but the execution-time monitor's."""
    machine = machine_frame_ids()
    return [m for m in log.frames if m.arbitration_id not in machine]


def _same_frame(x: can.Message, y: can.Message) -> bool:
    return (x.arbitration_id, x.is_extended_id, x.dlc, bytes(x.data)) == (y.arbitration_id, y.is_extended_id,
                                                                          y.dlc, bytes(y.data))


def describe_frame(m: can.Message | None, start: float = 0.0) -> str:
    """A frame as a line: id and ICD name, its time into the run (after `start`, the log's first frame),
    bytes, and its signals decoded where the ICD knows it."""
    if m is None:
        return "(none: the run has no more frames)"
    text = f"0x{m.arbitration_id:03X} t={m.timestamp - start:.6f} s [{bytes(m.data).hex(' ')}]"
    try:
        message = database().get_message_by_frame_id(m.arbitration_id)
    except KeyError:
        return text + " (not in the ICD)"
    try:
        decoded = signals(message, bytes(m.data))
    except Exception:  # a frame the ICD cannot decode is shown as bytes; why is the receiver's business
        return f"{text} {message.name} (does not decode)"
    return f"{text} {message.name} " + ", ".join(f"{k}={v:.9g}" for k, v in decoded.items())


def tolerances(given: list[str]) -> dict[str, float]:
    """`KEY=VALUE` pairs, each KEY a summary key (its unit the value's): BadInputError naming the valid keys."""
    out = {}
    for item in given:
        key, _, value = item.partition("=")
        if key not in UNITS or key in UNCOMPARED:
            valid = ", ".join(sorted(set(UNITS) - UNCOMPARED))
            raise BadInputError(f"--atol {item}: {key!r} is not a summary key compared between runs (valid: {valid})")
        try:
            out[key] = float(value)
        except ValueError:
            raise BadInputError(f"--atol {item}: wanted KEY=NUMBER, in the key's unit ({UNITS[key]})") from None
        if not out[key] >= 0:
            raise BadInputError(f"--atol {item}: a tolerance is a number >= 0")
    return out
