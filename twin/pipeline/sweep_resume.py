"""A sweep's output folder between invocations: ``sweep.json`` and the records already there.

``sweep.json`` names the run list (its fingerprint); ``--resume`` refuses a folder that
holds another run list and skips every run whose ``runs/<id>/metrics.json`` is there.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from twin.core.errors import ScenarioError
from twin.config.sweep_runs import SweepRun, fingerprint
from twin.core.files import write_atomic

__all__ = ["open_folder", "scan_records"]


def open_folder(out: Path, runs: Sequence[SweepRun], *, name: str, source: str, resume: bool) -> None:
    """Check ``out`` against the run list, write ``sweep.json``, drop partial files.

    Raises ScenarioError (``--out``/``--resume``) for a file, a folder holding a sweep
    without ``resume``, one holding another run list, and a symbolic link or a non-folder
    where the sweep writes its runs (nothing is ever written through a link)."""
    fp = fingerprint(runs)
    manifest = out / "sweep.json"
    if out.exists() and not out.is_dir():
        raise ScenarioError(source, "--out", f"{out} is a file, expected a folder")
    folders = [out / "runs", *(out / "runs").glob("*")] if not (out / "runs").is_symlink() else [out / "runs"]
    for entry, kind in [*((f, "folder") for f in folders), (manifest, "file")]:
        if entry.is_symlink() or entry.exists() and not (entry.is_dir() if kind == "folder" else entry.is_file()):
            raise ScenarioError(source, "--out", f"{entry} is a symbolic link or no {kind}; expected the sweep's "
                                                 "own files and folders only")
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text())
        except (OSError, ValueError):
            old = None
        if not isinstance(old, dict):
            raise ScenarioError(source, "--out", f"{manifest} is malformed (expected the JSON object a sweep writes)")
        if not resume:
            raise ScenarioError(source, "--out", f"{out} already holds a sweep; pass --resume or another --out")
        if old.get("fingerprint") != fp:
            raise ScenarioError(source, "--resume", f"{out} holds another run list (the sweep file changed)")
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(manifest, json.dumps({"name": name, "file": source, "fingerprint": fp, "runs": len(runs)},
                                      indent=2))
    for stale in out.glob("runs/*/*.partial"):  # left by a worker killed mid-write
        stale.unlink()


def scan_records(out: Path, runs: Sequence[SweepRun]) -> dict[int, dict]:
    """The metrics.json records in ``out`` that belong to this run list, by run index."""
    records = {}
    for run in runs:
        f = out / "runs" / run.id / "metrics.json"
        if not f.exists():
            continue
        try:
            rec = json.loads(f.read_text())
        except json.JSONDecodeError:
            continue
        if rec.get("sweep", {}).get("params") == json.loads(json.dumps(run.params)):
            records[run.index] = rec
    return records
