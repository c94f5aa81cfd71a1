"""The percussive-tool elements (hav_sim.engine.tool) and the push preload, against closed forms."""

import mujoco
import numpy as np
import pytest
from numpy.testing import assert_allclose

from scipy import integrate

from hav_sim.engine import coupled, native, simulate, tool
from hav_sim.model import annotations, assembly
from hav_sim.errors import HavSimError


def test_crank_offset_is_the_slider_crank_geometry():
    r, l = 0.017, 0.065
    theta = np.linspace(0, 2 * np.pi, 721)
    s, ds = tool.crank_offset(theta, r, l)
    # Independent: the piston pin is where the rod of length l from the crank pin meets the axis.
    pin_x, pin_y = -r * np.cos(theta), r * np.sin(theta)
    pin_to_piston = np.sqrt(l**2 - pin_y**2)
    assert_allclose(s, (pin_x + pin_to_piston) - (-r + l), atol=1e-15)
    assert_allclose(s[[0, 360]], [0.0, 2 * r], atol=1e-15)  # rearmost and foremost
    h = 1e-6
    fd = (tool.crank_offset(theta + h, r, l)[0] - tool.crank_offset(theta - h, r, l)[0]) / (2 * h)
    assert_allclose(ds, fd, atol=1e-9)


def test_gas_force_and_energy_are_consistent():
    area, length0, p0, n = 1.5e-3, 0.07, 101325.0, 1.35
    dl = np.linspace(-0.05, 0.03, 401)
    f = tool.gas_force(dl, area, length0, p0, n)
    # Polytropic law: p V^n = p0 V0^n, force = (p - p0) A.
    assert_allclose(f, area * (p0 * (length0 / (length0 + dl)) ** n - p0), rtol=1e-12)
    h = 1e-7
    dE = (tool.gas_energy(dl + h, area, length0, p0, n) - tool.gas_energy(dl - h, area, length0, p0, n)) / (2 * h)
    assert_allclose(-dE, f, rtol=1e-5, atol=1e-6)  # the force is minus the energy's gradient
    assert tool.gas_energy(0.0, area, length0, p0, n) == pytest.approx(0.0, abs=1e-15)
    # Small strokes: a linear spring of stiffness n p0 A / L0.
    k = n * p0 * area / length0
    assert tool.gas_force(-1e-6, area, length0, p0, n) == pytest.approx(k * 1e-6, rel=1e-4)
    # A vent that resets the charge moves the zero of force and energy.
    assert tool.gas_force(0.01, area, length0, p0, n, charge=length0 + 0.01) == pytest.approx(0.0, abs=1e-9)


def _restitution_by_integration(chi: float) -> float:
    """Independent reference: integrate x'' = -x (1 + chi x') until the force vanishes."""

    def released(_, y):
        return y[0] * (1.0 + chi * y[1]) if y[1] < 0 else 1.0

    released.terminal, released.direction = True, -1
    sol = integrate.solve_ivp(
        lambda _, y: [y[1], -y[0] * (1.0 + chi * y[1])],
        (0.0, 50.0),
        [0.0, 1.0],
        events=released,
        rtol=1e-12,
        atol=1e-14,
        max_step=0.01,
    )
    return float(-sol.y_events[0][0][1])


@pytest.mark.parametrize("chi", [1e-3, 0.3, 0.49, 0.51, 2.0, 4.9, 20.0])
def test_closed_form_restitution_matches_the_integrated_impact(chi):
    assert tool.restitution(chi) == pytest.approx(_restitution_by_integration(chi), abs=1e-9)


def test_hysteresis_factor():
    assert tool.hysteresis_factor(1.0) == 0.0
    # Light damping: the energy lost is that of a dashpot chi k d d'/v_in over one
    # undamped half-sine, 1 - e^2 = 4 chi / 3, so e = 1 - 2 chi / 3 to first order.
    chi = 1e-3
    assert tool.restitution(chi) == pytest.approx(1 - 2 * chi / 3, abs=1e-6)
    for e in (0.2, 0.5, 0.9):
        assert tool.restitution(tool.hysteresis_factor(e)) == pytest.approx(e, abs=1e-9)
    with pytest.raises(HavSimError, match="restitution"):
        tool.hysteresis_factor(1.2)


@pytest.mark.parametrize("e", [0.2, 0.5, 0.8])
def test_contact_restitution_in_the_stepped_model(e):
    """A striker thrown at a fixed chisel rebounds with the declared restitution (RK4, compiled kernel).

    Flores et al. (2011) fitted chi so that e holds within a few % over the whole range. The
    contact's RK4-integrated loss must be the kinetic energy the rebound lost.
    """
    xml = """
    <mujoco><option gravity="0 0 0" timestep="1e-6" integrator="RK4"/>
      <worldbody><body name="s"><joint name="s_z" type="slide" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0.15" diaginertia="1e-5 1e-5 1e-5"/></body></worldbody>
      <tendon><fixed name="gap" stiffness="1e8" springlength="0 1e9"><joint joint="s_z" coef="-1"/></fixed></tendon>
      <custom><numeric name="hav:restitution:gap" data="E"/></custom>
    </mujoco>"""
    spec = mujoco.MjSpec.from_string(xml.replace('data="E"', f'data="{e}"'))
    coupled.add_accumulators(spec, spec.copy().compile())
    m = spec.compile()
    acts, first = coupled.accumulators(m)
    tool.write_program(m, tool.program(m, tool.elements(m), 0.0, acts, first))
    d = mujoco.MjData(m)
    d.qvel[0] = 5.0
    with native.installed():
        mujoco.mj_step(m, d, nstep=2000)
    assert -d.qvel[0] / 5.0 == pytest.approx(e, rel=2e-3)  # 1e-6 s steps resolve the 34 us contact
    lost = 0.5 * 0.15 * (5.0**2 - d.qvel[0] ** 2)
    # The onset falls inside a step, where RK4 meets a kink: 1e-4 of the loss, far inside the
    # ledger's 1 % acceptance.
    assert d.act[acts["loss:gap"]] == pytest.approx(lost, rel=1e-4)


def _sliding_block(force: float, slip: float, mass: float, v0: float, dt: float, nstep: int):
    xml = f"""
    <mujoco><option gravity="0 0 0" timestep="{dt}" integrator="RK4"/>
      <worldbody><body name="b"><joint name="b_z" type="slide" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="{mass}" diaginertia="1e-5 1e-5 1e-5"/></body></worldbody>
      <tendon><fixed name="seal"><joint joint="b_z" coef="1"/></fixed></tendon>
      <custom><numeric name="hav:friction:seal" data="{force} {slip}"/></custom>
    </mujoco>"""
    spec = mujoco.MjSpec.from_string(xml)
    coupled.add_accumulators(spec, spec.copy().compile())
    m = spec.compile()
    acts, first = coupled.accumulators(m)
    tool.write_program(m, tool.program(m, tool.elements(m), 0.0, acts, first))
    d = mujoco.MjData(m)
    d.qvel[0] = v0
    with native.installed():
        mujoco.mj_step(m, d, nstep=nstep)
    return d.qvel[0], d.act[acts["loss:seal"]]


@pytest.mark.parametrize("t", [0.004, 0.012, 0.03])
def test_dry_friction_slows_a_sliding_block_as_its_closed_form(t):
    """m v' = -F tanh(v / v_s) integrates to sinh(v / v_s) = sinh(v0 / v_s) exp(-F t / (m v_s)).

    So a block sliding on a seal decelerates at F / m while it slides (the Coulomb law) and
    creeps to rest once below v_s; the seal's RK4-integrated loss is the kinetic energy lost.
    """
    force, slip, mass, v0, dt = 5.0, 0.02, 0.1, 1.0, 1e-5
    v, lost = _sliding_block(force, slip, mass, v0, dt, round(t / dt))
    exact = slip * np.arcsinh(np.sinh(v0 / slip) * np.exp(-force * t / (mass * slip)))
    assert v == pytest.approx(exact, rel=1e-6, abs=1e-9)
    if t < 0.015:  # still sliding: Coulomb's constant deceleration, to the tanh's e^-2v/v_s
        assert v == pytest.approx(v0 - force / mass * t, rel=1e-6)
    assert lost == pytest.approx(0.5 * mass * (v0**2 - v**2), rel=1e-9)


@pytest.mark.parametrize(
    "data, message",
    [("-1 0.02", "sliding force >= 0 N"), ("5 0", r"slip speed in \(0, 0.1\]"), ("5 0.5", "slip speed")],
)
def test_ill_defined_friction_is_rejected(data, message):
    xml = f"""<mujoco><worldbody><body><joint name="b_z" type="slide" axis="1 0 0"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody>
      <tendon><fixed name="seal"><joint joint="b_z" coef="1"/></fixed></tendon>
      <custom><numeric name="hav:friction:seal" data="{data}"/></custom></mujoco>"""
    with pytest.raises(HavSimError, match=message):
        tool.elements(mujoco.MjModel.from_xml_string(xml))


@pytest.mark.parametrize("hand", ["bent_arm", "iso10068", "extended_arm"])
def test_push_preload_presses_the_handle_with_push_n(hand):
    asm = assembly.tool_held("chipping_hammer", hand)
    m = asm.model
    names = list(asm.hand_tendons)
    assert names and all(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, t) >= 0 for t in names)
    coupled.preload(m, names, 78.0)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    grip = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, annotations.GRIP_JOINT)]
    hand_dofs = set()
    for t in names:
        tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, t)
        for w in range(m.tendon_adr[tid], m.tendon_adr[tid] + m.tendon_num[tid]):
            hand_dofs.add(int(m.jnt_dofadr[m.wrap_objid[w]]))
    # Only the hand-arm tendons are summed: the tool's own (mount) spring is at rest at qpos = 0.
    frc = np.zeros(m.nv)
    for t in names:
        tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, t)
        k = float(np.ravel(m.tendon_stiffness[tid])[0])
        row = np.zeros(m.nv)
        for w in range(m.tendon_adr[tid], m.tendon_adr[tid] + m.tendon_num[tid]):
            row[m.jnt_dofadr[m.wrap_objid[w]]] += m.wrap_prm[w]
        frc += -k * (d.ten_length[tid] - m.tendon_lengthspring[tid][0]) * row
    assert frc[grip] == pytest.approx(78.0, rel=1e-9)
    others = sorted(hand_dofs - {grip})
    assert_allclose(frc[others], 0.0, atol=1e-9)
    assert_allclose(d.qfrc_passive[grip], 78.0, rtol=1e-9)  # MuJoCo's own spring forces agree


def _point(bpm, push):
    return simulate.ToolPoint(bpm, push)


def test_tool_bad_input():
    asm = assembly.tool_held("chipping_hammer", "bent_arm")
    with pytest.raises(HavSimError, match="blows_per_min: 3000 is outside the tool's range 1300-2600"):
        simulate.prepare(asm, "RK4", 1e-5, _point(3000.0, 78.0))
    with pytest.raises(HavSimError, match="push_n: must be > 0"):
        simulate.prepare(asm, "RK4", 1e-5, _point(2000.0, 0.0))
    with pytest.raises(HavSimError, match="RK4 only"):
        simulate.prepare(asm, "Euler", 1e-5, _point(2000.0, 78.0))


@pytest.mark.parametrize(
    "index, value, message",
    [
        (3, 2.5, "n_gas .* 2.5 is not physical; allowed 1 .* to 1.67"),
        (3, 0.9, "n_gas .* 0.9 is not physical"),
        (0, 0.0, "area, lengths and pressure must be positive"),  # zero bore
        (4, -0.01, "area, lengths and pressure must be positive"),  # negative air charge
    ],
)
def test_ill_defined_compiled_elements_are_rejected_before_stepping(index, value, message):
    asm = assembly.tool_held("chipping_hammer", "bent_arm")
    m = asm.model
    nid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_NUMERIC, "hav:gas:air_cushion")
    m.numeric_data[m.numeric_adr[nid] + index] = value
    with pytest.raises(HavSimError, match=message):
        simulate.prepare(asm, "RK4", 1e-5, _point(2000.0, 78.0))
