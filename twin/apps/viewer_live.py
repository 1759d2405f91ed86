"""``aero2-twin view --live SCENARIO``: run a scenario in real time, steered from the page.

Sliders set the pitch and yaw references (deg) and add a voltage disturbance on each
motor (V, on top of the scenario's own disturbances); buttons pause/resume and reset.
The reference follows the slider through a critically damped second-order filter
(natural frequency ``REF_OMEGA`` rad/s), which also gives the controller the reference
rate and acceleration it expects. The 3D pose and the panels show the last
``WINDOW_S`` seconds, scrolling.

The physics runs on one thread in real time with the explicit driver (the tick, then
``mj_step`` for ``steps_per_tick`` steps): no global control callback is installed,
so the viewer can never disturb the callback's step sequence. The run stops (paused)
at the scenario's duration, which bounds the preallocated recording; reset starts over.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import viser
from mjviser import ViserMujocoScene

from twin.core.errors import NonFiniteStateError
from twin.sim.runtime import Simulation
from twin.config.scenario import Scenario
from twin.apps.viewer_server import DEFAULT_HOST, ServedPage, serve_until_interrupt
from twin.apps.viewer_panels import Panel, panels_for
from twin.apps.viewer_scene import set_default_camera

__all__ = ["LiveReference", "LiveDisturbance", "LiveViewer", "serve_live", "REF_OMEGA", "WINDOW_S"]

REF_OMEGA = 1.5   # rad/s, reference prefilter bandwidth
WINDOW_S = 20.0   # s of history in the panels
FRAME_HZ = 20.0
D2R = math.pi / 180.0


class LiveReference:
    """A reference profile driven by a target (rad): ``r'' = w^2 (target - r) - 2 w r'``.

    Called once per control tick with increasing ``t`` (s); returns ``(r, r', r'')``.
    """

    def __init__(self, initial: float = 0.0, *, omega: float = REF_OMEGA) -> None:
        self.target = initial
        self.omega = omega
        self.reset(initial)

    def reset(self, value: float) -> None:
        self.r, self.rd, self._t = value, 0.0, None

    def __call__(self, t: float) -> tuple[float, float, float]:
        w = self.omega
        rdd = w * w * (self.target - self.r) - 2.0 * w * self.rd
        if self._t is not None and t > self._t:
            dt = t - self._t
            self.rd += rdd * dt
            self.r += self.rd * dt
            rdd = w * w * (self.target - self.r) - 2.0 * w * self.rd
        self._t = t
        return self.r, self.rd, rdd

    def change_times(self, duration: float) -> list[float]:
        return []


class LiveDisturbance:
    """The scenario's disturbances plus slider offsets on the motor voltages (V)."""

    def __init__(self, base) -> None:
        self.base = base
        self.voltage = [0.0, 0.0]  # pitch (front), yaw (back), V
        self.items = [True]        # always sampled
        self.has_torque = base.has_torque

    def sample(self, t: float) -> list[float]:
        out = self.base.sample(t)
        out[0] += self.voltage[0]
        out[1] += self.voltage[1]
        return out


class LiveViewer(ServedPage):
    """The live page for ``scenario``; a context manager that stops the thread and server.

    Args:
        scenario: the scenario (its duration bounds the run).
        host: interface to bind (loopback by default).
        port: TCP port.
        start: start the real-time thread (tests drive :meth:`advance` themselves).
    """

    def __init__(self, scenario: Scenario, *, host: str = DEFAULT_HOST, port: int = 8080,
                 start: bool = True, foxglove_port: int | None = None) -> None:
        self.sim = Simulation(scenario)
        self.foxglove = _FoxgloveFeed(self.sim, host, foxglove_port) if foxglove_port is not None else None
        self.scenario = scenario
        ini = scenario.plant.initial
        self.ref_pitch = LiveReference(ini.pitch_deg * D2R)
        self.ref_yaw = LiveReference(ini.yaw_deg * D2R)
        self.disturbance = LiveDisturbance(self.sim.disturbances)
        self.sim.ref_pitch, self.sim.ref_yaw = self.ref_pitch, self.ref_yaw
        self.sim.disturbances = self.disturbance
        self._lock = threading.RLock()
        self.paused = False
        self.message = ""
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self._stop = threading.Event()
        self._thread = None
        try:
            self.server.gui.configure_theme(control_width="large", show_share_button=False)
            set_default_camera(self.server)
            self.mj_scene = ViserMujocoScene(self.server, self.sim.model, num_envs=1)
            self.mj_scene.camera_tracking_enabled = False
            self._build_gui()
            self.reset()
            if start:
                self._thread = threading.Thread(target=self._loop, name="aero2-live", daemon=True)
                self._thread.start()
        except BaseException:  # not served if not built: free the port (Ctrl-C included)
            self._stop.set()
            self.server.stop()
            if self.foxglove is not None:
                self.foxglove.close()
            raise

    def close(self) -> None:
        """Stop the page (and the Foxglove stream)."""
        super().close()
        if self.foxglove is not None:
            self.foxglove.close()

    @property
    def t(self) -> float:
        """Simulated time, s."""
        return self.sim.recording.n * self.scenario.control_period

    def _build_gui(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Live run"):
            self.status = gui.add_markdown("")
            self.pause_button = gui.add_button("pause", icon=viser.Icon.PLAYER_PAUSE)
            self.reset_button = gui.add_button("reset", icon=viser.Icon.REFRESH)
        with gui.add_folder("References"):
            self.pitch_slider = gui.add_slider("pitch (deg)", min=-40.0, max=40.0, step=0.5, initial_value=0.0)
            self.yaw_slider = gui.add_slider("yaw (deg)", min=-180.0, max=180.0, step=1.0, initial_value=0.0)
        with gui.add_folder("Disturbance (added volts)"):
            self.dist_pitch = gui.add_slider("front Vp (V)", min=-10.0, max=10.0, step=0.1, initial_value=0.0)
            self.dist_yaw = gui.add_slider("back Vy (V)", min=-10.0, max=10.0, step=0.1, initial_value=0.0)
        self.pitch_slider.on_update(lambda _: setattr(self.ref_pitch, "target", self.pitch_slider.value * D2R))
        self.yaw_slider.on_update(lambda _: setattr(self.ref_yaw, "target", self.yaw_slider.value * D2R))
        self.dist_pitch.on_update(lambda _: self.disturbance.voltage.__setitem__(0, float(self.dist_pitch.value)))
        self.dist_yaw.on_update(lambda _: self.disturbance.voltage.__setitem__(1, float(self.dist_yaw.value)))
        self.pause_button.on_click(lambda _: self.set_paused(not self.paused))
        self.reset_button.on_click(lambda _: self.reset())
        specs = panels_for(self.sim.recording.columns, self.sim.controller.sliding_names)
        with gui.add_folder("Signals"):
            self.panels = [Panel(gui, s, max_points=600) for s in specs]

    def set_paused(self, paused: bool) -> None:
        with self._lock:
            self.paused = paused
            self.pause_button.label = "resume" if paused else "pause"
            self.pause_button.icon = viser.Icon.PLAYER_PLAY if paused else viser.Icon.PLAYER_PAUSE
            self._wall0, self._sim0 = time.monotonic(), self.t

    def reset(self) -> None:
        """Back to the scenario's initial state (references keep their slider targets)."""
        with self._lock:
            ini = self.scenario.plant.initial
            self.ref_pitch.reset(ini.pitch_deg * D2R)
            self.ref_yaw.reset(ini.yaw_deg * D2R)
            self.sim.reset()  # rebuilds the tick over the live reference and disturbance
            if self.foxglove is not None:
                self.foxglove.reset()
            self.message = ""
            self.set_paused(False)
            self.refresh()

    def advance(self, seconds: float) -> None:
        """Simulate ``seconds`` more (whole control ticks), or up to the scenario's end."""
        with self._lock:
            sim = self.sim
            try:
                sim.step_ticks(int(round(seconds / self.scenario.control_period)))
            except NonFiniteStateError as err:
                self.message = f"run failed: {err}; press reset"
                self.set_paused(True)
            if self.foxglove is not None:
                self.foxglove.send()
            if sim.recording.n >= sim.n_ticks and not self.paused:
                self.message = f"end of the scenario ({self.scenario.duration:g} s); press reset"
                self.set_paused(True)

    def refresh(self) -> None:
        """Send the pose, the status line and the last ``WINDOW_S`` s of the panels."""
        with self._lock:
            rec = self.sim.recording
            self.mj_scene.update_from_mjdata(self.sim.data)
            t = self.t
            self.status.content = f"**t = {t:.2f} s**{' (paused)' if self.paused else ''} {self.message}"
            if rec.n == 0:
                return
            lo = max(0, rec.n - int(WINDOW_S / self.scenario.control_period))
            cols = rec.columns
            data = rec.data[lo:]
            source: Callable[[str], np.ndarray | None] = (
                lambda c: data[:, cols.index(c)] if c in rec else None)
            for p in self.panels:
                p.set_sources([source], [data[:, 0]])
                p.show(float(data[-1, 0]))

    def _loop(self) -> None:
        period = 1.0 / FRAME_HZ
        while not self._stop.wait(period):
            with self._lock:
                if not self.paused:
                    due = self._sim0 + (time.monotonic() - self._wall0) - self.t
                    if due > 0:
                        self.advance(min(due, 0.5))
                self.refresh()


class _FoxgloveFeed:
    """The live run's new ticks, streamed to Foxglove as the log's channels (twin/apps/live_stream.py)."""

    def __init__(self, sim: Simulation, host: str, port: int) -> None:
        from twin.apps.live_stream import LiveStream
        from twin.io.log_stream import LogEncoder

        sc = sim.scenario
        self.sim = sim
        self.encoder = LogEncoder(sim.recording.columns, every=sc.ticks_per_log, period=sc.control_period,
                                  model=sim.model, log_rate_hz=sc.log.rate)
        self.stream = LiveStream(self.encoder.specs, host=host, port=port, speed=0)  # the viewer keeps real time
        self.sent = 0

    def send(self) -> None:
        rec = self.sim.recording
        for topic, ns, msgs in self.encoder.encode(rec.buffer[self.sent:rec.n]):
            self.stream.sink(topic, ns, msgs)
        self.sent = rec.n

    def reset(self) -> None:
        self.encoder.reset()
        self.sent = 0

    def close(self) -> None:
        self.stream.close()


def serve_live(scenario_path: str | Path, *, sets: list[str] = (), host: str = DEFAULT_HOST, port: int = 8080,
               echo: Callable[[str], None] = print, foxglove_port: int | None = None) -> None:
    """Serve the live page of the scenario file until Ctrl-C (and, with ``foxglove_port``, stream the
    run's channels to Foxglove on ``host:foxglove_port``)."""
    from twin.config.scenario import load_scenario

    scenario = load_scenario(scenario_path, sets=list(sets))
    viewer = LiveViewer(scenario, host=host, port=port, foxglove_port=foxglove_port)
    if viewer.foxglove is not None:
        echo(f"aero2-twin view --live: Foxglove WebSocket on {viewer.foxglove.stream.url}")
    serve_until_interrupt(viewer, f"aero2-twin view --live: {scenario.name}", echo)
