"""The control-callback runtime, the compiled numba tick, mujoco.batch runs and the worker pool."""
