"""Elastomer rings as feed-path stops: stiffness from geometry and hardness, damping from a
standard linear solid, built from native MuJoCo elements (docs/explanation/feed-path.md).

Stiffness. Young's modulus E follows from the Shore A hardness by Gent's relation
(:func:`shore_a_modulus`); a ring loaded on its flat faces, which do not slip, is stiffer in
compression than E because its faces hold the rubber from bulging: E_c = E (1 + 2 S^2) with
the shape factor S = loaded area / free (bulge) area; for a ring of outer and inner
diameters D, d and thickness t, S = (D - d) / (4 t), and its axial stiffness is
k = E_c A / t with A = pi (D^2 - d^2) / 4.

Damping. A standard linear solid (SLS) of relaxed stiffness k0, unrelaxed stiffness k_inf
and relaxation time tau has the dynamic stiffness

    k*(w) = k_inf - (k_inf - k0) / (1 + j w tau)

whose loss factor peaks at (k_inf - k0) / (2 sqrt(k0 k_inf)) where w tau = sqrt(k0 / k_inf).
Compounds reach loss factors of about 1 at most, so a peak above 1 is refused.

Realisation. The SLS is built here in its series form, which is the same k*(w): a spring
k_s = k_inf in series with a Kelvin-Voigt unit (spring k_p = k0 k_inf / (k_inf - k0) in
parallel with a damper c_p = tau k_inf^2 / (k_inf - k0)). The Kelvin-Voigt unit is a light
internal node on a slide joint, held by a fixed tendon on that joint (stiffness k_p, damping c_p:
a tendon, so that the tool's energy ledger books the unit's stored energy and its dissipation); the series spring is a
fixed tendon from the mover's coordinates to that node with a dead band, which makes the
stop one-sided natively: it pushes while the mover presses the node's face and never pulls.
When the mover leaves, the node creeps back with the retardation time c_p / k_p = tau k_inf / k0,
exactly as a free SLS ring recovers. (The parallel form, k0 beside a Maxwell branch, cannot be
made one-sided with native elements: its branch forces act on the mover's stroke, not on a
face that can separate.)

The node's mass m_n. It adds a term to the realised stiffness,
k(w) = k_inf - k_inf^2 / (k_inf + k_p + j w c_p - w^2 m_n), whose departure from k*(w) is at
most m_n (k_inf - k0)^2 / (tau^2 k_inf^2) at any frequency (the node sits behind the stiff
series spring, which screens its inertia). Its fast pole is -c_p / m_n; an explicit
integrator (RK4, real-axis limit 2.785) needs c_p h / m_n below that, so the node is given
m_n = c_p h / :data:`NODE_POLE_STEP` for the model's step h. The relative departure from
k*(w) is then at most (h / (2 tau)) (k_inf - k0) / k0: below 1 % for tau of tenths of a
millisecond and h = 10 us, and shrinking with the step (:func:`node_error_bound`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hav_sim import validate
from hav_sim.errors import HavSimError

__all__ = [
    "SHORE_A_RANGE",
    "MAX_SHAPE_FACTOR",
    "MAX_LOSS_PEAK",
    "PEAK_FREQUENCY_RANGE_HZ",
    "NODE_POLE_STEP",
    "RK4_REAL_AXIS_LIMIT",
    "shore_a_modulus",
    "ring_area_m2",
    "ring_shape_factor",
    "compression_modulus",
    "ring_stiffness",
    "StandardLinearSolid",
    "node_mass_kg",
    "node_error_bound",
    "realised_stiffness",
    "ElastomerStop",
    "add_elastomer_stop",
]

#: Gent's relation was fitted to hardness readings from about 20 to 80 Shore A; outside that
#: a durometer reading stops tracking the modulus (the indenter bottoms out or barely enters).
SHORE_A_RANGE = (20.0, 80.0)
#: E_c = E (1 + 2 S^2) neglects the rubber's bulk compressibility (K about 2 GPa): at S = 2 and
#: 80 Shore A, E_c is 84 MPa and the neglect is 4 %; above that it grows quickly.
MAX_SHAPE_FACTOR = 2.0
#: The largest loss-factor peak of an elastomer compound (highly damped butyl and filled
#: compounds reach about 1; natural rubber 0.05-0.2).
MAX_LOSS_PEAK = 1.0
#: Where the loss peak may lie: the band the models resolve (1 Hz to 10 kHz).
PEAK_FREQUENCY_RANGE_HZ = (1.0, 1.0e4)
#: c_p h / m_n: the node's fast pole times the step, inside RK4's real-axis limit.
NODE_POLE_STEP = 2.0
#: The real-axis stability limit of the classical fourth-order Runge-Kutta method.
RK4_REAL_AXIS_LIMIT = 2.785


def shore_a_modulus(shore_a: float) -> float:
    """Young's modulus (Pa) of a rubber from its Shore A hardness, by Gent's relation.

    E [MPa] = 0.0981 (56 + 7.62336 S) / (0.137505 (254 - 2.54 S)) (Gent 1958): the type A
    durometer's spring force over its indentation, through the indenter's geometry. The reading
    is taken within seconds, so E is the quasi-static (relaxed) modulus.

    Parameters
    ----------
    shore_a : float
        Hardness, Shore A, in :data:`SHORE_A_RANGE` (20-80).

    Returns
    -------
    float
        Young's modulus, Pa.

    Raises
    ------
    HavSimError
        If the hardness is not a number within 20-80 Shore A.

    Examples
    --------
    >>> round(shore_a_modulus(50.0) / 1e6, 3)
    2.456
    """
    lo, hi = SHORE_A_RANGE
    s = validate.finite("shore_a", shore_a, f"{lo:g}-{hi:g} Shore A, the range of Gent's relation")
    if not lo <= s <= hi:
        raise validate.fail("shore_a", shore_a, f"{lo:g}-{hi:g} Shore A, the range of Gent's relation")
    return 1e6 * 0.0981 * (56.0 + 7.62336 * s) / (0.137505 * (254.0 - 2.54 * s))


def _ring(d_outer_m: float, d_inner_m: float, thickness_m: float) -> tuple[float, float, float]:
    d_o = validate.positive("d_outer_m", d_outer_m, "m")
    d_i = validate.nonnegative("d_inner_m", d_inner_m, "m")
    t = validate.positive("thickness_m", thickness_m, "m")
    if not d_i < d_o:
        raise validate.fail("d_inner_m", d_inner_m, f"0 <= d_inner_m < d_outer_m = {d_o:g} m")
    return d_o, d_i, t


def ring_area_m2(d_outer_m: float, d_inner_m: float) -> float:
    """Loaded (face) area of a ring, m^2: pi (D^2 - d^2) / 4.

    Parameters
    ----------
    d_outer_m, d_inner_m : float
        Outer and inner diameters, m (0 <= d < D; d = 0 is a disc).

    Returns
    -------
    float
        The area, m^2.
    """
    d_o, d_i, _ = _ring(d_outer_m, d_inner_m, 1.0)
    return math.pi * (d_o * d_o - d_i * d_i) / 4.0


def ring_shape_factor(d_outer_m: float, d_inner_m: float, thickness_m: float) -> float:
    """Shape factor of a ring: loaded area over free (bulge) area, S = (D - d) / (4 t).

    The free area is both cylindrical faces, pi (D + d) t.

    Parameters
    ----------
    d_outer_m, d_inner_m : float
        Outer and inner diameters, m.
    thickness_m : float
        Axial thickness, m.

    Returns
    -------
    float
        The shape factor (dimensionless).

    Raises
    ------
    HavSimError
        On non-positive sizes or an inner diameter not below the outer.

    Examples
    --------
    >>> ring_shape_factor(0.040, 0.020, 0.005)
    1.0
    """
    d_o, d_i, t = _ring(d_outer_m, d_inner_m, thickness_m)
    return (d_o - d_i) / (4.0 * t)


def compression_modulus(e_pa: float, shape_factor: float) -> float:
    """Compression modulus of a block whose loaded faces do not slip: E_c = E (1 + 2 S^2).

    Parameters
    ----------
    e_pa : float
        Young's modulus, Pa.
    shape_factor : float
        S, in (0, :data:`MAX_SHAPE_FACTOR`].

    Returns
    -------
    float
        E_c, Pa.

    Raises
    ------
    HavSimError
        If E is not positive or S is outside (0, 2].
    """
    e = validate.positive("e_pa", e_pa, "Pa")
    allowed = f"0 < S <= {MAX_SHAPE_FACTOR:g}; beyond, the rubber's bulk compressibility matters"
    s = validate.finite("shape_factor", shape_factor, allowed)
    if not 0.0 < s <= MAX_SHAPE_FACTOR:
        raise HavSimError(f"shape_factor: got {s:.4g} (allowed: {allowed})")
    return e * (1.0 + 2.0 * s * s)


def ring_stiffness(shore_a: float, d_outer_m: float, d_inner_m: float, thickness_m: float) -> float:
    """Axial (relaxed) stiffness of an elastomer ring, N/m: k = E_c A / t.

    Parameters
    ----------
    shore_a : float
        Hardness, Shore A (20-80).
    d_outer_m, d_inner_m : float
        Outer and inner diameters, m.
    thickness_m : float
        Axial thickness, m.

    Returns
    -------
    float
        Stiffness, N/m: the quasi-static k0 of :class:`StandardLinearSolid` (the durometer
        reads the relaxed modulus).

    Examples
    --------
    >>> round(ring_stiffness(70.0, 0.040, 0.020, 0.005) / 1e6, 3)
    3.122
    """
    s = ring_shape_factor(d_outer_m, d_inner_m, thickness_m)
    e_c = compression_modulus(shore_a_modulus(shore_a), s)
    return e_c * ring_area_m2(d_outer_m, d_inner_m) / float(thickness_m)


@dataclass(frozen=True)
class StandardLinearSolid:
    """A standard linear solid: relaxed and unrelaxed stiffness and the relaxation time.

    Attributes
    ----------
    k0_n_per_m : float
        Relaxed (static) stiffness, N/m.
    k_inf_n_per_m : float
        Unrelaxed (high-frequency) stiffness, N/m, above k0.
    tau_s : float
        Relaxation time at constant deformation, s.

    Raises
    ------
    HavSimError
        If a value is not positive, k_inf is not above k0, the loss-factor peak exceeds
        :data:`MAX_LOSS_PEAK` or lies outside :data:`PEAK_FREQUENCY_RANGE_HZ`.
    """

    k0_n_per_m: float
    k_inf_n_per_m: float
    tau_s: float

    def __post_init__(self) -> None:
        k0 = validate.positive("k0_n_per_m", self.k0_n_per_m, "N/m")
        k_inf = validate.positive("k_inf_n_per_m", self.k_inf_n_per_m, "N/m")
        validate.positive("tau_s", self.tau_s, "s")
        if not k_inf > k0:
            raise validate.fail("k_inf_n_per_m", k_inf, f"above k0_n_per_m = {k0:g} N/m (no damping otherwise)")
        ratio = (1.0 + math.sqrt(2.0)) ** 2  # k_inf / k0 at a loss peak of 1
        if self.loss_peak > MAX_LOSS_PEAK * (1.0 + 1e-12):  # 1e-12: a peak of 1 built by from_loss_peak
            raise HavSimError(
                f"loss factor peak (k_inf - k0) / (2 sqrt(k0 k_inf)): got {self.loss_peak:.3g} "
                f"(allowed: <= {MAX_LOSS_PEAK:g}, k_inf / k0 <= {ratio:.3f}, the most an elastomer has)"
            )
        lo, hi = PEAK_FREQUENCY_RANGE_HZ
        if not lo <= self.peak_frequency_hz <= hi:
            raise validate.fail("tau_s", self.tau_s, f"a loss peak sqrt(k0/k_inf) / (2 pi tau) within {lo:g}-{hi:g} Hz")

    @classmethod
    def from_loss_peak(cls, k0_n_per_m: float, loss_peak: float, peak_frequency_hz: float) -> StandardLinearSolid:
        """The SLS of a static stiffness whose loss factor peaks at ``loss_peak`` at ``peak_frequency_hz``.

        With r = sqrt(k_inf / k0): r^2 - 1 = 2 eta r, so r = eta + sqrt(eta^2 + 1), and
        tau = 1 / (2 pi f_peak r).

        Parameters
        ----------
        k0_n_per_m : float
            Relaxed stiffness, N/m (e.g. :func:`ring_stiffness`).
        loss_peak : float
            Peak loss factor eta, in (0, 1].
        peak_frequency_hz : float
            Where it peaks, Hz.

        Returns
        -------
        StandardLinearSolid
            The solid.

        Examples
        --------
        >>> sls = StandardLinearSolid.from_loss_peak(1e6, 0.3, 200.0)
        >>> round(sls.loss_peak, 12), round(sls.peak_frequency_hz, 9)
        (0.3, 200.0)
        """
        eta = validate.positive("loss_peak", loss_peak, "(loss factor)", MAX_LOSS_PEAK)
        f = validate.positive("peak_frequency_hz", peak_frequency_hz, "Hz")
        r = eta + math.sqrt(eta * eta + 1.0)
        return cls(float(k0_n_per_m), float(k0_n_per_m) * r * r, 1.0 / (2.0 * math.pi * f * r))

    @property
    def loss_peak(self) -> float:
        """The largest loss factor, (k_inf - k0) / (2 sqrt(k0 k_inf))."""
        return (self.k_inf_n_per_m - self.k0_n_per_m) / (2.0 * math.sqrt(self.k0_n_per_m * self.k_inf_n_per_m))

    @property
    def peak_frequency_hz(self) -> float:
        """Where the loss factor peaks, Hz: w tau = sqrt(k0 / k_inf)."""
        return math.sqrt(self.k0_n_per_m / self.k_inf_n_per_m) / (2.0 * math.pi * self.tau_s)

    def dynamic_stiffness(self, freqs_hz) -> np.ndarray:
        """k*(w) = k_inf - (k_inf - k0) / (1 + j w tau), N/m.

        Parameters
        ----------
        freqs_hz : array_like
            Frequencies, Hz.

        Returns
        -------
        ndarray, complex
            The dynamic stiffness at each frequency.
        """
        w = 2.0 * np.pi * np.asarray(freqs_hz, dtype=float)
        return self.k_inf_n_per_m - (self.k_inf_n_per_m - self.k0_n_per_m) / (1.0 + 1j * w * self.tau_s)

    def series_form(self) -> tuple[float, float, float]:
        """The series form: k_s (series spring), k_p and c_p (the Kelvin-Voigt unit).

        Returns
        -------
        tuple of float
            k_s = k_inf (N/m), k_p = k0 k_inf / (k_inf - k0) (N/m), c_p = tau k_inf^2 / (k_inf - k0)
            (N s/m).
        """
        k0, k_inf = self.k0_n_per_m, self.k_inf_n_per_m
        return k_inf, k0 * k_inf / (k_inf - k0), self.tau_s * k_inf * k_inf / (k_inf - k0)


def node_mass_kg(sls: StandardLinearSolid, timestep_s: float) -> float:
    """The internal node's mass for a step: m_n = c_p h / :data:`NODE_POLE_STEP`.

    Parameters
    ----------
    sls : StandardLinearSolid
        The solid.
    timestep_s : float
        The model's integration step h, s.

    Returns
    -------
    float
        m_n, kg.
    """
    h = validate.positive("timestep_s", timestep_s, "s")
    return sls.series_form()[2] * h / NODE_POLE_STEP


def node_error_bound(sls: StandardLinearSolid, mass_kg: float) -> float:
    """Largest relative departure of the realised stiffness from k*(w), at any frequency.

    |k(w) - k*(w)| <= m_n k_inf^2 / c_p^2 = m_n (k_inf - k0)^2 / (tau^2 k_inf^2), and |k*| >= k0.

    Parameters
    ----------
    sls : StandardLinearSolid
        The solid.
    mass_kg : float
        The node's mass m_n, kg.

    Returns
    -------
    float
        The bound, relative to k0.
    """
    k_s, _, c_p = sls.series_form()
    return float(mass_kg) * k_s * k_s / (c_p * c_p) / sls.k0_n_per_m


def realised_stiffness(sls: StandardLinearSolid, mass_kg: float, freqs_hz) -> np.ndarray:
    """Dynamic stiffness of the element as built: k_inf - k_inf^2 / (k_inf + k_p + j w c_p - w^2 m_n).

    Parameters
    ----------
    sls : StandardLinearSolid
        The solid.
    mass_kg : float
        The node's mass, kg.
    freqs_hz : array_like
        Frequencies, Hz.

    Returns
    -------
    ndarray, complex
        N/m at each frequency.
    """
    k_s, k_p, c_p = sls.series_form()
    w = 2.0 * np.pi * np.asarray(freqs_hz, dtype=float)
    return k_s - k_s * k_s / (k_s + k_p + 1j * w * c_p - w * w * float(mass_kg))


@dataclass(frozen=True)
class ElastomerStop:
    """What :func:`add_elastomer_stop` added: names, the node's mass and the error it costs.

    Attributes
    ----------
    tendon : str
        The series spring (a fixed tendon; one-sided unless built ``one_sided=False``).
    node_body, node_joint : str
        The internal node and its slide joint (stiffness k_p, damping c_p).
    node_mass_kg : float
        The node's mass.
    error_bound : float
        :func:`node_error_bound` for that mass.
    sls : StandardLinearSolid
        The solid it realises.
    kv_tendon : str
        The Kelvin-Voigt unit: a fixed tendon on the node's joint with stiffness k_p and
        damping c_p (a tendon, so that the tool's energy ledger books its spring and damper).
    """

    tendon: str
    node_body: str
    node_joint: str
    node_mass_kg: float
    error_bound: float
    sls: StandardLinearSolid
    kv_tendon: str = ""


def add_elastomer_stop(
    spec: mujoco.MjSpec,
    name: str,
    terms: dict[str, float],
    sls: StandardLinearSolid,
    base: str = "world",
    gap_m: float = 0.0,
    axis=(1.0, 0.0, 0.0),
    timestep_s: float | None = None,
    one_sided: bool = True,
) -> ElastomerStop:
    """Add an elastomer ring stop, a standard linear solid, to a model spec (native elements).

    The ring sits on ``base``; its closure is s = sum(coef q) over ``terms`` (the mover's
    travel towards the ring relative to ``base``, positive compressing). A node body
    ``{name}_node`` on ``base`` slides along ``axis`` (joint ``{name}_node``, coordinate u,
    weightless by gravity compensation), held by the Kelvin-Voigt unit, the fixed tendon
    ``{name}_kv`` = u with stiffness k_p and damping c_p; the tendon ``name``
    has length u - s and the stiffness k_inf with the dead band ``[-gap_m, 1e9]``: it
    pushes the mover back by k_inf (s - u - gap_m) while s - u > gap_m and is slack
    otherwise. A negative ``gap_m`` is a preloaded ring (closed at qpos = 0).

    Parameters
    ----------
    spec : mujoco.MjSpec
        The model spec (changed in place).
    name : str
        The tendon's name (the node is ``{name}_node``).
    terms : dict
        Joint name -> coefficient of the closure.
    sls : StandardLinearSolid
        The ring's solid (e.g. from :func:`ring_stiffness` and
        :meth:`StandardLinearSolid.from_loss_peak`).
    base : str
        The body the ring is fixed to (default the world).
    gap_m : float
        Closure at which the ring is touched, m (negative: preloaded).
    axis : sequence of 3 float
        The node's slide axis in ``base``'s frame (it carries no geometry; the tool axis).
    timestep_s : float, optional
        The step the model runs at (default: the spec's ``option.timestep``), which sets the
        node's mass (:func:`node_mass_kg`).
    one_sided : bool
        False: the ring is bonded to the mover and acts in tension too (an isolator).

    Returns
    -------
    ElastomerStop
        Names, the node's mass and its error bound.

    Raises
    ------
    HavSimError
        On an empty closure, a joint or body the spec lacks, or a non-finite gap.
    """
    gap = validate.finite("gap_m", gap_m, "a finite closure in m (negative: preloaded)")
    if not terms:
        raise validate.fail("terms", terms, "a closure {joint: coefficient} with at least one joint")
    for joint in terms:
        if spec.joint(joint) is None:
            raise validate.fail("terms", joint, "joints of the model spec")
    parent = spec.worldbody if base == "world" else spec.body(base)
    if parent is None:
        raise validate.fail("base", base, "'world' or a body of the model spec")
    h = spec.option.timestep if timestep_s is None else timestep_s
    mass = node_mass_kg(sls, h)
    k_s, k_p, c_p = sls.series_form()
    node = parent.add_body(name=f"{name}_node", mass=mass, inertia=[mass * 1e-6] * 3, gravcomp=1.0)
    node.explicitinertial = True
    node.add_joint(name=f"{name}_node", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis))
    # The Kelvin-Voigt unit as a fixed tendon on the node's coordinate, not as the joint's own
    # stiffness and damping: the same forces, but a tendon's spring and damper are what the
    # tool's energy ledger books (stored energy and a loss accumulator), a joint's are not.
    kv = spec.add_tendon(name=f"{name}_kv", stiffness=[k_p, 0.0, 0.0], damping=[c_p, 0.0, 0.0], springlength=[0, 0])
    kv.wrap_joint(f"{name}_node", 1.0)
    tendon = spec.add_tendon(
        name=name,
        stiffness=[k_s, 0.0, 0.0],
        springlength=[-gap, 1e9 if one_sided else -gap],
    )
    tendon.wrap_joint(f"{name}_node", 1.0)
    for joint, coef in terms.items():
        tendon.wrap_joint(joint, -float(coef))
    return ElastomerStop(name, f"{name}_node", f"{name}_node", mass, node_error_bound(sls, mass), sls, f"{name}_kv")
