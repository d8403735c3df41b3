"""The ground segment, on the rig's bus: the telecommands of a scenario's timeline sent at their times
(TC_* frames, E2E protected, the sequence number the timeline gives them), each sent before the cycle's
SYNC so that the flight computer can answer within that cycle."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import can
import numpy as np

from hil import quaternion
from hil.icd.codec import Codec
from hil.icd.database import GROUND, message, signals
from hil.judging.requirements import Sent

if TYPE_CHECKING:
    from hil.scenario.schema import Scenario

ORDER_NUMBERS = {"SAFE": 1, "RESUME": 2, "HOLD": 3}  # TC_MODE.command's value table


class Ground:
    def __init__(self, commands: list[tuple[float, str, dict[str, dict[str, float]]]]) -> None:
        """`commands`: (time, order, {frame: signals}) in sequence order, numbered from 1."""
        self.codec = Codec(GROUND)
        self._due = [(t, seq, order, frames) for seq, (t, order, frames) in enumerate(commands, start=1)]
        self.sent: list[Sent] = []  # what the requirements are judged by

    @classmethod
    def for_scenario(cls, s: Scenario) -> Ground:
        commands: list[tuple[float, str, dict[str, dict[str, float]]]] = []
        for seq, e in enumerate((e for e in s.timeline if e.is_command), start=1):
            if e.slew is not None:
                q = quaternion.from_axis_angle(e.slew.target_axis, e.slew.target_angle_deg)
                q = q if q[0] >= 0 else -q  # the frames carry the vector part; the scalar part is non-negative
                commands.append((e.at, "SLEW", {
                    "TC_SLEW_1": {"slew_seq": seq, "target_q1": q[1], "target_q2": q[2]},
                    "TC_SLEW_2": {"slew2_seq": seq, "target_q3": q[3], "arrival": e.slew.arrival}}))
            else:
                assert e.mode is not None
                commands.append((e.at, e.mode, {"TC_MODE": {"mode_seq": seq, "command": ORDER_NUMBERS[e.mode],
                                                            "resume_arrival": e.arrival or 0.0}}))
        return cls(commands)

    def due(self, time: float, period: float) -> list[can.Message]:
        """The frames of the commands due in the cycle that starts at `time` (stamped by the caller)."""
        frames: list[can.Message] = []
        while self._due and self._due[0][0] < time + period / 2:
            _, seq, order, signals = self._due.pop(0)
            encoded = {name: self.codec.encode(name, values) for name, values in signals.items()}
            frames.extend(encoded.values())
            self.sent.append(self._uplinked(seq, time, order, encoded))
        return frames

    @staticmethod
    def _uplinked(seq: int, time: float, order: str, frames: Mapping[str, can.Message]) -> Sent:
        """The command as its frames carry it, read back as the flight computer reads them."""
        read = {name: signals(message(name), bytes(frame.data)) for name, frame in frames.items()}
        if "TC_SLEW_1" not in read:
            return Sent(seq, time, order)
        v = np.array([read["TC_SLEW_1"]["target_q1"], read["TC_SLEW_1"]["target_q2"], read["TC_SLEW_2"]["target_q3"]])
        target = quaternion.normalized(np.r_[np.sqrt(max(0.0, 1.0 - float(v @ v))), v])
        return Sent(seq, time, order, (float(target[0]), float(target[1]), float(target[2]), float(target[3])))
