"""A scenario end to end (simulate, compute metrics, write files), the controller-comparison
study and parameter sweeps: the layer above simulation, logs and analysis."""
