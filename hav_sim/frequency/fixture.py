"""The bare instrumented handle on the shaker fixture: link parameters, modes, limiting frequency.

The handle's natural frequency sets how high a measurement through it stays within a
given APMS error (Table 2.4); :func:`handle_document` evaluates one handle and
:func:`handle_design` inverts that for a required upper frequency.
"""

from __future__ import annotations

from hav_sim import validate
from hav_sim.frequency import biodynamics
from hav_sim.model import assembly, linear, modal, params, registry
from hav_sim.errors import HavSimError


def handle_document(fn_hz: float | None = None, preset: str | None = None) -> dict:
    """The ``hav-sim handle --json`` document: link parameters, modes and f_L.

    Parameters
    ----------
    fn_hz : float, optional
        The handle's natural frequency f_n, Hz, replacing the preset's; None keeps it.
    preset : str, optional
        A handle parameter file of the ``shaker_fixture`` model (its stem); None for the
        model's default set.

    Returns
    -------
    dict
        ``fn_hz`` and ``second_mode_hz`` (the fixture's modes, Hz), ``k_h`` (N/m) and ``c_h``
        (N s/m) of the handle link, ``fl_base_hz`` and ``fl_handle_hz`` (limiting frequency
        with the fixture and with the cap accelerometer as reference, Hz) and ``preset``.

    Raises
    ------
    HavSimError
        If ``preset`` is not a handle of the model, ``fn_hz`` is not a positive number of at
        most :data:`hav_sim.validate.MAX_HANDLE_FN_HZ`, or |APMS| never departs by 5 %.
    """
    folder = registry.params_dir(registry.model_file("shaker_fixture"))
    if preset is None:
        ps = params.select(folder, "shaker_fixture")
    else:
        names = sorted(p.stem for p in folder.glob("*.toml"))
        if preset not in names:
            raise HavSimError(f"--preset: unknown handle {preset!r}; choose one of {', '.join(names)}")
        ps = params.load(folder / f"{preset}.toml")
    if fn_hz is not None:
        validate.positive("--fn", fn_hz, "Hz", validate.MAX_HANDLE_FN_HZ)
        ps.values["f_n"] = params.Quantity(fn_hz, "frequency", f"{fn_hz:g} Hz")
    asm = assembly.fixture_driven(None, fixture_parameters=ps)
    lin = linear.linearize(asm.model, asm.driven)
    modes = modal.modes(lin)
    v = asm.values["fixture"]
    return {
        "fn_hz": modes[-1].natural_hz,
        "second_mode_hz": modes[0].natural_hz,
        "k_h": v["k_h"],
        "c_h": v["c_h"],
        "fl_base_hz": biodynamics.limiting_frequency(asm, "b"),
        "fl_handle_hz": biodynamics.limiting_frequency(asm, "h"),
        "preset": ps.path.stem,
    }


#: The --fmax and --error spans of :func:`handle_design` (reasons at the check).
DESIGN_FMAX_HZ = (20.0, 5000.0)
DESIGN_ERROR = (0.01, 0.2)


def handle_design(f_max: float, error: float = 0.05, preset: str | None = None) -> dict:
    """Handle natural frequency whose limiting frequency f_L (APMS error ``error``) is ``f_max``.

    Solved on the model itself, for base ('b', fixture accelerometer) and handle ('h',
    cap accelerometer) measurement: f_L grows in proportion to f_n, so a root search on
    f_n brackets it quickly. Table 2.4's measured guideline (f_n = 5.4 f_max and
    2.6 f_max at 5 %) is reported beside it.

    Parameters
    ----------
    f_max : float
        The highest frequency to be measured within ``error``, Hz, in :data:`DESIGN_FMAX_HZ`.
    error : float, optional
        The APMS error allowed at ``f_max`` (0.05: 5 %), in :data:`DESIGN_ERROR`.
    preset : str, optional
        The handle parameter file to start from (its stem); None for the model's default set.

    Returns
    -------
    dict
        ``fmax_hz``, ``error``, ``preset``; ``fn_base_hz`` and ``fn_handle_hz`` (the handle
        natural frequency needed, Hz) with ``ratio_base`` and ``ratio_handle`` (f_n / f_max);
        and ``table_2_4_measured_ratio``.

    Raises
    ------
    HavSimError
        If ``f_max`` lies outside :data:`DESIGN_FMAX_HZ`, ``error`` outside
        :data:`DESIGN_ERROR`, or no handle frequency in 1.05-20 ``f_max`` meets them.
    """
    from scipy.optimize import brentq

    # The band where the search is defined: below ~15 Hz the hand-arm's own resonances, not
    # the handle's, set the APMS error; above 5 kHz the handle would need f_n beyond
    # validate.MAX_HANDLE_FN_HZ. The error span keeps the root inside 1.05-20 f_max.
    span_f, span_e = "a frequency of {:g} to {:g} Hz".format(*DESIGN_FMAX_HZ), "{:g} to {:g}".format(*DESIGN_ERROR)
    f_max = validate.finite("--fmax", f_max, span_f)
    if not DESIGN_FMAX_HZ[0] <= f_max <= DESIGN_FMAX_HZ[1]:
        raise validate.fail("--fmax", f_max, span_f)
    error = validate.finite("--error", error, span_e)
    if not DESIGN_ERROR[0] <= error <= DESIGN_ERROR[1]:
        raise validate.fail("--error", error, span_e)
    folder = registry.params_dir(registry.model_file("shaker_fixture"))
    base_ps = params.select(folder, "shaker_fixture") if preset is None else params.load(folder / f"{preset}.toml")

    def f_l(fn: float, ref: str) -> float:
        ps = params.load(base_ps.path)
        ps.values["f_n"] = params.Quantity(fn, "frequency", f"{fn:g} Hz")
        asm = assembly.fixture_driven(None, fixture_parameters=ps)
        return biodynamics.limiting_frequency(asm, ref, tolerance=error, f_max=40.0 * f_max)

    out = {"fmax_hz": f_max, "error": error, "preset": base_ps.path.stem}
    for ref, key in (("b", "base"), ("h", "handle")):
        lo, hi = 1.05 * f_max, 20.0 * f_max
        g_lo, g_hi = f_l(lo, ref) - f_max, f_l(hi, ref) - f_max
        if not g_lo * g_hi < 0:
            # f_L grows with f_n: both above means any handle stiffer than 1.05 f_max will do
            hint = "a smaller --error" if g_lo > 0 else "a larger --error"
            raise HavSimError(
                f"--fmax/--error: no handle natural frequency between {lo:.4g} and {hi:.4g} Hz gives f_L = "
                f"{f_max:g} Hz at APMS error {error:g} ({key} measurement); try {hint}"
            )
        fn = brentq(lambda x, ref=ref: f_l(x, ref) - f_max, lo, hi, xtol=1e-3)
        out[f"fn_{key}_hz"] = fn
        out[f"ratio_{key}"] = fn / f_max
    out["table_2_4_measured_ratio"] = {"base": 5.4, "handle": 2.6}
    return out
