"""Frequency-domain vibration power absorption (Ch. 5, Eqs. 5.1-5.6) of the compiled model."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import reference_equations as ref
from hav_sim.frequency import biodynamics, vpa
from hav_sim.model import annotations, assembly
from hav_sim.spectral import weighting

G = weighting.flat_psd_for_a_hw(5.25, 2.5, 2500.0)


@pytest.mark.parametrize(
    "model, arm, p", [("bent_arm", "bent", ref.TABLE_4_4_AFTER), ("extended_arm", "extended", ref.TABLE_4_7_COMBINED)]
)
def test_per_substructure_matches_equations(model, arm, p):
    """Adaptive quadrature on the MuJoCo model vs the reference's trapezoid rule (20000
    log points, converged to ~1e-7): agreement to 1e-5 relative."""
    asm = assembly.handle_driven(model)
    got = vpa.by_substructure(asm, vpa.absorbed_power(asm, vpa.flat_psd(G, 2.5, 2500.0), 2.5, 1000.0))
    want = ref.vpa_per_damper_flat_psd(p, G=G, f1=2.5, f2=1000.0, arm=arm)
    assert set(got) == set(want)
    for key in want:
        assert got[key] * 1e3 == pytest.approx(want[key], rel=1e-5), key


def test_total_equals_driving_point_power():
    """Eq. 1.3: sum of damper powers = integral of Re[DPMI] |v|^2 (energy balance)."""
    asm = assembly.handle_driven("bent_arm")
    f = np.geomspace(2.5, 1000.0, 20001)
    dens = vpa.power_density(asm, f, np.full(f.size, G))
    total = sum(np.trapezoid(v, f) for v in dens.values())
    r = biodynamics.respond(asm, f)
    dp = np.trapezoid(np.real(biodynamics.dpmi(asm, r)) * G / r.omega**2, f)
    assert total == pytest.approx(dp, rel=1e-10)


def test_table_5_4_bent_arm_total():
    """Thesis Table 5.4: 798.56 mW. The equations give a total within about
    3 % (here +2.2 %); per-substructure deviations are stated in the README, not tuned."""
    asm = assembly.handle_driven("bent_arm")
    total = vpa.by_substructure(asm, vpa.absorbed_power(asm, vpa.flat_psd(G, 2.5, 2500.0), 2.5, 1000.0))["total"]
    assert total * 1e3 == pytest.approx(ref.TABLE_5_4_MW["bent"]["total"], rel=0.03)


def test_single_dof_closed_form():
    """Mass m on (k, c) to the handle under band-limited white handle acceleration of
    one-sided PSD G: the exact band integral of the hand-written 1-DOF transfer function,
    and m G / 4 over an (almost) infinite band."""
    xml = """<mujoco><compiler angle="radian" inertiafromgeom="false"/><option gravity="0 0 0"/>
    <worldbody><body name="grip"><joint name="grip_z" type="slide" axis="1 0 0"/>
    <body name="pad"><inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/></body></body>
    <body name="m"><joint name="m_z" type="slide" axis="1 0 0"/>
    <inertial pos="0 0 0" mass="2" diaginertia="1 1 1"/></body>
    </worldbody><tendon><fixed name="link" stiffness="8000" damping="40" springlength="0">
    <joint joint="m_z" coef="1"/><joint joint="grip_z" coef="-1"/></fixed></tendon>
    <custom><text name="hav:substructure:link" data="link"/>
    <text name="hav:contact:hand" data="x link"/></custom></mujoco>"""
    spec = mujoco.MjSpec.from_string(xml)
    asm = assembly.Assembly("sdof", spec.compile(), spec, annotations.parse(spec), "grip_z")
    m, k, c, level = 2.0, 8000.0, 40.0, 0.7
    got = vpa.absorbed_power(asm, vpa.flat_psd(level, 5.0, 400.0), 5.0, 400.0)["link"]
    # Relative displacement per unit handle displacement: s = w^2 m / (k - w^2 m + j w c).
    f = np.geomspace(5.0, 400.0, 400001)
    w = 2 * np.pi * f
    s = w**2 * m / (k - w**2 * m + 1j * w * c)
    exact = np.trapezoid(c * np.abs(s) ** 2 * level / w**2, f)
    assert got == pytest.approx(exact, rel=1e-7)
    wide = vpa.absorbed_power(asm, vpa.flat_psd(level, 1e-3, 1e6), 1e-3, 1e6)["link"]
    assert wide == pytest.approx(m * level / 4.0, rel=1e-3)
