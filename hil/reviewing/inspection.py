"""`hil inspect`: what a run log holds, its two durations (simulated and wall clock), the frames each
node sent and rejected, and the bus load they made."""

from __future__ import annotations

from typing import Any

from hil.icd.database import AP_STATUS, RIG_STATUS, bus_load_percent, database, signals
from hil.log.reader import RunLog
from hil.log.record import REJECTED, TRUTH

DEFAULT_BITRATE = 1_000_000  # logs written before the bitrate was recorded


def _last(log: RunLog, name: str, signal: str) -> int | None:
    definition = database().get_message_by_name(name)
    frame = log.last.get(definition.frame_id)
    if frame is None or len(frame.data) != definition.length:
        return None
    return int(signals(definition, bytes(frame.data))[signal])


FRAME_TIMES = "frame timestamps"  # a log another writer made (can.Logger, logconvert): its frames' own times


def describe(log: RunLog) -> dict[str, Any]:
    # a bench log says its time base (those from before simulated time were all on the wall clock); in a log
    # of another writer, publish times are when it wrote (a conversion takes a second for hours of frames)
    time_base = log.metadata.get("time_base") or ("wall" if "scenario" in log.metadata else FRAME_TIMES)
    bitrate = int(log.metadata.get("bitrate", DEFAULT_BITRATE))
    simulated = log.span(log.log_times) if time_base == "simulated" else None
    period = float(log.metadata.get("period_s", "0") or 0)
    bus_seconds = (simulated + period) if simulated else log.span(log.log_times)
    return {
        "file": str(log.path),
        "complete": log.complete,
        "problem": log.problem or None,
        "time_base": time_base,
        "simulated_duration_s": simulated,
        "wall_duration_s": log.span(log.log_times if time_base == FRAME_TIMES else log.publish_times),
        "frames": log.frame_count,
        "frames_by_sender": dict(sorted(log.senders.items())),
        "frames_rejected_by_the_autopilot": _last(log, AP_STATUS, "ap_rejected"),
        "frames_rejected_by_the_rig": _last(log, RIG_STATUS, "rig_rejected"),
        "frames_on_the_rejected_topic": log.topic_counts[REJECTED],
        "plant_states": log.topic_counts[TRUTH],
        "bitrate": bitrate,
        "bus_load_percent": bus_load_percent(log.frame_count, bus_seconds, bitrate),
        "topics": dict(sorted(log.topic_counts.items())),
        "metadata": dict(sorted(log.metadata.items())),
        "attachments": {name: {"bytes": len(data), "media_type": log.media_types.get(name, "")}
                        for name, data in log.attachments.items()},
    }
