"""The handle of a percussion tool as what it is: a named isolator and the legs' bending mode.

A vibration-reduced handle rides on springs or elastomer mounts between the housing and the
grip; a rigid handle is bolted on, and its grip still moves on the bending of its legs. This
module sizes both from geometry and material and adds them to an ``mujoco.MjSpec`` as
MuJoCo's own elements, so that they are stepped with no Python in the loop:

- **a handle isolator** (:func:`add_handle_isolator`): the handle a body of mass m on a
  slide joint, joined to the housing by a fixed tendon of length
  u_handle - u_housing (u_housing: any linear combination of the housing's coordinates, e.g.
  an attachment point of :mod:`hav_sim.engine.housing`) that carries the mount's stiffness
  k and viscous damping c. Its closed forms: the base-excited single-DOF transmissibility
  T(w) = (k + j w c) / (k - w^2 m + j w c), and for the free housing of mass M the two-mass
  isolation ratio (handle motion isolated over rigid)
  (M + m)(k + j w c) / ((M + m)(k + j w c) - w^2 M m), the same oscillator on the reduced
  mass M m / (M + m) (:func:`base_transmissibility`, :func:`free_isolation`).
  The stiffness comes from a coil spring (:func:`coil_spring_stiffness`), an elastomer
  shear mount (:func:`shear_mount_stiffness`) or a target isolation frequency
  (:func:`isolator_stiffness`); the damping from a damping ratio (:func:`damping_coefficient`).
- **a handle-leg bending mode** (:class:`HandleLeg`, :func:`add_leg_mode`): a D-handle or
  side-handle leg as a cantilever (3 E I / L^3, the grip free to turn) or a guided beam
  (12 E I / L^3, the grip bar holds the leg's end square), the grip bar's mass plus the
  leg's Rayleigh mass (33/140 resp. 13/35 of it) on that spring: one modal coordinate,
  within 1.6 % of the Euler-Bernoulli beam's first frequency for any bar mass (the
  Rayleigh quotient is an upper bound, exact as the bar outweighs the leg).

Every parameter is checked against a stated physical range; bad input is a one-line
:class:`~hav_sim.errors.HavSimError`. The elements and their checks:
docs/explanation/handle-mount.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hav_sim import validate
from hav_sim.engine.elastomer import shore_a_modulus
from hav_sim.engine.rod import _in_range, _new_body_parent, _vector

__all__ = [
    "HANDLE_MASS_RANGE_KG",
    "ISOLATOR_STIFFNESS_RANGE_N_M",
    "ISOLATION_FREQUENCY_RANGE_HZ",
    "DAMPING_RATIO_RANGE",
    "LEG_DAMPING_RATIO_RANGE",
    "SPRING_WIRE_RANGE_M",
    "SPRING_INDEX_RANGE",
    "SPRING_TURNS_RANGE",
    "SPRING_SHEAR_MODULUS_RANGE_PA",
    "MOUNT_THICKNESS_RANGE_M",
    "LEG_LENGTH_RANGE_M",
    "LEG_SECTION_RANGE_M",
    "LEG_MIN_SLENDERNESS",
    "LEG_MODULUS_RANGE_PA",
    "LEG_DENSITY_RANGE_KG_M3",
    "BAR_MASS_RANGE_KG",
    "LEG_MATERIALS",
    "LEG_ENDS",
    "isolator_stiffness",
    "coil_spring_stiffness",
    "shear_mount_stiffness",
    "damping_coefficient",
    "base_transmissibility",
    "free_isolation",
    "Isolator",
    "add_mount",
    "add_handle_isolator",
    "HandleLeg",
    "add_leg_mode",
]

#: Mass of the isolated handle (grip, frame, the part that rides on the mount), kg: a
#: 0.05 kg side-handle grip to a 3 kg breaker D-handle with its frame (est.).
HANDLE_MASS_RANGE_KG = (0.05, 3.0)
#: Isolator stiffness, N/m. Below 5e3 N/m a 100 N push would compress the mount by more
#: than 20 mm, more travel than a sprung handle has (est.); above 5e6 N/m a 0.5 kg handle on
#: it sits above 500 Hz, isolates nothing a hammer's first harmonics carry, and is a rigid
#: mount (model it rigid, or by its legs' mode).
ISOLATOR_STIFFNESS_RANGE_N_M = (5e3, 5e6)
#: Target isolation frequency, Hz: 2 Hz (a very soft suspension) to 200 Hz (a stiff mount);
#: isolation needs f_n below f_blow / sqrt(2) (about 20 Hz at 30 blows/s), and the stiffness
#: it gives must also lie in :data:`ISOLATOR_STIFFNESS_RANGE_N_M`.
ISOLATION_FREQUENCY_RANGE_HZ = (2.0, 200.0)
#: Isolator damping ratio c / (2 sqrt(k m)): 0 (an ideal steel spring, allowed for checks;
#: a real one has 0.005-0.02 from its seats) to 0.5, half the largest loss factor an
#: elastomer compound reaches (eta <= 1, zeta = eta / 2 at resonance).
DAMPING_RATIO_RANGE = (0.0, 0.5)
#: Modal damping ratio of a leg: 0 (checks) to 0.1; glass-filled polyamide has a loss factor
#: of 0.02-0.06 (zeta 0.01-0.03), cast aluminium with its bolted joint 0.002-0.02.
LEG_DAMPING_RATIO_RANGE = (0.0, 0.1)
#: Spring wire diameter, m: 0.5-8 mm, the wire of a handle's compression springs (est.).
SPRING_WIRE_RANGE_M = (0.5e-3, 8e-3)
#: Spring index D / d: below 4 the wire cannot be coiled without cracking, above 16 the
#: spring buckles and tangles (spring makers' design range).
SPRING_INDEX_RANGE = (4.0, 16.0)
#: Active turns: 1 to 40 (fewer is not a coil spring; more buckles at a handle's lengths).
SPRING_TURNS_RANGE = (1.0, 40.0)
#: Shear modulus of spring wire, Pa: titanium alloys (about 42 GPa) to music wire (79.3 GPa),
#: with margin.
SPRING_SHEAR_MODULUS_RANGE_PA = (40e9, 85e9)
#: Thickness of an elastomer shear mount, m: 2 mm (thinner tears at a handle's travel) to
#: 30 mm (a thicker block bends rather than shears at a handle's sizes).
MOUNT_THICKNESS_RANGE_M = (2e-3, 30e-3)
#: Leg length, m: a 20 mm stub to a 250 mm side-handle leg.
LEG_LENGTH_RANGE_M = (0.02, 0.25)
#: Leg section width and depth, m: 3-60 mm.
LEG_SECTION_RANGE_M = (3e-3, 60e-3)
#: Euler-Bernoulli bending needs a slender leg: at L / depth = 4 the shear deflection of a
#: glass-filled polyamide leg (E / G about 2.8, kappa 5/6) adds about 5 % to its bending
#: deflection (est.), 2.6 % to its frequency; stubbier legs are refused.
LEG_MIN_SLENDERNESS = 4.0
#: Young's modulus of a leg, Pa: unfilled polyamide conditioned (about 1.5 GPa) to aluminium
#: and with margin (80 GPa).
LEG_MODULUS_RANGE_PA = (1.5e9, 80e9)
#: Density of a leg, kg/m^3: polyolefins (900) to aluminium alloys (2,800) with margin.
LEG_DENSITY_RANGE_KG_M3 = (900.0, 3000.0)
#: Grip bar mass carried by one leg, kg: 10 g to 2 kg.
BAR_MASS_RANGE_KG = (0.01, 2.0)
#: Leg materials: (Young's modulus Pa, density kg/m^3). PA6-GF30 conditioned at 23 C / 50 %
#: RH (7.0 GPa; 9.5 GPa dry, and it softens by about a third at 60 C); aluminium (die-cast
#: and wrought alloys 69-75 GPa, 2,650-2,800 kg/m^3).
LEG_MATERIALS = {"pa6_gf30": (7.0e9, 1360.0), "aluminium": (70e9, 2700.0)}
#: End conditions of a leg: stiffness factor (k L^3 / E I) and Rayleigh mass share of the leg.
LEG_ENDS = {"cantilever": (3.0, 33.0 / 140.0), "guided": (12.0, 13.0 / 35.0)}


def _ratio(field: str, value, bounds: tuple[float, float]) -> float:
    return _in_range(field, value, bounds, "")


def isolator_stiffness(handle_mass_kg: float, frequency_hz: float, housing_mass_kg: float | None = None) -> float:
    """Isolator stiffness for a target isolation frequency, N/m: k = mu (2 pi f)^2.

    mu is the handle's mass on a housing held still (base excitation), or the reduced mass
    M m / (M + m) of a free housing M and handle m (the two-mass isolator).

    Parameters
    ----------
    handle_mass_kg : float
        m, kg (:data:`HANDLE_MASS_RANGE_KG`).
    frequency_hz : float
        The isolation (natural) frequency, Hz (:data:`ISOLATION_FREQUENCY_RANGE_HZ`).
    housing_mass_kg : float, optional
        M, kg (> 0); None for a housing held still.

    Returns
    -------
    float
        k, N/m.

    Raises
    ------
    HavSimError
        On a value out of range, or a stiffness outside :data:`ISOLATOR_STIFFNESS_RANGE_N_M`.

    Examples
    --------
    >>> round(isolator_stiffness(0.6, 20.0, housing_mass_kg=6.0))
    8613
    """
    m = _in_range("handle_mass_kg", handle_mass_kg, HANDLE_MASS_RANGE_KG, "kg")
    f = _in_range("frequency_hz", frequency_hz, ISOLATION_FREQUENCY_RANGE_HZ, "Hz")
    if housing_mass_kg is not None:
        big = validate.positive("housing_mass_kg", housing_mass_kg, "kg")
        m = big * m / (big + m)
    k = m * (2.0 * math.pi * f) ** 2
    lo, hi = ISOLATOR_STIFFNESS_RANGE_N_M
    if not lo <= k <= hi:
        raise validate.fail("frequency_hz", frequency_hz, f"a frequency whose stiffness lies in {lo:g}-{hi:g} N/m")
    return k


def coil_spring_stiffness(
    wire_diameter_m: float, coil_diameter_m: float, active_turns: float, shear_modulus_pa: float = 79.3e9
) -> float:
    """Axial stiffness of a helical compression spring, N/m: k = G d^4 / (8 D^3 n).

    Parameters
    ----------
    wire_diameter_m : float
        d, m (:data:`SPRING_WIRE_RANGE_M`).
    coil_diameter_m : float
        Mean coil diameter D, m; the index D / d within :data:`SPRING_INDEX_RANGE`.
    active_turns : float
        n (:data:`SPRING_TURNS_RANGE`).
    shear_modulus_pa : float, optional
        G, Pa (default music wire 79.3 GPa; :data:`SPRING_SHEAR_MODULUS_RANGE_PA`).

    Returns
    -------
    float
        k, N/m.

    Raises
    ------
    HavSimError
        On a value out of range.

    Examples
    --------
    >>> round(coil_spring_stiffness(2.0e-3, 16e-3, 8.0))
    4840
    """
    d = _in_range("wire_diameter_m", wire_diameter_m, SPRING_WIRE_RANGE_M, "m")
    big = validate.positive("coil_diameter_m", coil_diameter_m, "m")
    n = _in_range("active_turns", active_turns, SPRING_TURNS_RANGE, "")
    g = _in_range("shear_modulus_pa", shear_modulus_pa, SPRING_SHEAR_MODULUS_RANGE_PA, "Pa")
    lo, hi = SPRING_INDEX_RANGE
    if not lo <= big / d <= hi:
        raise validate.fail("coil_diameter_m", coil_diameter_m, f"{lo:g} to {hi:g} times the wire diameter {d:g} m")
    return g * d**4 / (8.0 * big**3 * n)


def shear_mount_stiffness(shore_a: float, area_m2: float, thickness_m: float) -> float:
    """Shear stiffness of a bonded elastomer block (a sandwich mount), N/m: k = G A / t.

    G = E / 3 (rubber is incompressible), E from the hardness by Gent's relation
    (:func:`~hav_sim.engine.elastomer.shore_a_modulus`).

    Parameters
    ----------
    shore_a : float
        Hardness, Shore A (20-80).
    area_m2 : float
        Bonded area A, m^2: at least (2 t)^2, since a block taller than half its side bends
        as well as shears and is softer than G A / t.
    thickness_m : float
        t, m (:data:`MOUNT_THICKNESS_RANGE_M`).

    Returns
    -------
    float
        k, N/m.

    Raises
    ------
    HavSimError
        On a value out of range.

    Examples
    --------
    >>> round(shear_mount_stiffness(50.0, 4e-4, 10e-3))
    32744
    """
    t = _in_range("thickness_m", thickness_m, MOUNT_THICKNESS_RANGE_M, "m")
    area = validate.positive("area_m2", area_m2, "m^2")
    if area < 4.0 * t * t:
        raise validate.fail("area_m2", area_m2, f"at least (2 t)^2 = {4 * t * t:g} m^2 (a taller block bends)")
    return shore_a_modulus(shore_a) / 3.0 * area / t


def damping_coefficient(stiffness_n_m: float, mass_kg: float, damping_ratio: float) -> float:
    """Viscous damping of an oscillator of a given damping ratio, N s/m: c = 2 zeta sqrt(k m).

    Parameters
    ----------
    stiffness_n_m : float
        k, N/m (> 0).
    mass_kg : float
        The mass it carries (the reduced mass of a free pair), kg (> 0).
    damping_ratio : float
        zeta (:data:`DAMPING_RATIO_RANGE`).

    Returns
    -------
    float
        c, N s/m.

    Examples
    --------
    >>> round(damping_coefficient(4e4, 0.5, 0.1), 3)
    28.284
    """
    k = validate.positive("stiffness_n_m", stiffness_n_m, "N/m")
    m = validate.positive("mass_kg", mass_kg, "kg")
    zeta = _ratio("damping_ratio", damping_ratio, DAMPING_RATIO_RANGE)
    return 2.0 * zeta * math.sqrt(k * m)


def base_transmissibility(freqs_hz, mass_kg: float, stiffness_n_m: float, damping_n_s_m: float) -> np.ndarray:
    """Transmissibility of a base-excited isolator: (k + j w c) / (k - w^2 m + j w c).

    The handle's motion over the housing's, the housing held to a prescribed motion.

    Parameters
    ----------
    freqs_hz : array_like
        Frequencies, Hz.
    mass_kg, stiffness_n_m, damping_n_s_m : float
        m (kg), k (N/m), c (N s/m).

    Returns
    -------
    ndarray, complex
        T at each frequency.

    Examples
    --------
    >>> t = base_transmissibility([0.0, 1e3], 0.5, 2e4, 0.0)
    >>> float(t[0].real), bool(abs(t[1]) < 0.01)
    (1.0, True)
    """
    w = 2.0 * np.pi * np.asarray(freqs_hz, dtype=float)
    num = float(stiffness_n_m) + 1j * w * float(damping_n_s_m)
    return num / (num - w * w * float(mass_kg))


def free_isolation(
    freqs_hz, housing_mass_kg: float, handle_mass_kg: float, stiffness_n_m: float, damping_n_s_m: float
) -> np.ndarray:
    """Isolation of a handle on a free housing: its motion isolated over its motion bolted rigid.

    A force on the free housing M moves a rigidly bolted handle with the pair,
    -F / ((M + m) w^2); on the isolator the handle moves by F (k + j w c) / D with
    D = -w^2 ((M + m)(k + j w c) - w^2 M m). The ratio is
    (M + m)(k + j w c) / ((M + m)(k + j w c) - w^2 M m): the base transmissibility of the
    reduced mass M m / (M + m).

    Parameters
    ----------
    freqs_hz : array_like
        Frequencies, Hz.
    housing_mass_kg, handle_mass_kg : float
        M and m, kg.
    stiffness_n_m, damping_n_s_m : float
        k (N/m), c (N s/m).

    Returns
    -------
    ndarray, complex
        The ratio at each frequency.
    """
    big, m = float(housing_mass_kg), float(handle_mass_kg)
    return base_transmissibility(freqs_hz, big * m / (big + m), stiffness_n_m, damping_n_s_m)


@dataclass(frozen=True)
class Isolator:
    """A mass on a spring to a base, as added by :func:`add_handle_isolator` or :func:`add_leg_mode`.

    Attributes
    ----------
    body, joint, tendon : str
        The carried mass's body, its slide joint, and the spring-damper tendon
        u_joint - sum(coef q_base).
    mass_kg, stiffness_n_m, damping_n_s_m : float
        m, k, c.
    """

    body: str
    joint: str
    tendon: str
    mass_kg: float
    stiffness_n_m: float
    damping_n_s_m: float

    @property
    def frequency_hz(self) -> float:
        """sqrt(k / m) / (2 pi), Hz: on a base held still."""
        return math.sqrt(self.stiffness_n_m / self.mass_kg) / (2.0 * math.pi)


def add_mount(
    spec: mujoco.MjSpec, name: str, terms: dict[str, float], stiffness_n_m: float, damping_n_s_m: float
) -> str:
    """Add a bonded linear spring-damper between linear combinations of coordinates.

    A fixed tendon ``name`` of length sum(coef q) over ``terms`` (the mount's deflection:
    the handle's side with +, the housing's with -), rest length 0, stiffness k and
    damping c: the force -k s - c s' acts along every term. It is what
    :func:`add_handle_isolator` and :func:`add_leg_mode` use; on its own it mounts a
    handle that has several joints (one mount per direction).

    Parameters
    ----------
    spec : mujoco.MjSpec
        The specification to extend.
    name : str
        The tendon's name.
    terms : dict
        Joint name -> coefficient (at least one).
    stiffness_n_m : float
        k, N/m (>= 0; the ranges belong to the element that calls it).
    damping_n_s_m : float
        c, N s/m (>= 0).

    Returns
    -------
    str
        The tendon's name.

    Raises
    ------
    HavSimError
        On an empty ``terms``, a joint the specification lacks, a bad name or a negative value.
    """
    name = validate.name("name", name)
    k = validate.nonnegative("stiffness_n_m", stiffness_n_m, "N/m")
    c = validate.nonnegative("damping_n_s_m", damping_n_s_m, "N s/m")
    if not terms:
        raise validate.fail("terms", terms, "a deflection {joint: coefficient} with at least one joint")
    for joint in terms:
        if spec.joint(joint) is None:
            raise validate.fail("terms", joint, "joints of the specification")
    tendon = spec.add_tendon(name=name, stiffness=[k, 0.0, 0.0], damping=[c, 0.0, 0.0])
    tendon.springlength = [0.0, 0.0]
    for joint, coef in terms.items():
        tendon.wrap_joint(joint, float(coef))
    return name


def _mass_on_spring(spec, name, mass, k, c, base_terms, parent, axis, pos) -> Isolator:
    """A body of mass ``mass`` on a slide joint, tied to ``base_terms`` by a spring-damper tendon."""
    name = validate.name("name", name)
    for joint in base_terms:
        if spec.joint(joint) is None:
            raise validate.fail("base_terms", joint, "joints of the specification")
    body = _new_body_parent(spec, parent, name)
    direction, origin = _vector("axis", axis, True), _vector("pos", pos, False)
    child = body.add_body(name=name, pos=origin)
    # a point mass: the inertia only makes the body valid (it moves on a slide joint)
    child.mass, child.inertia, child.explicitinertial = mass, [mass * 1e-6] * 3, True
    child.add_joint(name=f"{name}_u", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=direction)
    terms = {f"{name}_u": 1.0} | {joint: -float(coef) for joint, coef in base_terms.items()}
    return Isolator(name, f"{name}_u", add_mount(spec, f"{name}_mount", terms, k, c), mass, k, c)


def add_handle_isolator(
    spec: mujoco.MjSpec,
    name: str,
    handle_mass_kg: float,
    stiffness_n_m: float,
    damping_ratio: float,
    housing_terms: dict[str, float],
    parent: str = "world",
    axis=(1.0, 0.0, 0.0),
    pos=(0.0, 0.0, 0.0),
    housing_mass_kg: float | None = None,
) -> Isolator:
    """Add a handle on a named isolator (a spring or elastomer mount) to a specification.

    The handle is a body ``name`` of ``handle_mass_kg`` on a slide joint ``{name}_u`` along
    ``axis`` (in ``parent``'s frame); the fixed tendon ``{name}_mount`` = u_handle -
    sum(coef q) over ``housing_terms`` carries the mount's stiffness and damping, rest length
    0: the mount is relaxed at qpos = 0 and acts in tension and compression (bonded). The
    housing's motion along the mount's axis is ``housing_terms``: its slide joint ``{x: 1}``,
    or an attachment point (:meth:`hav_sim.engine.housing.PlanarHousing.attachment_terms`);
    empty, the handle is mounted on ``parent``: with ``parent`` the housing's body, the
    slide is the mount's own deflection and the handle rides on the housing's rigid motion,
    pitch included (no housing modes reach it then).

    Parameters
    ----------
    spec : mujoco.MjSpec
        The specification to extend.
    name : str
        The handle's name (letters, digits, ``._+-``).
    handle_mass_kg : float
        m, kg (:data:`HANDLE_MASS_RANGE_KG`).
    stiffness_n_m : float
        k, N/m (:data:`ISOLATOR_STIFFNESS_RANGE_N_M`; :func:`isolator_stiffness`,
        :func:`coil_spring_stiffness`, :func:`shear_mount_stiffness`).
    damping_ratio : float
        zeta (:data:`DAMPING_RATIO_RANGE`): c = 2 zeta sqrt(k mu), mu the handle's mass, or
        the reduced mass if ``housing_mass_kg`` is given.
    housing_terms : dict
        Joint name -> coefficient of the housing's motion at the mount.
    parent : str, optional
        The body the handle's slide joint lives in (default the world).
    axis : sequence of 3 float, optional
        The mount's axis in ``parent``'s frame.
    pos : sequence of 3 float, optional
        The handle's position in ``parent``'s frame, m.
    housing_mass_kg : float, optional
        M, kg, for the damping of the free pair.

    Returns
    -------
    Isolator
        Its names and m, k, c.

    Raises
    ------
    HavSimError
        On a value out of range, a joint or parent the specification lacks, or a name in use.
    """
    m = _in_range("handle_mass_kg", handle_mass_kg, HANDLE_MASS_RANGE_KG, "kg")
    k = _in_range("stiffness_n_m", stiffness_n_m, ISOLATOR_STIFFNESS_RANGE_N_M, "N/m")
    mu = (
        m if housing_mass_kg is None else m * (big := validate.positive("housing_mass_kg", housing_mass_kg)) / (big + m)
    )
    c = damping_coefficient(k, mu, damping_ratio)
    return _mass_on_spring(spec, name, m, k, c, dict(housing_terms), parent, axis, pos)


@dataclass(frozen=True)
class HandleLeg:
    """A handle leg in bending: a rectangular beam carrying the grip bar's mass at its end.

    Attributes
    ----------
    length_m : float
        Free length L from the housing (or the isolated frame) to the grip, m
        (:data:`LEG_LENGTH_RANGE_M`).
    width_m, depth_m : float
        The section, m (:data:`LEG_SECTION_RANGE_M`); ``depth_m`` lies in the plane of
        bending, and L / depth >= :data:`LEG_MIN_SLENDERNESS`.
    bar_mass_kg : float
        The grip bar's mass this leg carries, kg (:data:`BAR_MASS_RANGE_KG`).
    material : str
        A key of :data:`LEG_MATERIALS` (``"pa6_gf30"`` or ``"aluminium"``), or ``"custom"``
        with ``youngs_modulus_pa`` and ``density_kg_m3``.
    ends : str
        ``"cantilever"`` (the grip turns freely: 3 E I / L^3) or ``"guided"`` (the bar holds
        the leg's end square, as a stiff D-handle bar between two legs does: 12 E I / L^3).
    youngs_modulus_pa, density_kg_m3 : float or None
        For ``material="custom"`` (:data:`LEG_MODULUS_RANGE_PA`, :data:`LEG_DENSITY_RANGE_KG_M3`).

    Raises
    ------
    HavSimError
        On a value out of range, an unknown material or end condition, or a stubby leg.

    Examples
    --------
    >>> leg = HandleLeg(0.08, 0.02, 0.012, 0.15)  # 80 mm of 20 x 12 mm PA6-GF30
    >>> round(leg.stiffness_n_m), round(leg.frequency_hz)
    (118125, 138)
    """

    length_m: float
    width_m: float
    depth_m: float
    bar_mass_kg: float
    material: str = "pa6_gf30"
    ends: str = "cantilever"
    youngs_modulus_pa: float | None = None
    density_kg_m3: float | None = None

    def __post_init__(self) -> None:
        length = _in_range("length_m", self.length_m, LEG_LENGTH_RANGE_M, "m")
        _in_range("width_m", self.width_m, LEG_SECTION_RANGE_M, "m")
        depth = _in_range("depth_m", self.depth_m, LEG_SECTION_RANGE_M, "m")
        _in_range("bar_mass_kg", self.bar_mass_kg, BAR_MASS_RANGE_KG, "kg")
        if self.ends not in LEG_ENDS:
            raise validate.fail("ends", self.ends, " or ".join(LEG_ENDS))
        if length < LEG_MIN_SLENDERNESS * depth:
            raise validate.fail("length_m", self.length_m, f">= {LEG_MIN_SLENDERNESS:g} x depth_m (shear would matter)")
        if self.material == "custom":
            _in_range("youngs_modulus_pa", self.youngs_modulus_pa, LEG_MODULUS_RANGE_PA, "Pa")
            _in_range("density_kg_m3", self.density_kg_m3, LEG_DENSITY_RANGE_KG_M3, "kg/m^3")
        elif self.material not in LEG_MATERIALS:
            raise validate.fail("material", self.material, " or ".join([*LEG_MATERIALS, "custom"]))
        elif self.youngs_modulus_pa is not None or self.density_kg_m3 is not None:
            raise validate.fail("material", self.material, "'custom' when youngs_modulus_pa or density_kg_m3 is given")

    @property
    def modulus_pa(self) -> float:
        """E, Pa."""
        return float(self.youngs_modulus_pa if self.material == "custom" else LEG_MATERIALS[self.material][0])

    @property
    def density(self) -> float:
        """rho, kg/m^3."""
        return float(self.density_kg_m3 if self.material == "custom" else LEG_MATERIALS[self.material][1])

    @property
    def second_moment_m4(self) -> float:
        """I = b h^3 / 12, m^4 (h the depth, in the plane of bending)."""
        return self.width_m * self.depth_m**3 / 12.0

    @property
    def leg_mass_kg(self) -> float:
        """The leg's own mass rho b h L, kg."""
        return self.density * self.width_m * self.depth_m * self.length_m

    @property
    def stiffness_n_m(self) -> float:
        """The end stiffness, 3 E I / L^3 (cantilever) or 12 E I / L^3 (guided), N/m."""
        return LEG_ENDS[self.ends][0] * self.modulus_pa * self.second_moment_m4 / self.length_m**3

    @property
    def modal_mass_kg(self) -> float:
        """The bar's mass plus the leg's Rayleigh share (33/140 or 13/35 of it), kg."""
        return self.bar_mass_kg + LEG_ENDS[self.ends][1] * self.leg_mass_kg

    @property
    def root_mass_kg(self) -> float:
        """The leg's mass not in the mode, kg: to be added to the body the leg stands on."""
        return self.leg_mass_kg * (1.0 - LEG_ENDS[self.ends][1])

    @property
    def frequency_hz(self) -> float:
        """The leg mode's frequency on a base held still, sqrt(k / m_modal) / (2 pi), Hz."""
        return math.sqrt(self.stiffness_n_m / self.modal_mass_kg) / (2.0 * math.pi)


def add_leg_mode(
    spec: mujoco.MjSpec,
    name: str,
    leg: HandleLeg,
    base_terms: dict[str, float],
    damping_ratio: float = 0.02,
    parent: str = "world",
    axis=(1.0, 0.0, 0.0),
    pos=(0.0, 0.0, 0.0),
) -> Isolator:
    """Add a handle leg's bending mode: the grip on the leg's end stiffness, one modal coordinate.

    A body ``name`` of the leg's modal mass (:attr:`HandleLeg.modal_mass_kg`) on a slide
    joint ``{name}_u`` along ``axis`` (the grip's motion in bending), tied to the leg's root
    (``base_terms``: the handle frame's or the housing's motion along ``axis``) by the
    tendon ``{name}_mount`` of the leg's end stiffness and the modal damping. The rest of the
    leg's mass, :attr:`HandleLeg.root_mass_kg`, belongs to the body at the root.

    Parameters
    ----------
    spec : mujoco.MjSpec
        The specification to extend.
    name : str
        The grip's name.
    leg : HandleLeg
        The leg.
    base_terms : dict
        Joint name -> coefficient of the root's motion along ``axis`` (empty: on the world).
    damping_ratio : float, optional
        Modal damping ratio (default 0.02; :data:`LEG_DAMPING_RATIO_RANGE`).
    parent : str, optional
        The body the grip's slide joint lives in (default the world).
    axis, pos : sequence of 3 float, optional
        The bending direction and the grip's position in ``parent``'s frame.

    Returns
    -------
    Isolator
        The grip's names and its modal mass, stiffness and damping.

    Raises
    ------
    HavSimError
        On a bad leg, damping ratio, joint, parent or name.
    """
    if not isinstance(leg, HandleLeg):
        raise validate.fail("leg", leg, "a HandleLeg")
    zeta = _ratio("damping_ratio", damping_ratio, LEG_DAMPING_RATIO_RANGE)
    m, k = leg.modal_mass_kg, leg.stiffness_n_m
    return _mass_on_spring(spec, name, m, k, 2.0 * zeta * math.sqrt(k * m), dict(base_terms), parent, axis, pos)
