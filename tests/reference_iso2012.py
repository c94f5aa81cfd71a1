"""Independent, hand-written reference for ISO 10068:2012: Annex A values and Annex C Model 2.

Source: ISO 10068:2012, *Mechanical vibration and shock -- Mechanical impedance of the
human hand-arm system at the driving point*, Annex A (reference values) and Annex C
(Model 2, Table C.1), as adopted identically in ГОСТ Р ИСО 10068—2015.

Like ``reference_equations.py`` this module imports only numpy, never ``hav_sim`` or
``mujoco``: the numbers are typed here from the printed tables, and the matrices are
written row by row from the model's free-body diagrams, so that the tests compare the
compiled MJCF and the shipped data files against something that shares no code with them.

Model 2 (Annex C), per axis::

    earth -(k1, c1)- m1 -(k2, c2)- m2
                     m1 -(k3, c3)- m3   (palm skin, on the handle)
                     m2 -(k4, c4)- m4   (finger skin, on the handle)

With the handle displacement X_h prescribed, m3 and m4 move with it and the free
coordinates are [x1, x2]::

    m1 x1'' + (c1 + c2 + c3) x1' - c2 x2' + (k1 + k2 + k3) x1 - k2 x2 = k3 X_h + c3 X_h'
    m2 x2'' - c2 x1' + (c2 + c4) x2' - k2 x1 + (k2 + k4) x2           = k4 X_h + c4 X_h'

and the force the handle applies, F = (m3 + m4) X_h'' + (k3 + j w c3)(X_h - x1) + (k4 + j w c4)(X_h - x2),
gives the driving-point impedance Z = F / (j w X_h).
"""

from __future__ import annotations

import numpy as np

#: Annex C, Table C.1 (SI units), one column per axis.
TABLE_C1: dict[str, dict[str, float]] = {
    "x": {"m_1": 0.4129, "m_2": 0.0736, "m_3": 0.0163, "m_4": 0.0100, "k_1": 400.0, "k_2": 200.0,
          "k_3": 4000.0, "k_4": 8000.0, "c_1": 20.0, "c_2": 100.0, "c_3": 144.6, "c_4": 79.9},
    "y": {"m_1": 0.7600, "m_2": 0.0521, "m_3": 0.0060, "m_4": 0.0028, "k_1": 500.0, "k_2": 100.0,
          "k_3": 4907.0, "k_4": 17943.0, "c_1": 28.1, "c_2": 39.7, "c_3": 50.7, "c_4": 14.3},
    "z": {"m_1": 1.1252, "m_2": 0.0769, "m_3": 0.0200, "m_4": 0.0100, "k_1": 1000.0, "k_2": 12000.0,
          "k_3": 43635.0, "k_4": 174542.0, "c_1": 111.5, "c_2": 39.3, "c_3": 86.8, "c_4": 121.0},
}  # fmt: skip

#: Annex A: one-third-octave band centres (Hz) and, per axis, |Z| mean, lower and upper
#: limit (N s/m) and phase mean, lower and upper limit (degrees).
FREQUENCY_HZ = (10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80, 100, 125, 160, 200, 250, 315, 400, 500)
ANNEX_A: dict[str, dict[str, tuple[float, ...]]] = {
    "x": {
        "mean": (38, 49, 54, 64, 72, 80, 95, 112, 140, 172, 199, 211, 210, 208, 189, 207, 224, 292),
        "lower": (24, 30, 33, 36, 43, 51, 62, 74, 90, 109, 120, 124, 123, 120, 119, 120, 134, 168),
        "upper": (59, 71, 80, 84, 104, 125, 154, 189, 233, 280, 300, 302, 294, 287, 287, 302, 260, 442),
        "phase": (53, 53, 53, 54, 57, 53, 53, 51, 47, 43, 37, 31, 29, 23, 24, 25, 26, 29),
        "phase_lower": (36, 38, 38, 38, 38, 38, 37, 36, 33, 29, 23, 18, 11, 7, 6, 6, 8, 10),
        "phase_upper": (68, 69, 70, 71, 72, 73, 73, 70, 66, 63, 60, 57, 52, 48, 45, 44, 45, 47),
    },
    "y": {
        "mean": (55, 62, 70, 86, 96, 88, 102, 101, 93, 86, 86, 80, 77, 71, 67, 69, 71, 79),
        "lower": (21, 23, 26, 30, 35, 40, 48, 55, 61, 64, 63, 60, 54, 49, 45, 45, 51, 66),
        "upper": (80, 90, 106, 119, 128, 132, 135, 130, 117, 106, 106, 106, 107, 108, 110, 113, 118, 134),
        "phase": (39, 35, 32, 31, 23, 18, 7, -1, -2, -5, -9, -11, -7, -6, 0, 8, 16, 22),
        "phase_lower": (20, 15, 11, 6, 1, -6, -12, -18, -22, -23, -23, -22, -19, -16, -11, -7, -4, 1),
        "phase_upper": (55, 54, 52, 49, 44, 39, 30, 22, 16, 10, 7, 6, 7, 9, 17, 30, 45, 56),
    },
    "z": {
        "mean": (145, 149, 181, 217, 266, 311, 315, 263, 216, 170, 158, 156, 163, 184, 212, 235, 243, 254),
        "lower": (120, 80, 133, 141, 200, 275, 240, 220, 140, 95, 85, 100, 108, 113, 150, 150, 190, 185),
        "upper": (200, 225, 250, 325, 361, 365, 358, 321, 285, 240, 239, 240, 247, 271, 320, 363, 365, 362),
        "phase": (29, 29, 31, 31, 26, 16, -1, -13, -15, -11, -1, 6, 16, 21, 21, 20, 21, 21),
        "phase_lower": (15, 10, 5, 0, 0, -2, -13, -33, -47, -37, -12, -5, 5, 10, 13, 5, 2, 7),
        "phase_upper": (45, 46, 48, 49, 44, 27, 6, 3, 1, -2, 6, 20, 30, 34, 29, 30, 32, 30),
    },
}


def model2_mck(p: dict[str, float], handle_free: bool = False):
    """M, C, K of Model 2.

    Parameters
    ----------
    p : dict
        One column of :data:`TABLE_C1`.
    handle_free : bool
        ``False``: the handle is prescribed; coordinates ``[x1, x2]`` and the handle enters
        through ``F = (kb + j w cb) X_h``. ``True``: the handle is a free coordinate that
        carries the skin masses m3 + m4; coordinates ``[x1, x2, x_h]`` (``kb``, ``cb`` are
        then the distribution of a force on the handle).

    Returns
    -------
    M, C, K, kb, cb : ndarray
    """
    m1, m2, m3, m4 = (p[f"m_{i}"] for i in range(1, 5))
    c1, c2, c3, c4 = (p[f"c_{i}"] for i in range(1, 5))
    k1, k2, k3, k4 = (p[f"k_{i}"] for i in range(1, 5))
    if not handle_free:
        M = np.diag([m1, m2])
        C = np.array([[c1 + c2 + c3, -c2], [-c2, c2 + c4]])
        K = np.array([[k1 + k2 + k3, -k2], [-k2, k2 + k4]])
        return M, C, K, np.array([k3, k4]), np.array([c3, c4])
    M = np.diag([m1, m2, m3 + m4])
    C = np.array([[c1 + c2 + c3, -c2, -c3], [-c2, c2 + c4, -c4], [-c3, -c4, c3 + c4]])
    K = np.array([[k1 + k2 + k3, -k2, -k3], [-k2, k2 + k4, -k4], [-k3, -k4, k3 + k4]])
    return M, C, K, np.array([0.0, 0.0, 1.0]), np.zeros(3)


def model2_dpmi(p: dict[str, float], freqs_hz=FREQUENCY_HZ) -> np.ndarray:
    """Driving-point impedance Z = F / v (N s/m, complex) of Model 2 on a prescribed handle."""
    w = 2.0 * np.pi * np.asarray(freqs_hz, dtype=float)
    M, C, K, kb, cb = model2_mck(p)
    D = K[None] - w[:, None, None] ** 2 * M[None] + 1j * w[:, None, None] * C[None]
    x = np.linalg.solve(D, (kb[None] + 1j * w[:, None] * cb[None])[..., None])[..., 0]
    z3, z4 = p["k_3"] + 1j * w * p["c_3"], p["k_4"] + 1j * w * p["c_4"]
    force = -(w**2) * (p["m_3"] + p["m_4"]) + z3 * (1.0 - x[:, 0]) + z4 * (1.0 - x[:, 1])
    return force / (1j * w)


def rms_log_error(z: np.ndarray, axis: str) -> float:
    """RMS over the bands of ln(|Z| / |Z_mean|)."""
    return float(np.sqrt(np.mean(np.log(np.abs(z) / np.asarray(ANNEX_A[axis]["mean"])) ** 2)))


def bands_inside(z: np.ndarray, axis: str) -> int:
    """Bands whose |Z| lies within [lower, upper]."""
    a = ANNEX_A[axis]
    mag = np.abs(z)
    return int(np.sum((mag >= np.asarray(a["lower"])) & (mag <= np.asarray(a["upper"]))))
