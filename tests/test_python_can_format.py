"""The `.mcap` log format as a python-can log format: what python-can's own reader/writer round-trip test
(`ReaderWriterTest` in its test/logformats_test.py) checks, with every one of its flags at its strictest,
checked here by tests of our own, one per flag; then every field of a can.Message, append, size
rotation, python-can's logger, player and logconvert."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import can
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hil.icd.bus_server import confined_bus
from hil.log import record
from hil.log.reader import McapReader, read_run
from hil.log.writer import McapWriter
from tests.support.bench import PAPER_FILE, autopilot_frames, rig_frames
from tests.support.processes import cpu_ticks, interruptible, wait_settled


def frames() -> list[can.Message]:
    """A spread of frames of every kind, in time order, on channels of every type."""
    return [
        can.Message(timestamp=0.0),
        can.Message(timestamp=1e-6, arbitration_id=0x7FF, is_extended_id=False, data=b"\x01"),
        can.Message(timestamp=2.5e-4, arbitration_id=0x1FFFFFFF, data=bytes(range(8)), channel=0),
        can.Message(timestamp=0.1, arbitration_id=0x42, is_extended_id=False, data=b"", channel=7),
        can.Message(timestamp=1.25, arbitration_id=0x123, is_extended_id=False, data=b"\xff\xfe", channel="can1"),
        can.Message(timestamp=1800000000.123456, arbitration_id=0x10, is_extended_id=False, data=bytes(8), is_rx=False),
    ]


def remote_frames() -> list[can.Message]:
    return [can.Message(timestamp=2.0, arbitration_id=0x123, is_extended_id=False, is_remote_frame=True, dlc=4),
            can.Message(timestamp=2.1, arbitration_id=0xABCDE, is_extended_id=True, is_remote_frame=True)]


def error_frames() -> list[can.Message]:
    return [can.Message(timestamp=3.0, is_error_frame=True), can.Message(timestamp=3.5, is_error_frame=True,
                                                                         channel="vcan0")]


def fd_frames() -> list[can.Message]:
    return [can.Message(timestamp=4.0, is_fd=True, data=bytes(range(64))),
            can.Message(timestamp=4.1, is_fd=True, data=bytes(12), bitrate_switch=True),
            can.Message(timestamp=4.2, is_fd=True, data=b"\x01" * 8, error_state_indicator=True),
            can.Message(timestamp=4.3, is_fd=True, data=b"\x02" * 48, bitrate_switch=True, error_state_indicator=True)]


def written_and_read(tmp_path: Path, messages: list[can.Message]) -> list[can.Message]:
    path = tmp_path / "frames.mcap"
    with McapWriter(path) as writer:
        for message in messages:
            writer(message)
    with McapReader(path) as reader:
        return list(reader)


def assert_same(written: list[can.Message], read: list[can.Message]) -> None:
    assert len(read) == len(written)
    for a, b in zip(written, read):
        assert a.equals(b, timestamp_delta=0.0, check_channel=True, check_direction=True), (a, b)
        assert type(a.channel) is type(b.channel)


def test_binary_file(tmp_path):
    """binary_file=True: the writer takes an open binary file, and so does the reader."""
    path = tmp_path / "frames.mcap"
    with open(path, "wb") as stream:
        writer = McapWriter(stream)
        for message in frames():
            writer(message)
        writer.stop()
        assert stream.closed
    with open(path, "rb") as stream:
        assert_same(frames(), list(McapReader(stream)))


def test_remote_frames(tmp_path):
    """check_remote_frames=True."""
    assert_same(remote_frames(), written_and_read(tmp_path, remote_frames()))


def test_error_frames(tmp_path):
    """check_error_frames=True."""
    assert_same(error_frames(), written_and_read(tmp_path, error_frames()))


def test_fd(tmp_path):
    """check_fd=True: FD frames with their bit-rate switch and error state indicator."""
    assert_same(fd_frames(), written_and_read(tmp_path, fd_frames()))


def test_allowed_timestamp_delta_zero(tmp_path):
    """allowed_timestamp_delta=0.0: timestamps come back exactly, to the last bit."""
    stamps = [0.0, 1e-9, 0.1 + 0.2, 1800000000.000001, 2**52 * 1e-6]
    read = written_and_read(tmp_path, [can.Message(timestamp=t) for t in stamps])
    assert [m.timestamp for m in read] == stamps


def test_preserves_channel(tmp_path):
    """preserves_channel=True: None, an int and a string come back as themselves, with their types."""
    read = written_and_read(tmp_path, [can.Message(timestamp=k, channel=c) for k, c in enumerate([None, 0, 3, "x"])])
    assert [m.channel for m in read] == [None, 0, 3, "x"]
    assert [type(m.channel) for m in read] == [type(None), int, int, str]


def test_assert_file_closed(tmp_path):
    """assert_file_closed=True: stop() closes the writer's file and the reader's, and may be called twice."""
    path = tmp_path / "frames.mcap"
    writer = McapWriter(path)
    writer(frames()[1])
    writer.stop()
    writer.stop()
    assert writer.file.closed
    reader = McapReader(path)
    list(reader)
    reader.stop()
    reader.stop()
    assert reader.file.closed


def test_append(tmp_path):
    """test_append=True: a second writer with append=True goes on where the first stopped."""
    path, everything = tmp_path / "frames.mcap", frames() + remote_frames() + error_frames() + fd_frames()
    half = len(everything) // 2
    with McapWriter(path) as writer:
        for message in everything[:half]:
            writer(message)
    with McapWriter(path, append=True) as writer:
        for message in everything[half:]:
            writer(message)
    with McapReader(path) as reader:
        assert_same(everything, list(reader))


def test_append_to_a_file_that_is_not_there_starts_it(tmp_path):
    path = tmp_path / "new.mcap"
    with McapWriter(path, append=True) as writer:
        writer(frames()[1])
    assert len(list(McapReader(path))) == 1


ids = st.integers(0, 0x1FFFFFFF)


@st.composite
def any_message(draw) -> can.Message:
    fd = draw(st.booleans())
    remote = not fd and draw(st.booleans())
    error = not remote and draw(st.booleans())
    data = b"" if remote else draw(st.binary(max_size=64 if fd else 8))
    extended = draw(st.booleans())
    return can.Message(timestamp=draw(st.floats(0, 4e9, allow_nan=False)),
                       arbitration_id=draw(ids) if extended else draw(st.integers(0, 0x7FF)),
                       is_extended_id=extended, is_remote_frame=remote, is_error_frame=error, is_fd=fd,
                       bitrate_switch=fd and draw(st.booleans()), error_state_indicator=fd and draw(st.booleans()),
                       is_rx=draw(st.booleans()), dlc=draw(st.integers(0, 8)) if remote else None, data=data,
                       channel=draw(st.one_of(st.none(), st.integers(0, 255), st.text(max_size=10))))


@given(messages=st.lists(any_message(), max_size=20))
def test_every_field_of_every_message_round_trips(tmp_path_factory, messages):
    assert_same(messages, written_and_read(tmp_path_factory.mktemp("any"), messages))


def test_bad_timestamps_are_refused_and_leave_a_finished_file(tmp_path):
    path = tmp_path / "frames.mcap"
    writer = McapWriter(path)
    writer(can.Message(timestamp=1.0, arbitration_id=1, data=b"\x01"))
    for bad in (-1.0, float("nan"), float("inf"), 1e308):
        with pytest.raises(ValueError, match="cannot be logged"):
            writer(can.Message(timestamp=bad, arbitration_id=2))
    writer.stop()
    assert [m.arbitration_id for m in McapReader(path)] == [1] and read_run(path).complete


def test_a_sized_writer_reports_its_file_size(tmp_path):
    writer = McapWriter(tmp_path / "frames.mcap")
    start = writer.file_size()
    for k in range(3000):  # past a few 16 KB chunks
        writer(can.Message(timestamp=k * 1e-3, arbitration_id=0x123, data=os.urandom(8)))
    assert writer.file_size() > start + 16 * 1024
    writer.stop()
    assert isinstance(writer, can.io.generic.SizedMessageWriter)


def test_the_suffix_finds_our_writer_and_reader_whatever_its_case(tmp_path):
    for name in ("x.mcap", "x.MCAP", "x.McAp"):
        with can.Logger(str(tmp_path / name)) as writer:
            assert type(writer) is McapWriter
        with can.LogReader(str(tmp_path / name)) as reader:
            assert type(reader) is McapReader


def test_logconvert_asc_to_mcap_to_asc_loses_nothing(tmp_path):
    """What ASC keeps of a frame, .mcap keeps: an ASC file through .mcap and back reads the same."""
    source = tmp_path / "frames.asc"
    with can.Logger(str(source)) as writer:
        for message in frames() + remote_frames() + fd_frames():
            writer(message)
    for src, dst in ((source, tmp_path / "frames.mcap"), (tmp_path / "frames.mcap", tmp_path / "again.asc")):
        subprocess.run([sys.executable, "-m", "can.logconvert", str(src), str(dst)], check=True, capture_output=True)
    first, again = list(can.LogReader(str(source))), list(can.LogReader(str(tmp_path / "again.asc")))
    assert len(first) == len(again) == len(frames() + remote_frames() + fd_frames())
    for a, b in zip(first, again):
        assert a.equals(b, timestamp_delta=1e-6, check_channel=True, check_direction=True), (a, b)
    assert {m.is_rx for m in again} == {True, False} and any(m.bitrate_switch for m in again)


def python_can(tool: str, *args: str, **popen) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", f"can.{tool}", *args], **popen)


@pytest.mark.slow
def test_can_logger_writes_mcap(tmp_path):
    """`python -m can.logger -f x.mcap`: every frame once, with the channel the bus gave it."""
    with confined_bus() as config:
        logger = python_can("logger", "-i", "remote", "-c", str(config["channel"]), "-f", str(tmp_path / "x.mcap"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=interruptible,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
        assert logger.stdout is not None
        for line in logger.stdout:  # it prints this once its bus is open and its writer made
            if line.startswith("Can Logger (Started"):
                break
        sender, observer = can.Bus(**config), can.Bus(**config)
        for k in range(2000):
            sender.send(can.Message(arbitration_id=0x123, data=k.to_bytes(2, "little") + os.urandom(6),
                                    is_extended_id=False))
        assert all(observer.recv(timeout=10) is not None for _ in range(2000))  # the server passed each one on
        assert wait_settled(lambda: cpu_ticks(logger.pid), quiet=0.3, timeout=30)  # the logger is idle again
        logger.send_signal(signal.SIGINT)
        logger.wait(timeout=30)
        sender.shutdown()
        observer.shutdown()
    logged = list(can.LogReader(str(tmp_path / "x.mcap")))
    assert [int.from_bytes(m.data[:2], "little") for m in logged] == list(range(2000))
    assert all(m.channel != "None" for m in logged)  # the channel as the bus gave it (a remote bus gives None)


def test_python_cans_size_rotation_rotates_mcap(tmp_path):
    """python-can's SizedRotatingLogger, which rotates by the writer's file_size(), given .mcap: every file
    a whole log, every frame in exactly one of them. (`python -m can.logger -s` itself refuses .mcap:
    python-can 4.6.1 rotates only the formats of a closed set.)"""
    from hil.log.writer import SizedRotatingMcapLogger

    with SizedRotatingMcapLogger(base_filename=str(tmp_path / "rotated.mcap"), max_bytes=40_000) as logger:
        for k in range(6000):
            logger(can.Message(timestamp=k * 1e-3, arbitration_id=0x123, is_extended_id=False,
                               data=k.to_bytes(2, "little") + os.urandom(6)))
    parts = sorted(tmp_path.glob("rotated*.mcap"))
    assert len(parts) > 3
    counts = [int.from_bytes(m.data[:2], "little") for p in parts for m in can.LogReader(str(p))]
    assert sorted(counts) == list(range(6000))


@pytest.mark.slow
def test_can_player_replays_our_file_onto_a_bus(tmp_path, fmu_path):
    from hil.running.runner import run_scenario
    from hil.scenario.library import load_scenario
    from tests.support.bench import short

    run_scenario(short(load_scenario(PAPER_FILE), 5.0), tmp_path)
    expected = len(list(can.LogReader(str(tmp_path / "run.mcap"))))
    with confined_bus() as config:
        listener = can.Bus(**config)
        player = python_can("player", "-i", "remote", "-c", str(config["channel"]), "--ignore-timestamps",
                            str(tmp_path / "run.mcap"), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        got = 0
        end = time.monotonic() + 60
        while got < expected and time.monotonic() < end:
            got += listener.recv(timeout=0.5) is not None
        player.wait(timeout=30)
        listener.shutdown()
    assert got == expected == rig_frames(50) + autopilot_frames(50)


KILLED_WRITER = """
import sys, can
from hil.log.writer import McapWriter
writer = McapWriter(sys.argv[1])
for k in range(int(sys.argv[2])):
    writer(can.Message(timestamp=k * 1e-3, arbitration_id=0x7F0, is_extended_id=False, data=k.to_bytes(4, "little")))
print("written", flush=True)
sys.stdin.read()
"""


@pytest.mark.parametrize("frames", [1, 700, 5000])
def test_a_writer_killed_loses_at_most_the_chunk_it_was_filling(tmp_path, frames):
    """The writer's guarantee, by construction: killed with SIGKILL after handing it `frames` frames, its
    file holds the first of them in order, whole, and what is lost fits in the one chunk being filled."""
    from hil.log.writer import CHUNK_BYTES

    path = tmp_path / "killed.mcap"
    child = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(path), str(frames)], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "written"
    child.kill()
    child.wait()
    kept = [int.from_bytes(m.data, "little") for m in McapReader(path)]
    assert kept == list(range(len(kept)))  # a prefix, in order, nothing made up
    one = can.Message(timestamp=(frames - 1) * 1e-3, arbitration_id=0x7F0, is_extended_id=False,
                      data=(frames - 1).to_bytes(4, "little"))
    record_bytes = len(json.dumps(record.record(record.Values(*record.values(one))))) + 31  # MCAP message header
    assert (frames - len(kept)) * record_bytes <= CHUNK_BYTES
    assert frames < 5000 or kept  # past a few chunks, some of them are on the disk


def test_inspect_times_a_log_of_another_writer_by_its_frames(tmp_path, capsys):
    """A log can.Logger wrote (as logconvert does) in a second: its duration is its frames' span."""
    from hil.cli import main

    path = tmp_path / "converted.mcap"
    with can.Logger(str(path)) as writer:
        for k in range(1000):
            writer(can.Message(timestamp=1_700_000_000.0 + k * 0.1, arbitration_id=0x123, data=b"\x01"))
    assert main(["inspect", str(path), "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts["time_base"] == "frame timestamps" and facts["simulated_duration_s"] is None
    assert facts["wall_duration_s"] == pytest.approx(99.9)
    assert main(["inspect", str(path)]) == 0
    assert "99.900 s of frame timestamps" in " ".join(capsys.readouterr().out.split())  # as the table wrapped it


def test_python_cans_reader_warns_of_a_cut_log_through_python_cans_logger(tmp_path, caplog):
    path = tmp_path / "whole.mcap"
    with can.Logger(str(path)) as writer:
        for k in range(5000):
            writer(can.Message(timestamp=k * 1e-3, arbitration_id=0x123, data=os.urandom(8)))
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with caplog.at_level("WARNING", logger="can"):
        read = list(can.LogReader(str(cut)))
    assert 0 < len(read) < 5000
    warned = [r for r in caplog.records if r.name.startswith("can") and r.levelname == "WARNING"]
    assert len(warned) == 1 and "cut.mcap is damaged or cut short" in warned[0].getMessage()
    caplog.clear()
    with caplog.at_level("WARNING", logger="can"):
        assert len(list(can.LogReader(str(path)))) == 5000
    assert not caplog.records  # a whole log reads without a word
