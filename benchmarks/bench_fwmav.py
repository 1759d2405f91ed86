"""Speed of a four-wing MAV flight, measured side by side in one run (prints ratios, no verdicts).

    python benchmarks/bench_fwmav.py [--repeats 3] [--duration 60]

* bare ``mj_step`` of the vehicle (no aerodynamics callback);
* ``mj_step`` with the aerodynamics (:class:`twin.plant.fwmav.physics.AeroForces`) in ``mjcb_control``;
* a whole hover flight of ``--duration`` s (scenarios/fwmav_hover.yaml: actuators, notch,
  estimate, outer loop and the PI observer + barrier SMC) on the Python path and on the
  compiled path (all of it in one C callback, :mod:`twin.sim.fwmav_compiled`), their
  real-time factors and their ratio; the two recordings are checked equal.

Each figure is the best of ``--repeats`` interleaved rounds (the machine is shared); the
callback's compile (or load from numba's disk cache) happens before the rounds and is
printed on its own.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np

from twin.config.fwmav_scenario import derive, load_fwmav_scenario
from twin.plant.fwmav.model import build_fwmav_model
from twin.plant.fwmav.params import NOMINAL
from twin.plant.fwmav.physics import AeroForces
from twin.plant.fwmav.trim import hover_trim, trim_quat
from twin.core.callback import control_callback
from twin.sim.fwmav_compiled import callback_pointer
from twin.sim.fwmav_run import design_model, fly

ROOT = Path(__file__).resolve().parent.parent


def us_per_step(aero: bool, steps: int = 5000) -> float:
    model = build_fwmav_model(timestep=0.002)
    data = mujoco.MjData(model)
    trim = hover_trim(NOMINAL)
    data.qpos[:7] = (0, 0, 1, *trim_quat(trim.pitch_rad))
    data.ctrl[:4] = (trim.flap_hz, trim.delta_e, 0.0, 0.0)
    with control_callback(AeroForces(model, NOMINAL) if aero else None):
        t0 = time.perf_counter()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        return (time.perf_counter() - t0) / steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    sc = derive(load_fwmav_scenario(ROOT / "scenarios" / "fwmav_hover.yaml"), {"duration": args.duration})
    designs = design_model()
    t0 = time.perf_counter()
    callback_pointer()
    print(f"compiled callback ready in {time.perf_counter() - t0:.2f} s (compile, or load from the disk cache)")
    bare, aero, flight, compiled = [], [], [], []
    for _ in range(args.repeats):
        bare.append(us_per_step(False))
        aero.append(us_per_step(True))
        py = fly(sc, designs=designs)
        cc = fly(sc, designs=designs, backend="compiled")
        if not np.array_equal(py.data, cc.data):
            raise SystemExit("bench_fwmav: the compiled flight differs from the Python flight")
        flight.append(py.wall_s)
        compiled.append(cc.wall_s)
    b, a, f, c = min(bare), min(aero), min(flight), min(compiled)
    steps = args.duration / sc.timestep
    print(f"bare mj_step                      {b:7.2f} us/step")
    print(f"mj_step + aerodynamics callback   {a:7.2f} us/step  ({a / b:.1f}x bare)")
    for name, w in (("Python loop", f), ("compiled   ", c)):
        print(f"{args.duration:g} s hover flight ({name})  {w:7.3f} s wall = {w / steps * 1e6:6.1f} us/step "
              f"({w / steps * 1e6 / b:.1f}x bare), {args.duration / w:6.1f}x real time")
    print(f"compiled / Python speed-up        {f / c:7.1f}x (recordings equal bit for bit)")


if __name__ == "__main__":
    main()
