"""Populations of hand-arm models: draw the variants of a spec, evaluate them in batches, summarise.

:func:`run` turns a :class:`PopulationSpec` into variants and
their responses:

1. **Parameters.** For a model with force tables (Tables 4.10-4.13) each variant's grip and
   push are drawn and clamped to the tabulated span, and its parameters follow
   :func:`hav_sim.model.params.at_force` there (the same separable log-linear interpolation,
   vectorized). Every mass is scaled by body mass / 72.2 kg, the mean subject of Table 4.1
   (Adewusi 2009, whose segment masses are fixed fractions of body mass: hand 0.65 %,
   forearm 1.9 %, upper arm 3.3 %, trunk 45.5 %); with a hand mass, the hand's masses
   (Table 4.1: M_h = m_f + m_tf + m_p + m_tp) by hand mass / 0.469 kg instead. Each parameter is
   then multiplied by a log-normal factor exp(sigma z) of median 1, sigma^2 = ln(1 + cv^2).
2. **Checks.** A variant that is not finite, not positive or not stable is rejected and counted
   (:func:`hav_sim.frequency.population.accepted`).
3. **Evaluation.** The accepted variants, in chunks, through the batch kernel
   (:func:`hav_sim.frequency.population.evaluate`): one process (threads over chunks) or Dask.
   Each variant's result does not depend on its chunk, so both give the same numbers.
4. **Summary.** Percentiles 5/25/50/75/95 per line of |DPMI|, |apparent mass| and each |transmissibility|,
   of the VPA per substructure, and of |DPMI| at the ISO 10068:2012 bands of the model's axis,
   with the share of the population inside the ISO range in each band.
"""

from __future__ import annotations

import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.fit import iso10068
from hav_sim.io import outputs
from hav_sim.frequency import population as batch
from hav_sim.model import assembly, params, registry
from hav_sim.studies._population_spec import MAX_VARIANTS, PopulationSpec, for_model, from_dict
from hav_sim.studies._population_spec import load as load_spec

__all__ = [
    "MAX_VARIANTS",
    "PopulationSpec",
    "for_model",
    "from_dict",
    "load_spec",
    "spec_of",
    "PERCENTILES",
    "HAND_MASSES",
    "EXECUTORS",
    "DEFAULT_CHUNK",
    "Prepared",
    "prepare",
    "draw",
    "line_mean_square",
    "run",
    "document",
    "variant_parameters",
    "save_variants",
]

PERCENTILES = (5, 25, 50, 75, 95)
#: The hand's masses in Table 4.1's relation M_h = m_f + m_tf + m_p + m_tp.
HAND_MASSES = ("m_f", "m_tf", "m_p", "m_tp")
EXECUTORS = ("local", "dask")
#: The most variants per chunk when none is given (about 30 MB of responses each on 99 lines);
#: fewer to give every worker the same number of chunks.
DEFAULT_CHUNK = 2000
_MAPS: dict = {}


@dataclass(frozen=True)
class Prepared:
    """What a spec needs before drawing: the parameter map, the force table and the lines.

    Attributes
    ----------
    spec : PopulationSpec
    pm : hav_sim.frequency.population.ParameterMap
    table : hav_sim.model.params.ForceTable or None
    frequency_hz : ndarray
        The lines, Hz.
    mean_square : ndarray
        Mean-square handle acceleration each line carries, (m/s^2)^2.
    excitation : dict
        What the excitation is, for the report.
    iso : hav_sim.fit.iso10068.Reference or None
        The ISO 10068:2012 values of the model's axis (None: no driving point there).
    anthropometry : dict
        Table 4.1's body mass and hand mass, kg.
    setup_s : float
        Wall time of the preparation, s.
    """

    spec: PopulationSpec
    pm: batch.ParameterMap
    table: params.ForceTable | None
    frequency_hz: np.ndarray
    mean_square: np.ndarray
    excitation: dict
    iso: iso10068.Reference | None
    anthropometry: dict
    setup_s: float


def spec_of(spec: Any, n: int | None = None, seed: int | None = None):
    """A population spec from a spec file, a spec table or a model name, with ``n`` and ``seed`` overriding.

    Parameters
    ----------
    spec : str, path or dict
        A spec file (``.toml``), a spec as a dict, or a hand-arm model name or MJCF path (then the
        population made from the model alone, :func:`for_model`).
    n, seed : int, optional
        Variants and seed, replacing the spec's.

    Returns
    -------
    PopulationSpec

    Raises
    ------
    HavSimError
        For an unreadable or invalid spec, or a bad ``n`` or ``seed``.
    """
    if isinstance(spec, dict):
        out = from_dict(spec)
    else:
        text = str(validate.path_argument("spec", spec))
        if text.endswith(".toml"):
            out = load_spec(text)
        else:
            tables = params.force_table(text) is not None
            out = for_model(text, 1000, 1, force_tables=tables)
    if n is not None:
        out = replace(out, n=validate.count("n", n, 1, MAX_VARIANTS))
    if seed is not None:
        out = replace(out, seed=validate.seed(seed))
    return out


def _base_set(spec: PopulationSpec) -> tuple[params.ParameterSet, params.ForceTable | None]:
    table = params.force_table(spec.model, spec.basis)
    if table is None:
        for key in ("grip_n", "push_n"):
            if key in spec.drawn:
                raise validate.fail(
                    key, spec.drawn[key].kind, f"no {key}: model {spec.model} has no parameter sets over hand force"
                )
        path = registry.model_file(spec.model)
        base = params.select(registry.params_dir(path), path.stem, spec.basis)
        if base is None:
            raise HavSimError(f"model: {spec.model} has no parameter set (a population varies one)")
        return base, None
    return table.reference, table


def prepare(spec: PopulationSpec) -> Prepared:
    """Build the parameter map, the lines and the excitation of a spec (no variant yet).

    Parameters
    ----------
    spec : PopulationSpec
        A checked spec.

    Returns
    -------
    Prepared

    Raises
    ------
    HavSimError
        For a model that is not a handle-driven hand-arm model with parameters, a spread
        naming an unknown parameter, a hand mass for a model without the hand's masses, or
        a bad excitation.
    """
    t0 = time.perf_counter()
    if spec.model in registry.HOLDER_MODELS + registry.TOOL_MODELS:
        raise validate.fail(
            "model", spec.model, f"a hand-arm model: {', '.join(registry.HAND_ARM_MODELS)} or an MJCF path"
        )
    base, table = _base_set(spec)
    key = (str(registry.model_file(spec.model)), str(base.path), tuple(base.si().items()))
    if key not in _MAPS:  # one map per model and set in a process: building it compiles the model p + 2 times
        _MAPS.clear()
        _MAPS[key] = batch.parameter_map(spec.model, base)
    pm = _MAPS[key]
    for k in spec.spread:
        if k not in pm.symbols:
            raise validate.fail(f"spread.{k}", k, f"default_cv or a parameter of {pm.model}: {', '.join(pm.symbols)}")
    if "hand_mass_kg" in spec.drawn and not set(HAND_MASSES) <= set(pm.symbols):
        raise validate.fail(
            "hand_mass_kg",
            spec.drawn["hand_mass_kg"].kind,
            f"no hand mass: model {pm.model} lacks Table 4.1's hand masses {', '.join(HAND_MASSES)}",
        )
    freqs = np.linspace(*spec.band_hz, spec.points)
    ms, exc = line_mean_square(spec, freqs)
    ann = assembly.handle_driven(spec.model, base).annotations
    try:
        iso = iso10068.reference(iso10068.check_axis(pm.model, ann, None))
    except HavSimError:
        iso = None
    anth = params.load(registry.anthropometry_file()).si()
    return Prepared(
        spec,
        pm,
        table,
        freqs,
        ms,
        exc,
        iso,
        {"body_mass_kg": anth["body_mass"], "hand_mass_kg": anth["M_h"]},
        time.perf_counter() - t0,
    )


def line_mean_square(spec: PopulationSpec, freqs_hz: np.ndarray) -> tuple[np.ndarray, dict]:
    """The mean-square handle acceleration each line carries, from the spec's excitation.

    A PSD G(f) gives G(f_k) times the line's share of the band (the trapezoidal rule: the
    spacing, half of it at the two edges). A line spectrum (a shaker scenario's prescribed
    acceleration, a tool preset's spectrum) gives each line the mean square |A|^2 / 2 of the
    excitation's components within half a spacing of it (inside the band): the band power is
    kept, and the VPA is exact where the response changes little across a spacing.

    Parameters
    ----------
    spec : PopulationSpec
        The spec (its ``excitation``).
    freqs_hz : ndarray
        The lines, equally spaced, Hz.

    Returns
    -------
    mean_square : ndarray
        (m/s^2)^2 per line.
    description : dict
        The excitation and its r.m.s. acceleration over the lines, m/s^2.
    """
    step = freqs_hz[1] - freqs_hz[0]
    share = np.full(freqs_hz.size, step)
    share[[0, -1]] = step / 2
    exc = spec.excitation
    if "psd" in exc:
        ms, what = exc["psd"] * share, {"kind": "psd", "psd": exc["psd"], "unit": "(m/s^2)^2/Hz"}
    elif "psd_table" in exc:
        rows = np.asarray(exc["psd_table"])
        inside = (freqs_hz >= rows[0, 0]) & (freqs_hz <= rows[-1, 0])
        g = np.where(inside, np.exp(np.interp(np.log(freqs_hz), np.log(rows[:, 0]), np.log(rows[:, 1]))), 0.0)
        ms, what = g * share, {"kind": "psd_table", "rows": len(rows), "unit": "(m/s^2)^2/Hz"}
    else:
        f, x, what = _line_spectrum(spec)
        edges = np.concatenate([[freqs_hz[0]], freqs_hz[:-1] + step / 2, [freqs_hz[-1]]])
        ms, _ = np.histogram(f, bins=edges, weights=np.abs(x) ** 2 / 2)
    what["a_rms_m_s2"] = float(math.sqrt(ms.sum()))
    return ms, what


def _line_spectrum(spec: PopulationSpec) -> tuple[np.ndarray, np.ndarray, dict]:
    """The handle-acceleration lines of a scenario or a tool preset."""
    from hav_sim.excitation import signals  # above frequency, below studies; only line excitations need it

    exc = spec.excitation
    if "tool" in exc:
        e = signals.from_config({"type": "tool", "preset": exc["tool"]}, 8.0, spec.seed)
        return e.frequencies_hz, e.phasors, {"kind": "tool", "preset": exc["tool"]}
    from hav_sim import scenario
    from hav_sim.runner import pipeline

    scn = scenario.load(scenario.shipped.resolve(exc["scenario"]))
    if scn.model.axes or scn.model.drive != "handle":
        raise validate.fail("excitation.scenario", exc["scenario"], "a handle-driven one-axis scenario")
    e = pipeline.build(scn).excitation
    return e.frequencies_hz, e.phasors, {"kind": "scenario", "scenario": scn.name}


def draw(prep: Prepared) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Every variant's parameter values, in :attr:`ParameterMap.symbols` order.

    Draws, in this order from ``numpy.random.default_rng(seed)``: grip, push, body mass,
    hand mass (each only when the spec gives it), then one standard normal per variant and
    parameter for the spreads.

    Parameters
    ----------
    prep : Prepared
        From :func:`prepare`.

    Returns
    -------
    values : ndarray, shape (n, p)
        SI values.
    drawn : dict
        ``grip_n``, ``push_n`` (after clamping), ``body_mass_kg``, ``hand_mass_kg``: (n,) each, as used.
    """
    spec, pm = prep.spec, prep.pm
    rng = np.random.default_rng(spec.seed)
    drawn = {k: d.draw(rng, spec.n) for k, d in spec.drawn.items()}
    # nominal x exp(offset): a variant at the reference forces keeps the nominal values exactly
    offsets = 0.0 if prep.table is None else _force_offsets(prep.table, pm.symbols, drawn, spec.n)
    values = pm.nominal * np.exp(offsets) * np.ones((spec.n, 1))
    masses = np.array([q == "mass" for q in pm.quantities])
    body = drawn.get("body_mass_kg", np.full(spec.n, prep.anthropometry["body_mass_kg"]))
    scale = np.where(masses, (body / prep.anthropometry["body_mass_kg"])[:, None], 1.0)
    if "hand_mass_kg" in drawn:
        hand = [pm.symbols.index(k) for k in HAND_MASSES]
        scale[:, hand] = (drawn["hand_mass_kg"] / prep.anthropometry["hand_mass_kg"])[:, None]
    values = values * scale
    cv = np.array([spec.spread.get(k, spec.default_cv) for k in pm.symbols])
    z = rng.standard_normal((spec.n, pm.nominal.size))
    values *= np.exp(np.sqrt(np.log1p(cv**2)) * z)
    drawn["body_mass_kg"] = body
    return values, drawn


def _force_offsets(table: params.ForceTable, symbols: tuple[str, ...], drawn: dict, n: int) -> np.ndarray:
    """ln p(g, f) - ln p_ref of every variant: :data:`hav_sim.model.params.FORCE_METHOD` inside the span."""
    ref = np.log([table.reference.values[k].value for k in symbols])
    total = np.zeros((n, len(symbols)))
    lines = (("grip_n", table.grip, params.REFERENCE_GRIP_N), ("push_n", table.push, params.REFERENCE_PUSH_N))
    for key, line, nominal in lines:
        forces = np.array([f for f, _ in line])
        x = drawn.get(key, np.full(n, nominal))
        x = np.clip(x, forces[0], forces[-1])  # the documented range: no extrapolation
        drawn[key] = x
        if forces.size < 2:
            continue
        offsets = np.log([[p.values[k].value for k in symbols] for _, p in line]) - ref
        total = total + np.stack([np.interp(x, forces, offsets[:, j]) for j in range(len(symbols))], axis=1)
    return total


def variant_parameters(prep: Prepared, values: np.ndarray, i: int) -> params.ParameterSet:
    """Variant ``i`` as a parameter set (``params.to_toml`` writes it; ``hs.load_model(parameters=...)`` reads it).

    Parameters
    ----------
    prep : Prepared
        The population's preparation.
    values : ndarray, shape (n, p)
        From :func:`draw`.
    i : int
        The variant.

    Returns
    -------
    ParameterSet
    """
    how = {"kind": "population variant", "base": prep.pm.base.path.name, "seed": prep.spec.seed, "index": int(i)}
    return batch.variant_set(prep.pm.base, dict(zip(prep.pm.symbols, values[i].tolist())), how)


def _chunk(pm: batch.ParameterMap, values: np.ndarray, freqs: np.ndarray, ms: np.ndarray, bands, keep: bool) -> dict:
    """One chunk's responses, as the summary needs them (module level: Dask ships it to its workers)."""
    r = batch.evaluate(pm, values, freqs, ms)
    out = {
        "dpmi": np.abs(r["dpmi"]),
        "apparent_mass": np.abs(r["apparent_mass"]),
        "transmissibility": {k: np.abs(v) for k, v in r["transmissibility"].items()},
        "vpa_mw": {k: 1e3 * v for k, v in r["vpa_w"].items()},
        "direct": r["direct"],  # variants the kernel's guard gave to the direct solve
    }
    if bands is not None:
        iso = batch.evaluate(pm, values, bands, dpmi_only=True)
        out["iso_dpmi"], out["direct"] = np.abs(iso["dpmi"]), out["direct"] | iso["direct"]
    if keep:
        out["complex"] = {"dpmi": r["dpmi"], "transmissibility": r["transmissibility"]}
    return out


def _evaluate(prep: Prepared, values: np.ndarray, executor: str, workers: int, chunk: int, scheduler, keep: bool):
    bands = None if prep.iso is None else prep.iso.frequency_hz
    parts = [values[s : s + chunk] for s in range(0, len(values), chunk)]
    args = (prep.frequency_hz, prep.mean_square, bands, keep)
    if executor == "dask":
        results = _dask(prep.pm, parts, args, workers, scheduler)
    else:
        # LAPACK releases the GIL: threads over chunks use every core, without copying the map
        with ThreadPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(lambda v: _chunk(prep.pm, v, *args), parts))
    return _concatenate(results)


def _dask(pm, parts: list[np.ndarray], args: tuple, workers: int, scheduler: str | None) -> list[dict]:
    dask = validate.optional("dask", "--executor dask")
    shared = dask.delayed(pm)
    tasks = [dask.delayed(_chunk)(shared, v, *args) for v in parts]
    if scheduler is None:
        return list(dask.compute(*tasks, scheduler="threads", num_workers=workers))
    distributed = validate.optional("distributed", "--scheduler")
    try:
        client = distributed.Client(scheduler, timeout=10)
    except (OSError, TimeoutError) as exc:
        raise HavSimError(f"--scheduler: cannot reach {scheduler} ({exc})") from None
    with client:
        return list(client.gather(client.compute(tasks)))


def _concatenate(results: list[dict]) -> dict:
    def join(items):
        if isinstance(items[0], dict):
            return {k: join([d[k] for d in items]) for k in items[0]}
        return np.concatenate(items, axis=0)

    return join(results) if results else {}


def run(
    spec: PopulationSpec,
    *,
    executor: str = "local",
    workers: int | None = None,
    chunk: int | None = None,
    scheduler: str | None = None,
    keep_variants: bool = False,
) -> dict:
    """Draw, check, evaluate and summarise a population.

    Parameters
    ----------
    spec : PopulationSpec
        The spec (:func:`load_spec`, :func:`spec_of`).
    executor : {"local", "dask"}
        ``local``: this process, threads over chunks; ``dask``: Dask (its threaded scheduler,
        or the running scheduler at ``scheduler``).
    workers : int, optional
        Threads or Dask workers (default: the machine's cores, at most 4).
    chunk : int, optional
        Variants per chunk (default: up to :data:`DEFAULT_CHUNK`, so that each worker takes two
        or more chunks of the same size).
    scheduler : str, optional
        Address of a running Dask scheduler; implies ``dask``.
    keep_variants : bool
        Also return every variant's parameters, drawn forces and masses and complex responses.

    Returns
    -------
    dict
        ``prepared``, ``values``, ``drawn``, ``accepted`` (mask), ``rejected``, ``reasons``,
        ``responses`` (magnitudes of the accepted variants), ``summary`` (:func:`document`'s
        numbers), ``compute_s`` and ``direct_solves``.

    Raises
    ------
    HavSimError
        For a bad executor, chunk or worker count, or as :func:`prepare`.
    """
    if executor not in EXECUTORS:
        raise validate.fail("--executor", executor, ", ".join(EXECUTORS))
    executor = "dask" if scheduler is not None else executor
    workers = validate.count("--workers", workers or min(4, os.cpu_count() or 1), 1, validate.MAX_WORKERS)
    if chunk is None:
        rounds = max(1, math.ceil(spec.n / (workers * DEFAULT_CHUNK)))
        chunk = max(1, math.ceil(spec.n / (workers * rounds)))
    chunk = validate.count("--chunk", chunk, 1, MAX_VARIANTS)
    prep = prepare(spec)
    t0, cpu0 = time.perf_counter(), time.process_time()
    values, drawn = draw(prep)
    mask, reasons = batch.accepted(prep.pm, values)
    if not mask.any():
        raise HavSimError(f"population: every one of the {spec.n} variants was rejected ({_reasons(reasons)})")
    resp = _evaluate(prep, values[mask], executor, workers, chunk, scheduler, keep_variants)
    summary = _summary(prep, resp)
    compute_s, cpu_s = time.perf_counter() - t0, time.process_time() - cpu0
    return {
        "prepared": prep,
        "values": values,
        "drawn": drawn,
        "accepted": mask,
        "rejected": int((~mask).sum()),
        "reasons": reasons,
        "responses": resp,
        "summary": summary,
        "compute_s": compute_s,
        "cpu_s": cpu_s,
        "direct_solves": int(resp["direct"].sum()),
        "executor": executor,
        "workers": workers,
        "chunk": chunk,
    }


def _reasons(reasons: dict) -> str:
    return ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in reasons.items() if v) or "none"


def _percentiles(x: np.ndarray) -> dict[str, list]:
    p = np.percentile(x, PERCENTILES, axis=0)
    return {
        f"p{level}": np.atleast_1d(row).tolist() if np.ndim(row) else float(row) for level, row in zip(PERCENTILES, p)
    }


def _summary(prep: Prepared, resp: dict) -> dict:
    curves = {("dpmi",): resp["dpmi"], ("am",): resp["apparent_mass"]}
    curves |= {("t", k): v for k, v in resp["transmissibility"].items()}
    # one partition over every curve's columns at once (the percentiles are per column)
    stacked = np.percentile(np.concatenate(list(curves.values()), axis=1), PERCENTILES, axis=0)
    cuts = np.cumsum([c.shape[1] for c in curves.values()])[:-1]
    per = dict(zip(curves, np.split(stacked, cuts, axis=1)))
    level = lambda p: {f"p{lv}": row.tolist() for lv, row in zip(PERCENTILES, p)}  # noqa: E731
    out = {
        "dpmi_n_s_m": level(per.pop(("dpmi",))),
        "apparent_mass_kg": level(per.pop(("am",))),
        "transmissibility": {k[1]: level(v) for k, v in per.items()},
        "vpa_mw": {k: _percentiles(v) for k, v in resp["vpa_mw"].items()},
    }
    if prep.iso is not None:
        z, ref = resp["iso_dpmi"], prep.iso
        inside = (z >= ref.magnitude_lower) & (z <= ref.magnitude_upper)
        med = np.median(z, axis=0)
        out["iso10068"] = {
            "axis": ref.axis,
            "frequency_hz": ref.frequency_hz.tolist(),
            "lower_n_s_m": ref.magnitude_lower.tolist(),
            "upper_n_s_m": ref.magnitude_upper.tolist(),
            "mean_n_s_m": ref.magnitude_mean.tolist(),
            "dpmi_n_s_m": _percentiles(z),
            "share_inside": inside.mean(axis=0).tolist(),
            "median_inside": ((med >= ref.magnitude_lower) & (med <= ref.magnitude_upper)).tolist(),
        }
    return out


def document(result: dict) -> dict:
    """The JSON report of a population (``hav-sim population --json``).

    Parameters
    ----------
    result : dict
        From :func:`run`.

    Returns
    -------
    dict
        ``model``, ``parameters`` (the base set), ``n``, ``accepted``, ``rejected``, ``rejected_by``,
        ``compute_s`` (wall time of drawing, checks, solves and percentiles), ``cpu_s`` (this
        process's CPU time over them, every thread), ``direct_solves`` (accepted variants the
        batch kernel's guard solved by the direct solve), ``setup_s``, ``executor``, ``lines``,
        ``frequency_hz``, ``percentiles``
        (levels, per line and per substructure), ``iso10068`` (bands, range, percentiles,
        ``share_inside`` per band, ``median_inside``; absent for a model without a driving
        point on an ISO axis), ``excitation`` and ``spec``.
    """
    prep = result["prepared"]
    s = result["summary"]
    doc = {
        "model": prep.pm.model,
        "parameters": prep.pm.base.label,
        "n": prep.spec.n,
        "accepted": int(result["accepted"].sum()),
        "rejected": result["rejected"],
        "rejected_by": result["reasons"],
        "compute_s": result["compute_s"],
        "cpu_s": result["cpu_s"],
        "direct_solves": result["direct_solves"],
        "setup_s": prep.setup_s,
        "executor": result["executor"],
        "workers": result["workers"],
        "chunk": result["chunk"],
        "lines": prep.spec.points,
        "frequency_hz": prep.frequency_hz.tolist(),
        "percentiles": {"levels": list(PERCENTILES), **{k: v for k, v in s.items() if k != "iso10068"}},
        "excitation": prep.excitation,
        "spec": prep.spec.document(),
    }
    if "iso10068" in s:
        doc["iso10068"] = s["iso10068"]
    return doc


def save_variants(result: dict, path: str | Path, force: bool) -> Path:
    """Write every variant to a NumPy ``.npz`` file, atomically (``hav-sim population -o``).

    Arrays: ``symbols`` and ``values`` (n, p) SI, ``accepted`` (n,), the drawn ``grip_n``,
    ``push_n`` (N, after clamping) and ``body_mass_kg``; for the accepted variants, in order,
    ``frequency_hz``, complex ``dpmi`` (N s/m), ``transmissibility_<output>`` and ``vpa_mw_<substructure>``.

    Parameters
    ----------
    result : dict
        From :func:`run` with ``keep_variants=True``.
    path : str or Path
        The file (``.npz``).
    force : bool
        Replace an existing file.

    Returns
    -------
    Path
        The file written.

    Raises
    ------
    HavSimError
        If the result holds no variants, or the file exists without ``force``.
    """
    resp = result["responses"]
    if "complex" not in resp:
        raise HavSimError("population: run with keep_variants=True to save the variants")
    arrays = {
        "symbols": np.array(result["prepared"].pm.symbols),
        "values": result["values"],
        "accepted": result["accepted"],
        "frequency_hz": result["prepared"].frequency_hz,
        "dpmi": resp["complex"]["dpmi"],
        **{k: v for k, v in result["drawn"].items()},
        **{f"transmissibility_{k}": v for k, v in resp["complex"]["transmissibility"].items()},
        **{f"vpa_mw_{k}": v for k, v in resp["vpa_mw"].items()},
    }
    with outputs.atomic(path, force, "--output") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
    return Path(path)
