"""Parameter sensitivity of the biodynamic responses (Adewusi 2009, Sec. 4.4.3, Eq. 4.25).

The logarithmic sensitivity of a response chi to a parameter X_k at frequency r is

    S = d ln chi / d ln X_k  ~  Re[(delta chi / chi) / (delta X_k / X_k)],

evaluated by changing one parameter at a time by ``step`` (20 % in the thesis) in the
parameter set, re-assembling the model and solving its frequency response again. A
parameter whose |S| stays below ``threshold`` over the band for every response is
"insensitive" (Table 4.2). :func:`variation_effects` gives the +-5/10/15/20 % response
changes, and :func:`eigen_sensitivity` the relative change of the damped
frequencies (Table 4.3). :func:`study` gives all three, as ``hav-sim sensitivity`` prints
them; each reports its model evaluations to :mod:`hav_sim.progress`.
"""

from __future__ import annotations

import copy

import numpy as np

from hav_sim import progress
from hav_sim.frequency import biodynamics
from hav_sim.model import assembly, linear, modal, params

#: Frequency bands of the Table 4.2-style summary, Hz.
BANDS = ((2.5, 10.0), (10.0, 50.0), (50.0, 200.0), (200.0, 1000.0))


def _perturbed(ps: params.ParameterSet, symbol: str, factor: float) -> params.ParameterSet:
    out = copy.deepcopy(ps)
    q = out.values[symbol]
    out.values[symbol] = params.Quantity(q.value * factor, q.quantity, q.text)
    return out


def responses(model: str, ps: params.ParameterSet, freqs_hz: np.ndarray) -> dict[str, np.ndarray]:
    """The response vector of Eq. 4.15 (every coordinate per unit handle motion), the
    DPMI and every transmissibility of the handle-driven model.

    Eq. 4.25 is defined on the coordinate responses (the thesis's Figs. 4.6-4.9 show the
    fingers, palm-wrist, forearm and upper arm); the DPMI and transmissibilities are
    added for the Table 4.2 columns.

    Parameters
    ----------
    model : str
        The registered model's name (``bent_arm``).
    ps : params.ParameterSet
        Its parameter set.
    freqs_hz : ndarray, shape (nf,)
        Frequencies, Hz, positive.

    Returns
    -------
    dict of str to ndarray
        Response name -> complex response, shape (nf,): each coordinate but the driven one
        (by dof name), ``dpmi`` (N s/m) and each transmissibility output.

    Raises
    ------
    HavSimError
        If a frequency is not positive, or the model cannot be assembled with ``ps``.
    """
    asm = assembly.handle_driven(model, ps)
    r = biodynamics.respond(asm, freqs_hz)
    coords = {name: r.q[:, i] for i, name in enumerate(r.lin.dof_names) if i != r.lin.driven}
    return {**coords, "dpmi": biodynamics.dpmi(asm, r), **biodynamics.transmissibility(asm, r)}


def log_sensitivity(
    model: str, ps: params.ParameterSet, freqs_hz: np.ndarray, step: float = 0.2
) -> dict[str, dict[str, np.ndarray]]:
    """Eq. 4.25 for every parameter of the set: ``S[symbol][response]`` over frequency.

    Parameters
    ----------
    model : str
        The registered model's name (``bent_arm``).
    ps : params.ParameterSet
        Its parameter set.
    freqs_hz : ndarray, shape (nf,)
        Frequencies, Hz, positive.
    step : float, optional
        The relative change of each parameter (0.2: +20 %, as in the thesis).

    Returns
    -------
    dict of str to dict of str to ndarray
        Parameter symbol -> response name (as :func:`responses`) -> the logarithmic
        sensitivity, dimensionless, shape (nf,).

    Raises
    ------
    HavSimError
        As :func:`responses`.
    """
    nominal = responses(model, ps, freqs_hz)
    out = {}
    for i, symbol in enumerate(ps.values, 2):
        changed = responses(model, _perturbed(ps, symbol, 1.0 + step), freqs_hz)
        out[symbol] = {k: np.real((changed[k] - v) / v) / step for k, v in nominal.items()}
        progress.report(i, len(ps.values) + 1, f"sensitivity to {symbol}")
    return out


#: Responses of Eq. 4.25 in the thesis (Figs. 4.6-4.9): fingers, palm-wrist, forearm, upper arm.
MASS_RESPONSES = ("finger_z", "palm_z", "forearm_z", "upper_arm_z")
#: Transmissibilities of the bent and extended arm (z_h, and y_h of the extended arm).
TRANSMISSIBILITY_RESPONSES = tuple(f"{s}_{a}" for a in ("z", "y") for s in ("wrist", "elbow1", "elbow2", "shoulder"))


def summary(
    sens: dict[str, dict[str, np.ndarray]], freqs_hz: np.ndarray, threshold: float = 0.11, mass_responses=MASS_RESPONSES
) -> dict:
    """Table 4.2-style summary: where each parameter matters, and which never do.

    ``insensitive`` judges Eq. 4.25 on the masses' responses, as the thesis does; the
    default threshold 0.11 means a 20 % change moves none of them by more than ~2 %.
    ``insensitive_dpmi`` and ``insensitive_transmissibility`` judge those responses.

    Parameters
    ----------
    sens : dict of str to dict of str to ndarray
        The sensitivities, as :func:`log_sensitivity` returns them.
    freqs_hz : ndarray, shape (nf,)
        The frequencies they were evaluated at, Hz.
    threshold : float, optional
        The |S| above which a parameter matters.
    mass_responses : sequence of str, optional
        The responses ``insensitive`` is judged on; models without them (ISO 10068's lumped
        models) are judged on every coordinate they have.

    Returns
    -------
    dict
        ``{"threshold": float, "significant": {symbol: {response: [band, ...]}}, "insensitive":
        [...], "insensitive_dpmi": [...], "insensitive_transmissibility": [...] or None,
        "mass_responses": [...], "ranking": [[symbol, max |S|], ...], "max_abs": {symbol:
        {response: float}}}`` with bands as [f_lo, f_hi] in Hz; the ranking is in ascending
        order of the largest |S| on the mass responses.
    """
    significant, max_abs = {}, {}
    for symbol, per in sens.items():
        significant[symbol], max_abs[symbol] = {}, {}
        for resp, s in per.items():
            max_abs[symbol][resp] = float(np.max(np.abs(s)))
            bands = [list(b) for b in BANDS if np.any(np.abs(s[(freqs_hz >= b[0]) & (freqs_hz <= b[1])]) > threshold)]
            if bands:
                significant[symbol][resp] = bands

    def worst(k, keys):
        return max((max_abs[k][r] for r in keys if r in max_abs[k]), default=0.0)

    first = next(iter(max_abs.values()))
    trans = [r for r in first if r in TRANSMISSIBILITY_RESPONSES]
    # Models without the thesis's four masses (ISO 10068's lumped models) are judged on
    # every coordinate they have.
    masses = [r for r in mass_responses if r in first] or [r for r in first if r != "dpmi" and r not in trans]
    ranking = sorted(([k, worst(k, masses)] for k in sens), key=lambda kv: kv[1])
    return {
        "threshold": threshold,
        "significant": significant,
        "insensitive": [k for k, v in ranking if v <= threshold],
        "insensitive_dpmi": [k for k in sens if max_abs[k]["dpmi"] <= threshold],
        # None: the model has no transmissibility output to judge.
        "insensitive_transmissibility": [k for k in sens if worst(k, trans) <= threshold] if trans else None,
        "mass_responses": masses,
        "ranking": ranking,
        "max_abs": max_abs,
    }


#: The relative parameter changes of :func:`variation_effects`: +-5/10/15/20 %.
VARIATIONS = (-0.2, -0.15, -0.1, -0.05, 0.05, 0.1, 0.15, 0.2)


def variation_effects(model: str, ps: params.ParameterSet, freqs_hz: np.ndarray, changes=VARIATIONS) -> dict:
    """Largest relative change of each response magnitude for +-5/10/15/20 % per parameter.

    Parameters
    ----------
    model : str
        The registered model's name (``bent_arm``).
    ps : params.ParameterSet
        Its parameter set.
    freqs_hz : ndarray, shape (nf,)
        Frequencies, Hz, positive.
    changes : sequence of float, optional
        The relative changes of each parameter (-0.2: -20 %).

    Returns
    -------
    dict
        Parameter symbol -> change label (``"+5%"``) -> response name -> the largest
        ``| |changed| / |nominal| - 1 |`` over the frequencies, dimensionless.

    Raises
    ------
    HavSimError
        As :func:`responses`.
    """
    nominal = responses(model, ps, freqs_hz)
    out = {}
    for i, symbol in enumerate(ps.values, 1):
        out[symbol] = {}
        for c in changes:
            changed = responses(model, _perturbed(ps, symbol, 1.0 + c), freqs_hz)
            out[symbol][f"{100 * c:+.0f}%"] = {
                k: float(np.max(np.abs(np.abs(changed[k]) / np.abs(v) - 1.0))) for k, v in nominal.items()
            }
        progress.report(1 + i * len(changes), 1 + len(ps.values) * len(changes), f"variations of {symbol}")
    return out


def eigen_sensitivity(model: str, ps: params.ParameterSet, step: float = 0.2) -> dict[str, list[float | None]]:
    """Relative change of each mode's damped frequency (natural-frequency order) per parameter.

    Parameters
    ----------
    model : str
        The registered model's name (``bent_arm``).
    ps : params.ParameterSet
        Its parameter set.
    step : float, optional
        The relative change of each parameter (0.2: +20 %).

    Returns
    -------
    dict of str to list of float or None
        Parameter symbol -> per mode, (changed - nominal) / nominal damped frequency; None for
        a mode that is overdamped before or after the change.

    Raises
    ------
    HavSimError
        If the model cannot be assembled with ``ps``.
    """

    def damped(p):
        asm = assembly.handle_driven(model, p)
        return [m.damped_hz for m in modal.modes(linear.linearize(asm.model, asm.driven))]

    nominal = damped(ps)
    out = {}
    for i, symbol in enumerate(ps.values, 2):
        changed = damped(_perturbed(ps, symbol, 1.0 + step))
        out[symbol] = [None if a is None or b is None else (b - a) / a for a, b in zip(nominal, changed)]
        progress.report(i, len(ps.values) + 1, f"modes with {symbol} changed")
    return out


def study(
    model: str, ps: params.ParameterSet, freqs_hz: np.ndarray, step: float = 0.2, threshold: float = 0.11
) -> dict:
    """The document of ``hav-sim sensitivity``: :func:`summary` of :func:`log_sensitivity`, with
    ``eigen_sensitivity`` and ``variation_effects``.

    Its progress (:mod:`hav_sim.progress`) is one count of the model evaluations of all three.

    Parameters
    ----------
    model : str
        The registered model's name (``bent_arm``), or an MJCF file.
    ps : params.ParameterSet
        Its parameter set.
    freqs_hz : ndarray, shape (nf,)
        Frequencies, Hz, positive.
    step : float, optional
        The relative change of each parameter (0.2: +20 %).
    threshold : float, optional
        The |S| above which a parameter matters (:func:`summary`).

    Returns
    -------
    dict
        :func:`summary`'s keys, ``eigen_sensitivity`` (:func:`eigen_sensitivity`) and
        ``variation_effects`` (:func:`variation_effects`, the default changes).

    Raises
    ------
    HavSimError
        As :func:`responses`.
    """
    n = len(ps.values)
    first, second, third = progress.parts(1 + n, 1 + n, 1 + len(VARIATIONS) * n)  # model evaluations
    with first:
        doc = summary(log_sensitivity(model, ps, freqs_hz, step), freqs_hz, threshold)
    with second:
        doc["eigen_sensitivity"] = eigen_sensitivity(model, ps, step)
    with third:
        doc["variation_effects"] = variation_effects(model, ps, freqs_hz)
    return doc
