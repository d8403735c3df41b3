"""The separate-process bus: python-can-remote's server hosting a virtual bus, confined to the run that
starts it. python-can-remote 0.3's own server binds 0.0.0.0 by default, serves any file of the machine
to any local client through its web page handler (path traversal), and lets any local process join the
bus. This one binds 127.0.0.1 only, answers nothing but a WebSocket upgrade on the run's secret path
(everything else, its web page included, gets 403), and exits with the bench. Its clients are plain
python-can `remote` buses; the secret reaches them in the environment, never on a command line."""

from __future__ import annotations

import contextlib
import hmac
import os
import secrets
import signal
import socketserver
import subprocess
import sys
import threading
import typing
from collections.abc import Iterator
from http.server import HTTPServer

from can_remote.server import ClientRequestHandler
from can_remote.websocket import WebsocketClosed

from hil import child_process
from hil.icd.bus import BusSetupError

SECRET = "HIL_BUS_SECRET"
CHANNEL = "HIL_BUS_CHANNEL"
LISTENING = "listening on port "


class ConfinedHandler(ClientRequestHandler):
    """A WebSocket upgrade on the secret path joins the bus; any other request is refused."""

    def do_GET(self) -> None:
        secret = typing.cast(ConfinedServer, self.server).secret
        upgrade = self.headers.get("Upgrade", "").lower() == "websocket"
        if upgrade and hmac.compare_digest(self.path.encode(), f"/{secret}".encode()):
            self.start_websocket()
        else:
            self.send_error(403)

    do_HEAD = do_POST = do_PUT = do_DELETE = do_OPTIONS = do_GET


class ConfinedServer(socketserver.ThreadingMixIn, HTTPServer):
    daemon_threads = True

    def handle_error(self, request: object, client_address: object) -> None:
        """A request whose client vanished (a broken connection) ends quietly; anything else as usual."""
        error = sys.exc_info()[1]
        if not isinstance(error, OSError | WebsocketClosed):
            super().handle_error(request, client_address)  # type: ignore[arg-type]

    def __init__(self, secret: str, channel: str) -> None:
        self.secret = secret
        # what every client's bus is, whatever it asks for: the one virtual channel, timestamps kept
        self.config = {"interface": "virtual", "channel": channel, "preserve_timestamps": True}
        self.clients: list = []  # python-can-remote's handler registers its client protocols here
        super().__init__(("127.0.0.1", 0), ConfinedHandler)


def _quiet_on_a_vanished_client(args: threading.ExceptHookArgs) -> None:
    """A client killed mid-run (a SIGKILLed node) ends python-can-remote's thread sending to it with a
    broken connection: that is the client's news, told by whoever watches it, not a traceback of the
    server's on the bench's stderr. Anything else is still printed."""
    if issubclass(args.exc_type, OSError | WebsocketClosed):
        return
    threading.__excepthook__(args)


def serve() -> None:
    """Body of the server process: print the port, serve until SIGTERM or the bench's death."""
    child_process.die_with_parent()
    threading.excepthook = _quiet_on_a_vanished_client
    server = ConfinedServer(os.environ[SECRET], os.environ[CHANNEL])
    signal.signal(signal.SIGTERM, lambda *_: threading.Thread(target=server.shutdown).start())
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the bench, not the terminal, ends it
    print(f"{LISTENING}{server.server_address[1]}", flush=True)
    with server:
        server.serve_forever(poll_interval=0.1)


@contextlib.contextmanager
def confined_bus(timeout: float = 10.0) -> Iterator[dict]:
    """Start the server; yield the python-can configuration of a client bus (secret included); stop it."""
    secret = secrets.token_urlsafe(24)
    env = {SECRET: secret, CHANNEL: f"hil-{secrets.token_hex(4)}"}
    server = child_process.start("hil.icd.bus_server", env=env, stdout=subprocess.PIPE, text=True)
    try:
        line = _first_line(server, timeout)
        if not line.startswith(LISTENING):
            raise BusSetupError(f"the bus server did not start (exit code {server.poll()}, said {line!r})")
        port = int(line.removeprefix(LISTENING))
        yield {"interface": "remote", "channel": f"ws://127.0.0.1:{port}/{secret}"}
    finally:
        child_process.stop(server)
        if server.stdout:
            server.stdout.close()


def _first_line(process: subprocess.Popen, timeout: float) -> str:
    lines: list[str] = []
    stream = process.stdout
    assert stream is not None
    reader = threading.Thread(target=lambda: lines.append(stream.readline()), daemon=True)
    reader.start()
    reader.join(timeout)
    return lines[0].strip() if lines else ""


if __name__ == "__main__":
    serve()
