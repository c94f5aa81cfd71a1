"""mkdocs hook: the committed figures beside the models become files of the site.

Each ``models_mjcf/<model>/figures/*.png`` is published at the same path under the site
root, so a page links it as in the repository (``../models_mjcf/...`` from a page one
folder down), and the gallery (``docs/gallery.md``, at its ``<!-- gallery -->`` line)
lists whatever is committed, with the caption the model's README gives it. The figures
stay beside their model: nothing is copied into ``docs/``. The list is Markdown put into
the page before it is rendered, so mkdocs checks and rewrites its links like any other.
"""

from __future__ import annotations

import re
from pathlib import Path

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models_mjcf"


def figures() -> list[Path]:
    """The committed figures of every model folder, sorted by model then name."""
    return sorted(MODELS.glob("*/figures/*.png"))


def captions(model_dir: Path) -> dict[str, str]:
    """File name -> caption, from the model README's table of figures (may be empty).

    A row reads ``| [`figures/NAME.png`](figures/NAME.png) | what it shows | command |``.
    """
    readme = model_dir / "README.md"
    if not readme.is_file():
        return {}
    rows = re.findall(r"^\|\s*\[`?figures/([^`\]]+\.png)`?\]\([^)]*\)\s*\|\s*([^|]+?)\s*\|", readme.read_text(), re.M)
    return dict(rows)


def gallery() -> str:
    """The gallery's Markdown: one section per model, one figure per heading."""
    lines: list[str] = []
    for model_dir in sorted({path.parent.parent for path in figures()}):
        lines.append(f"## `{model_dir.name}`\n")
        caps = captions(model_dir)
        for path in sorted(model_dir.glob("figures/*.png")):
            caption = caps.get(path.name, path.stem.replace("_", " "))
            uri = path.relative_to(ROOT).as_posix()
            lines += [f"### {caption[0].upper()}{caption[1:]}\n", f"![{caption}]({uri})\n", f"`{uri}`\n"]
    return "\n".join(lines)


def on_page_markdown(markdown: str, page, config, files) -> str:
    if page.file.src_uri == "gallery.md":
        return markdown.replace("<!-- gallery -->", gallery())
    return markdown


def on_files(files: Files, config) -> Files:
    for path in figures():
        uri = path.relative_to(ROOT).as_posix()
        if files.get_file_from_path(uri) is None:
            files.append(File.generated(config, uri, abs_src_path=str(path)))
    return files
