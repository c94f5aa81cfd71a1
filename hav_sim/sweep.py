"""Parameter sweeps: many virtual shaker runs from one scenario, with a tidy results table.

A sweep file (TOML) names a base scenario and the cases, as a grid or a list::

    scenario = "shaker_bent_arm.toml"      # relative to the sweep file
    [grid]                                 # every combination
    "model.grip_n" = [10.0, 30.0, 50.0]
    "excitation.a_hw" = [2.5, 5.25]
    # or: [[cases]] tables of "table.key" = value

Each case is the base scenario with those keys replaced, validated like any scenario,
run to ``DIR/<case>.mcap`` and analysed; its row (the swept keys, a_rms, a_hw, VPA per
substructure in both domains, key DPMI features) is written to ``DIR/<case>.json`` when
the case finishes, so an interrupted sweep resumes without redoing finished cases.
``DIR/results.csv`` collects the rows. Cases run in worker processes.
"""

from __future__ import annotations

import csv
import itertools
import json
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np
import tomli_w

from hav_sim import scenario as scenario_mod
from hav_sim.errors import HavSimError
from hav_sim.files import read_toml

_SECTIONS = ("model", "excitation", "simulation", "log")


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
                raise HavSimError(f"sweep: key {key!r} is not in the scenario schema; "
                                  f"use 'table.key' with table one of {', '.join(_SECTIONS)}")
    # Validate every case, parameter-set selection included, before anything runs.
    from hav_sim import pipeline

    for i, case in enumerate(cases):
        try:
            pipeline.hand_parameters(scenario_for(base, base_doc, case, _case_name(i)))
        except HavSimError as exc:
            if str(exc).startswith("sweep "):
                raise
            raise HavSimError(f"sweep {_case_name(i)}: {exc}") from None
    return base, base_doc, cases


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
    row = {"case": name, **{k: v for k, v in case.items()}, "a_rms": r["a_rms"], "a_hw": r["a_hw"]}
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


def run(sweep_path: str | Path, out_dir: str | Path, workers: int = 1, progress=None) -> Path:
    """Run every unfinished case of a sweep; return the results table (CSV) path."""
    base, base_doc, cases = load(sweep_path)
    if workers < 1:
        raise HavSimError("--workers: need at least 1")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    todo = [i for i in range(len(cases)) if not (out / f"{_case_name(i)}.json").exists()]
    if progress:
        progress(len(cases) - len(todo), len(cases))
    if workers == 1:
        for i in todo:
            run_case(base, base_doc, cases[i], i, out)
            if progress:
                progress(None, len(cases))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(run_case, base, base_doc, cases[i], i, out) for i in todo]
            for fut in as_completed(futures):
                fut.result()
                if progress:
                    progress(None, len(cases))
    return write_table(out, len(cases))


def write_table(out: Path, n_cases: int) -> Path:
    """Collect the finished rows into ``results.csv`` (case order)."""
    rows = [json.loads((out / f"{_case_name(i)}.json").read_text()) for i in range(n_cases)
            if (out / f"{_case_name(i)}.json").exists()]
    columns = list(dict.fromkeys(k for row in rows for k in row))
    path = out / "results.csv"
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        w.writerows(rows)
    return path
