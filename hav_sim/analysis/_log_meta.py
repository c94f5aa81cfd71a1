"""What an analysis reads from a hav-sim log besides its samples: the analysis window, the
metadata (checked, as hav-sim run wrote it), the model rebuilt from the log's own scenario, and
the pieces every result shares (its header, the exposure, the domain check).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from hav_sim import validate
from hav_sim.analysis.report import SUBSTRUCTURES
from hav_sim.errors import HavSimError
from hav_sim.io import mcap_log
from hav_sim.spectral import weighting

SUBSTRUCTURE_ORDER = SUBSTRUCTURES  # one list, anatomical order (report.SUBSTRUCTURES)
RANDOM_KINDS = ("random", "psd_table")


def _need(log: mcap_log.Log, names, what: str) -> None:
    missing = [n for n in names if n not in log.channels]
    if missing:
        raise HavSimError(f"log: channel {missing[0]!r} is missing; {what} needs it")


def _log_warnings(log: mcap_log.Log) -> list[str]:
    """The warnings an analysis starts with: the log's own, and whether it is incomplete."""
    warnings = list(log.warnings)
    if not log.complete:
        warnings.append("the log is incomplete (interrupted or truncated); analysed up to its last complete chunk")
    return warnings


def _window(log: mcap_log.Log, settle_s: float) -> np.ndarray:
    t = log.time_s["drive_acc_z"]
    sel = t >= settle_s - 0.5 / log.sample_rate_hz
    if sel.sum() < 64:
        raise HavSimError(
            f"log: only {int(sel.sum())} samples after the settle time {settle_s:g} s; nothing to analyse"
        )
    return sel


def _model(run: dict, warnings: list[str], attachments: dict[str, bytes] | None = None):
    """The assembly the log was made with, rebuilt from its own scenario text.

    The metadata is only a description of the run; the attached ``model.xml`` is the
    model that made the data. If the two do not linearize alike, the frequency-domain
    results would describe another model, so they are left out, with a warning.
    """
    from hav_sim import scenario  # the simulation stack, only when a model is needed
    from hav_sim.runner import pipeline

    import warnings as _warnings

    path = Path(run["scenario_path"]) if run.get("scenario_path") else None
    try:
        with _warnings.catch_warnings():
            # an older log's scenario may name log.preview_rate_hz: a note for whoever runs it, not its reader
            _warnings.filterwarnings("ignore", message=r"log\.preview_rate_hz is no longer used")
            scn = scenario.parse(run["scenario_toml"], path if path and path.exists() else None)
        asm = pipeline.analysis_assembly(scn)
    except (HavSimError, KeyError) as exc:
        warnings.append(f"the model could not be rebuilt from the log ({exc}); model results are left out")
        return None
    mismatch = _attached_model_mismatch(asm, (attachments or {}).get("model.xml"), scn.model.drive)
    if mismatch:
        warnings.append(
            f"the log's metadata does not describe the model that made its data ({mismatch}); "
            "model results are left out"
        )
        return None
    return asm


def _attached_model_mismatch(asm, xml: bytes | None, drive: str) -> str:
    """Why the attached model.xml and the rebuilt assembly differ ('' if they agree or cannot be compared)."""
    import mujoco

    from hav_sim.model import linear

    if xml is None or drive == "tool":  # a tool log attaches the coupled model, not the hand-arm alone
        return ""
    try:
        attached = mujoco.MjModel.from_xml_string(xml.decode())
        a, b = linear.linearize(attached, asm.driven), linear.linearize(asm.model, asm.driven)
    except (ValueError, HavSimError, UnicodeDecodeError) as exc:
        return f"the attached model.xml does not compile: {' '.join(str(exc).split())[:80]}"
    for name, x, y in (("M", a.M, b.M), ("C", a.C, b.C), ("K", a.K, b.K)):
        # model.xml is written with 6 significant digits
        if x.shape != y.shape or np.max(np.abs(x - y)) > 1e-4 * max(np.max(np.abs(y)), 1e-300):
            return f"its {name} matrix differs from the attached model.xml's"
    return ""


def _meta_json(table: dict, key: str, default: str):
    """A JSON value of the log's metadata; a damaged one is bad input, not a crash."""
    try:
        return json.loads(table.get(key, default))
    except (json.JSONDecodeError, TypeError):
        raise HavSimError(
            f"log metadata: {key}: got {validate.show(table.get(key))} "
            "(allowed: the JSON that hav-sim run wrote; the log was edited or damaged)"
        ) from None


def _meta_float(table: dict, key: str, default: str) -> float:
    """A number of the log's metadata, finite."""
    try:
        value = float(table.get(key, default))
    except (TypeError, ValueError):
        value = table.get(key)
    return validate.finite(f"log metadata: {key}", value, "a finite number, as hav-sim run wrote it")


def _finite_samples(log, path) -> None:
    """Refuse a log with NaN or infinite samples: every metric of it would be NaN."""
    for name, x in log.channels.items():
        bad = ~np.isfinite(x)
        if bad.any():
            t = log.time_s[name][int(np.argmax(bad))]
            raise HavSimError(
                f"log {path}: channel {name} has {int(bad.sum())} NaN or infinite samples (first "
                f"at t = {t:g} s) (allowed: finite samples only; the log was damaged or edited)"
            )


def _substructures(run: dict) -> dict[str, list[str]]:
    subs = _meta_json(run, "substructures", "{}")
    lists = isinstance(subs, dict) and all(isinstance(v, list) for v in subs.values())
    if not lists or not all(isinstance(t, str) for v in subs.values() for t in v):
        raise validate.fail(
            "log metadata: substructures",
            run.get("substructures"),
            "a JSON object of tendon-name lists, as hav-sim run wrote it; the log was edited or damaged",
        )
    ordered = {k: subs[k] for k in SUBSTRUCTURE_ORDER if k in subs}
    ordered.update({k: v for k, v in subs.items() if k not in ordered})
    return ordered


def _by_substructure(values: dict[str, np.ndarray], subs: dict[str, list[str]]) -> dict[str, np.ndarray]:
    out = {name: sum(values[t] for t in tendons) for name, tendons in subs.items()}
    out["total"] = sum(out.values())
    return out


def _mw(d: dict) -> dict[str, float]:
    return {k: 1e3 * float(v) for k, v in d.items()}


def _run_header(path: str, run: dict, log: mcap_log.Log, warnings: list[str]) -> dict:
    """What every analysis result starts with: the log, its scenario and parameter sets, warnings."""
    return {
        "log": path,
        "scenario": run.get("scenario_name", ""),
        "complete": log.complete,
        "warnings": warnings,
        "parameters": "; ".join(
            f"{role}: {Path(v['file']).name} ({v['source'].get('table', '')})"
            for role, v in _meta_json(run, "parameters", "{}").items()
        ),
    }


def _exposure(a_hv: float, hours: float, note: str) -> dict:
    """Daily exposure A(8) of one task (ISO 5349-1) and the 2002/44/EC verdict."""
    a8 = weighting.daily_exposure([(a_hv, hours)])
    return {"hours": hours, "a_hv_m_s2": a_hv, "a8_m_s2": a8, "verdict": weighting.eu_verdict(a8), "note": note}


#: Time- and frequency-domain VPA of one log differ by more than this (%) only when the run
#: is not the steady, linear response of the logged model to its logged handle motion: in a
#: settled run they agree to 1e-5 (periodic excitation) or about 1 % (tools, records).
DOMAIN_TOLERANCE_PCT = 5.0


def _check_domains(total_pct: float, warnings: list[str]) -> None:
    if abs(total_pct) > DOMAIN_TOLERANCE_PCT:
        warnings.append(
            f"time- and frequency-domain VPA differ by {total_pct:+.1f} % (more than {DOMAIN_TOLERANCE_PCT:g} %): "
            "the run is not the steady response of its model (not settled, diverging, or a timestep too "
            "coarse for it); do not trust its VPA"
        )


def _dampers(run: dict, tendons: list[str]) -> dict[str, float]:
    """The damping coefficient of every tendon a VPA sums: finite and >= 0 (an edited log may hold NaN)."""
    dampers = _meta_json(run, "dampers", "{}")
    out = {}
    for t in tendons:
        c = dampers.get(t) if isinstance(dampers, dict) else None
        if not validate.is_real(c) or not math.isfinite(c) or c < 0:
            raise validate.fail(
                f"log metadata: dampers: {t}",
                c,
                "a finite damping coefficient >= 0 for every tendon of the substructures, as hav-sim run wrote it; "
                "the log was edited or damaged",
            )
        out[t] = float(c)
    return out


def _dampers_vs_model(xml: bytes | None, dampers: dict[str, float], warnings: list[str]) -> None:
    """Warn when the dampers metadata is not the attached model.xml's tendon damping.

    The time-domain VPA weighs the logged velocities by the metadata's coefficients; the
    model that made the data holds its own. An edited value would move the VPA unnamed.
    """
    import mujoco

    try:
        attached = mujoco.MjModel.from_xml_string(xml.decode()) if xml is not None else None
    except (ValueError, UnicodeDecodeError):
        return  # _model says that the attached model does not compile
    for t, c in dampers.items() if attached is not None else ():
        i = mujoco.mj_name2id(attached, mujoco.mjtObj.mjOBJ_TENDON, t)
        own = float(attached.tendon_damping[i]) if i >= 0 else c
        if not abs(own - c) <= 1e-4 * abs(own):  # model.xml is written with 6 significant digits
            warnings.append(
                f"the log's dampers metadata gives {t} c = {c:g}, its attached model.xml {own:g}: the time-domain "
                "VPA uses the metadata's (the log was edited or damaged)"
            )
            return


def _uncertainty(per_sub: dict[str, np.ndarray], in_band: np.ndarray, random: bool) -> dict:
    """The 1-sigma of each band sum (mW); None (JSON null) where it cannot be estimated.

    Each line of a Gaussian random signal carries an exponentially distributed power
    (std = mean), so the ensemble standard deviation of a band sum is sqrt(sum p_k^2). A
    deterministic excitation (sine, multisine, a tool) has no ensemble to scatter over:
    its uncertainty is not estimated by this, and 0 would claim an exactness nobody checked.
    """
    if not random:
        return dict.fromkeys(per_sub)
    return _mw({k: np.sqrt((v[in_band] ** 2).sum()) for k, v in per_sub.items()})
