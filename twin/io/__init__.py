"""MCAP logs of runs and measured rig data."""
