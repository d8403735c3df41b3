"""What one frame costs the codec: encode and decode (E2E counter and CRC included) through the codec, its
C from each frame's table out of the DBC (hil.icd.packing, the hot path), beside cantools' own encode and
decode of the same frames (the oracle), and the CRC itself table-driven (ours, as a loop) beside
crccheck's Crc8SaeJ1850 on the same bytes, all in one run, each the best of five."""

import random
import time

from crccheck.crc import Crc8SaeJ1850

from hil.icd.codec import Codec
from hil.icd.database import message, signals
from hil.icd.packing import crc8_j1850, frame_crc

N = 20_000


def per_call_us(function, items) -> float:
    start = time.perf_counter()
    for item in items:
        function(item)
    return (time.perf_counter() - start) / len(items) * 1e6


def best(function, items) -> float:
    return min(per_call_us(function, items) for _ in range(5))


def main() -> None:
    rng = random.Random(1)
    payloads = [bytes(rng.randrange(256) for _ in range(8)) for _ in range(N)]
    ours = best(lambda p: crc8_j1850(b"\x20\x00" + p[:7]), payloads)
    theirs = best(lambda p: Crc8SaeJ1850.calc(b"\x20\x00" + p[:7]), payloads)
    gyro = message("GYRO_1")
    values = [{"rate_x": rng.uniform(-0.5, 0.5), "rate_y": rng.uniform(-0.5, 0.5)} for _ in range(N)]
    tx = Codec()
    frames = [tx.encode("GYRO_1", v) for v in values]
    encode = best(lambda v: tx.encode("GYRO_1", v), values)
    decode = min(per_call_us(Codec().decode, frames) for _ in range(5))  # a receiver each pass: counters in order
    with_counter = [{**v, "GYRO_1_counter": 0, "GYRO_1_crc": 0} for v in values]
    cantools_encode = best(lambda v: frame_crc(gyro.frame_id, gyro.encode(v, scaling=True, padding=False,
                                                                           strict=False)), with_counter)
    cantools_decode = best(lambda f: signals(gyro, bytes(f.data)), frames)
    print(f"CRC-8 SAE J1850 of a frame: table {ours:.2f} us, crccheck {theirs:.2f} us ({theirs / ours:.0f}x); "
          f"three per frame (sender, receiver, the log's writer)")
    print(f"codec encode {encode:.2f} us + decode (checks included) {decode:.2f} us = {encode + decode:.2f} us per "
          f"frame, through the codec (its C from the DBC's tables)")
    theirs = cantools_encode + cantools_decode
    print(f"cantools alone: encode + CRC {cantools_encode:.2f} us + decode {cantools_decode:.2f} us = {theirs:.2f} us; "
          f"the codec {(encode + decode) / theirs:.2f}x")


if __name__ == "__main__":
    main()
