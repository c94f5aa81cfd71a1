"""Parameter sweeps: many virtual shaker runs from one scenario, with a tidy results table.

A sweep file (TOML) names a base scenario and the cases, as a grid or a list::

    scenario = "shaker_bent_arm.toml"      # relative to the sweep file
    [grid]                                 # every combination
    "model.grip_n" = [10.0, 30.0, 50.0]
    "excitation.a_hw" = [2.5, 5.25]
    # or: [[cases]] tables of "table.key" = value
    # a tool scenario's keys include its parameters: "tool.c_absorber" = ["2000 N*s/m", "500 N*s/m"]

Each case is the base scenario with those keys replaced, validated like any scenario,
run to ``DIR/<case>.mcap`` and analysed; its row (the swept keys, a_rms, a_hw, VPA per
substructure in both domains, key DPMI features) is written to ``DIR/<case>.json`` when
the case finishes, with the case's identity (:func:`case_identity`), so an interrupted
sweep resumes without redoing finished cases, and a changed sweep rerun into the same
folder is refused (or, with ``force``, reruns exactly its changed cases) instead of
returning another sweep's rows.
``DIR/results.csv`` collects the rows; ``DIR/summary.json`` and ``DIR/vpa_vs_ahw.png``
hold the power law VPA = a a_hw^b fitted to them (Adewusi 2009, Fig. 5.17).

Executors: ``processes`` (a local process pool of ``workers``) or ``dask`` (Dask
distributed: a ``LocalCluster`` of ``workers`` processes, or the running scheduler at
``scheduler``, whose workers must see the same file system as ``DIR``).
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import tomli_w

from hav_sim import __version__, outputs
from hav_sim import scenario as scenario_mod
from hav_sim.errors import HavSimError
from hav_sim.files import read_toml

_SECTIONS = ("model", "excitation", "simulation", "log", "tool")
EXECUTORS = ("processes", "dask")
RESULT_FILES = ("results.csv", "summary.json", "vpa_vs_ahw.png")
SCHEDULER_TIMEOUT_S = 10.0


def load(path: str | Path) -> tuple[Path, dict, list[dict[str, object]]]:
    """Read a sweep file: the base scenario path, its parsed table, and the cases.

    Raises
    ------
    HavSimError
        On a missing or invalid file, an empty grid, or a key outside the scenario schema.
    """
    path = Path(path)
    doc, _ = read_toml(path, "sweep")
    unknown = set(doc) - {"scenario", "grid", "cases"}
    if unknown:
        raise HavSimError(f"sweep.{sorted(unknown)[0]}: unknown key; allowed: scenario, grid, cases")
    if "scenario" not in doc:
        raise HavSimError("sweep.scenario: missing; name the base scenario file")
    base = (path.parent / doc["scenario"]).resolve()
    base_doc, _ = read_toml(base, "sweep.scenario")
    if "grid" in doc and "cases" in doc:
        raise HavSimError("sweep: give either [grid] or [[cases]], not both")
    if "grid" in doc:
        grid = doc["grid"]
        if not grid or any(not isinstance(v, list) or not v for v in grid.values()):
            raise HavSimError("sweep.grid: empty; give each key a non-empty list of values")
        keys = list(grid)
        cases = [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]
    else:
        cases = list(doc.get("cases", []))
        if not cases:
            raise HavSimError("sweep.cases: empty; give [grid] or at least one [[cases]] table")
    for case in cases:
        for key in case:
            section, _, name = key.partition(".")
            if section not in _SECTIONS or not name:
                raise HavSimError(
                    f"sweep: key {key!r} is not in the scenario schema; "
                    f"use 'table.key' with table one of {', '.join(_SECTIONS)}"
                )
    # Validate every case, parameter-set selection included, before anything runs.

    for i, case in enumerate(cases):
        try:
            scn = scenario_for(base, base_doc, case, _case_name(i))
            if scn.model.axes:
                raise HavSimError("sweep.scenario: a tri-axial scenario (model.axes) is not swept (allowed: one axis)")
            resolved_parameters(scn)
            _check_excitation(scn)
        except HavSimError as exc:
            if str(exc).startswith("sweep "):
                raise
            raise HavSimError(f"sweep {_case_name(i)}: {exc}") from None
    return base, base_doc, cases


def _check_excitation(scn: scenario_mod.Scenario) -> None:
    """Build a case's excitation, which checks its values, before any case runs."""
    from hav_sim import excitation

    if scn.model.drive == "tool":
        return
    cfg = dict(scn.excitation)
    if "path" in cfg and scn.path is not None and not Path(cfg["path"]).is_absolute():
        cfg["path"] = str(scn.path.parent / cfg["path"])
    if cfg.get("type") in ("sweep", "chipping_hammer"):
        cfg.setdefault("sample_rate_hz", scn.simulation.output_rate_hz)
    sim = scn.simulation
    excitation.from_config(cfg, sim.duration_s - sim.settle_s, sim.seed)


def resolved_parameters(scn: scenario_mod.Scenario) -> dict[str, dict[str, float]]:
    """The parameter values (SI) a case runs with, per role (``hand_arm``, ``tool``)."""
    from hav_sim import pipeline

    sets = {"hand_arm": pipeline.hand_parameters(scn)}
    if scn.tool is not None:
        sets["tool"] = pipeline.tool_parameters(scn)
    return {role: ps.si() for role, ps in sets.items() if ps is not None}


def case_identity(base_doc: dict, case: dict, parameters: dict | None = None) -> str:
    """What makes a result that case's: the base scenario, the case's values, the hav-sim version.

    ``parameters`` (:func:`resolved_parameters`) adds the parameter values the case runs
    with, so an edited parameter file (a recalibrated tool) makes its cases new ones.
    Stored with each row, so a rerun into the same folder can tell its own finished
    cases from another sweep's.
    """
    doc = {"base": base_doc, "case": case, "hav_sim": __version__}
    if parameters is not None:
        doc["parameters"] = parameters
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _identity(base: Path, base_doc: dict, case: dict, index: int) -> str:
    scn = scenario_for(base, base_doc, case, _case_name(index))
    return case_identity(base_doc, case, resolved_parameters(scn))


def _stored_identity(path: Path) -> str | None:
    """The identity a finished row was stored with (None if unreadable or from before identities)."""
    try:
        return json.loads(path.read_text()).get("case_id")
    except (OSError, ValueError, AttributeError):
        return None


def _plan(out: Path, ids: list[str], force: bool) -> list[int]:
    """The cases to run; refuses, without ``force``, a folder holding another sweep's results."""
    todo, foreign = [], []
    for i, case_id in enumerate(ids):
        path = out / f"{_case_name(i)}.json"
        if not path.exists():
            todo.append(i)
        elif _stored_identity(path) != case_id:
            todo.append(i)
            foreign.append(_case_name(i))
    ours = len(ids) - len(todo)
    if not force and (foreign or (ours == 0 and outputs.existing_outputs(out, RESULT_FILES))):
        what = (
            f"results of a different sweep (in {', '.join(foreign[:3])}{' ...' if len(foreign) > 3 else ''})"
            if foreign
            else "another sweep's results.csv or summary.json"
        )
        raise HavSimError(
            f"sweep -o: {out} holds {what}; use --force to rerun the changed cases there, "
            "or choose another output folder"
        )
    return todo


def _case_name(i: int) -> str:
    return f"case_{i:04d}"


def scenario_for(base: Path, base_doc: dict, case: dict, name: str) -> scenario_mod.Scenario:
    """The base scenario with a case's keys replaced, validated."""
    doc = json.loads(json.dumps(base_doc))  # deep copy of plain TOML data
    for key, value in case.items():
        section, _, name_ = key.partition(".")
        doc.setdefault(section, {})[name_] = value
    doc["name"] = f"{base_doc.get('name', base.stem)}-{name}"
    try:
        return scenario_mod.parse(tomli_w.dumps(doc), base)
    except HavSimError as exc:
        raise HavSimError(f"sweep {name} ({', '.join(f'{k}={v!r}' for k, v in case.items())}): {exc}") from None


def run_case(base: Path, base_doc: dict, case: dict, index: int, out_dir: Path) -> dict:
    """Run and analyse one case; write and return its results row."""
    from hav_sim import analysis, pipeline  # heavy: loaded in the worker

    name = _case_name(index)
    scn = scenario_for(base, base_doc, case, name)
    log = out_dir / f"{name}.mcap"
    pipeline.run_scenario(scn, log, force=True)
    r = analysis.analyze(log)
    row = {
        "case": name,
        "case_id": case_identity(base_doc, case, resolved_parameters(scn)),
        **{k: v for k, v in case.items()},
        "a_rms": r["a_rms"],
        "a_hw": r["a_hw"],
    }
    if "tool" in r:
        blows = r["tool"]["blow_statistics"]
        row |= {"blow_rate_hz": blows.get("blow_rate_hz"), "blow_energy_j": blows.get("energy_j_mean")}
    for domain in ("time", "frequency"):
        for k, v in r.get(f"vpa_{domain}_mw", {}).items():
            row[f"vpa_{domain}_{k}_mw"] = v
    f = np.asarray(r["frf"]["frequency_hz"])
    mag = np.asarray(r["frf"]["dpmi"]["magnitude"])
    for fc in (10.0, 50.0, 100.0, 500.0):
        if f[0] <= fc <= f[-1]:
            row[f"dpmi_{fc:g}hz"] = float(np.interp(fc, f, mag))
    row["dpmi_peak_hz"] = float(f[np.argmax(mag)])
    tmp = out_dir / f"{name}.json.tmp"
    tmp.write_text(json.dumps(row))
    os.replace(tmp, out_dir / f"{name}.json")  # a row exists only once its case finished
    return row


def run(
    sweep_path: str | Path,
    out_dir: str | Path,
    workers: int = 1,
    progress=None,
    executor: str = "processes",
    scheduler: str | None = None,
    scheduler_timeout_s: float = SCHEDULER_TIMEOUT_S,
    force: bool = False,
) -> Path:
    """Run every unfinished case of a sweep; write the table and the summary.

    Parameters
    ----------
    sweep_path, out_dir : path
    workers : int
        Local worker processes (``processes``, or the ``dask`` LocalCluster's size).
    progress : callable, optional
        ``progress(done, total)``: once with the cases already finished, then
        ``progress(None, total)`` after each case.
    executor : {"processes", "dask"}
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``); implies ``dask``.
    scheduler_timeout_s : float
        How long to try to reach that scheduler.
    force : bool
        Rerun, in ``out_dir``, the cases whose stored identity differs from this
        sweep's (without it, such a folder is refused).

    Returns
    -------
    Path
        The results table, ``out_dir/results.csv``.

    Raises
    ------
    HavSimError
        On an invalid sweep file, bad options, or an unreachable scheduler.
    """
    base, base_doc, cases = load(sweep_path)
    if workers < 1:
        raise HavSimError("--workers: need at least 1")
    if executor not in EXECUTORS:
        raise HavSimError(f"--executor: {executor!r} is not allowed; choose one of {', '.join(EXECUTORS)}")
    if scheduler is not None:
        executor = "dask"
    out = outputs.check_target(out_dir, force, "sweep -o", folder=True)
    ids = [_identity(base, base_doc, case, i) for i, case in enumerate(cases)]
    with outputs.OutputLock(out / "sweep", "sweep -o"):
        todo = _plan(out, ids, force)
        if progress:
            progress(len(cases) - len(todo), len(cases))
        _run_cases(
            [(base, base_doc, cases[i], i, out) for i in todo],
            workers,
            executor,
            scheduler,
            scheduler_timeout_s,
            progress,
            len(cases),
        )
        table = write_table(out, ids)
        write_summary(out, table)
    return table


def _run_cases(
    tasks: list[tuple], workers: int, executor: str, scheduler: str | None, timeout_s: float, progress, total: int
) -> None:
    """Run the cases on the chosen executor."""
    if executor == "dask":
        _run_dask(tasks, workers, scheduler, timeout_s, progress, total)
    elif workers == 1:
        for task in tasks:
            run_case(*task)
            if progress:
                progress(None, total)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for fut in as_completed([pool.submit(run_case, *task) for task in tasks]):
                fut.result()
                if progress:
                    progress(None, total)


def _run_dask(tasks: list[tuple], workers: int, scheduler: str | None, timeout_s: float, progress, total: int) -> None:
    """Run the cases on Dask distributed: a LocalCluster, or the scheduler at ``scheduler``."""
    from distributed import Client, LocalCluster
    from distributed import as_completed as dask_completed

    cluster = None
    try:
        if scheduler is None:
            # One single-threaded worker process per core asked for: a case is one
            # MuJoCo rollout, which would not share a process's GIL-free time any better.
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
            )
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout=timeout_s)
            except (OSError, TimeoutError, ValueError) as exc:
                reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise HavSimError(
                    f"--scheduler: cannot reach the Dask scheduler at {scheduler} within "
                    f"{timeout_s:g} s ({reason}); give the address of a running scheduler, "
                    "e.g. tcp://host:8786, or leave --scheduler out for a local cluster"
                ) from None
        with client:
            # pure=False: a case writes files, so Dask must not deduplicate or cache it.
            futures = [client.submit(run_case, *task, pure=False) for task in tasks]
            for fut in dask_completed(futures):
                fut.result()
                if progress:
                    progress(None, total)
    finally:
        if cluster is not None:
            cluster.close()


def write_summary(out: Path, table: Path) -> Path:
    """Fit VPA = a a_hw^b to the finished cases; write ``summary.json`` and ``vpa_vs_ahw.png``.

    The fit (:func:`hav_sim.metrics.power_law_fit`) uses the time-domain total VPA; it
    is ``null`` in the summary, with the reason, when the cases do not span at least
    two distinct a_hw values.
    """
    from hav_sim import metrics, plots

    with open(table, newline="") as f:
        rows = list(csv.DictReader(f))
    pts = [
        (float(r["a_hw"]), float(r["vpa_time_total_mw"])) for r in rows if r.get("a_hw") and r.get("vpa_time_total_mw")
    ]
    x, y = np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
    summary = {"cases": len(rows), "vpa_vs_ahw": None, "vpa_vs_ahw_reason": ""}
    fit = None
    try:
        fit = metrics.power_law_fit(x, y)
        summary["vpa_vs_ahw"] = {
            "a": fit[0],
            "b": fit[1],
            "r2": fit[2],
            "n": len(pts),
            "law": "vpa_time_total_mw = a * a_hw ** b (least squares in log space)",
        }
    except HavSimError as exc:
        summary["vpa_vs_ahw_reason"] = str(exc)
    summary["thesis"] = {k: {"a": a, "b": b} for k, (a, b) in plots.THESIS_VPA_LAWS.items()}
    if pts:
        fig = plots.vpa_vs_ahw_figure(x, y, fit, title=f"{out.name}: total VPA vs a_hw ({len(pts)} cases)")
        with outputs.atomic(out / "vpa_vs_ahw.png", force=True) as tmp:
            fig.savefig(tmp, dpi=120, format="png")
        fig.clear()
    return outputs.write_text(out / "summary.json", json.dumps(summary, indent=2, allow_nan=False), force=True)


def write_table(out: Path, ids: list[str]) -> Path:
    """Collect this sweep's finished rows into ``results.csv`` (case order).

    ``ids`` are the cases' identities (:func:`case_identity`): a row stored with another
    identity is another sweep's and is never listed.
    """
    rows = []
    for i, case_id in enumerate(ids):
        path = out / f"{_case_name(i)}.json"
        if path.exists() and _stored_identity(path) == case_id:
            rows.append(json.loads(path.read_text()))
    columns = list(dict.fromkeys(k for row in rows for k in row))
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=columns)
    w.writeheader()
    w.writerows(rows)
    return outputs.write_text(out / "results.csv", text.getvalue(), force=True)
