"""What the two viser pages share: the server's URL, its background loop, a clean stop.

:class:`ServedPage` is the base of :class:`twin.apps.viewer.LogViewer` and
:class:`twin.apps.viewer_live.LiveViewer`; :func:`serve_until_interrupt` keeps one open until
Ctrl-C (or another terminating signal, which it passes on: the command exits 128 + N).
Servers bind to loopback unless a host is asked for; :func:`check_host` refuses, within
:data:`RESOLVE_TIMEOUT_S`, a host this machine cannot bind, and says when the page is
open to the network.
"""

from __future__ import annotations

import ipaddress
import socket
import threading
import time
from collections.abc import Callable

import viser

__all__ = ["DEFAULT_HOST", "RESOLVE_TIMEOUT_S", "ServedPage", "serve_until_interrupt", "check_host"]

DEFAULT_HOST = "127.0.0.1"
RESOLVE_TIMEOUT_S = 1.0
"""Longest wait for a host name to resolve, s."""


def _addresses(host: str) -> list[str]:
    """The IP addresses of ``host`` (an address or a name resolved within
    :data:`RESOLVE_TIMEOUT_S`); ``ValueError`` with the reason otherwise."""
    try:
        return [str(ipaddress.ip_address(host.strip("[]")))]
    except ValueError:
        pass
    if not host or host.replace(".", "").isdigit() or any(c.isspace() for c in host):
        raise ValueError("expected an IP address of this machine or a host name")
    found: list = []

    def resolve() -> None:
        try:
            found.extend({info[4][0] for info in socket.getaddrinfo(host, None, type=socket.SOCK_STREAM)})
        except (OSError, UnicodeError) as err:
            found.append(err)

    worker = threading.Thread(target=resolve, daemon=True)
    worker.start()
    worker.join(RESOLVE_TIMEOUT_S)
    if not found:
        raise ValueError(f"the name did not resolve within {RESOLVE_TIMEOUT_S:g} s")
    if isinstance(found[0], Exception):
        raise ValueError(f"the name does not resolve ({getattr(found[0], 'strerror', None) or found[0]})")
    return sorted(found)


def check_host(host: str) -> str | None:
    """Refuse (``ValueError``, one line) a host the viewer cannot bind on this machine;
    return a warning when the page is served beyond loopback (None: loopback only)."""
    addresses = _addresses(host)
    for address in addresses:
        family = socket.AF_INET6 if ":" in address else socket.AF_INET
        try:
            with socket.socket(family, socket.SOCK_STREAM) as probe:
                probe.bind((address, 0))
        except OSError as err:
            raise ValueError(f"cannot listen on {address} ({err.strerror or err}); expected an address of "
                             "this machine, such as 127.0.0.1") from None
    if all(ipaddress.ip_address(a).is_loopback for a in addresses):
        return None
    everywhere = any(ipaddress.ip_address(a).is_unspecified for a in addresses)
    return (f"the viewer listens on {host} ({'every network interface' if everywhere else 'a network interface'}): "
            "anyone who can reach this machine can open it; --host 127.0.0.1 keeps it local")


class ServedPage:
    """A viser server and the thread that drives its page (started by the subclass)."""

    server: viser.ViserServer
    _stop: threading.Event
    _thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    def close(self) -> None:
        """Stop the page's thread and the server."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.server.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def serve_until_interrupt(page: ServedPage, message: str, echo: Callable[[str], None] = print) -> None:
    """Print ``message`` (with the URL), keep ``page`` served until Ctrl-C or another signal,
    then stop it and let the interruption go on (the command's exit status names it)."""
    with page:
        echo(f"{message} at {page.url}  (Ctrl-C to stop)")
        try:
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            echo("stopping the viewer")
            raise
