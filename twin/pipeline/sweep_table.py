"""``results.csv`` of a sweep: one row per run record, its parameters, status and every metric.

Columns: ``run, trial, seed``, the parameter columns (in file order), ``status, error,
wall_s, simulated_s``, then every metric flattened to ``group.key`` (for
``reaching_time_s``: the fraction of changes whose band was reached and held, and the
longest settling time).
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from twin.core.files import write_atomic

__all__ = ["LEAD_COLUMNS", "TAIL_COLUMNS", "table_rows", "write_table", "read_table", "param_columns"]

LEAD_COLUMNS = ("run", "trial", "seed")
TAIL_COLUMNS = ("status", "error", "wall_s", "simulated_s")


def _flatten(prefix: str, value: Any, out: dict) -> None:
    if isinstance(value, dict):
        for k, v in value.items():
            _flatten(f"{prefix}.{k}" if prefix else str(k), v, out)
    elif isinstance(value, list):
        if prefix.startswith("reaching_time_s."):
            held = [r["settled_time_s"] for r in value if r.get("stays")]
            out[f"{prefix}.held_fraction"] = len(held) / len(value) if value else None
            out[f"{prefix}.max"] = max(held) if held else None
        else:
            out[prefix] = json.dumps(value)
    else:
        out[prefix] = value


def table_rows(records: Sequence[dict]) -> tuple[list[str], list[dict]]:
    """(columns, rows) of results.csv from metrics.json records, ordered by run."""
    rows, param_cols, metric_cols = [], [], []
    for rec in sorted(records, key=lambda r: r["sweep"]["run"]):
        s = rec["sweep"]
        row = {"run": s["run"], "trial": s["trial"], "seed": s["seed"]}
        for k, v in s["params"].items():
            row[k] = v
            if k not in param_cols:
                param_cols.append(k)
        for k in TAIL_COLUMNS:
            row[k] = rec[k]
        flat: dict = {}
        _flatten("", rec.get("metrics") or {}, flat)
        for k, v in flat.items():
            row[k] = v
            if k not in metric_cols:
                metric_cols.append(k)
        rows.append(row)
    return list(LEAD_COLUMNS) + param_cols + list(TAIL_COLUMNS) + metric_cols, rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict)):
        return json.dumps(v)
    return str(v)


def write_table(out_dir: Path, records: Sequence[dict]) -> Path:
    """Write ``out_dir/results.csv`` (atomically) from the records; its path."""
    columns, rows = table_rows(records)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([_cell(row.get(c)) for c in columns])
    path = out_dir / "results.csv"
    write_atomic(path, buf.getvalue())
    return path


def read_table(path: str | Path) -> tuple[list[str], list[dict[str, str]]]:
    """(columns, rows as str -> str) of a results.csv."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


def param_columns(columns: Sequence[str]) -> list[str]:
    """The parameter columns of a results.csv header (between the lead columns and status)."""
    return list(columns[len(LEAD_COLUMNS):list(columns).index("status")])
