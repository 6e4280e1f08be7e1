"""The documentation is self-contained: every pointer into docs/ resolves, and nothing points outside the repository.

Checked in the package, the README, the configs and the benchmarks (and the docs themselves):

* every ``docs/<name>.md`` mentioned exists, and ``model.md``, ``data-format(s).md``,
  ``design-notes.md`` or ``benchmarks.md`` are always named with their ``docs/`` folder
  (bare, they name documents outside the repository);
* every "section N" pointer into a docs page names a numbered heading (``## N. ...``) of that page;
* no file mentions ``../shared`` or ``spec/`` (folders beside the repository that a clone lacks);
* the docs' own relative links and anchors resolve;
* words about how the work is organised (rather than about the product) appear nowhere in
  the package, the docs, the configs or the README.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
TEXT_SUFFIXES = {".py", ".md", ".yaml", ".yml", ".toml", ".txt", ".cfg", ".json", ".c", ".h", ".rst"}

#: Where pointers to the docs live.
POINTER_TREES = ("nmsk_ocp", "README.md", "configs", "benchmarks")
#: Where words about how the work is organised must not appear.
PRODUCT_TREES = ("nmsk_ocp", "docs", "configs", "README.md")
#: Document names that exist only outside the repository (the docs page may have another name).
FOREIGN_DOCS = ("model.md", "data-format.md", "data-formats.md", "design-notes.md", "benchmarks.md")
#: Whole words (case-insensitive) that describe the team's way of working, not the product.
PROCESS_WORDS = re.compile(r"\b(issue|issues|session|sessions|as they land)\b", re.IGNORECASE)
PROCESS_PHRASES = ("in this project's workspace", "the issue's order")

DOC_REF = re.compile(r"docs/([A-Za-z0-9_.-]+?\.md)")
SECTION_REF = re.compile(
    r"(?:docs/)?([A-Za-z0-9_-]+)\.md\)?[`'\"]?,?\s+sections?\s+"
    r"(\d+)((?:\s*(?:-|–|,|and|to)\s*\d+)*)")
HEADING = re.compile(r"^#{2,}\s+(\d+)\.\s", re.MULTILINE)
MD_LINK = re.compile(r"\]\(([^)\s]+)\)")


def _files(trees):
    for tree in trees:
        path = ROOT / tree
        if path.is_file():
            yield path
        elif path.is_dir():
            for p in sorted(path.rglob("*")):
                if p.is_file() and p.suffix in TEXT_SUFFIXES and "__pycache__" not in p.parts:
                    yield p


def _lines(trees):
    for path in _files(trees):
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        for no, line in enumerate(text.splitlines(), 1):
            yield path, no, line


def _where(path, no):
    return f"{path.relative_to(ROOT)}:{no}"


def _sections(page: Path) -> set[int]:
    return {int(n) for n in HEADING.findall(page.read_text(encoding="utf-8"))}


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def _anchors(page: Path) -> set[str]:
    out, seen = set(), {}
    for line in page.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^#{1,6}\s+(.*)$", line)
        if m:
            base = _slug(m.group(1))
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.add(base if n == 0 else f"{base}-{n}")
    return out


def test_docs_exist():
    pages = sorted(p.name for p in DOCS.glob("*.md"))
    for name in ("model.md", "data-formats.md", "effects.md", "calibration.md", "optimal-control.md",
                 "benchmarks.md"):
        assert name in pages, f"docs/{name} is missing"
    assert (ROOT / "CONTRIBUTING.md").is_file()


def test_model_page_keeps_the_section_numbers():
    assert set(range(0, 10)) <= _sections(DOCS / "model.md")


def test_every_docs_page_mentioned_exists():
    bad = [f"{_where(p, n)}: docs/{name}" for p, n, line in _lines(POINTER_TREES)
           for name in DOC_REF.findall(line) if not (DOCS / name).is_file()]
    assert not bad, "pointers to docs pages that do not exist:\n" + "\n".join(bad)


def test_no_bare_pointer_to_a_foreign_document():
    bad = []
    for p, n, line in _lines(POINTER_TREES):
        for name in FOREIGN_DOCS:
            for m in re.finditer(re.escape(name), line):
                before = line[:m.start()]
                if before.endswith("docs/") or re.search(r"[\w-]$", before):
                    continue          # docs/model.md, or a longer name such as report.md
                bad.append(f"{_where(p, n)}: {line.strip()}")
    assert not bad, "bare pointers to documents a clone does not have (write docs/<page>.md):\n" + "\n".join(bad)


def _section_pointers(trees, relative_to_docs=False):
    for p, n, line in _lines(trees):
        for m in SECTION_REF.finditer(line):
            name, first, rest = m.group(1), int(m.group(2)), m.group(3)
            full = line[max(0, m.start() - 5):m.start()] + m.group(0)
            if not relative_to_docs and "docs/" not in full:
                continue
            numbers = [first] + [int(x) for x in re.findall(r"\d+", rest)]
            if re.search(r"\d\s*(?:-|–|to)\s*\d", m.group(0)) and len(numbers) == 2:
                numbers = list(range(numbers[0], numbers[1] + 1))
            yield p, n, f"{name}.md", numbers


def test_section_pointers_name_existing_sections():
    bad = []
    for p, n, page, numbers in _section_pointers(POINTER_TREES):
        target = DOCS / page
        if not target.is_file():
            bad.append(f"{_where(p, n)}: docs/{page} does not exist")
            continue
        missing = [k for k in numbers if k not in _sections(target)]
        if missing:
            bad.append(f"{_where(p, n)}: docs/{page} has no section {missing}")
    for p, n, page, numbers in _section_pointers(["docs", "CONTRIBUTING.md"], relative_to_docs=True):
        target = DOCS / page
        if target.is_file():
            missing = [k for k in numbers if k not in _sections(target)]
            if missing:
                bad.append(f"{_where(p, n)}: {page} has no section {missing}")
    assert not bad, "section pointers that do not resolve:\n" + "\n".join(bad)


@pytest.mark.parametrize("needle", ["../shared", "spec/"])
def test_nothing_points_outside_the_repository(needle):
    bad = [f"{_where(p, n)}: {line.strip()}" for p, n, line in _lines(POINTER_TREES + ("docs", "CONTRIBUTING.md"))
           if needle in line]
    assert not bad, f"mentions of {needle!r}, which a clone does not have:\n" + "\n".join(bad)


def test_docs_links_resolve():
    bad = []
    for page in sorted(DOCS.glob("*.md")) + [ROOT / "CONTRIBUTING.md"]:
        for no, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1):
            for target in MD_LINK.findall(line):
                if re.match(r"^[a-z]+://", target) or target.startswith("mailto:"):
                    continue
                file_part, _, anchor = target.partition("#")
                dest = (page.parent / file_part).resolve() if file_part else page
                if not dest.exists():
                    bad.append(f"{_where(page, no)}: {target} (no such file)")
                elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                    bad.append(f"{_where(page, no)}: {target} (no such heading)")
    assert not bad, "broken links in the docs:\n" + "\n".join(bad)


def test_no_words_about_how_the_work_is_organised():
    bad = []
    for p, n, line in _lines(PRODUCT_TREES):
        if PROCESS_WORDS.search(line) or any(s in line.lower() for s in PROCESS_PHRASES):
            bad.append(f"{_where(p, n)}: {line.strip()}")
    assert not bad, "say it in product terms:\n" + "\n".join(bad)


def test_the_architecture_page_names_modules_that_exist():
    """docs/architecture.md: every `package/module.py` it names is a module of the package, and
    every subpackage of the layers table has its paragraph."""
    text = (DOCS / "architecture.md").read_text()
    paths = set(re.findall(r"`((?:[a-z_]+/)+[a-z_]+\.py)`", text))
    assert len(paths) > 15
    missing = [p for p in paths if not (ROOT / p if p.startswith(("nmsk_ocp/", "tests/")) else
                                        ROOT / "nmsk_ocp" / p).exists()]
    assert not missing, missing
    from test_structure import LAYERS
    packages = text.split("## One parameter")[0]
    for pkg in (p for layer in LAYERS for p in layer):
        assert f"**{pkg}" in packages or f", {pkg}" in packages, pkg
