"""Recorder throughput during a run and replay throughput as fast as possible, beside the raw mcap
writer's throughput on the same frames, all measured in this one run."""

import io
import json
import tempfile
import time
from pathlib import Path

import can
from mcap.writer import CompressionType, Writer

from hil.log.reader import read_run, to_can_message
from hil.log.replay import play
from hil.log.writer import CHUNK_BYTES, Recorder
from hil.runner import run_scenario
from hil.scenario import load_scenario

PAPER = Path(__file__).parents[1] / "scenarios" / "vadali_junkins_100deg.toml"


def raw_writer_rate(frames: list[dict]) -> float:
    writer = Writer(io.BytesIO(), chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
    writer.start()
    channel = writer.register_channel("/can/frames", "json", writer.register_schema("f", "jsonschema", b"{}"))
    start = time.perf_counter()
    for k, frame in enumerate(frames):
        writer.add_message(channel, log_time=k, publish_time=k, data=json.dumps(frame).encode())
    writer.finish()
    return len(frames) / (time.perf_counter() - start)


def recorder_capacity(frames: list[dict], path: Path) -> float:
    """The recorder fed directly, as fast as it can take frames: raw, decoded, flushed per chunk."""
    recorder = Recorder(path)
    messages = [to_can_message(frame) for frame in frames]
    start = time.perf_counter()
    for message in messages:
        recorder.on_message_received(message)
    recorder.stop()
    return len(messages) / (time.perf_counter() - start)


def replay_rate(frames: list[dict]) -> float:
    sender, receiver = can.Bus(interface="virtual", channel="bench"), can.Bus(interface="virtual", channel="bench")
    start = time.perf_counter()
    sent = 0
    for chunk in range(0, len(frames), 500):  # drain as we go: a virtual bus blocks when a queue is full
        sent += play(frames[chunk:chunk + 500], sender, speed=None)
        while receiver.recv(timeout=0) is not None:
            pass
    rate = sent / (time.perf_counter() - start)
    sender.shutdown()
    receiver.shutdown()
    return rate


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        summary = run_scenario(load_scenario(PAPER), Path(tmp)).summary
        frames = read_run(Path(tmp) / "run.mcap").frames
        capacity = recorder_capacity(frames, Path(tmp) / "capacity.mcap")
    recorder = summary["frames_logged"] / summary["wall_time_s"]
    raw = raw_writer_rate(frames)
    replay = replay_rate(frames)
    print(f"recorder during the paper's run: {recorder:9.0f} frames/s (raw + decoded + plant truth)")
    print(f"recorder alone, same frames:     {capacity:9.0f} frames/s")
    print(f"raw mcap writer, same frames:    {raw:9.0f} frames/s (recorder alone / raw {capacity / raw:.2f})")
    print(f"replay as fast as possible:      {replay:9.0f} frames/s onto a virtual bus with a receiver")


if __name__ == "__main__":
    main()
