"""The live view through the whole bench: a WebSocket client speaking the subprotocol the foxglove-sdk's
server offers subscribes to every channel a live run (or a replayed log) advertises, and receives what
the run's MCAP holds for the interval it listened, byte for byte and decoded by the advertised schemas;
the port is free once the run ends or is interrupted; an address in use is refused before anything
starts."""

from __future__ import annotations

import base64
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

import pytest
from mcap.reader import make_reader

from tests.support.bench import hil
from tests.support.processes import interruptible, listening, wait_until

pytestmark = pytest.mark.slow
SUBPROTOCOL = "foxglove.sdk.v1"  # what the foxglove-sdk's server accepts (it refuses foxglove.websocket.v1)
MESSAGE_DATA = 1  # the server's binary opcode: subscription id (u32), log time (u64, ns), payload


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class Listener(threading.Thread):
    """Subscribes to each channel as it is advertised and keeps every message, until the server closes;
    with `lag`, it stops reading that long after the first message (a viewer on a loaded machine)."""

    def __init__(self, port: int, lag: float = 0.0) -> None:
        super().__init__(daemon=True)
        self.port, self.lag = port, lag
        self.channels: dict[int, dict] = {}
        self.messages: list[tuple[str, int, bytes]] = []
        self.subprotocol: str | None = None
        self.start()

    def run(self) -> None:
        from websockets.exceptions import ConnectionClosed
        from websockets.sync.client import connect

        assert wait_until(lambda: self.port in listening(), timeout=60)
        with connect(f"ws://127.0.0.1:{self.port}", subprotocols=[SUBPROTOCOL], max_size=None) as ws:
            self.subprotocol = ws.subprotocol
            try:
                for message in ws:
                    if isinstance(message, str):
                        said = json.loads(message)
                        if said["op"] == "advertise":
                            self.channels.update({c["id"]: c for c in said["channels"]})
                            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                                {"id": c["id"], "channelId": c["id"]} for c in said["channels"]]}))
                    elif message[0] == MESSAGE_DATA:
                        subscription, log_time = struct.unpack_from("<IQ", message, 1)
                        self.messages.append((self.channels[subscription]["topic"], log_time, bytes(message[13:])))
                        if len(self.messages) == 1:
                            time.sleep(self.lag)
            except ConnectionClosed:
                pass


def decoded(channel: dict, data: bytes) -> object:
    """A message decoded by the schema its channel advertised: JSON, or protobuf from its descriptor set."""
    if channel["encoding"] == "json":
        return json.loads(data)
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
    pool = descriptor_pool.DescriptorPool()
    for file in files.file:
        pool.Add(file)
    kind = message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))
    return kind.FromString(data)


def logged(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Each channel of the log (with or without messages), its messages in the order written."""
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert summary is not None
        by_topic: dict[str, list[tuple[int, bytes]]] = {c.topic: [] for c in summary.channels.values()}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            by_topic[channel.topic].append((message.log_time, message.data))
    return by_topic


def assert_heard_what_was_logged(heard: Listener, log: Path, whole: bool = False) -> None:
    """Per topic, from the first message the client received on it (`whole`: from the log's first): the
    log's messages, in order."""
    assert heard.subprotocol == SUBPROTOCOL and heard.messages
    received = defaultdict(list)
    for topic, log_time, data in heard.messages:
        received[topic].append((log_time, data))
    kept = logged(log)
    assert {c["topic"] for c in heard.channels.values()} == set(kept)  # every topic of the log advertised
    assert {"/can/frames", "/can/WHEEL_CMD", "/plant/state", "/plant/attitude", "/events"} <= set(received)
    for topic, got in received.items():
        start = kept[topic][0][0] if whole else got[0][0]
        expected = [m for m in kept[topic] if m[0] >= start]
        assert got == expected[:len(got)] and len(got) == len(expected), topic
    by_topic = {c["topic"]: c for c in heard.channels.values()}
    attitude = decoded(by_topic["/plant/attitude"], received["/plant/attitude"][-1][1])
    assert attitude.parent_frame_id == "inertial" and attitude.child_frame_id == "body"  # type: ignore[attr-defined]
    assert "ACQUIRE -> SLEW" in "".join(decoded(by_topic["/events"], d).message  # type: ignore[attr-defined]
                                        for _, d in received["/events"])
    command = decoded(by_topic["/can/WHEEL_CMD"], received["/can/WHEEL_CMD"][-1][1])
    assert isinstance(command, dict) and "voltage_1" in command


def test_a_viewer_that_falls_behind_loses_nothing_the_server_still_holds():
    """A viewer that stops reading for 2 s while a run at 50 x real time goes on (the paper's whole run is
    48 003 messages): the server keeps what it has not sent (hil.log.live.BACKLOG messages, beyond what
    the sockets hold), and the viewer, reading again, gets every message in order. With the server's
    default backlog of 1024 it lost all but about the last thousand and the first."""
    from hil.log.live import BACKLOG, LiveServer

    count = 20_000
    assert count < BACKLOG
    port = free_port()
    server = LiveServer("127.0.0.1", port)
    heard = Listener(port, lag=2.0)
    try:
        server.advertise("/probe", "Probe", "json", b"{}")
        server.wait_for_viewer()
        for k in range(count):  # 1 KiB each: 20 MB, beyond what the sockets' buffers hold
            server.publish("/probe", "Probe", "json", b"{}", 1 + k, json.dumps({"k": k, "pad": "x" * 1024}).encode())
        assert wait_until(lambda: len(heard.messages) >= count, timeout=60), len(heard.messages)
    finally:
        server.stop()
    assert [json.loads(m[2])["k"] for m in heard.messages] == list(range(count))


def test_a_viewer_behind_when_the_log_ends_still_gets_its_end():
    """The server stopped right after its last message, with a viewer 0.5 s behind (a loaded machine; a
    run's events all come at its end) and 20 MB it has not read, beyond what the sockets hold: the viewer
    gets every message. The SDK's server drops what it has not sent when it stops; it dropped a CI run's
    /events for the test's viewer."""
    from hil.log.live import LiveServer

    count, lag = 20_000, 0.5
    port = free_port()
    server = LiveServer("127.0.0.1", port)
    heard = Listener(port, lag=lag)
    server.advertise("/probe", "Probe", "json", b"{}")
    server.wait_for_viewer()
    for k in range(count):
        server.publish("/probe", "Probe", "json", b"{}", 1 + k, json.dumps({"k": k, "pad": "x" * 1024}).encode())
    server.stop()
    heard.join(timeout=30)
    assert not heard.is_alive() and port not in listening()
    assert [json.loads(m[2])["k"] for m in heard.messages] == list(range(count))


def test_a_live_run_serves_what_its_log_holds_and_frees_its_port(tmp_path):
    port = free_port()
    heard = Listener(port)
    run = hil("run", "vadali_junkins_100deg", "--live", f"127.0.0.1:{port}", "--speed", "50",
              "--out", tmp_path / "run")
    assert run.returncode == 0, run.stderr
    assert f"live view on ws://127.0.0.1:{port}" in run.stderr and "paced at 50 x real time" in run.stderr
    heard.join(timeout=30)
    assert not heard.is_alive()  # the server closed the connection when the run ended
    assert port not in listening()
    assert_heard_what_was_logged(heard, tmp_path / "run" / "run.mcap")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert "deadline_misses" not in summary  # paced to be watched: a lock-step run's timing is not scored


def test_a_replayed_log_is_served_as_it_was_logged(tmp_path):
    assert hil("run", "vadali_junkins_100deg", "--out", tmp_path / "run").returncode == 0
    port = free_port()
    heard = Listener(port)
    served = hil("replay", tmp_path / "run" / "run.mcap", "--live", f"127.0.0.1:{port}", "--speed", "50")
    assert served.returncode == 0, served.stderr
    heard.join(timeout=30)
    assert port not in listening()
    assert_heard_what_was_logged(heard, tmp_path / "run" / "run.mcap", whole=True)  # it waited for the client


def test_an_interrupted_live_run_frees_its_port(tmp_path):
    port = free_port()
    heard = Listener(port)
    run = subprocess.Popen([sys.executable, "-m", "hil", "run", "vadali_junkins_100deg", "--live", f"127.0.0.1:{port}",
                            "--out", str(tmp_path / "run")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True, start_new_session=True, preexec_fn=interruptible)
    assert wait_until(lambda: len(heard.messages) > 100, timeout=60)
    os.killpg(run.pid, signal.SIGINT)
    _, err = run.communicate(timeout=60)
    assert run.returncode == 130, err
    heard.join(timeout=30)
    assert not heard.is_alive() and port not in listening()


def test_a_replay_waiting_for_its_viewer_stops_on_ctrl_c(tmp_path):
    """A replay serves no message until a client subscribes; Ctrl-C while it waits: one line, exit 130,
    the port free."""
    assert hil("run", "rest_to_rest", "--duration", "2", "--out", tmp_path / "run").returncode in (0, 1)
    port = free_port()
    replay = subprocess.Popen([sys.executable, "-m", "hil", "replay", str(tmp_path / "run" / "run.mcap"), "--live",
                               f"127.0.0.1:{port}"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True, preexec_fn=interruptible)
    assert wait_until(lambda: port in listening(), timeout=60)
    os.killpg(replay.pid, signal.SIGINT)
    _, err = replay.communicate(timeout=30)
    assert replay.returncode == 130, err
    assert err.strip().splitlines()[-1] == "hil: interrupted" and "Traceback" not in err
    assert port not in listening()


def test_a_live_address_in_use_is_refused_before_anything_starts(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        run = hil("run", "rest_to_rest", "--live", f"127.0.0.1:{port}", "--out", tmp_path / "run")
        replay = hil("replay", tmp_path / "none.mcap", "--live", f"127.0.0.1:{port}")
    assert run.returncode == 2 and run.stderr.strip() == f"hil: --live 127.0.0.1:{port}: cannot serve there " \
                                                         "(the port is in use)", run.stderr
    assert not (tmp_path / "run").exists()
    assert replay.returncode == 2 and replay.stderr.count("\n") == 1, replay.stderr


@pytest.mark.parametrize("given, said", [(["--live", "nohost:x"], "expected HOST:PORT"),
                                         (["--speed", "5"], "--speed paces a lock-step run served --live"),
                                         (["--pacing", "realtime", "--live", "127.0.0.1:1", "--speed", "2"],
                                          "a real-time run keeps real time")])
def test_live_options_refused_with_the_reason(tmp_path, given, said):
    run = hil("run", "rest_to_rest", *given, "--out", tmp_path / "run")
    assert run.returncode == 2 and said in run.stderr and run.stderr.count("\n") == 1, run.stderr
    assert not (tmp_path / "run").exists()
