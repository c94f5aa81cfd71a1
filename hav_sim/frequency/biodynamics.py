"""Frequency-domain biodynamic responses of an assembly: DPMI, apparent mass,
transmissibility, link forces, and the handle's APMS and limiting frequency.

All functions evaluate the linearized compiled model (:mod:`hav_sim.model.linear`).
Motion outputs are referred to the handle motion (the ``grip`` coordinate), as the
thesis refers transmissibility to the handle acceleration (Eq. 4.16).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hav_sim.model import annotations, linear
from hav_sim.model.assembly import Assembly, parameter_sources
from hav_sim.errors import HavSimError


@dataclass(frozen=True)
class Response:
    """Harmonic response of an assembly on a frequency grid.

    Attributes
    ----------
    frequency_hz : ndarray
    q : ndarray, complex, shape (nf, nv)
        Coordinate response per unit driven displacement.
    lin : linear.LinearModel
    grip : str
        The handle joint the driving-point quantities refer to: the model's
        ``grip_<drive axis>``, or for an assembly with several driven handle axes the one
        this response drives.
    """

    frequency_hz: np.ndarray
    q: np.ndarray
    lin: linear.LinearModel
    grip: str = annotations.GRIP_JOINT

    @property
    def omega(self) -> np.ndarray:
        return 2.0 * np.pi * self.frequency_hz


def respond(asm: Assembly, freqs_hz: np.ndarray, drive: str | None = None) -> Response:
    """Linearize an assembly and solve its base-motion response.

    Parameters
    ----------
    asm : Assembly
        The assembled model (:mod:`hav_sim.model.assembly`).
    freqs_hz : array_like, shape (nf,)
        Frequencies, Hz, all positive.
    drive : str, optional
        For an assembly with several driven handle joints (``grip_x``, ``grip_y``,
        ``grip_z`` of a tri-axial handle): the one moved, the others held; the
        driving-point quantities of the response then refer to that joint.

    Returns
    -------
    Response
        The coordinate responses per unit driven displacement, with the linear model and the
        handle joint they refer to.

    Raises
    ------
    HavSimError
        If ``freqs_hz`` is not a non-empty 1-D list of positive frequencies, or ``drive`` is
        not a driven joint of the assembly.
    """
    freqs_hz = np.asarray(freqs_hz, dtype=float)
    if freqs_hz.ndim != 1 or freqs_hz.size == 0 or np.any(freqs_hz <= 0):
        raise HavSimError("frequency: need a non-empty list of positive frequencies (Hz)")
    lin = linear.linearize(asm.model, asm.driven)
    if drive is None:
        return Response(freqs_hz, linear.base_motion_response(lin, freqs_hz), lin, asm.annotations.grip_joint)
    names = [lin.dof_names[i] for i in lin.drives]
    if drive not in names:
        raise HavSimError(f"drive: {drive!r} is not a driven joint of {asm.name} (allowed: {', '.join(names)})")
    return Response(freqs_hz, linear.base_motion_responses(lin, freqs_hz)[..., names.index(drive)], lin, drive)


def _dof(asm: Assembly, joint: str) -> int:
    jid = mujoco.mj_name2id(asm.model, mujoco.mjtObj.mjOBJ_JOINT, joint)
    if jid < 0:
        raise HavSimError(f"model: joint {joint!r} does not exist")
    return int(asm.model.jnt_dofadr[jid])


def grip_motion(asm: Assembly, r: Response) -> np.ndarray:
    """Handle (grip) displacement per unit driven displacement.

    Parameters
    ----------
    asm : Assembly
        The assembled model (:mod:`hav_sim.model.assembly`).
    r : Response
        Its harmonic response (:func:`respond`).

    Returns
    -------
    ndarray, complex, shape (nf,)
        The grip coordinate's response, m/m (rad/m for a rotational joint).

    Raises
    ------
    HavSimError
        If the model has no joint named ``r.grip``.
    """
    return r.q[:, _dof(asm, r.grip)]


def tendon_force(asm: Assembly, r: Response, tendon: str) -> np.ndarray:
    """Tension k s + c ds/dt of a tendon, per unit driven displacement (N/m).

    Parameters
    ----------
    asm : Assembly
        The assembled model (:mod:`hav_sim.model.assembly`).
    r : Response
        Its harmonic response (:func:`respond`).
    tendon : str
        The tendon's name in the model.

    Returns
    -------
    ndarray, complex, shape (nf,)
        The tension per unit driven displacement, N/m.
    """
    coef = linear.tendon_coefficients(asm.model, tendon)
    k, c = linear.tendon_stiffness_damping(asm.model, tendon)
    return (k + 1j * r.omega * c) * (r.q @ coef)


def contact_force(asm: Assembly, r: Response, contact: str) -> np.ndarray:
    """Force the handle applies to one driving point (Eqs. 4.6a, 4.19).

    f = m_t a_grip + sum over the contact's tendons of coef_grip * tension: the
    contact tissue's inertia plus the springs and dampers it loads the handle with.

    Parameters
    ----------
    asm : Assembly
        The assembled model (:mod:`hav_sim.model.assembly`).
    r : Response
        Its harmonic response (:func:`respond`).
    contact : str
        The driving point, a key of the model's ``hav:contact`` annotations (``fingers``).

    Returns
    -------
    ndarray, complex, shape (nf,)
        The force per unit driven displacement, N/m.

    Raises
    ------
    HavSimError
        If the model declares no such contact, or its site or the grip joint does not exist.
    """
    if contact not in asm.annotations.contacts:
        raise HavSimError(f"contact {contact!r} not in model; contacts: {', '.join(asm.annotations.contacts)}")
    site, tendons = asm.annotations.contacts[contact]
    sid = mujoco.mj_name2id(asm.model, mujoco.mjtObj.mjOBJ_SITE, site)
    if sid < 0:
        raise HavSimError(f"model: contact site {site!r} does not exist")
    mass = asm.model.body_mass[asm.model.site_bodyid[sid]]
    g = _dof(asm, r.grip)
    force = -(r.omega**2) * mass * r.q[:, g]
    for t in tendons:
        force = force + linear.tendon_coefficients(asm.model, t)[g] * tendon_force(asm, r, t)
    return force


def dpmi(asm: Assembly, r: Response, contact: str | None = None) -> np.ndarray:
    """Driving-point mechanical impedance F / v_grip (N s/m), total or of one contact.

    The total is the sum over the contacts that load the response's handle joint
    (Eq. 4.20; every contact, for a handle with one axis); for a handle-driven assembly
    it equals the drive's reaction force divided by the handle velocity.

    Parameters
    ----------
    asm : Assembly
        The assembled model (:mod:`hav_sim.model.assembly`).
    r : Response
        Its harmonic response (:func:`respond`).
    contact : str, optional
        One driving point; None for the total.

    Returns
    -------
    ndarray, complex, shape (nf,)
        The DPMI, N s/m.

    Raises
    ------
    HavSimError
        If ``contact`` is unknown, or no contact loads the handle joint.
    """
    v = 1j * r.omega * grip_motion(asm, r)
    if contact is not None:
        return contact_force(asm, r, contact) / v
    contacts = contacts_on(asm, r.grip)
    if not contacts:
        raise HavSimError(f"model declares no hav:contact driving points on {r.grip}")
    return sum(contact_force(asm, r, c) for c in contacts) / v


def contacts_on(asm: Assembly, grip: str | None = None) -> list[str]:
    """The driving points whose tendons load a handle joint (all of them, for a one-axis handle).

    Parameters
    ----------
    asm : Assembly
        The assembled model (:mod:`hav_sim.model.assembly`).
    grip : str, optional
        The handle joint; None for the model's grip joint.

    Returns
    -------
    list of str
        The contacts, in the model's declaration order.

    Raises
    ------
    HavSimError
        If the model has no such joint.

    Examples
    --------
    >>> from hav_sim.model import assembly
    >>> contacts_on(assembly.triaxial_driven({"x": "iso10068", "y": "iso10068", "z": "bent_arm"}), "grip_z")
    ['z_fingers', 'z_palm']
    """
    g = _dof(asm, grip or asm.annotations.grip_joint)
    return [
        c
        for c, (_, tendons) in asm.annotations.contacts.items()
        if any(linear.tendon_coefficients(asm.model, t)[g] != 0.0 for t in tendons)
    ]


def apparent_mass(asm: Assembly, r: Response, contact: str | None = None) -> np.ndarray:
    """Apparent mass F / a_grip (kg) = DPMI / (j w).

    Parameters
    ----------
    asm : Assembly
        The assembled model (:mod:`hav_sim.model.assembly`).
    r : Response
        Its harmonic response (:func:`respond`).
    contact : str, optional
        One driving point; None for the total.

    Returns
    -------
    ndarray, complex, shape (nf,)
        The apparent mass, kg.

    Raises
    ------
    HavSimError
        As :func:`dpmi`.
    """
    return dpmi(asm, r, contact) / (1j * r.omega)


def transmissibility(asm: Assembly, r: Response) -> dict[str, np.ndarray]:
    """Each declared motion output divided by the handle motion (Eqs. 4.16-4.18).

    Parameters
    ----------
    asm : Assembly
        The assembled model (:mod:`hav_sim.model.assembly`).
    r : Response
        Its harmonic response (:func:`respond`).

    Returns
    -------
    dict of str to ndarray
        Output name (``hav:output``) -> complex transmissibility, shape (nf,), dimensionless.
        A model without the grip joint is referred to the driven displacement instead.

    Raises
    ------
    HavSimError
        If an output uses an axis the model does not declare.
    """
    ann = asm.annotations
    g = grip_motion(asm, r) if _has_joint(asm, r.grip) else 1.0
    out = {}
    for name, (site, axis) in ann.outputs.items():
        if axis not in ann.axes:
            raise HavSimError(f"model: output {name!r} uses axis {axis!r} but hav:axis:{axis} is not declared")
        row = linear.site_jacobian(asm.model, site, ann.axes[axis])
        out[name] = (r.q @ row) / g
    return out


def _has_joint(asm: Assembly, joint: str) -> bool:
    return mujoco.mj_name2id(asm.model, mujoco.mjtObj.mjOBJ_JOINT, joint) >= 0


def apms(asm: Assembly, r: Response, reference: str = "b") -> np.ndarray:
    """Apparent mass of the handle from its support-link force (Eqs. 2.3-2.4), kg.

    Parameters
    ----------
    asm : Assembly
        The assembled model (:mod:`hav_sim.model.assembly`).
    r : Response
        Its harmonic response (:func:`respond`).
    reference : {'b', 'h'}
        Divide by the fixture ('b') or the cap ('h') acceleration.

    Returns
    -------
    ndarray, complex, shape (nf,)
        The APMS, kg.

    Raises
    ------
    HavSimError
        If the model declares no ``hav:force:support`` link, or ``reference`` is neither
        'b' nor 'h'.
    """
    if "support" not in asm.annotations.forces:
        raise HavSimError("model declares no hav:force:support link")
    # The force the support sensors pass from the fixture to the handle: the link's
    # stretch is z_handle - z_fixture, so that force is minus the link tension.
    force = -tendon_force(asm, r, asm.annotations.forces["support"])
    if reference == "b":
        disp = r.q[:, r.lin.driven]
    elif reference == "h":
        disp = grip_motion(asm, r)
    else:
        raise HavSimError("reference: must be 'b' (fixture) or 'h' (handle cap)")
    return force / (-(r.omega**2) * disp)


def limiting_frequency(
    asm: Assembly, reference: str, tolerance: float = 0.05, f_ref: float = 10.0, f_max: float = 20000.0
) -> float:
    """First frequency where |APMS| deviates from its ``f_ref`` value by ``tolerance``.

    The crossing is bracketed on a 1 Hz grid and then solved to 1e-6 Hz, so the
    result does not depend on a plotting resolution (f_L: the first 5 % departure from the 10 Hz value, Sec. 2.3.1).

    Parameters
    ----------
    asm : Assembly
        The fixture assembly (:func:`hav_sim.model.assembly.fixture_driven`).
    reference : {'b', 'h'}
        Fixture ('b') or cap ('h') acceleration as the APMS reference (:func:`apms`).
    tolerance : float, optional
        The relative departure that ends the usable band (0.05: 5 %).
    f_ref : float, optional
        The frequency whose |APMS| is the reference, Hz.
    f_max : float, optional
        The highest frequency searched, Hz.

    Returns
    -------
    float
        The limiting frequency f_L, Hz.

    Raises
    ------
    HavSimError
        If |APMS| stays within ``tolerance`` up to ``f_max``, or as :func:`apms`.
    """
    ref = abs(apms(asm, respond(asm, np.array([f_ref])), reference)[0])

    def excess(f: float) -> float:
        val = abs(apms(asm, respond(asm, np.array([f])), reference)[0])
        return abs(val / ref - 1.0) - tolerance

    grid = np.arange(f_ref + 1.0, f_max, 1.0)
    vals = np.abs(np.abs(apms(asm, respond(asm, grid), reference)) / ref - 1.0) - tolerance
    above = np.nonzero(vals > 0)[0]
    if above.size == 0:
        raise HavSimError(f"|APMS| stays within {tolerance:.0%} up to {f_max:g} Hz")
    i = above[0]
    lo = grid[i - 1] if i > 0 else f_ref
    from scipy.optimize import brentq  # scipy.optimize is slow to import; only this search needs it

    return float(brentq(excess, lo, grid[i], xtol=1e-6))


def mag_phase(x: np.ndarray, coherence: np.ndarray | None = None) -> dict:
    """A complex response as JSON lists: ``magnitude``, ``phase_deg`` (and ``coherence``).

    Parameters
    ----------
    x : ndarray, complex
        The response.
    coherence : ndarray, optional
        Its coherence, listed beside it when given.

    Returns
    -------
    dict
        ``magnitude`` (in the unit of ``x``), ``phase_deg`` (degrees) and, when given,
        ``coherence``, each a list.

    Examples
    --------
    >>> mag_phase(np.array([1j]), np.array([0.5]))
    {'magnitude': [1.0], 'phase_deg': [90.0], 'coherence': [0.5]}
    """
    out = {"magnitude": np.abs(x).tolist(), "phase_deg": np.degrees(np.angle(x)).tolist()}
    if coherence is not None:
        out["coherence"] = np.asarray(coherence).tolist()
    return out


def frf_document(asm: Assembly, freqs: np.ndarray) -> dict:
    """The ``hav-sim frf --json`` document of a handle-driven assembly.

    Parameters
    ----------
    asm : Assembly
        Handle-driven (:func:`hav_sim.model.assembly.handle_driven`).
    freqs : ndarray
        Frequencies, Hz.

    Returns
    -------
    dict
        ``model``, ``parameters``, ``frequency_hz``, ``dpmi`` (and ``dpmi_<contact>`` for
        a model with several contacts), ``apparent_mass`` and ``transmissibility``
        (output -> curve); each curve as :func:`mag_phase`.
    """
    freqs = np.asarray(freqs, dtype=float)
    r = respond(asm, freqs)
    doc = {
        "model": asm.name,
        "parameters": parameter_sources(asm),
        "frequency_hz": freqs.tolist(),
        "dpmi": mag_phase(dpmi(asm, r)),
    }
    contacts = list(asm.annotations.contacts)
    if len(contacts) > 1:
        for c in contacts:
            doc[f"dpmi_{c}"] = mag_phase(dpmi(asm, r, c))
    doc["apparent_mass"] = mag_phase(apparent_mass(asm, r))
    doc["transmissibility"] = {k: mag_phase(v) for k, v in transmissibility(asm, r).items()}
    return doc
