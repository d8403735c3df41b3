"""hil/icd/framecodec.c: one frame's encode and decode, from its table (hil.icd.packing)."""

from collections import Counter
from collections.abc import Callable, Mapping, Sequence

class Packer:
    def __init__(self, name: str, crc_seed: int, crc_table: bytes, fields: Sequence[tuple],
                 beyond: Callable[..., float], bad_crc: str, /) -> None: ...
    def encode(self, signals: Mapping[str, float], counter: int, clamp: bool, clamped: Counter, /) -> bytearray: ...
    def decode(self, data: bytes | bytearray, /) -> dict[str, float] | str: ...
