"""The live view: a run's log served while it is written, over Foxglove's WebSocket protocol by the
foxglove-sdk's server. The MCAP writer hands it every message it writes, on the same topic with the same
schema and bytes, so the shipped layout shows a run live as it shows its log; `hil replay RUN.mcap
--live` serves a finished log the same way, paced by its log times.

The server runs where the log is written (the writer process of a streamed run), off the bench's loop,
with a context of its own: nothing else the process logs through the SDK reaches it."""

from __future__ import annotations

import contextlib
import errno
import socket
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

from hil.errors import BadInputError

if TYPE_CHECKING:
    from foxglove.websocket import Client

DEFAULT = "127.0.0.1:8765"
SUBSCRIBE_SETTLE_S = 0.5  # a replay starts once a client's subscriptions have paused this long...
SUBSCRIBE_WAIT_S = 5.0  # ...or this long after its first one, whichever comes first
BACKLOG = 1 << 16  # messages the server holds for a viewer behind (its default, 1024, is 40 ms of a 50 x run)
LINGER_S = 3.0  # a viewer still subscribed when the log ends is served this long more, unless it leaves first
SCHEMA_ENCODINGS = {"json": "jsonschema", "protobuf": "protobuf"}  # a message encoding's schema encoding


def address(text: str) -> tuple[str, int]:
    """HOST:PORT (or PORT alone, on 127.0.0.1) as given to --live; refused with what is wrong."""
    host, _, port = text.rpartition(":")
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 < number < 65536:
        raise BadInputError(f"--live {text}: expected HOST:PORT with a port from 1 to 65535")
    return host or "127.0.0.1", number


def check_free(host: str, port: int) -> None:
    """Refuse an address the server could not bind, before the run starts anything."""
    try:
        family = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0][0]
    except socket.gaierror as error:
        raise BadInputError(f"--live {host}:{port}: no such host ({error.strerror})") from None
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server binds it
        try:
            probe.bind((host, port))
        except OSError as error:
            why = "the port is in use" if error.errno == errno.EADDRINUSE else error.strerror
            raise BadInputError(f"--live {host}:{port}: cannot serve there ({why})") from None


class LiveServer:
    """A Foxglove WebSocket server and its channels, one per topic, made as the first message of each
    arrives (as the MCAP writer registers its channels)."""

    def __init__(self, host: str, port: int, name: str = "spacecraft-hil") -> None:
        import foxglove

        subscribed = self.subscribed = threading.Event()  # set when a client first subscribes to a channel
        self.last_subscription = 0.0  # time.monotonic() of the latest subscription
        viewers: Counter[int] = Counter()  # channels each client subscribes to (a client leaving unsubscribes all)
        self._viewers, self._viewers_lock = viewers, threading.Lock()

        server = self

        class Subscriptions(foxglove.ServerListener):
            def on_subscribe(self, client: Client, channel: object) -> None:
                with server._viewers_lock:
                    viewers[client.id] += 1
                server.last_subscription = time.monotonic()
                subscribed.set()

            def on_unsubscribe(self, client: Client, channel: object) -> None:
                with server._viewers_lock:
                    viewers[client.id] -= 1
                    if viewers[client.id] <= 0:
                        del viewers[client.id]

        self._foxglove = foxglove
        self._context = foxglove.Context()
        self._server = foxglove.start_server(name=name, host=host, port=port, context=self._context,
                                             capabilities=[foxglove.Capability.Time], server_listener=Subscriptions(),
                                             message_backlog_size=BACKLOG)
        self._channels: dict[str, object] = {}
        self._latest = 0

    @property
    def port(self) -> int:
        return self._server.port

    def wait_for_viewer(self) -> None:
        """Until a client has subscribed, and its subscriptions to the other channels have paused for
        SUBSCRIBE_SETTLE_S (a loaded machine spreads them out), at most SUBSCRIBE_WAIT_S after the first."""
        self.subscribed.wait()
        first = self.last_subscription
        while True:
            now = time.monotonic()
            quiet, latest = self.last_subscription + SUBSCRIBE_SETTLE_S, first + SUBSCRIBE_WAIT_S
            if now >= min(quiet, latest):
                return
            time.sleep(min(quiet, latest) - now)

    def advertise(self, topic: str, schema_name: str, message_encoding: str, schema: bytes) -> None:
        """A channel for `topic`, advertised to clients before its first message (a client subscribes
        when it hears of a channel: what is published before then it does not receive)."""
        if topic not in self._channels:
            fox = self._foxglove
            self._channels[topic] = fox.Channel(
                topic, message_encoding=message_encoding, context=self._context,
                schema=fox.Schema(name=schema_name, encoding=SCHEMA_ENCODINGS.get(message_encoding, message_encoding),
                                  data=schema))

    def publish(self, topic: str, schema_name: str, message_encoding: str, schema: bytes, log_time: int,
                data: bytes) -> None:
        self.advertise(topic, schema_name, message_encoding, schema)
        self._channels[topic].log(data, log_time=log_time)  # type: ignore[attr-defined]
        if log_time > self._latest:
            self._latest = log_time
            self._server.broadcast_time(log_time)

    def stop(self) -> None:
        """Close every channel and the server: its port is free once this returns. The server drops what
        it has not sent a viewer when it stops, so a viewer still subscribed, perhaps behind (a run's
        events all come at its end), is served LINGER_S more first, or until it leaves."""
        deadline = time.monotonic() + LINGER_S
        while self._viewers and time.monotonic() < deadline:
            time.sleep(0.05)
        for channel in self._channels.values():
            with contextlib.suppress(Exception):
                channel.close()  # type: ignore[attr-defined]
        self._server.stop()


Message = tuple[str, str, str, bytes, int, bytes]  # topic, schema name, encoding, schema, log time ns, data


def channels_of(path: Path) -> list[tuple[str, str, str, bytes]]:
    """Every channel a log's summary lists (topic, schema name, encoding, schema); none if it has no
    summary (a log cut short: its channels are then advertised as its messages reach them)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    with open(path, "rb") as stream:
        try:
            summary = make_reader(stream).get_summary()
        except (McapError, OSError, ValueError):
            return []
    if summary is None:
        return []
    return [(c.topic, summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else "",
             c.message_encoding, summary.schemas[c.schema_id].data if c.schema_id in summary.schemas else b"")
            for c in summary.channels.values()]


def recorded(path: Path) -> Iterator[Message]:
    """A log's messages in file order (the order they were written), each with its channel's schema."""
    from mcap.records import Channel, Schema
    from mcap.records import Message as Record

    from hil.log.reader import Records

    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[str, str, str, bytes]] = {}
    for item in Records(path):
        if isinstance(item, Schema):
            schemas[item.id] = item
        elif isinstance(item, Channel):
            schema = schemas.get(item.schema_id)
            channels[item.id] = (item.topic, schema.name if schema else "", item.message_encoding,
                                 schema.data if schema else b"")
        elif isinstance(item, Record) and item.channel_id in channels:
            yield (*channels[item.channel_id], item.log_time, item.data)


def serve_log(messages: Iterable[Message], server: LiveServer, speed: float = 1.0,
              progress: Callable[[int], None] | None = None) -> int:
    """A recorded log's messages served with their recorded spacing divided by `speed`."""
    started, first, sent = time.perf_counter(), None, 0
    for topic, schema_name, encoding, schema, log_time, data in messages:
        first = log_time if first is None else first
        pause = started + (log_time - first) / 1e9 / speed - time.perf_counter()
        if pause > 0:
            time.sleep(pause)
        server.publish(topic, schema_name, encoding, schema, log_time, data)
        sent += 1
        if progress:
            progress(sent)
    return sent
