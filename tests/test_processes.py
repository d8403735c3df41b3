"""The separate-process bus and the processes of a run: a bus server that serves the bus and nothing else,
to nobody without the run's secret; and whichever signal hits whichever process of a run, no process
and no listening port of it left 5 s later, and a log that keeps what was recorded."""

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from collections import Counter

import can
import pytest

from hil.icd.bus import BusSetupError, open_bus
from hil.icd.bus_server import confined_bus
from hil.log.reader import read_run
from tests.support.bench import PAPER_FILE, rig_frames
from tests.support.processes import (
    alive,
    command_line,
    descendants,
    environment,
    frames_so_far,
    interruptible,
    listening,
    wait_settled,
    wait_until,
)


def http_get(port: int, path: str, headers: str = "") -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
        s.sendall(f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\n{headers}\r\n".encode())
        return s.recv(65536)


def server_pid() -> int:
    return next(p for p in descendants(os.getpid()) if "hil.icd.bus_server" in command_line(p))


def test_the_bus_server_serves_the_bus_and_nothing_else(tmp_path):
    with confined_bus() as config:
        url = str(config["channel"])
        port = int(url.split(":")[2].split("/")[0])
        secret = url.rsplit("/", 1)[1]
        pid = server_pid()
        assert secret not in command_line(pid), "the secret must not be on a command line others can read"
        assert port in listening(pid)
        local = [line.split()[1] for line in open("/proc/net/tcp").read().splitlines()[1:]
                 if line.split()[3] == "0A" and int(line.split()[1].rpartition(":")[2], 16) == port]
        assert local == [f"0100007F:{port:04X}"]  # 127.0.0.1 only, never 0.0.0.0
        for path in ("/../../../../../../etc/passwd", "/index.html", "/", f"/{secret}"):  # no file, no web page
            reply = http_get(port, path)
            assert reply.startswith(b"HTTP/1.1 403") and b"root:" not in reply, reply[:200]
        upgrade = "Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n" \
                  "Sec-WebSocket-Version: 13\r\n"
        assert http_get(port, "/", upgrade).startswith(b"HTTP/1.1 403")  # a client without the secret
        assert http_get(port, "/wrong-secret", upgrade).startswith(b"HTTP/1.1 403")
        with pytest.raises(BusSetupError, match="cannot open bus"):
            open_bus({"interface": "remote", "channel": f"ws://127.0.0.1:{port}/"})
        a, b = open_bus(config), open_bus(config)  # with it, two nodes share the bus
        a.send(can.Message(arbitration_id=0x123, data=b"\x01\x02", is_extended_id=False))
        got = b.recv(timeout=5)
        assert got is not None and got.arbitration_id == 0x123
        a.shutdown()
        b.shutdown()
    assert wait_until(lambda: not alive(pid) and port not in listening(), 5)


def start_run(out, duration: float = 30.0) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "hil", "run", str(PAPER_FILE), "--bus", "processes", "--pacing",
                             "realtime", "--duration", str(duration), "--out", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=interruptible)


def role(pid: int) -> str:
    line = command_line(pid)
    return next((name for module, name in (("hil.icd.bus_server", "server"), ("hil.flight.process", "autopilot"),
                                           ("hil.log.writer_process", "writer"), ("hil.reporting.plots", "plotter"))
                 if module in line), "?")


@pytest.mark.slow
@pytest.mark.parametrize(("fault", "code"), [
    ("SIGTERM to the bench", 143), ("SIGINT to the process group", 130), ("SIGKILL of the bench", -9),
    ("SIGKILL of the autopilot", 1), ("SIGKILL of the server", 3), ("SIGKILL of the writer", 3),
])
def test_no_process_or_port_of_a_run_outlives_it(tmp_path, fmu_path, fault, code):
    run = start_run(tmp_path, duration=8.0)  # the bench outlives a dead autopilot: the run goes to its end
    try:
        assert wait_until(lambda: frames_so_far(tmp_path / "run.partial.mcap") > 200, 60), run.stderr
        helpers = {role(p): p for p in descendants(run.pid)}
        assert set(helpers) == {"server", "autopilot", "writer", "plotter"}, helpers
        assert "HIL_BUS_SECRET" not in environment(helpers["autopilot"])  # only the server holds it as such
        ports = listening(helpers["server"])
        assert ports
        if fault == "SIGTERM to the bench":
            run.send_signal(signal.SIGTERM)
        elif fault == "SIGINT to the process group":
            os.killpg(run.pid, signal.SIGINT)
        elif fault == "SIGKILL of the bench":
            run.kill()
        else:
            os.kill(helpers[fault.rsplit(" ", 1)[1]], signal.SIGKILL)
        _, err = run.communicate(timeout=60)
        assert run.returncode == code, err
        assert "Traceback" not in err
        gone = wait_until(lambda: not any(alive(p) for p in helpers.values()) and not ports & listening(), 5)
        assert gone, {name: alive(p) for name, p in helpers.items()}
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(run.pid, signal.SIGKILL)
    verdict = code == 1  # a run that reached its verdict swapped its log in; any other left it unfinished
    log = read_run(tmp_path / ("run.mcap" if verdict else "run.partial.mcap"))
    assert (tmp_path / "run.partial.mcap").exists() != verdict
    assert log.frame_count > 200
    assert log.complete == (fault != "SIGKILL of the writer")
    if fault == "SIGKILL of the autopilot":
        summary = __import__("json").loads((tmp_path / "summary.json").read_text())
        assert summary["autopilot_died"] and "the flight computer died" in summary["failures"][0]
    if code == 3:
        assert "internal error" in err and "the traceback is in" in err


@pytest.mark.slow
@pytest.mark.parametrize("with_writer", [False, True], ids=["rig-only", "rig-and-writer"])
def test_sigkill_half_way_keeps_a_readable_log_of_frames_that_were_on_the_bus(tmp_path, fmu_path, with_writer):
    """The rig and autopilot as their own processes (`hil rig`, `hil autopilot`) on a bus server the test
    hosts, given the bus through python-can's environment variables; the test records the frames on the
    bus, kills the rig with SIGKILL half-way and reads back. Killed alone, the rig leaves its MCAP
    writer to finish the file; killed with its writer, the file ends at its last flushed chunk. How many
    frames the writer had received by then depends on the machine's load; what it wrote does not (the
    writer's own guarantee is tested by construction in test_python_can_format)."""
    with confined_bus() as config:
        env = {**os.environ, "CAN_INTERFACE": "remote", "CAN_CHANNEL": str(config["channel"])}
        counter_bus = open_bus(config)
        seen: list[tuple[int, bytes]] = []

        class Count(can.Listener):
            def on_message_received(self, msg):
                seen.append((msg.arbitration_id, bytes(msg.data)))

        notifier = can.Notifier(counter_bus, [Count()])
        autopilot = subprocess.Popen([sys.executable, "-m", "hil", "autopilot", str(PAPER_FILE)], env=env,
                                     stdout=subprocess.PIPE, text=True)
        assert autopilot.stdout.readline().strip() == "autopilot node ready"
        rig = subprocess.Popen([sys.executable, "-m", "hil", "rig", str(PAPER_FILE), "--out", str(tmp_path)],
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        half = rig_frames(1000)
        while len(seen) < half and rig.poll() is None:
            time.sleep(0.001)
        writer = [p for p in descendants(rig.pid) if role(p) == "writer"]
        assert len(writer) == 1, "the rig runs one MCAP writer process"
        rig.kill()
        if with_writer:
            os.kill(writer[0], signal.SIGKILL)
        rig.wait()
        assert wait_settled(lambda: len(seen), quiet=0.3, timeout=10)  # frames in flight through the server
        notifier.stop()
        counter_bus.shutdown()
        autopilot.terminate()
        autopilot.communicate(timeout=10)
    assert half <= len(seen) < 2 * half, "the rig must die half-way"
    partial = tmp_path / "run.partial.mcap"
    assert not (tmp_path / "run.mcap").exists()  # a killed run never swaps its log in
    assert wait_until(lambda: with_writer or read_run(partial).complete, 10)  # the writer finishing
    log = read_run(partial)
    assert log.complete != with_writer
    logged = Counter((f.arbitration_id, bytes(f.data)) for f in log.frames)
    assert logged and not logged - Counter(seen)  # every logged frame was on the bus: nothing made up


@pytest.mark.slow
def test_a_split_run_compares_agree_with_the_same_run_in_one_process(tmp_path, fmu_path):
    """`hil rig` and `hil autopilot` in two processes on a confined bus fly the frames `hil run` flies; what
    the rig cannot measure of a flight computer it sees only on the bus is "not measured", not a
    difference."""
    from tests.support.cli import cli

    with confined_bus() as config:
        env = {**os.environ, "CAN_INTERFACE": "remote", "CAN_CHANNEL": str(config["channel"])}
        autopilot = subprocess.Popen([sys.executable, "-m", "hil", "autopilot", "rest_to_rest"], env=env,
                                     stdout=subprocess.PIPE, text=True)
        assert autopilot.stdout.readline().strip() == "autopilot node ready"
        rig = subprocess.run([sys.executable, "-m", "hil", "rig", "rest_to_rest", "--duration", "5", "--out",
                              str(tmp_path / "split")], env=env, capture_output=True, text=True, timeout=300)
        autopilot.terminate()
        autopilot.communicate(timeout=10)
    assert rig.returncode == 1, rig.stderr  # 5 s of an 80 s slew
    code, _, err = cli("run", "rest_to_rest", "--duration", "5", "--out", tmp_path / "one")
    assert code == 1, err
    code, printed, _ = cli("compare", tmp_path / "split", tmp_path / "one")
    assert code == 0 and printed.rstrip().endswith("AGREE"), printed
    assert "h_inertial" in printed and "frames_received_by_autopilot" in printed  # shown, as not measured
