"""hav-sim: multibody time- and frequency-domain simulation of the human hand-arm system.

Python API (:mod:`hav_sim.api`): ``import hav_sim as hs``, then :func:`hs.load_model`,
:func:`hs.run`, :func:`hs.read_log`, :func:`hs.analyze`, :func:`hs.exposure`,
:func:`hs.validate_model`, :func:`hs.identify`, :func:`hs.sensitivity` and :func:`hs.sweep`
(``dir(hs)`` lists them, and ``hs.__all__``). Two of them are not named after their
commands (``hav-sim validate``, ``hav-sim fit``) because ``hav_sim.validate`` and
``hav_sim.fit`` are subpackages: importing one sets the attribute of its name here, which
would replace a function of that name (``hav_sim.runner``, not ``run``, for ``hs.run``).

Data flow: scenario -> assembled model -> excitation -> simulation -> log -> analysis ->
report. The subpackages are its rooms, lowest first (``[tool.hav_sim] layers`` in
``pyproject.toml``; ``tests/project/test_hygiene.py`` keeps every import going down):

- :mod:`hav_sim.errors`, :mod:`hav_sim.validate`, :mod:`hav_sim.progress`: the one error type, the
  one validation layer, the progress reports of long work
- :mod:`hav_sim.io`: channels, TOML files, safe outputs, MCAP logs
- :mod:`hav_sim.spectral`: ISO 5349-1 weighting, spectral estimates
- :mod:`hav_sim.model`: MJCF registry, ``hav:`` annotations, parameter sets, assembly, linearization
- :mod:`hav_sim.scenario`: scenario files
- :mod:`hav_sim.frequency`: biodynamic responses, VPA, sensitivity, the handle on the fixture
- :mod:`hav_sim.fit`: identification of hand-arm parameters and handle spectra; ISO 10068
- :mod:`hav_sim.excitation`: phasors, signals, percussion trajectories, tri-axial excitation
- :mod:`hav_sim.engine`: the one time-domain engine, the tool elements and their kernel
- :mod:`hav_sim.runner`: the runner, scenario -> MCAP log
- :mod:`hav_sim.analysis`: log -> results, figures, report
- :mod:`hav_sim.studies`: parameter sweeps and the tool calibration
- :mod:`hav_sim.api`, :mod:`hav_sim.cli`: the Python API and the ``hav-sim`` command
"""

__version__ = "0.1.0"

from hav_sim.errors import HavSimError  # noqa: E402

#: The API's public names, loaded on first use (:mod:`hav_sim.api`); none is a subpackage's name.
_API = (
    "FRF",
    "Log",
    "Matrices",
    "Model",
    "Modes",
    "Result",
    "StateSpace",
    "analyze",
    "exposure",
    "glove_test",
    "gloves",
    "identify",
    "load_model",
    "population",
    "read_log",
    "run",
    "sensitivity",
    "sweep",
    "validate_model",
)

__all__ = ["HavSimError", "__version__", *_API]


def __getattr__(name: str):
    # The API pulls in MuJoCo and SciPy; load it on first use so that `import hav_sim`
    # (and the light CLI commands) stay quick and the low layers never import it.
    if name in _API:
        from hav_sim import api

        return getattr(api, name)
    raise AttributeError(f"module 'hav_sim' has no attribute {name!r}")


def __dir__() -> list[str]:
    # tab completion and dir(hs) see the lazy API names, not only what is loaded yet
    return sorted(set(globals()) | set(__all__))
