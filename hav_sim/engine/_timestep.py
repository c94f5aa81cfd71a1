"""The timestep rules: one function decides the step (:func:`choose_timestep`), with its rule.

``simulation.timestep_s = "auto"`` takes the largest step, a whole fraction of the output
period, that meets the accuracy and stability limits of the prepared model
(:func:`auto_timestep` for a driven assembly, :func:`tool_timestep` for a free-running
tool); a given step is checked against the same stability limit. Either way the run is
then bounded in steps and memory (:func:`check_run_size`) before anything is allocated.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hav_sim import validate
from hav_sim.engine import rod, tool
from hav_sim.engine._drive import per_drive
from hav_sim.engine._grid import OutputGrid
from hav_sim.engine._stepped import DrivenModel, _name
from hav_sim.errors import HavSimError
from hav_sim.model import annotations, params
from hav_sim.model.assembly import Assembly

# Largest |h lambda| on the negative real axis / imaginary axis inside each method's
# stability region (RK4: 2.785 and 2.828; the Euler family is explicit in stiffness).
_STABILITY = {"RK4": 2.78, "Euler": 2.0, "implicitfast": 2.0, "implicit": 2.0}

# The accuracy "auto" timesteps are chosen for (see auto_timestep): FRF error at most
# ACCURACY_TOL up to ACCURACY_HZ (the analysis band's default upper edge) or the
# excitation's highest frequency, whichever is lower.
ACCURACY_TOL = 1e-3
ACCURACY_HZ = 1000.0
# Measured error laws (tools/bench.py accuracy table: handle-driven bent arm, multisine,
# every DPMI and transmissibility line against the frequency-domain core). RK4 with the
# compensated first-order hold: error = 6.7 (f h)^4 at the line frequency f (4.2e-5 at
# 500 Hz and 6.7e-4 at 1 kHz for h = 1e-4 s); the factor is rounded up to 10. The Euler
# family is first order in the fastest mode: error = 3.9 |lambda_max| h (3.7e-2 for
# h = 1e-5 s, |lambda_max| = 961 /s), at every frequency; rounded up to 5.
_RK4_FORCING_GAIN = 10.0
_EULER_MODE_GAIN = 5.0

#: The rule of a timestep that the scenario gives (not "auto").
GIVEN_RULE = "given as simulation.timestep_s"


def stability_limit(dm: DrivenModel) -> float:
    """Largest stable timestep: the method's stability bound over max |lambda| of the free system.

    Parameters
    ----------
    dm : DrivenModel
        The prepared model (its integrator and free system).

    Returns
    -------
    float
        The timestep, s, above which the explicit method is unstable.
    """
    return _STABILITY[dm.integrator] / float(np.abs(_eigenvalues(dm)).max())


def _eigenvalues(dm: DrivenModel) -> np.ndarray:
    """Eigenvalues of the free system (1/s): the stepped coordinates with the drive held.

    For a tool every contact is taken closed and the crank's drive train engaged: the
    stiffest configuration bounds the step (the air cushion is far softer than the
    contacts, and the contacts' hysteretic damping starts from zero at each onset).
    """
    n = dm.model.nv
    if dm.tool is None:
        ix = np.ix_(dm.lin.free, dm.lin.free)
        M, C, K = dm.lin.M[ix], dm.lin.C[ix], dm.lin.K[ix]
    else:
        M, K, C = dm.mass, np.zeros((n, n)), np.zeros((n, n))
        for t in dm.tendons:
            K += t["k"] * np.outer(t["coef_full"], t["coef_full"])
            C += t["c"] * np.outer(t["coef_full"], t["coef_full"])
        for e in dm.tool.elements:
            if e.kind == "crank":
                row = np.zeros(n)
                row[e.dofs] = e.coefs
                K += e.params[2] * np.outer(row, row)
                C += e.params[3] * np.outer(row, row)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    return np.linalg.eigvals(A)


def auto_timestep(dm: DrivenModel, forcing_hz: float, output_rate_hz: float) -> tuple[float, str]:
    """The timestep ``simulation.timestep_s = "auto"`` chooses, and why.

    The largest h = 1 / (n output_rate_hz), n a whole number, that meets three limits:

    - the forcing: RK4's error at the line frequency f is 10 (f h)^4 (measured, see
      ``_RK4_FORCING_GAIN``), held to ``ACCURACY_TOL`` at f = min(forcing_hz,
      ``ACCURACY_HZ``, output Nyquist frequency);
    - the modes: RK4 shifts a mode's frequency by (|lambda| h)^4 / 120 relative, which a
      mode of damping ratio zeta turns into an FRF error of about that over zeta at its
      resonance; held to ``ACCURACY_TOL`` for every eigenvalue lambda of the free system;
      the Euler family's first-order error 5 |lambda_max| h (measured) likewise;
    - stability: at most half the method's stability limit (:func:`stability_limit`).

    Parameters
    ----------
    dm : DrivenModel
        The prepared model.
    forcing_hz : float
        Highest frequency of the excitation, Hz.
    output_rate_hz : float
        The log's sample rate, Hz; h divides its sample period.

    Returns
    -------
    h : float
        Timestep, s.
    reason : str
        Which limit set it, with the numbers (for the run's metadata).
    """
    lam = _eigenvalues(dm)
    mag = np.abs(lam)
    limits = {"stability": 0.5 * _STABILITY[dm.integrator] / float(mag.max())}
    if dm.integrator == "RK4":
        f_acc = min(forcing_hz, ACCURACY_HZ, 0.5 * output_rate_hz)
        limits["forcing"] = (ACCURACY_TOL / _RK4_FORCING_GAIN) ** 0.25 / f_acc
        zeta = np.clip(-lam.real / np.where(mag > 0, mag, 1.0), 1e-6, 1.0)
        per_mode = (120.0 * ACCURACY_TOL * zeta) ** 0.25 / np.where(mag > 0, mag, np.inf)
        limits["modes"] = float(per_mode.min())
        worst = int(np.argmin(per_mode))
        detail = {
            "forcing": f"10 (f h)^4 <= {ACCURACY_TOL:g} at f = {f_acc:g} Hz",
            "modes": f"(|lambda| h)^4 / 120 <= {ACCURACY_TOL:g} zeta for the mode at "
            f"{mag[worst] / (2 * np.pi):.4g} Hz, zeta = {zeta[worst]:.3g}",
        }
    else:
        limits["modes"] = ACCURACY_TOL / (_EULER_MODE_GAIN * float(mag.max()))
        detail = {"modes": f"5 |lambda_max| h <= {ACCURACY_TOL:g}, |lambda_max| = {mag.max():.4g} /s"}
    detail["stability"] = f"half the {dm.integrator} stability limit {2 * limits['stability']:.3g} s"
    return _step_within(limits, detail, output_rate_hz)


def _step_within(limits: dict[str, float], detail: dict[str, str], output_rate_hz: float) -> tuple[float, str]:
    """The largest h = output period / n (n whole) below every limit, and which limit set it."""
    which = min(limits, key=limits.get)
    period = 1.0 / output_rate_hz
    n = max(1, int(np.ceil(period / limits[which] * (1 - 1e-9))))
    h = period / n
    return h, (
        f"{h:.6g} s = output period / {n}; set by the {which} limit {limits[which]:.3g} s "
        f"({detail[which]}); other limits: " + ", ".join(f"{k} {v:.3g} s" for k, v in limits.items() if k != which)
    )


#: Steps per contact time of the stiffest tool contact that ``timestep_s = "auto"`` takes.
#: The timestep study (``tools/bench.py --only coupled``, docs/explanation/performance.md): blow
#: energy, a_hw and a_rms of the chipping hammer change by less than 0.25 % when the step
#: is halved from as coarse as 4.8 steps per contact (25 us), but the energy ledger's
#: residual, RK4's energy error in the stiff contacts, grows as h^4: 0.2 % at 12 steps,
#: 0.4-0.55 % at 9.6 and 7 % at 4.8. The rule keeps it well inside the ledger's 1 %.
CONTACT_STEPS = 9.5


def tool_timestep(dm: DrivenModel, output_rate_hz: float) -> tuple[float, str]:
    """The timestep ``simulation.timestep_s = "auto"`` chooses for a free-running tool, and why.

    The blows are the fastest events: the contact time of a restitution contact is
    pi sqrt(mu / k) (half a period of the contact spring with the reduced mass mu of the
    parts it joins). The step is the largest h = 1 / (n output_rate_hz), n whole, with at
    least :data:`CONTACT_STEPS` steps per contact time of the stiffest contact and at most
    half the RK4 stability limit, of the free system and of the steepest dry friction
    (below its slip speed a friction is a damper of slope F / v_slip, which the free
    system's eigenvalues do not hold).

    Parameters
    ----------
    dm : DrivenModel
        The prepared model of a free-running tool (``dm.tool`` set).
    output_rate_hz : float
        The log's sample rate, Hz; h divides its sample period.

    Returns
    -------
    h : float
        Timestep, s.
    reason : str
        Which limit set it, with the numbers (for the run's metadata).
    """
    inv_mass = np.linalg.inv(dm.mass)
    times, slopes = {}, {}
    for e in dm.tool.elements:
        row = np.zeros(dm.model.nv)
        row[e.dofs] = e.coefs
        if e.kind == "restitution":
            times[e.tendon] = np.pi * np.sqrt(1.0 / float(row @ inv_mass @ row) / e.params[1])
        elif tool.friction_acts(e):
            slopes[e.tendon] = e.params[0] / e.params[1] * float(row @ inv_mass @ row)
    rods = rod_steps(dm.model)
    # A face contact between rods (e = 1, no damper) is one more segment spring of the chain the
    # two rods make while they touch: the rods' own rule covers it, not the lumped contact's.
    lumped = {t: v for t, v in times.items() if not (rods and _elastic(dm, t, rods))} or times
    stiffest = min(lumped, key=lumped.get)
    limits = {"contact": lumped[stiffest] / CONTACT_STEPS, "stability": 0.5 * stability_limit(dm)}
    detail = {
        "contact": f"{CONTACT_STEPS} steps per {lumped[stiffest] * 1e6:.4g} us contact of {stiffest}",
        "stability": f"half the RK4 stability limit {2 * limits['stability']:.3g} s",
    }
    if rods:
        fastest = min(rods, key=rods.get)
        limits["rods"] = rods[fastest]
        detail["rods"] = f"{ROD_STEP_FRACTION:g} of the RK4 limit of rod {fastest}'s fastest mode (rod.rod_timestep)"
    if slopes:
        steepest = max(slopes, key=slopes.get)
        limits["friction"] = 0.5 * _STABILITY[dm.integrator] / slopes[steepest]
        detail["friction"] = f"half the RK4 stability limit of the friction of {steepest}"
    return _step_within(limits, detail, output_rate_hz)


#: Share of a rod's RK4 stability limit that ``"auto"`` takes (:func:`hav_sim.engine.rod.rod_timestep`).
#: RK4 damps the chain's top modes, which every blow rings, and that energy leaves the ledger: in
#: the physical hammer (docs/explanation/physical-hammer.md) the residual over two turns at
#: 2600 blows/min was 1.08 % of the motor work at 0.25 and 0.04 % at 0.125 (about h^4.8); 0.2
#: keeps it near 0.4 %, inside the ledger's 1 %.
ROD_STEP_FRACTION = 0.2


def rod_steps(model) -> dict[str, float]:
    """The RK4 step of each rod a tool declares (``hav:rod:NAME`` = length, diameter, segments, E, rho).

    Parameters
    ----------
    model : mujoco.MjModel
        The stepped model.

    Returns
    -------
    dict of str to float
        Rod name -> :func:`hav_sim.engine.rod.rod_timestep` at :data:`ROD_STEP_FRACTION`, s
        (empty when the model has no rods).

    Raises
    ------
    HavSimError
        If a ``hav:rod`` numeric does not hold five values in their ranges.
    """
    out = {}
    for name, vals in annotations.model_numerics(model, "rod").items():
        if len(vals) != 5:
            raise HavSimError(
                f"model numeric 'hav:rod:{name}': expected 5 values (length, diameter, segments, E, rho), "
                f"got {len(vals)}"
            )
        length, _, segments, e, rho = vals
        out[name] = rod.rod_timestep(length, int(round(segments)), e, rho, ROD_STEP_FRACTION)
    return out


def _elastic(dm: DrivenModel, tendon: str, rods) -> bool:
    """Whether a restitution contact is an elastic face between rods (e = 1, every joint a rod segment's).

    Such a face is one more segment spring of the chain the two rods make while they touch,
    which the rods' rule covers; an elastic face on a rigid body is a lumped contact.
    """
    m = dm.model
    for e in dm.tool.elements:
        if e.kind == "restitution" and e.tendon == tendon and e.params[2] == 0.0:
            joints = [_name(m, mujoco.mjtObj.mjOBJ_JOINT, m.dof_jntid[d]) for d in e.dofs]
            return all(any(rod.is_segment_joint(j, r) for r in rods) for j in joints)
    return False


#: Bytes one step of a block holds while it is stepped and sampled: MuJoCo's state, sensors,
#: controls and force knots, each float64, twice (the rollout's output and its copies).
_STEP_COPIES = 2


def check_run_size(
    dm: DrivenModel, exc, duration_s: float, output_rate_hz: float, block_s: float, rule: str | None = None
) -> None:
    """Bound a run's steps and memory at its timestep before anything is allocated.

    Every path passes here (one handle, a tri-axial handle, a free-running tool): the
    drive motion of every driven axis on the step grid (72 bytes a step and axis, 48 for
    its one-period FFT) and one block's steps (:data:`_STEP_COPIES` float64 copies of
    state, sensors, controls and knots). ``rule`` is the timestep's reason (None: not
    known); the error names the fastest element and the parameters that set it.

    Parameters
    ----------
    dm : DrivenModel
        The prepared model, its timestep set.
    exc : Excitation, a per-axis excitation, or None
        The drive's motion (:func:`hav_sim.engine.simulate.per_drive`); None when nothing is driven.
    duration_s : float
        Simulated time, s.
    output_rate_hz : float
        Output sample rate, Hz.
    block_s : float
        Simulated time of one block, s.
    rule : str, optional
        How the timestep was chosen (:attr:`Timestep.rule`).

    Raises
    ------
    HavSimError
        One line naming the cause, the steps and the memory, if a bound is exceeded.
    """
    h, m = dm.timestep, dm.model
    n_steps = duration_s / h
    per_block = max(1, round(block_s * output_rate_hz)) * max(1, round(1.0 / (h * output_rate_hz)))
    state = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    per_step = 8 * _STEP_COPIES * (state + m.nsensordata + m.nu + m.nv)
    grid = 0.0
    for e in per_drive(dm, exc) if exc is not None else []:
        grid += 72 * (n_steps + 1) + (48 * e.period_s / h if e.period_s else 0.0)
    how = "auto, " if rule is not None and rule != GIVEN_RULE else ""

    def cause() -> str:  # the fastest element is looked for only when the message is needed
        return f"simulation.timestep_s = {how}{h:.3g} s (the element needing the smallest step: {_driver(dm)})"

    validate.stepping(n_steps, min(per_block, n_steps), per_step, grid, cause)


def _driver(dm: DrivenModel) -> str:
    """The element that needs the smallest step (what makes an automatic step small) and its parameters, in words.

    mu is the reduced mass of what an element joins (1 / (row M^-1 row)). A tool's
    restitution contact needs :data:`CONTACT_STEPS` steps per contact time pi sqrt(mu / k);
    any other spring (rate sqrt(k / mu)), damper (c / mu) or dry friction (slope
    F / (v_slip mu)) half the integrator's stability limit at its rate.
    """
    lin = dm.lin
    half = 0.5 * _STABILITY[dm.integrator]
    inv_m = np.linalg.inv(lin.M[np.ix_(lin.free, lin.free)])
    contacts = {e.tendon for e in dm.tool.elements if e.kind == "restitution"} if dm.tool is not None else set()
    need: dict[tuple[str, str, str], tuple[float, np.ndarray]] = {}
    for t in dm.tendons:
        row = np.asarray(t["coef_full"], float)
        w = float(row[lin.free] @ inv_m @ row[lin.free])
        factor = np.pi / CONTACT_STEPS if t["name"] in contacts else half
        need["tendon", t["name"], "stiffness"] = (factor / max(np.sqrt(max(t["k"], 0.0) * w), 1e-300), row)
        need["tendon", t["name"], "damping"] = (half / max(t["c"] * w, 1e-300), row)
    for e in dm.tool.elements if dm.tool is not None else []:
        if tool.friction_acts(e):  # a tool: nothing driven, the stepped coordinates are the full ones
            row = np.zeros(lin.M.shape[0])
            row[e.dofs] = e.coefs
            w = float(row[lin.free] @ inv_m @ row[lin.free])
            need["numeric", f"hav:friction:{e.tendon}", "0"] = (half * e.params[1] / (e.params[0] * w), row)
    key = min(need, key=lambda k: need[k][0])
    full = dm.assembly.model
    bodies = {_name(full, mujoco.mjtObj.mjOBJ_BODY, full.dof_bodyid[i]) for i in np.nonzero(need[key][1])[0]}
    kind, name, attribute = key
    what = f"friction {name.removeprefix('hav:friction:')}" if kind == "numeric" else f"tendon {name} {attribute}"
    found = _parameters_of(dm.assembly, key, bodies)
    return what + (f" ({', '.join(found)})" if found else "")


def _parameters_of(asm: Assembly, key: tuple[str, str, str], bodies: set[str]) -> list[str]:
    """``symbol = value`` of the parameters that set element ``key`` or a mass of ``bodies``; derived sets' origin."""
    found = []
    for role, table in asm.targets.items():
        ps = asm.parameter_sets[role]
        mine = [
            f"{symbol} = {ps.values[symbol].value:.4g} {params.si_unit(ps.values[symbol].quantity)}"
            for symbol, targets in table.items()
            if symbol in ps.values
            and any((t.kind, t.name, t.attribute) == key or (t.kind == "body" and t.name in bodies) for t in targets)
        ]
        if mine and ps.derived and ps.source.get("column"):
            mine.append(f"{role} at {ps.source['column']}")
        found += mine
    return found


def set_timestep(dm: DrivenModel, timestep: float) -> None:
    """Set the stepped model's timestep, checked against the stability limit.

    Parameters
    ----------
    dm : DrivenModel
        The prepared model.
    timestep : float
        The timestep, s.

    Raises
    ------
    HavSimError
        If the timestep is above the explicit stability limit of the assembled model.
    """
    limit = stability_limit(dm)
    if timestep > limit:
        raise HavSimError(
            f"simulation.timestep_s: {timestep:g} s is above the {dm.integrator} stability limit "
            f'{limit:.3g} s of this assembly; use a smaller timestep or "auto"'
        )
    dm.model.opt.timestep = timestep


@dataclass(frozen=True)
class Timestep:
    """A run's timestep and the rule that chose it.

    Parameters
    ----------
    value_s : float
        The timestep, s.
    rule : str
        Why it is that: :data:`GIVEN_RULE`, or the "auto" limit that set it with its
        numbers (the log's ``timestep_rule`` metadata).
    """

    value_s: float
    rule: str

    @property
    def auto(self) -> bool:
        """True when the rules chose the step (``simulation.timestep_s = "auto"``)."""
        return self.rule != GIVEN_RULE


def choose_timestep(
    dm: DrivenModel,
    requested: float | str = "auto",
    exc=None,
    grid: OutputGrid | float | None = None,
    duration_s: float | None = None,
    block_s: float = 0.1,
) -> Timestep:
    """Choose a run's timestep, set it on the stepped model, and bound the run at it.

    The one decision of the timestep: every path (one handle, a tri-axial handle, the
    fixture, a free-running tool) comes here. ``"auto"`` takes :func:`tool_timestep` for
    a free-running tool and :func:`auto_timestep` at the excitation's highest frequency
    otherwise; a given step is taken as it is. Either is then checked against the
    stability limit (:func:`set_timestep`), against the output grid (a whole number of
    steps per sample) and, with ``duration_s``, against the run's size
    (:func:`check_run_size`), in that order.

    Parameters
    ----------
    dm : DrivenModel
        The prepared model (:func:`hav_sim.engine.simulate.prepare` with ``timestep=None``).
    requested : float or "auto", optional
        ``simulation.timestep_s``: a step in s, or ``"auto"``.
    exc : Excitation, a per-axis excitation, or None, optional
        The drive's motion (None for a free-running tool); sets the forcing frequency
        of ``"auto"`` and the drive grid's memory.
    grid : OutputGrid or float, optional
        The output grid (or its rate in Hz); needed for ``"auto"`` and ``duration_s``.
    duration_s : float, optional
        Simulated time, s; None leaves the run's size unchecked.
    block_s : float, optional
        Simulated time of one block, s.

    Returns
    -------
    Timestep
        The step and its rule; ``dm.timestep`` is set to it.

    Raises
    ------
    HavSimError
        If the step is above the stability limit, the output rate does not divide the
        step rate, the run would exceed the step or memory bounds, or ``"auto"`` lacks
        the output grid or the excitation it is chosen for.
    """
    grid = OutputGrid.of(grid) if grid is not None else None
    if requested == "auto":
        h, rule = _auto(dm, exc, grid)
    else:
        h, rule = float(requested), GIVEN_RULE
    set_timestep(dm, h)
    if grid is not None:
        grid.steps_per_sample(h)
    if duration_s is not None:
        if grid is None:
            raise HavSimError("simulation.duration_s: the run's size is bounded on its output grid; give the grid")
        check_run_size(dm, exc, duration_s, grid.rate_hz, block_s, rule)
    return Timestep(h, rule)


def _auto(dm: DrivenModel, exc, grid: OutputGrid | None) -> tuple[float, str]:
    """The "auto" step and its rule: the tool's rule, or the drive's at the excitation's top line."""
    if grid is None:
        raise HavSimError('simulation.timestep_s: "auto" divides the output period; give the output grid')
    if dm.tool is not None:
        return tool_timestep(dm, grid.rate_hz)
    if exc is None:
        raise HavSimError('simulation.timestep_s: "auto" is chosen for the excitation; give it')
    return auto_timestep(dm, float(exc.frequencies_hz.max()), grid.rate_hz)
