"""The one time-domain engine: every assembly is stepped here.

A prescribed base motion (handle- or fixture-driven), a free-running tool with its
compiled force elements (:mod:`hav_sim.engine.coupled`), and both at once are configurations of
one stepped model (:func:`prepare`), one stepper (:class:`Stepper`, ``mujoco.rollout`` in
C, block by block) and one run loop (:func:`run`) with one set of channels. The tool's
forces and ledger run inside MuJoCo as compiled callbacks; nothing here runs Python per
step.

How the drive is made exact
---------------------------
The driven coordinate b (``grip_z`` for a handle-driven run, ``fixture_z`` for a
fixture-driven one) is removed from the model that MuJoCo steps: its joint is deleted
and every tendon term on it is dropped. The free coordinates q are stepped in absolute
coordinates, except the slides a model lists in ``hav:moving_frame`` (the handle body
and cap on their stiff force-sensor links), which are stepped relative to the drive:
q = q_rel + e z_b with e = 1 for those. The stepped coordinates then obey exactly

    M q_rel'' + C q_rel' + K q_rel = -M e a_b - (C e + C_fb) v_b - (K e + K_fb) z_b,

with M, C, K and the coupling column read from the compiled full model (the driven
body carries no other body, M_fb = 0, checked; the pelvis stays grounded to the earth).
Why two kinds of coordinates: under a force held over each step, a coordinate tied to
the drive by a 5e7 N/m link would feel a staircase of k_h z_b forces whose ripple its
1.3 kHz mode answers (an error growing as h^3 k_h^2); in the moving frame that link
sees only the smooth inertial load. Conversely a distal segment that barely moves at
high frequency is best computed directly, not as the small difference q_rel + z_b.
The driven point's motion is the prescribed one by construction. Several driven
coordinates (a tri-axial handle: ``grip_x``, ``grip_y``, ``grip_z``, one excitation
each) are the same with b, e and the coupling terms one column per driven coordinate:
the force is the sum of the columns, each weighted by its coordinate's motion.

How the force enters a step (:func:`hold`): each coordinate carries an actuator with
integrator dynamics whose activation is its base-motion force and whose control is the
force's slope over the step. Under RK4 the force then varies linearly within each step
(a first-order hold through the knots f(t_k)) instead of being held constant; the Euler
family uses the activation at the start of the step, so there the knots sit at the step
midpoints t_k + h/2 (a zero-order hold). Either hold passes a sinusoid of frequency f
with the gain sinc(f h)^2 (first order) or sinc(f h) (zero order) and no phase shift;
since every excitation is a sum of sinusoids, the knots are taken from the excitation
with each phasor divided by that gain, so the hold passes every line exactly. What
remains are the hold's images at m/h +- f, which the output sampling folds back onto f:
about (f h)^2 relative for the first-order hold against (f h) for the zero-order one
(the accuracy table of ``tools/bench.py`` measures it). Steps run in C through
``mujoco.rollout``, one block at a time, on a model without sensors (the bare
simulation). At the output samples only, MuJoCo evaluates the sensors on a copy of the
model that has them, from the stepped state and the exact applied force at t_k (a
batched one-step rollout whose sensors are computed before its step), so logging costs
a small fraction of the stepping.

The timestep is decided once, by :func:`choose_timestep` (the rules ``"auto"`` applies,
the stability limit, the output grid and the run's size), and the output grid travels as
one value, :class:`OutputGrid`, from the runner to the run loop and the log writer.

Channels (all SI; see :func:`channel_groups`): the prescribed drive motion,
accelerations at every declared output site and at the driving point, interface and
link forces, each damper's relative velocity and dissipated power, and an energy
ledger (input power, dissipation, stored energy, cumulative residual).
"""

from __future__ import annotations

from hav_sim.engine._channels import Ledger, channel_groups, logged_dampers
from hav_sim.engine._drive import hold, motion_on_grid, per_drive
from hav_sim.engine._grid import OutputGrid
from hav_sim.engine._prepare import prepare
from hav_sim.engine._stepped import INTEGRATORS, DrivenModel, ToolPoint
from hav_sim.engine._stepper import Block, Stepper, run
from hav_sim.engine._timestep import (
    ACCURACY_HZ,
    ACCURACY_TOL,
    CONTACT_STEPS,
    GIVEN_RULE,
    Timestep,
    auto_timestep,
    check_run_size,
    choose_timestep,
    set_timestep,
    stability_limit,
    tool_timestep,
)

__all__ = [
    "ACCURACY_HZ",
    "ACCURACY_TOL",
    "CONTACT_STEPS",
    "GIVEN_RULE",
    "INTEGRATORS",
    "Block",
    "DrivenModel",
    "Ledger",
    "OutputGrid",
    "Stepper",
    "Timestep",
    "ToolPoint",
    "auto_timestep",
    "channel_groups",
    "check_run_size",
    "choose_timestep",
    "hold",
    "logged_dampers",
    "motion_on_grid",
    "per_drive",
    "prepare",
    "run",
    "set_timestep",
    "stability_limit",
    "tool_timestep",
]
