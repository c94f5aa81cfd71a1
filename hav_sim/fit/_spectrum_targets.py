"""What a handle spectrum must reproduce (:mod:`hav_sim.fit.spectrum_id`): the published conditions.

Adewusi (2009) published, per condition of the chipping hammer, a_rms and a_hw (Table
5.1) and the VPA per substructure of the bent-arm model (Table 5.6); :data:`TARGETS` is
the one copy of those tables in hav-sim. :func:`check_targets` bounds any set of targets
before a design matrix is built.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.fit._spectrum_basis import BAND_HZ
from hav_sim.io import files

CONDITIONS = ("low_speed_78N", "low_speed_118N", "high_speed_78N", "high_speed_118N")


@dataclass(frozen=True)
class Targets:
    """Overall values a handle spectrum must reproduce.

    Attributes
    ----------
    name : str
        Condition name.
    blow_rate_hz : float
        Blow rate f_b, Hz; lines sit at multiples of f_b / 2.
    a_rms, a_hw : float
        Unweighted and ISO 5349-1 W_h-weighted rms handle acceleration, m/s^2.
    vpa_mw : dict
        Substructure -> absorbed power, mW, in the hand-arm model the fit uses.
    band_hz : (float, float)
        Band of the spectrum and of the VPA values, Hz.
    source : str
        Where the values come from.
    push_n : float or None
        Push force of the measurement, N (documentation only).
    """

    name: str
    blow_rate_hz: float
    a_rms: float
    a_hw: float
    vpa_mw: dict[str, float]
    band_hz: tuple[float, float] = BAND_HZ
    source: str = "user targets"
    push_n: float | None = None


def _table(speed: str, push: float, a_rms: float, a_hw: float, vpa_mw: tuple[float, ...]) -> Targets:
    names = ("fingers", "palm", "hand_back", "wrist", "elbow", "shoulder", "trunk")
    rate = {"low": 30.5, "high": 43.75}[speed]  # measured operating frequencies, Sec. 5.2.2
    return Targets(
        f"{speed}_speed_{push:g}N",
        rate,
        a_rms,
        a_hw,
        dict(zip(names, vpa_mw)),
        source="Table 5.1 (a_rms, a_hw), Table 5.6 (VPA per substructure, 2.5-1000 Hz)",
        push_n=push,
    )


#: The four measured conditions. Table 5.6 prints a_rms = 21.27 m/s^2 for low speed,
#: 118 N, where Table 5.1 gives 21.37: the measurement table is used.
TARGETS: dict[str, Targets] = {
    t.name: t
    for t in (
        _table("low", 78, 23.49, 4.55, (31.21, 61.58, 4.61, 184.27, 52.79, 7.10, 0.02)),
        _table("low", 118, 21.37, 3.80, (27.02, 40.24, 2.95, 135.03, 39.33, 5.29, 0.01)),
        _table("high", 78, 41.33, 8.84, (79.56, 307.37, 20.09, 853.90, 177.88, 25.65, 0.04)),
        _table("high", 118, 37.69, 6.53, (88.52, 168.30, 11.97, 390.71, 81.54, 11.78, 0.04)),
    )
}
#: Table 5.6's printed totals, mW (the sums of its rows to rounding), for comparison.
TABLE_5_6_TOTAL_MW = {
    "low_speed_78N": 341.56,
    "low_speed_118N": 249.87,
    "high_speed_78N": 1464.48,
    "high_speed_118N": 752.86,
}


def check_targets(t: Targets, substructures: list[str] | None = None, model: str = "the model") -> Targets:
    """Validate targets (finite, positive levels, VPA >= 0) against a model's substructures.

    Parameters
    ----------
    t : Targets
        The targets.
    substructures : list of str, optional
        The model's substructures; every VPA target must name one. None: not checked.
    model : str
        The model's name, for the message.

    Returns
    -------
    Targets
        ``t`` itself, checked.

    Raises
    ------
    HavSimError
        One line naming the field: a non-finite or negative value, a_hw > a_rms, an
        empty VPA table, or a substructure the model does not have.

    Examples
    --------
    >>> check_targets(TARGETS["low_speed_78N"]).a_hw
    4.55
    """
    validate.positive("blow_rate_hz", t.blow_rate_hz, "Hz")
    # the same level bound as every excitation (a_rms^2 must not overflow either)
    a_rms = validate.positive("a_rms", t.a_rms, "m/s^2", validate.MAX_A_HV_M_S2)
    a_hw = validate.positive("a_hw", t.a_hw, "m/s^2", validate.MAX_A_HV_M_S2)
    if a_hw >= a_rms:
        raise HavSimError(
            f"a_hw: got {a_hw:g} >= a_rms = {a_rms:g} m/s^2 (allowed: a_hw < a_rms; |W_h| < 1 everywhere)"
        )
    f_lo, f_hi = (validate.positive("band_hz", f, "Hz") for f in t.band_hz)
    if not f_lo < f_hi:
        raise HavSimError(f"band_hz: got {list(t.band_hz)} (allowed: [f1, f2] in Hz with 0 < f1 < f2)")
    if t.blow_rate_hz / 2 > f_hi:
        raise HavSimError(
            f"blow_rate_hz: got {t.blow_rate_hz:g} (allowed: at most 2 x the band's upper edge {f_hi:g} Hz)"
        )
    if 2 * f_hi / t.blow_rate_hz > validate.MAX_SPECTRUM_LINES:
        # one unknown per line at m f_b / 2: bounded before the design matrix is built
        raise HavSimError(
            f"blow_rate_hz: got {t.blow_rate_hz:g} Hz, {2 * f_hi / t.blow_rate_hz:.3g} lines up to {f_hi:g} Hz "
            f"(allowed: at least {2 * f_hi / validate.MAX_SPECTRUM_LINES:g} Hz, i.e. at most "
            f"{validate.MAX_SPECTRUM_LINES} lines)"
        )
    _check_vpa(t.vpa_mw, substructures, model, a_rms)
    return t


def _check_vpa(vpa_mw: Any, substructures: list[str] | None, model: str, a_rms: float) -> None:
    """VPA targets: a non-empty table of bounded powers >= 0 on the model's substructures, not all 0."""
    if not isinstance(vpa_mw, dict) or not vpa_mw:
        raise HavSimError("vpa_mw: empty (allowed: substructure = absorbed power in mW, at least one)")
    for name, value in vpa_mw.items():
        # bounded: a physical absorbed power (validate.MAX_VPA_MW says why), and no overflow below
        validate.nonnegative(f"vpa_mw.{name}", value, "mW", validate.MAX_VPA_MW)
        if substructures is not None and name not in substructures:
            raise HavSimError(
                f"vpa_mw.{name}: {model} has no substructure {name!r} (allowed: {', '.join(substructures)})"
            )
    if not any(vpa_mw.values()):
        # a handle vibrating at a_rms > 0 always loses power into the arm's dampers
        raise HavSimError(
            f"vpa_mw: every target is 0 mW (allowed: at least one substructure > 0 mW; a handle "
            f"vibrating at a_rms = {a_rms:g} m/s^2 always delivers power to the arm)"
        )


def target(condition: Any) -> Targets:
    """One of the built-in published conditions (:data:`TARGETS`).

    Parameters
    ----------
    condition : str
        One of :data:`CONDITIONS`, e.g. ``"low_speed_78N"``.

    Returns
    -------
    Targets
        Table 5.1's a_rms and a_hw and Table 5.6's VPA of that condition.

    Raises
    ------
    HavSimError
        For an unknown condition; the message lists them.

    Examples
    --------
    >>> target("high_speed_118N").blow_rate_hz
    43.75
    """
    if not isinstance(condition, str) or condition not in TARGETS:
        raise HavSimError(f"condition: got {validate.show(condition)} (allowed: {', '.join(TARGETS)})")
    return TARGETS[condition]


def targets_from_table(table: dict, where: str) -> Targets:
    """Targets from a TOML table: ``blow_rate_hz``, ``a_rms``, ``a_hw``, ``[vpa_mw]``,
    optional ``name``, ``band_hz``, ``source``, ``push_n``.

    Parameters
    ----------
    table : dict
        The table, as read from TOML.
    where : str
        Its place in the file, prefixed to every message (e.g. ``"targets"``).

    Returns
    -------
    Targets
        Checked (:func:`check_targets`; substructures are not known here).

    Raises
    ------
    HavSimError
        ``"<where>.<key>: ..."`` for an unknown or missing key or a bad value.

    Examples
    --------
    >>> t = targets_from_table({"blow_rate_hz": 30.5, "a_rms": 20.0, "a_hw": 4.0, "vpa_mw": {"wrist": 100.0}}, "t")
    >>> t.name, t.band_hz
    ('targets', (2.5, 1000.0))
    """
    keys = ("name", "blow_rate_hz", "a_rms", "a_hw", "vpa_mw", "band_hz", "source", "push_n")
    for key in table:
        if key not in keys:
            raise HavSimError(f"{where}.{key}: unknown key (allowed: {', '.join(keys)})")
    for key in ("blow_rate_hz", "a_rms", "a_hw", "vpa_mw"):
        if key not in table:
            raise HavSimError(f"{where}.{key}: required (allowed: {', '.join(keys)})")
    vpa_mw = table["vpa_mw"]
    if not isinstance(vpa_mw, dict):
        raise HavSimError(f"{where}.vpa_mw: got {validate.show(vpa_mw)} (allowed: a table substructure = mW)")
    band = table.get("band_hz", list(BAND_HZ))
    if not isinstance(band, list) or len(band) != 2:
        raise HavSimError(f"{where}.band_hz: got {validate.show(band)} (allowed: [f1, f2] in Hz)")
    try:
        return check_targets(
            Targets(
                validate.name(f"{where}.name", table.get("name", "targets")),
                table["blow_rate_hz"],
                table["a_rms"],
                table["a_hw"],
                dict(vpa_mw),
                (band[0], band[1]),
                str(table.get("source", "user targets")),
                table.get("push_n"),
            )
        )
    except HavSimError as exc:
        raise HavSimError(f"{where}.{exc}") from None


def load_targets(path: str | Path) -> Targets:
    """Targets from a TOML file (a ``[targets]`` table, see :func:`targets_from_table`).

    Parameters
    ----------
    path : str or Path
        The TOML file.

    Returns
    -------
    Targets
        Checked, as :func:`targets_from_table`.

    Raises
    ------
    HavSimError
        An unreadable file, no ``[targets]`` table, or a bad table.
    """
    doc, _ = files.read_toml(path, "targets file")
    if not isinstance(doc.get("targets"), dict):
        raise HavSimError(f"targets: {Path(path).name} has no [targets] table (allowed: blow_rate_hz, a_rms, ...)")
    return targets_from_table(doc["targets"], "targets")
