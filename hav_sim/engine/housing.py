"""A planar housing: axial, transverse and pitch motion, the centre of mass off the bore axis,
and the housing's bending as free-free beam modes, in native MuJoCo.

An L-shaped hammer carries its motor below (or above) the bore: its centre of mass lies
30-60 mm off the bore axis (est.), so the blows' axial reaction at the bore both pushes the
housing (a = F / m) and pitches it (alpha = F e / I). :func:`add_planar_housing` builds that
rigid body in its plane of symmetry (the bore axis x, the transverse z towards the centre
of mass, pitch about y) and, optionally, its bending as a uniform free-free Euler-Bernoulli
beam of the housing's mass and length:

- **rigid**: a body at the centre of mass with slide joints along x and z and a hinge about
  y through the centre of mass, so that its mass matrix is diag(m, m, I);
- **flexible**: mode n as a unit-modal-mass coordinate q_n (a 1 kg body on a slide joint of
  stiffness w_n^2 and damping 2 zeta w_n, outside the housing's tree so that it adds no
  mass to the rigid body, weightless by gravity compensation), with the shape
  psi_n(s) = (cosh b s + cos b s - sigma_n (sinh b s + sin b s)) / sqrt(m),
  b = beta_n, s in [0, L] along the beam, beta_n L the roots of cos x cosh x = 1
  (4.730, 7.853, ...), sigma_n = (cosh - cos) / (sinh - sin) at the root (0.9825, ...),
  w_n = (beta_n L)^2 sqrt(E I / (m L^3));
- **attachment points** (:meth:`PlanarHousing.attachment_terms`, :func:`add_attachment`):
  the displacement of a point (x from the centre of mass along the bore, h off the neutral
  axis) as a fixed tendon whose coefficients are the rigid-body terms plus the mode-shape
  values. Transverse: w = z - x theta + sum psi_n(s) q_n; axial: u = x_joint + h theta -
  h sum psi_n'(s) q_n (plane sections stay plane). These are the motion to first order in
  the pitch angle, which is what a vibration model needs (theta of 1e-3 rad).

The bore axis lies at h = -e. Every parameter has a stated range; bad input is a one-line
:class:`~hav_sim.errors.HavSimError`. The checks: docs/explanation/handle-mount.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hav_sim import validate
from hav_sim.engine.rod import _in_range, _new_body_parent

__all__ = [
    "HOUSING_MASS_RANGE_KG",
    "GYRATION_RADIUS_RANGE_M",
    "COM_OFFSET_RANGE_M",
    "COM_OFFSET_ESTIMATE_M",
    "BEAM_LENGTH_RANGE_M",
    "BENDING_STIFFNESS_RANGE_N_M2",
    "MODES_RANGE",
    "MODAL_DAMPING_RANGE",
    "free_free_roots",
    "mode_shape",
    "tube_bending_stiffness",
    "PlanarHousing",
    "add_planar_housing",
    "add_attachment",
]

#: Housing mass, kg: 1 kg (a light rotary hammer's shell and motor) to 30 kg (a breaker's).
HOUSING_MASS_RANGE_KG = (1.0, 30.0)
#: Pitch radius of gyration sqrt(I / m), m: 20 mm (a compact block) to 0.3 m (a 1 m breaker);
#: a 0.4 m SDS-max housing as a uniform bar has L / sqrt(12) = 0.115 m.
GYRATION_RADIUS_RANGE_M = (0.02, 0.3)
#: Centre of mass off the bore axis, m: 0 (an in-line tool) to 0.1 m (beyond, the centre of
#: mass leaves the envelope of a 5-10 kg hammer, est.).
COM_OFFSET_RANGE_M = (0.0, 0.1)
#: The estimate for an L-shaped SDS-max hammer, motor below the bore, m (est.).
COM_OFFSET_ESTIMATE_M = (0.03, 0.06)
#: Beam length, m: 0.1 to 1.0 m (the housing's length along the bore).
BEAM_LENGTH_RANGE_M = (0.1, 1.0)
#: Bending stiffness E I of the housing's shell, N m^2: a thin polymer shell (5e2) to a thick
#: cast aluminium tube (5e5); an 80 mm aluminium tube of 3 mm wall has 3.8e4.
BENDING_STIFFNESS_RANGE_N_M2 = (5e2, 5e5)
#: Flexible modes kept: 0-6; above the sixth a housing is not an Euler-Bernoulli beam
#: (shear, its section's own modes, its joints), and those modes lie far above the band.
MODES_RANGE = (0, 6)
#: Modal damping ratio: 0 (checks) to 0.1; a die-cast housing with its bolted joints has
#: 0.005-0.05 (the range a fit may use).
MODAL_DAMPING_RANGE = (0.0, 0.1)


def free_free_roots(modes: int) -> tuple[np.ndarray, np.ndarray]:
    """beta_n L and sigma_n of a free-free Euler-Bernoulli beam's first ``modes`` flexible modes.

    The roots of cos x cosh x = 1 (Newton's method from (n + 1/2) pi, on the well-scaled
    cos x - 1 / cosh x), and sigma_n = (cosh x - cos x) / (sinh x - sin x).

    Parameters
    ----------
    modes : int
        How many, 1 to 6 (:data:`MODES_RANGE`).

    Returns
    -------
    (ndarray, ndarray)
        beta_n L and sigma_n.

    Raises
    ------
    HavSimError
        If ``modes`` is not an integer in range.

    Examples
    --------
    >>> bl, sigma = free_free_roots(2)
    >>> [round(float(v), 4) for v in bl], [round(float(v), 4) for v in sigma]
    ([4.73, 7.8532], [0.9825, 1.0008])
    """
    n = validate.count("modes", modes, 1, MODES_RANGE[1])
    x = (np.arange(1, n + 1) + 0.5) * math.pi
    for _ in range(30):
        x = x - (np.cos(x) - 1.0 / np.cosh(x)) / (-np.sin(x) + np.tanh(x) / np.cosh(x))
    return x, (np.cosh(x) - np.cos(x)) / (np.sinh(x) - np.sin(x))


def mode_shape(beta_l: float, sigma: float, s_over_l, slope: bool = False) -> np.ndarray:
    """The free-free mode shape phi(s) = cosh bs + cos bs - sigma (sinh bs + sin bs), or phi' L.

    Normalized so that the integral of phi^2 over the length is L (phi = 2 at a free end):
    divide by sqrt(m) for unit modal mass.

    Parameters
    ----------
    beta_l, sigma : float
        The mode's beta L and sigma (:func:`free_free_roots`).
    s_over_l : array_like
        Positions along the beam over its length, in [0, 1].
    slope : bool, optional
        True: the slope times L, d phi / d(s / L).

    Returns
    -------
    ndarray
        The shape (or slope) at each position.
    """
    x = float(beta_l) * np.asarray(s_over_l, dtype=float)
    if slope:
        return beta_l * (np.sinh(x) - np.sin(x) - sigma * (np.cosh(x) + np.cos(x)))
    return np.cosh(x) + np.cos(x) - sigma * (np.sinh(x) + np.sin(x))


def tube_bending_stiffness(outer_diameter_m: float, wall_m: float, youngs_modulus_pa: float = 70e9) -> float:
    """Bending stiffness E I of a round tube, N m^2: I = pi (D^4 - d^4) / 64.

    Parameters
    ----------
    outer_diameter_m : float
        D, m (> 0).
    wall_m : float
        Wall thickness, m, in (0, D / 2].
    youngs_modulus_pa : float, optional
        E, Pa (default aluminium, 70 GPa; > 0).

    Returns
    -------
    float
        E I, N m^2.

    Examples
    --------
    >>> round(tube_bending_stiffness(0.080, 0.003))
    37706
    """
    big = validate.positive("outer_diameter_m", outer_diameter_m, "m")
    wall = validate.positive("wall_m", wall_m, "m", big / 2.0)
    e = validate.positive("youngs_modulus_pa", youngs_modulus_pa, "Pa")
    return e * math.pi * (big**4 - (big - 2.0 * wall) ** 4) / 64.0


@dataclass(frozen=True)
class PlanarHousing:
    """A housing added by :func:`add_planar_housing`: its names and its rigid and modal data.

    Attributes
    ----------
    body : str
        The rigid body (its frame at the centre of mass: x along the bore, z towards the
        centre of mass from the bore axis).
    axial, transverse, pitch : str
        Its slide joints along x and z and its hinge about y through the centre of mass.
    mode_joints : tuple of str
        The unit-modal-mass coordinates q_n (empty for a rigid housing).
    mass_kg, pitch_inertia_kg_m2, com_offset_m : float
        m, I about the centre of mass, and e (the bore axis at h = -e).
    beam_length_m : float
        L of the beam the modes belong to (centred on the centre of mass); 0 when rigid.
    beta_l, sigma : tuple of float
        The modes' beta_n L and sigma_n.
    frequencies_hz : tuple of float
        The modes' natural frequencies.
    """

    body: str
    axial: str
    transverse: str
    pitch: str
    mode_joints: tuple[str, ...]
    mass_kg: float
    pitch_inertia_kg_m2: float
    com_offset_m: float
    beam_length_m: float
    beta_l: tuple[float, ...]
    sigma: tuple[float, ...]
    frequencies_hz: tuple[float, ...]

    @property
    def bore_height_m(self) -> float:
        """Height of the bore axis from the centre of mass, m: -e."""
        return -self.com_offset_m

    def attachment_terms(self, x_m: float, height_m: float, direction: str) -> dict[str, float]:
        """Coefficients of a point's displacement along x (``"axial"``) or z (``"transverse"``).

        Parameters
        ----------
        x_m : float
            The point's position along the bore from the centre of mass, m (within the
            beam, |x| <= L / 2, when the housing has modes).
        height_m : float
            Its height off the centre of mass's axis, m (the bore: :attr:`bore_height_m`).
        direction : str
            ``"axial"`` or ``"transverse"``.

        Returns
        -------
        dict
            Joint name -> coefficient: the rigid-body terms plus the mode-shape values.

        Raises
        ------
        HavSimError
            On a bad direction, or a point off the beam.

        Examples
        --------
        >>> import mujoco
        >>> spec = mujoco.MjSpec()
        >>> h = add_planar_housing(spec, "housing", 6.0, 6.0 * 0.1**2, 0.045)
        >>> h.attachment_terms(-0.15, h.bore_height_m, "axial")
        {'housing_x': 1.0, 'housing_pitch': -0.045}
        """
        x = validate.finite("x_m", x_m, "a position along the bore, m")
        h = validate.finite("height_m", height_m, "a height off the centre of mass, m")
        if direction not in ("axial", "transverse"):
            raise validate.fail("direction", direction, "'axial' or 'transverse'")
        half = self.beam_length_m / 2.0
        if self.mode_joints and abs(x) > half:
            raise validate.fail("x_m", x_m, f"within the beam, -{half:g} to {half:g} m")
        s = (x + half) / self.beam_length_m if self.mode_joints else 0.0
        scale = 1.0 / math.sqrt(self.mass_kg)
        if direction == "axial":
            terms = {self.axial: 1.0, self.pitch: h}
            shapes = [-h * scale * float(mode_shape(b, g, s, slope=True)) / self.beam_length_m for b, g in self._modes]
        else:
            terms = {self.transverse: 1.0, self.pitch: -x}
            shapes = [scale * float(mode_shape(b, g, s)) for b, g in self._modes]
        return terms | dict(zip(self.mode_joints, shapes))

    @property
    def _modes(self) -> list[tuple[float, float]]:
        return list(zip(self.beta_l, self.sigma))


def add_planar_housing(
    spec: mujoco.MjSpec,
    name: str,
    mass_kg: float,
    pitch_inertia_kg_m2: float,
    com_offset_m: float,
    parent: str = "world",
    pos=(0.0, 0.0, 0.0),
    beam_length_m: float | None = None,
    bending_stiffness_n_m2: float | None = None,
    modes: int = 0,
    modal_damping: float = 0.02,
) -> PlanarHousing:
    """Add a planar housing (axial, transverse, pitch), optionally with its bending modes.

    The body ``name`` sits at ``pos`` (its centre of mass) in ``parent``'s frame with slide
    joints ``{name}_x``, ``{name}_z`` and a hinge ``{name}_pitch`` about y through the
    centre of mass; the bore axis runs along x at z = -``com_offset_m``. With ``modes`` > 0
    each mode n is a body ``{name}_mode{n}`` of 1 kg in the world on a slide joint
    ``{name}_q{n}`` (stiffness w_n^2, damping 2 zeta w_n, gravity compensated); it moves
    nothing until an attachment tendon (:meth:`PlanarHousing.attachment_terms`) couples it.

    Parameters
    ----------
    spec : mujoco.MjSpec
        The specification to extend.
    name : str
        The housing's name.
    mass_kg : float
        m, kg (:data:`HOUSING_MASS_RANGE_KG`).
    pitch_inertia_kg_m2 : float
        I about the centre of mass, kg m^2: sqrt(I / m) within :data:`GYRATION_RADIUS_RANGE_M`.
    com_offset_m : float
        e, m (:data:`COM_OFFSET_RANGE_M`; SDS-max estimate :data:`COM_OFFSET_ESTIMATE_M`).
    parent : str, optional
        The body the housing moves in (default the world).
    pos : sequence of 3 float, optional
        The centre of mass in ``parent``'s frame, m.
    beam_length_m, bending_stiffness_n_m2 : float, optional
        L (:data:`BEAM_LENGTH_RANGE_M`) and E I (:data:`BENDING_STIFFNESS_RANGE_N_M2`) of
        the beam, needed when ``modes`` > 0 (:func:`tube_bending_stiffness`). The modes are
        those of a uniform beam of mass m; they are orthogonal to the rigid motion exactly
        when I = m L^2 / 12, an approximation otherwise.
    modes : int, optional
        Flexible modes kept (:data:`MODES_RANGE`, default 0: rigid).
    modal_damping : float, optional
        zeta of every mode (:data:`MODAL_DAMPING_RANGE`, default 0.02).

    Returns
    -------
    PlanarHousing
        Its names and data.

    Raises
    ------
    HavSimError
        On a value out of range, a missing beam, a parent the specification lacks, or a
        name in use.
    """
    name = validate.name("name", name)
    m = _in_range("mass_kg", mass_kg, HOUSING_MASS_RANGE_KG, "kg")
    inertia = validate.positive("pitch_inertia_kg_m2", pitch_inertia_kg_m2, "kg m^2")
    lo, hi = GYRATION_RADIUS_RANGE_M
    if not lo <= math.sqrt(inertia / m) <= hi:
        raise validate.fail("pitch_inertia_kg_m2", pitch_inertia_kg_m2, f"m r^2 with r = {lo:g}-{hi:g} m")
    e = _in_range("com_offset_m", com_offset_m, COM_OFFSET_RANGE_M, "m")
    n = validate.count("modes", modes, *MODES_RANGE)
    body = _new_body_parent(spec, parent, name)
    housing = body.add_body(name=name, pos=list(pos))
    # Only the pitch inertia (about y) is used by the planar joints; the other two make it valid.
    housing.mass, housing.inertia, housing.explicitinertial = m, [inertia, inertia, inertia], True
    for joint, kind, axis in (("x", "SLIDE", (1, 0, 0)), ("z", "SLIDE", (0, 0, 1)), ("pitch", "HINGE", (0, 1, 0))):
        housing.add_joint(name=f"{name}_{joint}", type=getattr(mujoco.mjtJoint, f"mjJNT_{kind}"), axis=list(axis))
    beam, bl, sigma, freqs = 0.0, (), (), ()
    if n:
        beam, bl, sigma, freqs = _add_modes(spec, name, m, n, beam_length_m, bending_stiffness_n_m2, modal_damping)
    joints = tuple(f"{name}_q{i + 1}" for i in range(n))
    return PlanarHousing(name, f"{name}_x", f"{name}_z", f"{name}_pitch", joints, m, inertia, e, beam, bl, sigma, freqs)


def _add_modes(spec, name, mass, n, length_m, stiffness_n_m2, damping):
    """The unit-modal-mass coordinates of the beam's first n flexible modes."""
    if length_m is None or stiffness_n_m2 is None:
        raise validate.fail("modes", n, "0, or beam_length_m and bending_stiffness_n_m2 with it")
    length = _in_range("beam_length_m", length_m, BEAM_LENGTH_RANGE_M, "m")
    ei = _in_range("bending_stiffness_n_m2", stiffness_n_m2, BENDING_STIFFNESS_RANGE_N_M2, "N m^2")
    zeta = _in_range("modal_damping", damping, MODAL_DAMPING_RANGE, "")
    bl, sigma = free_free_roots(n)
    omega = bl**2 * math.sqrt(ei / (mass * length**3))
    for i, w in enumerate(omega, start=1):
        node = spec.worldbody.add_body(name=f"{name}_mode{i}", gravcomp=1.0)
        node.mass, node.inertia, node.explicitinertial = 1.0, [1e-6] * 3, True
        node.add_joint(
            name=f"{name}_q{i}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0.0, 0.0, 1.0],
            stiffness=[float(w * w), 0.0, 0.0],
            damping=[float(2.0 * zeta * w), 0.0, 0.0],
        )
    as_tuple = lambda a: tuple(float(v) for v in a)  # noqa: E731
    return length, as_tuple(bl), as_tuple(sigma), as_tuple(omega / (2.0 * math.pi))


def add_attachment(spec: mujoco.MjSpec, housing: PlanarHousing, name: str, x_m: float, height_m: float, direction: str):
    """Add a point's displacement on the housing as a fixed tendon (no stiffness): to drive or read.

    A motor actuator on it applies a force along ``direction`` at the point; its length is
    the point's displacement (:meth:`PlanarHousing.attachment_terms`).

    Parameters
    ----------
    spec : mujoco.MjSpec
        The specification holding the housing.
    housing : PlanarHousing
        The housing.
    name : str
        The tendon's name.
    x_m, height_m : float
        The point, m, from the centre of mass (x along the bore, height off its axis).
    direction : str
        ``"axial"`` or ``"transverse"``.

    Returns
    -------
    str
        The tendon's name.

    Raises
    ------
    HavSimError
        On a bad name, point or direction.
    """
    name = validate.name("name", name)
    tendon = spec.add_tendon(name=name)
    for joint, coef in housing.attachment_terms(x_m, height_m, direction).items():
        tendon.wrap_joint(joint, float(coef))
    return name
