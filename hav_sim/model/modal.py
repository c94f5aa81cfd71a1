"""Modal analysis of the linearized model with its driven coordinate held fixed.

* Undamped natural frequencies and mode shapes from the generalized eigenproblem
  K phi = w^2 M phi.
* Damped eigenvalues from the first-order form of M q'' + C q' + K q = 0.
* Matching: each undamped mode takes the damped eigenvalue pair whose eigenvector
  (displacement part) correlates best with its shape (modal assurance criterion),
  assigned one-to-one with the Hungarian algorithm. Under-damped pairs (complex
  conjugates) are matched first; the modes left over are over-damped and take two
  real roots each, again by best correlation. For an over-damped mode the damped
  frequency is ``None`` and the damping ratio (> 1) follows from its two real roots
  r1, r2: w^2 = r1 r2, zeta = -(r1 + r2) / (2 w).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eig, eigh

from hav_sim.model.linear import LinearModel


@dataclass(frozen=True)
class Mode:
    """One mode of vibration.

    Attributes
    ----------
    natural_hz : float
        Undamped natural frequency from (M, K).
    damped_hz : float or None
        Damped frequency |Im(lambda)| / 2 pi, or None if the mode is over-damped.
    damping_ratio : float
    shape : ndarray
        Undamped mode shape normalized so that its largest component is +1.
    dominant_dof : str
        Coordinate with the largest mode-shape component (as in Tables 4.6 and 4.9).
    """

    natural_hz: float
    damped_hz: float | None
    damping_ratio: float
    shape: np.ndarray
    dominant_dof: str


def _mac(a: np.ndarray, b: np.ndarray) -> float:
    return float(abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real))


def free_matrices(lin: LinearModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K of the free coordinates (driven coordinate clamped).

    Parameters
    ----------
    lin : LinearModel
        The linear model.

    Returns
    -------
    tuple of ndarray
        M, C, K of the free coordinates.
    """
    ix = np.ix_(lin.free, lin.free)
    return lin.M[ix], lin.C[ix], lin.K[ix]


def modes(lin: LinearModel) -> list[Mode]:
    """Modes of the model with the driven coordinate clamped, by natural frequency, high to low.

    Parameters
    ----------
    lin : LinearModel
        The linear model.

    Returns
    -------
    list of Mode
        Natural frequency, damping ratio and shape of each mode.
    """
    M, C, K = free_matrices(lin)
    n = M.shape[0]
    names = [lin.dof_names[i] for i in lin.free]
    w2, phi = eigh(K, M)
    wn = np.sqrt(np.clip(w2, 0.0, None))

    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam, vec = eig(A)
    disp = vec[:n, :]
    # A mode's real roots can differ by orders of magnitude, so "real" is judged
    # relative to the root's own size.
    is_real = np.abs(lam.imag) <= 1e-9 * np.abs(lam)
    pairs = [i for i in range(2 * n) if not is_real[i] and lam[i].imag > 0]
    reals = [i for i in range(2 * n) if is_real[i]]

    damped = [None] * n
    zeta = np.zeros(n)
    if pairs:
        cost = -np.array([[_mac(phi[:, m], disp[:, p]) for p in pairs] for m in range(n)])
        rows, cols = _assign(cost)
        for m, c in zip(rows, cols):
            lam_p = lam[pairs[c]]
            damped[m] = abs(lam_p.imag) / (2 * np.pi)
            zeta[m] = -lam_p.real / abs(lam_p)
    over = [m for m in range(n) if damped[m] is None]
    if over:
        # Two slots per over-damped mode for its two real roots.
        slots = [m for m in over for _ in (0, 1)]
        cost = -np.array([[_mac(phi[:, m], disp[:, r].real) for r in reals] for m in slots])
        rows, cols = _assign(cost)
        roots = {m: [] for m in over}
        for s, c in zip(rows, cols):
            roots[slots[s]].append(lam[reals[c]].real)
        for m, (r1, r2) in roots.items():
            zeta[m] = -(r1 + r2) / (2.0 * np.sqrt(r1 * r2))

    out = []
    for m in range(n):
        shape = phi[:, m] / phi[np.argmax(np.abs(phi[:, m])), m]
        out.append(
            Mode(float(wn[m] / (2 * np.pi)), damped[m], float(zeta[m]), shape, names[int(np.argmax(np.abs(shape)))])
        )
    return sorted(out, key=lambda md: -md.natural_hz)


#: A root of the first-order system within this fraction of the largest root's size of
#: the imaginary axis is taken as on it: the eigenvalues are accurate only to about that
#: (rounding times the spread of the roots), so such a root cannot be told from an unstable one.
STABILITY_RTOL = 1e-12


def instability(lin: LinearModel) -> str | None:
    """Why the clamped model is not asymptotically stable, in words, or None if it is.

    Stable means finite matrices, every root of M q'' + C q' + K q = 0 in the left
    half-plane (by more than :data:`STABILITY_RTOL` of the largest root) and every mode's
    damping ratio finite and positive.

    Parameters
    ----------
    lin : LinearModel
        The linear model.

    Returns
    -------
    str or None
        The reason, or None for a stable model.
    """
    M, C, K = free_matrices(lin)
    if not all(np.all(np.isfinite(x)) for x in (M, C, K)):
        return "its mass, damping or stiffness matrix is not finite"
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    lam = np.linalg.eigvals(A)
    if not np.all(np.isfinite(lam)):
        return "its eigenvalues are not finite"
    worst = int(np.argmax(lam.real))
    if lam.real[worst] >= -STABILITY_RTOL * float(np.abs(lam).max()):
        root = lam[worst].real if lam[worst].imag == 0 else lam[worst]
        return f"a root at {root:.3g} /s is not inside the left half-plane to rounding (a free or growing motion)"
    bad = [m for m in modes(lin) if not (np.isfinite(m.damping_ratio) and m.damping_ratio > 0)]
    if bad:
        m = bad[0]
        return f"the mode at {m.natural_hz:.4g} Hz ({m.dominant_dof}) has damping ratio {m.damping_ratio}"
    return None


def _assign(cost):
    """Optimal one-to-one assignment (scipy.optimize, imported here: it is slow to import)."""
    from scipy.optimize import linear_sum_assignment

    return linear_sum_assignment(cost)
