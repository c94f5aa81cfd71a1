"""The plottable topics of a log: an anti-aliased, decimated copy of every sensor group.

Foxglove's plot panel draws one point per message at the message's log time, so a block
of 5,000 samples is no waveform. Each group therefore also goes out as one message per
decimated sample on ``/hav/plot/<group>``. Decimating by ``D = rate / plot_rate`` first
passes every channel through a linear-phase FIR low-pass (Kaiser window):

- passband 0 .. 0.4 ``plot_rate`` (ripple <= 1e-4, i.e. +-0.0009 dB),
- stopband from 0.5 ``plot_rate`` (the new Nyquist frequency) up: >= 80 dB down,

so what would fold back onto the plotted band is 1e-4 of itself. The filter is centred
(its delay of ``(L - 1) / 2`` samples is taken off the time stamps), and applied block by
block with the last ``L - 1`` inputs carried over, so the blocks give exactly the one-shot
result ``y_j = sum_i h_i x[j D - M + i]`` (``M = (L - 1) / 2``; x = 0 before the first and
after the last sample).
"""

from __future__ import annotations

import functools
import json

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.io._mcap_codec import WIRE_FIXED32, sample_descriptor, sample_dtype, tag
from hav_sim.io._mcap_layout import SAMPLE_LAYOUT, message_name, plot_topic

__all__ = [
    "PASSBAND_FRACTION",
    "STOPBAND_ATTENUATION_DB",
    "Decimator",
    "PlotStreams",
    "design",
    "plot_factor",
    "response_limits",
]

#: Passband edge as a fraction of the plot rate (the stopband starts at 0.5, its Nyquist).
PASSBAND_FRACTION = 0.4
#: Stopband attenuation and (as 10^(-A/20)) the passband ripple of the design.
STOPBAND_ATTENUATION_DB = 80.0
#: The largest decimation factor (the filter has about 50 taps per unit of it).
MAX_FACTOR = 100
# Kaiser's length formula is approximate: designing for 4 dB more meets the specification
# at the first try for every factor up to MAX_FACTOR (checked by the loop below).
_MARGIN_DB = 4.0


def plot_factor(sample_rate_hz: float, plot_rate_hz: float) -> int:
    """The decimation factor ``sample_rate_hz / plot_rate_hz``, a whole number from 1 to 100.

    Parameters
    ----------
    sample_rate_hz : float
        The log's sample rate, Hz.
    plot_rate_hz : float
        The rate of the plottable topics, Hz.

    Returns
    -------
    int
        The factor.

    Raises
    ------
    HavSimError
        If the plot rate does not divide the sample rate by a whole number from 1 to 100.

    Examples
    --------
    >>> plot_factor(10_000.0, 500.0)
    20
    """
    ratio = sample_rate_hz / plot_rate_hz if plot_rate_hz > 0 else float("inf")
    factor = round(ratio) if np.isfinite(ratio) else 0
    if not (1 <= factor <= MAX_FACTOR and abs(ratio - factor) <= 1e-9 * ratio):
        raise HavSimError(
            f"plot_rate_hz: must divide the sample rate {sample_rate_hz:g} Hz by a whole number from 1 to "
            f"{MAX_FACTOR} (allowed: {sample_rate_hz / MAX_FACTOR:g} to {sample_rate_hz:g} Hz), got {plot_rate_hz:g} Hz"
        )
    return factor


@functools.lru_cache(maxsize=8)
def design(factor: int) -> np.ndarray:
    """The anti-alias FIR for decimating by ``factor``: odd length, symmetric, unit DC gain.

    Kaiser's formulas give the length and shape; the length then grows by about 2 % until
    the response, sampled densely, meets the specification (see the module docstring).

    Parameters
    ----------
    factor : int
        The decimation factor (1: no filter, the single tap 1.0).

    Returns
    -------
    ndarray
        The taps, float64.

    Examples
    --------
    >>> design(1).tolist()
    [1.0]
    >>> taps = design(20)
    >>> bool(taps.size % 2 == 1 and np.allclose(taps, taps[::-1]) and abs(taps.sum() - 1) < 1e-12)
    True
    """
    if factor == 1:
        return np.ones(1)
    f_pass, f_stop = PASSBAND_FRACTION / factor, 0.5 / factor  # cycles per input sample
    atten = STOPBAND_ATTENUATION_DB + _MARGIN_DB
    beta = 0.1102 * (atten - 8.7)  # Kaiser's formulas (for attenuation > 50 dB)
    numtaps = int(np.ceil((atten - 7.95) / (2.285 * 2 * np.pi * (f_stop - f_pass)) + 1)) | 1
    cutoff = (f_pass + f_stop) / 2
    while True:
        n = np.arange(numtaps) - (numtaps - 1) / 2
        taps = 2 * cutoff * np.sinc(2 * cutoff * n) * np.kaiser(numtaps, beta)
        taps /= taps.sum()
        ripple, stop = response_limits(taps, factor)
        if ripple <= 10 ** (-STOPBAND_ATTENUATION_DB / 20) and stop <= 10 ** (-STOPBAND_ATTENUATION_DB / 20):
            return taps
        numtaps += 2 * max(1, numtaps // 100)  # about 2 % longer per try


def response_limits(taps: np.ndarray, factor: int) -> tuple[float, float]:
    """Largest passband deviation from 1 and largest stopband gain of ``taps`` (linear).

    Parameters
    ----------
    taps : ndarray
        A filter for decimating by ``factor``.
    factor : int
        The decimation factor.

    Returns
    -------
    ripple, stopband : float
        ``max |H - 1|`` over 0 .. 0.4 of the plot rate and ``max |H|`` from 0.5 of it to the
        input's Nyquist frequency, on a grid of at least 8 points per 1/L (an FFT of the zero-padded taps).
    """
    n = 1 << int(np.ceil(np.log2(8 * taps.size * factor)))
    mag = np.abs(np.fft.rfft(taps, n))
    f = np.arange(mag.size) / n
    return float(np.max(np.abs(mag[f <= PASSBAND_FRACTION / factor] - 1))), float(np.max(mag[f >= 0.5 / factor]))


class Decimator:
    """Filter and decimate channels block by block, carrying the filter's history.

    Parameters
    ----------
    factor : int
        Every ``factor``-th filtered sample is kept (:func:`design` gives the filter).
    n_channels : int
        Rows of every block.

    Examples
    --------
    >>> dec = Decimator(2, 1)
    >>> j, y = dec.push(np.ones((1, 1000)))
    >>> j[:3].tolist(), bool(np.allclose(y[0, 50:60], 1.0))
    ([0, 1, 2], True)
    """

    def __init__(self, factor: int, n_channels: int):
        self.factor = factor
        self.taps = design(factor)
        self.half = (self.taps.size - 1) // 2
        self._buf = np.zeros((n_channels, self.half))  # the inputs still needed, from global index _start
        self._start = -self.half
        self._next = 0  # the next output index j (centred on input sample j * factor)

    def push(self, block: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Feed the next samples; return the outputs they complete.

        Parameters
        ----------
        block : ndarray, shape (n_channels, n)
            The next input samples, float64.

        Returns
        -------
        j : ndarray of int
            Output indices (output ``j`` is at input sample ``j * factor``).
        y : ndarray, shape (n_channels, len(j))
            The filtered samples.
        """
        self._buf = np.concatenate([self._buf, np.asarray(block, dtype=np.float64)], axis=1)
        return self._emit(self._start + self._buf.shape[1] - 1 - self.half)

    def finish(self) -> tuple[np.ndarray, np.ndarray]:
        """The last outputs, up to the last input sample, with zeros after it.

        Returns
        -------
        j, y : ndarray
            As for :meth:`push`.
        """
        last = self._start + self._buf.shape[1] - 1  # the last input sample
        self._buf = np.concatenate([self._buf, np.zeros((self._buf.shape[0], self.half))], axis=1)
        return self._emit(last)

    def _emit(self, last_centre: int) -> tuple[np.ndarray, np.ndarray]:
        """Outputs centred on input samples up to ``last_centre``; drop the inputs no longer needed."""
        j_last = last_centre // self.factor
        j = np.arange(self._next, j_last + 1)
        if j.size == 0:
            return j, np.empty((self._buf.shape[0], 0))
        windows = np.lib.stride_tricks.sliding_window_view(self._buf, self.taps.size, axis=1)[:, :: self.factor]
        y = windows[:, : j.size] @ self.taps
        self._next = j_last + 1
        keep = self._next * self.factor - self.half - self._start
        self._buf, self._start = self._buf[:, keep:], self._start + keep
        return j, y


class PlotStreams:
    """The plottable topics of a log's groups: their channels, and their messages block by block.

    Parameters
    ----------
    groups : sequence of Group
        The log's sensor groups; each gets ``/hav/plot/<group>``.
    sample_rate_hz : float
        The log's sample rate.
    plot_rate_hz : float
        The plot topics' rate (see :func:`plot_factor`).

    Raises
    ------
    HavSimError
        If the plot rate does not divide the sample rate by a whole number from 1 to 100.
    """

    def __init__(self, groups, sample_rate_hz: float, plot_rate_hz: float):
        self.groups = tuple(groups)
        self.sample_rate_hz = sample_rate_hz
        self.factor = plot_factor(sample_rate_hz, plot_rate_hz)
        self.plot_rate_hz = sample_rate_hz / self.factor
        self._decimators = [Decimator(self.factor, len(g.channels)) for g in self.groups]
        self._dtypes = [sample_dtype(len(g.channels)) for g in self.groups]

    def channels(self) -> list[tuple[str, object, dict[str, str]]]:
        """(topic, protobuf descriptor, channel metadata) of each plot topic.

        Returns
        -------
        list of tuple
            One per group, in the groups' order.
        """
        taps = self._decimators[0].taps.size
        filt = (
            "none (every sample)"
            if self.factor == 1
            else (
                f"linear-phase FIR low-pass, Kaiser window, {taps} taps, centred (no delay); passband 0-"
                f"{PASSBAND_FRACTION * self.plot_rate_hz:g} Hz (ripple <= 1e-4), stopband from "
                f"{0.5 * self.plot_rate_hz:g} Hz (>= {STOPBAND_ATTENUATION_DB:g} dB); then every {self.factor}th sample"
            )
        )
        out = []
        for group in self.groups:
            name = message_name(group.topic).removesuffix("Block") + "Sample"
            meta = {
                "units": json.dumps({c.name: c.unit for c in group.channels}),
                "descriptions": json.dumps({c.name: c.description for c in group.channels}),
                "sample_rate_hz": repr(self.plot_rate_hz),
                "layout": SAMPLE_LAYOUT,
                "filter": filt,
            }
            out.append((plot_topic(group.topic), sample_descriptor(name, [c.name for c in group.channels]), meta))
        return out

    def push(self, columns: list[np.ndarray]) -> list[tuple[int, str, bytes]]:
        """The plot messages a block completes.

        Parameters
        ----------
        columns : list of ndarray
            The block of each group, (nch, n), float64.

        Returns
        -------
        list of (int, str, bytes)
            (log time ns, topic, message), in time order per topic.
        """
        return self._messages([d.push(c) for d, c in zip(self._decimators, columns)])

    def finish(self) -> list[tuple[int, str, bytes]]:
        """The last plot messages (the filter run out with zeros), at the end of the log.

        Returns
        -------
        list of (int, str, bytes)
            As for :meth:`push`.
        """
        return self._messages([d.finish() for d in self._decimators])

    def _messages(self, outputs) -> list[tuple[int, str, bytes]]:
        """Encode (j, y) per group as one message per output sample."""
        out = []
        for group, dtype, (j, y) in zip(self.groups, self._dtypes, outputs):
            if j.size == 0:
                continue
            records = np.empty(j.size, dtype=dtype)
            for number in range(1, y.shape[0] + 1):
                records[f"k{number}"] = tag(number, WIRE_FIXED32)
                records[f"v{number}"] = y[number - 1]
            times = np.rint(j * (self.factor / self.sample_rate_hz) * 1e9).astype(np.int64).tolist()
            buffer, size, topic = records.tobytes(), dtype.itemsize, plot_topic(group.topic)
            out += [(t, topic, buffer[i * size : (i + 1) * size]) for i, t in enumerate(times)]
        return out
