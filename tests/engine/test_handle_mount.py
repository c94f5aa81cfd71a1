"""The handle and housing elements (hav_sim.engine.handle_mount, hav_sim.engine.housing), each
against its closed form.

Every figure is measured on the compiled MuJoCo model: its linearization (hav_sim.model.linear)
or a rollout (RK4). References, all written here: the isolator's base-excited and free two-mass
transmissibility; the first bending frequency of an Euler-Bernoulli leg carrying a tip mass
(cantilever: 1 + cos l cosh l + mu l (cos l sinh l - sin l cosh l) = 0; guided: its 2 x 2
determinant); the free-free beam's exact receptance, solved from the beam equation with a point
force or couple (eight boundary and jump conditions), and its modal series; a rigid body's
a = F / m and alpha = F e / I.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from mujoco import rollout
from scipy.optimize import brentq

from hav_sim.engine import handle_mount as hm
from hav_sim.engine import housing as hs
from hav_sim.errors import HavSimError
from hav_sim.model import linear

HOUSING_KG, HANDLE_KG = 6.0, 0.6  # an SDS-max housing and its isolated D-handle
K_N_M, ZETA = 1e4, 0.1  # the free pair's mode at 21.5 Hz, 10 % damped
BEAM_M, EI_N_M2 = 0.4, 70e9 * math.pi * (0.080**4 - 0.074**4) / 64  # an 80 mm tube of 3 mm aluminium
OFFSET_M = 0.045  # centre of mass off the bore axis


def _spec(step_s: float = 1e-4) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.option.timestep = step_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = [0.0, 0.0, 0.0]
    return spec


def _two_mass(step_s: float = 1e-4, riding: bool = False):
    """A housing on a slide joint ``x`` with a handle on the isolator; a motor drives ``x``.

    The handle's slide lives in the world (its coordinate absolute, the mount u - x) or, riding,
    in the housing (its coordinate the mount's deflection).
    """
    spec = _spec(step_s)
    body = spec.worldbody.add_body(name="housing", mass=HOUSING_KG, inertia=[1e-2] * 3)
    body.explicitinertial = True
    body.add_joint(name="x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
    where = {"housing_terms": {}, "parent": "housing"} if riding else {"housing_terms": {"x": 1.0}}
    iso = hm.add_handle_isolator(spec, "handle", HANDLE_KG, K_N_M, ZETA, housing_mass_kg=HOUSING_KG, **where)
    spec.add_actuator(name="push", target="x", trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=[1, 0, 0, 0, 0, 0])
    return spec.compile(), iso


def _dynamic_matrix(lin: linear.LinearModel, freqs_hz: np.ndarray) -> np.ndarray:
    w = 2.0 * np.pi * np.asarray(freqs_hz)[:, None, None]
    return lin.K[None] - w**2 * lin.M[None] + 1j * w * lin.C[None]


def test_isolator_stiffness_from_geometry_and_frequency():
    # a coil spring G d^4 / (8 D^3 n), a rubber shear block (E / 3) A / t, a target frequency
    assert hm.coil_spring_stiffness(2e-3, 16e-3, 8.0) == pytest.approx(79.3e9 * 2e-3**4 / (8 * 16e-3**3 * 8), rel=1e-14)
    e_50 = 0.0981 * (56 + 7.62336 * 50) / (0.137505 * (254 - 2.54 * 50)) * 1e6  # Gent, 50 Shore A
    assert hm.shear_mount_stiffness(50.0, 4e-4, 0.01) == pytest.approx(e_50 / 3 * 4e-4 / 0.01, rel=1e-12)
    mu = HOUSING_KG * HANDLE_KG / (HOUSING_KG + HANDLE_KG)
    assert hm.isolator_stiffness(HANDLE_KG, 20.0, HOUSING_KG) == pytest.approx(mu * (40 * math.pi) ** 2, rel=1e-14)
    assert hm.damping_coefficient(K_N_M, mu, ZETA) == pytest.approx(2 * ZETA * math.sqrt(K_N_M * mu), rel=1e-14)


def test_base_excited_transmissibility_from_the_linearization():
    model, iso = _two_mass()
    freqs = np.logspace(0, 3, 61)
    lin = linear.linearize(model, "x")  # the housing's motion prescribed
    q = linear.base_motion_response(lin, freqs)
    measured = q[:, lin.dof_names.index(iso.joint)]  # the handle's slide is absolute (in the world)
    w = 2 * np.pi * freqs
    k, c = linear.tendon_stiffness_damping(model, iso.tendon)
    reference = (k + 1j * w * c) / (k - w**2 * HANDLE_KG + 1j * w * c)
    # measured 5e-16 at most; a handle 1 % heavier is off by far more than 1e-6
    assert np.max(np.abs(measured / reference - 1.0)) < 1e-6
    heavier = (k + 1j * w * c) / (k - w**2 * 1.01 * HANDLE_KG + 1j * w * c)
    assert np.max(np.abs(measured / heavier - 1.0)) > 0.01
    # it isolates above sqrt(2) f_n and amplifies below
    f_n = math.sqrt(K_N_M / HANDLE_KG) / (2 * math.pi)
    assert np.all(np.abs(measured[freqs > 1.5 * f_n]) < 1.0) and np.all(np.abs(measured[freqs < 1.3 * f_n]) > 1.0)


def _free_reference(freqs_hz: np.ndarray, c: float) -> np.ndarray:
    """The handle's motion per unit force on the free housing, X2 / F = (k + j w c) / D."""
    w = 2 * np.pi * freqs_hz
    z = K_N_M + 1j * w * c
    return z / (-(w**2) * ((HOUSING_KG + HANDLE_KG) * z - w**2 * HOUSING_KG * HANDLE_KG))


@pytest.mark.parametrize("riding", [False, True], ids=["handle-in-world", "handle-riding-on-housing"])
def test_free_two_mass_isolation_from_the_linearization(riding):
    model, iso = _two_mass(riding=riding)
    lin = linear.linearize(model, None)
    freqs = np.logspace(0, 3, 61)
    force = np.zeros(model.nv)
    force[lin.dof_names.index("x")] = 1.0
    x = np.linalg.solve(_dynamic_matrix(lin, freqs), np.broadcast_to(force, (freqs.size, model.nv))[..., None])[..., 0]
    handle = x[:, lin.dof_names.index(iso.joint)] + (x[:, lin.dof_names.index("x")] if riding else 0.0)
    c = iso.damping_n_s_m
    assert np.max(np.abs(handle / _free_reference(freqs, c) - 1.0)) < 1e-6  # measured 1e-14
    # against the rigidly bolted handle, -F / ((M + m) w^2): the two-mass isolation ratio
    ratio = handle * -((2 * np.pi * freqs) ** 2) * (HOUSING_KG + HANDLE_KG)
    np.testing.assert_allclose(ratio, hm.free_isolation(freqs, HOUSING_KG, HANDLE_KG, K_N_M, c), rtol=1e-6)
    # its one elastic mode at sqrt(k (M + m) / (M m)), with the damping ratio asked for
    poles = np.linalg.eigvals(
        np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(lin.M, lin.K), -np.linalg.solve(lin.M, lin.C)]])
    )
    elastic = poles[np.abs(poles) > 1.0]
    w_n = math.sqrt(K_N_M * (HOUSING_KG + HANDLE_KG) / (HOUSING_KG * HANDLE_KG))
    assert np.abs(elastic) == pytest.approx([w_n, w_n], rel=1e-9)
    assert -elastic.real / np.abs(elastic) == pytest.approx([ZETA, ZETA], rel=1e-9)


def test_time_domain_response_at_the_blow_rate_and_around_it():
    step = 2e-4
    model, iso = _two_mass(step)
    freqs = np.array([8.0, 21.5, 30.5, 61.0])  # below, at the isolator's mode, the blow rate, its harmonic
    nstep = int(round(1.2 / step))  # 1.2 s: the transient (decay rate zeta w_n = 13.5 /s) leaves 1e-7
    t_mid = (np.arange(nstep) + 0.5) * step  # the force held over a step at its midpoint value
    ctrl = np.sin(2 * np.pi * freqs[:, None] * t_mid)[:, :, None]
    data = mujoco.MjData(model)
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, state0, kind)
    states, _ = rollout.rollout(model, data, np.tile(state0, (freqs.size, 1)), ctrl, nstep=nstep)
    t, handle = states[:, :, 0], states[:, :, 1 + model.joint(iso.joint).qposadr[0]]
    measured = []
    for i, f in enumerate(freqs):
        last = t[i] > t[i, -1] - math.ceil(0.25 * f) / f  # whole periods, at least a quarter second
        tt = t[i, last]
        basis = np.column_stack([np.ones_like(tt), tt, np.sin(2 * np.pi * f * tt), np.cos(2 * np.pi * f * tt)])
        coef = np.linalg.lstsq(basis, handle[i, last], rcond=None)[0]  # drift of the free pair, then the line
        measured.append(coef[2] + 1j * coef[3])  # x = Im(X e^{j w t}) under F = sin(w t)
    error = np.abs(np.array(measured) / _free_reference(freqs, iso.damping_n_s_m) - 1.0)
    assert np.all(error < 0.01), error  # measured 4e-6 (8 Hz) to 2.4e-4 (61 Hz)


def _leg_root(ends: str, mu: float) -> float:
    """First root lambda = beta L of an Euler-Bernoulli leg (clamped root) carrying mu times its mass at its end."""

    def det(lam):
        ch, sh, c, s = np.cosh(lam), np.sinh(lam), np.cos(lam), np.sin(lam)
        if ends == "cantilever":
            value = 1 + c * ch + mu * lam * (c * sh - s * ch)
        else:  # end slope 0 and the mass's inertia against the shear, W(0) = W'(0) = 0
            value = (sh + s) * (ch + c + mu * lam * (sh - s)) - (ch - c) * (sh - s + mu * lam * (ch - c))
        return value / ch**2

    grid = np.linspace(1e-3, 3.0, 3001)
    j = int(np.argmax(np.sign(det(grid[1:])) != np.sign(det(grid[:-1]))))
    return brentq(det, grid[j], grid[j + 1], xtol=1e-14)


@pytest.mark.parametrize("ends", ["cantilever", "guided"])
@pytest.mark.parametrize("material, bar_kg", [("pa6_gf30", 0.02), ("pa6_gf30", 0.15), ("aluminium", 1.0)])
def test_leg_mode_against_the_euler_bernoulli_leg(ends, material, bar_kg):
    leg = hm.HandleLeg(0.08, 0.02, 0.012, bar_kg, material=material, ends=ends)
    spec = _spec()
    grip = hm.add_leg_mode(spec, "grip", leg, {}, damping_ratio=0.0)
    lin = linear.linearize(spec.compile(), None)
    f_model = math.sqrt(lin.K[0, 0] / lin.M[0, 0]) / (2 * math.pi)
    assert f_model == pytest.approx(leg.frequency_hz, rel=1e-9) == grip.frequency_hz
    e, rho = hm.LEG_MATERIALS[material]
    leg_kg = rho * 0.02 * 0.012 * 0.08
    ei = e * 0.02 * 0.012**3 / 12
    lam = _leg_root(ends, bar_kg / leg_kg)
    f_beam = lam**2 * math.sqrt(ei / (leg_kg * 0.08**3)) / (2 * math.pi)
    # Rayleigh's one-coordinate estimate is an upper bound, at most 1.5 % (cantilever) and
    # 1.6 % (guided) high as the bar vanishes; measured +0.08 / +0.17 % at 20 g, <= 0.006 % from 0.15 kg.
    assert 0.0 <= f_model / f_beam - 1.0 < 0.017
    # the other end condition is a different leg, a factor of about 2 away (the check can fail)
    other = hm.HandleLeg(0.08, 0.02, 0.012, bar_kg, material=material, ends=({"cantilever", "guided"} - {ends}).pop())
    assert abs(other.frequency_hz / f_beam - 1.0) > 0.4


def _housing(modes: int, damping: float = 0.0):
    spec = _spec()
    inertia = HOUSING_KG * BEAM_M**2 / 12  # a uniform beam: its modes are orthogonal to the rigid motion
    h = hs.add_planar_housing(spec, "housing", HOUSING_KG, inertia, OFFSET_M, beam_length_m=BEAM_M,
                              bending_stiffness_n_m2=EI_N_M2, modes=modes, modal_damping=damping)  # fmt: skip
    return spec, h


def _rows(k: int, lam: float, xi: float) -> np.ndarray:
    """d^k / d(beta x)^k of (cosh, sinh, cos, sin)(lam xi)."""
    z = lam * xi
    ch, sh, c, s = np.cosh(z), np.sinh(z), np.cos(z), np.sin(z)
    return [np.array(r) for r in ([ch, sh, c, s], [sh, ch, -s, c], [ch, sh, -c, -s], [sh, ch, s, -c])][k]


def _beam(freq_hz: float, a_m: float, force: float, couple: float) -> tuple[float, np.ndarray]:
    """The exact free-free beam under a point force and couple at s = a: the two segments' coefficients."""
    lam = BEAM_M * ((2 * np.pi * freq_hz) ** 2 * (HOUSING_KG / BEAM_M) / EI_N_M2) ** 0.25
    xa = a_m / BEAM_M
    a, r = np.zeros((8, 8)), np.zeros(8)
    a[0, :4], a[1, :4], a[2, 4:], a[3, 4:] = _rows(2, lam, 0), _rows(3, lam, 0), _rows(2, lam, 1), _rows(3, lam, 1)
    for i, k in enumerate((0, 1)):  # w and w' continuous
        a[4 + i, :4], a[4 + i, 4:] = _rows(k, lam, xa), -_rows(k, lam, xa)
    # EI [w''] = couple (about y, which turns w' by -theta), EI [w'''] = force
    a[6, :4], a[6, 4:], r[6] = -_rows(2, lam, xa), _rows(2, lam, xa), couple * BEAM_M**2 / (EI_N_M2 * lam**2)
    a[7, :4], a[7, 4:], r[7] = -_rows(3, lam, xa), _rows(3, lam, xa), force * BEAM_M**3 / (EI_N_M2 * lam**3)
    return lam, np.linalg.solve(a, r)


def _beam_response(freqs, a, b):
    """Exact receptance of the free-free beam between points (x from the centre, h, direction).

    A transverse force at a is a point force on the beam; an axial one is a force on the
    neutral axis (the rigid translation -1 / (m w^2)) and the couple h_a F about y. The
    motion at b is the deflection w, or the axial -h_b w' (plus that translation).
    """
    out = []
    for f in freqs:
        axial_force = a[2] == "axial"
        lam, cc = _beam(f, a[0] + BEAM_M / 2, 0.0 if axial_force else 1.0, a[1] if axial_force else 0.0)
        seg = cc[:4] if b[0] <= a[0] else cc[4:]
        xi = (b[0] + BEAM_M / 2) / BEAM_M
        if b[2] == "transverse":
            out.append(_rows(0, lam, xi) @ seg)
        else:
            translation = -1.0 / (HOUSING_KG * (2 * np.pi * f) ** 2) if axial_force else 0.0
            out.append(translation - b[1] * lam / BEAM_M * (_rows(1, lam, xi) @ seg))
    return np.array(out)


def _rigid_response(freqs, a, b, inertia):
    """The rigid body's receptance between the points: -(delta / m + p_a p_b / I) / w^2, p the pitch lever."""
    lever = lambda p: -p[0] if p[2] == "transverse" else p[1]  # noqa: E731
    return -((a[2] == b[2]) / HOUSING_KG + lever(a) * lever(b) / inertia) / (2 * np.pi * np.asarray(freqs)) ** 2


def _model_response(spec, h, freqs, a, b):
    """Receptance between two attachment tendons of the compiled model, from its linearization."""
    hs.add_attachment(spec, h, "a", *a)
    hs.add_attachment(spec, h, "b", *b)
    model = spec.compile()
    lin = linear.linearize(model, None)
    ca, cb = linear.tendon_coefficients(model, "a"), linear.tendon_coefficients(model, "b")
    x = np.linalg.solve(_dynamic_matrix(lin, freqs), np.broadcast_to(ca, (len(freqs), model.nv))[..., None])[..., 0]
    return x @ cb


def _omega(beta_l):
    return np.asarray(beta_l) ** 2 * math.sqrt(EI_N_M2 / (HOUSING_KG * BEAM_M**3))


def test_free_free_beam_driving_point_is_the_exact_beam_less_the_modes_left_out():
    modes = 4
    spec, h = _housing(modes)
    freqs = np.linspace(20.0, 0.8 * h.frequencies_hz[-1], 240)
    end = (-BEAM_M / 2, 0.0, "transverse")  # the rear end: the handle's end of the housing
    model = _model_response(spec, h, freqs, end, end)
    exact = _beam_response(freqs, end, end)
    # the modes as built: the roots of cos x cosh x = 1 found here, their frequencies
    roots = [brentq(lambda x: math.cos(x) - 1 / math.cosh(x), (n + 0.5) * math.pi - 0.3, (n + 0.5) * math.pi + 0.3)
             for n in range(1, 7)]  # fmt: skip
    assert h.frequencies_hz == pytest.approx(_omega(roots[:modes]) / (2 * np.pi), rel=1e-12)
    # phi_n = 2 at a free end, so the modes left out add sum 4 / (m (w_n^2 - w^2)) there
    beta_l = np.concatenate([roots[modes:], (np.arange(7, 3001) + 0.5) * math.pi])  # the rest: < 1e-10
    w2 = (2 * np.pi * freqs[:, None]) ** 2
    rest = np.sum(4.0 / (HOUSING_KG * (_omega(beta_l)[None] ** 2 - w2)), axis=1)
    scale = np.maximum(np.abs(exact), 1.0 / (HOUSING_KG * w2[:, 0]))
    assert np.max(np.abs(model + rest - exact) / scale) < 1e-6  # measured 3e-9


NOSE, REAR = (BEAM_M / 2, -OFFSET_M, "axial"), (-BEAM_M / 2, 0.0, "transverse")  # the bore's front, the rear end


@pytest.mark.parametrize(
    "a, b, tolerance",
    [
        (REAR, REAR, 0.08),  # driving point at the free end: measured 6.8 %
        (REAR, (0.3 * BEAM_M - BEAM_M / 2, 0.0, "transverse"), 0.03),  # to 0.3 L: 2.4 %
        (NOSE, (-BEAM_M / 2, 0.06, "axial"), 0.05),  # the axial blow to a handle mount, 60 mm up: 4.6 %
        (NOSE, REAR, 0.05),  # the axial blow rocks the rear end: 2.1 %
    ],
    ids=["driving-point", "transfer-0.3L", "axial-to-handle", "axial-to-rear"],
)
def test_free_free_beam_receptance_in_the_band_below_a_quarter_of_the_last_mode(a, b, tolerance):
    spec, h = _housing(4)
    freqs = np.linspace(20.0, h.frequencies_hz[-1] / 4, 200)  # to 2.5 kHz, above the hand-arm band
    model = _model_response(spec, h, freqs, a, b)
    exact = _beam_response(freqs, a, b)
    rigid = _rigid_response(freqs, a, b, h.pitch_inertia_kg_m2)
    # error against the larger of |H| and the rigid body's own receptance (finite at the
    # antiresonances, where |H| is not): what the four modes kept leave out
    error = np.abs(model - exact) / np.maximum(np.abs(exact), np.abs(rigid))
    assert error.max() < tolerance, error.max()
    # well below the first mode the housing is the rigid body of the closed form (the
    # flexible share grows as f^2: 0.2-2.4 % at a tenth of the first mode)
    low = freqs < 0.1 * h.frequencies_hz[0]
    assert np.max(np.abs(model[low] / rigid[low] - 1.0)) < 0.03


def test_wrong_sigma_fails_the_receptance_check(monkeypatch):
    # a planted fault: sigma_1 = 1 instead of 0.9825 in the modes' shapes
    roots = hs.free_free_roots

    def wrong(modes):
        bl, sigma = roots(modes)
        return bl, np.where(np.arange(modes) == 0, 1.0, sigma)

    monkeypatch.setattr(hs, "free_free_roots", wrong)
    with pytest.raises(AssertionError):
        test_free_free_beam_receptance_in_the_band_below_a_quarter_of_the_last_mode(NOSE, REAR, 0.05)


def _rigid_housing():
    spec = _spec()
    h = hs.add_planar_housing(spec, "housing", HOUSING_KG, HOUSING_KG * 0.1**2, OFFSET_M)
    hs.add_attachment(spec, h, "bore", 0.1, h.bore_height_m, "axial")
    hs.add_attachment(spec, h, "side", -0.2, 0.0, "transverse")
    hs.add_attachment(spec, h, "cop", 0.1**2 / 0.2, 0.0, "transverse")  # I / (m d) on the other side
    for tendon in ("bore", "side"):
        spec.add_actuator(name=tendon, target=tendon, trntype=mujoco.mjtTrn.mjTRN_TENDON, gear=[1, 0, 0, 0, 0, 0])
    return spec.compile(), h


def test_pitch_and_plunge_under_an_off_axis_force():
    model, h = _rigid_housing()
    data = mujoco.MjData(model)
    force, inertia = 100.0, HOUSING_KG * 0.1**2
    mujoco.mj_forward(model, data)
    body = model.body("housing").id
    for tendon, vector, point in (("bore", [force, 0, 0], [0.1, 0, -OFFSET_M]), ("side", [0, 0, force], [-0.2, 0, 0])):
        # the force at the point, through MuJoCo's own rigid-body kinematics
        qfrc = np.zeros(model.nv)
        mujoco.mj_applyFT(model, data, vector, [0, 0, 0], data.xpos[body] + point, body, qfrc)
        data.qfrc_applied[:], data.ctrl[:] = qfrc, 0.0
        mujoco.mj_forward(model, data)
        qacc = data.qacc.copy()
        # a = F / m along the force, alpha = (r x F)_y / I: -F e / I for the bore's axial blow
        moment = point[2] * vector[0] - point[0] * vector[2]
        np.testing.assert_allclose(qacc, [vector[0] / HOUSING_KG, vector[2] / HOUSING_KG, moment / inertia], atol=1e-10)
        if tendon == "bore":
            assert qacc[2] == pytest.approx(-force * OFFSET_M / inertia, rel=1e-12)
        # the same force through the attachment tendon's actuator
        data.qfrc_applied[:], data.ctrl[:] = 0.0, 0.0
        data.ctrl[model.actuator(tendon).id] = force
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(data.qacc, qacc, rtol=1e-12, atol=1e-12)
    # a transverse blow at d = -0.2 m leaves the centre of percussion, I / (m d) across the centre, at rest
    cop = linear.tendon_coefficients(model, "cop") @ data.qacc
    assert abs(cop) < 1e-12 * force / HOUSING_KG and abs(data.qacc[1]) > 1.0


def test_constant_off_axis_force_pitches_and_pushes_as_the_closed_form():
    model, h = _rigid_housing()
    data = mujoco.MjData(model)
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros(mujoco.mj_stateSize(model, kind))
    mujoco.mj_getState(model, data, state0, kind)
    ctrl = np.zeros((1, 200, model.nu))
    ctrl[..., model.actuator("bore").id] = 100.0
    states, _ = rollout.rollout(model, data, state0[None], ctrl)
    t, q = states[0, :, 0], states[0, :, 1:4]
    inertia = HOUSING_KG * 0.1**2
    np.testing.assert_allclose(q[:, 0], 100.0 * t**2 / (2 * HOUSING_KG), rtol=1e-9)
    np.testing.assert_allclose(q[:, 2], -100.0 * OFFSET_M * t**2 / (2 * inertia), rtol=1e-9)
    assert np.max(np.abs(q[:, 1])) < 1e-12


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda s: hm.add_handle_isolator(s, "h", 5.0, K_N_M, ZETA, {}), "handle_mass_kg"),
        (lambda s: hm.add_mount(s, "m", {}, K_N_M, 0.0), "terms"),
        (lambda s: hm.add_mount(s, "m", {"x": 1.0}, K_N_M, 0.0), "terms"),
        (lambda s: hm.add_handle_isolator(s, "h", 0.6, K_N_M, ZETA, {}, pos=(0, float("inf"), 0)), "pos"),
        (lambda s: hm.add_handle_isolator(s, "h", 0.6, 1e3, ZETA, {}), "stiffness_n_m"),
        (lambda s: hm.add_handle_isolator(s, "h", 0.6, K_N_M, 0.8, {}), "damping_ratio"),
        (lambda s: hm.add_handle_isolator(s, "h", 0.6, K_N_M, ZETA, {"nope": 1.0}), "base_terms"),
        (lambda s: hm.add_handle_isolator(s, "h", 0.6, K_N_M, ZETA, {}, parent="nobody"), "parent"),
        (lambda s: hm.add_handle_isolator(s, "h", 0.6, K_N_M, ZETA, {}, axis=(0, 0, 0)), "axis"),
        (lambda s: hm.add_handle_isolator(s, "../h", 0.6, K_N_M, ZETA, {}), "name"),
        (lambda s: [hm.add_handle_isolator(s, "h", 0.6, K_N_M, ZETA, {}) for _ in range(2)], "name"),
        (lambda s: [hs.add_planar_housing(s, "b", 6.0, 0.06, 0.045) for _ in range(2)], "name"),
        (lambda s: hm.isolator_stiffness(0.6, 2.0), "frequency_hz"),
        (lambda s: hm.coil_spring_stiffness(2e-3, 4e-3, 8.0), "coil_diameter_m"),
        (lambda s: hm.shear_mount_stiffness(50.0, 1e-4, 0.01), "area_m2"),
        (lambda s: hm.HandleLeg(0.03, 0.02, 0.012, 0.15), "length_m"),
        (lambda s: hm.HandleLeg(0.08, 0.02, 0.012, 0.15, material="steel"), "material"),
        (lambda s: hm.HandleLeg(0.08, 0.02, 0.012, 0.15, ends="pinned"), "ends"),
        (lambda s: hm.HandleLeg(0.08, 0.02, 0.012, 0.15, youngs_modulus_pa=3e9), "material"),
        (lambda s: hm.HandleLeg(0.08, 0.02, 0.012, 0.15, material="custom", youngs_modulus_pa=3e9), "density_kg_m3"),
        (lambda s: hm.HandleLeg(0.08, 0.02, 0.012, float("nan")), "bar_mass_kg"),
        (
            lambda s: hm.add_leg_mode(s, "g", hm.HandleLeg(0.08, 0.02, 0.012, 0.15), {}, damping_ratio=0.2),
            "damping_ratio",
        ),
        (lambda s: hs.add_planar_housing(s, "b", 6.0, 6.0, 0.045), "pitch_inertia_kg_m2"),
        (lambda s: hs.add_planar_housing(s, "b", 6.0, 0.06, 0.15), "com_offset_m"),
        (lambda s: hs.add_planar_housing(s, "b", 6.0, 0.06, 0.045, modes=2), "modes"),
        (lambda s: hs.add_planar_housing(s, "b", 6.0, 0.06, 0.045, modes=7), "modes"),
        (lambda s: hs.add_planar_housing(s, "b", 0.5, 0.005, 0.045), "mass_kg"),
        (lambda s: _housing(2)[1].attachment_terms(0.3, 0.0, "axial"), "x_m"),
        (lambda s: _housing(2)[1].attachment_terms(0.1, 0.0, "sideways"), "direction"),
    ],
)
def test_bad_input_is_a_one_line_error(call, field):
    with pytest.raises(HavSimError) as err:
        call(_spec())
    assert "\n" not in str(err.value) and str(err.value).startswith(field), str(err.value)
