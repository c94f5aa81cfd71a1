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
returning another sweep's rows. The identity covers the content of every file a case
reads (a user MJCF and its includes, a record, parameter files), and each row records
its log's size and SHA-256: a case whose log is missing or damaged runs again.
At most ``validate.MAX_SWEEP_CASES`` cases, counted before a grid is expanded; a tool
case's model is built (not run) with the other checks, so a bad tool parameter is
reported, with its case and key, before anything runs.
``DIR/results.csv`` collects the rows (also when the sweep is stopped: SIGTERM, Ctrl-C
or a failed case write the finished ones before it exits); ``DIR/summary.json`` and ``DIR/vpa_vs_ahw.png``
hold the power law VPA = a a_hw^b fitted to them (Adewusi 2009, Fig. 5.17).

Executors: ``processes`` (a local process pool of ``workers``) or ``dask`` (Dask
distributed: a ``LocalCluster`` of ``workers`` processes, or the running scheduler at
``scheduler``, whose workers must see the same file system as ``DIR``).
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import itertools
import json
import logging
import math
import os
import signal
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import tomli_w

from hav_sim import __version__, validate
from hav_sim import progress as progress_reports
from hav_sim.io import outputs
from hav_sim.model import registry
from hav_sim import scenario as scenario_mod
from hav_sim.errors import HavSimError, HavSimWarning
from hav_sim.io.files import read_toml
from hav_sim.studies._case_files import MAX_MODEL_FILES, _file_digest, case_files

__all__ = [
    "EXECUTORS",
    "RESULT_FILES",
    "SCHEDULER_TIMEOUT_S",
    "MAX_MODEL_FILES",
    "load",
    "resolved_parameters",
    "case_identity",
    "case_files",
    "scenario_for",
    "run_case",
    "run",
    "write_summary",
    "write_table",
]

_SECTIONS = ("model", "excitation", "simulation", "log", "tool")
EXECUTORS = ("processes", "dask")
RESULT_FILES = ("results.csv", "summary.json", "vpa_vs_ahw.png")
SCHEDULER_TIMEOUT_S = 10.0


def load(path: str | Path) -> tuple[Path, dict, list[dict[str, object]]]:
    """Read a sweep file: the base scenario path, its parsed table, and the cases.

    Parameters
    ----------
    path : str or Path
        The sweep file.

    Returns
    -------
    tuple
        ``(base, base_doc, cases)``: the base scenario's path and parsed TOML, and each
        case as ``{"table.key": value}``.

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
    cases = _grid_cases(doc["grid"]) if "grid" in doc else _listed_cases(doc.get("cases", []))
    for case in cases:
        for key in case:
            section, _, name = key.partition(".")
            if section not in _SECTIONS or not name:
                raise HavSimError(
                    f"sweep: key {key!r} is not in the scenario schema; "
                    f"use 'table.key' with table one of {', '.join(_SECTIONS)}"
                )
    # Validate every case, parameter-set selection and tool model included, before anything runs.
    tools_ok: set = set()
    for i, case in enumerate(cases):
        try:
            scn = scenario_for(base, base_doc, case, _case_name(i))
            if scn.model.axes:
                raise HavSimError("sweep.scenario: a tri-axial scenario (model.axes) is not swept (allowed: one axis)")
            resolved_parameters(scn)
            _check_excitation(scn)
            _check_tool(scn, tools_ok)
        except HavSimError as exc:
            if str(exc).startswith("sweep "):
                raise
            raise HavSimError(f"sweep {_case_name(i)}: {exc}") from None
    return base, base_doc, cases


def _grid_cases(grid: object) -> list[dict]:
    """Every combination of a ``[grid]``, its size checked before it is expanded."""
    if not isinstance(grid, dict) or not grid:
        raise HavSimError("sweep.grid: empty; give each key a non-empty list of values")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise validate.fail(f"sweep.grid.{key!r}", values, "a non-empty list of values, e.g. [10.0, 30.0]")
    validate.sweep_cases("sweep.grid", math.prod(len(v) for v in grid.values()))
    keys = list(grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]


def _listed_cases(cases: object) -> list[dict]:
    """The ``[[cases]]`` tables, checked to be tables and not too many."""
    if not isinstance(cases, list) or not cases:
        raise HavSimError("sweep.cases: empty; give [grid] or at least one [[cases]] table")
    validate.sweep_cases("sweep.cases", len(cases))
    for i, case in enumerate(cases):
        if not isinstance(case, dict):
            raise validate.fail(f"sweep.cases[{i}]", case, 'a table of "table.key" = value')
    return list(cases)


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


def _check_tool(scn: scenario_mod.Scenario, ok: set) -> None:
    """Build a tool case's tool model (no stepping), which checks its elements' values.

    A restitution outside [0.05, 1] or a rod shorter than the crank is otherwise found
    only when that case runs. ``ok`` holds the tool configurations already checked (a
    grid repeats them); the error names the ``tool.<symbol>`` keys behind the element.
    """
    from hav_sim.engine import coupled, tool
    from hav_sim.model import annotations, assembly
    from hav_sim.runner import pipeline

    if scn.tool is None:
        return
    ps = pipeline.tool_parameters(scn)
    key = (scn.tool.model, json.dumps(ps.si() if ps else None, sort_keys=True), scn.tool.blows_per_min, scn.tool.push_n)
    if key in ok:
        return
    try:
        model = assembly.tool_held(scn.tool.model, None, None, ps).model
        for tendon, vals in annotations.model_numerics(model, "restitution").items():
            if len(vals) != 1:
                continue  # tool.elements reports a wrong count
            try:  # its message does not say which contact
                tool.hysteresis_factor(vals[0])
            except HavSimError as exc:
                raise HavSimError(f"model numeric 'hav:restitution:{tendon}': {exc}") from None
        tool.elements(model)
        coupled.check_operating_point(model, scn.tool.blows_per_min, scn.tool.push_n)
    except HavSimError as exc:
        raise HavSimError(_with_tool_keys(str(exc), scn)) from None
    ok.add(key)


def _with_tool_keys(message: str, scn: scenario_mod.Scenario) -> str:
    """``message`` led by the ``tool.<symbol>`` keys whose parameters set the model numeric it names."""
    import re

    import mujoco

    from hav_sim.model import annotations

    found = re.search(r"hav:[A-Za-z_]+:[A-Za-z0-9_.-]+", message)
    if found is None:
        return message
    ann = annotations.parse(mujoco.MjSpec.from_file(str(registry.model_file(scn.tool.model))))
    symbols = [s for s, targets in ann.params.items() if any(t.name == found.group() for t in targets)]
    given = [s for s in symbols if s in scn.tool.parameters]  # the [tool] / case keys first
    if given:
        return f"{', '.join(f'tool.{s} = {scn.tool.parameters[s]!r}' for s in given)}: {message}"
    if symbols:
        source = f"tool.params ({Path(scn.tool.params).name})" if scn.tool.params else "the default tool parameters"
        return f"{source}, {', '.join(symbols)}: {message}"
    return message


def resolved_parameters(scn: scenario_mod.Scenario) -> dict[str, dict[str, float]]:
    """The parameter values (SI) a case runs with, per role (``hand_arm``, ``tool``).

    Parameters
    ----------
    scn : Scenario
        The case's scenario.

    Returns
    -------
    dict
        Role -> symbol -> SI value.

    Raises
    ------
    HavSimError
        If a parameter set cannot be chosen or read.
    """
    from hav_sim.runner import pipeline

    sets = {"hand_arm": pipeline.hand_parameters(scn)}
    if scn.tool is not None:
        sets["tool"] = pipeline.tool_parameters(scn)
    return {role: ps.si() for role, ps in sets.items() if ps is not None}


def case_identity(base_doc: dict, case: dict, parameters: dict | None = None, files: dict | None = None) -> str:
    """What makes a result that case's: the base scenario, the case's values, the hav-sim version.

    ``parameters`` (:func:`resolved_parameters`) adds the parameter values the case runs
    with, so an edited parameter file (a recalibrated tool) makes its cases new ones;
    ``files`` (:func:`case_files`) adds the content of every file the case reads, so an
    edited MJCF, include, record or parameter file does too. Stored with each row, so a
    rerun into the same folder can tell its own finished cases from another sweep's.

    Parameters
    ----------
    base_doc : dict
        The base scenario's parsed TOML.
    case : dict
        The case's replaced keys.
    parameters : dict, optional
        The resolved parameter values.
    files : dict, optional
        The digests of the files the case reads.

    Returns
    -------
    str
        16 hexadecimal digits of a SHA-256.
    """
    doc = {"base": base_doc, "case": case, "hav_sim": __version__}
    if parameters is not None:
        doc["parameters"] = parameters
    if files:
        doc["files"] = files
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _identity(base: Path, base_doc: dict, case: dict, index: int, cache: dict | None = None) -> str:
    scn = scenario_for(base, base_doc, case, _case_name(index))
    return case_identity(base_doc, case, resolved_parameters(scn), case_files(scn, cache))


#: Row keys that describe the case's log (so a resume can check it), not results: kept out of results.csv.
_LOG_KEYS = ("log_bytes", "log_sha256")


def _stored_row(path: Path) -> dict | None:
    """A stored row, or None if it cannot be read as one (a truncated or edited file)."""
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return row if isinstance(row, dict) else None


def _log_intact(out: Path, index: int, row: dict) -> bool:
    """Whether the case's log is the one its row was made from (same size and SHA-256)."""
    log = out / f"{_case_name(index)}.mcap"
    try:
        if not log.is_file() or log.stat().st_size != row.get("log_bytes"):
            return False
    except OSError:
        return False
    return _file_digest(log, {}) == row.get("log_sha256")


def _plan(out: Path, ids: list[str], force: bool) -> list[int]:
    """The cases to run; refuses, without ``force``, a folder holding another sweep's results.

    A case of this sweep whose row is unreadable, or whose log is missing or is not the
    one its row was made from (truncated, edited), is run again: its row is removed first,
    so no table lists it before it has run.
    """
    todo, foreign, damaged = [], [], []
    for i, case_id in enumerate(ids):
        path = out / f"{_case_name(i)}.json"
        if not path.exists():
            todo.append(i)
            continue
        row = _stored_row(path)
        if row is not None and row.get("case_id") != case_id:
            foreign.append(i)
        elif row is None or not _log_intact(out, i, row):
            damaged.append(i)
        else:
            continue
        todo.append(i)
    ours = len(ids) - len(todo) + len(damaged)
    if not force and (foreign or (ours == 0 and outputs.existing_outputs(out, RESULT_FILES))):
        names = [_case_name(i) for i in foreign[:3]]
        what = (
            f"results of a different sweep (in {', '.join(names)}{' ...' if len(foreign) > 3 else ''})"
            if foreign
            else "another sweep's results.csv or summary.json"
        )
        raise HavSimError(
            f"sweep -o: {out} holds {what}; use --force to rerun the changed cases there, "
            "or choose another output folder"
        )
    if damaged:
        names = ", ".join(_case_name(i) for i in damaged[:3]) + (" ..." if len(damaged) > 3 else "")
        warnings.warn(
            f"sweep -o: the log of {len(damaged)} finished case(s) ({names}) in {out} is missing or damaged, "
            "or its row unreadable; running them again",
            HavSimWarning,
            stacklevel=3,
        )
        for i in damaged:
            (out / f"{_case_name(i)}.json").unlink(missing_ok=True)
    return todo


def _case_name(i: int) -> str:
    return f"case_{i:04d}"


def scenario_for(base: Path, base_doc: dict, case: dict, name: str) -> scenario_mod.Scenario:
    """The base scenario with a case's keys replaced, validated.

    Parameters
    ----------
    base : Path
        The base scenario file (relative paths are resolved against it).
    base_doc : dict
        Its parsed TOML.
    case : dict
        ``{"table.key": value}`` to replace.
    name : str
        The case's name, appended to the scenario's.

    Returns
    -------
    Scenario
        The case's scenario.

    Raises
    ------
    HavSimError
        If the case's scenario is invalid; the message names the case and its values.
    """
    doc = json.loads(json.dumps(base_doc))  # deep copy of plain TOML data
    for key, value in case.items():
        section, _, name_ = key.partition(".")
        doc.setdefault(section, {})[name_] = value
    doc["name"] = f"{base_doc.get('name', base.stem)}-{name}"
    try:
        return scenario_mod.parse(tomli_w.dumps(doc), base)
    except HavSimError as exc:
        raise HavSimError(f"sweep {name} ({', '.join(f'{k}={v!r}' for k, v in case.items())}): {exc}") from None


def run_case(base: Path, base_doc: dict, case: dict, index: int, out_dir: Path, case_id: str | None = None) -> dict:
    """Run and analyse one case; write and return its results row.

    ``case_id`` is the identity the sweep planned the case with (computed here if not
    given): the row keeps the identity of the files as they were checked, so a file
    edited while the sweep ran makes its cases new ones at the next run. The row also
    records the log's size and SHA-256, by which a resume tells a damaged log.

    Parameters
    ----------
    base : Path
        The base scenario file.
    base_doc : dict
        Its parsed TOML.
    case : dict
        The case's replaced keys.
    index : int
        The case's number (its files are ``case_<index>.*``).
    out_dir : Path
        The sweep's output folder.
    case_id : str, optional
        The identity the sweep planned the case with.

    Returns
    -------
    dict
        The row: case, identity, swept keys, a_rms, a_hw, VPA, DPMI features, log size and digest.
    """
    from hav_sim import analysis  # heavy: loaded in the worker
    from hav_sim.runner import pipeline

    name = _case_name(index)
    scn = scenario_for(base, base_doc, case, name)
    if case_id is None:
        case_id = case_identity(base_doc, case, resolved_parameters(scn), case_files(scn))
    log = out_dir / f"{name}.mcap"
    pipeline.run_scenario(scn, log, force=True)
    log_digest = {"log_bytes": log.stat().st_size, "log_sha256": _file_digest(log, {})}
    r = analysis.analyze(log)
    row = {
        "case": name,
        "case_id": case_id,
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
    row |= log_digest
    # atomic: a row exists only once its case finished, and a full disk leaves no partial row
    outputs.write_text(out_dir / f"{name}.json", json.dumps(row), force=True, what="sweep -o")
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
        Local worker processes (``processes``, or the ``dask`` LocalCluster's size): at
        most :func:`hav_sim.validate.max_workers` (min(64, 4 per core, available memory
        / 512 MiB)), checked before the cases; never more are started than cases to run.
    progress : callable, optional
        ``progress(done, total)``: once with the cases already finished, then
        ``progress(None, total)`` after each case. The count of finished cases is also
        reported to :mod:`hav_sim.progress` (``what`` is ``"cases"``).
    executor : {"processes", "dask"}
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:port``); implies ``dask``.
    scheduler_timeout_s : float
        How long to try to reach that scheduler, s: positive, at most an hour.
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
    # The options first: a bad one is reported before 10,000 cases are validated.
    workers, executor, scheduler_timeout_s = _options(workers, executor, scheduler, scheduler_timeout_s)
    base, base_doc, cases = load(sweep_path)
    out = outputs.check_target(out_dir, force, "sweep -o", folder=True)
    cache: dict = {}  # file digests, shared by the cases
    ids = [_identity(base, base_doc, case, i, cache) for i, case in enumerate(cases)]
    with outputs.OutputLock(out / "sweep", "sweep -o"):
        todo = _plan(out, ids, force)
        if progress:
            progress(len(cases) - len(todo), len(cases))
        done = [len(cases) - len(todo)]
        progress_reports.report(done[0], len(cases), "cases")

        def tick(_, total: int) -> None:  # after each case: the caller's progress, and the count reported
            done[0] += 1
            if progress:
                progress(None, total)
            progress_reports.report(done[0], total, "cases")

        tasks = [(base, base_doc, cases[i], i, out, ids[i]) for i in todo]
        try:
            _run_cases(tasks, workers, executor, scheduler, scheduler_timeout_s, tick, len(cases))
        except BaseException:
            # Stopped (SIGTERM, Ctrl-C, a failed case): the finished cases go into the table
            # now, as they would at the end, not only at the next run.
            if _rows(out, ids):
                with contextlib.suppress(HavSimError, OSError):
                    write_summary(out, write_table(out, ids))
            raise
        table = write_table(out, ids)
        write_summary(out, table)
    return table


def _options(workers: int, executor: str, scheduler: str | None, timeout_s: float) -> tuple[int, str, float]:
    """The executor options, checked: workers, executor (``dask`` when a scheduler is named), timeout."""
    workers = validate.workers("--workers", workers)
    if executor not in EXECUTORS:
        raise HavSimError(f"--executor: {executor!r} is not allowed; choose one of {', '.join(EXECUTORS)}")
    timeout_s = validate.scheduler_timeout(timeout_s)
    if scheduler is not None or executor == "dask":
        # before the cases, the folder and its lock: an install without the extra fails at once
        validate.optional("distributed", "--scheduler" if scheduler is not None else "--executor dask")
    return workers, "dask" if scheduler is not None else executor, timeout_s


def _run_cases(
    tasks: list[tuple], workers: int, executor: str, scheduler: str | None, timeout_s: float, progress, total: int
) -> None:
    """Run the cases on the chosen executor, with never more local workers than cases."""
    if not tasks:
        return
    workers = min(workers, len(tasks))
    if executor == "dask":
        _run_dask(tasks, workers, scheduler, timeout_s, progress, total)
    elif workers == 1:
        for task in tasks:
            with progress_reports.quiet():  # the run's simulated seconds are not the sweep's count
                run_case(*task)
            if progress:
                progress(None, total)
    else:
        _run_pool(tasks, workers, progress, total)


def _run_pool(tasks: list[tuple], workers: int, progress, total: int) -> None:
    """Run the cases on a local process pool.

    A failed case cancels the cases not yet started (the running ones finish and keep
    their rows); an interrupt (SIGTERM, Ctrl-C) also ends the running ones at once, as
    fit-tool's pool does, so the sweep stops in seconds, not after every queued case.
    """
    from concurrent.futures.process import BrokenProcessPool

    pool = ProcessPoolExecutor(max_workers=workers, initializer=_worker_signals)
    try:
        for fut in as_completed([pool.submit(_pool_case, *task) for task in tasks]):
            fut.result()
            if progress:
                progress(None, total)
    except BrokenProcessPool:
        _stop(pool)
        raise HavSimError(
            "sweep: a worker process died (killed, or out of memory); the finished cases are kept: "
            "run the sweep again to resume, with fewer --workers if memory ran out"
        ) from None
    except Exception:
        pool.shutdown(wait=True, cancel_futures=True)  # the running cases finish and keep their rows
        raise
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown()


_IN_CASE = False  # in a pool worker: whether it is running a case


def _worker_signals() -> None:
    """In a pool worker: SIGTERM and SIGHUP stop it (:func:`_worker_stop`); SIGINT is the sweep's.

    A worker forked from the command line would inherit its handler, which turns the
    signal into an exception, after which the worker would start the next queued case.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group: the sweep stops its workers
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), _worker_stop)


def _worker_stop(signum, frame) -> None:
    """End the worker: at once when idle, else once its log is closed (marked incomplete)."""
    from hav_sim.io import mcap_log

    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_IGN)
    if not _IN_CASE:
        os._exit(128 + signum)
    mcap_log.interrupt(KeyboardInterrupt(f"stopped by {signal.Signals(signum).name}"))


def _pool_case(*task) -> dict:
    """:func:`run_case` in a pool worker, which exits once a stop has closed the case's log."""
    global _IN_CASE
    _IN_CASE = True
    try:
        return run_case(*task)
    except KeyboardInterrupt:
        os._exit(128 + signal.SIGTERM)  # its log is closed and unlocked; it must not take the next case
    finally:
        _IN_CASE = False


def _stop(pool: ProcessPoolExecutor) -> None:
    """Stop a pool's workers now: a running case closes its log, marked incomplete, without a row."""
    procs = list((getattr(pool, "_processes", None) or {}).values())
    for proc in procs:
        proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:  # gone before the table is written and the folder's lock released
        proc.join(timeout=10)  # a block of the simulation ends first
        if proc.is_alive():
            proc.kill()
            proc.join(timeout=5)


def _run_dask(tasks: list[tuple], workers: int, scheduler: str | None, timeout_s: float, progress, total: int) -> None:
    """Run the cases on Dask distributed: a LocalCluster, or the scheduler at ``scheduler``."""
    from distributed import Client, LocalCluster
    from distributed import as_completed as dask_completed

    cluster = None
    try:
        if scheduler is None:
            # One single-threaded worker process per core asked for: a case is one
            # MuJoCo rollout, which would not share a process's GIL-free time any better.
            # Its scheduler and workers log nothing: a stop (SIGTERM) cancels the running
            # cases, which they would report as warnings and errors on the user's terminal;
            # a case's own failure reaches the sweep through its future.
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.CRITICAL,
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

    The fit (:func:`hav_sim.spectral.metrics.power_law_fit`) uses the time-domain total VPA; it
    is ``null`` in the summary, with the reason, when the cases do not span at least
    two distinct a_hw values.

    Parameters
    ----------
    out : Path
        The sweep's output folder.
    table : Path
        Its ``results.csv``.

    Returns
    -------
    Path
        ``summary.json``.
    """
    from hav_sim.analysis import plots
    from hav_sim.spectral import metrics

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


def _rows(out: Path, ids: list[str]) -> list[dict]:
    """This sweep's finished rows in ``out``, in case order (rows of other identities left out)."""
    rows = []
    for i, case_id in enumerate(ids):
        path = out / f"{_case_name(i)}.json"
        row = _stored_row(path) if path.exists() else None
        if row is not None and row.get("case_id") == case_id:
            rows.append(row)
    return rows


def write_table(out: Path, ids: list[str]) -> Path:
    """Collect this sweep's finished rows into ``results.csv`` (case order).

    ``ids`` are the cases' identities (:func:`case_identity`): a row stored with another
    identity is another sweep's and is never listed. The log's size and digest, which a
    row keeps for the resume, are not results and are left out.

    Parameters
    ----------
    out : Path
        The sweep's output folder.
    ids : list of str
        The identity of each case, in case order.

    Returns
    -------
    Path
        ``results.csv``.
    """
    rows = [{k: v for k, v in row.items() if k not in _LOG_KEYS} for row in _rows(out, ids)]
    columns = list(dict.fromkeys(k for row in rows for k in row))
    text = io.StringIO(newline="")
    w = csv.DictWriter(text, fieldnames=columns)
    w.writeheader()
    w.writerows(rows)
    return outputs.write_text(out / "results.csv", text.getvalue(), force=True)
