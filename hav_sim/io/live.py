"""A live view of a run: a log's channels and messages served over Foxglove's WebSocket protocol as they are written.

:class:`LiveServer` is a :class:`~hav_sim.io.mcap_log.LogWriter` mirror: every channel the
writer registers and every message it writes passes through the writer's one registration
and one message point, which hands the same topic, schemas, encoding, log time and bytes to
the server. The file and the live view therefore carry the same messages, and the file is
written exactly as without a server.

Messages are sent as they are produced, not paced to simulated time: a run is never slowed
to wait for a viewer. A client that subscribes late (or after the run) is sent the latest
message of the channel (the scene, the last poses, the last block and plot sample) unless
a newer one reaches it first, so it sees the current state at once. The server speaks the
Foxglove SDK's WebSocket protocol (the ``foxglove.websocket.v1`` messages, under the
subprotocol name ``foxglove.sdk.v1`` that current Foxglove clients offer), from the
optional package ``foxglove-sdk`` (``pip install 'hav-sim[live]'``).
"""

from __future__ import annotations

import contextlib
import socket
import threading
import time

from hav_sim.errors import HavSimError
from hav_sim.io._closing import Closing
from hav_sim.io._mcap_writer import MIRROR
from hav_sim.validate import optional

__all__ = [
    "BACKLOG_MESSAGES",
    "DEFAULT_PORT",
    "READVERTISE_DELAY_S",
    "REPLAY_DELAY_S",
    "START_DELAY_S",
    "LiveServer",
    "check_port",
    "serving",
]

#: The port Foxglove offers by default for a WebSocket connection (``ws://localhost:8765``).
DEFAULT_PORT = 8765
#: How long after a writer's first channel the server starts, s: its start registers every
#: channel at once, and a client that connects after that finds them all in its first
#: advertisement (see :class:`LiveServer`).
START_DELAY_S = 0.2
#: How long after a subscription the channel's latest message is sent to the new client, s.
#: The SDK may call back before the client's subscription takes messages (foxglove-sdk
#: pull request 533), and a message sent then is lost; this is well past that window.
REPLAY_DELAY_S = 0.1
#: How long after a channel made while clients are connected it is advertised once more to
#: a client that has not taken it, s (see :class:`LiveServer`).
READVERTISE_DELAY_S = 0.5
#: Messages queued per client before the oldest is dropped: a whole short run (a 2 s shaker
#: run is about 2,100 messages), so that a client on the same machine misses none.
BACKLOG_MESSAGES = 1 << 15


def check_port(port, field: str = "--port") -> int:
    """A TCP port to serve on: an integer from 0 to 65535, 0 for any free port.

    Parameters
    ----------
    port : int
        The port.
    field : str
        The option or field it came from, for the error.

    Returns
    -------
    int
        ``port``.

    Raises
    ------
    HavSimError
        If ``port`` is not an integer from 0 to 65535.

    Examples
    --------
    >>> check_port(8765)
    8765
    >>> check_port(70000)
    Traceback (most recent call last):
    ...
    hav_sim.errors.HavSimError: --port: must be an integer from 0 to 65535 (0: any free port), got 70000
    """
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise HavSimError(f"{field}: must be an integer from 0 to 65535 (0: any free port), got {port!r}")
    return port


def _listener(base: type, server: LiveServer):
    """The server's callbacks (a subclass of the SDK's ``ServerListener``): who takes which channel."""

    class Listener(base):
        def on_subscribe(self, client, channel) -> None:
            server._subscribed(client.id, channel.id)

        def on_unsubscribe(self, client, channel) -> None:  # also when the client goes
            server._subscriptions.get(client.id, set()).discard(channel.id)

    return Listener()


def _later(seconds: float, call, *args) -> threading.Timer:
    """Call ``call(*args)`` on a daemon thread after ``seconds``."""
    timer = threading.Timer(seconds, call, args)
    timer.daemon = True
    timer.start()
    return timer


def _free_port(host: str, port: int, field: str) -> int:
    """Bind ``host:port`` once to see that the server will be able to (0: pick a free port); the port."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((host, port))
        except OSError as exc:
            raise HavSimError(f"{field}: cannot serve on {host}:{port}: {exc.strerror or exc}") from None
        return probe.getsockname()[1]


class LiveServer(Closing):
    """A Foxglove WebSocket server that mirrors the logs written while it runs.

    Parameters
    ----------
    port : int
        TCP port, 0 for any free one (:attr:`port` says which).
    host : str
        Address to listen on; the default serves this machine only.
    field : str
        The option the port came from, for the errors.

    Raises
    ------
    HavSimError
        If the port is not an integer from 0 to 65535, cannot be bound (in use, not
        permitted), or ``foxglove-sdk`` is not installed (naming the extra ``live``).

    Notes
    -----
    Use :func:`serving` to have every :class:`~hav_sim.io.mcap_log.LogWriter` opened in a
    ``with`` block mirror to the server; or pass the server as ``LogWriter(mirror=...)``.

    The port is checked at once, but the server accepts connections from shortly after
    the log's start on (:meth:`start`): a client then finds every channel the writer
    registered at its start in its first advertisement. The SDK advertises a channel made
    while a client is connected before it records the channel, and a subscription that
    arrives in between is refused ("Unknown channel ID"); such a late channel (the
    tool's ``/hav/blows``) is advertised once more after :data:`READVERTISE_DELAY_S` to a
    client that has not taken it. Channels are keyed by the writer's channel ids: a
    second writer's channels replace the first's.
    """

    def __init__(self, port: int = DEFAULT_PORT, host: str = "127.0.0.1", *, field: str = "--port"):
        check_port(port, field)
        self._foxglove = optional("foxglove", "--live")
        self.host, self._field = host, field
        self.port: int = _free_port(host, port, field)
        self._context = self._foxglove.Context()  # channels of this server only, not the SDK's global ones
        self._server = None
        self._closed = False
        self._start_lock = threading.Lock()
        self._start_timer: threading.Timer | None = None
        self._start_error: HavSimError | None = None  # from a start on the timer, raised at the next message
        self._lock = threading.Lock()  # between the run's messages and a re-advertisement
        self._channels: dict[int, object] = {}  # the writer's channel id -> the SDK's channel
        self._specs: dict[int, tuple[str, dict]] = {}  # the writer's channel id -> how to make it again
        self._by_sdk_id: dict[int, object] = {}  # the SDK's channel id -> the channel, for the callbacks
        self._latest: dict[int, tuple[int, int, bytes]] = {}  # the SDK's channel id -> (count, log time ns, data)
        self._subscriptions: dict[int, set[int]] = {}  # client id -> the SDK channel ids it takes

    @property
    def url(self) -> str:
        """The address a client connects to, ``ws://HOST:PORT``.

        Returns
        -------
        str
        """
        return f"ws://{self.host}:{self.port}"

    def start(self) -> None:
        """Accept clients now; a second call does nothing.

        Called :data:`START_DELAY_S` after a writer's first channel (its start registers
        them all at once), at its first message, or by :meth:`hold`, whichever comes first.

        Raises
        ------
        HavSimError
            If the port was taken since it was checked.
        """
        with self._start_lock:
            if self._server is None and not self._closed:
                self._server = self._started()

    def _started(self):
        """The SDK's running server on the checked port."""
        try:
            return self._foxglove.start_server(
                name="hav-sim",
                host=self.host,
                port=self.port,
                context=self._context,
                server_listener=_listener(self._foxglove.websocket.ServerListener, self),
                message_backlog_size=BACKLOG_MESSAGES,
            )
        except (RuntimeError, OSError) as exc:  # the SDK reports a bind failure as RuntimeError
            why = str(exc).removeprefix("FoxgloveError: ").removeprefix("Failed to bind port: ")
            raise HavSimError(f"{self._field}: cannot serve on {self.host}:{self.port}: {why}") from None

    # -- the LogWriter mirror

    def channel(
        self,
        channel_id: int,
        topic: str,
        message_encoding: str,
        schema_name: str,
        schema_encoding: str,
        schema_data: bytes,
        metadata: dict[str, str],
    ) -> None:
        """Advertise a log channel to the clients (called by the LogWriter as it registers one).

        Parameters
        ----------
        channel_id : int
            The writer's id of the channel.
        topic : str
            Its topic.
        message_encoding : str
            ``"protobuf"`` or ``"json"``.
        schema_name : str
            The schema's name, e.g. ``hav_sim.Preview``.
        schema_encoding : str
            ``"protobuf"`` (a binary FileDescriptorSet) or ``"jsonschema"``.
        schema_data : bytes
            The schema, as in the log.
        metadata : dict of str to str
            The channel's metadata (units, rates), as in the log.
        """
        schema = self._foxglove.Schema(name=schema_name, encoding=schema_encoding, data=schema_data)
        self._specs[channel_id] = (
            topic,
            {"schema": schema, "message_encoding": message_encoding, "metadata": dict(metadata)},
        )
        with self._lock:
            sdk_id = self._make(channel_id)
        if self._server is not None:  # made while clients may be connected: see the class notes
            _later(READVERTISE_DELAY_S, self._readvertise, channel_id, sdk_id)
        elif self._start_timer is None:
            self._start_timer = _later(START_DELAY_S, self._start_on_timer)

    def _start_on_timer(self) -> None:
        try:
            self.start()
        except HavSimError as exc:
            self._start_error = exc

    def _make(self, channel_id: int, again: bool = False) -> int:
        """Make the SDK's channel of a writer channel (``again``: a new advertisement, with its latest message).

        Under the lock; returns the SDK's id of the channel.
        """
        old = self._channels.pop(channel_id, None)
        if old is not None:
            old.close()  # unadvertised to the clients
        topic, kwargs = self._specs[channel_id]
        channel = self._foxglove.Channel(topic, context=self._context, **kwargs)
        sdk_id = channel.id()
        self._channels[channel_id] = self._by_sdk_id[sdk_id] = channel
        if again and old is not None and old.id() in self._latest:
            self._latest[sdk_id] = self._latest.pop(old.id())
        return sdk_id

    def _readvertise(self, channel_id: int, sdk_id: int) -> None:
        """On a timer: advertise a late channel once more if a connected client has not taken it."""
        with self._lock:
            current = self._channels.get(channel_id)
            clients = list(self._subscriptions.values())
            if current is None or current.id() != sdk_id or self._closed:
                return
            if any(sdk_id not in taken for taken in clients if taken):
                self._make(channel_id, again=True)

    def message(self, channel_id: int, log_time_ns: int, data: bytes) -> None:
        """Send one message to the subscribed clients (called by the LogWriter as it writes one).

        The first message starts the server if it has not started (:meth:`start`).

        Parameters
        ----------
        channel_id : int
            The writer's id of its channel.
        log_time_ns : int
            Its log time, ns.
        data : bytes
            The message, as in the log.
        """
        if self._start_error is not None:
            raise self._start_error
        if self._server is None:
            self.start()
        with self._lock:
            channel = self._channels[channel_id]
            sdk_id = channel.id()
            count = self._latest[sdk_id][0] + 1 if sdk_id in self._latest else 1
            self._latest[sdk_id] = (count, log_time_ns, data)  # for a client that subscribes later
            channel.log(data, log_time=log_time_ns)

    def _subscribed(self, client_id: int, sdk_channel_id: int) -> None:
        """On the server's thread: note the subscription; have the latest message sent to the client soon."""
        self._subscriptions.setdefault(client_id, set()).add(sdk_channel_id)
        latest = self._latest.get(sdk_channel_id)
        if latest is not None:
            _later(REPLAY_DELAY_S, self._replay, client_id, sdk_channel_id, latest)

    def _replay(self, client_id: int, sdk_channel_id: int, latest: tuple[int, int, bytes]) -> None:
        """Send a subscriber, alone, the message that was the latest when it subscribed.

        Only if no message came since: a later one reached it live, and an older one sent
        after it would go back in time.
        """
        channel = self._by_sdk_id.get(sdk_channel_id)
        if channel is not None and not self._closed and self._latest.get(sdk_channel_id) is latest:
            channel.log(latest[2], log_time=latest[1], sink_id=client_id)

    # -- lifetime

    def hold(self, seconds: float | None = None) -> None:
        """Keep serving (the latest state to new clients) for ``seconds``, or until interrupted.

        Parameters
        ----------
        seconds : float, optional
            How long; None: until a KeyboardInterrupt (Ctrl-C, or SIGTERM/SIGHUP under
            ``hav-sim``).
        """
        self.start()
        if seconds is None:
            while True:
                time.sleep(3600.0)
        time.sleep(seconds)

    def close(self) -> None:
        """Stop the server: the clients are disconnected. A second call does nothing."""
        self._closed = True
        if self._start_timer is not None:
            self._start_timer.cancel()
        with self._start_lock:
            server, self._server = self._server, None
        if server is not None:
            server.stop()


@contextlib.contextmanager
def serving(port: int = DEFAULT_PORT, host: str = "127.0.0.1", *, field: str = "--port"):
    """Serve every log written in the ``with`` block live; stop the server when it ends.

    Parameters
    ----------
    port : int
        TCP port, 0 for any free one.
    host : str
        Address to listen on.
    field : str
        The option the port came from, for the errors.

    Yields
    ------
    LiveServer
        The running server; each :class:`~hav_sim.io.mcap_log.LogWriter` opened inside
        the block mirrors its channels and messages to it.

    Raises
    ------
    HavSimError
        As :class:`LiveServer`.
    """
    with LiveServer(port, host, field=field) as server:
        token = MIRROR.set(server)
        try:
            yield server
        finally:
            MIRROR.reset(token)
