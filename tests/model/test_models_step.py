"""Every model and assembly compiles and steps 0.3 s without MuJoCo warnings (menagerie-style).

The state starts from a small random velocity so that every mode is excited; the run
uses the model's own integrator and timestep (RK4, 1e-5 s).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from hav_sim.model import assembly, registry

# Every shipped hand-arm model on its prescribed handle (a model added to
# registry.HAND_ARM_MODELS is picked up here), the fixture, and the coupled assemblies.
ASSEMBLIES = {name: (lambda name=name: assembly.handle_driven(name)) for name in registry.HAND_ARM_MODELS}
ASSEMBLIES.update(
    {
        "shaker_fixture": lambda: assembly.fixture_driven(None),
        "iso10068+shaker_fixture": lambda: assembly.fixture_driven("iso10068"),
        "bent_arm+shaker_fixture": lambda: assembly.fixture_driven("bent_arm"),
        "extended_arm+shaker_fixture": lambda: assembly.fixture_driven("extended_arm"),
        # The tool's MJCF alone (its crank, cushion and contact damping are added by
        # hav_sim.engine.tool while it runs; tests/validation/test_coupled_hammer.py steps it that way).
        "chipping_hammer": lambda: assembly.tool_held("chipping_hammer", None),
        "bent_arm+chipping_hammer": lambda: assembly.tool_held("chipping_hammer", "bent_arm"),
    }
)


@pytest.mark.parametrize("name", list(ASSEMBLIES))
def test_compiles_and_steps_without_warnings(name):
    asm = ASSEMBLIES[name]()
    m = asm.model
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    d = mujoco.MjData(m)
    d.qvel[:] = np.random.default_rng(0).normal(scale=1e-3, size=m.nv)
    d.qpos[:] = np.random.default_rng(1).normal(scale=1e-5, size=m.nq)
    mujoco.mj_forward(m, d)
    initial_energy = d.energy.sum()
    steps = int(round(0.3 / m.opt.timestep))  # 30 000 RK4 steps: the slowest modes' few periods
    mujoco.mj_step(m, d, nstep=steps)
    assert d.time == pytest.approx(0.3)
    assert np.all(d.warning.number == 0), [mujoco.mjtWarning(i).name for i in np.nonzero(d.warning.number)[0]]
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    # A passive, damped system: free vibration loses energy (springs + kinetic).
    mujoco.mj_forward(m, d)
    assert 0.0 < d.energy.sum() < initial_energy
