"""A cycle's telecommands assembled from their frames, as the flight computer takes them: a slew from its
two frames of one sequence number (one alone is INCOMPLETE: a command is applied whole or not at all; a
vector part longer than one is MALFORMED), a mode command from its one; and each answer as a TC_ACK."""

from __future__ import annotations

import numpy as np

from firmware_model.telecommand import Answer, Order, Result, Telecommand

MODE_ORDERS = {int(o): o for o in (Order.SAFE, Order.RESUME, Order.HOLD)}


class Uplink:
    def __init__(self) -> None:
        self._halves: dict[int, dict[str, dict[str, float]]] = {}  # slews by sequence number: their frames
        self._modes: list[dict[str, float]] = []

    def take(self, name: str, signals: dict[str, float]) -> None:
        """A TC_* frame of this cycle."""
        if name == "TC_MODE":
            self._modes.append(signals)
        else:
            seq = int(signals["slew_seq" if name == "TC_SLEW_1" else "slew2_seq"])
            self._halves.setdefault(seq, {})[name] = signals

    def commands(self) -> tuple[Telecommand, ...]:
        """This cycle's commands, in sequence order; the cycle's frames forgotten."""
        commands = [self._slew(seq, halves) for seq, halves in self._halves.items()]
        for m in self._modes:
            order = MODE_ORDERS.get(int(m["command"]))
            commands.append(Telecommand(int(m["mode_seq"]), order, arrival=m["resume_arrival"]) if order else
                            Telecommand(int(m["mode_seq"]), Order.SAFE, problem=Result.MALFORMED))
        self._halves, self._modes = {}, []
        return tuple(sorted(commands, key=lambda c: c.seq))

    @staticmethod
    def _slew(seq: int, halves: dict[str, dict[str, float]]) -> Telecommand:
        if set(halves) != {"TC_SLEW_1", "TC_SLEW_2"}:
            return Telecommand(seq, Order.SLEW, problem=Result.INCOMPLETE)
        first, second = halves["TC_SLEW_1"], halves["TC_SLEW_2"]
        vector = np.array([first["target_q1"], first["target_q2"], second["target_q3"]])
        squared = float(vector @ vector)
        if squared > 1.0:
            return Telecommand(seq, Order.SLEW, problem=Result.MALFORMED)
        target = np.r_[np.sqrt(1.0 - squared), vector]
        return Telecommand(seq, Order.SLEW, target / np.linalg.norm(target), second["arrival"])


def acknowledgement(a: Answer) -> dict[str, float]:
    """TC_ACK's signals for an answer (its number at the ICD's range)."""
    return {"ack_seq": a.seq, "ack_command": int(a.order), "result": int(a.result),
            "ack_time": min(max(a.time, 0.0), 4194.303), "ack_mode": a.mode}
