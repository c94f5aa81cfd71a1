"""mkdocs hook: the environment the tutorials' executed code blocks run in.

The blocks (markdown-exec) run in the mkdocs process (Python) or in a shell it starts
(``bash``), from the repository root. They call ``hav-sim``: the one installed beside the
Python that runs mkdocs, whether or not the venv is activated. Figures draw off-screen, and
every log a tutorial writes goes to ``logs/docs/`` (ignored by git, like all of ``logs/``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def on_config(config):
    bin_dir = str(Path(sys.executable).parent)
    os.environ["PATH"] = os.pathsep.join([bin_dir, os.environ.get("PATH", "")])
    os.environ["MPLBACKEND"] = "Agg"
    # progress bars would end up in the pages
    os.environ.setdefault("TQDM_DISABLE", "1")
    os.chdir(ROOT)
    (ROOT / "logs" / "docs").mkdir(parents=True, exist_ok=True)
    return config
