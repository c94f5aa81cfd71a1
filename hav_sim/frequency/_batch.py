"""The batch kernel of populations: stacked base-motion solves of many linear models at once.

Arrays in, arrays out, nothing else (no model, no MuJoCo): a GPU backend (JAX, MuJoCo Warp)
can replace :func:`base_motion_vectorized` (or :func:`base_motion`) by a function of the same
signature. Each variant's solve is Eq. 4.15 exactly as
:func:`hav_sim.model.linear.base_motion_responses` writes it,

    (K_ff - w^2 M_ff + j w C_ff) X_f = -(K_fb - w^2 M_fb + j w C_fb).

Two kernels solve it:

- :func:`base_motion`, the reference: one LAPACK solve (LU with partial pivoting) per variant
  and frequency, ``numpy.linalg.solve`` over (n, f, d, d) stacks. Its cost is LAPACK's call
  overhead, about 1 us per small complex solve.
- :func:`base_motion_vectorized`, the one populations use: the same Gaussian elimination, but
  with every (variant, line) system of a chunk as one lane of NumPy vectors, entry by entry,
  and only over the entries that are non-zero in some variant (a hand-arm chain's matrices
  are banded: the bent arm's 6 free coordinates take 32 complex multiply-adds per system where a
  dense LU and its two triangular solves take 100). It does not pivot, so it checks every
  variant: one whose multipliers are all at most 1 in modulus (the bound partial pivoting
  enforces, with its growth bound and so its backward error) is kept; one that exceeds it is
  kept if its componentwise backward error (:func:`backward_error`) is at most
  :data:`BACKWARD_TOL` on every line; any other (or a result that is not finite) is solved
  again by :func:`base_motion`, and counted. Given ``project``, it returns linear functionals
  of the coordinates (a population's tendon stretches and output sites' motions) instead of the
  coordinates, formed while each chunk is in cache.

Both are per-variant computations (every operation is elementwise over the variants, or a
LAPACK call per matrix), so a variant's response does not depend on which variants share its chunk.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "DEFAULT_MAX_BYTES",
    "MULTIPLIER_BOUND",
    "BACKWARD_TOL",
    "chunk_size",
    "elimination_plan",
    "base_motion",
    "base_motion_vectorized",
    "backward_error",
]

#: Working memory a chunk of variants may take (complex stacks of the free-free block), bytes.
DEFAULT_MAX_BYTES = 64 << 20
#: Largest multiplier modulus the unpivoted elimination accepts outright (partial pivoting's own bound).
MULTIPLIER_BOUND = 1.0
#: Largest componentwise backward error accepted from a variant whose multipliers exceed that bound.
BACKWARD_TOL = 64 * np.finfo(float).eps
#: Systems per vector of the vectorized elimination (variants x lines of one chunk): a few
#: 100 kB per entry, so that a chunk's working set stays near a core's cache.
_LANES = 8192


def chunk_size(n_freqs: int, n_free: int, max_bytes: int = DEFAULT_MAX_BYTES) -> int:
    """Variants per chunk so that the chunk's complex stacks stay within ``max_bytes``.

    Parameters
    ----------
    n_freqs : int
        Frequencies solved per variant.
    n_free : int
        Free coordinates (the size of each solve).
    max_bytes : int, optional
        Memory bound of one chunk's working arrays, bytes.

    Returns
    -------
    int
        At least 1.

    Examples
    --------
    >>> chunk_size(99, 6, 64 << 20)
    336
    """
    # the dynamic stiffness, its LAPACK copy and the right-hand side with the solution: ~3 stacks
    per_variant = 3 * 16 * n_freqs * n_free * (n_free + 1)
    return max(1, int(max_bytes // per_variant))


def base_motion(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    drive: int,
    freqs_hz: np.ndarray,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> np.ndarray:
    """Coordinate responses of n linear models per unit motion of their driven coordinate.

    Parameters
    ----------
    M, C, K : ndarray, shape (n, nv, nv)
        Mass, damping and stiffness matrices of each variant.
    drive : int
        Index of the driven coordinate (the same in every variant).
    freqs_hz : ndarray, shape (nf,)
        Frequencies, Hz (> 0).
    max_bytes : int, optional
        Memory bound of one chunk of variants (:func:`chunk_size`), decided before allocating.

    Returns
    -------
    ndarray, complex, shape (n, nf, nv)
        ``q[i, k]``: variant i's coordinates at ``freqs_hz[k]``, with ``q[i, k, drive] = 1``.

    Examples
    --------
    A mass of 1 kg on a 4 N/m spring from the driven point, at w = 1 rad/s: X/Z = k / (k - w^2 m).

    >>> M = np.array([[[0.0, 0.0], [0.0, 1.0]]]); K = 4.0 * np.array([[[1.0, -1.0], [-1.0, 1.0]]])
    >>> q = base_motion(M, 0 * K, K, 0, np.array([0.5 / np.pi]))
    >>> q.shape, round(float(q[0, 0, 1].real), 12)
    ((1, 1, 2), 1.333333333333)
    """
    n, nv = M.shape[0], M.shape[1]
    freqs_hz = np.asarray(freqs_hz, dtype=float)
    free = _free(nv, drive)
    out = np.zeros((n, freqs_hz.size, nv), dtype=complex)
    out[:, :, drive] = 1.0
    # (variant, frequency, matrix entry) with the entries flattened: the ufuncs' inner loops then
    # run over d*d entries, not over rows of d (the difference is 2.5x at d = 6)
    w = 2.0 * np.pi * freqs_hz[None, :, None]
    w2 = w**2
    nf, d = freqs_hz.size, free.size
    blocks = [(X[:, free][:, :, free].reshape(n, 1, d * d), X[:, free, drive].reshape(n, 1, d)) for X in (M, C, K)]
    step = chunk_size(nf, d, max_bytes)
    for s0 in range(0, n, step):
        part = slice(s0, s0 + step)
        D = _dynamic_stiffness(*(a[part] for a, _ in blocks), w, w2).reshape(-1, nf, d, d)
        rhs = _dynamic_stiffness(*(b[part] for _, b in blocks), w, w2)
        np.negative(rhs, out=rhs)
        out[part][:, :, free] = np.linalg.solve(D, rhs[..., None])[..., 0]
    return out


def _free(nv: int, drive: int) -> np.ndarray:
    """The coordinates other than the driven one, in order: the unknowns of a base-motion system."""
    return np.array([i for i in range(nv) if i != drive], dtype=int)


def _dynamic_stiffness(M: np.ndarray, C: np.ndarray, K: np.ndarray, w: np.ndarray, w2: np.ndarray) -> np.ndarray:
    """K - w^2 M + j w C per variant and frequency, written part by part into one complex array.

    The same numbers as the complex expression of the single-model solve (its real part is
    K - w^2 M, its imaginary part w C), without its temporaries.
    """
    D = np.empty((M.shape[0], w.shape[1], M.shape[2]), dtype=complex)
    np.multiply(w2, M, out=D.real)
    np.subtract(K, D.real, out=D.real)
    np.multiply(w, C, out=D.imag)
    return D


def elimination_plan(pattern: np.ndarray) -> tuple[np.ndarray, list[tuple[list[int], list[int]]]]:
    """The structure of an unpivoted LU of matrices with a given non-zero pattern.

    Parameters
    ----------
    pattern : ndarray of bool, shape (d, d)
        Entries that may be non-zero.

    Returns
    -------
    filled : ndarray of bool, shape (d, d)
        ``pattern`` with the fill-in of the factorization.
    steps : list of (rows, cols)
        Per pivot k: the rows below it with a non-zero in column k (each gets a multiplier),
        and the columns right of it with a non-zero in row k (each such row updates them).

    Examples
    --------
    A tridiagonal pattern has no fill-in:

    >>> tridiagonal = np.abs(np.subtract.outer(np.arange(3), np.arange(3))) <= 1
    >>> filled, steps = elimination_plan(tridiagonal)
    >>> int(filled.sum()), steps
    (7, [([1], [1]), ([2], [2]), ([], [])])
    """
    filled = np.array(pattern, dtype=bool) | np.eye(len(pattern), dtype=bool)
    d, steps = len(filled), []
    for k in range(d):
        rows = [i for i in range(k + 1, d) if filled[i, k]]
        cols = [j for j in range(k + 1, d) if filled[k, j]]
        filled[np.ix_(rows, cols)] = True
        steps.append((rows, cols))
    return filled, steps


def base_motion_vectorized(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    drive: int,
    freqs_hz: np.ndarray,
    max_bytes: int = DEFAULT_MAX_BYTES,
    project: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`base_motion` by a vectorized, guarded elimination: the same responses, faster.

    Parameters
    ----------
    M, C, K, drive, freqs_hz
        The variants' matrices, the driven coordinate and the frequencies, as :func:`base_motion`.
    max_bytes : int, optional
        Memory bound of one chunk of variants, decided before allocating.
    project : ndarray, shape (r, nv), optional
        Linear functionals of the coordinates (tendon stretches, sites' motions): return
        ``q @ project.T``, formed while each chunk is in cache, instead of ``q``.

    Returns
    -------
    q : ndarray, complex, shape (n, nf, nv), or (n, nf, r) with ``project``
        As :func:`base_motion`.
    direct : ndarray of bool, shape (n,)
        The variants the guard gave to :func:`base_motion`: a multiplier above
        :data:`MULTIPLIER_BOUND` in modulus and a backward error above :data:`BACKWARD_TOL`
        on some line, or a result that is not finite.

    Examples
    --------
    >>> M = np.array([[[0.0, 0.0], [0.0, 1.0]]]); K = 4.0 * np.array([[[1.0, -1.0], [-1.0, 1.0]]])
    >>> q, direct = base_motion_vectorized(M, 0 * K, K, 0, np.array([0.5 / np.pi]))
    >>> round(float(q[0, 0, 1].real), 12), direct.tolist()
    (1.333333333333, [False])
    """
    n, nv = M.shape[0], M.shape[1]
    freqs_hz = np.asarray(freqs_hz, dtype=float)
    free = _free(nv, drive)
    nf, d = freqs_hz.size, free.size
    P = np.eye(nv) if project is None else np.asarray(project, dtype=float).reshape(-1, nv)
    out = np.empty((n, nf, len(P)), dtype=complex)
    direct = np.zeros(n, dtype=bool)
    if d == 0 or n == 0:  # nothing free, or no variants
        out[...] = P[:, drive]
        return out, direct
    plan, mat, rhs, per_variant = _plan(M, C, K, drive, free, nf)
    per_variant += 16 * nf * (len(P) + 1)  # the functionals of a chunk and their scratch row
    step = max(1, min(int(max_bytes // per_variant), _LANES // max(nf, 1)))
    w = 2.0 * np.pi * freqs_hz
    for s0 in range(0, n, step):
        part = slice(s0, s0 + step)
        x, ok = _eliminate(plan, [a[:, part] for a in mat], [b[:, part] for b in rhs], w)
        direct[part] = ~ok
        out[part] = np.moveaxis(_functionals(P, drive, free, x), 0, -1)
    if direct.any() and project is not None:  # the suspects again, as coordinates for the second check
        suspect = np.flatnonzero(direct)
        q, direct[suspect] = base_motion_vectorized(M[suspect], C[suspect], K[suspect], drive, freqs_hz, max_bytes)
        out[suspect] = q @ P.T
    elif direct.any():  # the second check: a variant solved to within BACKWARD_TOL on every line is kept
        suspect = np.flatnonzero(direct)
        suspect = suspect[np.isfinite(out[suspect]).all(axis=(1, 2))]
        omega = backward_error(M[suspect], C[suspect], K[suspect], drive, freqs_hz, out[suspect], max_bytes)
        direct[suspect[np.all(omega <= BACKWARD_TOL, axis=1)]] = False
        out[direct] = base_motion(M[direct], C[direct], K[direct], drive, freqs_hz, max_bytes)
    return out, direct


def _functionals(P: np.ndarray, drive: int, free: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``P q`` per lane, (r, variants, lines), over each row's non-zero coefficients only."""
    y = np.empty((len(P),) + x.shape[1:], dtype=complex)
    tmp = np.empty(x.shape[1:], dtype=complex)
    for r, row in enumerate(P):
        y[r] = row[drive]
        for j in np.flatnonzero(row[free]):
            if row[free[j]] in (1.0, -1.0):  # a tendon's difference of coordinates: no product
                (np.add if row[free[j]] > 0 else np.subtract)(y[r], x[j], out=y[r])
            else:
                y[r] += np.multiply(x[j], row[free[j]], out=tmp)
    return y


def _plan(M: np.ndarray, C: np.ndarray, K: np.ndarray, drive: int, free: np.ndarray, nf: int) -> tuple:
    """The elimination's structure and inputs: (index, steps, coupled rows), the (M, C, K) rows of
    the pattern's entries and of the coupled right-hand side, (entries, n) each, and the bytes
    one variant's chunk arrays take."""
    d = free.size
    nonzero = lambda X: np.any(X != 0, axis=0)  # noqa: E731
    pattern = nonzero(M[:, free][:, :, free]) | nonzero(C[:, free][:, :, free]) | nonzero(K[:, free][:, :, free])
    filled, steps = elimination_plan(pattern)
    where = np.argwhere(pattern)
    coupled = np.flatnonzero(nonzero(M[:, free, drive]) | nonzero(C[:, free, drive]) | nonzero(K[:, free, drive]))
    # per entry, a contiguous row over the variants
    mat = [X[:, free[where[:, 0]], free[where[:, 1]]].T for X in (M, C, K)]
    rhs = [X[:, free[coupled], drive].T for X in (M, C, K)]
    # the pattern's entries first (written in place), then the fill-in
    index = -np.ones((d, d), dtype=int)
    index[where[:, 0], where[:, 1]] = np.arange(len(where))
    fill = np.argwhere(filled & ~pattern)
    index[fill[:, 0], fill[:, 1]] = len(where) + np.arange(len(fill))
    # the entries, the right-hand side with the solution, a pivot's reciprocal, a scratch row, the guard's two
    per_variant = 16 * nf * (int(filled.sum()) + d + 3)
    return (index, steps, coupled), mat, rhs, per_variant


def _eliminate(plan: tuple, mat: list, rhs: list, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Solve one chunk's systems, each (variant, line) a lane of every entry's vector.

    ``mat`` and ``rhs`` are the (M, C, K) rows of the pattern's entries and of the coupled
    right-hand side rows, (entries, variants) each. Returns the solution (d, variants, lines)
    and which variants passed the guard.
    """
    index, steps, coupled = plan
    d, nc, nf = len(steps), mat[0].shape[1], w.size
    A = np.zeros((int(index.max()) + 1, nc, nf), dtype=complex)
    x = np.zeros((d, nc, nf), dtype=complex)
    _stiffness(A[: mat[0].shape[0]], *mat, w)  # the pattern's entries come first, the fill-in after
    for r, row in enumerate(coupled):
        _stiffness(x[row : row + 1], *(b[r : r + 1] for b in rhs), w)
        np.negative(x[row], out=x[row])
    worst = np.zeros((nc, nf))
    tmp, mod = np.empty((nc, nf), dtype=complex), np.empty((nc, nf))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k, (rows, cols) in enumerate(steps):
            inv = 1.0 / A[index[k, k]]
            for i in rows:
                m = A[index[i, k]]
                m *= inv  # the multiplier, kept where the eliminated entry was (as LAPACK's LU)
                np.multiply(m.real, m.real, out=mod)
                mod += m.imag**2
                np.maximum(worst, mod, out=worst)  # NaN stays NaN, and fails the guard
                for j in cols:
                    np.multiply(m, A[index[k, j]], out=tmp)
                    A[index[i, j]] -= tmp
                np.multiply(m, x[k], out=tmp)
                x[i] -= tmp
        for k in range(d - 1, -1, -1):
            for j in steps[k][1]:
                np.multiply(A[index[k, j]], x[j], out=tmp)
                x[k] -= tmp
            x[k] /= A[index[k, k]]
        ok = np.all(worst <= MULTIPLIER_BOUND**2, axis=1) & np.all(np.isfinite(x), axis=(0, 2))
    return x, ok


def _stiffness(out: np.ndarray, M: np.ndarray, C: np.ndarray, K: np.ndarray, w: np.ndarray) -> None:
    """K - w^2 M + j w C into ``out`` (entries, variants, lines), as :func:`_dynamic_stiffness` writes it."""
    np.multiply(M[:, :, None], w**2, out=out.real)
    np.subtract(K[:, :, None], out.real, out=out.real)
    np.multiply(C[:, :, None], w, out=out.imag)


def backward_error(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    drive: int,
    freqs_hz: np.ndarray,
    q: np.ndarray,
    max_bytes: int = DEFAULT_MAX_BYTES,
) -> np.ndarray:
    """Componentwise backward error of responses ``q`` as solutions of their base-motion systems.

    ``max_i |D x - b|_i / (|D| |x| + |b|)_i`` per variant and line (Oettli and Prager), with
    ``|z| = |Re z| + |Im z|`` as LAPACK's ``zgerfs`` measures it: the smallest relative change of
    each entry of D and b of which ``x`` is the exact solution.

    Parameters
    ----------
    M, C, K : ndarray, shape (n, nv, nv)
        As :func:`base_motion`.
    drive : int
        The driven coordinate.
    freqs_hz : ndarray, shape (nf,)
        Frequencies, Hz.
    q : ndarray, complex, shape (n, nf, nv)
        Responses per unit motion of the driven coordinate.
    max_bytes : int, optional
        Memory bound of one chunk of variants.

    Returns
    -------
    ndarray, shape (n, nf)

    Examples
    --------
    >>> M = np.array([[[0.0, 0.0], [0.0, 1.0]]]); K = 4.0 * np.array([[[1.0, -1.0], [-1.0, 1.0]]])
    >>> f = np.array([0.5 / np.pi])
    >>> float(backward_error(M, 0 * K, K, 0, f, base_motion(M, 0 * K, K, 0, f))[0, 0])
    0.0
    """
    n, nv = M.shape[0], M.shape[1]
    free = _free(nv, drive)
    w = 2.0 * np.pi * np.asarray(freqs_hz, dtype=float)[None, :, None, None]
    out = np.zeros((n, w.size))
    step = chunk_size(w.size, free.size, max_bytes)
    for s0 in range(0, n, step):
        part = slice(s0, s0 + step)
        m, c, k = (X[part][:, None][..., free, :] for X in (M, C, K))
        re = k - w**2 * m  # (variants, lines, d, nv): the free rows, every column
        im = w * c
        x = q[part][..., None]
        r_re = re @ x.real - im @ x.imag
        r_im = re @ x.imag + im @ x.real
        scale = np.abs(re) @ (np.abs(x.real) + np.abs(x.imag)) + np.abs(im) @ (np.abs(x.real) + np.abs(x.imag))
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = ((np.abs(r_re) + np.abs(r_im)) / scale)[..., 0]
        out[part] = np.max(np.where(scale[..., 0] > 0, ratio, 0.0), axis=-1)
    return out
