"""A model as a state space: A, B, C, D of the linearization the frequency-domain results use.

Convention (SI units throughout): the one input is the handle acceleration ``handle_acc``
(m/s^2) along the driven axis; the state is every coordinate's displacement, then every
coordinate's velocity (m or rad, m/s or rad/s; the handle's own two first); the outputs are
the driving-point force on the handle ``driving_point_force`` (N; one per contact as well,
``driving_point_force_<contact>``, for a model with several) and the acceleration of each
``hav:output`` site along its axis, ``<output>_acc`` (m/s^2). So
``H(jw) = C (jwI - A)^-1 B + D`` is the apparent mass (kg) in the force rows and the
transmissibility (1) in the acceleration rows, and ``jw H`` of the force rows is the
driving-point mechanical impedance (N s/m) of :meth:`hav_sim.api.Model.frf`.

The matrices come from :func:`hav_sim.model.linear.acceleration_drive` of the same
``mjd_inverseFD`` linearization as :mod:`hav_sim.frequency.biodynamics`.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hav_sim import validate
from hav_sim.errors import HavSimError
from hav_sim.frequency import biodynamics
from hav_sim.model import assembly, linear

__all__ = ["StateSpace", "state_space"]


@dataclass(frozen=True, repr=False)
class StateSpace:
    """dx/dt = A x + B u, y = C x + D u, with every state, input and output named, SI units.

    Attributes
    ----------
    A, B, C, D : ndarray
        The matrices, shapes (n, n), (n, 1), (p, n), (p, 1).
    states, inputs, outputs : tuple of str
        The names: ``q_<joint>`` and ``v_<joint>``; ``handle_acc``; ``driving_point_force``,
        ``<output>_acc``.
    state_units, input_units, output_units : tuple of str
        The unit of each (``m``, ``rad``, ``m/s``, ``rad/s``; ``m/s^2``; ``N``).
    name : str
        The model's name.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    state_units: tuple[str, ...]
    inputs: tuple[str, ...]
    input_units: tuple[str, ...]
    outputs: tuple[str, ...]
    output_units: tuple[str, ...]
    name: str = ""

    def __repr__(self) -> str:
        outs = ", ".join(f"{o} [{u}]" for o, u in zip(self.outputs, self.output_units))
        ins = ", ".join(f"{i} [{u}]" for i, u in zip(self.inputs, self.input_units))
        return f"StateSpace({self.name}: {len(self.states)} states; inputs {ins}; outputs {outs})"

    def frequency_response(self, frequency_hz) -> np.ndarray:
        """H(jw) = C (jwI - A)^-1 B + D at each frequency.

        Parameters
        ----------
        frequency_hz : array_like
            Frequencies, Hz, > 0.

        Returns
        -------
        ndarray, complex, shape (nf, outputs, inputs)
            Output per unit input, in output unit per input unit (kg for the force rows).

        Raises
        ------
        HavSimError
            If ``frequency_hz`` is not what :meth:`hav_sim.api.Model.frf` takes (a non-empty
            1-D array of frequencies in the allowed range).
        """
        from hav_sim import api  # the API's own check of frequencies, as Model.frf makes it

        f = api._frequencies(frequency_hz)
        jw = 2j * np.pi * f[:, None, None]
        x = np.linalg.solve(
            jw * np.eye(len(self.states))[None] - self.A[None], np.broadcast_to(self.B, (f.size, *self.B.shape))
        )
        return self.C[None] @ x + self.D[None]

    def to_control(self):
        """The same system as a python-control ``StateSpace``, with its signals named.

        Returns
        -------
        control.StateSpace
            ``control.ss(A, B, C, D)`` with ``inputs``, ``outputs`` and ``states`` named.

        Raises
        ------
        HavSimError
            If python-control is not installed (the ``[control]`` extra).
        """
        ct = validate.optional("control", "StateSpace.to_control()")
        return ct.ss(
            self.A, self.B, self.C, self.D, inputs=list(self.inputs), outputs=list(self.outputs),
            states=list(self.states), name=self.name or None,
        )  # fmt: skip


def _site_mass(asm: assembly.Assembly, site: str) -> float:
    sid = mujoco.mj_name2id(asm.model, mujoco.mjtObj.mjOBJ_SITE, site)
    if sid < 0:
        raise HavSimError(f"model: contact site {site!r} does not exist")
    return float(asm.model.body_mass[asm.model.site_bodyid[sid]])


def _contact_row(asm: assembly.Assembly, g: int, contact: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(on q, on q', on q'') of the force the handle applies to one contact (Eqs. 4.6a, 4.19)."""
    site, tendons = asm.annotations.contacts[contact]
    nv = asm.model.nv
    on_q, on_v, on_a = np.zeros(nv), np.zeros(nv), np.zeros(nv)
    on_a[g] = _site_mass(asm, site)
    for t in tendons:
        coef = linear.tendon_coefficients(asm.model, t)
        k, c = linear.tendon_stiffness_damping(asm.model, t)
        on_q += coef[g] * k * coef
        on_v += coef[g] * c * coef
    return on_q, on_v, on_a


def state_space(asm: assembly.Assembly, lin: linear.LinearModel) -> StateSpace:
    """The handle-driven model ``asm`` as a :class:`StateSpace` (the module's convention).

    Parameters
    ----------
    asm : hav_sim.model.assembly.Assembly
        A handle-driven assembly whose driven coordinate is its grip joint.
    lin : hav_sim.model.linear.LinearModel
        Its linearization (:func:`hav_sim.model.linear.linearize`).

    Returns
    -------
    StateSpace

    Raises
    ------
    HavSimError
        If the model has not one driven coordinate, or it is not the handle (grip) joint.
    """
    A, B = linear.acceleration_drive(lin)
    nv, b = lin.M.shape[0], lin.driven
    if lin.dof_names[b] != asm.annotations.grip_joint:
        raise HavSimError(f"model: the driven joint {lin.dof_names[b]} is not the handle {asm.annotations.grip_joint}")
    acc_x, acc_u = A[nv:], B[nv:]  # q'' = acc_x x + acc_u u
    contacts = biodynamics.contacts_on(asm, asm.annotations.grip_joint)
    rows = {c: _contact_row(asm, b, c) for c in contacts}
    names, C, D = [], [], []

    def output(name: str, on_q, on_v, on_a) -> None:
        names.append(name)
        C.append(np.concatenate([on_q, on_v]) + on_a @ acc_x)
        D.append(on_a @ acc_u)

    output("driving_point_force", *(sum(r[i] for r in rows.values()) for i in range(3)))
    if len(asm.annotations.contacts) > 1:
        for c, r in rows.items():
            output(f"driving_point_force_{c}", *r)
    for name, (site, axis) in asm.annotations.outputs.items():
        if axis not in asm.annotations.axes:
            raise HavSimError(f"model: output {name!r} uses axis {axis!r} but hav:axis:{axis} is not declared")
        row = linear.site_jacobian(asm.model, site, asm.annotations.axes[axis])
        output(f"{name}_acc", np.zeros(nv), np.zeros(nv), row)
    units = ["rad" if _hinge(asm, j) else "m" for j in lin.dof_names]
    return StateSpace(
        A, B, np.array(C), np.array(D),
        tuple(f"q_{j}" for j in lin.dof_names) + tuple(f"v_{j}" for j in lin.dof_names),
        tuple(units) + tuple(u + "/s" for u in units),
        ("handle_acc",), ("m/s^2",),
        tuple(names), tuple("N" if n.startswith("driving_point_force") else "m/s^2" for n in names),
        asm.name,
    )  # fmt: skip


def _hinge(asm: assembly.Assembly, joint: str) -> bool:
    jid = mujoco.mj_name2id(asm.model, mujoco.mjtObj.mjOBJ_JOINT, joint)
    return int(asm.model.jnt_type[jid]) == int(mujoco.mjtJoint.mjJNT_HINGE)
