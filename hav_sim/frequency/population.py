"""Frequency-domain responses of a population: many parameter sets of one compiled model at once.

A variant is a hand-arm model with its own parameter values. Nothing is recompiled per
variant: :func:`parameter_map` reads, from the compiled MuJoCo model, how its M, C and K
(from ``mjd_inverseFD``, :mod:`hav_sim.model.linear`), its tendons' stiffness and damping and
its bodies' masses depend on the parameters. They are affine in them (a mass scales its
body's inertia with it; a stiffness or damping enters K or C as ``k coef coef^T``), so one
compilation per parameter, with that parameter doubled, gives the map exactly;
:func:`parameter_map` checks it at a further, compiled point and refuses a model that is not.

:func:`evaluate` then assembles every variant's matrices from the map and solves all
variants and frequencies at once (:func:`hav_sim.frequency._batch.base_motion_vectorized`), giving per
variant what the single-model path (:mod:`hav_sim.frequency.biodynamics`,
:mod:`hav_sim.frequency.vpa`) gives for one model, by the same equations: the DPMI as the sum
of the contact forces over the handle velocity (Eq. 4.20), the apparent mass, the
transmissibility of each declared output (Eqs. 4.16-4.18) and the power absorbed per
substructure under a line spectrum of the handle acceleration (Eq. 5.1, Eq. 5.2).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from hav_sim.errors import HavSimError
from hav_sim.frequency import _batch, biodynamics, vpa
from hav_sim.model import assembly, linear, params
from hav_sim.model.params import ParameterSet, Quantity

__all__ = ["LINEARITY_RTOL", "ParameterMap", "parameter_map", "variant_set", "features", "accepted", "evaluate"]

#: How closely the map must reproduce a recompiled model at a check point (relative to each array's size).
LINEARITY_RTOL = 1e-9


@dataclass(frozen=True)
class ParameterMap:
    """How one compiled model's matrices and element values follow its parameters.

    Attributes
    ----------
    model : str
        The model's name.
    base : ParameterSet
        The set the map is built about (its values are :attr:`nominal`).
    symbols : tuple of str
        The parameters, in the order of every parameter array.
    quantities : tuple of str
        Each parameter's quantity (``"mass"``, ``"stiffness"``, ...).
    nominal : ndarray, shape (p,)
        The base set's SI values.
    theta0 : ndarray, shape (m,)
        The features (:func:`features`) at :attr:`nominal`, read from the compiled model.
    slope : ndarray, shape (m, p)
        d(features) / d(parameters).
    nv, drive : int
        Coordinates, and the index of the driven (handle) coordinate.
    ntendon, nbody : int
        Tendons and bodies of the compiled model.
    contacts : tuple
        Per driving point on the handle: (body index of its site, tendon indices, their handle coefficients).
    coefs : ndarray, shape (ntendon, nv)
        Each fixed tendon's stretch coefficients.
    outputs : dict
        Output name -> row mapping coordinates to the site's motion along its axis.
    dampers : tuple of int
        Tendon indices of the dissipating tendons, in substructure order.
    substructures : dict
        Substructure name -> positions in :attr:`dampers`.
    """

    model: str
    base: ParameterSet
    symbols: tuple[str, ...]
    quantities: tuple[str, ...]
    nominal: np.ndarray
    theta0: np.ndarray
    slope: np.ndarray
    nv: int
    drive: int
    ntendon: int
    nbody: int
    contacts: tuple
    coefs: np.ndarray
    outputs: dict
    dampers: tuple[int, ...]
    substructures: dict


def _theta(asm: assembly.Assembly) -> np.ndarray:
    """The features of one compiled model: M, C, K (flattened), tendon stiffness, damping, body masses."""
    lin = linear.linearize(asm.model, asm.driven)
    m = asm.model
    k = np.array([float(np.ravel(m.tendon_stiffness[t])[0]) for t in range(m.ntendon)])
    c = np.array([float(np.ravel(m.tendon_damping[t])[0]) for t in range(m.ntendon)])
    return np.concatenate([lin.M.ravel(), lin.C.ravel(), lin.K.ravel(), k, c, np.array(m.body_mass, dtype=float)])


def variant_set(base: ParameterSet, values: dict[str, float], how: dict | None = None) -> ParameterSet:
    """``base`` with every value replaced by an SI number: one variant as a parameter set.

    Parameters
    ----------
    base : ParameterSet
        The set whose symbols and quantities the variant takes.
    values : dict
        Symbol -> SI value (every symbol of ``base``).
    how : dict, optional
        How the values were made, recorded as ``source["derivation"]``.

    Returns
    -------
    ParameterSet
        A derived set; :func:`hav_sim.model.params.to_toml` writes it exactly.

    Examples
    --------
    >>> base = params.default_set("bent_arm")
    >>> v = variant_set(base, {**base.si(), "k_1": 9.0e4})
    >>> v.si()["k_1"], v.values["k_1"].text
    (90000.0, '90000.0 N/m')
    """
    out = {}
    for k, q in base.values.items():
        x = float(values[k])
        out[k] = Quantity(x, q.quantity, f"{x!r} {params.si_unit(q.quantity)}")
    source = {**base.source, "derivation": how or {"kind": "population variant", "base": base.path.name}}
    return replace(
        base, path=base.path.with_name(f"{base.path.stem}_variant.toml"), default=False, source=source, values=out
    )


def _compiled(model: str, base: ParameterSet, x: np.ndarray) -> assembly.Assembly:
    return assembly.handle_driven(model, variant_set(base, dict(zip(base.values, x.tolist()))))


def parameter_map(model: str, base: ParameterSet) -> ParameterMap:
    """Build the parameter-to-matrix map of ``model`` about ``base`` and check that it is exact.

    Parameters
    ----------
    model : str
        A hand-arm model (shipped name or MJCF path) with one driven handle coordinate.
    base : ParameterSet
        A parameter set of the model.

    Returns
    -------
    ParameterMap

    Raises
    ------
    HavSimError
        If the model has no parameters or several driven coordinates, a parameter is zero,
        or its matrices are not affine in its parameters (checked at one further point).

    Examples
    --------
    >>> pm = parameter_map("bent_arm", params.default_set("bent_arm"))
    >>> len(pm.symbols), pm.nv, pm.symbols[:2]
    (25, 7, ('m_f', 'm_tf'))
    """
    symbols = tuple(base.values)
    p0 = np.array([base.values[k].value for k in symbols])
    if not symbols or np.any(p0 <= 0):
        raise HavSimError(
            f"model {model}: a population needs a parameter set of positive values (got {base.path.name})"
        )
    asm = _compiled(model, base, p0)
    lin = linear.linearize(asm.model, asm.driven)
    if lin.driven is None or lin.dof_names[lin.driven] != asm.annotations.grip_joint:
        raise HavSimError(f"model {model}: a population needs exactly one driven coordinate, the handle's")
    theta0 = _theta(asm)
    slope = np.empty((theta0.size, p0.size))
    for j in range(p0.size):
        x = p0.copy()
        x[j] *= 2.0
        slope[:, j] = (_theta(_compiled(model, base, x)) - theta0) / p0[j]
    pm = _describe(asm, lin, base, symbols, p0, theta0, slope)
    _check_affine(pm, model)
    return pm


def _describe(asm, lin, base, symbols, p0, theta0, slope) -> ParameterMap:
    """The map's fixed parts: contacts, outputs, dampers and substructures of the compiled model."""
    m = asm.model
    names = [m.tendon(t).name for t in range(m.ntendon)]
    coefs = np.array([linear.tendon_coefficients(m, t) if _fixed(m, t) else np.zeros(m.nv) for t in names])
    g = lin.dof_names.index(asm.annotations.grip_joint)
    contacts = []
    for c in biodynamics.contacts_on(asm):
        site, tendons = asm.annotations.contacts[c]
        idx = [names.index(t) for t in tendons]
        contacts.append((int(m.site_bodyid[m.site(site).id]), tuple(idx), coefs[idx, g].copy()))
    outputs = {
        name: linear.site_jacobian(m, site, asm.annotations.axes[axis])
        for name, (site, axis) in asm.annotations.outputs.items()
    }
    dampers = tuple(names.index(t) for t in vpa.damper_names(asm))
    subs = {s: tuple(dampers.index(names.index(t)) for t in ts) for s, ts in asm.annotations.substructures.items()}
    quantities = tuple(base.values[k].quantity for k in symbols)
    return ParameterMap(
        asm.name,
        base,
        symbols,
        quantities,
        p0,
        theta0,
        slope,
        m.nv,
        g,
        m.ntendon,
        m.nbody,
        tuple(contacts),
        coefs,
        outputs,
        dampers,
        subs,
    )


def _fixed(model, name: str) -> bool:
    """Whether a tendon is a fixed (joint) tendon, whose stretch is linear in the coordinates."""
    try:
        linear.tendon_coefficients(model, name)
    except HavSimError:
        return False
    return True


def _check_affine(pm: ParameterMap, model: str) -> None:
    """Compare the map with a compiled model at a point away from the base and the doublings."""
    factors = np.exp(0.3 * np.sin(1.0 + np.arange(pm.nominal.size)))  # 0.74-1.35, every parameter moved
    x = pm.nominal * factors
    want = _theta(_compiled(model, pm.base, x))
    got = pm.theta0 + pm.slope @ (x - pm.nominal)
    nv2 = pm.nv * pm.nv
    cuts = np.cumsum([0, nv2, nv2, nv2, pm.ntendon, pm.ntendon, pm.nbody])
    # each group (M, C, K, tendon stiffness, damping, body masses) against its own size
    scale = np.concatenate([np.full(b - a, np.abs(want[a:b]).max(initial=0.0)) for a, b in zip(cuts[:-1], cuts[1:])])
    err = np.abs(got - want)
    if np.any(err > LINEARITY_RTOL * scale):
        j = int(np.argmax(np.abs(pm.slope[int(np.argmax(err / np.maximum(scale, 1e-300)))])))
        raise HavSimError(
            f"model {model}: its matrices are not affine in its parameters (e.g. {pm.symbols[j]}); "
            "a population needs a model whose M, C and K are linear in each parameter"
        )


def features(pm: ParameterMap, values: np.ndarray) -> dict[str, np.ndarray]:
    """Every variant's matrices and element values from the map (no compilation).

    ``theta0 + slope (x - nominal)``: a variant at the nominal values gets the compiled
    model's own numbers exactly.

    Parameters
    ----------
    pm : ParameterMap
        The map.
    values : ndarray, shape (n, p)
        Parameter values of n variants, SI, in :attr:`ParameterMap.symbols` order.

    Returns
    -------
    dict
        ``M``, ``C``, ``K`` (n, nv, nv); ``tendon_k``, ``tendon_c`` (n, ntendon); ``body_mass`` (n, nbody).
    """
    theta = pm.theta0 + (np.asarray(values, dtype=float) - pm.nominal) @ pm.slope.T
    nv2 = pm.nv * pm.nv
    n = theta.shape[0]
    cuts = np.cumsum([nv2, nv2, nv2, pm.ntendon, pm.ntendon])
    M, C, K, k, c, mass = np.split(theta, cuts, axis=1)
    shape = (n, pm.nv, pm.nv)
    return {
        "M": M.reshape(shape),
        "C": C.reshape(shape),
        "K": K.reshape(shape),
        "tendon_k": k,
        "tendon_c": c,
        "body_mass": mass,
    }


def accepted(pm: ParameterMap, values: np.ndarray, feats: dict | None = None) -> tuple[np.ndarray, dict[str, int]]:
    """Which variants can be evaluated: finite, positive and stable, with the count of each failure.

    Stable here: with the handle held, the free mass and stiffness matrices are positive
    definite and the damping matrix positive semi-definite, so every free motion decays
    (a passive structure); each is checked by its smallest eigenvalue, relative to its largest.

    Parameters
    ----------
    pm : ParameterMap
        The map.
    values : ndarray, shape (n, p)
        The variants' parameter values, SI.
    feats : dict, optional
        :func:`features` of ``values``, when already computed.

    Returns
    -------
    mask : ndarray of bool, shape (n,)
        True for an accepted variant.
    reasons : dict
        ``not_finite``, ``not_positive``, ``not_stable``: how many variants failed first on each.
    """
    values = np.asarray(values, dtype=float)
    finite = np.all(np.isfinite(values), axis=1)
    positive = finite & np.all(np.where(finite[:, None], values, 1.0) > 0, axis=1)
    stable = positive.copy()
    if positive.any():
        f = feats if feats is not None else features(pm, np.where(positive[:, None], values, pm.nominal))
        free = np.array([i for i in range(pm.nv) if i != pm.drive])
        for key, strict in (("M", True), ("K", True), ("C", False)):
            lam = np.linalg.eigvalsh(f[key][:, free][:, :, free])
            floor = 1e-12 * np.abs(lam).max(axis=1)
            stable &= lam[:, 0] > floor if strict else lam[:, 0] >= -floor
    mask = stable & positive
    reasons = {
        "not_finite": int((~finite).sum()),
        "not_positive": int((finite & ~positive).sum()),
        "not_stable": int((positive & ~stable).sum()),
    }
    return mask, reasons


def evaluate(
    pm: ParameterMap,
    values: np.ndarray,
    freqs_hz: np.ndarray,
    mean_square: np.ndarray | None = None,
    max_bytes: int = _batch.DEFAULT_MAX_BYTES,
    dpmi_only: bool = False,
) -> dict:
    """DPMI, apparent mass, transmissibilities and VPA per substructure of every variant.

    Parameters
    ----------
    pm : ParameterMap
        The map.
    values : ndarray, shape (n, p)
        The variants' parameter values, SI (accepted ones: :func:`accepted`).
    freqs_hz : ndarray, shape (nf,)
        Frequencies, Hz (> 0).
    mean_square : ndarray, shape (nf,), optional
        Mean-square handle acceleration carried by each line, (m/s^2)^2: with it, the VPA.
    max_bytes : int, optional
        Memory bound of one solve chunk (:func:`hav_sim.frequency._batch.chunk_size`).
    dpmi_only : bool, optional
        Return ``dpmi`` alone (the ISO 10068 bands need nothing else).

    Returns
    -------
    dict
        ``dpmi`` (n, nf) N s/m and ``apparent_mass`` (n, nf) kg, complex; ``transmissibility``:
        output -> (n, nf) complex (1); with ``mean_square``, ``vpa_w``: substructure -> (n,) W, and ``total``;
        ``direct`` (n,) bool: the variants the kernel's guard solved by the direct solve
        (:func:`hav_sim.frequency._batch.base_motion_vectorized`).
    """
    freqs_hz = np.asarray(freqs_hz, dtype=float)
    f = features(pm, values)
    w = 2.0 * np.pi * freqs_hz
    # The driven coordinate is the handle (parameter_map holds that) and the kernel sets its
    # motion to exactly 1: responses per unit handle motion need no division by it.
    w2 = w**2
    if dpmi_only:  # the contact tendons alone, renumbered in the columns of their stretch
        used = sorted({t for _, ts, _ in pm.contacts for t in ts})
        contacts = [(b, tuple(used.index(t) for t in ts), cg) for b, ts, cg in pm.contacts]
    else:
        used, contacts = list(range(pm.ntendon)), pm.contacts
    rows = np.array(list(pm.outputs.values())).reshape(len(pm.outputs), pm.nv)
    # the kernel forms the functionals the responses need (each tendon's stretch, each output
    # site's motion, per unit handle motion) rather than every coordinate
    project = pm.coefs[used] if dpmi_only else np.vstack([pm.coefs[used], rows])
    y, direct = _batch.base_motion_vectorized(f["M"], f["C"], f["K"], pm.drive, freqs_hz, max_bytes, project)
    stretch = y[..., : len(used)]  # (n, nf, tendons)
    force = np.zeros(y.shape[:2], dtype=complex)
    for body, cols, cg in contacts:
        ix = [used[c] for c in cols]
        k, c = f["tendon_k"][:, None, ix], f["tendon_c"][:, None, ix]
        tension = (k + 1j * w[:, None] * c) * stretch[..., list(cols)]
        force = force - w2 * f["body_mass"][:, body, None] + tension @ cg
    dpmi = force / (1j * w)
    if dpmi_only:
        return {"dpmi": dpmi, "direct": direct}
    motion = y[..., len(used) :]
    out = {
        "dpmi": dpmi,
        "apparent_mass": dpmi / (1j * w),
        "transmissibility": {name: motion[..., i] for i, name in enumerate(pm.outputs)},
        "direct": direct,
    }
    if mean_square is not None:
        d = list(pm.dampers)
        rel = stretch.real**2 + stretch.imag**2  # |s / z_grip|^2 per tendon and line
        weight = np.asarray(mean_square, dtype=float) / w2
        per_damper = (f["tendon_c"] * np.einsum("nkt,k->nt", rel, weight))[:, d]
        out["vpa_w"] = {name: per_damper[:, list(ix)].sum(axis=1) for name, ix in pm.substructures.items()}
        out["vpa_w"]["total"] = per_damper.sum(axis=1)
    return out
