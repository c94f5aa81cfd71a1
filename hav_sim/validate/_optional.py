"""Optional libraries: imported where they are needed, or one line naming the extra that brings them.

The core install (``pip install hav-sim``) runs the shaker, the analysis, identification
and the free-running tool. Dask and the file readers are extras, so that a user who never
reads a TDMS file or starts a Dask cluster does not install them; the few functions that
need one import it through :func:`optional`, never at module level
(``tests/project/test_extras.py`` holds both).
"""

from __future__ import annotations

import importlib
from types import ModuleType

from hav_sim.errors import HavSimError

#: Module -> (the package pip installs, the hav-sim extra that brings it); the extras are
#: declared in pyproject.toml, ``[all]`` holds every one.
OPTIONAL_MODULES = {
    "soundfile": ("soundfile", "io"),
    "nptdms": ("npTDMS", "io"),
    "pyuff": ("pyuff", "io"),
    "dask": ("dask[distributed]", "dask"),
    "distributed": ("dask[distributed]", "dask"),
    # results as tables (to_dataframe, to_xarray) and state space for python-control (to_control)
    "pandas": ("pandas", "data"),
    "xarray": ("xarray", "data"),
    "control": ("control", "control"),
    # hav-sim run --live (hav_sim.io.live)
    "foxglove": ("foxglove-sdk", "live"),
}


def optional(module: str, what: str) -> ModuleType:
    """Import an optional library, or say in one line which extra installs it.

    Parameters
    ----------
    module : str
        The module to import, a key of :data:`OPTIONAL_MODULES` (``"nptdms"``).
    what : str
        What needs it, beginning with the field the user set (``"path: reading rec.tdms"``,
        ``"--executor dask"``).

    Returns
    -------
    ModuleType
        The imported module.

    Raises
    ------
    HavSimError
        ``"<what> needs the optional package <package>: pip install 'hav-sim[<extra>]'"``
        when the module (or a library it needs) cannot be imported.

    Examples
    --------
    >>> optional("pyuff", "targets t.uff: reading UFF").__name__
    'pyuff'
    """
    package, extra = OPTIONAL_MODULES[module]
    try:
        return importlib.import_module(module)
    except ImportError:
        # a missing module and a missing dependency of it are fixed by the same install
        raise HavSimError(f"{what} needs the optional package {package}: pip install 'hav-sim[{extra}]'") from None
