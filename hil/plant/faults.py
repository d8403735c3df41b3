"""Fault injection on the rig side: lost sensor frames and frames a receiver must reject."""

from __future__ import annotations

import random

import can

from hil.icd.codec import Codec
from hil.icd.database import sensor_frames

LOSSY_FRAMES = frozenset(sensor_frames())


class FaultInjector:
    def __init__(self, seed: int, frame_loss: float = 0.0, corrupt_every: int = 0) -> None:
        self._random = random.Random(seed)
        self.frame_loss, self.corrupt_every = frame_loss, corrupt_every

    def drop(self, name: str) -> bool:
        return name in LOSSY_FRAMES and self.frame_loss > 0 and self._random.random() < self.frame_loss

    def bad_frames(self, cycle: int, codec: Codec) -> list[can.Message]:
        """Every corrupt_every-th cycle: a corrupted, a truncated, an unknown and a replayed frame. (A
        replay of a frame that was lost arrives late but genuine, and is rightly accepted.)"""
        if not self.corrupt_every or cycle == 0 or cycle % self.corrupt_every:
            return []
        repeated = codec.last_encoded["GYRO_1"]  # replayed as it was: same counter, valid CRC
        corrupted = bytearray(repeated.data)
        corrupted[2] ^= 0x10
        return [
            can.Message(arbitration_id=repeated.arbitration_id, data=bytes(corrupted), is_extended_id=False),
            can.Message(arbitration_id=repeated.arbitration_id, data=repeated.data[:5], dlc=5, is_extended_id=False),
            can.Message(arbitration_id=0x7FF, data=bytes(8), is_extended_id=False),
            can.Message(arbitration_id=repeated.arbitration_id, data=bytes(repeated.data), is_extended_id=False),
        ]
