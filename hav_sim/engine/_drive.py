"""The drive's motion: one excitation per driven coordinate, on a grid, and its force knots."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from hav_sim.engine._stepped import DrivenModel
from hav_sim.errors import HavSimError
from hav_sim.excitation import Excitation


def per_drive(dm: DrivenModel, exc) -> list[Excitation]:
    """The excitation of each driven coordinate, in the stepped model's drive order.

    Parameters
    ----------
    dm : DrivenModel
    exc : Excitation or object with ``axes``
        One Excitation for one driven coordinate, or (several) a mapping ``exc.axes``
        from each driven coordinate's axis letter (``dm.drive_axes``) to its Excitation.

    Returns
    -------
    list of Excitation
        One per driven coordinate, in ``dm.drive_axes`` order.

    Raises
    ------
    HavSimError
        If the excitation does not give exactly one motion per driven coordinate.
    """
    if isinstance(exc, Excitation):
        if len(dm.drive_axes) != 1:
            raise HavSimError(
                f"excitation: this assembly drives {len(dm.drive_axes)} axes ({', '.join(dm.drive_axes)}) "
                "(allowed: one excitation per axis)"
            )
        return [exc]
    given = dict(getattr(exc, "axes", {}))
    if sorted(given) != sorted(dm.drive_axes) or not all(isinstance(e, Excitation) for e in given.values()):
        raise HavSimError(
            f"excitation: got axes {', '.join(sorted(given)) or 'none'} "
            f"(allowed: one Excitation for each driven axis {', '.join(dm.drive_axes)})"
        )
    return [given[a] for a in dm.drive_axes]


def motion_on_grid(
    excitations: list[Excitation], dt: float, n: int, offset: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """z, v, a of several excitations on one grid.

    Parameters
    ----------
    excitations : list of Excitation
        One per driven coordinate.
    dt : float
        Grid spacing, s.
    n : int
        Number of grid points.
    offset : float, optional
        Time of the first point, s.

    Returns
    -------
    z, v, a : ndarray, shape (n, len(excitations)) each
        Displacement (m), velocity (m/s) and acceleration (m/s^2), one column per excitation.
    """
    parts = [e.motion_on_grid(dt, n, offset=offset) for e in excitations]
    return tuple(np.column_stack([p[i] for p in parts]) for i in range(3))


def hold(dm: DrivenModel, exc: Excitation) -> tuple[Excitation, float]:
    """The excitation whose samples are the force knots of the stepping, and their offset.

    Parameters
    ----------
    dm : DrivenModel
    exc : Excitation
        The prescribed motion.

    Returns
    -------
    knots : Excitation
        ``exc`` with every phasor divided by the hold's gain at its frequency:
        sinc(f h)^2 for RK4's first-order hold, sinc(f h) for the Euler family's
        zero-order hold (``numpy.sinc(x) = sin(pi x) / (pi x)``).
    offset : float
        Time of the knot within each step, s: 0 (RK4) or h / 2.
    """
    fh = exc.frequencies_hz * dm.timestep
    if dm.integrator == "RK4":
        return replace(exc, phasors=exc.phasors / np.sinc(fh) ** 2), 0.0
    return replace(exc, phasors=exc.phasors / np.sinc(fh)), 0.5 * dm.timestep
