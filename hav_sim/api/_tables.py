"""Results as labelled tables: ``to_dataframe()`` (pandas) and ``to_xarray()`` (xarray).

A result is cut into named :class:`Table` s, each one index (``frequency_hz`` in Hz,
``center_hz``, ``time_s`` in s, ``substructure``, ``mode``) and columns of one value per
index entry, each with its SI unit. pandas gets the unit in the column's name
(``"dpmi [N s/m]"``) and every unit in ``DataFrame.attrs["units"]``; xarray keeps the names
and puts the unit in each variable's ``attrs["units"]``. The values are the result's own
arrays, not recomputed: complex responses stay complex.

pandas and xarray are optional (``pip install 'hav-sim[data]'``): they are imported here,
on first use, through :func:`hav_sim.validate.optional`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hav_sim import validate
from hav_sim.api._frf import FRF
from hav_sim.errors import HavSimError

__all__ = ["Table", "find_tables", "frame_of", "pick", "to_dataframe", "to_xarray", "unit_of_key"]

#: Index keys a table of curves is laid out along.
INDEX_KEYS = ("frequency_hz", "center_hz", "time_s")
#: Units of the keys whose name has no unit suffix.
KEY_UNITS = {
    "psd": "(m/s^2)^2/Hz",
    "psd_weighted": "(m/s^2)^2/Hz",
    "rms": "m/s^2",
    "weighted_rms": "m/s^2",
    "coherence": "1",
    "damping_ratio": "1",
    "hours": "h",
}
#: Unit suffixes of the project's keys (``vpa_time_mw``, ``a8_m_s2``), longest first.
SUFFIX_UNITS = (
    ("_w_per_hz", "W/Hz"),
    ("_m_s2", "m/s^2"),
    ("_mw", "mW"),
    ("_hz", "Hz"),
    ("_pct", "%"),
    ("_deg", "deg"),
    ("_kg", "kg"),
    ("_s", "s"),
    ("_n", "N"),
)


def unit_of_key(name: str) -> str:
    """The unit a result's key names (``vpa_time_mw`` -> mW), or ``""``.

    Parameters
    ----------
    name : str
        The key.

    Returns
    -------
    str
        The SI unit, ``""`` when the key does not say.

    Examples
    --------
    >>> unit_of_key("vpa_time_mw"), unit_of_key("time_w_per_hz"), unit_of_key("psd"), unit_of_key("model")
    ('mW', 'W/Hz', '(m/s^2)^2/Hz', '')
    """
    if name in KEY_UNITS:
        return KEY_UNITS[name]
    return next((unit for suffix, unit in SUFFIX_UNITS if name.endswith(suffix)), "")


@dataclass
class Table:
    """One table of a result: an index and columns, each column with its unit.

    Attributes
    ----------
    index : str
        The index's name, e.g. ``"frequency_hz"``.
    values : ndarray
        The index's values.
    unit : str
        The index's unit (``"Hz"``; ``""`` for labels).
    columns : dict of str to (ndarray, str)
        Column name -> (values, unit); a unit ``"1"`` is dimensionless, ``""`` a label.
    """

    index: str
    values: np.ndarray
    unit: str = ""
    columns: dict[str, tuple[np.ndarray, str]] = field(default_factory=dict)


def _columns(doc: dict, n: int, prefix: str = "", unit: str = "") -> dict[str, tuple[np.ndarray, str]]:
    """The arrays of length ``n`` in ``doc`` (nested dicts flattened to ``parent_child``)."""
    out: dict[str, tuple[np.ndarray, str]] = {}
    for key, value in doc.items():
        name = f"{prefix}{key}"
        if isinstance(value, FRF) and value.shape == (n,):
            out[name] = (value.view(np.ndarray), value.unit)
            if value.coherence is not None:
                out[f"{name}_coherence"] = (value.coherence, "1")
        elif isinstance(value, np.ndarray) and value.shape == (n,) and key not in INDEX_KEYS:
            out[name] = (value, unit_of_key(str(key)) or unit)
        elif isinstance(value, dict):
            out.update(_columns(value, n, f"{name}_", unit_of_key(str(key)) or unit))
    return out


def _substructures(doc: dict) -> Table | None:
    """The per-substructure dicts of numbers (``vpa_time_mw``, ...) with the keys of the first."""
    groups = [(k, v) for k, v in doc.items() if isinstance(v, dict) and "total" in v and _numbers_only(v)]
    if not groups:
        return None
    keys = list(groups[0][1])
    cols = {
        str(k): (np.array([v[s] for s in keys], dtype=float), unit_of_key(str(k))) for k, v in groups if list(v) == keys
    }
    return Table("substructure", np.array(keys, dtype=object), "", cols)


def _numbers_only(d: dict) -> bool:
    return all(validate.is_real(v) for v in d.values())


def _records(rows: list) -> Table | None:
    """A list of flat dicts with the same keys (``tasks``, ``cases``, ``per_band``) as a table by row."""
    if not rows or not all(isinstance(r, dict) and list(r) == list(rows[0]) for r in rows):
        return None
    if any(isinstance(v, (dict, list, np.ndarray)) for r in rows for v in r.values()):
        return None
    cols = {str(k): (_column([r[k] for r in rows]), unit_of_key(str(k))) for k in rows[0]}
    return Table("row", np.arange(len(rows)), "", cols)


def _column(values: list) -> np.ndarray:
    """Numbers as floats; labels, flags and mixed columns as objects (never numbers as text)."""
    return np.array(values, dtype=float if all(validate.is_real(v) for v in values) else object)


def find_tables(doc: dict, path: str = "", default: str = "frf") -> dict[str, Table]:
    """The tables of a result: its curves, per-substructure figures and lists of rows.

    Parameters
    ----------
    doc : dict
        A result (its arrays already ndarrays, its responses :class:`FRF`).
    path : str
        Where ``doc`` sits in the result (the tables' name prefix, ``"axes.x."``).
    default : str
        The name of the curves at the top level (``"frf"``).

    Returns
    -------
    dict of str to Table
        Name -> table: a dict with an index key (``frequency_hz``, ``center_hz``, ``time_s``)
        is a table of its arrays, named by its key (``frf``, ``excitation_psd``);
        substructure -> number dicts at one level are ``vpa``; lists of flat dicts keep their
        key (``tasks``).
    """
    tables: dict[str, Table] = {}
    index = next((k for k in INDEX_KEYS if isinstance(doc.get(k), np.ndarray) and doc[k].ndim == 1), None)
    if index is not None and (cols := _columns(doc, doc[index].size)):
        tables[path.rstrip(".") or default] = Table(index, doc[index], unit_of_key(index), cols)
    for key, value in doc.items():
        if isinstance(value, dict):
            tables.update(find_tables(value, f"{path}{key}.", default))
        elif isinstance(value, list) and (rows := _records(value)) is not None:
            tables[f"{path}{key}"] = rows
    # after the curves, so that an analysis's first table is its FRFs
    # Model.vpa's result is itself one such dict; below the top, one is a column of its parent's table
    whole = not path and "total" in doc and _numbers_only(doc)
    if (subs := _substructures({"vpa_mw": doc} if whole else doc)) is not None:
        tables[path + "vpa"] = subs
    return tables


def pick(tables: dict[str, Table], table: str | None, what: str) -> Table:
    """One table by name (None: the first), or a one-line error naming the tables there are.

    Parameters
    ----------
    tables : dict of str to Table
        The result's tables.
    table : str or None
        The name asked for.
    what : str
        The result, for the message (``"Result"``).

    Returns
    -------
    Table

    Raises
    ------
    HavSimError
        If the result has no table, or none of that name.
    """
    if not tables:
        raise HavSimError(f"{what}: this result has no table of values to convert (use to_dict())")
    if table is None:
        return next(iter(tables.values()))
    if table not in tables:
        raise validate.fail("table", table, "one of " + ", ".join(tables))
    return tables[table]


def _label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name


def to_dataframe(t: Table, what: str, title: str = ""):
    """A :class:`Table` as a pandas DataFrame, units in the column names and in ``attrs``.

    Parameters
    ----------
    t : Table
        The table.
    what : str
        What asked (``"Result.to_dataframe()"``), for the missing-extra message.
    title : str
        The result's title, kept in ``attrs["title"]``.

    Returns
    -------
    pandas.DataFrame
        Index ``t.index`` (``"frequency_hz [Hz]"``), one column per table column,
        ``"name [unit]"``; ``attrs["units"]``: column -> unit.

    Raises
    ------
    HavSimError
        If pandas is not installed.
    """
    pd = validate.optional("pandas", what)
    frame = pd.DataFrame(
        {_label(k, u): v for k, (v, u) in t.columns.items()}, index=pd.Index(t.values, name=_label(t.index, t.unit))
    )
    frame.attrs["units"] = {_label(k, u): u for k, (_, u) in t.columns.items()} | {_label(t.index, t.unit): t.unit}
    frame.attrs["title"] = title
    return frame


def to_xarray(t: Table, what: str, title: str = ""):
    """A :class:`Table` as an xarray Dataset: one dimension, each variable's unit in its attrs.

    Parameters
    ----------
    t, what, title
        As :func:`to_dataframe` (``what``: ``"Result.to_xarray()"``).

    Returns
    -------
    xarray.Dataset
        Coordinate ``t.index`` (``attrs["units"]``: ``"Hz"``), one data variable per column.

    Raises
    ------
    HavSimError
        If xarray (or pandas, which it needs) is not installed.
    """
    xr = validate.optional("xarray", what)
    coords = {t.index: (t.index, t.values, {"units": t.unit} if t.unit else {})}
    data = {k: (t.index, v, {"units": u} if u else {}) for k, (v, u) in t.columns.items()}
    return xr.Dataset(data, coords=coords, attrs={"title": title})


def frame_of(tables: dict[str, Table], table: str | None, what: str, title: str, kind: str) -> Any:
    """``to_dataframe`` or ``to_xarray`` (``kind``) of one of ``tables`` (the methods' shared body).

    Parameters
    ----------
    tables : dict of str to Table
        The result's tables.
    table : str or None
        The one asked for (None: the first).
    what : str
        The class asking, for the messages (``"Result"``).
    title : str
        The result's title.
    kind : {"dataframe", "xarray"}
        The conversion.

    Returns
    -------
    pandas.DataFrame or xarray.Dataset
    """
    convert = to_dataframe if kind == "dataframe" else to_xarray
    return convert(pick(tables, table, what), f"{what}.to_{kind}()", title)
