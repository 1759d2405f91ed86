"""``aero2-twin view``: browse logged runs in a viser web page (3D pose, timeline, plots).

Layout of the page:

* the 3D scene (:mod:`twin.apps.viewer_scene`): the selected run drawn by mjviser from its own
  MJCF, the other runs as translucent ghosts at the same time;
* **Run**: a selector over the logs given on the command line;
* **Timeline**: a time slider (s), play/pause, one-log-tick steps back and forward, a
  playback speed, and a readout of time, angles (deg) and voltages (V);
* uPlot panels (:mod:`twin.apps.viewer_panels`) with a marker at the current time.

The server binds ``127.0.0.1`` unless another host is asked for, prints its URL, opens
no browser and stops on Ctrl-C. Playback runs on one daemon thread at ``FRAME_HZ``;
panels are re-sent at most ``PANEL_HZ`` times a second (they carry the whole series).
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import viser

from twin.io.replay import Replay, load_replays
from twin.apps.viewer_panels import Panel, PanelSpec, panels_for
from twin.apps.viewer_scene import Aero2Scene, set_default_camera
from twin.apps.viewer_server import DEFAULT_HOST, ServedPage, serve_until_interrupt

__all__ = ["LogViewer", "serve_logs", "SPEEDS", "DEFAULT_HOST"]

SPEEDS = ("0.1", "0.25", "0.5", "1", "2", "4", "8")
"""Playback speeds offered (simulated seconds per wall-clock second)."""
FRAME_HZ = 30.0
PANEL_HZ = 8.0
R2D = 180.0 / math.pi


class LogViewer(ServedPage):
    """A viser server showing ``replays``; a context manager that stops the server.

    Args:
        replays: the runs (at least one); the first is selected.
        host: interface to bind (loopback by default).
        port: TCP port (0 picks a free one).
    """

    def __init__(self, replays: Sequence[Replay], *, host: str = DEFAULT_HOST, port: int = 8080) -> None:
        if not replays:
            raise ValueError("LogViewer: expected at least one run")
        self.replays = list(replays)
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self._stop = threading.Event()
        try:
            self.server.gui.configure_theme(control_width="large", show_share_button=False, dark_mode=False)
            set_default_camera(self.server)
            self.scene = self._make_scene()
            self._lock = threading.RLock()
            self.playing = False
            self._panels_dirty = True
            self._last_panels = 0.0
            self._build_gui()
            self._load_panels()
            self.refresh_panels()
            self._thread = threading.Thread(target=self._loop, name="aero2-viewer-playback", daemon=True)
            self._thread.start()
        except BaseException:  # not served if not built: free the port (Ctrl-C included)
            self._stop.set()
            self.server.stop()
            raise

    # -- properties -------------------------------------------------------------------

    @property
    def selected(self) -> Replay:
        return self.replays[self.scene.primary]

    @property
    def t(self) -> float:
        """Current time of the timeline, s."""
        return float(self.timeline.value)

    # -- GUI ------------------------------------------------------------------------

    def _build_gui(self) -> None:
        gui = self.server.gui
        labels = [r.label for r in self.replays]
        with gui.add_folder("Run"):
            self.run_select = gui.add_dropdown("run", labels, initial_value=labels[0],
                                               hint="the run drawn in full; the others are ghosts")
            if len(labels) > 1:
                gui.add_markdown("Other runs: " + ", ".join(
                    f"ghost {k + 1} = {lab}" for k, lab in enumerate(labels[1:])))
        end = max(r.t_end for r in self.replays)
        with gui.add_folder("Timeline"):
            self.timeline = gui.add_slider("time (s)", min=0.0, max=end, step=self._step(), initial_value=0.0)
            self.play_button = gui.add_button("play", icon=viser.Icon.PLAYER_PLAY)
            self.step_buttons = gui.add_button_group("step", ("< back", "forward >"))
            self.speed = gui.add_dropdown("speed (x real time)", SPEEDS, initial_value="1")
            self.readout = gui.add_markdown(self._readout_text(0.0))
        self.run_select.on_update(lambda _: self.select(labels.index(self.run_select.value)))
        self.timeline.on_update(lambda _: self._on_time(float(self.timeline.value)))
        self.play_button.on_click(lambda _: self.pause() if self.playing else self.play())
        self.step_buttons.on_click(lambda ev: self.step(-1 if ev.target.value.startswith("<") else 1))
        self.panel_folder = gui.add_folder("Signals")
        self.panels: list[Panel] = []

    def _step(self) -> float:
        return self.selected.period

    def _readout_text(self, t: float) -> str:
        r = self.selected
        pitch, yaw = r.angles_at(t)
        vf, vb = r.value_at("u_applied.front", t), r.value_at("u_applied.back", t)
        return (f"**t = {t:.2f} s** · pitch {pitch * R2D:+.2f}° · yaw {yaw * R2D:+.2f}° · "
                f"Vp {vf:+.2f} V · Vy {vb:+.2f} V")

    def _make_scene(self) -> Aero2Scene:
        """The 3D scene of the runs (a vehicle's viewer draws its own)."""
        return Aero2Scene(self.server, self.replays)

    def _panel_specs(self, primary: Replay, ghost_labels: list[str]) -> list[PanelSpec]:
        """The panels of the selected run, with the ghosts' series labelled ``ghost_labels``."""
        return panels_for(primary.log.recording.columns, primary.sliding_names, ghost_labels=ghost_labels)

    def _load_panels(self) -> None:
        """(Re)create the panels for the selected run (and the ghosts' angles)."""
        for p in self.panels:
            p.handle.remove()
        primary = self.selected
        ghosts = [r for r in self.replays if r is not primary]
        specs = self._panel_specs(primary, [f"ghost {k + 1}" for k in range(len(ghosts))])
        runs = [primary, *ghosts]
        with self.panel_folder:
            self.panels = [Panel(self.server.gui, s) for s in specs]
        for p in self.panels:
            p.set_sources([r.column for r in runs], [r.t for r in runs])
        self._panels_dirty = True

    # -- actions (GUI callbacks and the Python API) ----------------------------------

    def set_time(self, t: float) -> None:
        """Move the timeline to ``t`` (s, clamped to the runs' range); the scene follows."""
        self.timeline.value = min(max(float(t), 0.0), float(self.timeline.max))

    def _on_time(self, t: float) -> None:
        with self._lock:
            self.scene.update(t)
            self.readout.content = self._readout_text(t)
            self._panels_dirty = True

    def select(self, index: int) -> None:
        """Draw run ``index`` in full (the others become ghosts) and plot its signals."""
        with self._lock:
            self.scene.set_primary(index)
            if self.run_select.value != self.replays[index].label:
                self.run_select.value = self.replays[index].label
            self.timeline.step = self._step()
            self._load_panels()
            self._on_time(self.t)

    def play(self) -> None:
        with self._lock:
            if self.t >= self.timeline.max:
                self.set_time(0.0)
            self.playing = True
            self.play_button.label, self.play_button.icon = "pause", viser.Icon.PLAYER_PAUSE

    def pause(self) -> None:
        with self._lock:
            self.playing = False
            self.play_button.label, self.play_button.icon = "play", viser.Icon.PLAYER_PLAY

    def step(self, ticks: int) -> None:
        """Pause and move ``ticks`` log periods (negative: back)."""
        self.pause()
        self.set_time(self.t + ticks * self._step())

    def refresh_panels(self) -> None:
        """Send every panel with the marker at the current time (now, not throttled)."""
        with self._lock:
            t = self.t
            for p in self.panels:
                p.show(t)
            self._panels_dirty = False
            self._last_panels = time.monotonic()

    def _loop(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(1.0 / FRAME_HZ):
            now = time.monotonic()
            dt, last = now - last, now
            try:
                if self.playing:
                    t = self.t + dt * float(self.speed.value)
                    if t >= self.timeline.max:
                        self.set_time(self.timeline.max)
                        self.pause()
                    else:
                        self.set_time(t)
                if self._panels_dirty and now - self._last_panels >= 1.0 / PANEL_HZ:
                    self.refresh_panels()
            except Exception:  # noqa: BLE001 - the server is closing under us
                if self._stop.is_set():
                    return
                raise

def serve_logs(paths: Sequence[str | Path], *, host: str = DEFAULT_HOST, port: int = 8080,
               echo: Callable[[str], None] = print) -> None:
    """Load the logs, serve them until Ctrl-C, then stop cleanly.

    Raises:
        ScenarioError: a path that is not a log or run folder.
    """
    replays = load_replays(paths)
    serve_until_interrupt(LogViewer(replays, host=host, port=port), f"aero2-twin view: {len(replays)} run(s)", echo)
