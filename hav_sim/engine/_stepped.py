"""The stepped model: what :func:`hav_sim.engine.simulate.prepare` builds and every rule reads.

A :class:`DrivenModel` holds the free coordinates as their own MjModel with the coupling
of each driven coordinate, the tendons, sites and bodies the channels need, and a
free-running tool's elements. :class:`ToolPoint` is a tool's operating point.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from hav_sim import scenario, validate
from hav_sim.engine import coupled
from hav_sim.model import linear
from hav_sim.model.assembly import Assembly

#: The scenario's integrator names (scenario.INTEGRATORS, the one list) -> MuJoCo's enum.
INTEGRATORS = {name: getattr(mujoco.mjtIntegrator, f"mjINT_{name.upper()}") for name in scenario.INTEGRATORS}


@dataclass
class DrivenModel:
    """An assembly prepared for stepping: the free coordinates as their own MjModel.

    Attributes
    ----------
    assembly : Assembly
        The full assembly (driven coordinate included).
    model : mujoco.MjModel
        Free coordinates only, with the force actuators and the sensors (frame
        accelerations and velocities, tendon lengths and velocities); integrator and
        timestep set. This is what is stepped.
    integrator : str
        One of :data:`INTEGRATORS`.
    grip_site : str or None
        Site of the gripped surface: the first driving point, else a site on ``grip``.
    coupling_z, coupling_v, coupling_a : ndarray, shape (nv, nd)
        Generalized force per unit displacement, velocity and acceleration of each of
        the nd driven coordinates (K e + K_fb, C e + C_fb, M e) in the stepped model's
        coordinate order (nd = 0 for a free-running tool).
    frame : ndarray, shape (nv, nd)
        e: 1 where a coordinate rides with a driven coordinate's moving frame, 0 otherwise.
    actuator_dof : ndarray of int, shape (nv,)
        The coordinate that each force actuator of ``model`` drives.
    drive_axes : tuple of str
        The basicentric axis (``"x"``, ``"y"``, ``"z"``) of each driven coordinate, in
        ``lin.drives`` order; ``("z",)`` for a free-running tool (its handle's own motion
        stands where the drive's would). They name the drive channels.
    """

    assembly: Assembly
    model: mujoco.MjModel
    integrator: str
    grip_site: str | None
    coupling_z: np.ndarray
    coupling_v: np.ndarray
    coupling_a: np.ndarray
    frame: np.ndarray
    lin: linear.LinearModel
    mass: np.ndarray
    actuator_dof: np.ndarray  # the coordinate each force actuator drives
    tendons: list[dict] = field(default_factory=list)
    sites: dict[str, dict] = field(default_factory=dict)
    outputs: dict[str, tuple[str, np.ndarray]] = field(default_factory=dict)
    bodies: list[dict] = field(default_factory=list)
    tool: coupled.ToolSetup | None = None  # the tool's elements, when a free-running tool is stepped
    drive_axes: tuple[str, ...] = ("z",)
    #: contact -> ((axis, handle dof of the full model), ...) of the handle slides its tendons load
    contact_axes: dict[str, tuple[tuple[str, int], ...]] = field(default_factory=dict)

    @property
    def timestep(self) -> float:
        """The stepped model's timestep, s (set by :func:`hav_sim.engine.simulate.choose_timestep`)."""
        return float(self.model.opt.timestep)

    def forcing(self, z: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Generalized force of the base motion on the free coordinates.

        Parameters
        ----------
        z, v, a : ndarray, shape (n, nd)
            Displacement, velocity and acceleration of each driven coordinate.

        Returns
        -------
        ndarray, shape (n, nv)
            The force on each stepped coordinate, at each of the n instants.
        """
        return -(z @ self.coupling_z.T + v @ self.coupling_v.T + a @ self.coupling_a.T)


def _name(model, obj, i) -> str:
    """The name of MuJoCo object ``i`` of type ``obj``."""
    return mujoco.mj_id2name(model, obj, i)


@dataclass(frozen=True)
class ToolPoint:
    """The operating point of a free-running tool: crank speed and the operator's push.

    Parameters
    ----------
    blows_per_min : float
        Crank speed, blows (revolutions) per minute.
    push_n : float
        The operator's feed force, N.

    Raises
    ------
    HavSimError
        If the push is outside the hand's push range.
    """

    blows_per_min: float
    push_n: float

    def __post_init__(self) -> None:
        # The operator's feed force has the hand's push range (a push of 1e308 N overflows the preload).
        validate.hand_force("tool.push_n", self.push_n, "push_n")
