"""The tools of :mod:`hav_sim.excitation.percussion`: their kinds, sources and published presets.

The chipping-hammer presets take their levels from the one copy of Tables 5.1 and 5.6
(:data:`hav_sim.fit.spectrum_id.TARGETS`); the Table 5.7 tools carry their levels here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from hav_sim.errors import HavSimError
from hav_sim.fit import spectrum_id
from hav_sim.validate import show as _show

HAMMER_KIND = "chipping_hammer"
TOOL_KIND = "tool"

HAMMER_SOURCE = "Adewusi 2009, Table 5.1"
TOOL_SOURCE = "Adewusi 2009, Table 5.7"
HAMMER_TOOL = "BOSCH 11313 EVS electro-pneumatic chipping hammer"


@dataclass(frozen=True)
class HammerPreset:
    """One chipping-hammer condition of Table 5.1.

    Attributes
    ----------
    blow_rate_hz : float
        Measured operating (blow) frequency, Hz.
    dial : int
        Speed dial setting of the BOSCH 11313 EVS.
    speed : str
        ``"low"`` or ``"high"``.
    push_n : float
        Push force, N.
    a_rms, a_hw : float
        Unweighted and W_h-weighted rms handle acceleration, m/s^2.
    total_vpa_mw : float
        The thesis's total VPA of the bent arm under this condition (Tables 5.5-5.6),
        for comparison only.
    source : str
        Where the levels come from.
    """

    blow_rate_hz: float
    dial: int
    speed: str
    push_n: float
    a_rms: float
    a_hw: float
    total_vpa_mw: float
    source: str = HAMMER_SOURCE


@dataclass(frozen=True)
class ToolPreset:
    """One tool of Table 5.7.

    Attributes
    ----------
    operating_hz : float
        Operating frequency, Hz.
    a_hw, a_rms : float
        W_h-weighted and unweighted rms handle acceleration, m/s^2.
    broadband : (float, float)
        Band of the flat broadband part, Hz. Table 5.7 gives no spectra; the band is
        chosen so that the two targets are reachable with margin (a flat band's
        a_hw / a_rms is fixed by its edges; see :mod:`hav_sim.excitation.percussion`).
    label : str
        The tool's name in Table 5.7.
    source : str
        Where the levels come from.
    """

    operating_hz: float
    a_hw: float
    a_rms: float
    broadband: tuple[float, float]
    label: str
    source: str = TOOL_SOURCE


#: Preset name -> the published condition (:data:`hav_sim.fit.spectrum_id.TARGETS`) it stands for.
PRESET_CONDITIONS = {
    "low_78N": "low_speed_78N",
    "low_118N": "low_speed_118N",
    "high_78N": "high_speed_78N",
    "high_118N": "high_speed_118N",
}
_DIALS = {"low": 3, "high": 6}  # speed dial settings of the two measured speeds (Sec. 5.2.1)


def _hammer_preset(condition: str) -> HammerPreset:
    t = spectrum_id.TARGETS[condition]
    speed = condition.split("_")[0]
    total = spectrum_id.TABLE_5_6_TOTAL_MW[condition]
    return HammerPreset(t.blow_rate_hz, _DIALS[speed], speed, float(t.push_n), t.a_rms, t.a_hw, total)


CHIPPING_HAMMER_PRESETS: dict[str, HammerPreset] = {
    name: _hammer_preset(condition) for name, condition in PRESET_CONDITIONS.items()
}

# Broadband bands (the only choice made here; Table 5.7 gives levels only). With six
# harmonics of amplitude 1/h the tonal part's a_hw / a_rms is about 0.32, 0.18, 0.20,
# 0.05 and 0.19 for the five tools; a flat band's ratio falls as its edges rise. The
# targets' ratios 0.079, 0.217, 0.027, 0.033 and 0.096 need, respectively: a band from
# 20 Hz (0.072); a low band up to 300 Hz (0.265: the zip gun's ratio exceeds even
# |W_h| at its 78 Hz fundamental, so it must have strong content below it); bands from
# 200 Hz (0.021) for the sander and the die grinder; and the default 10-2500 Hz (0.092).
TOOL_PRESETS: dict[str, ToolPreset] = {
    "impact_wrench": ToolPreset(43.75, 4.71, 59.42, (20.0, 2500.0), "impact wrench"),
    "zip_gun": ToolPreset(78.13, 8.68, 39.91, (10.0, 300.0), "zip gun"),
    "sander": ToolPreset(68.16, 1.31, 47.71, (200.0, 2500.0), "sander"),
    "die_grinder": ToolPreset(264.8, 1.85, 55.64, (200.0, 2500.0), "die grinder"),
    "air_ratchet": ToolPreset(72.16, 2.19, 22.71, (10.0, 2500.0), "air ratchet"),
}


def _preset(table: dict, name: Any, what: str) -> Any:
    """The preset ``name`` of ``table``; a one-line error listing the presets otherwise."""
    if not isinstance(name, str) or name not in table:
        raise HavSimError(f"preset: got {_show(name)} for {what} (allowed: {', '.join(table)})")
    return table[name]
