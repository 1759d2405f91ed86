"""What the two viser pages share: the server's URL, its background loop, a clean stop.

:class:`ServedPage` is the base of :class:`twin.apps.viewer.LogViewer` and
:class:`twin.apps.viewer_live.LiveViewer`; :func:`serve_until_interrupt` keeps one open until
Ctrl-C. Servers bind to loopback unless a host is asked for.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import viser

__all__ = ["DEFAULT_HOST", "ServedPage", "serve_until_interrupt"]

DEFAULT_HOST = "127.0.0.1"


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
    """Print ``message`` (with the URL), keep ``page`` served until Ctrl-C, then stop it."""
    with page:
        echo(f"{message} at {page.url}  (Ctrl-C to stop)")
        try:
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            echo("stopping the viewer")
