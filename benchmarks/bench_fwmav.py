"""Speed of a four-wing MAV flight, measured side by side in one run (prints ratios, no verdicts).

    python benchmarks/bench_fwmav.py [--repeats 3] [--duration 60]

* bare ``mj_step`` of the vehicle (no aerodynamics callback);
* ``mj_step`` with the aerodynamics (:class:`twin.plant.fwmav.physics.AeroForces`) in ``mjcb_control``;
* a whole hover flight of ``--duration`` s (scenarios/fwmav_hover.yaml: actuators, notch,
  estimate, outer loop and the PI observer + barrier SMC, all in Python), its real-time factor.

Each figure is the best of ``--repeats`` interleaved rounds (the machine is shared).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco

from twin.config.fwmav_scenario import derive, load_fwmav_scenario
from twin.plant.fwmav.model import build_fwmav_model
from twin.plant.fwmav.params import NOMINAL
from twin.plant.fwmav.physics import AeroForces
from twin.plant.fwmav.trim import hover_trim, trim_quat
from twin.core.callback import control_callback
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
    bare, aero, flight = [], [], []
    for _ in range(args.repeats):
        bare.append(us_per_step(False))
        aero.append(us_per_step(True))
        flight.append(fly(sc, designs=designs).wall_s)
    b, a, f = min(bare), min(aero), min(flight)
    steps = args.duration / sc.timestep
    print(f"bare mj_step                      {b:7.2f} us/step")
    print(f"mj_step + aerodynamics callback   {a:7.2f} us/step  ({a / b:.1f}x bare)")
    print(f"{args.duration:g} s hover flight (Python loop)  {f:7.2f} s wall = {f / steps * 1e6:.1f} us/step "
          f"({f / steps * 1e6 / b:.1f}x bare), {args.duration / f:.1f}x real time")


if __name__ == "__main__":
    main()
