"""Populations (issue 28, item 1): the batched evaluation of many hand-arm variants.

References, each independent of the batch kernel: the model recompiled with the variant's
values (the parameter-to-matrix map), the single-model path (``hs.load_model(parameters=...)``
and the frequency core) for sampled variants, ``params.at_force`` for the force dependence,
Table 4.1's body and hand masses for the mass scaling, the time-domain virtual shaker for one
variant, and a one-process run for the Dask one.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import hav_sim as hs
from helpers import run_cli
from hav_sim.engine import simulate
from hav_sim.errors import HavSimError
from hav_sim.frequency import biodynamics, vpa
from hav_sim.frequency import population as batch
from hav_sim.model import assembly, params
from hav_sim.runner import pipeline
from hav_sim import scenario
from hav_sim.studies import population as pop

FREQS = np.linspace(10.0, 500.0, 99)


def _spec(**kw) -> pop.PopulationSpec:
    return pop.from_dict({"model": "bent_arm", "n": 50, "seed": 7, **kw})


@pytest.fixture(scope="module")
def bent_map() -> batch.ParameterMap:
    return batch.parameter_map("bent_arm", params.default_set("bent_arm"))


def test_map_reproduces_the_recompiled_model(bent_map):
    rng = np.random.default_rng(11)
    x = bent_map.nominal * np.exp(0.4 * rng.standard_normal(bent_map.nominal.size))
    got = batch.features(bent_map, x[None])
    lin = hs.load_model("bent_arm", parameters=None).matrices()  # nominal, for the shapes
    asm = assembly.handle_driven("bent_arm", batch.variant_set(bent_map.base, dict(zip(bent_map.symbols, x))))
    from hav_sim.model import linear

    want = linear.linearize(asm.model, asm.driven)
    assert got["M"].shape[1:] == lin.M.shape
    for key in ("M", "C", "K"):
        a, b = got[key][0], getattr(want, key)
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b)), key
    # at the nominal values the map gives the compiled model's own numbers, bit for bit
    nominal = batch.features(bent_map, bent_map.nominal[None])
    assert np.array_equal(nominal["K"][0], lin.K) and np.array_equal(nominal["M"][0], lin.M)


def test_twenty_variants_match_the_single_model_path(tmp_path):
    result = hs.population("bent_arm", n=60, seed=5, variants=True)
    v = result["variants"]
    ms, _ = pop.line_mean_square(pop.for_model("bent_arm"), FREQS)
    accepted = np.flatnonzero(v["accepted"])
    picks = np.random.default_rng(2).choice(accepted.size, 20, replace=False)
    worst = 0.0
    for j in picks:
        ps = batch.variant_set(params.default_set("bent_arm"), dict(zip(v["symbols"], v["values"][accepted[j]])))
        path = tmp_path / f"v{j}.toml"
        path.write_text(params.to_toml(ps))
        model = hs.load_model("bent_arm", parameters=path)
        frf = model.frf(FREQS)
        worst = max(worst, np.max(np.abs(v["dpmi"][j] / frf["dpmi"] - 1)))
        for name, t in frf["transmissibility"].items():
            worst = max(worst, np.max(np.abs(v["transmissibility"][name][j] / t - 1)))
        dens = vpa.power_density(model.assembly, FREQS, 1.0)
        want = vpa.by_substructure(model.assembly, {k: float(d @ ms) for k, d in dens.items()})
        worst = max(worst, max(abs(v["vpa_mw"][k][j] / (1e3 * w) - 1) for k, w in want.items()))
    assert worst < 1e-9, worst


def test_zero_spread_collapses_to_the_nominal_model():
    r = pop.run(_spec(n=64, spread={"default_cv": 0.0}))
    pct = r["summary"]
    assert r["rejected"] == 0 and np.all(r["values"] == r["values"][0])
    assert np.array_equal(r["values"][0], batch.parameter_map("bent_arm", params.default_set("bent_arm")).nominal)
    asm = assembly.handle_driven("bent_arm")
    want = np.abs(biodynamics.dpmi(asm, biodynamics.respond(asm, FREQS)))
    for level in ("p5", "p50", "p95"):
        np.testing.assert_allclose(pct["dpmi_n_s_m"][level], want, rtol=1e-12)
    assert pct["dpmi_n_s_m"]["p5"] == pct["dpmi_n_s_m"]["p95"]
    ms, _ = pop.line_mean_square(r["prepared"].spec, FREQS)
    dens = vpa.power_density(asm, FREQS, 1.0)
    total = 1e3 * sum(float(d @ ms) for d in dens.values())
    assert abs(pct["vpa_mw"]["total"]["p50"] / total - 1) < 1e-12


def test_forces_follow_at_force_and_clamp_to_the_tables():
    fixed = {"distribution": "fixed"}
    r = pop.run(_spec(n=3, grip_n={**fixed, "value": 40.0}, push_n={**fixed, "value": 62.5}))
    want = params.at_force("bent_arm", 40.0, 62.5).si()
    np.testing.assert_allclose(r["values"][0], [want[k] for k in r["prepared"].pm.symbols], rtol=1e-13)
    # beyond the tables the force is clamped to the tabulated span: 70 N grip is 50 N
    r = pop.run(_spec(n=2, grip_n={**fixed, "value": 70.0}, push_n={**fixed, "value": 10.0}))
    want = params.at_force("bent_arm", 50.0, 25.0).si()
    np.testing.assert_allclose(r["values"][1], [want[k] for k in r["prepared"].pm.symbols], rtol=1e-13)
    assert r["drawn"]["grip_n"].tolist() == [50.0, 50.0] and r["drawn"]["push_n"].tolist() == [25.0, 25.0]


def test_body_and_hand_mass_scale_the_masses_by_table_4_1():
    fixed = {"distribution": "fixed"}
    r = pop.run(_spec(n=2, body_mass_kg={**fixed, "value": 86.64}, hand_mass_kg={**fixed, "value": 0.5628}))
    pm = r["prepared"].pm
    nominal = dict(zip(pm.symbols, pm.nominal))
    got = dict(zip(pm.symbols, r["values"][0]))
    for k, q in zip(pm.symbols, pm.quantities):
        factor = 0.5628 / 0.469 if k in pop.HAND_MASSES else 86.64 / 72.2 if q == "mass" else 1.0
        assert got[k] == pytest.approx(factor * nominal[k], rel=1e-13), k


def test_log_normal_spread_has_its_coefficient_of_variation():
    prep = pop.prepare(_spec(n=20000, spread={"k_1": 0.3}))
    values, _ = pop.draw(prep)
    pm = prep.pm
    ratio = values[:, pm.symbols.index("k_1")] / pm.nominal[pm.symbols.index("k_1")]
    assert np.std(ratio) / np.mean(ratio) == pytest.approx(0.3, rel=0.03)
    assert np.median(ratio) == pytest.approx(1.0, abs=0.01)
    others = [i for i, k in enumerate(pm.symbols) if k != "k_1"]
    assert np.all(values[:, others] == pm.nominal[others])


def test_rejected_variants_are_counted(bent_map):
    r = pop.run(_spec(n=400, body_mass_kg={"distribution": "normal", "mean": 72.2, "sd": 50.0}))
    negative = int((r["drawn"]["body_mass_kg"] <= 0).sum())
    assert negative > 0 and r["rejected"] == negative == r["reasons"]["not_positive"]
    feats = batch.features(bent_map, np.tile(bent_map.nominal, (2, 1)))
    feats["K"][1] = -feats["K"][1]  # positive values, but a stiffness matrix that pushes away: not stable
    mask, reasons = batch.accepted(bent_map, np.tile(bent_map.nominal, (2, 1)), feats)
    assert mask.tolist() == [True, False] and reasons["not_stable"] == 1


def test_dask_chunks_give_the_percentiles_of_one_process():
    spec = _spec(n=4000, lines={"points": 4})
    one = pop.run(spec, chunk=4000, workers=1)
    many = pop.run(spec, executor="dask", chunk=300, workers=2)
    assert json.dumps(one["summary"], sort_keys=True) == json.dumps(many["summary"], sort_keys=True)
    # not only the order statistics: every variant's responses, whichever chunk it was in
    for key in ("dpmi", "iso_dpmi"):
        assert np.array_equal(one["responses"][key], many["responses"][key]), key
    assert all(np.array_equal(v, many["responses"]["vpa_mw"][k]) for k, v in one["responses"]["vpa_mw"].items())


def test_iso_model_median_inside_every_band_and_share_is_counted():
    r = hs.population({"model": "iso10068_2012_z", "n": 1000, "seed": 4, "spread": {"default_cv": 0.1}})
    iso = r["iso10068"]
    assert iso["axis"] == "z" and all(iso["median_inside"]), iso["median_inside"]
    # the share inside, recounted from the single-model path for a small population
    small = pop.run(pop.from_dict({"model": "iso10068_2012_z", "n": 12, "seed": 4, "spread": {"default_cv": 0.3}}))
    prep, ref = small["prepared"], small["prepared"].iso
    inside = []
    for i in range(12):
        asm = assembly.handle_driven("iso10068_2012_z", pop.variant_parameters(prep, small["values"], i))
        z = np.abs(biodynamics.dpmi(asm, biodynamics.respond(asm, ref.frequency_hz)))
        inside.append((z >= ref.magnitude_lower) & (z <= ref.magnitude_upper))
    assert small["summary"]["iso10068"]["share_inside"] == pytest.approx(np.mean(inside, axis=0).tolist(), abs=1e-12)


def test_line_spectra_keep_their_band_power():
    spec = _spec(excitation={"tool": "sander"}, lines={"band_hz": [20.0, 400.0], "points": 39})
    f = np.linspace(20.0, 400.0, 39)
    ms, what = pop.line_mean_square(spec, f)
    from hav_sim.excitation import signals

    e = signals.from_config({"type": "tool", "preset": "sander"}, 8.0, spec.seed)
    band = (e.frequencies_hz >= 20.0) & (e.frequencies_hz <= 400.0)
    assert ms.sum() == pytest.approx(np.sum(np.abs(e.phasors[band]) ** 2 / 2), rel=1e-12)
    assert what["kind"] == "tool" and what["a_rms_m_s2"] == pytest.approx(np.sqrt(ms.sum()))


def test_one_variant_in_the_time_domain_matches_its_dpmi(tmp_path):
    """The virtual shaker (multisine, RK4) on one drawn variant: its DPMI within 0.5 % at 10 lines."""
    r = pop.run(_spec(n=5))
    ps = pop.variant_parameters(r["prepared"], r["values"], 3)
    (tmp_path / "variant.toml").write_text(params.to_toml(ps))
    scn = scenario.parse(
        f"""
[model]
hand_arm = "bent_arm"
params = "{tmp_path / "variant.toml"}"
[excitation]
type = "multisine"
band_hz = [10.0, 100.0]
resolution_hz = 10.0
a_rms = 20.0
[simulation]
duration_s = 1.1
settle_s = 1.0
integrator = "RK4"
timestep_s = 1e-4
seed = 3
"""
    )
    prep = pipeline.build(scn)
    fs, f = scn.simulation.output_rate_hz, prep.excitation.frequencies_hz
    groups = simulate.channel_groups(prep.driven)
    blocks = list(simulate.run(prep.driven, prep.excitation, scn.simulation.duration_s, fs, 0.5))
    ch = {
        c.name: np.concatenate([b.data[t][:, j] for b in blocks]) for t, cs in groups.items() for j, c in enumerate(cs)
    }
    n, bins = int(round(0.1 * fs)), np.rint(f * 0.1).astype(int)
    acc = np.fft.rfft(ch["drive_acc_z"][-n:])[bins]
    z_time = np.fft.rfft(ch["driving_point_force_z"][-n:])[bins] / (acc / (2j * np.pi * f))
    z_freq = batch.evaluate(r["prepared"].pm, r["values"][3:4], f)["dpmi"][0]
    assert f.size == 10
    assert np.max(np.abs(z_time / z_freq - 1)) < 5e-3, np.max(np.abs(z_time / z_freq - 1))


def test_spec_errors_are_one_line_naming_the_field(tmp_path):
    cases = {
        "grip_n.distribution": {"grip_n": {"distribution": "gamma"}},
        "grip_n.sd": {"grip_n": {"distribution": "normal", "mean": 30.0}},
        "spread.k_1": {"spread": {"k_1": -0.1}},
        "lines.points": {"lines": {"points": 1}},
        "excitation": {"excitation": {"psd": 1.0, "tool": "sander"}},
        "colour": {"colour": 1},
    }
    for field, extra in cases.items():
        with pytest.raises(HavSimError) as exc:
            _spec(**extra)
        assert str(exc.value).startswith(field) and "\n" not in str(exc.value), str(exc.value)
    for field, doc in {
        "spread.k_99": {"model": "bent_arm", "spread": {"k_99": 0.1}},
        "grip_n": {"model": "iso10068_2012_z", "grip_n": {"distribution": "fixed", "value": 30.0}},
        "hand_mass_kg": {"model": "iso10068_2012_z", "hand_mass_kg": {"distribution": "fixed", "value": 0.4}},
    }.items():
        with pytest.raises(HavSimError, match=rf"^{field}: "):
            pop.prepare(pop.from_dict(doc))


def test_cli_reports_json_and_writes_the_figure(tmp_path):
    plot = tmp_path / "population.png"
    res = run_cli("population", "bent_arm", "--n", "100", "--seed", "2", "--json", "--plot", str(plot))
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert (doc["n"], doc["rejected"], doc["lines"]) == (100, 0, 99) and doc["compute_s"] > 0
    assert doc["direct_solves"] == 0  # every bent-arm variant passes the batch kernel's guard
    assert set(doc["percentiles"]["vpa_mw"]) >= {"fingers", "palm", "total"}
    assert len(doc["iso10068"]["share_inside"]) == 18 and plot.stat().st_size > 0
    again = run_cli("population", "bent_arm", "--n", "100", "--plot", str(plot))
    assert again.returncode == 2 and "--force" in again.stderr and again.stderr.count("\n") == 1


def _stable(rng: np.random.Generator, n: int, nv: int, damping: float, band: bool = False) -> tuple:
    """n random passive systems: positive definite mass and stiffness, positive semi-definite damping."""

    def spd(scale, floor):
        a = rng.standard_normal((n, nv, nv))
        if band:  # a chain: each coordinate tied to its neighbours only (the hand-arm's pattern)
            a = a * (np.abs(np.subtract.outer(np.arange(nv), np.arange(nv))) <= 1)
        return scale * (a @ a.transpose(0, 2, 1) + floor * np.eye(nv))

    return spd(1.0, 0.5), spd(damping, 0.0), spd(4e4, 0.1)


def _near_repeated(n: int) -> tuple:
    """Two equal lightly damped oscillators on the handle, coupled by a spring 1e-7 of theirs: twin modes."""
    k, c = 4e4, np.array([2.0, 2.0])
    K = np.zeros((n, 3, 3))
    K[:, 0, 0], K[:, 1:, 1:] = 2 * k, k * np.array([[1 + 1e-7, -1e-7], [-1e-7, 1 + 1e-7]])
    K[:, 0, 1:] = K[:, 1:, 0] = -k
    M = np.tile(np.eye(3), (n, 1, 1)) * (1.0 + 1e-3 * np.arange(n))[:, None, None]
    C = K / k * c[0]
    return M, C, K


@pytest.mark.parametrize("case", ["dense", "banded", "lightly damped", "near-repeated"])
def test_vectorized_kernel_matches_the_direct_solve(case):
    from hav_sim.frequency import _batch

    rng = np.random.default_rng(3)
    systems = {
        "dense": lambda: _stable(rng, 40, 6, 5.0),
        "banded": lambda: _stable(rng, 40, 8, 5.0, band=True),
        "lightly damped": lambda: _stable(rng, 40, 6, 1e-4, band=True),
        "near-repeated": lambda: _near_repeated(20),
    }
    M, C, K = systems[case]()
    f = np.geomspace(0.5, 300.0, 80)  # across every mode (about 2-100 Hz)
    want = _batch.base_motion(M, C, K, 0, f)
    got, direct = _batch.base_motion_vectorized(M, C, K, 0, f)
    assert direct.sum() < len(M)  # most variants by the elimination itself
    assert np.max(np.abs(got - want) / np.abs(want)) < 1e-10
    # a variant's response does not depend on its chunk (here, chunks of one variant)
    again, _ = _batch.base_motion_vectorized(M, C, K, 0, f, max_bytes=1)
    assert np.array_equal(again, got)
    # linear functionals formed in the kernel (differences of coordinates, as tendon stretches)
    P = np.eye(M.shape[1])[1:] - np.eye(M.shape[1])[:-1]
    y, direct_p = _batch.base_motion_vectorized(M, C, K, 0, f, project=P)
    assert np.array_equal(direct_p, direct)
    assert np.all(np.abs(y - want @ P.T) <= 1e-10 * (np.abs(want) @ np.abs(P).T))


def test_vectorized_kernel_guard_sends_a_small_pivot_to_the_direct_solve():
    """At the resonance of the first free coordinate alone its pivot is j w c, tiny: a multiplier > 1."""
    from hav_sim.frequency import _batch

    k, f = 4e4, np.array([10.0, np.sqrt(4e4) / (2 * np.pi), 80.0])
    M = np.tile(np.eye(3), (3, 1, 1))
    K = np.tile(k * np.array([[1.0, -1.0, 0.0], [-1.0, 1.0, -0.5], [0.0, -0.5, 1.0]]), (3, 1, 1))
    C = np.tile(np.diag([0.0, 1e-9, 1.0]), (3, 1, 1))
    C[1:, 1, 1] = 50.0  # well damped: the same pivot is large
    got, direct = _batch.base_motion_vectorized(M, C, K, 0, f)
    assert direct.tolist() == [True, False, False]
    want = _batch.base_motion(M, C, K, 0, f)
    assert np.max(np.abs(got - want) / np.abs(want)) < 1e-10
    assert np.array_equal(got[0], want[0])  # that variant is the direct solve's, bit for bit
    P = np.array([[-1.0, 1.0, 0.0], [0.0, -1.0, 1.0]])
    y, direct_p = _batch.base_motion_vectorized(M, C, K, 0, f, project=P)
    assert direct_p.tolist() == direct.tolist() and np.array_equal(y[0], want[0] @ P.T)
