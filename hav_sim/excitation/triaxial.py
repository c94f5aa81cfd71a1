"""Tri-axial excitation: one handle acceleration per basicentric axis, x_h, y_h and z_h at once.

A :class:`TriaxialExcitation` holds one :class:`hav_sim.excitation.phasors.Excitation` per axis
(each exact in z, v, a as every excitation is) and reports the per-axis levels and the
vector sums: a_rms,total = sqrt(sum a_rms,i^2) and the ISO 5349-1 vibration total value
a_hv = sqrt(a_hwx^2 + a_hwy^2 + a_hwz^2). :func:`hav_sim.engine.simulate.run` drives each of a
tri-axial assembly's handle slides with its axis's excitation.

A scenario's ``[excitation]`` for a tri-axial model (docs/explanation/triaxial.md) is either

* one table per axis, ``[excitation.x]``, ``[excitation.y]``, ``[excitation.z]``, each
  any single-axis excitation (random, psd_table, multisine, sine, sweep, record, tool
  spectra); an axis table without its own ``seed`` gets a seed derived from the run's
  seed and the axis, so that random axes are independent and reproducible; or
* a three-channel measured record, ``type = "record"`` with ``path``, optional
  ``channels`` (three: CSV column names, WAV channel indices or TDMS ``group/channel``,
  in the order x, y, z; default: the file's own three channels), ``scale``,
  ``sample_rate_hz`` and ``band_hz``.

Either may give ``a_hv``: every axis is then scaled by one factor, so that the vector
total is met exactly and the axes keep their ratios.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hav_sim import excitation, validate
from hav_sim.errors import HavSimError
from hav_sim.excitation.phasors import Excitation, jsonable
from hav_sim.model import annotations

__all__ = ["AXES", "RECORD_KEYS", "TriaxialExcitation", "axis_seed", "from_config"]

AXES = annotations.AXES
#: Keys of a three-channel record table.
RECORD_KEYS = ("type", "path", "channels", "scale", "sample_rate_hz", "band_hz", "a_hv")


@dataclass(frozen=True, eq=False)
class TriaxialExcitation:
    """Handle acceleration along x_h, y_h and z_h.

    Attributes
    ----------
    axes : dict of str to Excitation
        ``{"x": ..., "y": ..., "z": ...}``, each in m/s^2 along its axis.
    description : dict
        JSON-serializable provenance of the whole (the axes describe themselves).

    Examples
    --------
    >>> from hav_sim import excitation
    >>> e = TriaxialExcitation({a: excitation.sine(1.0, 80.0, a_hw=a_hw) for a, a_hw in zip(AXES, (3.0, 4.0, 12.0))})
    >>> round(e.a_hv, 9)
    13.0
    >>> round(e.scaled_to_a_hv(2.6).axes["z"].a_hw, 9)
    2.4
    """

    axes: dict
    description: dict | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.axes, dict) or sorted(self.axes) != sorted(AXES):
            got = ", ".join(sorted(map(str, self.axes))) if isinstance(self.axes, dict) else validate.show(self.axes)
            raise HavSimError(f"axes: got {got or 'none'} (allowed: one Excitation for each of x, y, z)")
        for a in AXES:
            if not isinstance(self.axes[a], Excitation):
                raise HavSimError(f"axes.{a}: got {validate.show(self.axes[a])} (allowed: an Excitation)")
        object.__setattr__(self, "axes", {a: self.axes[a] for a in AXES})
        object.__setattr__(self, "description", jsonable(self.description or {}))

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Every component frequency of the three axes, ascending, Hz."""
        return np.unique(np.concatenate([e.frequencies_hz for e in self.axes.values()]))

    @property
    def a_rms(self) -> float:
        """Vector sum of the axes' unweighted rms values, m/s^2."""
        return float(np.sqrt(sum(e.a_rms**2 for e in self.axes.values())))

    @property
    def a_hv(self) -> float:
        """ISO 5349-1 vibration total value sqrt(a_hwx^2 + a_hwy^2 + a_hwz^2), m/s^2."""
        from hav_sim.spectral.weighting import vibration_total_value

        return vibration_total_value(*(self.axes[a].a_hw for a in AXES))

    def scaled_to_a_hv(self, a_hv: float) -> TriaxialExcitation:
        """Every axis scaled by one factor so that the vector total is ``a_hv`` (m/s^2).

        Parameters
        ----------
        a_hv : float
            Target vibration total value, m/s^2.

        Returns
        -------
        TriaxialExcitation
            The scaled axes; the axes keep their ratios.

        Raises
        ------
        HavSimError
            A bad or out-of-range target, or an excitation whose a_hv is 0.
        """
        target = validate.positive("a_hv", a_hv, "m/s^2", validate.MAX_A_HV_M_S2)
        if self.a_hv == 0.0:
            raise HavSimError("a_hv: cannot scale an excitation whose a_hv is 0 (allowed: content in the W_h band)")
        factor = target / self.a_hv
        return TriaxialExcitation(
            {a: e.scaled(factor) for a, e in self.axes.items()}, {**self.description, "target": {"a_hv_m_s2": target}}
        )

    def summary(self) -> dict:
        """JSON-serializable per-axis levels, vector sums and provenance.

        Returns
        -------
        dict
            ``kind`` (``"triaxial"``), ``a_rms_m_s2``, ``a_hv_m_s2``, ``band_hz``, the
            per-axis summaries under ``axes`` and ``description``.
        """
        f = self.frequencies_hz
        return {
            "kind": "triaxial",
            "a_rms_m_s2": self.a_rms,
            "a_hv_m_s2": self.a_hv,
            "band_hz": [float(f.min()), float(f.max())],
            "axes": {a: e.summary() for a, e in self.axes.items()},
            "description": self.description,
        }


def axis_seed(seed: int, axis: str) -> int:
    """The seed of one axis's excitation, derived from the run's seed (independent per axis).

    Parameters
    ----------
    seed : int
        The run's seed, >= 0.
    axis : str
        ``"x"``, ``"y"`` or ``"z"``.

    Returns
    -------
    int
        A seed drawn from ``numpy.random.SeedSequence([seed, axis index])``.

    Raises
    ------
    HavSimError
        For a bad seed.

    Examples
    --------
    >>> axis_seed(1, "x") == axis_seed(1, "x") != axis_seed(1, "y")
    True
    """
    seed = validate.seed(seed)
    return int(np.random.SeedSequence([seed, AXES.index(axis)]).generate_state(1)[0])


def from_config(cfg: Any, duration_s: float, seed: int, folder: Path | None = None) -> TriaxialExcitation:
    """A tri-axial scenario's ``[excitation]`` table (see the module notes).

    Parameters
    ----------
    cfg : dict
        Per-axis tables ``x``, ``y``, ``z`` (and optional ``a_hv``), or a three-channel
        record (``type = "record"``).
    duration_s : float
        The excitation's period: the run's analysis window, s.
    seed : int
        The run's seed.
    folder : Path, optional
        Relative record paths are taken from here (the scenario's folder).

    Returns
    -------
    TriaxialExcitation
        One excitation per axis, scaled to ``a_hv`` when the table gives it.

    Raises
    ------
    HavSimError
        ``excitation.<axis>.<key>: ...`` for a bad axis table, ``excitation.<key>: ...``
        for a missing axis, an unknown key or a record without three channels.

    Examples
    --------
    >>> table = {"type": "random", "band_hz": [2.5, 1000.0], "a_hw": 2.0}
    >>> e = from_config({"x": table, "y": table, "z": table, "a_hv": 5.0}, 4.0, seed=1)
    >>> round(e.a_hv, 9), round(e.axes["y"].a_hw, 6)
    (5.0, 2.886751)
    """
    if not isinstance(cfg, dict):
        raise HavSimError(f"excitation: got {validate.show(cfg)} (allowed: tables x, y, z, or a three-channel record)")
    if "type" in cfg:
        exc = _record(cfg, duration_s, folder)
    else:
        unknown = sorted(set(cfg) - set(AXES) - {"a_hv"})
        if unknown:
            raise HavSimError(f"excitation.{unknown[0]}: unknown key (allowed: tables x, y, z and a_hv)")
        for a in AXES:
            if not isinstance(cfg.get(a), dict):
                raise HavSimError(
                    f"excitation.{a}: missing table [excitation.{a}] (allowed: one excitation table for each "
                    "of x, y, z, or a three-channel record)"
                )
        exc = TriaxialExcitation({a: _axis(a, cfg[a], duration_s, seed, folder) for a in AXES}, {"kind": "per_axis"})
    if "a_hv" not in cfg:
        return exc
    return exc.scaled_to_a_hv(validate.positive("excitation.a_hv", cfg["a_hv"], "m/s^2", validate.MAX_A_HV_M_S2))


def _resolved(cfg: dict, folder: Path | None) -> dict:
    if "path" in cfg and isinstance(cfg["path"], str) and folder is not None and not Path(cfg["path"]).is_absolute():
        return {**cfg, "path": str(folder / cfg["path"])}
    return cfg


def _axis(a: str, cfg: dict, duration_s: float, seed: int, folder: Path | None) -> Excitation:
    try:
        return excitation.from_config(_resolved(cfg, folder), duration_s, axis_seed(seed, a))
    except HavSimError as exc:
        text = str(exc)
        where = f"excitation.{a}.{text[len('excitation.') :]}" if text.startswith("excitation.") else text
        raise HavSimError(where) from None


def _distinct(channels: list) -> None:
    """Three different channels: one channel on two axes is a typo, not a tri-axial measurement."""
    for ch in channels:
        same = [a for a, other in zip(AXES, channels) if str(other) == str(ch)]
        if len(same) > 1:
            raise HavSimError(
                f"channels: {validate.show(ch)} is given for axes {', '.join(same)} (allowed: three different "
                "channels, one per axis in the order x, y, z; the same motion on several axes: [excitation.x], ...)"
            )


def _record(cfg: dict, duration_s: float, folder: Path | None) -> TriaxialExcitation:
    """Three channels of one measured record, in the order x, y, z."""
    if cfg["type"] != "record":
        raise HavSimError(
            f"excitation.type: got {validate.show(cfg['type'])} for a tri-axial model (allowed: 'record' for a "
            "three-channel record, or tables [excitation.x], [excitation.y], [excitation.z])"
        )
    for key in cfg:
        if key not in RECORD_KEYS:
            raise HavSimError(
                f"excitation.{key}: unknown key for a three-channel record (allowed: {', '.join(RECORD_KEYS)})"
            )
    if "path" not in cfg:
        raise HavSimError("excitation.path: required for a three-channel record")
    path = _resolved(cfg, folder)["path"]
    try:
        in_file = excitation.record_channels(path)
        channels = cfg.get("channels", in_file)
        if not isinstance(channels, list) or len(channels) != len(AXES):
            what = f"{Path(path).name} has {len(in_file)} acceleration channels" if "channels" not in cfg else None
            raise HavSimError(
                f"channels: {what or 'got ' + validate.show(channels)} (allowed: exactly 3, one per axis in the order "
                "x, y, z; name them in excitation.channels)"
            )
        _distinct(channels)
        options = {k: cfg[k] for k in ("scale", "sample_rate_hz", "band_hz") if k in cfg}
        axes = {a: excitation.from_record(path, channel=ch, **options) for a, ch in zip(AXES, channels)}
    except HavSimError as exc:
        raise HavSimError(f"excitation.{exc}") from None
    length = min(e.duration_s for e in axes.values())
    if length < duration_s * (1 - 1e-9):
        raise HavSimError(
            f"excitation.path: the record is {length:g} s long (allowed: at least the run duration {duration_s:g} s)"
        )
    return TriaxialExcitation(axes, {"kind": "record", "path": str(path), "channels": channels})
