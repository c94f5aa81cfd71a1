"""The API's one FRF convention: a frequency response is a complex array, with its magnitude and phase.

:meth:`hav_sim.api.Model.frf` and :func:`hav_sim.api.analyze` give every response as an
:class:`FRF`: a complex ``ndarray`` (one value per frequency line) that also knows its unit
and offers ``.magnitude``, ``.phase_deg`` and ``.phase_unwrapped_deg`` (and ``.coherence``
for an estimate). JSON keeps magnitude and phase (``hav-sim frf --json``, ``analyze --json``,
``result.to_dict()``): :meth:`FRF.to_dict` writes that form, and an analysis's
``{"magnitude": ..., "phase_deg": ...}`` curves become FRFs in the API
(:func:`curves`). The old spelling ``curve["magnitude"]`` still works, with a
``DeprecationWarning`` at the caller's line.
"""

from __future__ import annotations

import copy
import warnings
from typing import Any

import numpy as np

from hav_sim.errors import HavSimError

__all__ = ["FRF", "curves", "unit_of"]

#: The unit of a response, by the name the results give it (a prefix match: ``dpmi_fingers``).
RESPONSE_UNITS = {"dpmi": "N s/m", "iso10068_dpmi": "N s/m", "apparent_mass": "kg", "transmissibility": "1"}
#: The keys an analysis writes for one curve (biodynamics.mag_phase).
_CURVE_KEYS = ("magnitude", "phase_deg", "coherence")


def unit_of(name: str) -> str:
    """The unit of a response named ``name``, or ``""`` when the name does not say.

    Parameters
    ----------
    name : str
        A response's key, e.g. ``"dpmi_palm"`` or ``"apparent_mass"``.

    Returns
    -------
    str
        ``"N s/m"``, ``"kg"``, ``"1"`` or ``""``.

    Examples
    --------
    >>> unit_of("dpmi_palm"), unit_of("apparent_mass"), unit_of("wrist_z")
    ('N s/m', 'kg', '')
    """
    for prefix, unit in RESPONSE_UNITS.items():
        if name == prefix or name.startswith(prefix + "_"):
            return unit
    return ""


class FRF(np.ndarray):
    """A complex frequency response: an ndarray with ``.magnitude``, ``.phase_deg`` and ``.unit``.

    It is the complex array it holds (indexing, numpy functions, ``==``); arithmetic on it
    gives plain arrays, and a slice or copy keeps the unit but not the coherence.

    Parameters
    ----------
    values : array_like
        The complex response, one value per frequency line.
    unit : str
        Its SI unit (``"N s/m"``, ``"kg"``, ``"1"``).
    coherence : array_like, optional
        The coherence of an estimate, one value per line.

    Examples
    --------
    >>> h = FRF([1j, -2.0], "N s/m")
    >>> h.magnitude.tolist(), h.phase_deg.tolist(), h.unit
    ([1.0, 2.0], [90.0, 180.0], 'N s/m')
    >>> h.to_dict()
    {'magnitude': [1.0, 2.0], 'phase_deg': [90.0, 180.0]}
    """

    unit: str
    coherence: np.ndarray | None

    def __new__(cls, values: Any, unit: str = "", coherence: Any = None) -> FRF:
        obj = np.asarray(values, dtype=complex).view(cls)
        obj.unit = unit
        obj.coherence = None if coherence is None else np.asarray(coherence, dtype=float)
        obj._parts = None
        return obj

    @classmethod
    def from_magnitude_phase(cls, magnitude: Any, phase_deg: Any, unit: str = "", coherence: Any = None) -> FRF:
        """The response whose magnitude and phase (degrees) are given, as JSON holds it.

        Parameters
        ----------
        magnitude, phase_deg : array_like
            Magnitude in ``unit`` and phase in degrees, one value per line.
        unit : str
            The magnitude's unit.
        coherence : array_like, optional
            The coherence of an estimate.

        Returns
        -------
        FRF
            ``magnitude * exp(j phase)``; ``.magnitude`` and ``.phase_deg`` give back the
            numbers given, bit for bit (not recomputed from the complex values).
        """
        mag, phase = np.asarray(magnitude, dtype=float), np.asarray(phase_deg, dtype=float)
        obj = cls(mag * np.exp(1j * np.radians(phase)), unit, coherence)
        obj._parts = (mag, phase)
        return obj

    def __array_finalize__(self, obj: Any) -> None:
        # a slice or a copy: the stored magnitude, phase and coherence belong to the whole response
        self.unit = getattr(obj, "unit", "")
        self.coherence = None
        self._parts = None

    def __array_wrap__(self, array, context=None, return_scalar=False):
        # |H|, H * jw, H.real ...: a result of arithmetic is no longer this response
        out = np.asarray(array).view(np.ndarray)
        return out[()] if return_scalar else out

    def __reduce_ex__(self, protocol):
        return (_rebuild, (np.asarray(self).view(np.ndarray).copy(), self.unit, self.coherence, self._parts))

    def __deepcopy__(self, memo):
        # ndarray's own deepcopy would drop the coherence and the stored magnitude and phase
        func, args = self.__reduce_ex__(2)
        return func(*copy.deepcopy(args, memo))

    @property
    def real(self) -> np.ndarray:
        """The real part, a plain array."""
        return self.view(np.ndarray).real

    @property
    def imag(self) -> np.ndarray:
        """The imaginary part, a plain array."""
        return self.view(np.ndarray).imag

    def __repr__(self) -> str:
        # a few hundred lines of complex numbers would fill a notebook cell: say what it is
        if self.ndim != 1 or self.size == 0:
            return f"FRF(shape {self.shape}, unit {self.unit or '?'})"
        mag = self.magnitude
        extra = ", with coherence" if self.coherence is not None else ""
        return f"FRF({self.size} lines, |H| {mag.min():.4g} to {mag.max():.4g} {self.unit}{extra}; complex ndarray)"

    def __getitem__(self, key):
        if isinstance(key, str):
            return self._old_key(key)
        return super().__getitem__(key)

    def _old_key(self, key: str) -> np.ndarray:
        if key not in _CURVE_KEYS or (key == "coherence" and self.coherence is None):
            have = ", ".join(k for k in _CURVE_KEYS if k != "coherence" or self.coherence is not None)
            raise HavSimError(f"FRF[{key!r}]: an FRF is a complex array; its parts are {have} (attributes)")
        warnings.warn(
            f"frf[{key!r}] is deprecated: an FRF is a complex array now; use frf.{key}",
            DeprecationWarning,
            stacklevel=3,
        )
        return getattr(self, key)

    @property
    def magnitude(self) -> np.ndarray:
        """|H| in :attr:`unit`, one value per line."""
        return self._parts[0] if self._parts is not None else np.abs(self.view(np.ndarray))

    @property
    def phase_deg(self) -> np.ndarray:
        """The phase of H, degrees in (-180, 180]."""
        return self._parts[1] if self._parts is not None else np.degrees(np.angle(self.view(np.ndarray)))

    @property
    def phase_unwrapped_deg(self) -> np.ndarray:
        """The phase of H along the lines without its 360 degree jumps, degrees."""
        return np.degrees(np.unwrap(np.radians(self.phase_deg)))

    def to_dict(self) -> dict[str, list[float]]:
        """The response as JSON writes it: ``magnitude``, ``phase_deg`` (and ``coherence``), lists.

        Returns
        -------
        dict
            The form of ``hav-sim frf --json`` and ``hav-sim analyze --json``.
        """
        out = {"magnitude": self.magnitude.tolist(), "phase_deg": self.phase_deg.tolist()}
        if self.coherence is not None:
            out["coherence"] = self.coherence.tolist()
        return out


def _rebuild(values, unit, coherence, parts) -> FRF:
    obj = FRF(values, unit, coherence)
    obj._parts = parts
    return obj


def _is_curve(value: Any) -> bool:
    return (
        isinstance(value, dict)
        and {"magnitude", "phase_deg"} <= set(value) <= set(_CURVE_KEYS)
        and all(isinstance(v, np.ndarray) and v.shape == value["magnitude"].shape for v in value.values())
    )


def curves(value: Any, name: str = "") -> Any:
    """Every ``{"magnitude", "phase_deg"[, "coherence"]}`` curve in ``value`` as an :class:`FRF`.

    Parameters
    ----------
    value : object
        A result whose lists of numbers are already arrays (an analysis, at any depth).
    name : str
        The key ``value`` is stored under (it names the unit: ``dpmi`` -> N s/m).

    Returns
    -------
    object
        The same structure, curves replaced; everything else as it is.

    Examples
    --------
    >>> out = curves({"dpmi": {"magnitude": np.array([2.0]), "phase_deg": np.array([90.0])}})
    >>> out["dpmi"].unit, bool(abs(out["dpmi"][0] - 2j) < 1e-15), out["dpmi"].magnitude.tolist()
    ('N s/m', True, [2.0])
    """
    if _is_curve(value):
        return FRF.from_magnitude_phase(value["magnitude"], value["phase_deg"], unit_of(name), value.get("coherence"))
    if isinstance(value, dict):
        # transmissibility: {output: curve}, each in the unit of the family
        return {k: curves(v, k if unit_of(str(k)) or not unit_of(name) else name) for k, v in value.items()}
    if isinstance(value, list):
        return [curves(v, name) for v in value]
    return value
