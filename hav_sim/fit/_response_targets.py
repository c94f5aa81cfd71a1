"""Measured responses a hand-arm fit reproduces (:func:`hav_sim.fit.identify.read_targets`): CSV or UFF58."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hav_sim import validate
from hav_sim.errors import HavSimError

MAX_TARGET_BYTES = 64 * 2**20


@dataclass
class Targets:
    """Target responses at N frequencies: magnitude and optional phase (deg) per response.

    Attributes
    ----------
    frequency_hz : ndarray, shape (N,)
        Frequencies, Hz, positive and strictly increasing.
    magnitude : dict of str to ndarray
        Response (``dpmi``, ``wrist_z``, ...) -> magnitude at each frequency (> 0).
    phase_deg : dict of str to ndarray
        Response -> phase, deg, where measured.
    source : str
        Where the targets come from (a file path).
    """

    frequency_hz: np.ndarray
    magnitude: dict[str, np.ndarray]
    phase_deg: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = ""


def _check(t: Targets, where: str) -> Targets:
    f = t.frequency_hz
    if f.size > validate.MAX_TARGET_ROWS:
        raise validate.fail(f"{where}: frequencies", f"{f.size} rows", f"at most {validate.MAX_TARGET_ROWS}")
    if f.size < 3 or not np.all(np.isfinite(f)) or np.any(np.diff(f) <= 0) or f[0] <= 0:
        raise HavSimError(f"{where}: frequencies must be positive, finite and strictly increasing")
    for kind, table in (("magnitude", t.magnitude), ("phase", t.phase_deg)):
        for k, v in table.items():
            if v.shape != f.shape or not np.all(np.isfinite(v)):
                raise HavSimError(f"{where}: {k} {kind} has NaN, infinite or missing values")
    for k, v in t.magnitude.items():
        if np.any(v <= 0):
            # the fit compares log magnitudes: zero or negative would be log of nothing
            raise HavSimError(f"{where}: {k}_magnitude has a value {float(v[v <= 0][0]):g} (allowed: magnitudes > 0)")
    if "dpmi" not in t.magnitude and not any(k != "dpmi" for k in t.magnitude):
        raise HavSimError(f"{where}: no target responses (columns like dpmi_magnitude, wrist_z_magnitude)")
    return t


def _check_columns(header: list[str], where: str) -> None:
    """Each column once, and every phase column with its magnitude (neither is dropped silently)."""
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:
        raise HavSimError(f"{where}: column {twice[0]!r} appears {header.count(twice[0])} times (allowed: once)")
    for h in header:
        if h.endswith("_phase_deg") and h[: -len("_phase_deg")] + "_magnitude" not in header:
            raise HavSimError(
                f"{where}: column {h!r} has no {h[: -len('_phase_deg')]}_magnitude column "
                "(allowed: a phase only with its magnitude)"
            )


def read_targets(path: str | Path) -> Targets:
    """Read targets from CSV (the ``hav-sim frf --csv`` layout) or UFF58 (pyuff).

    CSV: a ``frequency_hz`` column and ``<response>_magnitude`` columns, optionally
    ``<response>_phase_deg``; responses are ``dpmi`` and transmissibilities such as
    ``wrist_z``. UFF: type-58 function records whose ``id1`` names the response; the
    complex data gives magnitude and phase.

    Parameters
    ----------
    path : str or Path
        A ``.csv``, ``.uff`` or ``.unv`` file.

    Returns
    -------
    Targets
        The checked targets; CSV keeps ``dpmi`` and the ``*_z`` / ``*_y`` responses.

    Raises
    ------
    HavSimError
        On a missing file, missing columns, NaN values, non-increasing frequencies or a
        UFF file without type-58 records.
    """
    path = Path(path)
    if not path.is_file():
        raise HavSimError(f"targets: {path} does not exist")
    if path.suffix.lower() == ".csv":
        return _read_csv_targets(path)
    if path.suffix.lower() in (".uff", ".unv"):
        return _read_uff_targets(path)
    raise HavSimError(f"targets: unknown file type {path.suffix!r}; allowed: .csv, .uff, .unv")


def _read_csv_targets(path: Path) -> Targets:
    """Targets from the ``hav-sim frf --csv`` layout (see :func:`read_targets`)."""
    text = validate.read_text(path, "targets", MAX_TARGET_BYTES)
    # count before parsing: 64 MiB of short rows would be millions of Python floats
    lines = text.count("\n")
    if lines > validate.MAX_TARGET_ROWS + 1:
        raise validate.fail(f"targets {path.name}", f"{lines} lines", f"at most {validate.MAX_TARGET_ROWS} rows")
    rows = list(csv.reader(io.StringIO(text, newline="")))
    if len(rows) < 2 or "frequency_hz" not in rows[0]:
        raise HavSimError(f"targets {path.name}: missing column frequency_hz (and <response>_magnitude columns)")
    header = rows[0]
    _check_columns(header, f"targets {path.name}")
    try:
        data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
    except ValueError:
        raise HavSimError(f"targets {path.name}: non-numeric value in the table") from None
    if data.shape[1] != len(header):
        raise HavSimError(f"targets {path.name}: rows and header have different numbers of columns")
    col = {h: data[:, i] for i, h in enumerate(header)}
    mags = {h[: -len("_magnitude")]: v for h, v in col.items() if h.endswith("_magnitude")}
    phases = {h[: -len("_phase_deg")]: v for h, v in col.items() if h.endswith("_phase_deg")}
    keep = {k: v for k, v in mags.items() if k == "dpmi" or k.endswith(("_z", "_y"))}
    return _check(
        Targets(col["frequency_hz"], keep, {k: v for k, v in phases.items() if k in keep}, str(path)),
        f"targets {path.name}",
    )


def _read_uff_targets(path: Path) -> Targets:
    """Targets from the type-58 records of a UFF file (see :func:`read_targets`)."""
    pyuff = validate.optional("pyuff", f"targets {path.name}: reading UFF")
    try:
        sets = pyuff.UFF(str(path)).read_sets()
    except Exception as exc:  # pyuff raises many types on a bad file
        raise HavSimError(f"targets {path.name}: cannot read UFF ({type(exc).__name__})") from None
    sets = [sets] if isinstance(sets, dict) else sets
    frf = [s for s in sets if s.get("type") == 58]
    if not frf:
        raise HavSimError(
            f"targets {path.name}: no type-58 (function) records; found types {sorted({s.get('type') for s in sets})}"
        )
    f = np.asarray(frf[0]["x"], dtype=float)
    mags, phases = {}, {}
    for s in frf:
        if np.asarray(s["x"]).shape != f.shape or not np.allclose(s["x"], f):
            raise HavSimError(f"targets {path.name}: records have different frequency axes")
        name = str(s.get("id1", "")).strip()
        z = np.asarray(s["data"], dtype=complex)
        mags[name], phases[name] = np.abs(z), np.degrees(np.angle(z))
    return _check(Targets(f, mags, phases, str(path)), f"targets {path.name}")
