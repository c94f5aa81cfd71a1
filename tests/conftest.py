"""pytest's hooks and fixtures for the suite; shared helpers live in ``helpers.py``.

The tests mirror the package's rooms (``tests/<room>/``), with ``tests/validation/`` for
the claims against the thesis and the standards and ``tests/project/`` for the project's
own rules (layers, structure, docstrings, the README, the install).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers import ROOT

# The longest files first (CPU seconds on the 2-core VM, about: 155, 67, 55, 45, 42, 30, 28,
# 25, 18, 16, 12, 11, 11, 11). `make test` hands whole files to three workers in collection
# order, and a long file handed out last would run alone at the end.
LONGEST_FIRST = (
    "test_coupled_hammer.py",
    "test_coupled_conditions.py",
    "test_analysis.py",
    "test_sweep.py",
    "test_robustness.py",
    "test_bench.py",
    "test_plots_report.py",
    "test_tool_calibration.py",
    "test_identify.py",
    "test_dask_loopback.py",
    "test_sensitivity.py",
    "test_excitation.py",
    "test_mcap_log.py",
    "test_sweep_tool.py",
)


#: Files whose tests run for many seconds each (whole coupled-hammer runs, calibrations,
#: compiles): marked ``slow``, so ``pytest -m "not slow"`` gives a quick pass.
SLOW = frozenset(LONGEST_FIRST[:8]) | {"test_native.py", "test_install.py"}


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: a test of many seconds (whole coupled-hammer runs, calibrations, kernel compiles)"
    )


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    for item in items:
        if item.path.name in SLOW:
            item.add_marker(pytest.mark.slow)
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: in-file order kept


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT
