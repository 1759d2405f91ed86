"""Meshes of the Aero 2 model that MuJoCo's primitives cannot make, written as OBJ files.

The only one is the propeller guard: a ring (a hollow cylinder) round each rotor. The files
in ``models/meshes/`` are what :func:`write_meshes` writes; ``tests/test_model.py`` checks
that they are up to date. Run ``python -m twin.plant.meshes`` to rewrite them.
"""

from __future__ import annotations

import math
from pathlib import Path

__all__ = ["GUARD_RING", "ring_obj", "mesh_files", "write_meshes"]

GUARD_RING = {"inner_radius": 0.069, "outer_radius": 0.073, "half_depth": 0.015, "segments": 48}
"""The guard ring, m: inner and outer radius, half its depth along the rotor axis, and the
segments of its circle: chosen by eye to look like the Aero 2's guards round a 64 mm propeller
(not measured)."""


def ring_obj(*, inner_radius: float, outer_radius: float, half_depth: float, segments: int) -> str:
    """OBJ text of a closed ring about the z axis: outer and inner walls, top and bottom faces.

    Vertices (m) ``4 k + 1 .. 4 k + 4`` of segment ``k`` are outer top, outer bottom, inner
    top, inner bottom; every face winds counter-clockwise seen from outside the solid.
    """
    lines = [f"# ring: radii {inner_radius} - {outer_radius} m, depth {2 * half_depth} m, {segments} segments"]
    for k in range(segments):
        c, s = math.cos(2 * math.pi * k / segments), math.sin(2 * math.pi * k / segments)
        for r, z in ((outer_radius, half_depth), (outer_radius, -half_depth),
                     (inner_radius, half_depth), (inner_radius, -half_depth)):
            lines.append(f"v {r * c:.6f} {r * s:.6f} {z:.6f}")
    for k in range(segments):
        ot, ob, it, ib = (4 * k + i for i in range(1, 5))
        nt, nb, nit, nib = (4 * ((k + 1) % segments) + i for i in range(1, 5))
        lines += [f"f {ob} {nb} {nt}", f"f {ob} {nt} {ot}",        # outer wall, facing out
                  f"f {ib} {it} {nit}", f"f {ib} {nit} {nib}",     # inner wall, facing the axis
                  f"f {ot} {nt} {nit}", f"f {ot} {nit} {it}",      # top
                  f"f {ob} {ib} {nib}", f"f {ob} {nib} {nb}"]      # bottom
    return "\n".join(lines) + "\n"


def mesh_files() -> dict[str, str]:
    """File name in ``models/meshes/`` -> its text."""
    return {"guard_ring.obj": ring_obj(**GUARD_RING)}


def write_meshes(folder: Path) -> list[Path]:
    """Write :func:`mesh_files` into ``folder`` (created if missing); the paths written."""
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in mesh_files().items():
        path = folder / name
        path.write_text(text)
        written.append(path)
    return written


if __name__ == "__main__":
    from twin.plant.model import MODELS_DIR

    for p in write_meshes(MODELS_DIR / "meshes"):
        print(f"wrote {p}")
