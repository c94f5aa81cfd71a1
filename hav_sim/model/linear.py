"""Linearization of the compiled MuJoCo model and its steady-state harmonic response.

M, C and K are never written by hand here: :func:`linearize` reads them from the
compiled ``MjModel`` with ``mjd_inverseFD`` (inverse dynamics derivatives:
dF/dqacc = M, dF/dqvel = C, dF/dqpos = K at the reference posture).

Base motion: the driven coordinate b (``grip_z`` or ``fixture_z``) moves as
``Z e^{jwt}``; the free coordinates f answer with

    (K_ff - w^2 M_ff + j w C_ff) X_f = -(K_fb - w^2 M_fb + j w C_fb) Z       (Eq. 4.15)

and every output (site motion, tendon force, driving-point force) is a linear
functional of the full coordinate vector q = [Z, X_f]. All responses here are per
unit driven displacement Z; ratios such as transmissibility do not depend on it.
Several driven coordinates (a handle prescribed along x_h, y_h and z_h at once) give one
such column of base motion each, the other driven coordinates held
(:func:`base_motion_responses`); for a linear model the response to all of them together
is the sum of the columns weighted by each coordinate's motion.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from hav_sim.errors import HavSimError

# Finite-difference step for mjd_inverseFD. The models are linear in q and v, so the
# derivative is exact to rounding for any small step; 1e-6 keeps rounding near 1e-10.
_FD_EPS = 1e-6


@dataclass(frozen=True)
class LinearModel:
    """M, C, K of a compiled model, partitioned into driven and free coordinates.

    Attributes
    ----------
    M, C, K : ndarray, shape (nv, nv)
        Mass, damping and stiffness matrices in generalized coordinates.
    dof_names : tuple of str
        Joint name of each coordinate.
    driven : int or None
        Index of the driven coordinate (None: every coordinate is free, or several are
        driven).
    free : ndarray of int
        Indices of the free coordinates.
    drives : tuple of int
        Indices of every driven coordinate: ``(driven,)`` for one, e.g. the three handle
        slides of a tri-axial assembly for several (:func:`base_motion_responses`).
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    dof_names: tuple[str, ...]
    driven: int | None
    free: np.ndarray
    drives: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        if self.drives is None:
            object.__setattr__(self, "drives", () if self.driven is None else (self.driven,))

    def dynamic_stiffness(self, omega: float) -> np.ndarray:
        """K - w^2 M + j w C at one angular frequency (rad/s).

        Parameters
        ----------
        omega : float
            Angular frequency, rad/s.

        Returns
        -------
        ndarray, complex, shape (nv, nv)
            The dynamic stiffness matrix.
        """
        return self.K - omega**2 * self.M + 1j * omega * self.C


def system_matrices(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K of a compiled model at its reference configuration ``qpos0``.

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled model.

    Returns
    -------
    M, C, K : ndarray, shape (nv, nv)
    """
    # The continuous-time derivatives do not depend on the integrator, but
    # mjd_inverseFD refuses RK4 models, so derive them from a copy set to Euler.
    model = derivative_copy(model)
    return matrices_in_place(model, mujoco.MjData(model))


def derivative_copy(model: mujoco.MjModel) -> mujoco.MjModel:
    """A copy of ``model`` that :func:`matrices_in_place` accepts (Euler, continuous time).

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled model (not changed).

    Returns
    -------
    mujoco.MjModel
        The copy.
    """
    model = copy.deepcopy(model)
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)
    return model


def matrices_in_place(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K of a :func:`derivative_copy` model at ``qpos0``, using ``data`` as scratch.

    For repeated evaluation after writing new values into the model's fields (call
    ``mj_setConst`` first when masses changed): no copy of the model is made.

    Parameters
    ----------
    model : mujoco.MjModel
        A :func:`derivative_copy` model.
    data : mujoco.MjData
        Scratch data of ``model``.

    Returns
    -------
    tuple of ndarray
        M, C, K.
    """
    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    nv = model.nv
    dfdq = np.zeros((nv, nv))
    dfdv = np.zeros((nv, nv))
    dfda = np.zeros((nv, nv))
    mujoco.mjd_inverseFD(model, data, _FD_EPS, 0, dfdq, dfdv, dfda, None, None, None, None)
    # mjd_inverseFD returns the transposed (column-major) Jacobians.
    return dfda.T.copy(), dfdv.T.copy(), dfdq.T.copy()


def dof_names(model: mujoco.MjModel) -> tuple[str, ...]:
    """Joint name of each generalized coordinate (slide and hinge joints only).

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled model.

    Returns
    -------
    tuple of str
        One name per coordinate.

    Raises
    ------
    HavSimError
        If the model has a joint other than slide or hinge.
    """
    names = []
    for i in range(model.nv):
        j = model.dof_jntid[i]
        if model.jnt_type[j] not in (int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)):
            raise HavSimError("model: only slide and hinge joints are supported by the linear analysis")
        names.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j))
    return tuple(names)


def linearize(model: mujoco.MjModel, driven: str | tuple[str, ...] | None) -> LinearModel:
    """Linearize a compiled model and split off its driven coordinate(s).

    Parameters
    ----------
    model : mujoco.MjModel
    driven : str, tuple of str, or None
        Name of the slide joint whose motion is prescribed, or the names of several
        (a tri-axial handle); None leaves every coordinate free (e.g. the
        force-excited ISO 10068 model).

    Returns
    -------
    LinearModel
        M, C, K about ``qpos0``, the coordinate names and the driven and free indices.

    Raises
    ------
    HavSimError
        If a driven joint does not exist, or the model has a joint other than slide or hinge.
    """
    names = dof_names(model)
    drives = () if driven is None else (driven,) if isinstance(driven, str) else tuple(driven)
    for d in drives:
        if d not in names:
            raise HavSimError(f"model: driven joint {d!r} not found; joints: {', '.join(names)}")
    M, C, K = system_matrices(model)
    idx = tuple(names.index(d) for d in drives)
    free = np.array([i for i in range(model.nv) if i not in idx], dtype=int)
    return LinearModel(M, C, K, names, idx[0] if len(idx) == 1 else None, free, idx)


def base_motion_response(lin: LinearModel, freqs_hz: np.ndarray) -> np.ndarray:
    """Full coordinate response q(w) per unit driven displacement (Eq. 4.15).

    Parameters
    ----------
    lin : LinearModel
    freqs_hz : array_like, shape (nf,)
        Frequencies, Hz (> 0).

    Returns
    -------
    ndarray, complex, shape (nf, nv)
        q[k] with q[k, driven] = 1.

    Raises
    ------
    HavSimError
        If the model has not exactly one driven coordinate.
    """
    if lin.driven is None:
        raise HavSimError(
            "base motion needs one driven coordinate"
            + (f" (this model has {len(lin.drives)}: use base_motion_responses)" if lin.drives else "")
        )
    return base_motion_responses(lin, freqs_hz)[..., 0]


def base_motion_responses(lin: LinearModel, freqs_hz: np.ndarray) -> np.ndarray:
    """Full coordinate response per unit displacement of each driven coordinate, the others held.

    Parameters
    ----------
    lin : LinearModel
    freqs_hz : array_like, shape (nf,)
        Frequencies, Hz (> 0).

    Returns
    -------
    ndarray, complex, shape (nf, nv, nd)
        ``q[k, :, j]``: the response to a unit motion of ``lin.drives[j]`` with the other
        driven coordinates at rest (Eq. 4.15 with one column of base motion per drive);
        ``q[k, lin.drives[i], j] = (i == j)``.

    Raises
    ------
    HavSimError
        If the model has no driven coordinate.

    Examples
    --------
    >>> from hav_sim.model import assembly
    >>> asm = assembly.triaxial_driven({"x": "iso10068", "y": "iso10068", "z": "bent_arm"})
    >>> q = base_motion_responses(linearize(asm.model, asm.driven), [10.0, 100.0])
    >>> q.shape == (2, asm.model.nv, 3)
    True
    """
    if not lin.drives:
        raise HavSimError("base motion needs a driven coordinate")
    freqs_hz = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
    f, b = lin.free, list(lin.drives)
    ix = np.ix_(f, f)
    out = np.zeros((freqs_hz.size, lin.M.shape[0], len(b)), dtype=complex)
    out[:, b, np.arange(len(b))] = 1.0
    # Batched solves, in chunks to bound memory for long line spectra.
    for s0 in range(0, freqs_hz.size, 4096):
        w = 2.0 * np.pi * freqs_hz[s0 : s0 + 4096, None, None]
        D = lin.K[None] - w**2 * lin.M[None] + 1j * w * lin.C[None]
        out[s0 : s0 + 4096, f] = np.linalg.solve(D[:, ix[0], ix[1]], -D[:, f][:, :, b])
    return out


def driven_force(lin: LinearModel, freqs_hz: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Generalized force the drive applies on the driven coordinate, per unit Z.

    This is the total driving-point force: for a hand-arm model on a prescribed handle
    it is F in DPMI = F / v (Eq. 4.20); on the fixture it includes the fixture's inertia.

    Parameters
    ----------
    lin : LinearModel
        The linear model.
    freqs_hz : ndarray
        Frequencies, Hz.
    q : ndarray
        Coordinate responses (:func:`base_motion_response`).

    Returns
    -------
    ndarray, complex
        The force per unit driven displacement at each frequency.
    """
    w = 2.0 * np.pi * np.atleast_1d(np.asarray(freqs_hz, dtype=float))[:, None]
    b = lin.driven
    return np.einsum("kj,kj->k", lin.K[b] - w**2 * lin.M[b] + 1j * w * lin.C[b], q)


def site_jacobian(model: mujoco.MjModel, site: str, axis: np.ndarray) -> np.ndarray:
    """Row vector mapping coordinate displacements to a site's displacement along ``axis``.

    The site's translational Jacobian at ``qpos0``, projected on the unit axis: exact
    for the small-motion (linear) model, e.g. z_ua + l_us theta_ua at the shoulder.

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled model.
    site : str
        The output site.
    axis : ndarray
        Unit direction, world frame.

    Returns
    -------
    ndarray, shape (nv,)
        The row vector.

    Raises
    ------
    HavSimError
        If the site does not exist.
    """
    sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if sid < 0:
        raise HavSimError(f"model: output site {site!r} does not exist")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, None, sid)
    return axis @ jacp


def tendon_coefficients(model: mujoco.MjModel, tendon: str) -> np.ndarray:
    """Row vector of a fixed tendon's length in coordinates: stretch = coef @ q.

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled model.
    tendon : str
        A fixed tendon.

    Returns
    -------
    ndarray, shape (nv,)
        The coefficients.

    Raises
    ------
    HavSimError
        If the tendon does not exist or is not a fixed tendon.
    """
    tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, tendon)
    if tid < 0:
        raise HavSimError(f"model: tendon {tendon!r} does not exist")
    coef = np.zeros(model.nv)
    for w in range(model.tendon_adr[tid], model.tendon_adr[tid] + model.tendon_num[tid]):
        if model.wrap_type[w] != int(mujoco.mjtWrap.mjWRAP_JOINT):
            raise HavSimError(f"model: tendon {tendon!r} must be a fixed tendon (joint terms only)")
        coef[model.jnt_dofadr[model.wrap_objid[w]]] += model.wrap_prm[w]
    return coef


def tendon_stiffness_damping(model: mujoco.MjModel, tendon: str) -> tuple[float, float]:
    """Linear stiffness and damping of a tendon (the first polynomial coefficients).

    Parameters
    ----------
    model : mujoco.MjModel
        A compiled model.
    tendon : str
        A tendon.

    Returns
    -------
    (float, float)
        Stiffness and damping.
    """
    tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, tendon)
    return float(np.ravel(model.tendon_stiffness[tid])[0]), float(np.ravel(model.tendon_damping[tid])[0])


def acceleration_drive(lin: LinearModel) -> tuple[np.ndarray, np.ndarray]:
    """First-order form of the model whose input is the driven coordinate's acceleration.

    The state is x = [q, dq/dt] (every coordinate, the driven one included, in the model's
    order) and the input u = d^2 q_b / dt^2, the driven coordinate's acceleration. The
    driven coordinate integrates u; the free ones obey the same equations as the harmonic
    solution (Eq. 4.15), M_ff q_f'' + C_f q' + K_f q = -M_fb u, so that
    (j w I - A)^-1 B u reproduces :func:`base_motion_response` times the handle motion.

    Parameters
    ----------
    lin : LinearModel
        A model with one driven coordinate.

    Returns
    -------
    A : ndarray, shape (2 nv, 2 nv)
        dx/dt = A x + B u. Its lower half, with that of B, gives q'' = A[nv:] x + B[nv:] u.
    B : ndarray, shape (2 nv, 1)

    Raises
    ------
    HavSimError
        If the model has not exactly one driven coordinate.

    Examples
    --------
    >>> from hav_sim.model import assembly
    >>> asm = assembly.handle_driven("iso10068")
    >>> A, B = acceleration_drive(linearize(asm.model, asm.driven))
    >>> A.shape, B.shape
    ((6, 6), (6, 1))
    """
    if lin.driven is None:
        raise HavSimError("state space needs one driven coordinate (a handle driven along one axis)")
    nv, b, f = lin.M.shape[0], lin.driven, lin.free
    A = np.zeros((2 * nv, 2 * nv))
    B = np.zeros((2 * nv, 1))
    A[:nv, nv:] = np.eye(nv)
    B[nv + b, 0] = 1.0
    # the free accelerations: M_ff q_f'' = -(K_f. q + C_f. q' + M_fb u)
    solve = np.linalg.solve(lin.M[np.ix_(f, f)], np.hstack([lin.K[f], lin.C[f], lin.M[f][:, [b]]]))
    A[nv + f, :nv] = -solve[:, :nv]
    A[nv + f, nv:] = -solve[:, nv : 2 * nv]
    B[nv + f, 0] = -solve[:, 2 * nv]
    return A, B
