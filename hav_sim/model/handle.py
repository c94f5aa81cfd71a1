"""Handle link parameters from the handle's natural frequency (Adewusi 2009, Ch. 2).

The split instrumented handle is a chain fixture -(k_h, c_h)- handle body m_u
-(k_h, c_h)- cap m_L with the same link on both sides. The thesis identifies k_h from
the measured first natural frequency with Eq. 2.7, whose printed form has sign errors;
the form used here is the one that reproduces the thesis's own numbers (models_mjcf/README.md).
"""

from __future__ import annotations

import math


def link_stiffness(m_u: float, m_L: float, f_n: float) -> float:
    """Link stiffness k_h (N/m) that puts the clamped chain's first mode at ``f_n``.

    Parameters
    ----------
    m_u, m_L : float
        Handle-body and cap masses, kg.
    f_n : float
        First natural frequency of the chain with the fixture clamped, Hz.

    Returns
    -------
    float
        k_h, N/m.

    Notes
    -----
    Corrected Eq. 2.7: ``k_h = 2 m_u m_L w^2 / ((m_u + 2 m_L) - sqrt((m_u + 2 m_L)^2 - 4 m_u m_L))``.
    """
    w = 2.0 * math.pi * f_n
    a = m_u + 2.0 * m_L
    return 2.0 * m_u * m_L * w**2 / (a - math.sqrt(a * a - 4.0 * m_u * m_L))


def link_damping(m_u: float, m_L: float, f_n: float, zeta: float) -> float:
    """Link damping c_h = 2 (m_L + m_u) w_n zeta (Ns/m), Eq. 2.8.

    Parameters
    ----------
    m_u, m_L : float
        Upper and lower handle masses, kg.
    f_n : float
        Natural frequency, Hz.
    zeta : float
        Damping ratio.

    Returns
    -------
    float
        c_h, Ns/m.
    """
    return 2.0 * (m_L + m_u) * 2.0 * math.pi * f_n * zeta
