"""The validated scenario, compare and sweep models, and their size and capability checks."""
