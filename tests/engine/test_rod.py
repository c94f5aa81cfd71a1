"""The Saint-Venant rod (hav_sim.engine.rod) against the closed forms of stress waves.

Every figure is measured on the compiled MuJoCo model: the modes from its linearization
(hav_sim.model.linear), the impacts by stepping it with mujoco.rollout (RK4). References:
the rod's modes n c / 2L; an equal-impedance striker on a long rod gives a rectangular
force pulse Z v / 2 of duration 2 L_s / c and stops; a rigid mass m on a long rod slows
as v0 exp(-t Z / m); an elastic impact keeps the energy (Z = rho c A, c = sqrt(E / rho)).
"""

import math

import mujoco
import numpy as np
import pytest
from mujoco import rollout
from scipy import linalg

from hav_sim.engine import rod
from hav_sim.errors import HavSimError
from hav_sim.model import linear

D_M = 0.018  # SDS-max shank
V_M_S = 10.0  # impact speed
STEEL_C = math.sqrt(210e9 / 7850.0)  # the bar wave speed, computed here from E and rho
STEEL_Z = 7850.0 * STEEL_C * math.pi * D_M**2 / 4


def _spec() -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = [0.0, 0.0, 0.0]
    return spec


def _roll(model: mujoco.MjModel, qpos0: np.ndarray, qvel0: np.ndarray, nstep: int):
    """Time, qpos and qvel of a rollout from (qpos0, qvel0), the initial state first."""
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = qpos0, qvel0
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, state, kind)
    states, _ = rollout.rollout(model, data, state[None], nstep=nstep)
    x = np.vstack([state[None], states[0]])
    return x[:, 0], x[:, 1 : 1 + model.nq], x[:, 1 + model.nq : 1 + model.nq + model.nv]


def _tendon_forces(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """Each tendon's spring force (positive: pushing apart) from the compiled model's own fields."""
    coefs = np.array([linear.tendon_coefficients(model, model.tendon(i).name) for i in range(model.ntendon)])
    length = qpos @ coefs.T
    lo, hi = model.tendon_lengthspring[:, 0], model.tendon_lengthspring[:, 1]
    stretch = np.where(length < lo, length - lo, np.where(length > hi, length - hi, 0.0))
    return -model.tendon_stiffness.ravel() * stretch


def _energy(model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """Kinetic plus spring energy of every state, from the compiled model's masses and springs."""
    mass = model.body_mass[model.jnt_bodyid[model.dof_jntid]]
    k = model.tendon_stiffness.ravel()
    force = _tendon_forces(model, qpos)
    return 0.5 * (qvel**2) @ mass + 0.5 * np.sum(np.where(k > 0, force**2 / np.where(k > 0, k, 1.0), 0.0), axis=1)


def test_masses_and_lengths_follow_from_geometry_and_steel():
    area = math.pi * 0.018**2 / 4
    assert rod.rod_mass(0.018, 0.30) == pytest.approx(7850.0 * area * 0.30, rel=1e-12)
    # A 0.3-0.6 kg striker in a 40 mm bore is 30-61 mm of steel.
    assert rod.striker_length(0.3, 0.040) == pytest.approx(0.3 / (7850.0 * math.pi * 0.02**2), rel=1e-12)
    assert 1e3 * rod.striker_length(0.6, 0.040) == pytest.approx(60.8, abs=0.05)
    assert rod.wave_speed() == pytest.approx(STEEL_C, rel=1e-12)
    assert rod.impedance(D_M) == pytest.approx(STEEL_Z, rel=1e-12)
    spec = _spec()
    r = rod.add_rod(spec, spec.worldbody, "chisel", 0.018, 0.30, 16)
    model = spec.compile()
    # 0.30 m in 16 segments: m = rho A dx = 37.5 g, k = E A / dx = 2.85e9 N/m.
    assert model.nbody - 1 == model.njnt == 16 and model.ntendon == 15
    np.testing.assert_allclose(model.body_mass[1:], 7850.0 * area * 0.30 / 16, rtol=1e-12)
    np.testing.assert_allclose(model.tendon_stiffness.ravel(), 210e9 * area / (0.30 / 16), rtol=1e-12)
    assert model.body_mass.sum() == pytest.approx(rod.rod_mass(0.018, 0.30), rel=1e-12)
    assert (r.segment_mass_kg, r.segment_stiffness_n_m) == pytest.approx((0.0375, 2.85e9), rel=3e-3)


@pytest.mark.parametrize("segments", [16, 32])
def test_free_free_modes_are_n_c_over_2l(segments):
    length = 0.30
    spec = _spec()
    rod.add_rod(spec, spec.worldbody, "chisel", D_M, length, segments, axis=(1.0, 0.0, 0.0))
    M, _, K = linear.system_matrices(spec.compile())
    f_hz = np.sqrt(np.clip(linalg.eigh(K, M, eigvals_only=True), 0.0, None)) / (2 * np.pi)
    # The chain's own closed form, to rounding, and the rigid mode at zero.
    np.testing.assert_allclose(f_hz, rod.chain_frequencies(length, segments), rtol=0, atol=1e-6 * f_hz[-1])
    assert f_hz[0] < 1e-5 * f_hz[1]  # zero to the linearization's finite differences
    n = np.arange(1, segments)
    error = f_hz[1:] / (n * STEEL_C / (2 * length)) - 1.0
    # The rod's modes n c / 2L: within 1 % for n up to 0.15 N (-0.16 % for the first at N = 16) ...
    good = n <= 0.15 * segments
    assert np.all(np.abs(error[good]) < 0.01), error[good]
    assert abs(error[0]) < 0.002 * (16 / segments) ** 2  # 0.2 % at N = 16, falling as 1/N^2
    # ... and beyond that the chain's dispersion shows (mode 3 at N = 16 is 1.4 % low).
    assert error[3 * segments // 16 - 1] < -0.01


def test_segments_for_a_band_resolve_it_and_no_fewer_do():
    length, tol = 0.30, 0.01
    f_max = 3 * STEEL_C / (2 * length) * (1 + 1e-9)  # the third mode is the last in the band
    n = rod.rod_segments(length, f_max, tol)
    assert n == 20  # 3 pi / 2N <= x*, sin(x*) / x* = 0.99, x* = 0.2452
    for segments, ok in ((n, True), (n - 1, False)):
        spec = _spec()
        rod.add_rod(spec, spec.worldbody, "chisel", D_M, length, segments)
        M, _, K = linear.system_matrices(spec.compile())
        f_hz = np.sqrt(np.clip(linalg.eigh(K, M, eigvals_only=True), 0.0, None))[1:] / (2 * np.pi)
        ref = np.arange(1, segments) * STEEL_C / (2 * length)
        band = ref <= f_max
        assert bool(np.all(np.abs(f_hz[band] / ref[band] - 1) <= tol)) is ok, (segments, f_hz[band] / ref[band])


def _striker_on_rod(segments: int, fraction: float):
    """A 0.1 m striker at 10 m/s on a 0.4 m rod of equal area and segments, faces just closing."""
    ls, gap = 0.10, 1e-4
    spec = _spec()
    striker = rod.add_rod(spec, spec.worldbody, "striker", D_M, ls, segments, axis=(1, 0, 0), pos=(-ls - gap, 0, 0))
    chisel = rod.add_rod(spec, spec.worldbody, "chisel", D_M, 4 * ls, 4 * segments, axis=(1, 0, 0))
    k_face = rod.face_stiffness(striker, chisel)
    rod.add_face_contact(spec, "face", striker, chisel, gap, k_face)
    spec.option.timestep = h = striker.timestep(fraction)
    model = spec.compile()
    qpos, qvel = np.zeros(model.nq), np.zeros(model.nv)
    qpos[:segments], qvel[:segments] = gap, V_M_S  # the gap closed at t = 0
    duration = 2 * ls / STEEL_C
    t, q, v = _roll(model, qpos, qvel, int(2.5 * duration / h))
    force = _tendon_forces(model, q)[:, model.tendon("face").id]
    return model, striker, t, q, v, force, duration


def _half_amplitude_crossings(t, force, level):
    """First rise through and last fall through ``level``, interpolated between steps."""
    above = np.flatnonzero(force > level)
    i, j = above[0], above[-1]
    rise = t[i - 1] + (level - force[i - 1]) / (force[i] - force[i - 1]) * (t[i] - t[i - 1])
    fall = t[j] + (force[j] - level) / (force[j] - force[j + 1]) * (t[j + 1] - t[j])
    return rise, fall


def test_equal_impedance_striker_gives_the_rectangular_pulse_and_stops():
    model, striker, t, q, v, force, duration = _striker_on_rod(16, 0.25)
    amplitude = STEEL_Z * V_M_S / 2  # 51.7 kN
    rise, fall = _half_amplitude_crossings(t, force, amplitude / 2)
    # Duration 2 L_s / c = 38.7 us, to within one segment's transit dx / c (3.1 % at N = 16):
    # measured +2.1 % (+0.9 % at N = 32); the chain smears the unloading front over a few dx.
    assert fall - rise == pytest.approx(duration, abs=striker.segment_length_m / STEEL_C)
    plateau = (t > rise + 0.2 * duration) & (t < rise + 0.8 * duration)
    # Amplitude Z v / 2 as the plateau's mean: measured +0.3 %; the lumped chain rings about
    # it (the dispersion of its highest modes, up to +45 % at the front), hence the mean.
    assert force[plateau].mean() == pytest.approx(amplitude, rel=0.01)
    assert np.all(force >= 0.0)  # the face never pulls
    assert np.all(force[t > fall + 0.1 * duration] == 0.0)  # and it has opened for good
    # The striker is left nearly at rest: its mean speed -1.3 % of v at N = 16 (a chain's residue, ~ 0.2 / N).
    v_striker = v[-1, : striker.segments].mean()
    assert abs(v_striker) < 0.02 * V_M_S
    # The momentum went into the rod: the pulse's impulse is m_s (v - v_striker).
    impulse = np.sum(0.5 * (force[1:] + force[:-1]) * np.diff(t))
    assert impulse == pytest.approx(striker.mass_kg * (V_M_S - v_striker), rel=1e-3)


def test_impact_of_elastic_rods_keeps_the_energy():
    model, striker, t, q, v, force, duration = _striker_on_rod(16, 0.25)
    energy = _energy(model, q, v)
    e0 = 0.5 * striker.mass_kg * V_M_S**2  # 10 J: the blow of a 0.2 kg striker
    assert energy[0] == pytest.approx(e0, rel=1e-9)
    # Elastic: no damper anywhere; what is lost is RK4's numerical damping of the chain's
    # highest modes (measured -0.19 % at 0.25 of the stability limit, -1.4 % at 0.5).
    assert np.max(np.abs(energy / e0 - 1.0)) < 0.005
    # Nearly all of it has left the striker as a wave: the striker keeps 1.1 % at N = 16
    # (0.7 % at N = 32), almost all as ringing of its own chain, not as motion.
    s = slice(0, striker.segments)
    kept = 0.5 * striker.segment_mass_kg * np.sum(v[-1, s] ** 2)
    kept += 0.5 * striker.segment_stiffness_n_m * np.sum(np.diff(q[-1, s]) ** 2)
    assert kept < 0.02 * e0


def test_rigid_mass_on_a_long_rod_decays_with_m_over_z():
    mass, length, segments = 0.5, 0.5, 32
    spec = _spec()
    body = spec.worldbody.add_body(name="mass", pos=[-0.01, 0, 0])
    body.mass, body.inertia, body.explicitinertial = mass, [1e-4] * 3, True
    body.add_joint(name="x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    chisel = rod.add_rod(spec, spec.worldbody, "chisel", D_M, length, segments, axis=(1, 0, 0))
    rod.add_face_contact(spec, "face", "x", chisel, 0.0, rod.face_stiffness(None, chisel))
    spec.option.timestep = h = chisel.timestep()
    model = spec.compile()
    qvel = np.zeros(model.nv)
    qvel[0] = V_M_S
    echo = 2 * length / STEEL_C  # the wave reflected at the far end returns at 2 L / c
    t, _, v = _roll(model, np.zeros(model.nq), qvel, int(echo / h))
    tau = mass / STEEL_Z  # 48.4 us
    fit = (t > 5 * chisel.segment_length_m / STEEL_C) & (t < 2 * tau)
    slope = np.polyfit(t[fit], np.log(v[fit, 0]), 1)[0]
    # tau measured within +0.14 % (N = 32); v(t) within 0.8 % of v0 until the echo.
    assert -1.0 / slope == pytest.approx(tau, rel=0.01)
    early = t < echo - 2 * chisel.segment_length_m / STEEL_C
    assert np.max(np.abs(v[early, 0] - V_M_S * np.exp(-t[early] / tau))) < 0.015 * V_M_S


def test_face_contact_is_one_sided_and_linear():
    spec = _spec()
    a = rod.add_rod(spec, spec.worldbody, "a", D_M, 0.1, 8, axis=(1, 0, 0), pos=(-0.1 - 1e-3, 0, 0))
    b = rod.add_rod(spec, spec.worldbody, "b", D_M, 0.1, 8, axis=(1, 0, 0))
    k = rod.face_stiffness(a, b, 5e9)
    # Half segments 2 E A / dx on each side and the face, in series.
    assert 1 / k == pytest.approx(2 / (2 * 210e9 * math.pi * D_M**2 / 4 / 0.0125) + 1 / 5e9, rel=1e-12)
    rod.add_face_contact(spec, "face", a, b, 1e-3, k)
    model = spec.compile()
    data = mujoco.MjData(model)
    for closing, expected in ((0.5e-3, 0.0), (1e-3, 0.0), (1e-3 + 2e-6, k * 2e-6)):
        data.qpos[:] = 0.0
        data.qpos[: a.segments] = closing  # move rod a rigidly towards b
        mujoco.mj_forward(model, data)
        assert data.qfrc_passive[a.segments] == pytest.approx(expected, rel=1e-9, abs=1e-9)  # pushes b forward
        assert data.qfrc_passive[a.segments - 1] == pytest.approx(-expected, rel=1e-9, abs=1e-9)


def test_timestep_is_the_rk4_stability_limit():
    length, segments = 0.30, 16
    limit = rod.rod_timestep(length, segments, fraction=1.0)
    # sqrt(2) dx / c for the 0.30 m, 16-segment chisel: 5.13 us.
    assert limit == pytest.approx(math.sqrt(2) * (length / segments) / STEEL_C, rel=1e-12)
    spec = _spec()
    rod.add_rod(spec, spec.worldbody, "chisel", D_M, length, segments)
    qpos = 1e-6 * (-1.0) ** np.arange(segments)  # the zig-zag: the chain's fastest mode
    for factor, stable in ((0.98, True), (1.05, False)):
        spec.option.timestep = factor * limit
        model = spec.compile()
        _, q, _ = _roll(model, qpos, np.zeros(segments), 2000)
        # Unstable, it grows until MuJoCo resets the diverged state to zero: hence the whole history.
        assert bool(np.max(np.abs(q)) < 2e-6) is stable, factor


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"diameter_m": 0.0}, "diameter_m"),
        ({"diameter_m": -0.018}, "diameter_m"),
        ({"diameter_m": float("nan")}, "diameter_m"),
        ({"length_m": 0.0}, "length_m"),
        ({"segments": 3}, "segments"),
        ({"segments": 16.0}, "segments"),
        ({"youngs_modulus_pa": 2e6}, "youngs_modulus_pa"),
        ({"axis": (0, 0, 0)}, "axis"),
        ({"name": "../x"}, "name"),
    ],
)
def test_bad_geometry_is_a_one_line_error(kwargs, field):
    spec = _spec()
    args = {"name": "chisel", "diameter_m": D_M, "length_m": 0.3, "segments": 16} | kwargs
    with pytest.raises(HavSimError) as err:
        rod.add_rod(spec, spec.worldbody, **args)
    assert "\n" not in str(err.value) and str(err.value).startswith(field)


def test_bad_contact_and_clashing_names_are_one_line_errors():
    spec = _spec()
    a = rod.add_rod(spec, spec.worldbody, "a", D_M, 0.1, 8)
    for call, field in (
        (lambda: rod.add_rod(spec, spec.worldbody, "a", D_M, 0.1, 8), "name"),
        (lambda: rod.add_rod(spec, "nobody", "b", D_M, 0.1, 8), "parent"),
        (lambda: rod.add_face_contact(spec, "f", a, a, -1e-3, 1e10), "gap_m"),
        (lambda: rod.add_face_contact(spec, "f", a, a, 0.0, 1e3), "stiffness_n_m"),
        (lambda: rod.add_face_contact(spec, "f", "no_joint", a, 0.0, 1e10), "rear"),
        (lambda: rod.face_stiffness(None, None), "face_n_m"),
        (lambda: rod.striker_length(0.0, 0.04), "mass_kg"),
        (lambda: rod.rod_timestep(0.3, 16, fraction=1.5), "fraction"),
    ):
        with pytest.raises(HavSimError) as err:
            call()
        assert "\n" not in str(err.value) and str(err.value).startswith(field), str(err.value)


def test_the_tool_timestep_rule_takes_the_rods_fastest_mode(tmp_path):
    from hav_sim.engine import _timestep, simulate
    from hav_sim.model import assembly, registry

    # the physical hammer with every face elastic (the tip's restitution 0.2 set to 1): no lumped
    # contact is left to bound the step, so the chisel rod's fastest mode must
    text = registry.model_file("chipping_hammer_physical").read_text()
    elastic = text.replace(
        'name="hav:restitution:chisel_anvil" data="0.2"', 'name="hav:restitution:chisel_anvil" data="1"'
    )
    assert elastic != text
    path = tmp_path / "elastic_faces.xml"
    path.write_text(elastic)
    point = simulate.ToolPoint(1830.0, 78.0)
    dm = simulate.prepare(assembly.tool_held(path, "bent_arm"), "RK4", None, point)
    rods = _timestep.rod_steps(dm.model)
    # each rod's h = 0.2 sqrt(2) dx / c (a fifth of RK4's limit): the 0.30 m chisel in 8
    # segments, the 0.33 kg striker (39.1 mm in the 37 mm bore, v2) in 4
    dx = {"chisel": 0.30 / 8, "striker": rod.striker_length(0.33, 0.037) / 4}
    assert rods == {k: pytest.approx(0.2 * math.sqrt(2.0) * v / rod.wave_speed(), rel=1e-12) for k, v in dx.items()}
    h, rule = _timestep.tool_timestep(dm, 1e4)
    # the largest whole fraction of the 0.1 ms output period within the striker's
    assert h == pytest.approx(1e-4 / math.ceil(1e-4 / rods["striker"]), rel=1e-12)
    assert "set by the rods limit" in rule and "rod striker" in rule
    # a lumped tool declares no rods: its rule is the contact's, as before
    lumped = simulate.prepare(assembly.tool_held("chipping_hammer", "bent_arm"), "RK4", None, point)
    assert _timestep.rod_steps(lumped.model) == {}
    assert "rods" not in _timestep.tool_timestep(lumped, 1e4)[1]
