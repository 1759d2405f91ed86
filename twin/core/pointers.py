"""numba pointer helpers: views of memory at an address (one place for every C callback).

Used by the kernel's entry points (:mod:`twin.sim.kernels.jit`), the layout probe
(:mod:`twin.core.mjdata_layout`) and the rig's rotor callback (:mod:`twin.plant.rotor`).
Imports nothing of the twin's, so any module may use it without an import cycle.
"""

from __future__ import annotations

from numba import carray, njit
from numba.core import types as nbtypes
from numba.extending import intrinsic

__all__ = ["f64_at", "i64_at"]


@intrinsic
def _f64_ptr(typingctx, addr):
    sig = nbtypes.CPointer(nbtypes.float64)(addr)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(nbtypes.CPointer(nbtypes.float64)))

    return sig, codegen


@intrinsic
def _i64_ptr(typingctx, addr):
    sig = nbtypes.CPointer(nbtypes.int64)(addr)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(nbtypes.CPointer(nbtypes.int64)))

    return sig, codegen


@njit(cache=True, error_model="numpy", nogil=True)
def f64_at(address, n):
    """A float64 view of ``n`` values at ``address`` (an integer)."""
    return carray(_f64_ptr(address), n)


@njit(cache=True, error_model="numpy", nogil=True)
def i64_at(address):
    """The int64 (a pointer of a C struct, say) stored at ``address``."""
    return carray(_i64_ptr(address), 1)[0]
