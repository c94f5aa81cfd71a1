"""Smoke test of the benchmark harness (tools/bench.py --quick).

No timing assertions (speed targets are checked by the benchmark itself, README
"Performance"): the JSON must hold every section with finite, positive figures, and the
accuracy table must order as the integrators' orders say.
"""

from __future__ import annotations

import json
import math
import sys

from helpers import ROOT

sys.path.insert(0, str(ROOT / "tools"))
import bench  # noqa: E402


def _positive_numbers(section: dict) -> None:
    for key, value in section.items():
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            assert math.isfinite(value) and value > 0, f"{key} = {value}"


def test_quick_bench_writes_every_section(tmp_path):
    out = tmp_path / "bench.json"
    bench.main(["--quick", "--json", str(out)])
    doc = json.loads(out.read_text())
    assert doc["quick"] is True and doc["machine"]["cores"] >= 1
    for name in ("overhead", "exact", "mcap", "analyze", "sweep", "fit"):
        _positive_numbers(doc[name])
    assert doc["overhead"]["drive"] == "fixture" and doc["overhead"]["pipeline_per_bare"] > 0
    assert doc["exact"]["drive"] == "handle" and doc["exact"]["pipeline_per_zoh"] > 0
    assert doc["exact"]["timestep_s"] == 1e-4 and "forcing" in doc["exact"]["timestep_rule"]
    assert doc["sweep"]["cases"] == 8 and doc["sweep"]["ratio_2_to_1"] > 0
    c = doc["coupled"]
    _positive_numbers({k: v for k, v in c.items() if k.endswith("_s") or k == "pipeline_per_bare"})
    # The study runs the auto step, twice it and half it, and reports the changes between them.
    assert [r["timestep_s"] for r in c["study"]] == [2 * c["timestep_s"], c["timestep_s"], c["timestep_s"] / 2]
    assert set(c["halving_change"]) == {"energy_j", "a_hw", "a_rms"}
    table = {(r["integrator"], r["timestep_s"]): r for r in doc["accuracy"]}
    assert {i for i, _ in table} == {"RK4", "Euler", "implicitfast"}
    for r in doc["accuracy"]:
        _positive_numbers({k: v for k, v in r.items() if k.startswith("error")})
    # RK4 (fourth order in the modes, compensated hold) beats the first-order Euler family.
    assert table["RK4", 1e-4]["error_max_500hz"] < table["Euler", 2e-5]["error_max_500hz"]
    # First order: five times the step, about five times the error.
    ratio = table["Euler", 1e-4]["error_100hz"] / table["Euler", 2e-5]["error_100hz"]
    assert 3.0 < ratio < 7.0, ratio
