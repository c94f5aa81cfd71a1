"""Striker and chisel as elastic rods: physical masses and stress-wave transfer, in native MuJoCo.

A percussive tool moves its blow from the striker into the chisel as a stress wave. A rigid
striker on a rigid chisel needs a coefficient of restitution to say how much of the blow
stays behind; an elastic pair does not: the rebound follows from the two impedances
Z = rho c A (Saint-Venant's one-dimensional rod, c = sqrt(E / rho)). This module builds
that rod from its geometry and material and adds it to an ``mujoco.MjSpec`` as MuJoCo's own
elements, so it is stepped by MuJoCo (``mujoco.rollout``) with no Python in the loop:

- **N lumped segments** of mass m = rho A dx (dx = L / N), each a body on a slide joint
  along the rod's axis (its coordinate u_i is the segment's axial displacement);
- **N - 1 springs** k = E A / dx between neighbouring segments, as fixed tendons
  u_{i+1} - u_i with that stiffness: a linear spring, evaluated by MuJoCo in its passive
  forces at every Runge-Kutta stage;
- **a one-sided face contact** between two rods (or a rod and a rigid body on a slide
  joint) as a fixed tendon with a dead-band spring: no force while the faces are apart, a
  linear spring once they touch, never a pull. Its stiffness is the two half segments
  between the face and the neighbouring segment centres in series (the steel that the lumped
  model has moved into the centres), optionally with a face compliance; no restitution is
  imposed: what rebounds is what the waves bring back.

Why the dead-band tendon and not MuJoCo's collision contact or the tool's restitution law:
a contact of two geoms goes through collision detection and the constraint solver, whose
force is a regularized constraint impulse (solref/solimp) rather than a stated spring, and
the tool's ``hav:restitution`` contact (:mod:`hav_sim.engine.tool`) is this same dead-band
tendon spring plus a hysteretic damper; with e = 1 its damper vanishes (chi = 0) and what
remains is exactly the spring used here, so the compiled kernel has nothing to add.

The chain's modes are known in closed form (free-free, cell-centred lumped masses):
omega_n = 2 sqrt(k / m) sin(n pi / (2 N)), n = 0 .. N - 1, which tend to the rod's
n pi c / L for n << N (relative error about (n pi / 2N)^2 / 6: 0.16 % for the first mode
at N = 16). The fastest, omega_max < 2 sqrt(k / m) = 2 c / dx, sets RK4's step
(:func:`rod_timestep`); :func:`rod_segments` picks N for a frequency band.
The element and its checks: docs/explanation/stress-waves.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hav_sim import validate
from hav_sim.errors import HavSimError

__all__ = [
    "STEEL_YOUNGS_MODULUS_PA",
    "STEEL_DENSITY_KG_M3",
    "YOUNGS_MODULUS_RANGE_PA",
    "DENSITY_RANGE_KG_M3",
    "DIAMETER_RANGE_M",
    "LENGTH_RANGE_M",
    "SEGMENTS_RANGE",
    "FACE_STIFFNESS_RANGE_N_M",
    "RK4_STABILITY",
    "Rod",
    "rod_area",
    "rod_mass",
    "striker_length",
    "wave_speed",
    "impedance",
    "chain_frequencies",
    "rod_timestep",
    "segment_joint",
    "is_segment_joint",
    "rod_segments",
    "add_rod",
    "face_stiffness",
    "add_face_contact",
]

#: Young's modulus of tool steel, Pa: carbon and low-alloy steels (strikers, chisels and
#: their SDS shanks are hardened tool or spring steels) lie at 200-215 GPa; 210 GPa is
#: the value handbooks give for all of them, and hardening changes it by under 2 %.
STEEL_YOUNGS_MODULUS_PA = 210e9
#: Density of steel, kg/m^3 (7,800-7,870 for carbon and low-alloy steels).
STEEL_DENSITY_KG_M3 = 7850.0
#: Young's modulus a rod may have, Pa: magnesium alloys (about 45 GPa, the lightest
#: metal a striker could be made of) to cemented carbide (up to about 650 GPa, chisel tips).
YOUNGS_MODULUS_RANGE_PA = (40e9, 700e9)
#: Density a rod may have, kg/m^3: magnesium alloys (about 1,800) to cemented carbide
#: (up to about 15,500).
DENSITY_RANGE_KG_M3 = (1700.0, 16000.0)
#: Rod diameter, m: a 1 mm pin to a 200 mm breaker shank; a one-dimensional rod is valid
#: while the wavelengths of interest are long against the diameter (stated, not checked).
DIAMETER_RANGE_M = (1e-3, 0.2)
#: Rod length, m: a 1 mm disc to a 5 m drill string section.
LENGTH_RANGE_M = (1e-3, 5.0)
#: Segments of a rod: with fewer than 4 the first axial mode is more than 2.6 % low
#: (1 - sin(pi / 2N) / (pi / 2N)) and a pulse has no shape; above 2,000 a 0.3 m steel
#: chisel would need steps under 0.03 us.
SEGMENTS_RANGE = (4, 2000)
#: Face stiffness, N/m: 1e8 is about the flat-punch stiffness E* d of a 1 mm steel face
#: (E* = E / (2 (1 - nu^2)) = 115 GPa), softer faces belong to a pad, not a steel face;
#: 1e13 is far stiffer than any rod segment here, i.e. rigid.
FACE_STIFFNESS_RANGE_N_M = (1e8, 1e13)
#: RK4's stability bound on an undamped oscillator: |R(i h omega)| <= 1 for h omega <= 2 sqrt(2).
RK4_STABILITY = 2.0 * math.sqrt(2.0)
#: Upper end of a contact's dead band (m): no rod separates that far, so the band is one-sided.
_OPEN = 1e9


@dataclass(frozen=True)
class Rod:
    """A rod added to a specification by :func:`add_rod`: its names and its discretization.

    Attributes
    ----------
    name : str
        The rod's name, the prefix of every element it added.
    bodies, joints : tuple of str
        The segments' bodies and slide joints, rear (0) to front (N - 1).
    springs : tuple of str
        The N - 1 fixed tendons joining segment i to i + 1.
    sites : tuple of str
        One cylinder site per segment (drawing only; no mass, no contact).
    diameter_m, length_m : float
        Its geometry.
    youngs_modulus_pa, density_kg_m3 : float
        Its material.
    axis : tuple of float
        The unit axis of its slide joints, in the parent's frame: the front lies along +axis.
    """

    name: str
    bodies: tuple[str, ...]
    joints: tuple[str, ...]
    springs: tuple[str, ...]
    sites: tuple[str, ...]
    diameter_m: float
    length_m: float
    youngs_modulus_pa: float
    density_kg_m3: float
    axis: tuple[float, float, float]

    @property
    def segments(self) -> int:
        """Number of segments N."""
        return len(self.bodies)

    @property
    def area_m2(self) -> float:
        """Cross-section A, m^2."""
        return rod_area(self.diameter_m)

    @property
    def segment_length_m(self) -> float:
        """dx = L / N, m."""
        return self.length_m / self.segments

    @property
    def segment_mass_kg(self) -> float:
        """m = rho A dx, kg."""
        return self.density_kg_m3 * self.area_m2 * self.segment_length_m

    @property
    def segment_stiffness_n_m(self) -> float:
        """k = E A / dx, N/m."""
        return self.youngs_modulus_pa * self.area_m2 / self.segment_length_m

    @property
    def mass_kg(self) -> float:
        """The rod's mass rho A L, kg."""
        return self.density_kg_m3 * self.area_m2 * self.length_m

    @property
    def wave_speed_m_s(self) -> float:
        """Bar wave speed c = sqrt(E / rho), m/s."""
        return wave_speed(self.youngs_modulus_pa, self.density_kg_m3)

    @property
    def impedance_n_s_m(self) -> float:
        """Mechanical impedance Z = rho c A, N s/m."""
        return self.density_kg_m3 * self.wave_speed_m_s * self.area_m2

    @property
    def rear(self) -> str:
        """The slide joint of the rear segment (the face at -axis)."""
        return self.joints[0]

    @property
    def front(self) -> str:
        """The slide joint of the front segment (the face at +axis)."""
        return self.joints[-1]

    def timestep(self, fraction: float = 0.25) -> float:
        """RK4 timestep of this rod, s (:func:`rod_timestep`).

        Parameters
        ----------
        fraction : float, optional
            Share of the stability limit, in (0, 1] (default 0.25).

        Returns
        -------
        float
            The timestep, s.
        """
        return rod_timestep(self.length_m, self.segments, self.youngs_modulus_pa, self.density_kg_m3, fraction)


def _material(youngs_modulus_pa, density_kg_m3) -> tuple[float, float]:
    """E and rho, checked against their ranges."""
    e_lo, e_hi = YOUNGS_MODULUS_RANGE_PA
    r_lo, r_hi = DENSITY_RANGE_KG_M3
    e = validate.finite("youngs_modulus_pa", youngs_modulus_pa, f"{e_lo:g} to {e_hi:g} Pa (magnesium to carbide)")
    rho = validate.finite("density_kg_m3", density_kg_m3, f"{r_lo:g} to {r_hi:g} kg/m^3 (magnesium to carbide)")
    if not e_lo <= e <= e_hi:
        raise validate.fail("youngs_modulus_pa", youngs_modulus_pa, f"{e_lo:g} to {e_hi:g} Pa (magnesium to carbide)")
    if not r_lo <= rho <= r_hi:
        raise validate.fail("density_kg_m3", density_kg_m3, f"{r_lo:g} to {r_hi:g} kg/m^3 (magnesium to carbide)")
    return e, rho


def _in_range(field: str, value, bounds: tuple[float, float], unit: str) -> float:
    """A finite number inside ``bounds`` (inclusive), as a float."""
    allowed = f"a finite number from {bounds[0]:g} to {bounds[1]:g} {unit}"
    x = validate.finite(field, value, allowed)
    if not bounds[0] <= x <= bounds[1]:
        raise validate.fail(field, value, allowed)
    return x


def rod_area(diameter_m: float) -> float:
    """Cross-section of a solid round rod, m^2: A = pi d^2 / 4.

    Parameters
    ----------
    diameter_m : float
        Diameter, m, within :data:`DIAMETER_RANGE_M`.

    Returns
    -------
    float
        The area, m^2.

    Raises
    ------
    HavSimError
        If the diameter is not a finite number in range.
    """
    d = _in_range("diameter_m", diameter_m, DIAMETER_RANGE_M, "m")
    return math.pi * d * d / 4.0


def rod_mass(diameter_m: float, length_m: float, density_kg_m3: float = STEEL_DENSITY_KG_M3) -> float:
    """Mass of a solid round rod, kg: rho pi d^2 L / 4.

    Parameters
    ----------
    diameter_m : float
        Diameter, m (:data:`DIAMETER_RANGE_M`).
    length_m : float
        Length, m (:data:`LENGTH_RANGE_M`).
    density_kg_m3 : float, optional
        Density, kg/m^3 (default steel, :data:`STEEL_DENSITY_KG_M3`).

    Returns
    -------
    float
        The mass, kg.

    Raises
    ------
    HavSimError
        If a value is not finite or lies outside its range.

    Examples
    --------
    >>> round(rod_mass(0.018, 0.30), 4)  # an SDS-max chisel shank, 0.30 m of 18 mm steel
    0.5993
    """
    length = _in_range("length_m", length_m, LENGTH_RANGE_M, "m")
    _, rho = _material(STEEL_YOUNGS_MODULUS_PA, density_kg_m3)
    return rho * rod_area(diameter_m) * length


def striker_length(mass_kg: float, bore_m: float, density_kg_m3: float = STEEL_DENSITY_KG_M3) -> float:
    """Length of a solid cylindrical striker of a given mass that fills the bore, m: m / (rho A).

    Parameters
    ----------
    mass_kg : float
        Striker mass, kg (> 0).
    bore_m : float
        Bore (the striker's diameter), m (:data:`DIAMETER_RANGE_M`).
    density_kg_m3 : float, optional
        Density, kg/m^3 (default steel).

    Returns
    -------
    float
        The length, m.

    Raises
    ------
    HavSimError
        If a value is not finite or out of range, or the length leaves :data:`LENGTH_RANGE_M`.

    Examples
    --------
    >>> round(striker_length(0.4, 0.040) * 1e3, 1)  # a 0.4 kg striker in a 40 mm bore, mm
    40.5
    """
    mass = validate.positive("mass_kg", mass_kg, "kg")
    _, rho = _material(STEEL_YOUNGS_MODULUS_PA, density_kg_m3)
    length = mass / (rho * rod_area(bore_m))
    lo, hi = LENGTH_RANGE_M
    if not lo <= length <= hi:
        raise HavSimError(
            f"mass_kg: {mass:g} kg in a {bore_m:g} m bore gives a striker {length:g} m long "
            f"(allowed: {lo:g} to {hi:g} m)"
        )
    return length


def wave_speed(youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA, density_kg_m3: float = STEEL_DENSITY_KG_M3) -> float:
    """Bar (Saint-Venant) wave speed c = sqrt(E / rho), m/s.

    Parameters
    ----------
    youngs_modulus_pa : float, optional
        E, Pa (default steel).
    density_kg_m3 : float, optional
        rho, kg/m^3 (default steel).

    Returns
    -------
    float
        c, m/s (steel: 5,172 m/s).

    Raises
    ------
    HavSimError
        If E or rho is out of range.

    Examples
    --------
    >>> round(wave_speed())
    5172
    """
    e, rho = _material(youngs_modulus_pa, density_kg_m3)
    return math.sqrt(e / rho)


def impedance(
    diameter_m: float, youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA, density_kg_m3: float = STEEL_DENSITY_KG_M3
) -> float:
    """Mechanical impedance of a rod Z = rho c A = A sqrt(E rho), N s/m.

    A wave of particle velocity v carries the force Z v.

    Parameters
    ----------
    diameter_m : float
        Diameter, m.
    youngs_modulus_pa, density_kg_m3 : float, optional
        Material (default steel).

    Returns
    -------
    float
        Z, N s/m.

    Raises
    ------
    HavSimError
        If a value is out of range.
    """
    e, rho = _material(youngs_modulus_pa, density_kg_m3)
    return rod_area(diameter_m) * math.sqrt(e * rho)


def chain_frequencies(
    length_m: float,
    segments: int,
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
    density_kg_m3: float = STEEL_DENSITY_KG_M3,
) -> np.ndarray:
    """Free-free axial natural frequencies of the lumped rod, Hz (the rigid mode first).

    f_n = (c / (pi dx)) sin(n pi / (2 N)), n = 0 .. N - 1: the modes of N equal masses
    joined by N - 1 equal springs; the rod's own are n c / (2 L).

    Parameters
    ----------
    length_m : float
        Rod length, m.
    segments : int
        N, within :data:`SEGMENTS_RANGE`.
    youngs_modulus_pa, density_kg_m3 : float, optional
        Material (default steel).

    Returns
    -------
    ndarray, shape (N,)
        The frequencies, Hz.

    Raises
    ------
    HavSimError
        If a value is out of range.
    """
    length = _in_range("length_m", length_m, LENGTH_RANGE_M, "m")
    n = validate.count("segments", segments, *SEGMENTS_RANGE)
    c = wave_speed(youngs_modulus_pa, density_kg_m3)
    return c * n / (math.pi * length) * np.sin(np.arange(n) * math.pi / (2 * n))


def rod_timestep(
    length_m: float,
    segments: int,
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
    density_kg_m3: float = STEEL_DENSITY_KG_M3,
    fraction: float = 0.25,
) -> float:
    """RK4 timestep for a rod of N segments: ``fraction`` of the stability limit, s.

    The chain's fastest mode lies below omega_max = 2 sqrt(k / m) = 2 c / dx; RK4 is stable
    for h omega <= 2 sqrt(2) (:data:`RK4_STABILITY`), so h = fraction 2 sqrt(2) / omega_max
    = fraction sqrt(2) dx / c. Below the limit RK4 still damps the chain's highest modes
    numerically (|R|^2 = 1 - (h omega)^6 / 72 per step), and a blow with flat faces rings
    them at its fronts (the chain's dispersion, not the rod's). The default 0.25 keeps that
    loss to 0.2 % of a blow's energy (0.5: 1.4 %, 0.125: 0.007 %, measured for a striker on
    a rod, docs/explanation/stress-waves.md) while the band below a tenth of omega_max loses
    about 2e-9 per step. A face contact between rods of unequal segments can raise omega_max
    above both rods' (by up to sqrt(3/2), Gershgorin); give such a pair equal segment lengths
    or a smaller fraction.

    Parameters
    ----------
    length_m : float
        Rod length, m.
    segments : int
        N, within :data:`SEGMENTS_RANGE`.
    youngs_modulus_pa, density_kg_m3 : float, optional
        Material (default steel).
    fraction : float, optional
        Share of the stability limit, in (0, 1] (default 0.25).

    Returns
    -------
    float
        The timestep, s.

    Raises
    ------
    HavSimError
        If a value is out of range.

    Examples
    --------
    >>> round(rod_timestep(0.30, 16, fraction=1.0) * 1e6, 2)  # the limit, us
    5.13
    """
    length = _in_range("length_m", length_m, LENGTH_RANGE_M, "m")
    n = validate.count("segments", segments, *SEGMENTS_RANGE)
    share = validate.positive("fraction", fraction, "", 1.0)
    omega_max = 2.0 * wave_speed(youngs_modulus_pa, density_kg_m3) * n / length
    return share * RK4_STABILITY / omega_max


def rod_segments(
    length_m: float,
    max_frequency_hz: float,
    tolerance: float = 0.01,
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
    density_kg_m3: float = STEEL_DENSITY_KG_M3,
) -> int:
    """Fewest segments whose modes up to ``max_frequency_hz`` are within ``tolerance`` of the rod's.

    The lumped chain's mode n lies low by 1 - sin(x) / x, x = n pi / (2N) = pi f_n dx / c
    (:func:`chain_frequencies` against n c / 2L), which grows with x: the condition holds
    for every mode up to f_max when pi f_max L / (N c) <= x*, sin(x*) / x* = 1 - tolerance.

    Parameters
    ----------
    length_m : float
        Rod length, m.
    max_frequency_hz : float
        Highest frequency whose modes must be right, Hz (> 0).
    tolerance : float, optional
        Relative frequency error allowed, in (0, 0.1] (default 1 %).
    youngs_modulus_pa, density_kg_m3 : float, optional
        Material (default steel).

    Returns
    -------
    int
        N, at least the smallest of :data:`SEGMENTS_RANGE`.

    Raises
    ------
    HavSimError
        If a value is out of range, or the band needs more segments than allowed.
    """
    length = _in_range("length_m", length_m, LENGTH_RANGE_M, "m")
    f_max = validate.positive("max_frequency_hz", max_frequency_hz, "Hz")
    tol = validate.positive("tolerance", tolerance, "", 0.1)
    c = wave_speed(youngs_modulus_pa, density_kg_m3)
    lo, hi = 0.0, math.pi / 2.0  # sin(x)/x falls from 1 to 2/pi (36 % low) on [0, pi/2]
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if math.sin(mid) / mid >= 1.0 - tol else (lo, mid)
    n = max(SEGMENTS_RANGE[0], math.ceil(math.pi * f_max * length / (c * lo)))
    if n > SEGMENTS_RANGE[1]:
        raise validate.fail(
            "max_frequency_hz", max_frequency_hz, f"a band that {SEGMENTS_RANGE[1]} segments resolve to {tol:g}"
        )
    return n


def _new_body_parent(spec: mujoco.MjSpec, parent, name: str) -> mujoco.MjsBody:
    """The body to hold a new body ``name``: ``"world"`` or a body's name in ``spec``, ``name`` not yet used."""
    body = spec.worldbody if parent == "world" else spec.body(parent) if isinstance(parent, str) else None
    if body is None:
        raise validate.fail("parent", parent, "'world' or the name of a body of the specification")
    if spec.body(name) is not None:
        raise validate.fail("name", name, "a name not yet used in this specification")
    return body


def segment_joint(rod_name: str, i: int) -> str:
    """The name of segment ``i``'s slide joint in the rod ``rod_name`` (:func:`add_rod` names them so).

    Parameters
    ----------
    rod_name : str
        The rod.
    i : int
        The segment, from 0 at the rod's rear.

    Returns
    -------
    str

    Examples
    --------
    >>> segment_joint("chisel", 3)
    'chisel_u3'
    """
    return f"{rod_name}_u{i}"


def is_segment_joint(joint: str, rod_name: str) -> bool:
    """Whether ``joint`` is a segment's slide joint of the rod ``rod_name`` (:func:`segment_joint`).

    Parameters
    ----------
    joint, rod_name : str
        A joint's name, and a rod's.

    Returns
    -------
    bool

    Examples
    --------
    >>> is_segment_joint("chisel_u3", "chisel"), is_segment_joint("chisel_up", "chisel")
    (True, False)
    """
    index = joint.rpartition("_u")[2]
    return index.isdigit() and joint == segment_joint(rod_name, int(index))


def _parent_body(spec: mujoco.MjSpec, parent) -> mujoco.MjsBody:
    """The parent body: an MjsBody, or the name of one in ``spec``."""
    if isinstance(parent, mujoco.MjsBody):
        return parent
    body = spec.body(parent) if isinstance(parent, str) else None
    if body is None:
        raise validate.fail("parent", parent, "an MjsBody or the name of a body of the specification")
    return body


def _vector(field: str, value, unit: bool) -> np.ndarray:
    """A finite 3-vector (normalized, nonzero, when ``unit``)."""
    try:
        v = np.asarray(value, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise validate.fail(field, value, "three finite numbers") from None
    if not np.all(np.isfinite(v)) or (unit and np.linalg.norm(v) == 0.0):
        raise validate.fail(field, value, "three finite numbers" + (", not all zero" if unit else ""))
    return v / np.linalg.norm(v) if unit else v


def add_rod(
    spec: mujoco.MjSpec,
    parent,
    name: str,
    diameter_m: float,
    length_m: float,
    segments: int,
    axis=(0.0, 0.0, 1.0),
    pos=(0.0, 0.0, 0.0),
    youngs_modulus_pa: float = STEEL_YOUNGS_MODULUS_PA,
    density_kg_m3: float = STEEL_DENSITY_KG_M3,
) -> Rod:
    """Add a Saint-Venant rod of ``segments`` lumped segments to a specification.

    Segment i is a body ``{name}_seg{i}`` of mass rho A dx at pos + (i + 1/2) dx axis in the
    parent's frame, on a slide joint ``{name}_u{i}`` along ``axis`` (no limit, no damping);
    the fixed tendon ``{name}_k{i}`` = u_{i+1} - u_i carries the spring E A / dx, rest
    length 0 (the segments are at their places at qpos = 0). A cylinder site per segment
    draws it. No geom: the rod neither collides nor adds mass through geoms; its faces
    meet other parts through :func:`add_face_contact`.

    Parameters
    ----------
    spec : mujoco.MjSpec
        The specification to extend.
    parent : mujoco.MjsBody or str
        The body the segments slide in (a housing; the world for a free rod).
    name : str
        The rod's name (letters, digits, ``._+-``), the prefix of everything it adds.
    diameter_m, length_m : float
        Geometry, m (:data:`DIAMETER_RANGE_M`, :data:`LENGTH_RANGE_M`).
    segments : int
        N (:data:`SEGMENTS_RANGE`); :func:`rod_segments` gives N for a band.
    axis : sequence of 3 float, optional
        The rod's axis in the parent's frame (normalized here); the front face lies along +axis.
    pos : sequence of 3 float, optional
        The rear face's position in the parent's frame, m.
    youngs_modulus_pa, density_kg_m3 : float, optional
        Material (default steel).

    Returns
    -------
    Rod
        The names it added and its discretization.

    Raises
    ------
    HavSimError
        On a value out of range, a bad axis or parent, or a name already in use.
    """
    name = validate.name("name", name)
    area = rod_area(diameter_m)
    length = _in_range("length_m", length_m, LENGTH_RANGE_M, "m")
    n = validate.count("segments", segments, *SEGMENTS_RANGE)
    e, rho = _material(youngs_modulus_pa, density_kg_m3)
    direction, origin = _vector("axis", axis, True), _vector("pos", pos, False)
    body = _parent_body(spec, parent)
    if spec.body(f"{name}_seg0") is not None:
        raise validate.fail("name", name, "a rod name not yet used in this specification")
    dx, radius = length / n, math.sqrt(area / math.pi)
    mass, k = rho * area * dx, e * area / dx
    quat = np.zeros(4)
    mujoco.mju_quatZ2Vec(quat, direction)  # the segment's cylinder axis (z) onto the rod's
    # Rotational inertia of the segment's cylinder: never used (slide joints only), but a
    # moving body must have one.
    inertia = [mass * (3 * radius**2 + dx**2) / 12.0] * 2 + [mass * radius**2 / 2.0]
    bodies, joints, springs, sites = [], [], [], []
    for i in range(n):
        seg = body.add_body(name=f"{name}_seg{i}", pos=origin + (i + 0.5) * dx * direction)
        seg.mass, seg.inertia, seg.iquat, seg.explicitinertial = mass, inertia, quat, True
        seg.add_joint(name=segment_joint(name, i), type=mujoco.mjtJoint.mjJNT_SLIDE, axis=direction)
        seg.add_site(name=f"{name}_site{i}", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[radius, dx / 2, 0], quat=quat)
        bodies.append(seg.name)
        joints.append(segment_joint(name, i))
        sites.append(f"{name}_site{i}")
    for i in range(n - 1):
        springs.append(_spring(spec, f"{name}_k{i}", joints[i], joints[i + 1], k, (0.0, 0.0)))
    diameter = math.sqrt(4.0 * area / math.pi)
    axis3 = (float(direction[0]), float(direction[1]), float(direction[2]))
    return Rod(name, tuple(bodies), tuple(joints), tuple(springs), tuple(sites), diameter, length, e, rho, axis3)


def _spring(spec: mujoco.MjSpec, name: str, rear: str, front: str, k: float, band: tuple[float, float]) -> str:
    """A fixed tendon u_front - u_rear with a linear spring of stiffness k and dead band ``band``."""
    tendon = spec.add_tendon(name=name)
    tendon.wrap_joint(front, 1.0)
    tendon.wrap_joint(rear, -1.0)
    tendon.stiffness = [k, 0.0, 0.0]  # linear: the higher coefficients stay zero
    tendon.springlength = list(band)
    return name


def face_stiffness(rear, front, face_n_m: float = math.inf) -> float:
    """Stiffness of a face contact between two parts, N/m: the steel behind each face in series.

    Each rod (:class:`Rod`) contributes the half segment between its face and its end
    segment's centre, 2 E A / dx; a rigid body (None) contributes nothing (it is rigid);
    ``face_n_m`` is an extra face compliance (default none, flat faces in full contact).
    Two equal rods of equal segments so meet through one more segment spring E A / dx, and
    the pair steps as one uniform chain while the faces touch.

    Parameters
    ----------
    rear, front : Rod or None
        The two parts (None: a rigid body).
    face_n_m : float, optional
        Face stiffness, N/m, within :data:`FACE_STIFFNESS_RANGE_N_M`, or inf.

    Returns
    -------
    float
        The contact's stiffness, N/m.

    Raises
    ------
    HavSimError
        If both parts are rigid with a rigid face (an infinite stiffness), or the face
        stiffness is out of range.
    """
    compliance = 0.0
    for part in (rear, front):
        if part is not None:
            compliance += 1.0 / (2.0 * part.segment_stiffness_n_m)
    if face_n_m != math.inf:
        compliance += 1.0 / _in_range("face_n_m", face_n_m, FACE_STIFFNESS_RANGE_N_M, "N/m (or inf)")
    if compliance == 0.0:
        raise HavSimError("face_n_m: two rigid bodies need a finite face stiffness (allowed: 1e+08 to 1e+13 N/m)")
    return 1.0 / compliance


def add_face_contact(spec: mujoco.MjSpec, name: str, rear, front, gap_m: float, stiffness_n_m: float) -> str:
    """Add a one-sided elastic face contact: the front face of ``rear`` against the rear face of ``front``.

    A fixed tendon ``name`` = u_front - u_rear (their slide coordinates, which must share
    an axis) with a dead-band spring: no force while the faces are apart (tendon length
    above -gap), a linear spring of ``stiffness_n_m`` once they touch, pushing them apart
    and never pulling. No damping and no restitution: the contact stores and returns
    energy exactly, and what the parts keep after a blow is what their waves bring back.

    Parameters
    ----------
    spec : mujoco.MjSpec
        The specification to extend.
    name : str
        The tendon's name.
    rear, front : Rod or str
        The parts: a rod (its front, resp. rear, segment) or the name of a rigid body's slide joint.
    gap_m : float
        The gap between the faces at qpos = 0, m (>= 0).
    stiffness_n_m : float
        Contact stiffness, N/m (:data:`FACE_STIFFNESS_RANGE_N_M`); :func:`face_stiffness`
        gives the one the rods' steel sets.

    Returns
    -------
    str
        The tendon's name.

    Raises
    ------
    HavSimError
        On a bad name, gap or stiffness.
    """
    name = validate.name("name", name)
    gap = validate.nonnegative("gap_m", gap_m, "m")
    k = _in_range("stiffness_n_m", stiffness_n_m, FACE_STIFFNESS_RANGE_N_M, "N/m")
    joints = []
    for field, part, end in (("rear", rear, -1), ("front", front, 0)):
        if isinstance(part, Rod):
            joints.append(part.joints[end])
        elif isinstance(part, str) and spec.joint(part) is not None:
            joints.append(part)
        else:
            raise validate.fail(field, part, "a Rod or the name of a slide joint of the specification")
    return _spring(spec, name, joints[0], joints[1], k, (-gap, _OPEN))
