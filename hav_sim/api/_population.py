"""The API's population of hand-arm models (``hav-sim population``): :func:`population`."""

from __future__ import annotations

import os

from hav_sim.api._results import Result, caller_warnings

__all__ = ["population"]


def _variants(result: dict) -> dict:
    prep, resp = result["prepared"], result["responses"]
    return {
        "symbols": list(prep.pm.symbols),
        "values": result["values"],
        "accepted": result["accepted"],
        **{k: v for k, v in result["drawn"].items()},
        "dpmi": resp["complex"]["dpmi"],
        "transmissibility": resp["complex"]["transmissibility"],
        "vpa_mw": resp["vpa_mw"],
    }


@caller_warnings
def population(
    spec: str | os.PathLike | dict,
    *,
    n: int | None = None,
    seed: int | None = None,
    executor: str = "local",
    workers: int | None = None,
    chunk: int | None = None,
    scheduler: str | None = None,
    variants: bool = False,
) -> Result:
    """A population of hand-arm models, evaluated at once (``hav-sim population``).

    Parameters
    ----------
    spec : str, path or dict
        A population spec file (TOML, docs/tutorials/population.md), a spec as a dict, or a
        hand-arm model's name or MJCF path (grip and push drawn about 30 N / 50 N, every
        parameter spread by 10 %, 99 lines 10-500 Hz).
    n, seed : int, optional
        Variants and seed, replacing the spec's.
    executor : {"local", "dask"}
        This process (threads over chunks) or Dask.
    workers : int, optional
        Threads or Dask workers (default: the cores, at most 4).
    chunk : int, optional
        Variants per chunk (default: at most 2000, the same number of chunks for every worker).
    scheduler : str, optional
        A running Dask scheduler's address (implies ``executor="dask"``).
    variants : bool
        Add ``variants``: every variant's parameters (``values``, shape (n, p), in the order of
        ``symbols``), ``accepted`` (mask), the drawn ``grip_n``, ``push_n``, ``body_mass_kg``
        and the accepted variants' complex ``dpmi``, ``transmissibility`` and ``vpa_mw``.

    Returns
    -------
    Result
        The report of :func:`hav_sim.studies.population.document`: ``n``, ``rejected``,
        ``compute_s``, ``frequency_hz``, ``percentiles`` (5/25/50/75/95 of |DPMI| in N s/m,
        |apparent mass| in kg, each |transmissibility|, per line, and of the VPA per
        substructure in mW) and ``iso10068`` (per band ``share_inside`` and ``median_inside``).

    Raises
    ------
    HavSimError
        For an invalid spec or option, or when every variant is rejected.

    Examples
    --------
    >>> import hav_sim as hs
    >>> p = hs.population("bent_arm", n=200, seed=3)
    >>> p["n"], p["rejected"], len(p["frequency_hz"]), sorted(p["percentiles"]["dpmi_n_s_m"])
    (200, 0, 99, ['p25', 'p5', 'p50', 'p75', 'p95'])
    """
    from hav_sim.studies import population as pop

    s = pop.spec_of(spec, n, seed)
    result = pop.run(
        s,
        executor=executor,
        workers=workers,
        chunk=chunk,
        scheduler=scheduler,
        keep_variants=bool(variants),
    )
    doc = pop.document(result)
    if variants:
        doc["variants"] = _variants(result)
    iso = doc.get("iso10068")
    headline = [
        ("variants", f"{doc['n']} ({doc['rejected']} rejected), {doc['compute_s']:.2f} s"),
        ("lines", f"{doc['lines']}, {doc['frequency_hz'][0]:g}-{doc['frequency_hz'][-1]:g} Hz"),
    ]
    if iso:
        headline.append(
            (
                "inside ISO range",
                f"{100 * min(iso['share_inside']):.0f}-{100 * max(iso['share_inside']):.0f} % per band",
            )
        )
    return Result(doc, f"population of {doc['model']}", headline)
