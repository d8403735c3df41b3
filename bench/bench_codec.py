"""What one frame costs the codec: encode and decode through cantools with the E2E counter and CRC, and
the CRC itself table-driven (ours) beside crccheck's Crc8SaeJ1850 on the same bytes, in one run."""

import random
import time

from crccheck.crc import Crc8SaeJ1850

from hil.icd.codec import Codec, frame_crc

N = 20_000


def per_call_us(function, items) -> float:
    start = time.perf_counter()
    for item in items:
        function(item)
    return (time.perf_counter() - start) / len(items) * 1e6


def main() -> None:
    rng = random.Random(1)
    payloads = [bytes(rng.randrange(256) for _ in range(8)) for _ in range(N)]
    ours = min(per_call_us(lambda p: frame_crc(0x20, p), payloads) for _ in range(5))
    theirs = min(per_call_us(lambda p: Crc8SaeJ1850.calc(b"\x20\x00" + p[:7]), payloads) for _ in range(5))
    tx, rx = Codec(), Codec()
    signals = [{"rate_x": rng.uniform(-0.5, 0.5), "rate_y": rng.uniform(-0.5, 0.5)} for _ in range(N)]
    frames = []
    encode = min(per_call_us(lambda s: frames.append(tx.encode("GYRO_1", s)), signals) for _ in range(1))
    decode = per_call_us(rx.decode, frames)
    print(f"CRC-8 SAE J1850 of a frame: table {ours:.2f} us, crccheck {theirs:.2f} us ({theirs / ours:.0f}x); "
          f"three per frame (sender, receiver, recorder)")
    print(f"encode {encode:.1f} us, decode {decode:.1f} us per frame (cantools, E2E included)")


if __name__ == "__main__":
    main()
