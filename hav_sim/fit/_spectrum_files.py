"""Identified spectra as TOML files: the document, its reader, and the shipped spectra."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import tomli_w

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.fit._identified import Identified
from hav_sim.fit._spectrum_basis import basis
from hav_sim.fit._spectrum_targets import Targets, check_targets, target
from hav_sim.io import files, outputs
from hav_sim.model import registry

SOURCE = "Adewusi 2009, Ph.D. thesis, Concordia University"
TOOL = "BOSCH 11313 EVS electro-pneumatic chipping hammer"
SPECTRA_FOLDER = ("chipping_hammer", "spectra")


def document(s: Identified, command: str, date: str, version: str) -> dict:
    """The TOML document of an identified spectrum, with its provenance.

    Parameters
    ----------
    s : Identified
        The spectrum.
    command : str
        The command that regenerates it (recorded).
    date : str
        Date of the identification.
    version : str
        hav-sim version.

    Returns
    -------
    dict
        Tables ``source``, ``condition``, ``inputs``, ``model``, ``method``, ``result``,
        ``residuals``, ``provenance``, ``lines`` and ``floor``, ready for ``tomli_w``.
    """
    t = s.targets
    return {
        "source": {
            "document": SOURCE,
            "tables": t.source,
            "tool": TOOL,
            "note": "identified from published overall values; the measured spectra are not published as data",
        },
        "condition": {"name": s.name, "blow_rate_hz": s.blow_rate_hz, "push_n": t.push_n},
        "inputs": {
            "a_rms_m_s2": t.a_rms,
            "a_hw_m_s2": t.a_hw,
            "band_hz": list(s.band_hz),
            "vpa_mw": dict(t.vpa_mw),
        },
        "model": {"hand_arm": s.model.get("hand_arm"), "parameters": s.model.get("parameters", {})},
        "method": s.method,
        "result": {"a_rms_m_s2": s.a_rms, "a_hw_m_s2": s.a_hw, "vpa_mw": dict(s.vpa_mw)},
        "residuals": {k: {kk: vv for kk, vv in v.items() if vv is not None} for k, v in s.residuals().items()},
        "provenance": {"date": date, "hav_sim_version": version, "command": command},
        "lines": {"frequency_hz": s.line_hz.tolist(), "rms_m_s2": np.sqrt(s.line_ms).tolist()},
        "floor": {
            "centre_hz": s.band_centre_hz.tolist(),
            "lo_hz": s.band_lo_hz.tolist(),
            "hi_hz": s.band_hi_hz.tolist(),
            "psd_m2_s4_hz": s.floor_psd.tolist(),
        },
    }


def _array(doc: dict, table: str, key: str, where: str, size: int | None = None) -> np.ndarray:
    values = doc.get(table, {}).get(key) if isinstance(doc.get(table), dict) else None
    ok = isinstance(values, list) and all(validate.is_real(v) and math.isfinite(v) and v >= 0 for v in values)
    if not ok or (size is not None and len(values) != size):
        what = f"{size} " if size is not None else ""
        raise HavSimError(f"{where}: [{table}].{key} must be a list of {what}finite numbers >= 0")
    return np.array(values, dtype=float)


def from_document(doc: dict, where: str) -> Identified:
    """An :class:`Identified` from its TOML document (:func:`document`).

    Parameters
    ----------
    doc : dict
        The document, as read from TOML.
    where : str
        Where it comes from (the file name), prefixed to every message.

    Returns
    -------
    Identified
        The spectrum with its targets, VPA and record.

    Raises
    ------
    HavSimError
        A missing or malformed entry, bad targets, or lines that are not the multiples
        of half the blow rate in the band.
    """
    try:
        cond, inputs = doc["condition"], doc["inputs"]
        t = Targets(
            validate.name(f"{where}: condition.name", cond["name"]),
            cond["blow_rate_hz"],
            inputs["a_rms_m_s2"],
            inputs["a_hw_m_s2"],
            dict(inputs["vpa_mw"]),
            tuple(inputs["band_hz"]),
            doc["source"]["tables"],
            cond.get("push_n"),
        )
        check_targets(t)
        vpa_mw = {k: float(v) for k, v in doc["result"]["vpa_mw"].items()}
    except (KeyError, TypeError, ValueError) as exc:
        raise HavSimError(f"{where}: missing or malformed entry {exc} (allowed: a file written by hav-sim)") from None
    lines = _array(doc, "lines", "frequency_hz", where)
    b = basis(t.blow_rate_hz, t.band_hz)
    if lines.size != b.line_hz.size or not np.allclose(lines, b.line_hz, rtol=1e-12):
        raise HavSimError(f"{where}: [lines].frequency_hz are not the multiples of blow_rate_hz / 2 in band_hz")
    return Identified(
        name=t.name,
        blow_rate_hz=t.blow_rate_hz,
        band_hz=t.band_hz,
        line_hz=b.line_hz,
        line_ms=_array(doc, "lines", "rms_m_s2", where, b.line_hz.size) ** 2,
        band_lo_hz=b.band_lo_hz,
        band_hi_hz=b.band_hi_hz,
        band_centre_hz=b.band_centre_hz,
        floor_psd=_array(doc, "floor", "psd_m2_s4_hz", where, b.band_lo_hz.size),
        targets=t,
        vpa_mw=vpa_mw,
        model=dict(doc.get("model", {})),
        method=dict(doc.get("method", {})),
        provenance=dict(doc.get("provenance", {})),
    )


def load(path: str | Path) -> Identified:
    """An identified spectrum from its TOML file.

    Parameters
    ----------
    path : str or Path
        A file written by :func:`write`.

    Returns
    -------
    Identified
        The spectrum.

    Raises
    ------
    HavSimError
        An unreadable file or a malformed document (:func:`from_document`).
    """
    doc, _ = files.read_toml(path, "spectrum file")
    return from_document(doc, Path(path).name)


def spectra_dir() -> Path:
    """Folder of the shipped identified spectra (``models_mjcf/chipping_hammer/spectra``).

    Returns
    -------
    Path
        The folder inside the models folder (:func:`hav_sim.model.registry.models_dir`).
    """
    return registry.models_dir().joinpath(*SPECTRA_FOLDER)


def load_identified(condition: str) -> Identified:
    """The shipped identified spectrum of a published condition (:data:`CONDITIONS`).

    Parameters
    ----------
    condition : str
        One of :data:`CONDITIONS`.

    Returns
    -------
    Identified
        The spectrum read from ``<condition>.toml`` in :func:`spectra_dir`.

    Raises
    ------
    HavSimError
        An unknown condition (the message lists them) or an unreadable file.

    Examples
    --------
    >>> s = load_identified("high_speed_78N")
    >>> round(s.a_rms, 1), round(s.a_hw, 2)
    (41.3, 8.86)
    """
    target(condition)
    return load(spectra_dir() / f"{condition}.toml")


def write(s: Identified, path: str | Path, force: bool, command: str, date: str, version: str) -> Path:
    """Write an identified spectrum's TOML file atomically (never over a file without ``force``).

    Parameters
    ----------
    s : Identified
        The spectrum.
    path : str or Path
        The file to write.
    force : bool
        Replace an existing file.
    command, date, version : str
        Provenance, as :func:`document`; ``command`` also heads the file as a comment.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    HavSimError
        An existing file without ``force``, or a path that cannot be written.
    """
    header = f"# Handle-acceleration spectrum identified by hav-sim ({s.name}); regenerate with:\n#   {command}\n"
    return outputs.write_text(path, header + tomli_w.dumps(document(s, command, date, version)), force, "spectrum")
