"""The elastomer ring stop (hav_sim.engine.elastomer) against closed forms: Gent's relation
at published points, the SLS dynamic stiffness read from the linearized MuJoCo model, the
loss-factor bound, and a drop test of a mass on the ring against the linear solution."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from mujoco import rollout
from scipy.linalg import expm
from scipy.optimize import brentq

from hav_sim.engine import elastomer as el
from hav_sim.errors import HavSimError
from hav_sim.model import linear

# A nose ring of an SDS-max hammer: 70 Shore A, 40/20 mm, 5 mm thick; loss peak 0.3 at 200 Hz.
RING = (70.0, 0.040, 0.020, 0.005)
STEP_S = 1e-5  # the chipping hammer's step


def _sls() -> el.StandardLinearSolid:
    return el.StandardLinearSolid.from_loss_peak(el.ring_stiffness(*RING), 0.3, 200.0)


def _mover_spec(mass_kg: float, step_s: float) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.option.timestep = step_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = [0.0, 0.0, 0.0]
    body = spec.worldbody.add_body(name="mover", mass=mass_kg, inertia=[1e-3] * 3)
    body.explicitinertial = True
    body.add_joint(name="x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1.0, 0.0, 0.0])
    return spec


def test_gent_relation_at_published_points():
    # Gent's relation is the type A durometer's spring force over its indentation (ASTM D2240:
    # 0.55 N + 0.075 N per point, 2.54 mm full travel) through an indenter constant: the ratio
    # E * depth / force is the same at every hardness.
    ratios = [
        el.shore_a_modulus(s) * 1e-6 * (2.54 * (100.0 - s) / 100.0) / (0.55 + 0.075 * s) for s in (20, 35, 50, 65, 80)
    ]
    assert max(ratios) / min(ratios) - 1.0 < 0.005
    # Rubber-engineering tables give about 2.3 MPa at 50 (IRHD ~ Shore A); the correlations
    # scatter by +-10 % and more: Gent's gives 2.456 MPa.
    assert el.shore_a_modulus(50.0) == pytest.approx(2.3e6, rel=0.10)
    # and a modulus that rises with hardness, about 1.7 MPa at 40 and 5.5 MPa at 70
    assert el.shore_a_modulus(40.0) == pytest.approx(1.7e6, rel=0.05)
    assert el.shore_a_modulus(70.0) == pytest.approx(5.5e6, rel=0.05)


@pytest.mark.parametrize("shore", [19.9, 80.5, float("nan"), True])
def test_gent_outside_its_range_is_one_line(shore):
    with pytest.raises(HavSimError, match=r"shore_a: got .* \(allowed: 20-80 Shore A") as err:
        el.shore_a_modulus(shore)
    assert "\n" not in str(err.value)


def test_ring_stiffness_from_geometry():
    shore, d_o, d_i, t = RING
    area = math.pi * (d_o**2 - d_i**2) / 4.0
    bulge = math.pi * (d_o + d_i) * t  # inner and outer cylindrical faces
    s = area / bulge
    assert el.ring_shape_factor(d_o, d_i, t) == pytest.approx(s, rel=1e-14)
    k = el.shore_a_modulus(shore) * (1.0 + 2.0 * s * s) * area / t
    assert el.ring_stiffness(*RING) == pytest.approx(k, rel=1e-14)
    # 30-100x the calibrated set's nose ring of 3.2e4 N/m, as an elastomer ring is
    assert 1e6 < el.ring_stiffness(*RING) < 3.2e6
    with pytest.raises(HavSimError, match="shape_factor: got 2.5"):
        el.ring_stiffness(70.0, 0.060, 0.010, 0.005)
    with pytest.raises(HavSimError, match="d_inner_m: got 0.05"):
        el.ring_shape_factor(0.040, 0.050, 0.005)


def test_loss_factor_bound():
    # closed form of the peak: eta(w) = Im k* / Re k*, maximal at w tau = sqrt(k0 / k_inf)
    sls = el.StandardLinearSolid(1e6, 3e6, 1e-3)
    f = np.logspace(0, 4, 20001)
    k = sls.dynamic_stiffness(f)
    eta = k.imag / k.real
    assert eta.max() == pytest.approx(2e6 / (2.0 * math.sqrt(3e12)), rel=1e-6)
    assert f[eta.argmax()] == pytest.approx(math.sqrt(1 / 3) / (2 * math.pi * 1e-3), rel=1e-3)
    # a peak of exactly 1 is allowed, above it is refused in one line
    at_one = el.StandardLinearSolid.from_loss_peak(1e6, 1.0, 100.0)
    assert at_one.loss_peak == pytest.approx(1.0, rel=1e-12)
    assert at_one.k_inf_n_per_m / at_one.k0_n_per_m == pytest.approx((1 + math.sqrt(2)) ** 2, rel=1e-12)
    with pytest.raises(HavSimError, match=r"loss factor peak .*got 1.02 \(allowed: <= 1") as err:
        el.StandardLinearSolid(1e6, 6e6, 1e-3)
    assert "\n" not in str(err.value)
    with pytest.raises(HavSimError, match="loss_peak: got 1.5"):
        el.StandardLinearSolid.from_loss_peak(1e6, 1.5, 100.0)
    with pytest.raises(HavSimError, match="k_inf_n_per_m: got 1000000.0 .allowed: above k0_n_per_m"):
        el.StandardLinearSolid(1e6, 1e6, 1e-3)


def _element_stiffness(model: mujoco.MjModel, freqs_hz: np.ndarray) -> np.ndarray:
    """The ring's dynamic stiffness at the mover, from the linearized model: the node condensed
    out of K + j w C - w^2 M, without the mover's own inertia."""
    lin = linear.linearize(model, None)
    assert lin.dof_names == ("x", "ring_node")
    w = 2.0 * np.pi * freqs_hz[:, None, None]
    d = lin.K[None] + 1j * w * lin.C[None] - w**2 * lin.M[None]
    d[:, 0, 0] += w[:, 0, 0] ** 2 * lin.M[0, 0]
    return d[:, 0, 0] - d[:, 0, 1] * d[:, 1, 0] / d[:, 1, 1]


def test_dynamic_stiffness_from_the_linearized_model():
    sls = _sls()
    freqs = np.logspace(0, 4, 81)  # 1 Hz - 10 kHz
    # preloaded by 10 um, so that the linearization sees the closed ring
    spec = _mover_spec(1.0, STEP_S)
    stop = el.add_elastomer_stop(spec, "ring", {"x": 1.0}, sls, gap_m=-1e-5)
    k = _element_stiffness(spec.compile(), freqs)
    # the element as built (with its node's mass) is its own closed form to rounding
    assert np.max(np.abs(k / el.realised_stiffness(sls, stop.node_mass_kg, freqs) - 1.0)) < 1e-6
    # at the hammer's step the node costs at most its bound (0.7 %) against the ideal SLS
    ideal = sls.dynamic_stiffness(freqs)
    err = np.max(np.abs(k - ideal)) / sls.k0_n_per_m
    assert err <= stop.error_bound < 0.01
    # and with the node of a 1e-12 s step the MuJoCo element is the SLS within 1e-6
    spec = _mover_spec(1.0, STEP_S)
    fine = el.add_elastomer_stop(spec, "ring", {"x": 1.0}, sls, gap_m=-1e-5, timestep_s=1e-12)
    assert fine.error_bound < 1e-6
    assert np.max(np.abs(_element_stiffness(spec.compile(), freqs) / ideal - 1.0)) < 1e-6


def _linear_contact(sls: el.StandardLinearSolid, mass_kg: float, node_kg: float, v0: float):
    """Contact time and rebound speed of a mass meeting the ring at v0: the linear ODE's exact
    solution exp(A t) z0, the end where the series spring's compression x - u returns to 0."""
    k_s, k_p, c_p = sls.series_form()
    if node_kg == 0.0:  # massless node: c_p u' = k_s (x - u) - k_p u
        a = [[0, 1, 0], [-k_s / mass_kg, 0, k_s / mass_kg], [k_s / c_p, 0, -(k_s + k_p) / c_p]]
    else:
        a = [
            [0, 1, 0, 0],
            [-k_s / mass_kg, 0, k_s / mass_kg, 0],
            [0, 0, 0, 1],
            [k_s / node_kg, 0, -(k_s + k_p) / node_kg, -c_p / node_kg],
        ]
    a = np.array(a, dtype=float)
    z0 = np.zeros(len(a))
    z0[1] = v0

    def gap(t):
        z = expm(a * t) @ z0
        return z[0] - z[2]

    ts = np.linspace(1e-7, 5e-3, 201)
    j = next(i for i, t in enumerate(ts) if gap(t) <= 0.0)
    t_end = brentq(gap, ts[j - 1], ts[j], xtol=1e-15)
    return t_end, float((expm(a * t_end) @ z0)[1])


def test_drop_of_a_mass_on_the_ring():
    sls, mass, v0 = _sls(), 1.0, 1.0
    spec = _mover_spec(mass, STEP_S)
    stop = el.add_elastomer_stop(spec, "ring", {"x": 1.0}, sls)
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qvel[0] = v0
    which = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(model, which))
    mujoco.mj_getState(model, data, state, which)
    states = rollout.rollout(model, data, state[None], nstep=1500)[0][0]
    t, x, u, v = states[:, 0], states[:, 1], states[:, 2], states[:, 3]
    gap = x - u
    i = int(np.argmax(gap[1:] <= 0.0)) + 1
    t_c = t[i - 1] + (t[i] - t[i - 1]) * gap[i - 1] / (gap[i - 1] - gap[i])
    # against the element as built (node mass included): the integrator's error only
    t_ref, v_ref = _linear_contact(sls, mass, stop.node_mass_kg, v0)
    assert t_c == pytest.approx(t_ref, rel=1e-5) and v[-1] == pytest.approx(v_ref, rel=1e-5)
    # against the ideal SLS (massless node): within the node's bound
    t_sls, v_sls = _linear_contact(sls, mass, 0.0, v0)
    assert t_c == pytest.approx(t_sls, rel=stop.error_bound) and v[-1] == pytest.approx(v_sls, rel=stop.error_bound)
    # it rebounds slower than it came (the ring's loss), in a time between the half periods
    # of the mass on the relaxed and on the unrelaxed stiffness
    assert 0.5 < -v[-1] / v0 < 0.9
    assert math.pi * math.sqrt(mass / sls.k_inf_n_per_m) < t_c < math.pi * math.sqrt(mass / sls.k0_n_per_m)
    # one-sided: once open the mover flies on untouched, while the ring creeps back with the
    # retardation time tau k_inf / k0
    assert np.ptp(v[i + 1 :]) == 0.0 and np.all(gap[i + 1 :] < 0.0)
    late = slice(i + 200, None)
    rate = -np.polyfit(t[late], np.log(u[late]), 1)[0]
    assert rate == pytest.approx(sls.k0_n_per_m / (sls.tau_s * sls.k_inf_n_per_m), rel=0.01)


def test_stop_input_is_checked():
    spec = _mover_spec(1.0, STEP_S)
    with pytest.raises(HavSimError, match="terms: got 'y'"):
        el.add_elastomer_stop(spec, "ring", {"y": 1.0}, _sls())
    with pytest.raises(HavSimError, match="base: got 'housing'"):
        el.add_elastomer_stop(spec, "ring", {"x": 1.0}, _sls(), base="housing")
    with pytest.raises(HavSimError, match="tau_s: got"):
        el.StandardLinearSolid(1e6, 2e6, 10.0)  # a loss peak at 0.01 Hz


def test_the_ring_books_its_loss_in_the_tool_ledger():
    # The Kelvin-Voigt unit is a tendon: its spring is stored energy 1/2 k stretch^2 and its
    # damper a loss c (tendon velocity)^2, the two terms the tool's ledger sums over tendons.
    # Nothing is left on the node's joint, where the ledger would not see it.
    sls, mass, v0 = _sls(), 1.0, 1.0
    spec = _mover_spec(mass, STEP_S)
    stop = el.add_elastomer_stop(spec, "ring", {"x": 1.0}, sls)
    model = spec.compile()
    assert not np.any(model.dof_damping) and not np.any(model.jnt_stiffness)
    kv = model.tendon(stop.kv_tendon).id
    kv_values = (np.ravel(model.tendon_stiffness[kv])[0], np.ravel(model.tendon_damping[kv])[0])
    assert kv_values == pytest.approx(sls.series_form()[1:], rel=1e-12)
    data = mujoco.MjData(model)
    data.qvel[0] = v0
    which = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(model, which))
    mujoco.mj_getState(model, data, state, which)
    n = 1500
    states = rollout.rollout(model, data, state[None], nstep=n)[0][0]
    q, v = states[:, 1:3], states[:, 3:5]
    # ledger: kinetic + every tendon spring (the series spring only while closed) + the
    # tendon dampers' loss, integrated (Simpson, on the RK4 steps) from the start
    m_node = stop.node_mass_kg
    kinetic = 0.5 * mass * v[:, 0] ** 2 + 0.5 * m_node * v[:, 1] ** 2
    k_s, k_p, c_p = sls.series_form()
    closure = np.minimum(q[:, 1] - q[:, 0], 0.0)
    stored = 0.5 * k_s * closure**2 + 0.5 * k_p * q[:, 1] ** 2
    power = c_p * v[:, 1] ** 2
    from scipy.integrate import cumulative_simpson

    lost = cumulative_simpson(power, dx=STEP_S, initial=0.0)
    e0 = 0.5 * mass * v0 * v0
    ledger = kinetic + stored + lost
    # the start is the first sample after the first step; every later one must keep its sum
    assert np.max(np.abs(ledger[1:] - ledger[1])) < 2e-4 * e0
    assert lost[-1] > 0.2 * e0  # it did dissipate (the rebound is 0.5-0.9 of v0)
