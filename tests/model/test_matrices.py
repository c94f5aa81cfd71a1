"""The compiled MuJoCo models *are* the dissertation's equations.

For every model and every shipped parameter set, M, C and K linearized from the
compiled MjModel (mjd_inverseFD) equal the matrices written by hand from the thesis's
equations in ``reference_equations`` to 1e-9 relative. This includes the base-motion
coupling column (the forcing vector of Eq. 4.14) and the coupled handle assemblies.
"""

from __future__ import annotations

import numpy as np
import pytest

import reference_equations as ref
from helpers import BENT_DOFS, EXTENDED_DOFS, assert_rel, parameter_files, si_values
from hav_sim.model import assembly, linear, params, registry
from hav_sim.model.handle import link_damping, link_stiffness

RTOL = 1e-9  # rounding of the finite-difference derivative; the models are linear


def _reorder(lin: linear.LinearModel, names: dict[str, str], coords: tuple[str, ...]):
    """Indices of the MuJoCo coordinates in the thesis's coordinate order."""
    inverse = {v: k for k, v in names.items()}
    return [lin.dof_names.index(inverse[c]) for c in coords]


def _check_handle_driven(lin, idx, M, C, K, kb, cb, tissue_mass, what):
    ix = np.ix_(idx, idx)
    assert_rel(lin.M[ix], M, RTOL, f"{what} M")
    assert_rel(lin.C[ix], C, RTOL, f"{what} C")
    assert_rel(lin.K[ix], K, RTOL, f"{what} K")
    b = lin.driven
    # Eq. 4.14: F = (kb + j w cb) Z_hh, i.e. the coupling column is -kb, -cb.
    assert_rel(-lin.K[idx, b], kb, RTOL, f"{what} K coupling")
    assert_rel(-lin.C[idx, b], cb, RTOL, f"{what} C coupling")
    assert np.allclose(lin.M[idx, b], 0.0)
    # Driven row: the tissue masses and links that the handle carries (Eq. 4.6a).
    assert lin.M[b, b] == pytest.approx(tissue_mass, rel=RTOL)
    assert lin.K[b, b] == pytest.approx(kb.sum(), rel=RTOL)


ARMS = {
    "bent_arm": (BENT_DOFS, ref.BENT_COORDS, ref.bent_arm_mck, ref.bent_arm_forcing),
    "extended_arm": (EXTENDED_DOFS, ref.EXTENDED_COORDS, ref.extended_arm_mck, ref.extended_arm_forcing),
}


@pytest.mark.parametrize(
    "model, path", [(m, p) for m in ARMS for p in parameter_files(m)], ids=lambda x: getattr(x, "stem", x)
)
def test_hand_arm_matrices(model, path):
    dofs, coords, mck, forcing = ARMS[model]
    p = si_values(path)
    asm = assembly.handle_driven(model, params.load(path))
    lin = linear.linearize(asm.model, asm.driven)
    M, C, K = mck(p)
    kb, cb = forcing(p)
    _check_handle_driven(lin, _reorder(lin, dofs, coords), M, C, K, kb, cb, p["m_tf"] + p["m_tp"], path.stem)


def test_iso10068_matrices():
    asm = assembly.handle_driven("iso10068")
    lin = linear.linearize(asm.model, asm.driven)
    idx = [lin.dof_names.index(n) for n in ("arm_z", "hand_z")]
    M, C, K, kb, cb = ref.iso10068_mck(ref.ISO10068, skin_on_handle=True)
    _check_handle_driven(lin, idx, M, C, K, kb, cb, ref.ISO10068["m_3"], "iso10068")
    # The same compiled model with the handle free is the 3-DOF force-excited model.
    free = linear.linearize(asm.model, None)
    idx3 = [free.dof_names.index(n) for n in ("arm_z", "hand_z", "grip_z")]
    M3, C3, K3, _, _ = ref.iso10068_mck(ref.ISO10068, skin_on_handle=False)
    ix = np.ix_(idx3, idx3)
    for a, b, n in ((free.M[ix], M3, "M"), (free.C[ix], C3, "C"), (free.K[ix], K3, "K")):
        assert_rel(a, b, RTOL, f"iso10068 3-DOF {n}")


def _fixture_chain(m_b, m_u, m_L, k, c):
    """Fixture, handle body, cap: the chain of models_mjcf/README.md, written by hand."""
    M = np.diag([m_b, m_u, m_L])
    S = np.array([[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    return M, c * S, k * S


@pytest.mark.parametrize("path", parameter_files("shaker_fixture"), ids=lambda p: p.stem)
def test_fixture_matrices(path):
    p = si_values(path)
    asm = assembly.fixture_driven(None, fixture_parameters=params.load(path))
    lin = linear.linearize(asm.model, asm.driven)
    idx = [lin.dof_names.index(n) for n in ("fixture_z", "handle_z", "grip_z")]
    k = ref.handle_kh_from_fn(p["m_u"], p["m_L"], p["f_n"])
    c = 2.0 * (p["m_u"] + p["m_L"]) * 2 * np.pi * p["f_n"] * p["zeta"]
    M, C, K = _fixture_chain(p["m_b"], p["m_u"], p["m_L"], k, c)
    ix = np.ix_(idx, idx)
    for a, b, n in ((lin.M[ix], M, "M"), (lin.C[ix], C, "C"), (lin.K[ix], K, "K")):
        assert_rel(a, b, RTOL, f"{path.stem} {n}")


def test_handle_link_formula_matches_reference():
    # hav_sim.model.handle and the reference are written independently from the thesis equations.
    for fn in (900.0, 1305.0, 2000.0, 4000.0):
        assert link_stiffness(0.52, 0.20, fn) == pytest.approx(ref.handle_kh_from_fn(0.52, 0.20, fn), rel=1e-12)
    assert link_damping(0.52, 0.20, 1305.0, 0.009) == pytest.approx(106.266, rel=1e-4)


@pytest.mark.parametrize(
    "arm, dofs, coords, mck, forcing",
    [
        ("bent_arm", BENT_DOFS, ref.BENT_COORDS, ref.bent_arm_mck, ref.bent_arm_forcing),
        ("extended_arm", EXTENDED_DOFS, ref.EXTENDED_COORDS, ref.extended_arm_mck, ref.extended_arm_forcing),
    ],
)
def test_coupled_fixture_assembly(arm, dofs, coords, mck, forcing):
    """Hand-arm on the split handle: the chain's cap carries the tissue masses and links."""
    assert tuple(dofs.values()) == coords
    asm = assembly.fixture_driven(arm)
    lin = linear.linearize(asm.model, asm.driven)
    p, f = asm.values["hand_arm"], asm.values["fixture"]
    idx = [lin.dof_names.index(c) for c in ("fixture_z", "handle_z", "grip_z", *dofs)]
    M_arm, C_arm, K_arm = mck(p)
    kb, cb = forcing(p)
    Mh, Ch, Kh = _fixture_chain(f["m_b"], f["m_u"], f["m_L"], f["k_h"], f["c_h"])
    n = 3 + len(dofs)
    M, C, K = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    for big, chain, arm_part, link in ((M, Mh, M_arm, None), (C, Ch, C_arm, cb), (K, Kh, K_arm, kb)):
        big[:3, :3] = chain
        big[3:, 3:] = arm_part
        if link is not None:  # tissue links between the cap (grip_z) and the bones
            big[3:, 2] = big[2, 3:] = -link
            big[2, 2] += link.sum()
    M[2, 2] += p["m_tf"] + p["m_tp"]
    ix = np.ix_(idx, idx)
    for a, b, name in ((lin.M[ix], M, "M"), (lin.C[ix], C, "C"), (lin.K[ix], K, "K")):
        assert_rel(a, b, RTOL, f"{arm} on fixture {name}")


def test_stiffness_is_symmetric_and_printed_sign_is_not():
    """Printed Eq. 4.5 gives a non-symmetric K; the model uses the energy-consistent form."""
    asm = assembly.handle_driven("bent_arm")
    lin = linear.linearize(asm.model, asm.driven)
    np.testing.assert_allclose(lin.K, lin.K.T, rtol=0, atol=1e-9 * np.abs(lin.K).max())
    _, _, K_printed = ref.bent_arm_mck_printed(ref.TABLE_4_4_AFTER)
    assert not np.allclose(K_printed, K_printed.T)


def test_default_files_match_independent_transcription():
    """The shipped default parameter files equal the test's own transcription of the thesis."""
    for model, table in (
        ("bent_arm", ref.TABLE_4_4_AFTER),
        ("extended_arm", ref.TABLE_4_7_COMBINED),
        ("iso10068", ref.ISO10068),
    ):
        ps = params.select(registry.params_dir(registry.model_file(model)), model)
        assert si_values(ps.path) == pytest.approx(table, rel=1e-12), model
