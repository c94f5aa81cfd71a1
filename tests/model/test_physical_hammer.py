"""The physical chipping hammer's parameter table: every shipped value inside its stated range.

Each parameter set of ``models_mjcf/chipping_hammer_physical`` carries, in
``[source.ranges]`` and ``[source.dimensions]``, the physical range of every value and why.
A value outside its range fails; so does a value on a bound that the table does not state
as physical (a fit that ran into its bound is a model asking for something no hammer has).
The dimensions are checked against the compiled model (masses and stiffnesses from steel
and the ring's compound) and the shipped MJCF against its generator.
"""

from __future__ import annotations

import importlib.util
import math
import tomllib

import mujoco
import numpy as np
import pytest
from helpers import ROOT

from hav_sim.engine import elastomer, rod
from hav_sim.model import params

FOLDER = ROOT / "models_mjcf" / "chipping_hammer_physical"
SETS = sorted((FOLDER / "params").glob("*.toml"))
#: Relative distance from a bound below which a value counts as sitting on it.
ON_BOUND = 1e-3


def _table(path):
    """The file's document and its range tables, a set that ``inherits`` another taking that one's."""
    doc = tomllib.loads(path.read_text())
    parent = doc.get("selection", {}).get("inherits")
    ranges, dims = ({}, {}) if parent is None else _table(path.parent / parent)[1:]
    return doc, ranges | doc["source"].get("ranges", {}), dims | doc["source"].get("dimensions", {})


def _si(text: str, where: str) -> float:
    return params.parse_quantity(where, text).value


def _range_errors(name: str, value: float, entry: dict) -> list[str]:
    """Why a value breaks its range entry (empty: it does not)."""
    lo, hi = _si(entry["lower"], f"{name}.lower"), _si(entry["upper"], f"{name}.upper")
    physical = entry.get("physical", "")
    if not entry.get("reason", "").strip():
        return [f"{name}: no reason for its range"]
    if not lo <= value <= hi:
        return [f"{name} = {value:g} outside [{lo:g}, {hi:g}]"]
    errors = []
    for side, bound in (("lower", lo), ("upper", hi)):
        near = abs(value - bound) <= ON_BOUND * max(abs(bound), abs(hi - lo), 1e-300)
        if near and physical not in (side, "both"):
            errors.append(f"{name} = {value:g} sits on its {side} bound, which is not stated physical")
    return errors


def check_set(path) -> list[str]:
    """Every range violation of one parameter file (empty: it holds)."""
    doc, ranges, dims = _table(path)
    values = params.load(path).si()
    errors = [f"{n}: no range" for n in values if n not in ranges]
    for name, value in values.items():
        if name in ranges:
            errors += _range_errors(name, value, ranges[name])
    for name, entry in dims.items():
        errors += _range_errors(name, _si(entry["value"], name), entry)
    return errors


@pytest.mark.parametrize("path", SETS, ids=[p.name for p in SETS])
def test_every_shipped_value_lies_in_its_range(path):
    assert check_set(path) == []


def test_the_range_test_fails_on_a_value_out_of_range_or_on_a_bound(tmp_path):
    text = SETS[0].read_text()
    out = tmp_path / "p.toml"
    out.write_text(text.replace('F_seal = "12 N"', 'F_seal = "9 N"').replace("default = true", "default = false"))
    assert any("F_seal = 9 outside" in e for e in check_set(out))
    out.write_text(text.replace('F_seal = "12 N"', 'F_seal = "17 N"').replace("default = true", "default = false"))
    assert any("F_seal = 17 sits on its upper bound" in e for e in check_set(out))
    # a bound stated physical may be met: no guide friction at all
    out.write_text(text.replace('F_guide = "5 N"', 'F_guide = "0 N"').replace("default = true", "default = false"))
    assert not any(e.startswith("F_guide") for e in check_set(out))


def _builder():
    spec = importlib.util.spec_from_file_location("build_physical_hammer", ROOT / "tools" / "build_physical_hammer.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_model_is_built_from_the_stated_dimensions():
    build = _builder()
    path = FOLDER / "chipping_hammer_physical.xml"
    assert path.read_text() == build.build(), "run tools/build_physical_hammer.py"
    _, _, dims = _table(SETS[0])
    dim = {n: _si(e["value"], n) for n, e in dims.items()}
    built = {
        "bore": build.BORE_M,
        "m_striker": build.STRIKER_KG,
        "d_chisel": build.CHISEL_DIAMETER_M,
        "L_chisel": build.CHISEL_LENGTH_M,
        "k_tip": build.TIP_FACE_N_M,
        "shore_ring": build.RING["shore_a"],
        "eta_ring": build.RING_LOSS_PEAK,
        "f_ring": build.RING_PEAK_HZ,
        "x_vent": build.VENT_OPEN_M,
    }
    assert built == pytest.approx(dim, rel=1e-12)
    m = mujoco.MjModel.from_xml_path(str(path))

    def mass(prefix):
        return sum(m.body_mass[i] for i in range(m.nbody) if m.body(i).name.startswith(prefix))

    # steel: rho pi d^2 L / 4, independent of the segments
    assert mass("striker") == pytest.approx(dim["m_striker"], rel=1e-12)
    d, length = dim["d_chisel"], dim["L_chisel"]
    assert mass("chisel_seg") == pytest.approx(7850.0 * math.pi * d * d / 4 * length, rel=1e-12)
    # the ring's relaxed stiffness: the series form k_s k_p / (k_s + k_p) = k0 = E_c A / t
    k_s, k_p = (float(np.ravel(m.tendon_stiffness[m.tendon(n).id])[0]) for n in ("collar_stop", "collar_stop_kv"))
    ring = build.RING
    s = (ring["d_outer_m"] - ring["d_inner_m"]) / (4 * ring["thickness_m"])
    area = math.pi * (ring["d_outer_m"] ** 2 - ring["d_inner_m"] ** 2) / 4
    k0 = elastomer.shore_a_modulus(ring["shore_a"]) * (1 + 2 * s * s) * area / ring["thickness_m"]
    assert k_s * k_p / (k_s + k_p) == pytest.approx(k0, rel=1e-12)
    # the chisel's first free-free axial mode c / 2L within 1 % on its segments
    f1 = rod.chain_frequencies(length, build.CHISEL_SEGMENTS)[1]
    assert f1 == pytest.approx(rod.wave_speed() / (2 * length), rel=0.01)
    # the idle port the model states is the stated one (v2: beyond the retainer catch)
    assert f"striker_travel {dim['x_vent']:g}" in path.read_text()
    tool_kg = mass("") - m.body("anvil").mass[0]
    assert 5.5 <= tool_kg <= 7.1


def test_the_spec_is_frozen_before_118_n_and_unchanged_since():
    from hav_sim.studies import tool_fit

    path = FOLDER / "fit_tool.toml"
    spec = tool_fit.load_spec(path)
    tool_fit.check_held_out(spec)  # no calibrated push among the predicted ones
    freeze = tool_fit.read_freeze(path)
    assert freeze is not None and freeze.selection_history
    # the spec, its start and the structure (the MJCF) are the bytes that were frozen
    assert freeze.spec_sha256 == tool_fit.sha256_of(path)
    assert freeze.start_sha256 == tool_fit.sha256_of(FOLDER / "params" / "sds_max_physical.toml")
    assert freeze.model_sha256 == tool_fit.sha256_of(FOLDER / "chipping_hammer_physical.xml")
    # the calibrated set records that freeze
    doc = tomllib.loads((FOLDER / "params" / "sds_max_physical_calibrated.toml").read_text())
    recorded = doc["source"]["calibration"]["spec_freeze"]
    for key in ("spec_sha256", "start_sha256", "model_sha256", "frozen_utc"):
        assert recorded[key] == getattr(freeze, key)
