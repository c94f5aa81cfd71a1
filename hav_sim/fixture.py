"""The bare instrumented handle on the shaker fixture: link parameters, modes, limiting frequency.

The handle's natural frequency sets how high a measurement through it stays within a
given APMS error (Table 2.4); :func:`handle_document` evaluates one handle and
:func:`handle_design` inverts that for a required upper frequency.
"""

from __future__ import annotations

from hav_sim import assembly, biodynamics, linear, modal, models, params, validate
from hav_sim.errors import HavSimError


def handle_document(fn_hz: float | None = None, preset: str | None = None) -> dict:
    """The ``hav-sim handle --json`` document: link parameters, modes and f_L."""
    folder = models.params_dir(models.model_file("shaker_fixture"))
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


def handle_design(f_max: float, error: float = 0.05, preset: str | None = None) -> dict:
    """Handle natural frequency whose limiting frequency f_L (APMS error ``error``) is ``f_max``.

    Solved on the model itself, for base ('b', fixture accelerometer) and handle ('h',
    cap accelerometer) measurement: f_L grows in proportion to f_n, so a root search on
    f_n brackets it quickly. Table 2.4's measured guideline (f_n = 5.4 f_max and
    2.6 f_max at 5 %) is reported beside it.
    """
    from scipy.optimize import brentq

    if not f_max > 0:
        raise HavSimError(f"--fmax: must be a positive frequency in Hz, got {f_max:g}")
    if not 0 < error < 1:
        raise HavSimError(f"--error: must lie between 0 and 1, got {error:g}")
    folder = models.params_dir(models.model_file("shaker_fixture"))
    base_ps = params.select(folder, "shaker_fixture") if preset is None else params.load(folder / f"{preset}.toml")

    def f_l(fn: float, ref: str) -> float:
        ps = params.load(base_ps.path)
        ps.values["f_n"] = params.Quantity(fn, "frequency", f"{fn:g} Hz")
        asm = assembly.fixture_driven(None, fixture_parameters=ps)
        return biodynamics.limiting_frequency(asm, ref, tolerance=error, f_max=40.0 * f_max)

    out = {"fmax_hz": f_max, "error": error, "preset": base_ps.path.stem}
    for ref, key in (("b", "base"), ("h", "handle")):
        fn = brentq(lambda x, ref=ref: f_l(x, ref) - f_max, 1.05 * f_max, 20.0 * f_max, xtol=1e-3)
        out[f"fn_{key}_hz"] = fn
        out[f"ratio_{key}"] = fn / f_max
    out["table_2_4_measured_ratio"] = {"base": 5.4, "handle": 2.6}
    return out
