"""Biodynamic metrics estimated from logged time series.

* :func:`cross_spectra` — Welch auto and cross spectra of many channels against one
  reference from a single pass of FFTs (Hann window, 50 % overlap, resolution fs/nperseg),
  which is what makes H1 for every output cost one FFT per channel.
* :func:`h1` — H1 frequency-response estimate and coherence.
* :func:`periodic_h1` — H1 at the lines of a periodic excitation from whole-period DFTs
  (no window, no leakage), for a window that holds whole periods of a periodic steady state.
* :func:`line_spectrum` — one-sided mean-square per line of a window (rectangular):
  exact for a window that holds whole periods of a periodic steady state.
* :func:`band_sum` and :func:`third_octave_centers` — narrow-band to band values.
* :func:`mean_power` — steady-state mean with a batch-means standard error.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from hav_sim.errors import HavSimError


def segment_length(fs: float, resolution_hz: float, n: int) -> int:
    """Samples per segment of a frequency resolution, which an ``n``-sample window must hold.

    Parameters
    ----------
    fs : float
        Sample rate, Hz.
    resolution_hz : float
        Frequency resolution wanted, Hz.
    n : int
        Samples in the analysed window.

    Returns
    -------
    int
        ``round(fs / resolution_hz)``, the samples per segment.

    Raises
    ------
    HavSimError
        If the window is shorter than one segment (or a segment shorter than 8 samples).

    Examples
    --------
    >>> segment_length(10000.0, 2.0, 20000)
    5000
    """
    nperseg = int(round(fs / resolution_hz))
    if nperseg < 8 or nperseg > n:
        # The range stated is itself allowed: its ends are rounded inwards.
        allowed = f"{round3(fs / n, up=True):g} to {round3(fs / 8, up=False):g} Hz for this log" if n >= 8 else "none"
        raise HavSimError(
            f"--resolution: {resolution_hz:g} Hz needs {nperseg} samples per segment, but a segment holds 8 to "
            f"{n} samples (the analysed window) at {fs:g} Hz (allowed: {allowed})"
        )
    return nperseg


def round3(x: float, up: bool) -> float:
    """``x`` (> 0) to 3 significant digits, rounded up or down: a bound that is itself inside.

    Parameters
    ----------
    x : float
        The value, > 0.
    up : bool
        Round up (True) or down (False).

    Returns
    -------
    float
        ``x`` rounded to 3 significant digits in that direction.

    Examples
    --------
    >>> round3(0.666667, up=True), round3(1250.0, up=False)
    (0.667, 1250.0)
    """
    q = 10.0 ** (math.floor(math.log10(x)) - 2)
    return (math.ceil(x / q - 1e-9) if up else math.floor(x / q + 1e-9)) * q


def welch_segments(n: int, fs: float, resolution_hz: float, overlap: float = 0.5) -> int:
    """How many segments :func:`cross_spectra` averages over an ``n``-sample window.

    Parameters
    ----------
    n : int
        Samples in the window.
    fs : float
        Sample rate, Hz.
    resolution_hz : float
        Frequency resolution, Hz; the segment length is ``round(fs / resolution_hz)``.
    overlap : float, optional
        Fraction of a segment that successive segments share.

    Returns
    -------
    int
        The number of segments.

    Raises
    ------
    HavSimError
        If the window is shorter than one segment (see :func:`segment_length`).

    Examples
    --------
    >>> welch_segments(10000, 10000.0, 1.0), welch_segments(10000, 10000.0, 5.0)
    (1, 9)
    """
    nperseg = segment_length(fs, resolution_hz, n)
    return (n - nperseg) // _step(nperseg, overlap) + 1


def _step(nperseg: int, overlap: float) -> int:
    """Samples between the starts of successive Welch segments."""
    return max(1, int(round(nperseg * (1.0 - overlap))))


def cross_spectra(
    reference: np.ndarray, outputs: np.ndarray, fs: float, resolution_hz: float, overlap: float = 0.5
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One-sided Welch spectra G_xx, G_xy, G_yy (mean-removed Hann segments).

    Parameters
    ----------
    reference : ndarray, shape (n,)
        The reference signal x (the excitation), in its unit.
    outputs : ndarray, shape (n, m)
        The output signals y, one per column, sampled with the reference.
    fs : float
        Sample rate, Hz.
    resolution_hz : float
        Frequency resolution; the segment length is ``round(fs / resolution_hz)``.
    overlap : float, optional
        Fraction of a segment that successive segments share (0.5: 50 %).

    Returns
    -------
    f : ndarray, shape (nf,)
        Frequencies, Hz.
    gxx : ndarray, shape (nf,)
    gxy : ndarray, complex, shape (nf, m)
    gyy : ndarray, shape (nf, m)
        Densities per Hz, scaled like ``scipy.signal.csd(x, y)`` (conj(X) Y).

    Raises
    ------
    HavSimError
        If the window is shorter than one segment (see :func:`segment_length`).
    """
    nperseg = segment_length(fs, resolution_hz, reference.shape[0])
    step = _step(nperseg, overlap)
    from scipy.signal import get_window  # scipy.signal costs a run's start-up ~0.5 s; only analyses need it

    win = get_window("hann", nperseg)
    scale = 1.0 / (fs * np.sum(win**2))
    # Channel-major, so that every segment is contiguous for the FFT.
    data = np.vstack([reference[None, :], np.asarray(outputs).T])
    segs = sliding_window_view(data, nperseg, axis=1)[:, ::step]  # (nch, nseg, nperseg), a view
    nseg = segs.shape[1]
    win_fft = np.fft.rfft(win)
    nf = win_fft.size
    gxx = np.zeros(nf)
    gxy = np.zeros((data.shape[0] - 1, nf), dtype=complex)
    gyy = np.zeros((data.shape[0] - 1, nf))
    # A few segments at a time: small temporaries are reused by the allocator instead of
    # being mapped afresh (page faults cost more than the FFTs on these machines).
    for s0 in range(0, nseg, 8):
        part = segs[:, s0 : s0 + 8]
        spec = np.fft.rfft(part * win, axis=2)
        # Removing each segment's mean after the FFT (FFT is linear) saves a pass.
        spec -= part.mean(axis=2)[..., None] * win_fft
        x = spec[0]
        gxx += np.sum(np.abs(x) ** 2, axis=0)
        gxy += np.sum(np.conj(x)[None] * spec[1:], axis=1)
        gyy += np.sum(np.abs(spec[1:]) ** 2, axis=1)
    gxx *= scale / nseg
    gxy = gxy.T * (scale / nseg)
    gyy = gyy.T * (scale / nseg)
    one_sided = np.full(gxx.size, 2.0)
    one_sided[0] = 1.0
    if nperseg % 2 == 0:
        one_sided[-1] = 1.0
    f = np.fft.rfftfreq(nperseg, 1.0 / fs)
    return f, gxx * one_sided, gxy * one_sided[:, None], gyy * one_sided[:, None]


def h1(gxx: np.ndarray, gxy: np.ndarray, gyy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """H1 = G_xy / G_xx and coherence |G_xy|^2 / (G_xx G_yy), per output column.

    Parameters
    ----------
    gxx : ndarray, shape (nf,)
        Auto spectrum of the reference.
    gxy : ndarray, complex, shape (nf, m)
        Cross spectra of the reference with each output.
    gyy : ndarray, shape (nf, m)
        Auto spectra of the outputs.

    Returns
    -------
    H : ndarray, complex, shape (nf, m)
        The H1 estimate, output unit per reference unit (inf or NaN where G_xx is 0).
    coherence : ndarray, shape (nf, m)
        The ordinary coherence, 0 to 1 (0 where it is undefined).

    Examples
    --------
    >>> H, coh = h1(np.array([2.0]), np.array([[4.0 + 0j]]), np.array([[8.0]]))
    >>> H.tolist(), coh.tolist()
    ([[(2+0j)]], [[1.0]])
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        H = gxy / gxx[:, None]
        coh = np.abs(gxy) ** 2 / (gxx[:, None] * gyy)
    return H, np.nan_to_num(coh)


#: A line whose reference amplitude is below this fraction of the largest carries no excitation:
#: far above the rounding floor of float32 samples (about 1e-10 of the largest line for 1e5
#: samples), far below any line a shaker signal or tool spectrum puts in.
EXCITED_LINE_FLOOR = 1e-7


def periodic_h1(
    reference: np.ndarray, outputs: np.ndarray, fs: float, period_samples: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """H1 and coherence at the excited lines of a periodic excitation, from whole-period DFTs.

    The window must hold a whole number of periods of a periodic steady state. Each
    period's DFT (rectangular: no window) has every line of the excitation on a bin, so no
    line leaks into another and H = Y / X is exact at every excited line, however close
    the lines lie. With several periods, H1 = sum conj(X) Y / sum |X|^2 over the periods
    and the coherence measures how alike the periods are (1 in exact steady state).

    Parameters
    ----------
    reference : ndarray, shape (n,)
        The reference signal x (the excitation).
    outputs : ndarray, shape (n, m)
        The output signals y, one per column.
    fs : float
        Sample rate, Hz.
    period_samples : int
        Samples per period; ``n`` must be a whole multiple of it.

    Returns
    -------
    f : ndarray, shape (nf,)
        The excited lines, Hz: multiples of fs / period_samples (DC excluded) whose
        reference amplitude exceeds ``EXCITED_LINE_FLOOR`` of the largest.
    H : ndarray, complex, shape (nf, m)
        The H1 estimate, output unit per reference unit.
    coherence : ndarray, shape (nf, m), or None
        None for a window of one period (one DFT holds no estimate of its scatter).

    Raises
    ------
    HavSimError
        If a period is shorter than 2 samples or the window is not a whole number of periods.

    Examples
    --------
    >>> import numpy as np
    >>> from hav_sim.spectral import metrics
    >>> t = np.arange(1000) / 1000.0  # two periods of 0.5 s at 1 kHz
    >>> x = np.cos(2 * np.pi * 10 * t) + np.cos(2 * np.pi * 12 * t)
    >>> y = 2 * np.cos(2 * np.pi * 10 * t - 0.3) + 0.5 * np.cos(2 * np.pi * 12 * t)
    >>> f, H, coh = metrics.periodic_h1(x, y[:, None], 1000.0, 500)
    >>> f.tolist(), np.round(np.abs(H[:, 0]), 12).tolist(), (np.round(np.angle(H[:, 0]), 12) + 0.0).tolist()
    ([10.0, 12.0], [2.0, 0.5], [-0.3, 0.0])
    >>> bool(np.allclose(coh, 1.0))
    True
    """
    n, p = reference.shape[0], int(period_samples)
    if p < 2 or n % p:
        raise HavSimError(f"periodic FRF: the window of {n} samples is not a whole number of {p}-sample periods")
    k = n // p
    outputs = np.asarray(outputs).reshape(n, -1)
    X = np.fft.rfft(reference.reshape(k, p), axis=1)[:, 1:]  # (periods, lines)
    Y = np.fft.rfft(outputs.T.reshape(-1, k, p), axis=2)[:, :, 1:]  # (channels, periods, lines)
    gxx = np.sum(np.abs(X) ** 2, axis=0)
    gxy = np.sum(np.conj(X)[None] * Y, axis=1).T  # (lines, channels)
    excited = np.sqrt(gxx) > EXCITED_LINE_FLOOR * np.sqrt(gxx.max(initial=0.0))
    f = np.fft.rfftfreq(p, 1.0 / fs)[1:][excited]
    H = gxy[excited] / gxx[excited, None]
    if k < 2:
        return f, H, None
    gyy = np.sum(np.abs(Y) ** 2, axis=1).T[excited]
    with np.errstate(divide="ignore", invalid="ignore"):
        coh = np.abs(gxy[excited]) ** 2 / (gxx[excited, None] * gyy)
    return f, H, np.nan_to_num(coh)


def line_spectrum(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Complex line amplitudes of a window, as phasors: x(t) = sum Re(X_k e^{j w_k t}).

    Parameters
    ----------
    x : ndarray, shape (..., n)
        The window, samples along the last axis (channels as rows).
    fs : float
        Sample rate, Hz.

    Returns
    -------
    f : ndarray
        Line frequencies k fs / n (DC excluded).
    X : ndarray, complex, shape (..., nf)
        Phasors (lines along the last axis; pass channels as rows); |X_k|^2 / 2 is the
        mean square of line k. Exact for a window that holds whole periods of a
        periodic signal.

    Examples
    --------
    >>> f, X = line_spectrum(3.0 * np.cos(2 * np.pi * 50.0 * np.arange(100) / 1000.0), 1000.0)
    >>> float(f[np.argmax(abs(X))]), round(float(abs(X).max()), 12)
    (50.0, 3.0)
    """
    n = x.shape[-1]
    X = np.fft.rfft(x, axis=-1) * (2.0 / n)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    if n % 2 == 0:
        X[..., -1] *= 0.5  # the Nyquist line is not doubled
    return f[1:], X[..., 1:]


def band_sum(f: np.ndarray, per_line: np.ndarray, f_lo: float, f_hi: float) -> np.ndarray:
    """Sum of per-line values (e.g. mean squares) with f_lo <= f <= f_hi.

    Parameters
    ----------
    f : ndarray, shape (nf,)
        Line frequencies, Hz.
    per_line : ndarray, shape (nf, ...)
        A value per line (a mean square, a power), lines along the first axis.
    f_lo, f_hi : float
        The band's edges, Hz, both included.

    Returns
    -------
    ndarray
        The sum over the band's lines, shaped like one line of ``per_line``.

    Examples
    --------
    >>> float(band_sum(np.array([1.0, 2.0, 3.0]), np.array([10.0, 20.0, 30.0]), 2.0, 3.0))
    50.0
    """
    sel = (f >= f_lo) & (f <= f_hi)
    return per_line[sel].sum(axis=0)


def band_sums(f: np.ndarray, per_line: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """:func:`band_sum` for many bands [lo_i, hi_i) at once (f ascending), one pass.

    Parameters
    ----------
    f : ndarray, shape (nf,)
        Line frequencies, Hz, ascending.
    per_line : ndarray, shape (nf,)
        A value per line.
    lo, hi : ndarray, shape (nb,)
        The bands' lower (included) and upper (excluded) edges, Hz.

    Returns
    -------
    ndarray, shape (nb,)
        The sum over each band's lines.

    Examples
    --------
    >>> band_sums(np.array([1.0, 2.0, 3.0]), np.array([10.0, 20.0, 30.0]), np.array([1.0, 2.0]), np.array([2.0, 4.0]))
    array([10., 50.])
    """
    csum = np.concatenate([[0.0], np.cumsum(per_line)])
    return csum[np.searchsorted(f, hi, side="left")] - csum[np.searchsorted(f, lo, side="left")]


def third_octave_centers(f_lo: float, f_hi: float) -> np.ndarray:
    """Exact base-10 one-third-octave centre frequencies 10^(n/10) within [f_lo, f_hi].

    Parameters
    ----------
    f_lo, f_hi : float
        The range, Hz, both included.

    Returns
    -------
    ndarray
        The centre frequencies, Hz, ascending.

    Examples
    --------
    >>> np.round(third_octave_centers(6.3, 12.6), 2)
    array([ 6.31,  7.94, 10.  , 12.59])
    """
    n = np.arange(np.ceil(10 * np.log10(f_lo) - 1e-9), np.floor(10 * np.log10(f_hi) + 1e-9) + 1)
    return 10.0 ** (n / 10.0)


def third_octave_edges(centers: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper band edges f_c 10^(-1/20), f_c 10^(1/20).

    Parameters
    ----------
    centers : ndarray
        One-third-octave centre frequencies, Hz.

    Returns
    -------
    lo, hi : ndarray
        The bands' lower and upper edges, Hz, shaped like ``centers``.
    """
    return centers * 10**-0.05, centers * 10**0.05


def mean_power(x: np.ndarray, n_batches: int = 10) -> tuple[float, float]:
    """Mean of a steady-state signal and its standard error by batch means.

    Parameters
    ----------
    x : ndarray, shape (n,)
        The signal (a power, W), over the steady-state window.
    n_batches : int, optional
        Batches of equal length the window is cut into (a remainder at the end is left out
        of the batches, not of the mean).

    Returns
    -------
    mean : float
        The mean of ``x``, in its unit.
    stderr : float
        The standard error of the mean from the batch means, in its unit.

    Raises
    ------
    HavSimError
        If the window holds fewer samples than batches.

    Examples
    --------
    >>> mean_power(np.arange(20.0), n_batches=2)
    (9.5, 5.0)
    """
    n = x.shape[0] // n_batches * n_batches
    if n == 0:
        raise HavSimError("analysis window is too short to estimate a mean")
    batches = x[:n].reshape(n_batches, -1).mean(axis=1)
    return float(x.mean()), float(batches.std(ddof=1) / np.sqrt(n_batches))


def bin_lines(
    f: np.ndarray, per_line: np.ndarray, width_hz: float, f_lo: float, f_hi: float
) -> tuple[np.ndarray, np.ndarray]:
    """Narrow-band density from a line spectrum: per-line values summed in bins of ``width_hz``.

    The bins tile [f_lo, f_hi] (the last one cut at f_hi), so the density integrates back to
    the band sum exactly.

    Parameters
    ----------
    f : ndarray, shape (nf,)
        Line frequencies, Hz.
    per_line : ndarray, shape (nf, ...)
        A value per line (a mean square), lines along the first axis.
    width_hz : float
        Bin width, Hz.
    f_lo, f_hi : float
        The band, Hz.

    Returns
    -------
    centres : ndarray, shape (nb,)
        The bins' centre frequencies, Hz.
    density : ndarray, shape (nb, ...)
        The summed values per Hz of bin width.

    Examples
    --------
    >>> c, d = bin_lines(np.array([1.0, 1.5, 2.5]), np.array([1.0, 1.0, 4.0]), 1.0, 1.0, 3.0)
    >>> c.tolist(), d.tolist()
    ([1.5, 2.5], [2.0, 4.0])
    """
    edges = np.arange(f_lo, f_hi + width_hz, width_hz)
    edges[-1] = min(edges[-1], f_hi) if edges.size > 1 else f_hi
    idx = np.searchsorted(edges, f, side="right") - 1
    keep = (f >= f_lo) & (f <= f_hi) & (idx >= 0) & (idx < edges.size - 1)
    sums = np.zeros((edges.size - 1,) + per_line.shape[1:])
    np.add.at(sums, idx[keep], per_line[keep])
    return 0.5 * (edges[1:] + edges[:-1]), sums / np.diff(edges).reshape((-1,) + (1,) * (per_line.ndim - 1))


def power_law_fit(x, y) -> tuple[float, float, float]:
    """Least-squares power law y = a x^b, fitted in log space.

    As Adewusi (2009) Fig. 5.17 fits total VPA against a_hw: a straight line through
    (ln x, ln y), so every point weighs by its relative, not absolute, deviation.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Positive values, at least two distinct x.

    Returns
    -------
    a, b : float
        Coefficient and exponent.
    r2 : float
        Coefficient of determination of the fit in log space.

    Raises
    ------
    HavSimError
        If x and y differ in length, a value is not positive and finite, or fewer
        than two distinct x are given.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise HavSimError(f"power law fit: x and y need the same 1-D shape, got {x.shape} and {y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(x > 0) and np.all(y > 0)):
        raise HavSimError("power law fit: every x and y must be finite and > 0")
    lx, ly = np.log(x), np.log(y)
    # x equal to within rounding (e.g. one a_hw read back from float32 logs) fixes no exponent.
    if x.size < 2 or np.ptp(lx) <= 1e-6:
        raise HavSimError("power law fit: needs at least two distinct x values (differing by more than 1e-6 relative)")
    design = np.column_stack([np.ones_like(lx), lx])
    (ln_a, b), *_ = np.linalg.lstsq(design, ly, rcond=None)
    residual = ly - (ln_a + b * lx)
    total = np.sum((ly - ly.mean()) ** 2)
    r2 = 1.0 - float(np.sum(residual**2) / total) if total > 0 else 1.0
    return float(np.exp(ln_a)), float(b), r2
