"""hav-sim: multibody time- and frequency-domain simulation of the human hand-arm system.

Python API (:mod:`hav_sim.api`): ``import hav_sim as hs``, then :func:`hs.load_model`,
:func:`hs.run`, :func:`hs.read_log` and :func:`hs.analyze`.

Data flow: scenario -> assembled model -> excitation -> simulation -> log -> analysis ->
report. The modules sit in layers; a module imports only from its own layer or lower
ones, and no two modules import each other (``tests/test_hygiene.py`` checks this list):

0. foundations: errors, channels, validate, outputs, files, conventions
1. base: handle, models, params, weighting, metrics, linear, modal
2. scenario: scenario
3. assembled model: assembly, biodynamics, vpa, fixture, sensitivity, identify, spectrum_id, iso_reference
4. excitation: phasors, percussion, excitation, triaxial
5. simulation: tool, coupled, _mjlayout, _kernel_cache, _tool_kernel, native, simulate
6. log: mcap_log, pipeline
7. analysis: analysis, tool_fit
8. report: report, plots, spectrum_plots
9. interface: api, sweep, cli
"""

__version__ = "0.1.0"

from hav_sim.errors import HavSimError  # noqa: E402

_API = ("Matrices", "Model", "analyze", "load_model", "read_log", "run")

__all__ = ["HavSimError", "__version__", *_API]


def __getattr__(name: str):
    # The API pulls in MuJoCo and SciPy; load it on first use so that `import hav_sim`
    # (and the light CLI commands) stay quick and the low layers never import it.
    if name in _API:
        from hav_sim import api

        return getattr(api, name)
    raise AttributeError(f"module 'hav_sim' has no attribute {name!r}")
