"""What the data can pin: honest information, posterior intervals and not-identified verdicts.

The fit's parameters are z = ln(multiplier), each with a Gaussian prior N(0, sigma_p^2)
(the base set's stated uncertainty). At the optimum, with J the Jacobian of the data
residuals r (in units of each channel's noise) with respect to z and H = J^T J:

* **data covariance**, robust: C = H^-1 (S + H) H^-1 with S = sum_b g_b g_b^T the
  batch-means long-run covariance of the score g_b = sum over batch b of J_i^T r_i
  (batches of :data:`BATCH_S` seconds of one channel of one experiment). The residual a
  model leaves is correlated over seconds (a window's initial-state error, an encoder
  count held while the arm stops, a smooth model error): S counts each batch once, whatever
  the correlation inside it, and grows with the residual actually left, so a model that
  cannot explain the data earns no more confidence than its residual allows. The added H is
  the noise floor's own covariance (the intervals are never zero-width);
* **information** I = pinv(C) (none along directions the data do not see), relative to
  the prior I~ = D I D, D = diag(sigma_p);
* **posterior** covariance of z: D (I~ + 1)^-1 D; the 95 % interval of a multiplier is
  exp(z +- 1.96 sd);
* **identified** when the posterior sd is below :data:`IDENTIFIED_RATIO` x the prior sd
  (the data say at least about three times what the prior says). Otherwise "not
  identified", with the reason: confounded with the parameter it is most correlated with
  in the posterior (|corr| >= :data:`CONFOUNDED`), else the data barely see it.

``whiteness``: the cost over the noise floor and the mean lag-1 autocorrelation; above
:data:`MISMATCH_RATIO` the model is said not to explain the data.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Block", "Assessment", "assess", "lag1", "IDENTIFIED_RATIO", "CONFOUNDED", "MISMATCH_RATIO", "BATCH_S"]

IDENTIFIED_RATIO = 0.5
"""A parameter is identified when its posterior sd is below this fraction of its prior sd."""
CONFOUNDED = 0.7
"""|posterior correlation| from which a not-identified parameter is named confounded."""
MISMATCH_RATIO = 4.0
"""Cost over the noise floor above which the model is said not to explain the data."""
BATCH_S = 1.0
"""Length of the batches of the robust covariance, s."""


@dataclass(frozen=True)
class Block:
    """The residual entries of one channel of one experiment.

    Attributes:
        rows: their indices in the residual vector.
        noise_sd: the channel's noise floor in residual units.
        label: ``experiment:channel``.
        batch: the batch of each row (:data:`BATCH_S` of record time; one per row of a table).
    """

    rows: np.ndarray
    noise_sd: float
    label: str
    batch: np.ndarray


@dataclass(frozen=True)
class Assessment:
    """What :func:`assess` found (arrays over the fitted parameters, z units)."""

    names: tuple[str, ...]
    posterior_sd: np.ndarray
    prior_sd: np.ndarray
    data_sd: np.ndarray           # inf where the data alone cannot pin it
    correlation: np.ndarray       # posterior correlation matrix
    identified: tuple[bool, ...]
    reasons: tuple[str | None, ...]
    cost: float
    noise_floor: float
    lag1_mean: float
    condition: float              # of the prior-scaled information I~ (inf: singular)

    @property
    def ratio(self) -> float:
        """Cost over the noise floor (1: the residual is noise)."""
        return self.cost / self.noise_floor if self.noise_floor > 0 else math.inf

    @property
    def explains_data(self) -> bool:
        return self.ratio <= MISMATCH_RATIO


def lag1(r: np.ndarray) -> float:
    """Lag-1 autocorrelation of ``r`` about zero, clipped to [0, 0.999] (0 for < 3 samples)."""
    if len(r) < 3:
        return 0.0
    den = float(r @ r)
    if den <= 0.0:
        return 0.0
    return float(min(max(float(r[1:] @ r[:-1]) / den, 0.0), 0.999))


def assess(names: Sequence[str], jac: np.ndarray, residual: np.ndarray, blocks: Sequence[Block],
           prior_sd: np.ndarray) -> Assessment:
    """Information, posterior and verdicts at an optimum (see the module docstring).

    Args:
        names: the fitted parameters.
        jac: (n_residuals, p) Jacobian of the data residuals w.r.t. z = ln(multiplier).
        residual: (n_residuals,) data residuals at the optimum.
        blocks: the channel blocks of the residual.
        prior_sd: (p,) prior sd of z.
    """
    p = len(names)
    H = jac.T @ jac
    S = np.zeros((p, p))
    floor = 0.0
    lags = []
    for b in blocks:
        r = residual[b.rows]
        floor += b.noise_sd ** 2 * len(r)
        lags.append(lag1(r))
        scores = jac[b.rows] * r[:, None]
        _, where = np.unique(b.batch, return_inverse=True)
        g = np.zeros((int(where.max()) + 1 if len(where) else 0, p))
        np.add.at(g, where, scores)
        S += g.T @ g
    H_inv = np.linalg.pinv(H, hermitian=True) if p else np.zeros((0, 0))
    data_cov = H_inv @ (S + H) @ H_inv
    info = np.linalg.pinv(data_cov, hermitian=True) if p else np.zeros((0, 0))
    D = np.diag(prior_sd)
    rel = D @ info @ D
    eig = np.linalg.eigvalsh(rel) if p else np.zeros(0)
    condition = float(eig.max() / eig.min()) if p and eig.min() > 1e-12 * max(eig.max(), 1e-300) else math.inf
    post_cov = D @ np.linalg.inv(rel + np.eye(p)) @ D if p else np.zeros((0, 0))
    post_sd = np.sqrt(np.maximum(np.diag(post_cov), 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        corr = post_cov / np.outer(post_sd, post_sd)
    seen = np.diag(H) > 0
    data_sd = np.where(seen & np.isfinite(condition), np.sqrt(np.maximum(np.diag(data_cov), 0.0)), math.inf)
    identified, reasons = [], []
    for k, n in enumerate(names):
        ok = bool(post_sd[k] < IDENTIFIED_RATIO * prior_sd[k])
        identified.append(ok)
        if ok:
            reasons.append(None)
            continue
        others = [(abs(corr[k, j]), j) for j in range(p) if j != k and np.isfinite(corr[k, j])]
        best = max(others, default=(0.0, -1))
        shrink = f"the data leave {100 * post_sd[k] / prior_sd[k]:.0f} % of its prior sd"
        if best[0] >= CONFOUNDED:
            j = best[1]
            reasons.append(f"confounded with {names[j]} (posterior correlation {corr[k, j]:+.2f}); {shrink}")
        elif not seen[k]:
            reasons.append("the data do not depend on it (zero sensitivity)")
        else:
            reasons.append(f"the data barely see it: {shrink}")
    cost = float(residual @ residual)
    return Assessment(tuple(names), post_sd, np.asarray(prior_sd, float), data_sd, corr, tuple(identified),
                      tuple(reasons), cost, floor, float(np.mean(lags)) if lags else 0.0, condition)
