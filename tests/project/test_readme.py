"""Every code block of README.md runs as written, and every link in it leads somewhere.

Python blocks run in this process from the repository root; sh blocks run in bash from the
root, with ``.venv/bin/`` standing for the folder of the interpreter that runs the tests
(the same folder under ``make test``). Blocks of ``make`` targets are skipped: they create
the venv and install into it, which is what CI's install step does. No timing assertion
(speed targets are ratios in ``tools/bench.py``): the blocks take about 10 s together on an
idle 2-core machine.
"""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
FENCE = re.compile(r"^```(\w*)\n(.*?)^```$", re.M | re.S)


def _blocks():
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(README.read_text())]


def _id(block):
    lang, code = block
    return f"{lang}:{code.strip().splitlines()[0][:40]}"


def test_readme_is_short_and_has_its_blocks():
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    langs = [lang for lang, _ in _blocks()]
    assert langs.count("python") >= 1 and langs.count("sh") >= 2, langs
    assert all(lang in ("python", "sh") for lang in langs), langs


@pytest.mark.parametrize("block", _blocks(), ids=_id)
def test_readme_block_runs(block, monkeypatch, capsys):
    lang, code = block
    commands = [ln for ln in code.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if lang == "sh" and all(ln.split()[0] == "make" for ln in commands):
        pytest.skip("make targets create .venv and install hav-sim into it: CI's install step runs them")
    if lang == "python":
        monkeypatch.chdir(ROOT)
        exec(compile(code, f"{README.name} block", "exec"), {"__name__": "__readme__"})
        assert capsys.readouterr().out.strip()
        return
    script = code.replace(".venv/bin/", f"{Path(sys.executable).parent}/")
    done = subprocess.run(["bash", "-e", "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert len(done.stdout.splitlines()) >= len(commands), done.stdout


def test_readme_links_lead_to_files():
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", README.read_text())
    local = [t for t in targets if not re.match(r"[a-z]+://", t)]
    assert local, "the README links into the documentation"
    assert [t for t in local if not (ROOT / t).exists()] == []
