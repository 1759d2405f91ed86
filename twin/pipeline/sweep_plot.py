"""The RMSE map of a sweep (``aero2-twin sweep --plot``): pitch and yaw RMSE over two parameter columns.

Numeric axes get their ticks in increasing order, categorical ones
(``plant.stiffness: [gravity, spring]``) one tick per value, in the order they first occur;
a long value (a list or mapping) is cut to its start and numbered by that order.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from twin.pipeline.sweep_table import param_columns, read_table

__all__ = ["axis_values", "plot_rmse_map", "MAX_LABEL"]

MAX_LABEL = 24
"""Longest tick label (characters); longer values (lists, mappings) are cut and numbered."""


def axis_values(cells: Sequence[str]) -> tuple[list[str], list[str]]:
    """(distinct values, tick labels) of one parameter column: numbers in increasing order
    (labels ``%g``), else categories (``gravity``, ``spring``, ...) in the order they first occur."""
    values = list(dict.fromkeys(cells))

    def number(v: str) -> float | None:
        try:
            f = float(v)
        except ValueError:
            return None
        return f if math.isfinite(f) else None

    nums = [number(v) for v in values]
    if values and all(n is not None for n in nums):
        order = sorted(range(len(values)), key=lambda i: nums[i])
        return [values[i] for i in order], [f"{nums[i]:g}" for i in order]
    if any(len(v) > MAX_LABEL for v in values):  # lists and mappings: numbered, in the table's order
        return values, [f"{k + 1}: {v[:MAX_LABEL - 4]}..." if len(v) > MAX_LABEL else f"{k + 1}: {v}"
                        for k, v in enumerate(values)]
    return values, [v if v else "(none)" for v in values]


def plot_rmse_map(results_csv: str | Path, out_png: str | Path, *, x: str | None = None,
                  y: str | None = None) -> Path:
    """Heat maps of the RMSE (deg) of each axis the table has (``rmse_deg.<axis>``: the Aero 2's
    pitch and yaw, the MAV's roll and pitch) over two parameter columns.

    x, y default to the first two parameter columns of the table; runs that differ in the
    other columns (and trials) are averaged; failed runs are left out (grey cells).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    columns, rows = read_table(results_csv)
    params = param_columns(columns)
    x = x or (params[0] if params else None)
    y = y or (params[1] if len(params) > 1 else None)
    if x is None:
        raise ValueError("the table has no parameter column to plot against")

    def num(v: str) -> float:
        try:
            return float(v)
        except ValueError:
            return float("nan")

    xs, xlabels = axis_values([r[x] for r in rows])
    ys, ylabels = axis_values([r[y] for r in rows]) if y else ([""], [""])
    xi, yi = {v: j for j, v in enumerate(xs)}, {v: i for i, v in enumerate(ys)}
    names = [a for a in ("roll", "pitch", "yaw") if f"rmse_deg.{a}" in columns] or ["pitch", "yaw"]
    fig, axes = plt.subplots(1, len(names), figsize=(5.5 * len(names), 4.2), constrained_layout=True, squeeze=False)
    for ax, axis in zip(axes[0], names):
        grid = np.full((len(ys), len(xs)), np.nan)
        sums: dict[tuple[int, int], list[float]] = {}
        for r in rows:
            v = num(r.get(f"rmse_deg.{axis}", ""))
            if r["status"] != "ok" or not math.isfinite(v):
                continue
            key = (yi[r[y]] if y else 0, xi[r[x]])
            sums.setdefault(key, []).append(v)
        for (i, j), vals in sums.items():
            grid[i, j] = float(np.mean(vals))
        cmap = plt.get_cmap("viridis").with_extremes(bad="lightgrey")
        im = ax.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap=cmap)
        ax.set_xticks(range(len(xs)), xlabels, rotation=30 if any(len(t) > 8 for t in xlabels) else 0,
                      ha="right" if any(len(t) > 8 for t in xlabels) else "center")
        ax.set_yticks(range(len(ys)), ylabels)
        ax.set_xlabel(x)
        ax.set_ylabel(y or "")
        for (i, j), vals in sums.items():
            ax.text(j, i, f"{np.mean(vals):.2f}", ha="center", va="center", color="w", fontsize=8)
        ax.set_title(f"{axis} RMSE (deg), mean over other axes")
        fig.colorbar(im, ax=ax)
    out_png = Path(out_png)
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png
