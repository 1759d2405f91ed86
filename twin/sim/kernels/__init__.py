"""The control tick, written once and run by both backends.

* :mod:`twin.sim.kernels.layout`: the userdata slots and recording columns, by name;
* :mod:`twin.sim.kernels.tick`: the tick composed from the plant pieces
  (:mod:`twin.plant.sensors`, :mod:`~twin.plant.references`, :mod:`~twin.plant.disturbances`,
  :mod:`~twin.plant.actuator`, :mod:`~twin.plant.dummy_mass`) and the laws
  (:mod:`controllers.kernels`), all plain Python over float64 arrays;
* :mod:`twin.sim.kernels.jit`: their numba compilation and the entry points;
* :mod:`twin.sim.kernels.plain`: the same entry points run as plain Python (no compile);
* :mod:`twin.sim.kernels.select`: which of the two the Python backend runs (the compiled one
  when numba's disk cache holds it; else the plain one while
  :mod:`twin.sim.kernels.build` compiles the cache in the background);
* :mod:`twin.sim.kernels.pointer`: the compiled tick as MuJoCo's C callback;
* :mod:`twin.sim.kernels.pack`: the host side (initial userdata, addresses).

Adding a plant feature (a rotor state, a sensor) once for both backends: write its
per-tick function as plain scalar code over ``(a, base, ...)`` in its plant module and
add that module to :data:`twin.sim.kernels.jit.KERNEL_MODULES`; declare its slots in
:mod:`~twin.sim.kernels.layout` (parameters and state in ``UD``, a flag and, if it
logs, a ``COL_*`` slot and a column group in :func:`~twin.sim.kernels.layout.row_columns`);
pack its numbers in :func:`twin.sim.kernels.pack.pack_run`; call it from
:func:`twin.sim.kernels.tick.end` (forces and torques on the plant: written to
``qfrc_applied`` or ``ctrl`` there, next to the disturbance torques). The Python
backend, the C callback and the Batch then all run it.
"""
