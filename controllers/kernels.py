"""The built-in laws as plain functions over one flat float64 array: the single source of the tick's law math.

Every function here reads and writes slots of one array ``a`` (the run's
``mjData.userdata`` in the twin) at base offsets it is given, using only scalar
arithmetic and :mod:`math`, so that it runs as it is (plain Python) and compiled by
numba (``twin.sim.kernels`` jit-compiles it for both simulation backends). No numpy,
no MuJoCo. Each formula is written here once: the law classes (:mod:`controllers.sta3`,
:mod:`controllers.axis_law`, the per-axis laws, the observers and the voltage map) are
wrappers that keep their parameters and state in one array of these layouts and call
these functions, so a class and the kernel give the same numbers to the last bit.

Block layouts (offsets relative to the block's base; sizes ``*_SIZE``):

* IO block (per tick): measurements ``y`` (angles, rad; then rates, rad/s, for laws
  without observer), reference ``r = (theta_d, psi_d, theta_d', psi_d', theta_d'', psi_d'')``,
  the law's output ``u`` (V, before limits) and its logged signals.
* voltage map (:mod:`controllers.voltage_map`, ``VoltageMap.packed``): the inverse
  input matrix (4, row-major) then the cancelled rows of A (8): ``u = inverse (a - cancelled x)``
  (``full``: ``B_lower^-1`` and ``A_lower``; ``decoupled``: ``diag(B_lower)^-1`` and zeros).
* sta3 (:mod:`controllers.sta3`, Fellag & Belhocine 2024 eqs. 5-13): parameters
  k1 k2 k3 per axis, the Luenberger observer's ``Ad`` (16), ``Bd`` (8), ``Ld`` (8);
  state ``xhat`` (4), ``P`` (2), ``phi`` (2), ``v`` (2).
* axis frame (:mod:`controllers.axis_law`): per-axis P/PI observers (Park, Kim & Suk eqs.
  20-21; per axis ``Ad`` 3x3, ``bw`` 3, ``ly`` 3, a P observer uses the leading 2x2),
  ``B_lower`` and its inverse, the two per-axis laws' parameters and the flags (observer
  kind, law kinds, h feedback); state: observer states (3 per axis), ``v``, ``h`` and
  the two laws' states.
"""

from __future__ import annotations

import math

from controllers.layout import Layout

__all__ = [
    "IO_Y", "IO_R", "IO_U", "IO_SIG", "IO_SIZE", "MAX_SIGNALS", "VMAP_INV", "VMAP_AL", "VMAP_SIZE",
    "S3_K", "S3_AD", "S3_BD", "S3_LD", "S3_PAR_SIZE", "S3_X", "S3_P", "S3_PHI", "S3_V", "S3_STATE_SIZE",
    "AX_OBS", "AX_OBS_STRIDE", "AX_B", "AX_BINV", "AX_LAW", "AX_LAW_STRIDE", "AX_FLAGS", "AX_PAR_SIZE",
    "AX_Z", "AX_V", "AX_H", "AX_LS", "AX_LS_STRIDE", "AX_STATE_SIZE",
    "OBS_NONE", "OBS_P", "OBS_PI", "LAW_PD", "LAW_STA", "LAW_ADAPTIVE_STA", "LAW_BARRIER",
    "ADAPT_S", "ADAPT_S_RATE", "AXIS_LAW_SIGNALS",
    "sign", "volts", "clip", "unsaturated", "luenberger_step", "sta3_axis", "sta3_update",
    "pd_output", "sta_output", "sta_advance", "adaptive_sta_output", "adaptive_sta_beta", "adaptive_sta_advance",
    "barrier_gain", "barrier_gain_advance", "barrier_output",
    "axis_output", "axis_advance", "axis_law_signals", "axis_observer_step", "axis_observers_step", "h_volts",
    "axis_frame_update",
]

# ---- IO block -------------------------------------------------------------------------
MAX_SIGNALS = 32
_IO = Layout()
IO_Y, IO_R, IO_U, IO_SIG = _IO.add("y", 4), _IO.add("r", 6), _IO.add("u", 2), _IO.add("signals", MAX_SIGNALS)
IO_SIZE = _IO.size

# ---- voltage map ----------------------------------------------------------------------
_VMAP = Layout()
VMAP_INV, VMAP_AL = _VMAP.add("inverse", 4), _VMAP.add("a_lower", 8)
VMAP_SIZE = _VMAP.size

# ---- sta3 -----------------------------------------------------------------------------
_S3_PAR, _S3_STATE = Layout(), Layout()
S3_K, S3_AD, S3_BD, S3_LD = _S3_PAR.add("k", 6), _S3_PAR.add("Ad", 16), _S3_PAR.add("Bd", 8), _S3_PAR.add("Ld", 8)
S3_PAR_SIZE = _S3_PAR.size
S3_X, S3_P, S3_PHI, S3_V = _S3_STATE.add("xhat", 4), _S3_STATE.add("P", 2), _S3_STATE.add("phi", 2), _S3_STATE.add("v", 2)
S3_STATE_SIZE = _S3_STATE.size

# ---- axis frame -----------------------------------------------------------------------
AX_OBS_STRIDE, AX_LAW_STRIDE, AX_LS_STRIDE = 15, 10, 6   # per axis: observer (Ad 3x3, bw 3, ly 3), law, law state
_AX_PAR, _AX_STATE = Layout(), Layout()
AX_OBS = _AX_PAR.add("observers", 2 * AX_OBS_STRIDE)
AX_B, AX_BINV = _AX_PAR.add("b_lower", 4), _AX_PAR.add("b_lower_inverse", 4)   # row-major
AX_LAW = _AX_PAR.add("laws", 2 * AX_LAW_STRIDE)
AX_FLAGS = _AX_PAR.add("flags", 4)      # observer kind, law kind pitch, law kind yaw, h feedback
AX_PAR_SIZE = _AX_PAR.size
AX_Z, AX_V, AX_H = _AX_STATE.add("z", 6), _AX_STATE.add("v", 2), _AX_STATE.add("h", 2)   # z: 3 per axis
AX_LS = _AX_STATE.add("law_states", 2 * AX_LS_STRIDE)
AX_STATE_SIZE = _AX_STATE.size

OBS_NONE, OBS_P, OBS_PI = 0.0, 1.0, 2.0
LAW_PD, LAW_STA, LAW_ADAPTIVE_STA, LAW_BARRIER = 1.0, 2.0, 3.0, 4.0
ADAPT_S, ADAPT_S_RATE = 0.0, 1.0       # barrier reaching law: Ma' = m_bar |s| or m_bar |s'|

AXIS_LAW_SIGNALS = {LAW_PD: ("s",), LAW_STA: ("s", "w"), LAW_ADAPTIVE_STA: ("s", "w", "alpha", "beta"),
                    LAW_BARRIER: ("s", "M", "phase")}
"""Per-axis signal names of each law kind (the order the kernels log them)."""
# Per-axis law parameters (offsets in its AX_LAW block) and state (in its AX_LS block):
#   pd:           kp kd                                        | s
#   sta:          lam k1 k2                                    | s w
#   adaptive_sta: lam mu alpha_min alpha_max rate eps_b lambda_b eta   | s w alpha
#                 (rate = omega1 sqrt(gamma1 / 2))
#   barrier:      lam eps m_bar m_scale m_max adapt            | s M phase Ma s_prev has_prev


def sign(x):
    """sign(x) with sign(0) = 0."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


# ---- voltage map (controllers/voltage_map.py) -------------------------------------------

def volts(a, vm, x0, x1, x2, x3, a0, a1):
    """``u = B_lower^-1 (acc - A_lower x)`` (V) for the accelerations (a0, a1) rad/s^2 at state x."""
    r0 = a0 - (a[vm + 4] * x0 + a[vm + 5] * x1 + a[vm + 6] * x2 + a[vm + 7] * x3)
    r1 = a1 - (a[vm + 8] * x0 + a[vm + 9] * x1 + a[vm + 10] * x2 + a[vm + 11] * x3)
    return a[vm] * r0 + a[vm + 1] * r1, a[vm + 2] * r0 + a[vm + 3] * r1


def clip(u, v_max):
    """u limited to [-v_max, v_max] (V): what the amplifier applies."""
    return min(max(u, -v_max), v_max)


def unsaturated(u0, u1, v_max):
    """Both commands within the amplifier limit: the laws' states integrate (anti-windup)."""
    return -v_max <= u0 <= v_max and -v_max <= u1 <= v_max


# ---- Luenberger observer + 3-STA (controllers/luenberger.py, sta3.py) --------------------

def luenberger_step(a, ad, bd, ld, x, u0, u1, y0, y1):
    """``xhat <- Ad xhat + Bd u + Ld y`` (eqs. 5-7 discretised) on the estimate at ``a[x:x + 4]``;
    ``Ad`` (4x4), ``Bd``, ``Ld`` (4x2) row-major at ``ad``, ``bd``, ``ld``."""
    x0, x1, x2, x3 = a[x], a[x + 1], a[x + 2], a[x + 3]
    # the rows written out: a loop here is vectorised by LLVM into gathers and scatters, slower
    a[x] = (a[ad] * x0 + a[ad + 1] * x1 + a[ad + 2] * x2 + a[ad + 3] * x3
            + a[bd] * u0 + a[bd + 1] * u1 + a[ld] * y0 + a[ld + 1] * y1)
    a[x + 1] = (a[ad + 4] * x0 + a[ad + 5] * x1 + a[ad + 6] * x2 + a[ad + 7] * x3
                + a[bd + 2] * u0 + a[bd + 3] * u1 + a[ld + 2] * y0 + a[ld + 3] * y1)
    a[x + 2] = (a[ad + 8] * x0 + a[ad + 9] * x1 + a[ad + 10] * x2 + a[ad + 11] * x3
                + a[bd + 4] * u0 + a[bd + 5] * u1 + a[ld + 4] * y0 + a[ld + 5] * y1)
    a[x + 3] = (a[ad + 12] * x0 + a[ad + 13] * x1 + a[ad + 14] * x2 + a[ad + 15] * x3
                + a[bd + 6] * u0 + a[bd + 7] * u1 + a[ld + 6] * y0 + a[ld + 7] * y1)


def sta3_axis(k1, k2, P, z1, z2):
    """One axis of the 3-STA, eqs. (11)-(12): ``(phi, v)`` with ``phi = z2 + k2 |z1|^(2/3) sign(z1)``
    and ``v = -k1 |phi|^(1/2) sign(phi) + P``."""
    phi = z2 + k2 * math.copysign(abs(z1) ** (2.0 / 3.0), z1)
    return phi, -k1 * math.copysign(math.sqrt(abs(phi)), phi) + P


def sta3_update(a, par, st, io, vm, period, v_max):
    """One tick of the Luenberger observer + 3-STA (Fellag & Belhocine 2024, eqs. 5-13).

    Per axis on the estimate (errors z1, z2 of eqs. 8-9): :func:`sta3_axis`, then
    ``u = B_lower^-1 (v + r'' - A_lower xhat)``; ``P' = -k3 sign(phi)`` (eq. 13, frozen
    while either command exceeds ``v_max``); then the observer
    ``xhat <- Ad xhat + Bd clip(u) + Ld y``. Writes u and the signals (xhat used, phi, P, v)
    into the IO block.
    """
    x0, x1, x2, x3 = a[st + S3_X], a[st + S3_X + 1], a[st + S3_X + 2], a[st + S3_X + 3]
    r = io + IO_R
    phi0, v0 = sta3_axis(a[par], a[par + 1], a[st + S3_P], x0 - a[r], x2 - a[r + 2])
    phi1, v1 = sta3_axis(a[par + 3], a[par + 4], a[st + S3_P + 1], x1 - a[r + 1], x3 - a[r + 3])
    u0, u1 = volts(a, vm, x0, x1, x2, x3, v0 + a[r + 4], v1 + a[r + 5])
    if unsaturated(u0, u1, v_max):  # anti-windup: integrate only unsaturated
        a[st + S3_P] -= a[par + 2] * sign(phi0) * period
        a[st + S3_P + 1] -= a[par + 5] * sign(phi1) * period
    a[st + S3_PHI], a[st + S3_PHI + 1] = phi0, phi1
    a[st + S3_V], a[st + S3_V + 1] = v0, v1
    luenberger_step(a, par + S3_AD, par + S3_BD, par + S3_LD, st + S3_X, clip(u0, v_max), clip(u1, v_max),
                    a[io + IO_Y], a[io + IO_Y + 1])
    sig = io + IO_SIG
    a[sig], a[sig + 1], a[sig + 2], a[sig + 3] = x0, x1, x2, x3
    a[sig + 4], a[sig + 5] = phi0, phi1
    a[sig + 6], a[sig + 7] = a[st + S3_P], a[st + S3_P + 1]
    a[sig + 8], a[sig + 9] = v0, v1
    a[io + IO_U], a[io + IO_U + 1] = u0, u1
    return u0, u1


# ---- per-axis laws: parameters at p, state at s (layouts above) ---------------------------

def pd_output(a, p, s, e, e_rate):
    """PD (controllers/pd.py): ``v = -kp e - kd e'``; logs ``s = e' + (kp/kd) e`` (e if kd = 0)."""
    kp, kd = a[p], a[p + 1]
    a[s] = e_rate + (kp / kd) * e if kd > 0 else e
    return -kp * e - kd * e_rate


def sta_output(a, p, s, e, e_rate):
    """STA (controllers/sta.py): ``s = e' + lam e``, ``v = -lam e' - k1 |s|^(1/2) sign(s) + w``."""
    lam = a[p]
    sv = e_rate + lam * e
    a[s] = sv
    return -lam * e_rate - a[p + 1] * math.copysign(math.sqrt(abs(sv)), sv) + a[s + 1]


def sta_advance(a, p, s, period, frozen):
    """STA: ``w' = -k2 sign(s)`` over one period (not while ``frozen``)."""
    if not frozen:
        a[s + 1] -= a[p + 2] * sign(a[s]) * period


def adaptive_sta_output(a, p, s, e, e_rate):
    """Adaptive STA (controllers/adaptive_sta.py): the STA with the adapted ``alpha`` for k1."""
    lam = a[p]
    sv = e_rate + lam * e
    a[s] = sv
    return -lam * e_rate - a[s + 2] * math.copysign(math.sqrt(abs(sv)), sv) + a[s + 1]


def adaptive_sta_beta(a, p, s):
    """``beta = 2 eps_b alpha + lambda_b + 4 eps_b^2`` (rad/s^3)."""
    eps_b = a[p + 5]
    return 2.0 * eps_b * a[s + 2] + a[p + 6] + 4.0 * eps_b ** 2


def adaptive_sta_advance(a, p, s, period, frozen):
    """Adaptive STA: ``w' = -beta sign(s)``; ``alpha' = rate sign(|s| - mu)`` above alpha_min, else eta;
    alpha kept in [alpha_min, alpha_max]; nothing while ``frozen``."""
    if frozen:
        return
    a[s + 1] -= adaptive_sta_beta(a, p, s) * sign(a[s]) * period
    if a[s + 2] > a[p + 2]:
        da = a[p + 4] * sign(abs(a[s]) - a[p + 1])
    else:
        da = a[p + 7]
    a[s + 2] = min(max(a[s + 2] + da * period, a[p + 2]), a[p + 3])


# ---- barrier-function gain and SMC (controllers/smc_barrier.py, Park, Kim & Suk eqs. 42-43) ----------

def barrier_gain(a, p, s, sv):
    """M(s) of eq. (43) for the sliding variable ``sv`` (written at ``a[s + 1]``): phase a
    (``M = Ma``) until the first time ``|s| <= eps/2``, then phase b
    (``M = m_scale |s| / (eps - |s|)``, ``m_max`` outside the band); capped at ``m_max``."""
    eps, m_scale, m_max = a[p + 1], a[p + 3], a[p + 4]
    mag = abs(sv)
    if a[s + 2] == 0.0 and mag <= 0.5 * eps:
        a[s + 2] = 1.0  # phase b from the first time |s| <= eps/2
    if a[s + 2] == 0.0:
        m = a[s + 3]
    elif mag >= eps:
        m = m_max
    else:
        m = m_scale * mag / (eps - mag)
    a[s + 1] = m if m < m_max else m_max
    return a[s + 1]


def barrier_gain_advance(a, p, s, period, frozen):
    """Phase a: ``Ma' = m_bar |s|`` (``adapt`` ADAPT_S) or ``m_bar |s'|`` (ADAPT_S_RATE: backward
    difference of s over the period), capped at m_max; not while ``frozen`` nor in phase b."""
    sv = a[s]
    if a[s + 2] == 0.0 and not frozen:
        if a[p + 5] == ADAPT_S:
            a[s + 3] = min(a[s + 3] + a[p + 2] * abs(sv) * period, a[p + 4])
        elif a[s + 5] != 0.0:
            a[s + 3] = min(a[s + 3] + a[p + 2] * abs(sv - a[s + 4]), a[p + 4])
    a[s + 4] = sv
    a[s + 5] = 1.0


def barrier_output(a, p, s, e, e_rate):
    """Eq. (42): ``s = e' + lam e``, ``v = -lam e' - M(s) sign(s)``."""
    lam = a[p]
    sv = e_rate + lam * e
    a[s] = sv
    return -lam * e_rate - barrier_gain(a, p, s, sv) * sign(sv)


# ---- the per-axis frame (controllers/axis_law.py, pi_observer.py) ----------------------------

def axis_output(kind, a, p, s, e, e_rate):
    """The law's closed-loop error acceleration v (rad/s^2) for the errors (e, e')."""
    if kind == LAW_PD:
        return pd_output(a, p, s, e, e_rate)
    if kind == LAW_STA:
        return sta_output(a, p, s, e, e_rate)
    if kind == LAW_ADAPTIVE_STA:
        return adaptive_sta_output(a, p, s, e, e_rate)
    return barrier_output(a, p, s, e, e_rate)


def axis_advance(kind, a, p, s, period, frozen):
    """Integrate the law's states over one period (not while ``frozen``: anti-windup)."""
    if kind == LAW_STA:
        sta_advance(a, p, s, period, frozen)
    elif kind == LAW_ADAPTIVE_STA:
        adaptive_sta_advance(a, p, s, period, frozen)
    elif kind == LAW_BARRIER:
        barrier_gain_advance(a, p, s, period, frozen)


def axis_law_signals(kind, a, p, s, out):
    """Write the law's logged signals (:data:`AXIS_LAW_SIGNALS`) at ``a[out:]``; returns their count."""
    a[out] = a[s]
    if kind == LAW_PD:
        return 1
    if kind == LAW_STA:
        a[out + 1] = a[s + 1]
        return 2
    if kind == LAW_ADAPTIVE_STA:
        a[out + 1] = a[s + 1]
        a[out + 2] = a[s + 2]
        a[out + 3] = adaptive_sta_beta(a, p, s)
        return 4
    a[out + 1] = a[s + 1]
    a[out + 2] = a[s + 2]
    return 3


def axis_observer_step(a, p, z, n, w, y):
    """One axis' P (n = 2) or PI (n = 3) observer over one period: z <- Ad z + bw w + ly y
    (``Ad`` 3x3 row-major, ``bw``, ``ly`` at ``p``, ``p + 9``, ``p + 12``; Park, Kim & Suk eqs. 20-21)."""
    z0, z1, z2 = a[z], a[z + 1], a[z + 2]
    if n == 3:  # the rows written out (see luenberger_step)
        a[z] = a[p] * z0 + a[p + 1] * z1 + a[p + 2] * z2 + a[p + 9] * w + a[p + 12] * y
        a[z + 1] = a[p + 3] * z0 + a[p + 4] * z1 + a[p + 5] * z2 + a[p + 10] * w + a[p + 13] * y
        a[z + 2] = a[p + 6] * z0 + a[p + 7] * z1 + a[p + 8] * z2 + a[p + 11] * w + a[p + 14] * y
    else:
        a[z] = a[p] * z0 + a[p + 1] * z1 + a[p + 9] * w + a[p + 12] * y
        a[z + 1] = a[p + 3] * z0 + a[p + 4] * z1 + a[p + 10] * w + a[p + 13] * y


def axis_observers_step(a, obs, b, z, n, u0, u1, y0, y1):
    """Both axes' observers (parameters at ``obs``, stride AX_OBS_STRIDE; states at ``z``, stride 3)
    fed with the voltages (u0, u1) V through ``B_lower`` (at ``b``) and the measured angles (y0, y1) rad."""
    axis_observer_step(a, obs, z, n, a[b] * u0 + a[b + 1] * u1, y0)
    axis_observer_step(a, obs + AX_OBS_STRIDE, z + 3, n, a[b + 2] * u0 + a[b + 3] * u1, y1)


def h_volts(a, binv, d0, d1):
    """Eq. (42)'s ``h = -B_lower^-1 dhat`` (V) for the PI observers' disturbance estimates (rad/s^2)."""
    return -(a[binv] * d0 + a[binv + 1] * d1), -(a[binv + 2] * d0 + a[binv + 3] * d1)


def axis_frame_update(a, par, st, io, vm, period, v_max):
    """One tick of :class:`controllers.axis_law.AxisLawController` (both axes).

    State from the measurements (observer none) or the P/PI observers; per axis
    ``v = law(e, e')``; ``u = B_lower^-1 (v + r'' - A_lower x)`` (+ h = -B_lower^-1 dhat with
    the PI observer's h feedback, Park, Kim & Suk eq. 42); the laws advance (frozen while either
    command exceeds ``v_max``); the observers step with the clipped command.
    """
    obs = a[par + AX_FLAGS]
    y = io + IO_Y
    r = io + IO_R
    if obs == OBS_NONE:
        x0, x1, x2, x3 = a[y], a[y + 1], a[y + 2], a[y + 3]
    else:
        z = st + AX_Z
        x0, x1, x2, x3 = a[z], a[z + 3], a[z + 1], a[z + 4]
    k0, k1 = a[par + AX_FLAGS + 1], a[par + AX_FLAGS + 2]
    p0, p1 = par + AX_LAW, par + AX_LAW + AX_LAW_STRIDE
    s0, s1 = st + AX_LS, st + AX_LS + AX_LS_STRIDE
    v0 = axis_output(k0, a, p0, s0, x0 - a[r], x2 - a[r + 2])
    v1 = axis_output(k1, a, p1, s1, x1 - a[r + 1], x3 - a[r + 3])
    a[st + AX_V], a[st + AX_V + 1] = v0, v1
    u0, u1 = volts(a, vm, x0, x1, x2, x3, v0 + a[r + 4], v1 + a[r + 5])
    if a[par + AX_FLAGS + 3] != 0.0:  # h feedback
        h0, h1 = h_volts(a, par + AX_BINV, a[st + AX_Z + 2], a[st + AX_Z + 5])
        a[st + AX_H], a[st + AX_H + 1] = h0, h1
        u0 += h0
        u1 += h1
    frozen = not unsaturated(u0, u1, v_max)
    axis_advance(k0, a, p0, s0, period, frozen)
    axis_advance(k1, a, p1, s1, period, frozen)
    if obs != OBS_NONE:
        axis_observers_step(a, par + AX_OBS, par + AX_B, st + AX_Z, 3 if obs == OBS_PI else 2,
                            clip(u0, v_max), clip(u1, v_max), a[y], a[y + 1])
    sig = io + IO_SIG
    a[sig], a[sig + 1], a[sig + 2], a[sig + 3] = x0, x1, x2, x3
    a[sig + 4], a[sig + 5] = v0, v1
    a[sig + 6], a[sig + 7] = a[st + AX_H], a[st + AX_H + 1]
    n0 = axis_law_signals(k0, a, p0, s0, sig + 8)
    axis_law_signals(k1, a, p1, s1, sig + 8 + n0)
    a[io + IO_U], a[io + IO_U + 1] = u0, u1
    return u0, u1
