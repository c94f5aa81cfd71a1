"""Excitation: handle or fixture motion as phasors (random, multisine, sine, sweep,
records, percussion trajectories, tri-axial).

The public names of :mod:`hav_sim.excitation.signals` are available here.
"""

from hav_sim.excitation import signals
from hav_sim.excitation.phasors import KINDS, PERCUSSION_KINDS, Excitation  # noqa: F401 (the central type)
from hav_sim.excitation.signals import (  # noqa: F401 (the package's public surface)
    PHASES,
    RECORD_SUFFIXES,
    MIN_RECORD_SAMPLES,
    UNIFORM_TIME_RTOL,
    SWEEP_KEEP_FRACTION,
    random,
    psd_table,
    schroeder_phases,
    multisine,
    sine,
    sweep,
    from_samples,
    from_record,
    record_channels,
    CONFIG_KEYS,
    from_config,
)

# the signals' names are listed once, in hav_sim.excitation.signals.__all__
__all__ = (
    ["Excitation", "KINDS", "PERCUSSION_KINDS"] + signals.__all__ + ["percussion", "phasors", "signals", "triaxial"]
)
