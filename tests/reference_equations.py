"""Independent, hand-written reference implementation of the dissertation's equations.

Source: S. A. Adewusi, *Distributed biodynamic characteristics of the human hand-arm
system coupled with vibrating handles and power tools*, Ph.D. thesis, Concordia
University, 2009, read together with ``models_mjcf/README.md`` (where the printed
equations cannot all be right, and the reading that reproduces the thesis tables).

Why this module exists
----------------------
The test-suite checks a MuJoCo model of the hand-arm system against the thesis.  A check
is only worth something if the expected values come from an implementation that shares
no code with the thing under test.  This file therefore imports **only numpy and scipy**
(never ``hav_sim`` or ``mujoco``) and writes every mass, damping and stiffness matrix
out row by row, one row per printed equation of motion, so that a reader can hold it
next to the thesis and tick the terms off.

Conventions
-----------
* SI units throughout; parameters arrive as a plain ``dict`` of floats keyed by the
  thesis symbols (``m_f``, ``c_1``, ``C_e``, ``k_w``, ``K_b``, ...).  Lower case ``c``/``k``
  are translational (N s/m, N/m), upper case ``C``/``K`` rotational (N m s/rad, N m/rad).
* Geometry arrives as a second dict (``GEOMETRY_TABLE_4_1``).
* Harmonic motion ``x(t) = X e^{j w t}``.  Every frequency response is returned per unit
  handle displacement ``Z_hh`` (a ratio, so the same numbers are also the acceleration
  transmissibilities); DPMI is in N s/m.
* Where the printed thesis is inconsistent, the reading that reproduces the thesis' own
  tables is used (models_mjcf/README.md), and the place is marked ``corrected``.

Run ``python tests/reference_equations.py`` to print the numbers checked against the
thesis tables.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np
import scipy.integrate
import scipy.linalg

# ---------------------------------------------------------------------------------------
# Thesis data (the independent source the tests use)
# ---------------------------------------------------------------------------------------

#: Table 4.1 (anthropometry of the mean subject, 72.2 kg) -- lengths in metres.
#: J_ua = m_ua l_ua^2 / 12, J_fa = m_fa l_fa^2 / 12 (slender rods about their centre of
#: mass) and J_b = m_b h^2 / 3 (slender rod about its end, the pelvic joint).
GEOMETRY_TABLE_4_1: dict[str, float] = {
    "l_ua": 0.205,  # upper-arm length
    "l_ue": 0.0894,  # upper-arm centre of mass to elbow
    "l_us": 0.1156,  # upper-arm centre of mass to shoulder
    "h": 0.52,  # trunk length (pelvic joint to shoulder)
    "l_fa": 0.26,  # forearm length
    "l_fw": 0.148,  # forearm centre of mass to wrist
    "l_fe": 0.112,  # forearm centre of mass to elbow
}

#: Table 4.4, bent-arm (90 deg elbow) model, 30 N grip / 50 N push, column
#: "DPMI & transmissibility, after sensitivity analysis" -- the default bent-arm set.
#: (The thesis prints the unit of k_1 as "Ns/m"; it is a stiffness, N/m.)
TABLE_4_4_AFTER: dict[str, float] = {
    "m_f": 0.11,
    "m_tf": 0.02,
    "m_tp": 0.03,
    "m_p": 0.47,
    "m_fa": 1.09,
    "m_ua": 1.73,
    "m_b": 29.51,
    "c_1": 103.14,
    "c_2": 33.68,
    "c_3": 2.09,
    "c_w": 147.86,
    "c_e": 103.99,
    "c_s": 28.90,
    "C_e": 2.24,
    "C_s": 2.52,
    "C_b": 53.49,
    "k_1": 94714.0,
    "k_2": 53750.0,
    "k_3": 6478.0,
    "k_w": 14155.0,
    "k_e": 2763.6,
    "k_s": 4467.0,
    "K_e": 537.1,
    "K_s": 605.3,
    "K_b": 1353.3,
}

#: Table 4.7, extended-arm (180 deg elbow) model, column "DPMI & transmissibility
#: responses" (combined).  c_3 is carried exactly as printed (1.5 N s/m); the 30 N / 50 N
#: column of Table 4.13 lists c_3 = 3.3 instead, and Table 5.4's
#: hand-back VPA consistent with 3.3 -- see TABLE_4_13_C3.
TABLE_4_7_COMBINED: dict[str, float] = {
    "m_f": 0.13,
    "m_tf": 0.02,
    "m_tp": 0.02,
    "m_p": 0.31,
    "m_fa": 1.27,
    "m_ua": 2.14,
    "m_b": 28.14,
    "c_1": 112.9,
    "c_2": 78.4,
    "c_3": 1.5,
    "c_w": 549.4,
    "c_e": 331.2,
    "c_s": 136.1,
    "C_w": 1.6,
    "C_e": 1.1,
    "C_s": 1.2,
    "C_b": 2.1,
    "k_1": 42376.0,
    "k_2": 54683.0,
    "k_3": 439.0,
    "k_w": 95627.0,
    "k_e": 25751.0,
    "k_s": 983.3,
    "K_w": 710.8,
    "K_e": 30.6,
    "K_s": 207.7,
    "K_b": 225.8,
}

#: c_3 of the extended arm in Table 4.13 (30 N grip / 50 N push column).
TABLE_4_13_C3: float = 3.3

#: ISO 10068:1998 three-DOF z_h model as quoted in the thesis (Sec. 2.3.2).
#: Topology: ground -(k_1,c_1)- m_1 -(k_2,c_2)- m_2 -(k_3,c_3)- m_3, m_3 = skin.
ISO10068: dict[str, float] = {
    "m_1": 2.9,
    "m_2": 0.662,
    "m_3": 0.03,
    "c_1": 30.3,
    "c_2": 380.6,
    "c_3": 227.5,
    "k_1": 2495.0,
    "k_2": 299400.0,
    "k_3": 5335.0,
}

#: Fixture and split instrumented handle, Sec. 2.3.2 (kg), damping ratio, first mode (Hz).
HANDLE_CH2: dict[str, float] = {"m_b": 1.0, "m_u": 0.52, "m_L": 0.20, "zeta": 0.009, "f_n": 1305.0}

# Published numbers the checks below compare with (thesis values, not computed here).
#: Table 4.5 "after sensitivity" natural frequencies (Hz), sorted descending.
TABLE_4_5_NATURAL_AFTER_HZ = (153.92, 69.06, 63.90, 18.39, 10.03, 4.17)
#: Table 4.8 combined-model natural frequencies (Hz), sorted descending.
TABLE_4_8_NATURAL_HZ = (117.81, 88.28, 51.28, 35.39, 28.28, 12.86, 2.23)
#: Table 3.3 damped frequencies (Hz) / damping ratios of the ISO 10068 model.
TABLE_3_3 = {
    "2dof_motion_excited": {"fd_hz": (87.32, 4.81), "zeta": (0.67, 0.77)},
    "3dof_force_excited": {"fd_hz": (102.83, 4.14), "zeta": (0.47, 0.16)},
}
#: Table 2.6 limiting frequencies (Hz) of the bare-handle model: f_n -> (base, handle).
TABLE_2_6_F_L = {900.0: (200.0, 475.0), 1305.0: (290.0, 685.0), 2000.0: (445.0, 1045.0), 4000.0: (875.0, 2100.0)}
#: Table 5.4 overall VPA (mW), 2.5-1000 Hz, constant PSD, a_hw = 5.25 m/s^2.
TABLE_5_4_MW = {
    "bent": {
        "fingers": 22.06,
        "palm": 43.06,
        "hand_back": 2.55,
        "wrist": 301.83,
        "elbow": 228.57,
        "shoulder": 117.06,
        "trunk": 83.42,
        "total": 798.56,
    },
    "extended": {
        "fingers": 29.61,
        "palm": 140.69,
        "hand_back": 5.78,
        "wrist": 155.66,
        "elbow": 375.32,
        "shoulder": 1093.80,
        "trunk": 13.76,
        "total": 1814.62,
    },
}

Params = Mapping[str, float]
Vec = np.ndarray

# Coordinate names, in the order of the thesis' displacement vectors (Sec. 4.3).
BENT_COORDS = ("z_f", "z_p", "z_fa", "z_ua", "theta_ua", "theta_b")
EXTENDED_COORDS = ("z_f", "z_p", "z_fa", "theta_fa", "z_ua", "theta_ua", "theta_b")


def _omega(freqs_hz) -> np.ndarray:
    if freqs_hz is None:
        raise ValueError("freqs_hz is required")
    return 2.0 * np.pi * np.atleast_1d(np.asarray(freqs_hz, dtype=float))


# ---------------------------------------------------------------------------------------
# 1. Bent-arm model, 6 DOF (Fig. 4.1)
# ---------------------------------------------------------------------------------------


def _bent_arm_matrices(p: Params, g: Mapping[str, float], elbow_sign: float):
    """Rows of Eqs. 4.1-4.6 with a selectable sign of the elbow term in Eq. 4.5.

    ``elbow_sign = -1`` is the energy-consistent form; ``+1`` is Eq. 4.5 as printed.
    """
    l_ue, l_us, h = g["l_ue"], g["l_us"], g["h"]
    J_ua = p["m_ua"] * g["l_ua"] ** 2 / 12.0  # Table 4.1
    J_b = p["m_b"] * h**2 / 3.0  # Table 4.1 (about the pelvic joint)

    M = np.diag([p["m_f"], p["m_p"], p["m_fa"], p["m_ua"], J_ua, J_b])

    def assemble(t1, t2, t3, tw, te, ts, Te, Ts, Tb):
        """One matrix (K or C) from the translational (t*) and rotational (T*) values.

        Damping and stiffness have exactly the same structure in every equation, so one
        routine writes both; the coefficient names follow the stiffness reading.
        """
        A = np.zeros((6, 6))
        # Eq. 4.1, fingers:   k1(z_f - z_hh) + k3(z_f - z_p)
        A[0, 0] = t1 + t3
        A[0, 1] = -t3
        # Eq. 4.2, palm-wrist: k2(z_p - z_hh) + k3(z_p - z_f) + kw(z_p - z_fa)
        A[1, 0] = -t3
        A[1, 1] = t2 + t3 + tw
        A[1, 2] = -tw
        # Eq. 4.3, forearm:   kw(z_fa - z_p) + ke(z_fa - z_ua + l_ue th_ua)
        A[2, 1] = -tw
        A[2, 2] = tw + te
        A[2, 3] = -te
        A[2, 4] = te * l_ue
        # Eq. 4.4, upper arm z: ke(z_ua - l_ue th_ua - z_fa) + ks(z_ua + l_us th_ua - h th_b)
        A[3, 2] = -te
        A[3, 3] = te + ts
        A[3, 4] = -te * l_ue + ts * l_us
        A[3, 5] = -ts * h
        # Eq. 4.5, upper arm rotation:
        #   Ke th_ua + Ks(th_ua - th_b)
        #   + elbow_sign * l_ue * ke(z_ua - l_ue th_ua - z_fa)     <- corrected
        #   + l_us * ks(z_ua + l_us th_ua - h th_b)
        # The elbow force ke*(z_fa - z_ua + l_ue th_ua) acts on the upper arm at the
        # elbow, a lever arm l_ue on the side *opposite* to the shoulder; the moment of
        # the elbow potential 1/2 ke (z_fa - z_ua + l_ue th_ua)^2 is therefore
        # -l_ue*ke*(z_ua - l_ue th_ua - z_fa).  The printed '+' breaks K = K^T.
        A[4, 2] = -elbow_sign * te * l_ue
        A[4, 3] = elbow_sign * te * l_ue + ts * l_us
        A[4, 4] = Te + Ts - elbow_sign * te * l_ue**2 + ts * l_us**2
        A[4, 5] = -Ts - ts * l_us * h
        # Eq. 4.6, trunk: Kb th_b + Ks(th_b - th_ua) - h ks(z_ua + l_us th_ua - h th_b)
        A[5, 3] = -ts * h
        A[5, 4] = -Ts - ts * l_us * h
        A[5, 5] = Tb + Ts + ts * h**2
        return A

    C = assemble(p["c_1"], p["c_2"], p["c_3"], p["c_w"], p["c_e"], p["c_s"], p["C_e"], p["C_s"], p["C_b"])
    K = assemble(p["k_1"], p["k_2"], p["k_3"], p["k_w"], p["k_e"], p["k_s"], p["K_e"], p["K_s"], p["K_b"])
    return M, C, K


def bent_arm_mck(p: Params, g: Mapping[str, float] = GEOMETRY_TABLE_4_1):
    """Mass, damping and stiffness matrices of the 6-DOF bent-arm model.

    Coordinates ``[z_f, z_p, z_fa, z_ua, theta_ua, theta_b]`` (Sec. 4.3, xi_90).
    Rows are Eqs. 4.1, 4.2, 4.3, 4.4, 4.5 and 4.6, written in the matrix form of
    Eq. 4.14.  The elbow term of Eq. 4.5 uses the energy-consistent sign (corrected):
    the elbow stretch is ``z_fa - (z_ua - l_ue theta_ua)``, so its moment on the upper
    arm is ``-l_ue k_e (z_ua - l_ue theta_ua - z_fa)`` (and likewise for ``c_e``).  With
    this sign ``K`` and ``C`` are symmetric.

    Parameters
    ----------
    p : mapping
        Model parameters (e.g. ``TABLE_4_4_AFTER``): ``m_f m_p m_fa m_ua m_b``,
        ``c_1 c_2 c_3 c_w c_e c_s C_e C_s C_b``, ``k_1 k_2 k_3 k_w k_e k_s K_e K_s K_b``.
        The tissue masses ``m_tf`` and ``m_tp`` ride on the handle (Eq. 4.6a) and do not
        appear in these matrices.
    g : mapping
        Geometry, Table 4.1: ``l_ua l_ue l_us h``.  ``J_ua = m_ua l_ua^2/12``,
        ``J_b = m_b h^2/3``.

    Returns
    -------
    M, C, K : ndarray, shape (6, 6)
    """
    return _bent_arm_matrices(p, g, elbow_sign=-1.0)


def bent_arm_mck_printed(p: Params, g: Mapping[str, float] = GEOMETRY_TABLE_4_1):
    """Bent-arm matrices with the elbow term of Eq. 4.5 exactly as printed (``+`` sign).

    Same as :func:`bent_arm_mck` except the moment of the elbow spring-damper about the
    upper-arm centre of mass enters Eq. 4.5 as ``+l_ue [c_e(...) + k_e(...)]``.  The
    result is **not** symmetric (``K[2, 4] = +k_e l_ue`` but ``K[4, 2] = -k_e l_ue``), has
    no potential energy, and with Table 4.4 "after" parameters gives natural
    frequencies 152.74, 70.29, 63.64, 18.36, 9.93 and 4.15 Hz instead of the
    energy-consistent 152.74, 71.60, 63.64, 18.31, 10.04, 4.06 Hz.  (The "9.76 Hz
    with the + sign" is what a *symmetric* model with the elbow lever reversed in every
    equation, stretch ``z_fa - z_ua - l_ue theta_ua``, gives; the literal printed rows
    give 9.93 Hz.)  It exists only so that a test can show the difference.

    Returns
    -------
    M, C, K : ndarray, shape (6, 6)
    """
    return _bent_arm_matrices(p, g, elbow_sign=+1.0)


def bent_arm_forcing(p: Params) -> tuple[Vec, Vec]:
    """Base-motion forcing of the bent-arm model, Eq. 4.14 (force vector F_90).

    ``F(w) = (kb + j w cb) Z_hh`` with ``kb = [k_1, k_2, 0, 0, 0, 0]`` and
    ``cb = [c_1, c_2, 0, 0, 0, 0]``: only the finger and palm tissues (Eqs. 4.1, 4.2)
    touch the handle.

    Returns
    -------
    kb, cb : ndarray, shape (6,)
    """
    kb = np.array([p["k_1"], p["k_2"], 0.0, 0.0, 0.0, 0.0])
    cb = np.array([p["c_1"], p["c_2"], 0.0, 0.0, 0.0, 0.0])
    return kb, cb


# ---------------------------------------------------------------------------------------
# 2. Extended-arm model, 7 DOF (Fig. 4.2)
# ---------------------------------------------------------------------------------------


def extended_arm_mck(p: Params, g: Mapping[str, float] = GEOMETRY_TABLE_4_1):
    """Mass, damping and stiffness matrices of the 7-DOF extended-arm model.

    Coordinates ``[z_f, z_p, z_fa, theta_fa, z_ua, theta_ua, theta_b]`` (xi_180).
    Rows: Eq. 4.1 and 4.2 (hand, identical to the bent arm), Eq. 4.8 (forearm z),
    Eq. 4.9a (forearm rotation, the linearised Eq. 4.9), Eq. 4.10 (upper-arm z),
    Eq. 4.11 (upper-arm rotation) and Eq. 4.13 (trunk rotation).

    With a 180 deg elbow the joints lie on the z_h axis, so the z-motions couple only
    through ``k_e, c_e`` (stretch ``z_fa - z_ua``) and ``k_s, c_s`` (stretch
    ``z_ua - h theta_b``); the rotations form their own chain
    ``K_w, C_w`` (theta_fa to ground), ``K_e, C_e`` (theta_fa - theta_ua),
    ``K_s, C_s`` (theta_ua - theta_b), ``K_b, C_b`` (theta_b to ground), and the only
    link between the two sets is the trunk, whose rotation theta_b appears in the
    shoulder stretch.

    Parameters
    ----------
    p : mapping
        e.g. ``TABLE_4_7_COMBINED``; needs ``C_w`` and ``K_w`` besides the bent-arm set.
    g : mapping
        Table 4.1: ``l_ua l_fa h``.  ``J_fa = m_fa l_fa^2/12``, ``J_ua = m_ua l_ua^2/12``,
        ``J_b = m_b h^2/3``.

    Returns
    -------
    M, C, K : ndarray, shape (7, 7)
    """
    h = g["h"]
    J_fa = p["m_fa"] * g["l_fa"] ** 2 / 12.0
    J_ua = p["m_ua"] * g["l_ua"] ** 2 / 12.0
    J_b = p["m_b"] * h**2 / 3.0
    M = np.diag([p["m_f"], p["m_p"], p["m_fa"], J_fa, p["m_ua"], J_ua, J_b])

    def assemble(t1, t2, t3, tw, te, ts, Tw, Te, Ts, Tb):
        A = np.zeros((7, 7))
        # Eq. 4.1 fingers
        A[0, 0] = t1 + t3
        A[0, 1] = -t3
        # Eq. 4.2 palm-wrist
        A[1, 0] = -t3
        A[1, 1] = t2 + t3 + tw
        A[1, 2] = -tw
        # Eq. 4.8 forearm z: kw(z_fa - z_p) + ke(z_fa - z_ua)
        A[2, 1] = -tw
        A[2, 2] = tw + te
        A[2, 4] = -te
        # Eq. 4.9a forearm rotation: Kw th_fa + Ke(th_fa - th_ua)
        A[3, 3] = Tw + Te
        A[3, 5] = -Te
        # Eq. 4.10 upper arm z: ke(z_ua - z_fa) + ks(z_ua - h th_b)
        A[4, 2] = -te
        A[4, 4] = te + ts
        A[4, 6] = -ts * h
        # Eq. 4.11 upper arm rotation: Ke(th_ua - th_fa) + Ks(th_ua - th_b)
        A[5, 3] = -Te
        A[5, 5] = Te + Ts
        A[5, 6] = -Ts
        # Eq. 4.13 trunk: Ks(th_b - th_ua) + Kb th_b + h ks(h th_b - z_ua)
        A[6, 4] = -ts * h
        A[6, 5] = -Ts
        A[6, 6] = Ts + Tb + ts * h**2
        return A

    C = assemble(p["c_1"], p["c_2"], p["c_3"], p["c_w"], p["c_e"], p["c_s"], p["C_w"], p["C_e"], p["C_s"], p["C_b"])
    K = assemble(p["k_1"], p["k_2"], p["k_3"], p["k_w"], p["k_e"], p["k_s"], p["K_w"], p["K_e"], p["K_s"], p["K_b"])
    return M, C, K


def extended_arm_forcing(p: Params) -> tuple[Vec, Vec]:
    """Base-motion forcing of the extended-arm model, Eq. 4.14 (force vector F_180).

    ``F(w) = (kb + j w cb) Z_hh`` with ``kb = [k_1, k_2, 0, 0, 0, 0, 0]`` and
    ``cb = [c_1, c_2, 0, 0, 0, 0, 0]``.

    Returns
    -------
    kb, cb : ndarray, shape (7,)
    """
    kb = np.zeros(7)
    cb = np.zeros(7)
    kb[0], kb[1] = p["k_1"], p["k_2"]
    cb[0], cb[1] = p["c_1"], p["c_2"]
    return kb, cb


# ---------------------------------------------------------------------------------------
# 3. ISO 10068:1998 three-DOF z_h model (Ch. 2-3, Fig. 3.2)
# ---------------------------------------------------------------------------------------


def iso10068_mck(p: Params = ISO10068, skin_on_handle: bool = True):
    """Matrices of the ISO 10068 z_h model, ground -(k1,c1)- m1 -(k2,c2)- m2 -(k3,c3)- m3.

    ``m3`` is the skin at the driving point, ``m1`` the heavy (arm) mass next to the
    fixed support (uncoupled frequencies sqrt(k_i/m_i)/2pi = 4.7, 107 and 67 Hz,
    Sec. 3.3).

    Parameters
    ----------
    p : mapping
        ``m_1 m_2 m_3 c_1 c_2 c_3 k_1 k_2 k_3`` (``ISO10068``).
    skin_on_handle : bool
        ``True``: the 2-DOF motion-excited model (Fig. 3.2(b)).  m3 moves with the
        handle, so it drops out of the equations; coordinates ``[z_1, z_2]`` and the
        handle enters through (k3, c3) on m2: ``F = (kb + j w cb) Z_hh`` with
        ``kb = [0, k_3]``, ``cb = [0, c_3]``.
        ``False``: the 3-DOF force-excited model (Fig. 3.2(a), Fig. 2.4(b)), m3 free,
        no handle; coordinates ``[z_1, z_2, z_3]``.  The returned ``kb = [0, 0, 1]``,
        ``cb = 0`` is then the distribution of an external force applied to m3
        (``F = (kb + j w cb) f``), not a base-motion coupling.

    Returns
    -------
    M, C, K, kb, cb : ndarray
    """
    m1, m2, m3 = p["m_1"], p["m_2"], p["m_3"]
    c1, c2, c3 = p["c_1"], p["c_2"], p["c_3"]
    k1, k2, k3 = p["k_1"], p["k_2"], p["k_3"]
    if skin_on_handle:
        M = np.diag([m1, m2])
        C = np.array([[c1 + c2, -c2], [-c2, c2 + c3]])
        K = np.array([[k1 + k2, -k2], [-k2, k2 + k3]])
        kb = np.array([0.0, k3])
        cb = np.array([0.0, c3])
    else:
        M = np.diag([m1, m2, m3])
        C = np.array([[c1 + c2, -c2, 0.0], [-c2, c2 + c3, -c3], [0.0, -c3, c3]])
        K = np.array([[k1 + k2, -k2, 0.0], [-k2, k2 + k3, -k3], [0.0, -k3, k3]])
        kb = np.array([0.0, 0.0, 1.0])
        cb = np.zeros(3)
    return M, C, K, kb, cb


def iso10068_dpmi(p: Params = ISO10068, freqs_hz=None) -> np.ndarray:
    """DPMI (N s/m) of the ISO 10068 model with the skin mass m3 on the handle.

    From the 2-DOF motion-excited model: the handle must accelerate m3 and drive the
    (k3, c3) link to m2, so (Eq. 2.11 with Q_3 = Z_hh)::

        DPMI = [-w^2 m3 + (k3 + j w c3)(1 - Z_2/Z_hh)] / (j w)

    This equals the driving-point impedance ``F/(j w Z_3)`` of the 3-DOF force-excited
    model (Sec. 3.3: "the DPMI ... responses ... are identical").

    Returns
    -------
    ndarray of complex, shape (n_freqs,)
    """
    w = _omega(freqs_hz)
    M, C, K, kb, cb = iso10068_mck(p, skin_on_handle=True)
    X = frf_handle_driven(M, C, K, kb, cb, freqs_hz)
    z2 = X[:, 1]
    return (-(w**2) * p["m_3"] + (p["k_3"] + 1j * w * p["c_3"]) * (1.0 - z2)) / (1j * w)


# ---------------------------------------------------------------------------------------
# 4. Frequency response, Eq. 4.15
# ---------------------------------------------------------------------------------------


def frf_handle_driven(M, C, K, kb, cb, freqs_hz) -> np.ndarray:
    """Complex response per unit handle displacement, Eq. 4.15.

    ``X(jw)/Z_hh = [K - w^2 M + j w C]^{-1} (kb + j w cb)`` for every frequency.

    Parameters
    ----------
    M, C, K : ndarray, shape (n, n)
    kb, cb : ndarray, shape (n,)
        Stiffness and damping parts of the forcing vector of Eq. 4.14.
    freqs_hz : array_like
        Frequencies in Hz.

    Returns
    -------
    ndarray of complex, shape (n_freqs, n)
        Row i holds ``X/Z_hh`` of every coordinate at ``freqs_hz[i]``.
    """
    w = _omega(freqs_hz)[:, None, None]
    M, C, K = (np.asarray(a, dtype=float) for a in (M, C, K))
    D = K[None] - w**2 * M[None] + 1j * w * C[None]
    F = np.asarray(kb, float)[None, :] + 1j * w[:, :, 0] * np.asarray(cb, float)[None, :]
    return np.linalg.solve(D, F[..., None])[..., 0]


# ---------------------------------------------------------------------------------------
# 5. Model outputs: DPMI (Eqs. 4.19-4.20) and transmissibilities (Eqs. 4.16-4.18)
# ---------------------------------------------------------------------------------------


def _dpmi_parts(p: Params, w: np.ndarray, Hf: np.ndarray, Hp: np.ndarray):
    """Eqs. 4.19a/b: force on the handle from m_tf (m_tp) plus the tissue link."""
    dpmi_f = (-(w**2) * p["m_tf"] + (p["k_1"] + 1j * w * p["c_1"]) * (1.0 - Hf)) / (1j * w)
    dpmi_p = (-(w**2) * p["m_tp"] + (p["k_2"] + 1j * w * p["c_2"]) * (1.0 - Hp)) / (1j * w)
    return dpmi_f, dpmi_p


def bent_arm_outputs(p: Params, g: Mapping[str, float] = GEOMETRY_TABLE_4_1, freqs_hz=None) -> dict[str, np.ndarray]:
    """DPMI and z_h transmissibilities of the bent-arm model.

    Keys (complex arrays over ``freqs_hz``; transmissibilities are ratios to Z_hh,
    DPMI in N s/m):

    * ``'dpmi_fingers'``, ``'dpmi_palm'`` -- Eqs. 4.19a, 4.19b;
    * ``'dpmi'`` -- Eq. 4.20, their sum;
    * ``'wrist_z'`` = Z_p (Eq. 4.16a); ``'elbow1_z'`` = Z_fa, elbow on the forearm side
      (Eq. 4.16b); ``'elbow2_z'`` = Z_ua - l_ue theta_ua, elbow on the upper-arm side
      (the elbow point of the upper arm); ``'shoulder_z'`` =
      Z_ua + l_us theta_ua (Eqs. 4.16c, 4.17).

    Also returns ``'X'``, the full (n_freqs, 6) response of Eq. 4.15.
    """
    w = _omega(freqs_hz)
    M, C, K = bent_arm_mck(p, g)
    kb, cb = bent_arm_forcing(p)
    X = frf_handle_driven(M, C, K, kb, cb, freqs_hz)
    dpmi_f, dpmi_p = _dpmi_parts(p, w, X[:, 0], X[:, 1])
    return {
        "dpmi_fingers": dpmi_f,
        "dpmi_palm": dpmi_p,
        "dpmi": dpmi_f + dpmi_p,
        "wrist_z": X[:, 1],
        "elbow1_z": X[:, 2],
        "elbow2_z": X[:, 3] - g["l_ue"] * X[:, 4],
        "shoulder_z": X[:, 3] + g["l_us"] * X[:, 4],
        "X": X,
    }


def extended_arm_outputs(
    p: Params, g: Mapping[str, float] = GEOMETRY_TABLE_4_1, freqs_hz=None
) -> dict[str, np.ndarray]:
    """DPMI and z_h / y_h transmissibilities of the extended-arm model.

    Keys (complex arrays; ratios to Z_hh; DPMI in N s/m):

    * ``'dpmi_fingers'``, ``'dpmi_palm'``, ``'dpmi'`` -- Eqs. 4.19a/b, 4.20;
    * z_h: ``'wrist_z'`` = Z_p (4.16a), ``'elbow1_z'`` = Z_fa (4.16b; Eq. 4.7 gives
      z_w = z_e = z_fa), ``'elbow2_z'`` = Z_ua and ``'shoulder_z'`` = Z_ua (small
      rotation of the upper arm, text after Eq. 4.16);
    * y_h: ``'wrist_y'`` = l_fw theta_fa (Eqs. 4.7, 4.18a), ``'elbow1_y'`` =
      -l_fe theta_fa (Eq. 4.7, forearm side), ``'elbow2_y'`` = l_ue theta_ua
      (Eq. 4.12, upper-arm side), ``'shoulder_y'`` = -l_us theta_ua (Eq. 4.12).
      Eq. 4.18b's elbow transmissibility is ``elbow1_y + elbow2_y``.  Eq. 4.18c prints
      ``+l_us theta_ua``; the kinematics of Eq. 4.12 give the minus sign used here
      (the magnitude is the same).

    Also returns ``'X'``, the full (n_freqs, 7) response.
    """
    w = _omega(freqs_hz)
    M, C, K = extended_arm_mck(p, g)
    kb, cb = extended_arm_forcing(p)
    X = frf_handle_driven(M, C, K, kb, cb, freqs_hz)
    dpmi_f, dpmi_p = _dpmi_parts(p, w, X[:, 0], X[:, 1])
    th_fa, th_ua = X[:, 3], X[:, 5]
    return {
        "dpmi_fingers": dpmi_f,
        "dpmi_palm": dpmi_p,
        "dpmi": dpmi_f + dpmi_p,
        "wrist_z": X[:, 1],
        "elbow1_z": X[:, 2],
        "elbow2_z": X[:, 4],
        "shoulder_z": X[:, 4],
        "wrist_y": g["l_fw"] * th_fa,
        "elbow1_y": -g["l_fe"] * th_fa,
        "elbow2_y": g["l_ue"] * th_ua,
        "shoulder_y": -g["l_us"] * th_ua,
        "X": X,
    }


# ---------------------------------------------------------------------------------------
# 7. Fixture + split handle chain (Ch. 2, Eqs. 2.2-2.8) and the limiting frequency
# ---------------------------------------------------------------------------------------


def handle_kh_from_fn(m_u: float, m_L: float, f_n: float) -> float:
    """Handle link stiffness k_h from the chain's first natural frequency (Eq. 2.7).

    For the chain fixture -(k)- m_u -(k)- m_L with the fixture clamped,
    ``det(K - w^2 M) = 0`` reads ``m_u m_L w^4 - k (m_u + 2 m_L) w^2 + k^2 = 0``, whose
    lower root gives::

        k_h = 2 m_u m_L w_n^2 / ((m_u + 2 m_L) - sqrt((m_u + 2 m_L)^2 - 4 m_u m_L))

    The printed Eq. 2.7 has '+' under the root, which is wrong (corrected).
    """
    wn = 2.0 * np.pi * f_n
    s = m_u + 2.0 * m_L
    return 2.0 * m_u * m_L * wn**2 / (s - math.sqrt(s**2 - 4.0 * m_u * m_L))


def handle_chain(m_b: float, m_u: float, m_L: float, f_n: float, zeta: float) -> dict:
    """Fixture-driven two-DOF handle chain of Fig. 2.3(b) (Eqs. 2.2-2.8).

    Chain: fixture (prescribed displacement q_b) -(k_h, c_h)- m_u -(k_h, c_h)- m_L, the
    same link on both sides.  The lower link stands for the support and
    biodynamic force sensors, the upper one for the grip sensors and the cap.  Because
    the fixture motion is prescribed, the fixture mass ``m_b`` does not enter the
    response; it is accepted (and echoed back) to match the thesis' parameter list.

    * ``k_h`` from the corrected Eq. 2.7 (:func:`handle_kh_from_fn`);
    * ``c_h = 2 (m_L + m_u) w_n zeta`` (Eq. 2.8);
    * APMS (Eqs. 2.3, 2.4): the force in the fixture-handle link,
      ``F = (k_h + j w c_h)(Q_b - Q_u)``, divided by the fixture acceleration
      ``-w^2 Q_b`` (``'b'``) or by the cap acceleration ``-w^2 Q_L`` (``'h'``).

    Returns
    -------
    dict
        ``k_h`` (N/m), ``c_h`` (N s/m), ``f1_hz`` and ``f2_hz`` (undamped natural
        frequencies of the chain with the fixture clamped), ``M, C, K, kb, cb``
        (coordinates ``[q_u, q_L]``, forcing per unit fixture displacement),
        ``apms_b(freqs_hz)`` and ``apms_h(freqs_hz)`` (callables returning complex kg),
        ``transmissibility(freqs_hz)`` (callable, complex ``Q_L/Q_b``), ``m_b``.
    """
    k_h = handle_kh_from_fn(m_u, m_L, f_n)
    c_h = 2.0 * (m_L + m_u) * (2.0 * np.pi * f_n) * zeta
    M = np.diag([m_u, m_L])
    K = k_h * np.array([[2.0, -1.0], [-1.0, 1.0]])
    C = c_h * np.array([[2.0, -1.0], [-1.0, 1.0]])
    kb = np.array([k_h, 0.0])  # Eq. 2.2: {K_o} q_b, only the lower link sees q_b
    cb = np.array([c_h, 0.0])  #          {C_o} dq_b/dt
    f_nat, _ = undamped_modes(M, K)

    def _link_force(freqs_hz):
        w = _omega(freqs_hz)
        X = frf_handle_driven(M, C, K, kb, cb, freqs_hz)
        return w, X, (k_h + 1j * w * c_h) * (1.0 - X[:, 0])  # per unit Q_b

    def apms_b(freqs_hz):
        """Eq. 2.3: link force / fixture acceleration."""
        w, _, F = _link_force(freqs_hz)
        return F / (-(w**2))

    def apms_h(freqs_hz):
        """Eq. 2.4: link force / cap (m_L) acceleration."""
        w, X, F = _link_force(freqs_hz)
        return F / (-(w**2) * X[:, 1])

    def transmissibility(freqs_hz):
        """Q_L / Q_b (= a_h / a_b)."""
        return frf_handle_driven(M, C, K, kb, cb, freqs_hz)[:, 1]

    return {
        "k_h": k_h,
        "c_h": c_h,
        "f1_hz": float(np.min(f_nat)),
        "f2_hz": float(np.max(f_nat)),
        "M": M,
        "C": C,
        "K": K,
        "kb": kb,
        "cb": cb,
        "apms_b": apms_b,
        "apms_h": apms_h,
        "transmissibility": transmissibility,
        "m_b": m_b,
    }


def limiting_frequency(freqs_hz, apms, f_ref: float = 10.0, tol: float = 0.05) -> float:
    """Limiting frequency f_L of a handle (Sec. 2.3.1).

    The first frequency above ``f_ref`` at which ``|APMS|`` deviates by more than
    ``tol`` (5 %) from its value at ``f_ref`` (10 Hz, chosen in the thesis because no
    flexural deformation is expected there).  The reference value is interpolated on
    ``freqs_hz``; the result is the first grid frequency that exceeds the tolerance
    (so its resolution is that of the grid), or ``nan`` if none does.

    Parameters
    ----------
    freqs_hz : array_like, increasing
    apms : array_like of complex, same length
    """
    f = np.asarray(freqs_hz, dtype=float)
    mag = np.abs(np.asarray(apms))
    ref = np.interp(f_ref, f, mag)
    bad = (f >= f_ref) & (np.abs(mag / ref - 1.0) > tol)
    idx = np.flatnonzero(bad)
    return float(f[idx[0]]) if idx.size else float("nan")


# ---------------------------------------------------------------------------------------
# 8. Vibration power absorption (Ch. 5, Eqs. 5.1-5.6 and Eq. 1.3)
# ---------------------------------------------------------------------------------------

#: Substructure of each dissipative element (Eq. 5.1 / Table 5.4 grouping).
VPA_LOCATIONS = ("fingers", "palm", "hand_back", "wrist", "elbow", "shoulder", "trunk")


def _dampers(arm: str, p: Params, g: Mapping[str, float]):
    """Every viscous element as (location, coefficient, stretch vector b, handle term b0).

    The element's stretch is ``b . x + b0 z_hh``.  The stretches are written from the
    model description (Figs. 4.1, 4.2), not taken from the C matrix, so
    that ``sum c b b^T == C`` is an independent consistency check of the matrices
    (see :func:`_self_check`).  Eq. 5.4's ``Z_{k+1} - Z_k`` is read as the relative
    motion across each element, including the lever terms of the bent-arm elbow and
    shoulder.
    """
    l_ue, l_us, h = g["l_ue"], g["l_us"], g["h"]
    if arm == "bent":
        n = 6
        f, pw, fa, ua, tua, tb = range(6)

        def e(*pairs):
            v = np.zeros(n)
            for i, a in pairs:
                v[i] += a
            return v

        return n, [
            ("fingers", p["c_1"], e((f, 1.0)), -1.0),  # z_f - z_hh
            ("palm", p["c_2"], e((pw, 1.0)), -1.0),  # z_p - z_hh
            ("hand_back", p["c_3"], e((f, 1.0), (pw, -1.0)), 0.0),  # z_f - z_p
            ("wrist", p["c_w"], e((pw, 1.0), (fa, -1.0)), 0.0),  # z_p - z_fa
            # elbow: z_fa - (z_ua - l_ue th_ua); rotational C_e on th_ua
            ("elbow", p["c_e"], e((fa, 1.0), (ua, -1.0), (tua, l_ue)), 0.0),
            ("elbow", p["C_e"], e((tua, 1.0)), 0.0),
            # shoulder: (z_ua + l_us th_ua) - h th_b; rotational C_s on th_ua - th_b
            ("shoulder", p["c_s"], e((ua, 1.0), (tua, l_us), (tb, -h)), 0.0),
            ("shoulder", p["C_s"], e((tua, 1.0), (tb, -1.0)), 0.0),
            ("trunk", p["C_b"], e((tb, 1.0)), 0.0),  # pelvic joint
        ]
    if arm == "extended":
        n = 7
        f, pw, fa, tfa, ua, tua, tb = range(7)

        def e(*pairs):
            v = np.zeros(n)
            for i, a in pairs:
                v[i] += a
            return v

        return n, [
            ("fingers", p["c_1"], e((f, 1.0)), -1.0),
            ("palm", p["c_2"], e((pw, 1.0)), -1.0),
            ("hand_back", p["c_3"], e((f, 1.0), (pw, -1.0)), 0.0),
            ("wrist", p["c_w"], e((pw, 1.0), (fa, -1.0)), 0.0),
            ("wrist", p["C_w"], e((tfa, 1.0)), 0.0),  # th_fa
            ("elbow", p["c_e"], e((fa, 1.0), (ua, -1.0)), 0.0),  # z_fa - z_ua
            ("elbow", p["C_e"], e((tfa, 1.0), (tua, -1.0)), 0.0),  # th_fa - th_ua
            ("shoulder", p["c_s"], e((ua, 1.0), (tb, -h)), 0.0),  # z_ua - h th_b
            ("shoulder", p["C_s"], e((tua, 1.0), (tb, -1.0)), 0.0),
            ("trunk", p["C_b"], e((tb, 1.0)), 0.0),
        ]
    raise ValueError(f"arm must be 'bent' or 'extended', not {arm!r}")


def _arm_model(arm: str, p: Params, g: Mapping[str, float]):
    if arm == "bent":
        return bent_arm_mck(p, g) + bent_arm_forcing(p)
    if arm == "extended":
        return extended_arm_mck(p, g) + extended_arm_forcing(p)
    raise ValueError(f"arm must be 'bent' or 'extended', not {arm!r}")


def vpa_density_per_damper(
    p: Params, g: Mapping[str, float], freqs_hz, G: float, arm: str = "bent"
) -> dict[str, np.ndarray]:
    """VPA spectral density (W/Hz) of each substructure under a handle-acceleration PSD.

    Eq. 5.1 with Eqs. 5.3-5.4: for a damper with stretch ``s = b.x + b0 z_hh`` the
    relative velocity per unit handle displacement is ``j w (b.H + b0)``.  The handle
    acceleration is ``A = -w^2 Z_hh``, so per unit acceleration
    ``dv/A = j w (b.H + b0) / (-w^2)`` and ``|dv/A|^2 = |b.H + b0|^2 / w^2``.  A viscous
    element dissipates ``c <dv(t)^2>`` on average, and with a one-sided acceleration PSD
    ``G(f)`` the mean square of dv per Hz is ``|dv/A|^2 G``; hence the density
    ``c |b.H + b0|^2 G / w^2``.  ``G`` is a mean-square density, so no factor 1/2 and
    no 1/B window factor of Eq. 5.5 (it would lower every value by a third) belong here.

    Parameters
    ----------
    G : float or array_like
        One-sided handle acceleration PSD, (m/s^2)^2/Hz (scalar or one value per freq).

    Returns
    -------
    dict
        One array per name in ``VPA_LOCATIONS`` plus ``'total'`` (Eq. 5.2), W/Hz.
    """
    w = _omega(freqs_hz)
    M, C, K, kb, cb = _arm_model(arm, p, g)
    H = frf_handle_driven(M, C, K, kb, cb, freqs_hz)
    _, dampers = _dampers(arm, p, g)
    out = {loc: np.zeros_like(w) for loc in VPA_LOCATIONS}
    G = np.broadcast_to(np.asarray(G, dtype=float), w.shape)
    for loc, c, b, b0 in dampers:
        rel = H @ b + b0  # stretch per unit Z_hh
        out[loc] = out[loc] + c * np.abs(rel) ** 2 * G / w**2
    out["total"] = sum(out[loc] for loc in VPA_LOCATIONS)
    return out


def _log_grid(f1: float, f2: float, n_points: int) -> np.ndarray:
    return np.logspace(np.log10(f1), np.log10(f2), n_points)


def vpa_per_damper_flat_psd(
    p: Params,
    g: Mapping[str, float] = GEOMETRY_TABLE_4_1,
    G: float = 1.118,
    f1: float = 2.5,
    f2: float = 1000.0,
    arm: str = "bent",
    n_points: int = 20000,
) -> dict[str, float]:
    """Overall VPA (mW) per substructure under a flat acceleration PSD (Eqs. 5.1-5.6).

    ``P_loc = integral_{f1}^{f2} sum_{dampers at loc} c |dv/A|^2 G df`` (Eq. 5.6), see
    :func:`vpa_density_per_damper`.  Integrated by the trapezoid rule on ``n_points``
    log-spaced frequencies (the densities are smooth and heavily damped, so 20000
    points are converged far below the test tolerances).

    Locations: fingers = c_1, palm = c_2, hand_back = c_3, wrist = c_w (+ C_w for the
    extended arm), elbow = c_e + C_e, shoulder = c_s + C_s, trunk = C_b; plus 'total'.

    Parameters
    ----------
    G : float
        One-sided handle acceleration PSD, (m/s^2)^2/Hz.
    f1, f2 : float
        Integration band, Hz (Table 5.4 uses 2.5-1000 Hz).
    arm : {'bent', 'extended'}

    Returns
    -------
    dict of float, mW
    """
    f = _log_grid(f1, f2, n_points)
    dens = vpa_density_per_damper(p, g, f, G, arm)
    return {k: 1e3 * float(np.trapezoid(v, f)) for k, v in dens.items()}


def vpa_from_dpmi(
    dpmi: Callable | np.ndarray, G: float, f1: float, f2: float, freqs_hz=None, n_points: int = 20000
) -> float:
    """Total VPA (mW) from the driving-point impedance, Eq. 1.3 with Eq. 5.6.

    ``P = integral Re[DPMI(f)] |v|^2 df`` where the handle velocity per unit acceleration
    is ``1/(j w)``, so the velocity density is ``G / w^2``.  By energy balance this must
    equal the sum over all dampers of :func:`vpa_per_damper_flat_psd` (the tissue masses
    m_tf, m_tp only add an imaginary part to the DPMI).

    Parameters
    ----------
    dpmi : callable or ndarray
        Either ``dpmi(freqs_hz) -> complex array`` (evaluated on a log grid of
        ``n_points`` points) or complex samples at ``freqs_hz`` (integrated over the
        samples within ``[f1, f2]``).
    G : float
        Flat one-sided acceleration PSD, (m/s^2)^2/Hz.

    Returns
    -------
    float, mW
    """
    if callable(dpmi):
        f = _log_grid(f1, f2, n_points)
        d = np.asarray(dpmi(f))
    else:
        f = np.asarray(freqs_hz, dtype=float)
        d = np.asarray(dpmi)
        sel = (f >= f1) & (f <= f2)
        f, d = f[sel], d[sel]
    w = 2.0 * np.pi * f
    return 1e3 * float(np.trapezoid(np.real(d) * G / w**2, f))


# ISO 5349-1 / ISO 8041 hand-arm weighting W_h, used only to derive G from a_hw.
def iso5349_wh(freqs_hz) -> np.ndarray:
    """Complex frequency weighting W_h of ISO 5349-1 (exact analogue form, ISO 8041).

    Band limiting: 2nd-order Butterworth high-pass at f1 = 10^0.8 Hz and low-pass at
    f2 = 10^3.1 Hz (Q = 1/sqrt 2); acceleration-velocity transition with
    f3 = f4 = 100/(2 pi) Hz, Q4 = 0.64, K = 1; no upward step.  Check value:
    |W_h(79.577 Hz)| = 0.2020.
    """
    s = 1j * _omega(freqs_hz)
    w1, w2 = 2 * np.pi * 10**0.8, 2 * np.pi * 10**3.1
    w3 = w4 = 100.0
    q1 = q2 = 1.0 / math.sqrt(2.0)
    q4 = 0.64
    hp = s**2 / (s**2 + s * w1 / q1 + w1**2)
    lp = w2**2 / (s**2 + s * w2 / q2 + w2**2)
    tr = (1.0 + s / w3) / (1.0 + s / (q4 * w4) + (s / w4) ** 2)
    return hp * lp * tr


def flat_psd_from_ahw(a_hw: float = 5.25, f1: float = 2.5, f2: float = 2500.0, n_points: int = 200000) -> float:
    """One-sided flat acceleration PSD G giving a weighted rms a_hw over [f1, f2].

    ``a_hw^2 = G * integral_{f1}^{f2} |W_h(f)|^2 df`` (frequency-domain weighting: a
    bilinear IIR at 10 kHz is off by up to about 1 dB near 1250 Hz).  For 5.25 m/s^2 over 2.5-2500 Hz this is G ~ 1.118.
    """
    f = _log_grid(f1, f2, n_points)
    return a_hw**2 / float(np.trapezoid(np.abs(iso5349_wh(f)) ** 2, f))


# ---------------------------------------------------------------------------------------
# 9. Modal helpers
# ---------------------------------------------------------------------------------------


def undamped_modes(M, K) -> tuple[np.ndarray, np.ndarray]:
    """Undamped natural frequencies and mode shapes, ``(K - w^2 M) phi = 0``.

    Uses the symmetric solver when K is symmetric and the general one otherwise (so the
    non-symmetric printed Eq. 4.5 form can be analysed too).

    Returns
    -------
    freqs_hz : ndarray, sorted descending
    shapes : ndarray, shape (n, n)
        Column i is the mode of ``freqs_hz[i]``, scaled so that its largest component
        is +1 (the normalisation of Tables 4.6 and 4.9, up to sign).
    """
    M = np.asarray(M, float)
    K = np.asarray(K, float)
    if np.allclose(K, K.T, rtol=1e-12, atol=0.0):
        lam, V = scipy.linalg.eigh(K, M)
    else:
        lam, V = scipy.linalg.eig(K, M)
        order = np.argsort(lam.real)
        lam, V = lam[order], V[:, order]
        if np.max(np.abs(lam.imag)) > 1e-9 * np.max(np.abs(lam.real)):
            raise ValueError("complex undamped eigenvalues")
        lam, V = lam.real, V.real
    f = np.sqrt(np.clip(lam, 0.0, None)) / (2.0 * np.pi)
    order = np.argsort(f)[::-1]
    f, V = f[order], V[:, order]
    for i in range(V.shape[1]):
        j = np.argmax(np.abs(V[:, i]))
        V[:, i] = V[:, i] / V[j, i]
    return f, V


def state_space_eigenvalues(M, C, K) -> np.ndarray:
    """Eigenvalues of the first-order form ``[[0, I], [-M^-1 K, -M^-1 C]]``."""
    M = np.asarray(M, float)
    n = M.shape[0]
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ np.asarray(K, float), -Minv @ np.asarray(C, float)]])
    return np.linalg.eigvals(A)


def damped_modes(M, C, K) -> tuple[np.ndarray, np.ndarray]:
    """Damped frequencies and damping ratios of the under-damped modes.

    Each complex pair ``lambda = -zeta w_n +/- j w_n sqrt(1 - zeta^2)`` of the
    state-space matrix gives ``f_d = Im(lambda)/2pi`` and ``zeta = -Re(lambda)/|lambda|``.
    Over-damped modes (real eigenvalues, the '-' entries of Tables 3.3, 4.5, 4.8) have no
    damped frequency and are left out; :func:`state_space_eigenvalues` returns them.

    Returns
    -------
    fd_hz : ndarray, sorted descending
    zeta : ndarray, same order
    """
    lam = state_space_eigenvalues(M, C, K)
    scale = np.max(np.abs(lam))
    lam = lam[lam.imag > 1e-9 * scale]  # one of each conjugate pair
    fd = lam.imag / (2.0 * np.pi)
    zeta = -lam.real / np.abs(lam)
    order = np.argsort(fd)[::-1]
    return fd[order], zeta[order]


# ---------------------------------------------------------------------------------------
# Self-check / report
# ---------------------------------------------------------------------------------------


def _self_check(verbose: bool = True) -> dict:
    """Compute every number the brief asks for and assert the internal identities."""
    g = GEOMETRY_TABLE_4_1
    rep: dict = {}

    def say(*a):
        if verbose:
            print(*a)

    # Internal identity: C and K assembled from the element list equal the matrices.
    for arm, p in (("bent", TABLE_4_4_AFTER), ("extended", TABLE_4_7_COMBINED)):
        M, C, K, kb, cb = _arm_model(arm, p, g)
        n, dampers = _dampers(arm, p, g)
        C2 = np.zeros((n, n))
        cb2 = np.zeros(n)
        for _, c, b, b0 in dampers:
            C2 += c * np.outer(b, b)
            cb2 += -c * b0 * b
        assert np.allclose(C, C2, rtol=1e-12, atol=1e-12), arm
        assert np.allclose(cb, cb2), arm
        assert np.allclose(K, K.T) and np.allclose(C, C.T), arm

    # Natural frequencies
    Mb, Cb, Kb = bent_arm_mck(TABLE_4_4_AFTER, g)
    fb, _ = undamped_modes(Mb, Kb)
    Mp, Cp, Kp = bent_arm_mck_printed(TABLE_4_4_AFTER, g)
    fbp, _ = undamped_modes(Mp, Kp)
    Me, Ce, Ke = extended_arm_mck(TABLE_4_7_COMBINED, g)
    fe, _ = undamped_modes(Me, Ke)
    rep["bent_fn"], rep["bent_printed_fn"], rep["ext_fn"] = fb, fbp, fe
    say("Bent-arm natural frequencies (Table 4.4 after), Hz:", np.round(fb, 2))
    say("   thesis Table 4.5:", TABLE_4_5_NATURAL_AFTER_HZ)
    say("Bent-arm, printed Eq. 4.5 sign, Hz:", np.round(fbp, 2))
    say("Extended-arm natural frequencies (Table 4.7 combined), Hz:", np.round(fe, 2))
    say("   thesis Table 4.8:", TABLE_4_8_NATURAL_HZ)
    for name, mats in (("Bent-arm", (Mb, Cb, Kb)), ("Extended-arm", (Me, Ce, Ke))):
        fd, z = damped_modes(*mats)
        say(f"{name} damped modes (f_d Hz / zeta):", ", ".join(f"{a:.2f}/{b:.3f}" for a, b in zip(fd, z)))

    # ISO 10068 damped modes
    for key, skin in (("2dof_motion_excited", True), ("3dof_force_excited", False)):
        M, C, K, _, _ = iso10068_mck(ISO10068, skin_on_handle=skin)
        fd, z = damped_modes(M, C, K)
        rep["iso_" + key] = (fd, z)
        say(f"ISO 10068 {key}: fd = {np.round(fd, 2)} Hz, zeta = {np.round(z, 3)}; Table 3.3: {TABLE_3_3[key]}")
        say("   all state-space eigenvalues:", np.round(np.sort_complex(state_space_eigenvalues(M, C, K)), 2))

    # ISO 10068 DPMI: motion-excited 2-DOF == force-excited 3-DOF driving point
    fr = np.logspace(0, 3, 200)
    d2 = iso10068_dpmi(ISO10068, fr)
    M, C, K, b, cb0 = iso10068_mck(ISO10068, skin_on_handle=False)
    X3 = frf_handle_driven(M, C, K, b, cb0, fr)  # response per unit force on m3
    d3 = 1.0 / (1j * _omega(fr) * X3[:, 2])
    assert np.allclose(d2, d3, rtol=1e-9)

    # Handle chain
    hc = handle_chain(**{k: HANDLE_CH2[k] for k in ("m_b", "m_u", "m_L", "f_n", "zeta")})
    fg = np.arange(1.0, 3000.0, 0.5)
    fLb = limiting_frequency(fg, hc["apms_b"](fg))
    fLh = limiting_frequency(fg, hc["apms_h"](fg))
    rep["handle"] = (hc["k_h"], hc["c_h"], hc["f1_hz"], hc["f2_hz"], fLb, fLh)
    say(
        f"Handle chain f_n=1305: k_h = {hc['k_h']:.4e} N/m (thesis 5.212e7), "
        f"c_h = {hc['c_h']:.2f} Ns/m (thesis 105.09), f1 = {hc['f1_hz']:.1f} Hz, "
        f"f2 = {hc['f2_hz']:.1f} Hz; f_L base = {fLb:.1f}, handle = {fLh:.1f} Hz "
        f"(Table 2.6: 290 / 685)"
    )
    for fn, (tb_, th_) in TABLE_2_6_F_L.items():
        h2 = handle_chain(1.0, 0.52, 0.20, fn, 0.009)
        fg2 = np.arange(1.0, 3.0 * fn, 0.5)
        say(
            f"   f_n={fn:6.0f}: f_L base {limiting_frequency(fg2, h2['apms_b'](fg2)):7.1f} "
            f"(thesis {tb_}), handle {limiting_frequency(fg2, h2['apms_h'](fg2)):7.1f} "
            f"(thesis {th_})"
        )

    # VPA
    Gw = flat_psd_from_ahw(5.25, 2.5, 2500.0)
    rep["G_from_Wh"] = Gw
    say(
        f"|W_h(79.577 Hz)| = {abs(iso5349_wh([79.577])[0]):.4f} (0.2020); "
        f"G from a_hw=5.25 over 2.5-2500 Hz = {Gw:.4f} (m/s^2)^2/Hz, "
        f"a_rms = {math.sqrt(Gw * 2497.5):.2f} m/s^2"
    )
    G = 1.118
    cases = (
        ("bent", TABLE_4_4_AFTER),
        ("extended", TABLE_4_7_COMBINED),
        ("extended", dict(TABLE_4_7_COMBINED, c_3=TABLE_4_13_C3)),
    )
    for arm, p in cases:
        v = vpa_per_damper_flat_psd(p, g, G, 2.5, 1000.0, arm)
        outs = bent_arm_outputs if arm == "bent" else extended_arm_outputs
        vd = vpa_from_dpmi(lambda f, outs=outs, p=p: outs(p, g, f)["dpmi"], G, 2.5, 1000.0)
        v_quad = (
            scipy.integrate.quad(
                lambda f, p=p, arm=arm: float(vpa_density_per_damper(p, g, [f], G, arm)["total"][0]),
                2.5,
                1000.0,
                limit=400,
                points=[5, 10, 20, 50, 100, 200],
            )[0]
            * 1e3
        )
        rep[f"vpa_{arm}_c3={p['c_3']}"] = (v, vd, v_quad)
        say(f"VPA {arm} (c_3={p['c_3']}), G={G}, 2.5-1000 Hz [mW]:")
        for k in VPA_LOCATIONS + ("total",):
            ref = TABLE_5_4_MW[arm][k]
            say(f"   {k:10s} {v[k]:9.2f}  thesis {ref:8.2f}  ({100 * (v[k] / ref - 1):+6.1f} %)")
        say(
            f"   from Re[DPMI] (Eq. 1.3): {vd:.6f}; quad of damper sum: {v_quad:.6f}; "
            f"trapz damper sum: {v['total']:.6f}; rel. diff DPMI vs dampers "
            f"{vd / v['total'] - 1:.1e}"
        )
        assert abs(vd / v["total"] - 1.0) < 1e-6
    return rep


if __name__ == "__main__":
    _self_check(verbose=True)
