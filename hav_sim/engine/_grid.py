"""The output grid: the rate that the run loop samples and the log stores, and its decimations.

One value object carries it from the runner to the run loop and the log writer, so that
the output rate is decided once (scenario ``simulation.output_rate_hz``, log channel
metadata ``sample_rate_hz``) and every slower stream (the preview plot, the display
poses) is a whole decimation of it.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from hav_sim.errors import HavSimError


@dataclass(frozen=True)
class OutputGrid:
    """The output grid of a run: the sample rate of every logged channel and its decimations.

    Parameters
    ----------
    rate_hz : float
        Output sample rate, Hz.
    preview_decimation : int, optional
        Every this many-th sample goes to the preview topic (``/hav/preview``).
    pose_decimation : int, optional
        Every this many-th sample is a display pose (``/tf``).

    Raises
    ------
    HavSimError
        If the rate is not a finite rate > 0 Hz or a decimation is not an integer >= 1.

    Examples
    --------
    >>> grid = OutputGrid.at(10_000.0, preview_rate_hz=1000.0, pose_rate_hz=50.0)
    >>> grid.preview_decimation, grid.pose_decimation
    (10, 200)
    >>> grid.steps_per_sample(2e-5)
    5
    """

    rate_hz: float
    preview_decimation: int = 1
    pose_decimation: int = 1

    def __post_init__(self) -> None:
        if not (isinstance(self.rate_hz, numbers.Real) and math.isfinite(self.rate_hz) and self.rate_hz > 0):
            raise HavSimError(f"output grid: rate_hz must be a finite rate > 0 Hz, got {self.rate_hz!r}")
        for key in ("preview_decimation", "pose_decimation"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                raise HavSimError(f"output grid: {key} must be an integer >= 1, got {value!r}")

    @classmethod
    def at(cls, rate_hz: float, preview_rate_hz: float | None = None, pose_rate_hz: float | None = None) -> OutputGrid:
        """The grid at an output rate, with the preview and pose streams at their rates.

        Parameters
        ----------
        rate_hz : float
            Output sample rate, Hz.
        preview_rate_hz, pose_rate_hz : float, optional
            Rates of the preview and pose streams, Hz (None: every sample); each divides
            ``rate_hz`` (the scenario checks it).

        Returns
        -------
        OutputGrid

        Raises
        ------
        HavSimError
            If the rate is not a finite rate > 0 Hz or a stream is faster than it.
        """

        def every(rate: float | None) -> int:
            return 1 if rate is None else int(round(rate_hz / rate))

        return cls(rate_hz, every(preview_rate_hz), every(pose_rate_hz))

    @classmethod
    def of(cls, grid: OutputGrid | float) -> OutputGrid:
        """``grid`` itself, or the grid at an output rate given as a number (Hz).

        Parameters
        ----------
        grid : OutputGrid or float
            A grid, or an output rate in Hz.

        Returns
        -------
        OutputGrid

        Raises
        ------
        HavSimError
            If a rate given as a number is not a finite rate > 0 Hz.
        """
        return grid if isinstance(grid, OutputGrid) else cls(grid)

    @property
    def period_s(self) -> float:
        """The output sample period, s."""
        return 1.0 / self.rate_hz

    def steps_per_sample(self, timestep_s: float) -> int:
        """Timesteps per output sample: the run loop's decimation of the step grid.

        Parameters
        ----------
        timestep_s : float
            The stepped model's timestep, s.

        Returns
        -------
        int
            The whole number of steps in one output period.

        Raises
        ------
        HavSimError
            If the output rate does not divide the step rate by a whole number.
        """
        decim = int(round(1.0 / (timestep_s * self.rate_hz)))
        if decim < 1 or abs(decim * timestep_s * self.rate_hz - 1.0) > 1e-9:
            raise HavSimError(
                f"simulation.output_rate_hz: must divide the step rate {1 / timestep_s:g} Hz by a whole number"
            )
        return decim
