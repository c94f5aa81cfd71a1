"""A model's driving-point impedance against the ISO 10068:2012 reference values.

ISO 10068:2012 (Annex A) gives the mean modulus of the driving-point mechanical impedance
of the male hand-arm system, with a lower and an upper limit, and the mean phase with its
limits, in x_h, y_h and z_h at the 18 one-third-octave band centre frequencies 10-500 Hz
(handle diameter 19-45 mm, grip 25-50 N, push up to 50 N). The values ship as data,
``models_mjcf/reference/iso10068_2012.toml``, with their provenance.

:func:`compare` evaluates any handle-driven assembly (a shipped model, a user's MJCF file,
a fitted parameter set) with the frequency-domain core (:func:`hav_sim.frequency.biodynamics.dpmi`
on the compiled model) at the band centres and reports, per band, |Z| and phase, whether
|Z| lies inside [lower, upper], the count of bands inside and the RMS of
ln(|Z_model| / |Z_mean|). :func:`fit_targets` turns a mean curve into targets for
:func:`hav_sim.fit.identify.fit`.

Examples
--------
>>> from hav_sim.fit import iso10068
>>> from hav_sim.model import assembly
>>> c = iso10068.compare(assembly.handle_driven("iso10068_2012_z"))
>>> c.axis, c.bands_inside, len(c.reference.frequency_hz), round(c.rms_log_error, 3)
('z', 18, 18, 0.039)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from hav_sim import validate
from hav_sim.fit import identify
from hav_sim.frequency import biodynamics
from hav_sim.model import annotations, assembly, registry
from hav_sim.errors import HavSimError
from hav_sim.io.files import read_toml

__all__ = [
    "NAME",
    "Reference",
    "reference_file",
    "reference",
    "Comparison",
    "check_axis",
    "compare",
    "compare_shipped",
    "markdown_table",
    "fit_targets",
]

#: The name of the reference, as ``hav-sim validate`` and ``hav-sim fit`` take it.
NAME = "iso10068_2012"
_COLUMNS = ("magnitude_mean_n_s_m", "magnitude_lower_n_s_m", "magnitude_upper_n_s_m")
_PHASES = ("phase_mean_deg", "phase_lower_deg", "phase_upper_deg")


@dataclass(frozen=True)
class Reference:
    """The ISO 10068:2012 reference values of one axis.

    Attributes
    ----------
    axis : str
        ``x``, ``y`` or ``z`` (basicentric x_h, y_h, z_h).
    frequency_hz : ndarray, shape (18,)
        Nominal one-third-octave band centres, Hz.
    magnitude_mean, magnitude_lower, magnitude_upper : ndarray
        |Z| mean and limits, N s/m.
    phase_mean_deg, phase_lower_deg, phase_upper_deg : ndarray
        Phase of Z = F / v, mean and limits, degrees.
    source : dict
        The data file's ``[source]`` table (document, table, transcription, notes).
    """

    axis: str
    frequency_hz: np.ndarray
    magnitude_mean: np.ndarray
    magnitude_lower: np.ndarray
    magnitude_upper: np.ndarray
    phase_mean_deg: np.ndarray
    phase_lower_deg: np.ndarray
    phase_upper_deg: np.ndarray
    source: dict


def reference_file() -> Path:
    """The data file of the reference values (in the package data, or the checkout).

    Returns
    -------
    Path
        ``reference/iso10068_2012.toml`` in the models folder.

    Examples
    --------
    >>> from hav_sim.fit import iso10068
    >>> iso10068.reference_file().relative_to(iso10068.registry.models_dir()).as_posix()
    'reference/iso10068_2012.toml'
    """
    return registry.models_dir() / "reference" / f"{NAME}.toml"


def _axis(axis: object) -> str:
    if axis not in annotations.AXES:
        raise validate.fail("--axis", axis, ", ".join(annotations.AXES))
    return str(axis)


def reference(axis: str = "z") -> Reference:
    """The reference values of one axis, read from :func:`reference_file`.

    Parameters
    ----------
    axis : {'x', 'y', 'z'}
        Basicentric axis x_h, y_h or z_h.

    Returns
    -------
    Reference
        The 18 bands' |Z| and phase, mean and limits.

    Raises
    ------
    HavSimError
        For an unknown axis, or a damaged data file (a column missing or of the wrong length).

    Examples
    --------
    >>> from hav_sim.fit import iso10068
    >>> ref = iso10068.reference("x")
    >>> float(ref.frequency_hz[16]), float(ref.magnitude_upper[16])  # kept as printed
    (400.0, 260.0)
    """
    axis = _axis(axis)
    path = reference_file()
    doc, _ = read_toml(path, "reference data")
    try:
        f = np.asarray(doc["bands"]["frequency_hz"], dtype=float)
        table = doc[axis]
        cols = [np.asarray(table[k], dtype=float) for k in _COLUMNS + _PHASES]
    except (KeyError, TypeError, ValueError) as exc:
        raise HavSimError(f"{path.name}: [{axis}] or [bands] is damaged ({exc}); reinstall hav-sim") from None
    if any(c.shape != f.shape for c in cols):
        raise HavSimError(f"{path.name}: [{axis}] columns must have one value per band ({f.size})")
    return Reference(axis, f, *cols, dict(doc.get("source", {})))


def _wrapped_deg(x: np.ndarray) -> np.ndarray:
    """Angles in degrees, wrapped to (-180, 180]."""
    return -((180.0 - np.asarray(x, dtype=float)) % 360.0) + 180.0


@dataclass(frozen=True)
class Comparison:
    """A model's driving-point impedance at the reference bands (see :func:`compare`).

    Attributes
    ----------
    model : str
        The assembly's name.
    parameters : str
        The parameter file applied, or ``MJCF defaults``.
    reference : Reference
    impedance : ndarray, complex, shape (18,)
        The model's DPMI Z = F / v at the band centres, N s/m.
    sources : dict
        Role -> file, table and column of each parameter set (:func:`hav_sim.model.assembly.parameter_sources`).
    """

    model: str
    parameters: str
    reference: Reference
    impedance: np.ndarray
    sources: dict

    @property
    def axis(self) -> str:
        return self.reference.axis

    @property
    def magnitude(self) -> np.ndarray:
        """|Z|, N s/m."""
        return np.abs(self.impedance)

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of Z, degrees, in (-180, 180]."""
        return np.degrees(np.angle(self.impedance))

    @property
    def inside(self) -> np.ndarray:
        """Per band: lower <= |Z| <= upper."""
        ref = self.reference
        return (self.magnitude >= ref.magnitude_lower) & (self.magnitude <= ref.magnitude_upper)

    @property
    def phase_inside(self) -> np.ndarray:
        """Per band: the phase lies within the reference phase limits."""
        ref = self.reference
        return (self.phase_deg >= ref.phase_lower_deg) & (self.phase_deg <= ref.phase_upper_deg)

    @property
    def bands_inside(self) -> int:
        """How many bands have |Z| inside the range."""
        return int(self.inside.sum())

    @property
    def log_error(self) -> np.ndarray:
        """ln(|Z_model| / |Z_mean|) per band."""
        return np.log(self.magnitude / self.reference.magnitude_mean)

    @property
    def rms_log_error(self) -> float:
        """RMS over the bands of ln(|Z_model| / |Z_mean|)."""
        return float(np.sqrt(np.mean(self.log_error**2)))

    @property
    def phase_error_deg(self) -> np.ndarray:
        """Model phase minus mean phase per band, degrees, wrapped to (-180, 180]."""
        return _wrapped_deg(self.phase_deg - self.reference.phase_mean_deg)

    def outside_text(self) -> str | None:
        """One line counting the bands whose |Z| lies outside the range, naming them; None if none.

        Returns
        -------
        str or None
            The line, or None when every band lies inside.
        """
        out = self.reference.frequency_hz[~self.inside]
        if not out.size:
            return None
        return (
            f"{self.model} {self.axis}_h: {out.size} of {self.inside.size} bands lie outside the ISO 10068:2012 "
            f"range (at {', '.join(f'{f:g}' for f in out)} Hz)"
        )

    def text(self) -> str:
        """The ``hav-sim validate`` text: a summary line and one row per band.

        Returns
        -------
        str
            The summary line, a header and one row per band.
        """
        ref = self.reference
        lines = [
            f"{self.model} ({self.parameters}) against ISO 10068:2012, {self.axis}_h: {self.bands_inside}/"
            f"{ref.frequency_hz.size} bands inside, RMS ln(|Z|/|Z_mean|) = {self.rms_log_error:.3f}, phase within "
            f"{np.abs(self.phase_error_deg).max():.1f} deg of the mean",
            f"{'f (Hz)':>7} {'|Z| (N s/m)':>11} {'mean':>6} {'range':>11} {'model/mean':>10} {'inside':>6} "
            f"{'phase (deg)':>11} {'mean':>5} {'range':>10}",
        ]
        for i, f in enumerate(ref.frequency_hz):
            mag_range = f"{ref.magnitude_lower[i]:g}-{ref.magnitude_upper[i]:g}"
            phase_range = f"{ref.phase_lower_deg[i]:g} to {ref.phase_upper_deg[i]:g}"
            lines.append(
                f"{f:7g} {self.magnitude[i]:11.1f} {ref.magnitude_mean[i]:6g} {mag_range:>11} "
                f"{100 * np.exp(self.log_error[i]) - 100:+9.1f}% {'yes' if self.inside[i] else 'NO':>6} "
                f"{self.phase_deg[i]:11.1f} {ref.phase_mean_deg[i]:5g} {phase_range:>10}"
            )
        return "\n".join(lines)

    def document(self) -> dict:
        """The ``hav-sim validate --json`` document: summary and one entry per band.

        Returns
        -------
        dict
            JSON-serializable summary, parameter sources and one entry per band.
        """
        ref = self.reference
        bands = [
            {
                "frequency_hz": float(ref.frequency_hz[i]),
                "magnitude": float(self.magnitude[i]),
                "magnitude_mean": float(ref.magnitude_mean[i]),
                "magnitude_lower": float(ref.magnitude_lower[i]),
                "magnitude_upper": float(ref.magnitude_upper[i]),
                "inside": bool(self.inside[i]),
                "log_error": float(self.log_error[i]),
                "phase_deg": float(self.phase_deg[i]),
                "phase_mean_deg": float(ref.phase_mean_deg[i]),
                "phase_lower_deg": float(ref.phase_lower_deg[i]),
                "phase_upper_deg": float(ref.phase_upper_deg[i]),
                "phase_inside": bool(self.phase_inside[i]),
            }
            for i in range(ref.frequency_hz.size)
        ]
        return {
            "model": self.model,
            "parameters": self.parameters,
            "parameter_sources": self.sources,
            "reference": NAME,
            "axis": self.axis,
            "bands_inside": self.bands_inside,
            "bands": len(bands),
            "phase_bands_inside": int(self.phase_inside.sum()),
            "rms_log_error": self.rms_log_error,
            "max_phase_error_deg": float(np.max(np.abs(self.phase_error_deg))),
            "units": {"magnitude": "N s/m", "phase": "deg", "frequency": "Hz"},
            "per_band": bands,
        }


def _parameters(asm: assembly.Assembly) -> str:
    return "; ".join(ps.path.name for ps in asm.parameter_sets.values()) or "MJCF defaults"


def check_axis(name: str, ann: annotations.Annotations, axis: str | None) -> str:
    """The axis to compare on (default: the model's drive axis), if the model has a driving point there.

    Parameters
    ----------
    name : str
        The model's name, for the message.
    ann : hav_sim.model.annotations.Annotations
        The model's annotations (drive axis and contacts).
    axis : {'x', 'y', 'z'} or None
        The axis asked for; None: the drive axis.

    Returns
    -------
    str
        The axis.

    Raises
    ------
    HavSimError
        For an unknown axis, or a model with no driving point (``hav:contact``) on that axis.

    Examples
    --------
    >>> from hav_sim.fit import iso10068
    >>> from hav_sim.model import assembly
    >>> ann = assembly.handle_driven("iso10068_2012_y").annotations
    >>> iso10068.check_axis("iso10068_2012_y", ann, None)
    'y'
    """
    axis = ann.drive if axis is None else _axis(axis)
    if axis != ann.drive or not ann.contacts:
        why = f"it drives {ann.drive}_h (hav:drive)" if ann.contacts else "it declares no hav:contact"
        raise HavSimError(
            f"--axis: model {name} has no driving point on {axis}_h, {why} "
            f"(allowed: --axis {ann.drive}, or a model that drives {axis}_h, e.g. iso10068_2012_{axis})"
        )
    return axis


def compare(asm: assembly.Assembly, axis: str | None = None) -> Comparison:
    """A handle-driven assembly's DPMI at the ISO 10068:2012 bands of ``axis``.

    Parameters
    ----------
    asm : hav_sim.model.assembly.Assembly
        A hand-arm model on a prescribed handle (:func:`hav_sim.model.assembly.handle_driven`).
    axis : {'x', 'y', 'z'}, optional
        Default: the axis the model drives (``hav:drive``).

    Returns
    -------
    Comparison
        |Z| and phase of the model at the reference bands, against the reference.

    Raises
    ------
    HavSimError
        For an unknown axis, a model without a driving point on it, or an assembly whose
        handle is not the driven coordinate.

    Examples
    --------
    >>> from hav_sim.fit import iso10068
    >>> from hav_sim.model import assembly
    >>> c = iso10068.compare(assembly.handle_driven("iso10068"))  # the 1998 model, z_h
    >>> c.bands_inside, round(c.rms_log_error, 3)
    (15, 0.165)
    >>> iso10068.compare(assembly.handle_driven("bent_arm"), "x")
    Traceback (most recent call last):
    ...
    hav_sim.errors.HavSimError: --axis: model bent_arm has no driving point on x_h, it drives z_h \
(hav:drive) (allowed: --axis z, or a model that drives x_h, e.g. iso10068_2012_x)
    """
    ann = asm.annotations
    ref = reference(check_axis(asm.name, ann, axis))
    if asm.driven != ann.grip_joint:
        raise HavSimError(f"model {asm.name}: the handle joint {ann.grip_joint!r} must be the driven coordinate")
    r = biodynamics.respond(asm, ref.frequency_hz)
    return Comparison(asm.name, _parameters(asm), ref, biodynamics.dpmi(asm, r), assembly.parameter_sources(asm))


def compare_shipped(names: tuple[str, ...] = registry.HAND_ARM_MODELS) -> list[Comparison]:
    """:func:`compare` for shipped hand-arm models, each with its default parameter set, on its own axis.

    Parameters
    ----------
    names : tuple of str
        Models of the registry; default every shipped hand-arm model.

    Returns
    -------
    list of Comparison
        One per model, in order.

    Raises
    ------
    HavSimError
        A model without a driving point, as :func:`compare`.

    Examples
    --------
    >>> from hav_sim.fit import iso10068
    >>> [(c.model, c.axis, c.bands_inside) for c in iso10068.compare_shipped(("bent_arm", "iso10068_2012_x"))]
    [('bent_arm', 'z', 15), ('iso10068_2012_x', 'x', 18)]
    """
    return [compare(assembly.handle_driven(n)) for n in names]


def markdown_table(comparisons: list[Comparison]) -> str:
    """A Markdown table: one row per comparison, bands inside and RMS log error per axis.

    Parameters
    ----------
    comparisons : list of Comparison
        From :func:`compare` or :func:`compare_shipped`.

    Returns
    -------
    str
        The table, a header row and one row per comparison.

    Examples
    --------
    >>> from hav_sim.fit import iso10068
    >>> print(iso10068.markdown_table(iso10068.compare_shipped(("iso10068_2012_y",))))
    | model | parameter set | x_h | y_h | z_h |
    |---|---|---|---|---|
    | `iso10068_2012_y` | iso10068_2012_y.toml | – | 18/18, RMS 0.054 | – |
    """
    axes = sorted(annotations.AXES)  # x_h, y_h, z_h
    lines = ["| model | parameter set | " + " | ".join(f"{a}_h" for a in axes) + " |", "|---|---|" + "---|" * len(axes)]
    for c in comparisons:
        cells = [f"{c.bands_inside}/{c.inside.size}, RMS {c.rms_log_error:.3f}" if a == c.axis else "–" for a in axes]
        lines.append(f"| `{c.model}` | {c.parameters} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def fit_targets(model: str | Path, axis: str | None = None) -> identify.Targets:
    """The reference mean of ``axis`` (|Z| and phase) as targets for :func:`hav_sim.fit.identify.fit`.

    Parameters
    ----------
    model : str or Path
        The model to be fitted: the axis defaults to its drive axis, and it must have a
        driving point on the axis asked for.
    axis : {'x', 'y', 'z'}, optional
        Default: the model's drive axis.

    Returns
    -------
    hav_sim.fit.identify.Targets
        The mean |Z| and phase as ``dpmi`` targets at the 18 bands.

    Raises
    ------
    HavSimError
        An unknown model, one MuJoCo rejects, or no driving point on the axis.

    Examples
    --------
    >>> from hav_sim.fit import iso10068
    >>> t = iso10068.fit_targets("iso10068")
    >>> sorted(t.magnitude), float(t.magnitude["dpmi"][0]), float(t.phase_deg["dpmi"][0])
    (['dpmi'], 145.0, 29.0)
    """
    path = registry.model_file(model)
    try:
        ann = annotations.parse(mujoco.MjSpec.from_file(str(path)))
    except ValueError as exc:
        raise HavSimError(f"model {path.name}: MuJoCo rejected it: {' '.join(str(exc).split())}") from None
    ref = reference(check_axis(path.stem, ann, axis))
    return identify.Targets(
        ref.frequency_hz.copy(),
        {"dpmi": ref.magnitude_mean.copy()},
        {"dpmi": ref.phase_mean_deg.copy()},
        f"{NAME} Annex A mean, {ref.axis}_h",
    )
