"""Markdown report and JSON summary of one analysed log.

The input is the analysis result dict of :mod:`hav_sim.analysis` (JSON-serializable).
This module uses only the standard library: figures are drawn by :mod:`hav_sim.analysis.plots`
and passed in as paths, so a report (or the VPA table alone, for the CLI) can be
written where matplotlib is not wanted.

``summary.json`` is the machine-readable contract: exactly :data:`SUMMARY_KEYS`,
with ``null`` for what the result lacks, so consumers never test for a key.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any
from urllib.parse import quote

#: Substructures of Eq. 5.1 in anatomical order, hand to trunk (docs/explanation/models.md).
SUBSTRUCTURES = ("fingers", "palm", "hand_back", "wrist", "elbow", "shoulder", "trunk")

#: The keys of ``summary.json``, in the order written.
SUMMARY_KEYS = (
    "a_rms",
    "a_hw",
    "band_hz",
    "vpa_time_mw",
    "vpa_frequency_mw",
    "vpa_dpmi_mw",
    "frf",
    "warnings",
    "complete",
)

#: Further keys of a tri-axial result's summary.
TRIAXIAL_SUMMARY_KEYS = ("a_hv", "axes", "exposure")

#: Captions of the figures :func:`hav_sim.analysis.plots.make_figures` names; others use their name.
FIGURE_CAPTIONS = {
    "dpmi": "Driving-point mechanical impedance: estimate from the log, model and ISO 10068",
    "apparent_mass": "Apparent mass: estimate from the log and model",
    "transmissibility_linear": "Transmissibilities, linear scales",
    "transmissibility_log": "Transmissibilities, logarithmic scales",
    "coherence": "Coherence of the estimated frequency-response functions",
    "vpa_spectra": "VPA spectral density per substructure",
    "vpa_distribution": "VPA distribution: time vs frequency domain",
    "vpa_third_octave": "VPA per one-third-octave band",
    "excitation_psd": "Handle-acceleration PSD, unweighted and W_h-weighted",
    "acceleration_third_octave": "One-third-octave band handle acceleration",
}

_LOCATIONS = {"handle": "handle (gripped surface)", "b": "b (fixture base)", "h": "h (handle cap)"}

_DASH = "—"
#: An uncertainty the result states as null: not estimable (a deterministic excitation), not zero.
_NA = "n/a"


# --------------------------------------------------------------------------- helpers


def substructure_label(name: str) -> str:
    """Human-readable name of a substructure key (``"hand_back"`` -> ``"hand back"``).

    Parameters
    ----------
    name : str
        A substructure key.

    Returns
    -------
    str
        Its label.
    """
    return name.replace("_", " ")


def substructure_order(*tables: dict[str, Any] | None) -> list[str]:
    """Substructure keys present in any of ``tables``, canonical order first, ``total`` excluded.

    Parameters
    ----------
    *tables : dict or None
        Per-substructure dicts (e.g. ``vpa_time_mw``); ``None`` entries are ignored.

    Returns
    -------
    list of str
        :data:`SUBSTRUCTURES` that appear, then any other keys in first-seen order
        (a user model may declare its own substructures).
    """
    seen = [k for t in tables if t for k in t if k != "total"]
    extra = list(dict.fromkeys(k for k in seen if k not in SUBSTRUCTURES))
    return [k for k in SUBSTRUCTURES if k in seen] + extra


def _finite(value: Any) -> float | None:
    """``value`` as a float, or ``None`` when absent or not finite."""
    if value is None:
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def percent_difference(time_value: Any, frequency_value: Any) -> float | None:
    """Difference of the time-domain estimate from the frequency-domain value, in %.

    The frequency-domain value (the model under the logged PSD) is the reference, so
    the sign says whether the simulation absorbed more (+) or less (−) than predicted.

    Parameters
    ----------
    time_value, frequency_value : float or None
        The two estimates (any non-finite or non-numeric value counts as missing).

    Returns
    -------
    float or None
        ``100 (time − frequency) / frequency``; ``None`` when either is missing or the
        reference is zero.

    Examples
    --------
    >>> percent_difference(101.0, 100.0)
    1.0
    >>> percent_difference(1.0, 0.0) is None
    True
    """
    t, f = _finite(time_value), _finite(frequency_value)
    if t is None or f is None or f == 0.0:
        return None
    return 100.0 * (t - f) / f


def _fmt(value: Any, digits: int = 2) -> str:
    """Fixed-point number, with significant digits below 1 so small values keep precision."""
    v = _finite(value)
    if v is None:
        return _DASH
    return f"{v:.{digits}f}" if abs(v) >= 1.0 or v == 0.0 else f"{v:.{digits + 1}g}"


def _fmt_pct(value: float | None) -> str:
    return _DASH if value is None else f"{value:+.1f}".replace("-", "−")


def _cell(text: Any) -> str:
    """A Markdown table cell: a literal ``|`` or newline would split or end the row."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _range(pair: Any, unit: str) -> str:
    """``[a, b]`` as ``a–b unit``."""
    if not pair or len(pair) != 2:
        return _DASH
    lo, hi = _finite(pair[0]), _finite(pair[1])
    if lo is None or hi is None:
        return _DASH
    return f"{lo:g}–{hi:g} {unit}"


def _table(rows: list[tuple[str, str]]) -> list[str]:
    """Two-column key/value Markdown table."""
    lines = ["| | |", "|---|---|"]
    lines += [f"| {_cell(k)} | {_cell(v)} |" for k, v in rows]
    return lines


# --------------------------------------------------------------------------- VPA table


def _vpa_row(label: str, time_v: Any, sigma: Any, freq_v: Any) -> str:
    t = _fmt(time_v)
    s = _finite(sigma)
    if t != _DASH and sigma == _NA:
        t = f"{t} ± {_NA}"
    elif t != _DASH and s is not None:
        decimals = len(t.partition(".")[2])  # the uncertainty to the value's last digit
        t = f"{t} ± {s:.{decimals}f}"
    return f"| {_cell(label)} | {t} | {_fmt(freq_v)} | {_fmt_pct(percent_difference(time_v, freq_v))} |"


def vpa_table(result: dict[str, Any]) -> str:
    """Markdown table of the VPA per substructure: time domain, frequency domain, difference.

    Parameters
    ----------
    result : dict
        Analysis result; uses ``vpa_time_mw``, ``vpa_time_uncertainty_mw``,
        ``vpa_frequency_mw`` and ``vpa_dpmi_mw``, each optional.

    Returns
    -------
    str
        One row per substructure (time domain as ``value ± 1σ``), a bold ``total`` row,
        and a row for the total from the estimated DPMI (Eq. 1.3) compared with the
        frequency-domain total; no trailing newline. A one-line note when the result has
        no VPA values at all.
    """
    time = result.get("vpa_time_mw") or {}
    freq = result.get("vpa_frequency_mw") or {}
    dpmi_total = result.get("vpa_dpmi_mw")
    if not time and not freq and dpmi_total is None:
        return "_No VPA values in this result._"
    lines = ["| substructure | time domain (mW) | frequency domain (mW) | difference (%) |", "|---|---:|---:|---:|"]
    for name, row in _vpa_values(result):
        label = {"total": "**total**"}.get(name, substructure_label(name))
        lines.append(_vpa_row(label, *row))
    if dpmi_total is not None:
        lines.append(_vpa_row("total from estimated DPMI (Eq. 1.3)", dpmi_total, None, freq.get("total")))
    return "\n".join(lines)


def _vpa_values(result: dict[str, Any]) -> list[tuple[str, tuple[Any, Any, Any]]]:
    """(substructure, (time, sigma, frequency)) in canonical order, ``total`` last if present."""
    time = result.get("vpa_time_mw") or {}
    sigma = result.get("vpa_time_uncertainty_mw") or {}
    freq = result.get("vpa_frequency_mw") or {}
    names = substructure_order(time, freq) + (["total"] if "total" in time or "total" in freq else [])
    # A stated uncertainty table whose entry is null: not estimable, shown as n/a (0 would claim exactness).
    stated = isinstance(result.get("vpa_time_uncertainty_mw"), dict)

    def sigma_of(n: str) -> Any:
        return _NA if stated and n in time and sigma.get(n) is None else sigma.get(n)

    return [(n, (time.get(n), sigma_of(n), freq.get(n))) for n in names]


def vpa_text(result: dict[str, Any]) -> str:
    """The VPA per substructure as a plain-text table for the terminal (mW, same rows as :func:`vpa_table`).

    Parameters
    ----------
    result : dict
        An analysis result.

    Returns
    -------
    str
        The table, one row per substructure.

    Examples
    --------
    >>> print(vpa_text({"vpa_time_mw": {"palm": 2.0, "total": 2.0}, "vpa_frequency_mw": {"palm": 1.0, "total": 1.0}}))
    substructure    time (mW)  +-1 sigma frequency (mW)      diff
    palm                2.000          —          1.000   +100.0%
    total               2.000          —          1.000   +100.0%
    """
    lines = [f"{'substructure':<12} {'time (mW)':>12} {'+-1 sigma':>10} {'frequency (mW)':>14} {'diff':>9}"]
    for name, (t, s, f) in _vpa_values(result):
        pct = percent_difference(t, f)
        cells = [_fixed(t, 12), _fixed(s, 10), _fixed(f, 14), _DASH.rjust(9) if pct is None else f"{pct:+8.1f}%"]
        lines.append(f"{name:<12} " + " ".join(cells))
    return "\n".join(lines)


def _fixed(value: Any, width: int) -> str:
    if value == _NA:
        return _NA.rjust(width)
    v = _finite(value)
    return (_DASH if v is None else f"{v:.3f}").rjust(width)


# --------------------------------------------------------------------------- summary.json


def _json_safe(obj: Any) -> Any:
    """Copy of ``obj`` that strict JSON can hold.

    NaN and infinity become ``null`` (``json`` would write the invalid tokens ``NaN``
    and ``Infinity``); array-likes (numpy) become lists via ``tolist``, so a result
    built with numpy still serializes without importing numpy here.
    """
    if hasattr(obj, "tolist") and not isinstance(obj, (str, bytes)):
        obj = obj.tolist()
    if isinstance(obj, dict):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, (Path, os.PathLike)):
        return os.fspath(obj)
    return obj


def summary(result: dict[str, Any]) -> dict[str, Any]:
    """The JSON contract subset of ``result``: exactly :data:`SUMMARY_KEYS`.

    Missing entries are ``None``, except ``warnings`` (``[]``).

    Parameters
    ----------
    result : dict
        An analysis result.

    Returns
    -------
    dict
        JSON-safe (non-finite numbers as None, paths as strings).
    """
    out = {key: result.get(key) for key in SUMMARY_KEYS}
    out["warnings"] = list(result.get("warnings") or [])
    if "axes" in result:  # a tri-axial log: a_hw per axis, and the vector total, axes and A(8) besides
        out.update({key: result[key] for key in TRIAXIAL_SUMMARY_KEYS if key in result})
    return _json_safe(out)


def write_summary(result: dict[str, Any], outdir: Path) -> Path:
    """Write ``outdir/summary.json`` (see :func:`summary`) and return its path.

    Parameters
    ----------
    result : dict
        An analysis result.
    outdir : Path
        Output folder (created if needed).

    Returns
    -------
    Path
        ``outdir/summary.json``.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    path = outdir / "summary.json"
    path.write_text(json.dumps(summary(result), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return path


# --------------------------------------------------------------------------- report.md


def _completeness_lines(result: dict[str, Any]) -> list[str]:
    """The visible warning for a truncated or stopped log, and the analysis warnings."""
    lines = []
    if result.get("complete") is False:
        lines += [
            "> **⚠ WARNING: incomplete log.** The run stopped or the file is truncated; "
            "every value below comes from the recorded part only.",
            "",
        ]
    warnings = result.get("warnings") or []
    if warnings:
        lines += ["## Warnings", ""] + [f"- ⚠ {w}" for w in warnings] + [""]
    return lines


def _setup_rows(result: dict[str, Any]) -> list[tuple[str, str]]:
    complete = {True: "yes", False: "**no**"}.get(result.get("complete"), "not stated")
    location = result.get("location")
    window = result.get("window_s")
    resolution = _finite(result.get("resolution_hz"))
    rows = [
        ("scenario", result.get("scenario") or _DASH),
        ("parameter set", result.get("parameters") or _DASH),
        ("log", f"`{result['log']}`" if result.get("log") else _DASH),
        ("log complete", complete),
        ("analysis band", _range(result.get("band_hz"), "Hz")),
        ("analysis window", _range(window, "s")),
        ("frequency resolution", f"{resolution:g} Hz" if resolution is not None else _DASH),
        ("response location", _LOCATIONS.get(location, location) if location else _DASH),
    ]
    how = (result.get("frf") or {}).get("estimator")
    if isinstance(how, dict):
        rows.append(("FRF estimator", f"{how.get('method', _DASH)}: {how.get('description', '')}".rstrip(": ")))
    return rows


def _excitation_lines(result: dict[str, Any]) -> list[str]:
    rows = [
        ("a_rms (unweighted)", f"{_fmt(result.get('a_rms'))} m/s²"),
        ("a_hw (ISO 5349-1 W_h)", f"{_fmt(result.get('a_hw'))} m/s²"),
    ]
    if "a_hv" in result:  # tri-axial: per axis, and the vector sums
        rows = [("a_rms, vector sum of the axes", f"{_fmt(result.get('a_rms'))} m/s²")]
        rows += [(f"a_hw{a}, {a}_h axis (W_h)", f"{_fmt(v)} m/s²") for a, v in (result.get("a_hw") or {}).items()]
        rows.append(("a_hv = √(a_hwx² + a_hwy² + a_hwz²) (ISO 5349-1)", f"{_fmt(result.get('a_hv'))} m/s²"))
    lines = ["## Excitation", ""] + _table(rows) + [""]
    exposure = result.get("exposure")
    if exposure:
        rows = [
            ("daily exposure", f"{_fmt(exposure.get('hours'))} h"),
            ("A(8)", f"{_fmt(exposure.get('a8_m_s2'))} m/s²"),
            ("verdict", exposure.get("verdict") or _DASH),
        ]
        lines += ["### Daily exposure (ISO 5349-1)", ""] + _table(rows) + [""]
    return lines


def _vpa_lines(result: dict[str, Any]) -> list[str]:
    return [
        "## Vibration power absorption",
        "",
        vpa_table(result),
        "",
        "Time domain: dissipated power of the logged damper velocities (± the 1σ statistical "
        "uncertainty of the estimate; n/a where it cannot be estimated, e.g. a deterministic "
        "excitation). Frequency domain: the model under the logged PSD "
        "(Eq. 5.1). Difference = (time − frequency) / frequency.",
        "",
    ]


def _figure_lines(figures: dict[str, Path] | None, outdir: Path) -> list[str]:
    """Embedded figures; links relative to the report so the folder can be moved."""
    if not figures:
        return []
    lines = ["## Figures", ""]
    for name, path in figures.items():
        rel = Path(os.path.relpath(Path(path).resolve(), outdir.resolve())).as_posix()
        axis, _, base = name.partition("_")  # a tri-axial log's per-axis figures: x_dpmi, ...
        if len(axis) == 1 and base in FIGURE_CAPTIONS:
            caption = f"{axis}_h axis: {FIGURE_CAPTIONS[base]}"
        else:
            caption = FIGURE_CAPTIONS.get(name, name.replace("_", " "))
        lines += [f"### {caption}", "", f"![{caption}]({quote(rel)})", ""]
    return lines


def report_markdown(result: dict[str, Any], outdir: Path, figures: dict[str, Path] | None = None) -> str:
    """Text of ``report.md`` (see :func:`write_report`).

    Parameters
    ----------
    result : dict
        An analysis result.
    outdir : Path
        The folder the report goes in (figure links are relative to it).
    figures : dict, optional
        Figure name -> file, as :func:`hav_sim.analysis.plots.make_figures` returns.

    Returns
    -------
    str
        The Markdown text.
    """
    title = result.get("scenario") or "unnamed scenario"
    lines = [f"# hav-sim report: {title}", ""]
    lines += _completeness_lines(result)
    lines += ["## Run and analysis", ""] + _table(_setup_rows(result)) + [""]
    lines += _excitation_lines(result)
    lines += _vpa_lines(result)
    for axis, r in (result.get("axes") or {}).items():
        lines += [f"### {axis}_h axis: {r.get('model', '')}", "", vpa_table(r), ""]
    lines += _figure_lines(figures, Path(outdir))
    return "\n".join(lines).rstrip("\n") + "\n"


def write_report(result: dict[str, Any], outdir: Path, figures: dict[str, Path] | None = None) -> Path:
    """Write ``outdir/report.md`` and ``outdir/summary.json``.

    Parameters
    ----------
    result : dict
        Analysis result of :mod:`hav_sim.analysis`.
    outdir : Path
        Output folder, created if needed.
    figures : dict of str to Path, optional
        Figure name -> file, as returned by :func:`hav_sim.analysis.plots.make_figures`; embedded
        in this order with links relative to ``outdir``.

    Returns
    -------
    Path
        The path of ``report.md``.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    path = outdir / "report.md"
    path.write_text(report_markdown(result, outdir, figures), encoding="utf-8")
    write_summary(result, outdir)
    return path
