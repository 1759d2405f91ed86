"""Stream a run's log channels live to Foxglove over foxglove-sdk's WebSocket server.

``aero2-twin run --live`` (and ``view --live --foxglove-port N``) serve the same channels
as the log file (signals, ``/aero2/tf``, ``/aero2/scene``) on ``ws://HOST:PORT``; in the
Foxglove app: *Open connection* -> *Foxglove WebSocket* -> that address, then import the
shipped layout (``twin/io/foxglove_layout.json``).

The server binds to 127.0.0.1 unless told otherwise; any other host is reachable from the
network and gets a warning. ``speed`` paces the stream (simulated seconds per wall second,
1 = real time, 0 = as fast as the run goes): a block of messages is sent once the wall clock
has reached its simulated time, so a run faster than real time is slowed to ``speed``.
Messages keep the log's times (ns from the start of the run).
"""

from __future__ import annotations

import ipaddress
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np

from twin.core.errors import ScenarioError
from twin.io.mcap_bulk import ChannelSpec

__all__ = ["LiveStream", "DEFAULT_HOST", "DEFAULT_PORT", "is_loopback"]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765  # Foxglove's default WebSocket port


def is_loopback(host: str) -> bool:
    """Whether ``host`` names this machine only (``localhost``, 127.0.0.0/8, ::1)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class LiveStream:
    """A foxglove-sdk WebSocket server with one channel per log channel (``specs``).

    Use :meth:`sink` as a :data:`twin.io.log_stream.Sink`; :meth:`close` stops the server.
    Its own SDK context: nothing else logged in the process reaches it."""

    def __init__(self, specs: Sequence[ChannelSpec], *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 speed: float = 1.0, name: str = "aero2-twin",
                 warn: Callable[[str], None] = lambda line: print(line, file=sys.stderr)) -> None:
        import foxglove

        if not 0 <= port < 65536:
            raise ScenarioError("--live-port", "", f"expected 0-65535, got {port}")
        if speed < 0:
            raise ScenarioError("--live-speed", "", f"expected >= 0 (0: unpaced), got {speed:g}")
        if not is_loopback(host):
            warn(f"aero2-twin: warning: the live stream listens on {host}:{port}, reachable from the network "
                 "(unauthenticated); use 127.0.0.1 to keep it on this machine")
        self.speed = float(speed)
        self._host = host
        self._context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=self._context)
        except Exception as err:  # noqa: BLE001 - the SDK raises its own error types for a taken port
            raise ScenarioError("--live-port", "", f"cannot serve on {host}:{port}: {err}") from None
        self._channels = {
            s.topic: foxglove.Channel(s.topic, schema=foxglove.Schema(name=s.schema_name, encoding=s.schema_encoding,
                                                                       data=s.schema),
                                      message_encoding=s.message_encoding, context=self._context)
            for s in specs}
        self._wall0: float | None = None

    @property
    def url(self) -> str:
        """The address to open in Foxglove (``ws://HOST:PORT``)."""
        return f"ws://{self._host}:{self.server.port}"

    def sink(self, topic: str, log_ns: np.ndarray, messages: Sequence[bytes]) -> None:
        """Send one block of a topic (waits first until the wall clock reaches its time at ``speed``)."""
        if not len(messages):
            return
        if self.speed > 0:
            now = time.monotonic()
            if self._wall0 is None:
                self._wall0 = now - log_ns[0] * 1e-9 / self.speed
            ahead = self._wall0 + log_ns[-1] * 1e-9 / self.speed - now
            if ahead > 0:
                time.sleep(ahead)
        channel = self._channels[topic]
        for ns, msg in zip(log_ns.tolist(), messages):
            channel.log(msg, log_time=ns)

    def restart(self) -> None:
        """The stream's clock starts again (a reset run begins at t = 0)."""
        self._wall0 = None

    def close(self) -> None:
        for channel in self._channels.values():
            channel.close()
        self.server.stop()
