"""The MCAP writer's capacity and replay throughput as fast as possible, beside the raw mcap writer's
throughput on the same frames, all measured in this one run."""

import io
import json
import tempfile
import time
from pathlib import Path

import can
from mcap.writer import CompressionType, Writer

from hil.icd.bus import close_bus, virtual_config
from hil.log import record
from hil.log.reader import read_run
from hil.log.replay import play
from hil.log.writer import CHUNK_BYTES, McapWriter
from hil.running.runner import run_scenario
from hil.scenario.library import library, load_scenario


def raw_writer_rate(frames: list[can.Message]) -> float:
    """The mcap library alone, writing each frame's record as JSON on one channel."""
    records = [record.record(record.Values(*record.values(f))) for f in frames]
    writer = Writer(io.BytesIO(), chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
    writer.start()
    channel = writer.register_channel("/can/frames", "json", writer.register_schema("f", "jsonschema", b"{}"))
    start = time.perf_counter()
    for k, fields in enumerate(records):
        writer.add_message(channel, log_time=k, publish_time=k, data=json.dumps(fields).encode())
    writer.finish()
    return len(frames) / (time.perf_counter() - start)


def writer_capacity(frames: list[can.Message], path: Path) -> float:
    """Our writer fed directly, as fast as it takes frames: raw, E2E-checked and decoded, flushed per chunk."""
    writer = McapWriter(path)
    start = time.perf_counter()
    for frame in frames:
        writer.on_message_received(frame)
    writer.stop()
    return len(frames) / (time.perf_counter() - start)


def replay_rate(frames: list[can.Message]) -> float:
    config = virtual_config("bench")
    sender, receiver = can.Bus(**config), can.Bus(**config)
    start = time.perf_counter()
    sent = 0
    for chunk in range(0, len(frames), 500):  # drain as we go: a virtual bus blocks when a queue is full
        sent += play(frames[chunk:chunk + 500], sender, speed=None)
        while receiver.recv(timeout=0) is not None:
            pass
    rate = sent / (time.perf_counter() - start)
    close_bus(sender)
    close_bus(receiver)
    return rate


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        run_scenario(load_scenario(library()["vadali_junkins_100deg"]), Path(tmp))
        frames = read_run(Path(tmp) / "run.mcap").frames
        capacity = writer_capacity(frames, Path(tmp) / "capacity.mcap")
    raw = raw_writer_rate(frames)
    replay = replay_rate(frames)
    print(f"our writer, the paper's {len(frames)} frames: {capacity:9.0f} frames/s (raw + E2E check + decoded)")
    print(f"raw mcap writer, same frames:       {raw:9.0f} frames/s (ours / raw {capacity / raw:.2f})")
    print(f"replay as fast as possible:         {replay:9.0f} frames/s onto a virtual bus with a receiver")


if __name__ == "__main__":
    main()
