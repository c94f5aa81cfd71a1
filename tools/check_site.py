"""Check a built documentation site for broken internal links and missing images.

Usage: ``python tools/check_site.py [SITE_DIR]`` (default ``site``), after ``make docs``.

Every HTML file under the folder is parsed; every relative ``href`` and ``src`` (links,
images, scripts, stylesheets, sources) is resolved against the page and must name a file
of the site (a folder resolves to its ``index.html``). A fragment (``page/#anchor`` or
``#anchor``) must name an ``id`` (or ``name``) on its target page. Absolute URLs (with a
scheme, ``//host`` or ``mailto:``) and ``data:`` URIs are outside the check; so are the
links inside inline SVG figures, which point into the figure itself. Exits 1 listing every
broken reference as ``page: reference (why)``, 0 with a one-line count otherwise.
"""

from __future__ import annotations

import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

#: Attributes that name another resource of the page.
LINK_ATTRS = {"href", "src"}


class _Page(HTMLParser):
    """The references and the anchors of one HTML page."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.refs: list[tuple[str, str]] = []  # (tag, value)
        self.ids: set[str] = set()
        self._svg_depth = 0

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self._start(tag, attrs)
        if tag == "svg":
            self._svg_depth += 1

    def handle_startendtag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self._start(tag, attrs)

    def handle_endtag(self, tag: str) -> None:
        if tag == "svg" and self._svg_depth:
            self._svg_depth -= 1

    def _start(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if value is None:
                continue
            if name in ("id", "name"):
                self.ids.add(value)
            elif name in LINK_ATTRS and not self._svg_depth:
                self.refs.append((tag, value))
            elif name == "srcset" and not self._svg_depth:
                self.refs.extend((tag, part.split()[0]) for part in value.split(",") if part.strip())


def external(ref: str) -> bool:
    """True for a reference outside the site: a scheme, a network path or a data URI."""
    parts = urlsplit(ref)
    return bool(parts.scheme or parts.netloc) or ref.startswith("//")


def target_file(site: Path, page: Path, path: str) -> Path:
    """The file a relative (or site-absolute) URL path names, seen from ``page``."""
    path = unquote(path)
    base = site if path.startswith("/") else page.parent
    target = (base / path.lstrip("/")).resolve()
    if target.is_dir() or path.endswith("/"):
        target = target / "index.html"
    return target


def check(site: Path) -> tuple[list[str], int, int]:
    """Broken references as ``page: ref (why)``, the number of pages and of references checked."""
    site = site.resolve()
    pages = sorted(site.rglob("*.html"))
    parsed: dict[Path, _Page] = {}

    def parse(path: Path) -> _Page:
        if path not in parsed:
            parser = _Page()
            parser.feed(path.read_text(encoding="utf-8", errors="replace"))
            parsed[path] = parser
        return parsed[path]

    broken: list[str] = []
    count = 0
    for page in pages:
        for tag, ref in parse(page).refs:
            if not ref or external(ref):
                continue
            count += 1
            parts = urlsplit(ref)
            target = target_file(site, page, parts.path) if parts.path else page
            where = page.relative_to(site).as_posix()
            if site not in target.parents and target != site:
                broken.append(f"{where}: {ref} (outside the site)")
            elif not target.is_file():
                broken.append(f"{where}: {ref} ({'missing image' if tag in ('img', 'source') else 'no such file'})")
            elif parts.fragment and target.suffix == ".html":
                if unquote(parts.fragment) not in parse(target).ids:
                    broken.append(f"{where}: {ref} (no anchor #{parts.fragment} on {target.relative_to(site)})")
    return broken, len(pages), count


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    site = Path(args[0] if args else "site")
    if not site.is_dir():
        print(f"check_site: {site} is not a folder; build the site first (make docs)", file=sys.stderr)
        return 2
    broken, pages, refs = check(site)
    if not pages:
        print(f"check_site: no HTML page under {site}", file=sys.stderr)
        return 1
    for line in broken:
        print(line)
    if broken:
        print(f"check_site: {len(broken)} broken of {refs} internal references in {pages} pages", file=sys.stderr)
        return 1
    print(f"check_site: {refs} internal references in {pages} pages, none broken")
    return 0


if __name__ == "__main__":
    sys.exit(main())
