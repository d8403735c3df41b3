"""The frame record: how a CAN frame is kept in the log (/can/frames, JSON), defined once. Every field of
a python-can Message survives the round trip: ids, flags, DLC, data, the channel with its type (None,
int or str), the direction and the timestamp, exactly."""

from __future__ import annotations

import base64
import math
import operator
from typing import Any, NamedTuple

import can

from hil.errors import BadInputError
from hil.icd.database import sender_of

# the topics of a run log
FRAMES, REJECTED, TRUTH, ATTITUDE, EVENTS = "/can/frames", "/can/rejected", "/plant/state", "/plant/attitude", "/events"
ESTIMATE, ESTIMATION_ERROR = "/flight/estimate", "/bench/estimation_error"
REQUIREMENT_WINDOWS = "/bench/requirement_windows"  # a requirement's window as it opens and closes, live
FRAME, TRUTH_ITEM, EVENT, RECORD = 0, 1, 2, 3  # the kinds of item a recorder hands the log's writer

# field: its JSON schema type; the order is that of the tuples handed to the writer process
FIELDS: dict[str, dict[str, Any]] = {
    "timestamp": {"type": "number", "description": "s, as the frame's receiver stamped it"},
    "arbitration_id": {"type": "integer"},
    "is_extended_id": {"type": "boolean"},
    "is_remote_frame": {"type": "boolean"},
    "is_error_frame": {"type": "boolean"},
    "is_fd": {"type": "boolean"},
    "bitrate_switch": {"type": "boolean"},
    "error_state_indicator": {"type": "boolean"},
    "is_rx": {"type": "boolean"},
    "dlc": {"type": "integer"},
    "data": {"type": "string", "contentEncoding": "base64"},
    "channel": {"type": ["null", "integer", "string"]},
}
SCHEMA = {"type": "object", "title": "can.Frame",
          "properties": {**FIELDS, "sender": {"type": "string", "description": "the node the ICD gives this id"}}}
values = operator.attrgetter(*FIELDS)  # a frame as a plain tuple: cheap to hand to the writer process
class Values(NamedTuple):
    """Such a tuple with the attribute names of a can.Message (the fields of FIELDS, in order)."""

    timestamp: float
    arbitration_id: int
    is_extended_id: bool
    is_remote_frame: bool
    is_error_frame: bool
    is_fd: bool
    bitrate_switch: bool
    error_state_indicator: bool
    is_rx: bool
    dlc: int
    data: bytes
    channel: int | str | None


assert Values._fields == tuple(FIELDS)
LOG_TIME_LIMIT = 2**63 / 1e9  # s: the latest time an MCAP record's uint64 nanoseconds hold with room to spare


class LogError(BadInputError):
    """A file that is not a run log, or is damaged; the message names it and says how."""


class TimestampError(ValueError):
    """A frame whose timestamp cannot be a log time (negative, not finite, or past the year 2262)."""


def log_time(timestamp: float) -> int:
    """A timestamp in s as MCAP nanoseconds; refuses what cannot be one."""
    if not (math.isfinite(timestamp) and 0 <= timestamp < LOG_TIME_LIMIT):
        raise TimestampError(f"a frame timestamp of {timestamp!r} s cannot be logged: MCAP times are nanoseconds "
                             f"from 0 to {LOG_TIME_LIMIT:.3g} s")
    return round(timestamp * 1e9)


def record(frame: Values) -> dict[str, Any]:
    """The JSON record of a frame given as `Values(*values(message))`."""
    fields = frame._asdict()
    fields["data"] = base64.b64encode(bytes(frame.data)).decode("ascii")
    fields["channel"] = _plain(fields["channel"])
    fields["sender"] = sender_of(fields["arbitration_id"])
    return fields


def _plain(channel: object) -> int | str | None:
    return channel if channel is None or isinstance(channel, int | str) else str(channel)


def message(fields: dict[str, Any]) -> can.Message:
    """The python-can Message a record holds; a LogError if it holds none."""
    try:
        return _message(fields)
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        raise LogError(f"not a frame record ({type(error).__name__}: {error})") from None


JSON_TYPES = {"number": (int, float), "integer": (int,), "boolean": (bool,), "string": (str,), "null": (type(None),)}


def _checked(fields: dict[str, Any]) -> None:
    for name in ("timestamp", "arbitration_id", "is_extended_id", "is_remote_frame", "is_error_frame", "is_fd",
                 "dlc", "data", "channel"):
        kinds = FIELDS[name]["type"]
        allowed = tuple(t for kind in ([kinds] if isinstance(kinds, str) else kinds) for t in JSON_TYPES[kind])
        value = fields[name]
        if not isinstance(value, allowed) or (isinstance(value, bool) and bool not in allowed):
            raise ValueError(f"{name} = {value!r}")
    if not (math.isfinite(fields["timestamp"]) and 0 <= fields["timestamp"] < LOG_TIME_LIMIT):
        raise ValueError(f"timestamp = {fields['timestamp']!r} s, not a time")


def _message(fields: dict[str, Any]) -> can.Message:
    _checked(fields)
    old = "is_rx" not in fields  # logs written before the record took base64 kept hex, and no direction
    raw = bytes.fromhex(fields["data"]) if old else base64.b64decode(fields["data"], validate=True)
    return can.Message(timestamp=fields["timestamp"], arbitration_id=fields["arbitration_id"],
                       is_extended_id=fields["is_extended_id"], is_remote_frame=fields["is_remote_frame"],
                       is_error_frame=fields["is_error_frame"], is_fd=fields["is_fd"],
                       bitrate_switch=fields.get("bitrate_switch", False),
                       error_state_indicator=fields.get("error_state_indicator", False),
                       is_rx=fields.get("is_rx", True), dlc=fields["dlc"], data=raw,
                       channel=None if old and fields["channel"] in ("", "None") else fields["channel"])
