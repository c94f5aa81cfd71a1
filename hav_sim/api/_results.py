"""What the API's results look like in a notebook: a short ``repr``, an HTML table, ``to_dict()``,
``to_dataframe()`` and ``to_xarray()``.

The results stay what they were (a dict, a list, a dataclass): these classes only add how
they show themselves, so that printing a result of :func:`hav_sim.analyze` gives a few
lines instead of every spectrum (some 100,000 characters for a 2 s run), and how they turn
into labelled tables (:mod:`hav_sim.api._tables`; pandas and xarray are the ``[data]`` extra).
"""

from __future__ import annotations

import functools
import html
import warnings
from collections.abc import Callable
from dataclasses import fields, is_dataclass
from typing import Any

import numpy as np

from hav_sim.api import _tables
from hav_sim.api._frf import FRF
from hav_sim.io import mcap_log

#: The longest ``repr`` a result may have: a notebook cell shows it without scrolling.
MAX_REPR_CHARS = 2000


def caller_warnings(func: Callable) -> Callable:
    """``func`` with the warnings raised inside it issued again at its caller's line.

    A warning's ``stacklevel`` counts frames from where it is raised, deep in the layers; an
    API call should point at the notebook cell or script line that made it. The warnings are
    caught while ``func`` runs and issued again, each once, with ``stacklevel=2`` (the caller
    of the wrapper); the caller's filters then apply to them as usual. An API function called by
    another passes its warnings on to that one, which passes them to its caller.

    Parameters
    ----------
    func : callable
        An API function or method.

    Returns
    -------
    callable
        The function, with the same name, signature and docstring.
    """

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        caught: list = []
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                return func(*args, **kwargs)
        finally:
            for w in caught:
                warnings.warn(w.message, stacklevel=2)

    return wrapper


def plain(value: Any) -> Any:
    """``value`` as plain Python data: dicts, lists, floats, ints, str, bool, None (and complex).

    Parameters
    ----------
    value : object
        A result or any part of one.

    Returns
    -------
    object
        Dicts (any subclass) become plain dicts, tuples and ndarrays lists, numpy scalars Python
        numbers, an :class:`~hav_sim.api._frf.FRF` its ``magnitude`` and ``phase_deg`` lists (as
        the CLI's JSON); real-valued results are then what :func:`json.dumps` writes.

    Examples
    --------
    >>> plain({"a": np.array([1.0, 2.0]), "b": (np.float64(3.0), "x")})
    {'a': [1.0, 2.0], 'b': [3.0, 'x']}
    """
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, FRF):
        return value.to_dict()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in fields(value)}
    return value


def _rows_html(title: str, rows: list[tuple[str, str]]) -> str:
    cells = "".join(
        f"<tr><th style='text-align:left'>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in rows
    )
    return f"<table><caption>{html.escape(title)}</caption>{cells}</table>"


def _shape(value: Any) -> str:
    """How big a value is, in words: ``125 values`` for an array, ``4 entries`` for a dict."""
    if isinstance(value, np.ndarray):
        return f"{value.size} values" if value.ndim == 1 else f"array {value.shape}"
    if isinstance(value, dict):
        return f"{len(value)} entries"
    if isinstance(value, (list, tuple)):
        return f"{len(value)} items"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class Tabular:
    """``to_dataframe()`` and ``to_xarray()`` of the tables a result is cut into (:attr:`tables`).

    A subclass says how it is cut (``_tables``); pandas and xarray are imported on first use.
    """

    def _tables(self) -> dict[str, _tables.Table]:
        return {}

    @property
    def tables(self) -> list[str]:
        """The names of the result's tables, the default (first) one first."""
        return list(self._tables())

    def to_dataframe(self, table: str | None = None):
        """One of the result's tables as a pandas DataFrame, units in the column names.

        Parameters
        ----------
        table : str, optional
            One of :attr:`tables` (default: the first, e.g. ``"frf"``).

        Returns
        -------
        pandas.DataFrame
            The index is the table's coordinate (``"frequency_hz [Hz]"``, ``"time_s [s]"``,
            ``"substructure"``, ...); each column is ``"name [unit]"`` and holds the result's own
            values (complex for responses); ``attrs["units"]`` maps each column to its unit.

        Raises
        ------
        HavSimError
            If pandas is not installed (the ``[data]`` extra), the result has no table, or
            ``table`` is not one of :attr:`tables`.
        """
        return _tables.frame_of(self._tables(), table, type(self).__name__, self._title(), "dataframe")

    def to_xarray(self, table: str | None = None):
        """One of the result's tables as an xarray Dataset, units in each variable's ``attrs``.

        Parameters
        ----------
        table : str, optional
            One of :attr:`tables` (default: the first).

        Returns
        -------
        xarray.Dataset
            One dimension, the table's coordinate (``frequency_hz`` with ``attrs["units"] ==
            "Hz"``, ...), and one data variable per column, ``attrs["units"]`` its unit.

        Raises
        ------
        HavSimError
            If xarray is not installed (the ``[data]`` extra), the result has no table, or
            ``table`` is not one of :attr:`tables`.
        """
        return _tables.frame_of(self._tables(), table, type(self).__name__, self._title(), "xarray")

    def _title(self) -> str:
        return str(getattr(self, "title", type(self).__name__))


class Result(Tabular, dict):
    """A dict of results that shows itself in a few lines (``repr``) or a table (``_repr_html_``).

    It is the dict it was (keys, values, ``==``, ``json.dumps`` of real-valued contents); the
    title and the headline figures only change how it prints. Its arrays of one length along a
    coordinate (``frequency_hz``, ``center_hz``), its per-substructure figures (``vpa``) and its
    lists of rows are :attr:`tables`, for :meth:`to_dataframe` and :meth:`to_xarray`.

    Parameters
    ----------
    data : dict
        The results.
    title : str
        What the results are, e.g. ``"analysis of shaker_bent_arm"``.
    headline : list of (str, str)
        The figures to show first: label and value with its unit, as text.
    """

    def __init__(self, data: dict, title: str = "result", headline: list[tuple[str, str]] | None = None):
        super().__init__(data)
        self.title = title
        self.headline = list(headline or [])

    def _rows(self) -> list[tuple[str, str]]:
        shown = {k for k, _ in self.headline}
        return self.headline + [(str(k), _shape(v)) for k, v in self.items() if k not in shown]

    def __repr__(self) -> str:
        lines = [f"<{self.title}: {len(self)} keys>"] + [f"  {k} = {v}" for k, v in self.headline]
        keys = ", ".join(map(str, self))
        lines.append("  keys: " + (keys if len(keys) <= 600 else keys[:597] + "..."))
        lines.append("  (a dict: result[key]; result.to_dict() for plain lists)")
        return "\n".join(lines)[:MAX_REPR_CHARS]

    def _repr_html_(self) -> str:
        return _rows_html(self.title, self._rows())

    def _tables(self) -> dict[str, _tables.Table]:
        return _tables.find_tables(self)

    def to_dict(self) -> dict:
        """The results as plain dicts, lists and numbers (what :func:`json.dumps` writes).

        Returns
        -------
        dict
            A deep copy: ndarrays as lists, nested results as plain dicts, each FRF as its
            ``magnitude`` and ``phase_deg`` lists.
        """
        return plain(self)

    # pickling and copying keep the title: dict's own reduce would drop the attributes
    def __reduce__(self):
        return (self.__class__, (dict(self), self.title, self.headline))


class Modes(Tabular, list):
    """The modes of a model, a list of :class:`hav_sim.model.modal.Mode` that prints as a table.

    Parameters
    ----------
    modes : iterable of hav_sim.model.modal.Mode
        The modes, in the model's order.
    title : str
        Whose modes they are.
    dof_names : sequence of str, optional
        The coordinate of each mode-shape component (default ``q0``, ``q1``, ...).
    """

    def __init__(self, modes, title: str = "modes", dof_names=None):
        super().__init__(modes)
        self.title = title
        self.dof_names = tuple(dof_names) if dof_names is not None else None

    def _tables(self) -> dict[str, _tables.Table]:
        # one row per mode; over-damped modes have no damped frequency: NaN, pandas' missing value
        n = len(self[0].shape) if self else 0
        dofs = self.dof_names or tuple(f"q{i}" for i in range(n))
        cols = {
            "natural_hz": (np.array([m.natural_hz for m in self], dtype=float), "Hz"),
            "damped_hz": (np.array([np.nan if m.damped_hz is None else m.damped_hz for m in self]), "Hz"),
            "damping_ratio": (np.array([m.damping_ratio for m in self], dtype=float), "1"),
            "dominant_dof": (np.array([m.dominant_dof for m in self], dtype=object), ""),
        }
        cols |= {f"shape_{d}": (np.array([m.shape[i] for m in self], dtype=float), "1") for i, d in enumerate(dofs)}
        return {"modes": _tables.Table("mode", np.arange(1, len(self) + 1), "", cols)}

    def _table(self) -> list[tuple[str, str]]:
        def row(m) -> str:
            damped = f"{m.damped_hz:.2f} Hz" if m.damped_hz is not None else "over-damped"
            return f"f_n {m.natural_hz:.2f} Hz, f_d {damped}, zeta {m.damping_ratio:.3f}"

        return [(m.dominant_dof, row(m)) for m in self]

    def __repr__(self) -> str:
        lines = [f"<{self.title}: {len(self)} modes>"] + [f"  {k:16s} {v}" for k, v in self._table()]
        return "\n".join(lines)[:MAX_REPR_CHARS]

    def _repr_html_(self) -> str:
        return _rows_html(f"{self.title}: {len(self)} modes", self._table())

    def to_dict(self) -> list[dict]:
        """The modes as plain data.

        Returns
        -------
        list of dict
            ``natural_hz``, ``damped_hz``, ``damping_ratio``, ``shape`` (list) and ``dominant_dof``.
        """
        return plain(list(self))

    def __reduce__(self):
        return (self.__class__, (list(self), self.title, self.dof_names))


class Log(Tabular, mcap_log.Log):
    """A run log's channels (:class:`hav_sim.io.mcap_log.Log`) that prints as a summary.

    The fields are those of :class:`hav_sim.io.mcap_log.Log`: ``channels``, ``units``,
    ``time_s``, ``sample_rate_hz``, ``metadata``, ``attachments``, ``complete``, ``warnings``.
    Its tables (:meth:`to_dataframe`, :meth:`to_xarray`) are its channels along ``time_s``
    (s), one table per time base: ``channels`` for the first, ``channels_2``, ... for others.
    """

    def _tables(self) -> dict[str, _tables.Table]:
        tables: dict[str, _tables.Table] = {}
        bases: list[np.ndarray] = []
        for name, values in self.channels.items():
            t = np.asarray(self.time_s.get(name, []), dtype=float)
            if t.shape != np.shape(values):
                continue  # not one value per sample time: no column of a time table
            i = next((k for k, b in enumerate(bases) if b.shape == t.shape and np.array_equal(b, t)), None)
            if i is None:
                bases.append(t)
                i = len(bases) - 1
                tables["channels" if i == 0 else f"channels_{i + 1}"] = _tables.Table("time_s", t, "s", {})
            list(tables.values())[i].columns[name] = (np.asarray(values), self.units.get(name, ""))
        return tables

    def _rows(self) -> list[tuple[str, str]]:
        n = max((v.size for v in self.channels.values()), default=0)
        names = ", ".join(self.channels)
        return [
            ("channels", f"{len(self.channels)}: {names if len(names) <= 400 else names[:397] + '...'}"),
            ("samples", f"{n} per channel at {self.sample_rate_hz:g} Hz ({n / self.sample_rate_hz:g} s)"),
            ("complete", str(self.complete)),
            ("warnings", "; ".join(self.warnings) or "none"),
        ]

    def __repr__(self) -> str:
        return "\n".join(["<run log>"] + [f"  {k}: {v}" for k, v in self._rows()])[:MAX_REPR_CHARS]

    def _repr_html_(self) -> str:
        return _rows_html("run log", self._rows())

    def to_dict(self) -> dict:
        """The log as plain data (attachments left out: they are bytes).

        Returns
        -------
        dict
            The fields, arrays as lists.
        """
        return {f.name: plain(getattr(self, f.name)) for f in fields(self) if f.name != "attachments"}

    @classmethod
    def of(cls, log: mcap_log.Log) -> Log:
        """The same log, as this class.

        Parameters
        ----------
        log : hav_sim.io.mcap_log.Log
            What :func:`hav_sim.io.mcap_log.read_log` returned.

        Returns
        -------
        Log
            The same fields (the arrays are shared, not copied).
        """
        return cls(**{f.name: getattr(log, f.name) for f in fields(log)})


def _mw(d: Any) -> str:
    return f"{d['total']:.4g} mW" if isinstance(d, dict) and "total" in d else "n/a"


def analysis_headline(result: dict) -> list[tuple[str, str]]:
    """The headline figures of an analysis: levels, band, lines, VPA totals, A(8).

    Parameters
    ----------
    result : dict
        What :func:`hav_sim.analysis.analyze` returns.

    Returns
    -------
    list of (str, str)
        Label and value with its unit, as text.
    """
    rows = [("scenario", str(result.get("scenario")))]
    band = result.get("band_hz")
    if band is not None:
        rows.append(("band", f"{band[0]:g}-{band[1]:g} Hz"))
    for key in ("a_hw", "a_rms", "a_hv"):
        if key in result:
            rows.append((key, _level(result[key])))
    frf = result.get("frf")
    if isinstance(frf, dict) and "frequency_hz" in frf:
        rows.append(("FRF lines", f"{len(frf['frequency_hz'])} ({frf.get('estimator', {}).get('method', '?')})"))
    if "axes" in result:
        rows.append(("axes", ", ".join(result["axes"])))
    for key, label in (("vpa_time_mw", "VPA total, time domain"), ("vpa_frequency_mw", "VPA total, frequency domain")):
        if key in result:
            rows.append((label, _mw(result[key])))
    if "exposure" in result:
        e = result["exposure"]
        rows.append(("A(8)", f"{e['a8_m_s2']:.3g} m/s^2 for {e['hours']:g} h: {e['verdict']}"))
    rows.append(("complete", str(result.get("complete"))))
    rows.append(("warnings", str(len(result.get("warnings", [])))))
    return rows


def _level(value) -> str:
    """One level, or one per axis of a tri-axial result (``{"x": ..., "y": ..., "z": ...}``)."""
    if isinstance(value, dict):
        return ", ".join(f"{k} {v:.4g}" for k, v in value.items() if isinstance(v, (int, float))) + " m/s^2"
    return f"{value:.4g} m/s^2"


def frf_headline(result: dict) -> list[tuple[str, str]]:
    """The headline of :meth:`hav_sim.api.Model.frf`: the frequencies and the responses.

    Parameters
    ----------
    result : dict
        ``frequency_hz``, ``dpmi``, ... as :meth:`hav_sim.api.Model.frf` builds it.

    Returns
    -------
    list of (str, str)
        Label and value, as text.
    """
    f = result["frequency_hz"]
    return [
        ("frequency_hz", f"{f.size} lines, {f.min():g}-{f.max():g} Hz"),
        ("transmissibility", ", ".join(result.get("transmissibility", {})) or "none"),
    ]


def headline_of(pairs: dict[str, Callable[[dict], str]], data: dict) -> list[tuple[str, str]]:
    """Headline rows from a table of label -> function of the results (a missing key: skipped).

    Parameters
    ----------
    pairs : dict of str to callable
        Label -> function of ``data`` giving the value as text.
    data : dict
        The results.

    Returns
    -------
    list of (str, str)
        The rows whose function did not raise ``KeyError``.
    """
    rows = []
    for label, get in pairs.items():
        try:
            rows.append((label, get(data)))
        except (KeyError, TypeError, IndexError):
            continue
    return rows
