"""The compiled hand-arm model a fit evaluates (:class:`_Evaluator`): parameters in, responses out."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from hav_sim.fit._response_targets import Targets
from hav_sim.frequency import biodynamics
from hav_sim.model import annotations, assembly, linear


class _Evaluator:
    """Writes parameter values into one compiled model, in place, and returns its responses.

    The model is compiled once. Each trial writes the values into its fields (masses with
    their inertias, tendon stiffness and damping), lets MuJoCo recompute its derived
    constants and reads M, C and K back with ``mjd_inverseFD``, so the MJCF and the
    parameter files stay the only source of the physics. What the parameters cannot
    change (fixed geometry: the output sites' Jacobians) is read once.
    """

    def __init__(
        self, asm: assembly.Assembly, ann: annotations.Annotations, targets: Targets, keys: set[str] | None = None
    ):
        m = linear.derivative_copy(asm.model)
        self.asm, self.targets, self.keys = dataclasses.replace(asm, model=m), targets, keys
        self._data = mujoco.MjData(m)
        # field -> (indices into it, the symbol written there)
        self._writes: dict[str, tuple[list[int], list[str]]] = {
            "body": ([], []),
            "stiffness": ([], []),
            "damping": ([], []),
        }
        for s in ann.params:
            for t in ann.params[s]:
                obj = mujoco.mjtObj.mjOBJ_BODY if t.kind == "body" else mujoco.mjtObj.mjOBJ_TENDON
                idx, syms = self._writes["body" if t.kind == "body" else t.attribute]
                idx.append(mujoco.mj_name2id(m, obj, t.name)), syms.append(s)
        bodies = self._writes["body"][0]
        self._shape = m.body_inertia[bodies] / m.body_mass[bodies, None]
        lin = linear.linearize(m, asm.driven)
        self._layout = (lin.dof_names, lin.driven, lin.free)
        axes = asm.annotations.axes
        self._rows = {
            name: linear.site_jacobian(m, site, axes[axis])
            for name, (site, axis) in asm.annotations.outputs.items()
            if axis in axes
        }
        self.lin = lin
        self._reaction_is_dpmi = self._reaction_matches()

    def _reaction_matches(self) -> bool:
        # The drive's reaction equals the contacts' force (one solve instead of a sum over
        # tendons) when the handle itself carries no mass; check it on this model.
        if not self.asm.annotations.contacts:
            return False
        f = self.targets.frequency_hz
        r = biodynamics.Response(f, linear.base_motion_response(self.lin, f), self.lin)
        v = 1j * r.omega * biodynamics.grip_motion(self.asm, r)
        return bool(np.allclose(linear.driven_force(self.lin, f, r.q) / v, biodynamics.dpmi(self.asm, r), rtol=1e-9))

    def set(self, values: dict[str, float]) -> None:
        m = self.asm.model
        (bodies, masses), (ks, k_syms), (cs, c_syms) = self._writes.values()
        mass = np.array([values[s] for s in masses])
        m.body_mass[bodies] = mass
        m.body_inertia[bodies] = self._shape * mass[:, None]  # fixed geometry: inertia scales with mass
        m.tendon_stiffness[ks] = [values[s] for s in k_syms]
        m.tendon_damping[cs] = [values[s] for s in c_syms]
        # MuJoCo caches mass-dependent constants (e.g. the diagonal inertia of simple
        # bodies); recompute them, or a mass written here would not reach M.
        mujoco.mj_setConst(m, self._data)
        self.lin = linear.LinearModel(*linear.matrices_in_place(m, self._data), *self._layout)

    def responses(self, values: dict[str, float]) -> dict[str, np.ndarray]:
        """DPMI and transmissibilities (those in ``keys``, or all) for ``values``."""
        self.set(values)
        f = self.targets.frequency_hz
        r = biodynamics.Response(f, linear.base_motion_response(self.lin, f), self.lin)
        self.last = r
        want = self.keys
        out = {}
        g = biodynamics.grip_motion(self.asm, r)
        if self.asm.annotations.contacts and (want is None or "dpmi" in want):
            out["dpmi"] = (
                linear.driven_force(self.lin, f, r.q) / (1j * r.omega * g)
                if self._reaction_is_dpmi
                else biodynamics.dpmi(self.asm, r)
            )
        out.update({k: (r.q @ row) / g for k, row in self._rows.items() if want is None or k in want})
        return out

    @property
    def analytic(self) -> bool:
        """Whether :meth:`derivatives` applies: the handle is the driven coordinate (its
        motion is the unit reference) and the drive's reaction is the DPMI."""
        return self._reaction_is_dpmi and self.asm.driven == self.asm.annotations.grip_joint

    def sensitivities(self, values: dict[str, float], symbols: list[str]) -> np.ndarray:
        """dM, dC, dK per unit of each symbol, shape (3, n_symbols, nv, nv).

        Masses (with their inertias), stiffnesses and dampings enter M, C and K linearly, so
        a difference over any step is exact; the compiled model computes it.
        """
        self.set(values)
        ref = np.stack([self.lin.M, self.lin.C, self.lin.K])
        out = np.empty((3, len(symbols)) + ref.shape[1:])
        for j, s in enumerate(symbols):
            self.set(dict(values, **{s: 2.0 * values[s]}))
            out[:, j] = (np.stack([self.lin.M, self.lin.C, self.lin.K]) - ref) / values[s]
        self.set(values)
        return out

    def derivatives(self, dmck: np.ndarray) -> dict[str, np.ndarray]:
        """d(response)/d(parameter) at the last :meth:`responses` call, shape (n_freq, n_symbols).

        From D(w) q = 0 on the free rows with the handle's q fixed at 1:
        dq_f = -D_ff^-1 (dD q)_f, and the outputs are linear in q.
        """
        r, lin = self.last, self.lin
        w = r.omega[:, None, None, None]
        dD = dmck[2][None] - w**2 * dmck[0][None] + 1j * w * dmck[1][None]  # (nf, P, nv, nv)
        dDq = np.einsum("kpij,kj->kip", dD, r.q)  # (nf, nv, P)
        f, b = lin.free, lin.driven
        D = lin.K[None] - r.omega[:, None, None] ** 2 * lin.M[None] + 1j * r.omega[:, None, None] * lin.C[None]
        dq = np.zeros_like(dDq)
        dq[:, f] = np.linalg.solve(D[:, f][:, :, f], -dDq[:, f])
        out = {}
        if "dpmi" in (self.keys or ("dpmi",)) and self.asm.annotations.contacts:
            dF = dDq[:, b] + np.einsum("kj,kjp->kp", D[:, b], dq)
            out["dpmi"] = dF / (1j * r.omega[:, None])
        for k, row in self._rows.items():
            if self.keys is None or k in self.keys:
                out[k] = np.einsum("j,kjp->kp", row, dq)
        return out
