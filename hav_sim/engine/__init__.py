"""The one time-domain engine: stepping by ``mujoco.rollout``, sensors, the timestep
rules, the free-running tool and its compiled kernel.
"""

__all__ = [
    "coupled",
    "elastomer",
    "handle_mount",
    "housing",
    "native",
    "rod",
    "simulate",
    "tool",
]
