"""The documentation the code cites is part of the repository.

* Every ``docs/….md`` / ``docs/….json`` path cited in a ``*.py`` file under ``sb3_colregs/``, ``tests/``,
  ``benchmarks/``, ``zoo_configs/`` or in ``README.md`` exists (paths relative to the repository root).
* No citation points at the old out-of-repository names (the reference files without their ``docs/`` prefix,
  the upper-case design file name, a ``shared/`` folder).
* A section cited by name right after a ``docs/*.md`` path (``docs/design.md`` "Observation") is a heading of
  that file.
* ``docs/reference/imazu.json`` holds the 22 Imazu cases and agrees with the package data
  ``sb3_colregs/data/imazu.json``.

This file is scanned for the first check but not for the second: its own patterns would match.
"""

from __future__ import annotations

import json
import re
from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SELF = Path(__file__).resolve()
SCANNED_DIRS = ("sb3_colregs", "tests", "benchmarks", "zoo_configs")

#: A cited documentation file. Not preceded by a path or URL character, so ``…/blob/main/docs/x.md`` in a
#: URL or ``site-packages/pkg/docs/x.md`` is not taken for a repository path.
DOC_CITATION = re.compile(r"(?<![\w/.:-])docs/[A-Za-z0-9_./-]+\.(?:md|json)")
#: A ``docs/*.md`` citation followed by a quoted section name (up to the closing quote or the end of the line:
#: a name may continue on the next line of a docstring).
SECTION_CITATION = re.compile(r"(?<![\w/.:-])(docs/[A-Za-z0-9_./-]+\.md)`{0,2},?[ \t]*\"([A-Z][^\"\n]*)")
#: Citations of the old names, which lived outside the repository.
OLD_CITATIONS: tuple[tuple[str, re.Pattern[str]], ...] = (
    ("reference file without docs/", re.compile(r"(?<!docs/)reference/(?:colregs\.md|vessels\.md|imazu\.json)")),
    ("bare reference file name", re.compile(r"(?<![\w/.-])(?:colregs|vessels)\.md")),
    ("upper-case design file", re.compile(r"DESIGN\.md")),
    ("shared/ folder", re.compile(r"shared/")),
)


@lru_cache(maxsize=1)
def _sources() -> tuple[tuple[Path, str], ...]:
    files: list[Path] = []
    for name in SCANNED_DIRS:
        if (ROOT / name).is_dir():
            files += sorted((ROOT / name).rglob("*.py"))
    if (ROOT / "README.md").is_file():
        files.append(ROOT / "README.md")
    return tuple((f, f.read_text(encoding="utf-8", errors="replace")) for f in files)


def _where(path: Path, text: str, pos: int) -> str:
    return f"{path.relative_to(ROOT).as_posix()}:{text.count(chr(10), 0, pos) + 1}"


def _doc_file(cited: str) -> Path | None:
    """The cited file if it exists inside the repository, else None."""
    target = (ROOT / cited).resolve()
    return target if target.is_file() and target.is_relative_to(ROOT) else None


def _headings(doc: Path) -> list[str]:
    return [
        " ".join(line.lstrip("#").split()).lower()
        for line in doc.read_text(encoding="utf-8").splitlines()
        if line.startswith("#")
    ]


def test_sources_are_scanned():
    names = {p.relative_to(ROOT).parts[0] for p, _ in _sources()}
    assert {"sb3_colregs", "tests", "README.md"} <= names, names


def test_cited_docs_exist():
    missing = [
        f"{_where(path, text, m.start())}: {m.group(0)}"
        for path, text in _sources()
        for m in DOC_CITATION.finditer(text)
        if _doc_file(m.group(0)) is None
    ]
    assert not missing, "cited documentation files that do not exist in the repository:\n" + "\n".join(missing)


def test_no_citation_of_out_of_repo_names():
    found = sorted(
        (path.relative_to(ROOT).as_posix(), text.count("\n", 0, m.start()) + 1, m.group(0), kind)
        for path, text in _sources()
        if path.resolve() != SELF
        for kind, pattern in OLD_CITATIONS
        for m in pattern.finditer(text)
    )
    assert not found, (
        "citations of documentation outside the repository (use docs/design.md, docs/reference/colregs.md, "
        "docs/reference/vessels.md, docs/reference/imazu.json):\n"
        + "\n".join(f"{f}:{line}: {cited!r} ({kind})" for f, line, cited, kind in found)
    )


def test_cited_sections_are_headings():
    bad = []
    for path, text in _sources():
        for m in SECTION_CITATION.finditer(text):
            doc = _doc_file(m.group(1))
            if doc is None:
                continue  # reported by test_cited_docs_exist
            name = " ".join(m.group(2).split()).lower()
            if not any(h.startswith(name) for h in _headings(doc)):
                bad.append(f"{_where(path, text, m.start())}: {m.group(1)} {m.group(2)!r}")
    assert not bad, "cited sections that are not headings of the cited file:\n" + "\n".join(bad)


def test_imazu_table_in_docs_matches_package_data():
    docs = json.loads((ROOT / "docs/reference/imazu.json").read_text(encoding="utf-8"))
    package = json.loads((ROOT / "sb3_colregs/data/imazu.json").read_text(encoding="utf-8"))
    cases = docs["cases"]
    assert len(cases) == 22
    assert [c["case"] for c in cases] == list(range(1, 23))
    assert all(c["n_targets"] == len(c["targets"]) >= 1 for c in cases)
    assert docs == package, "docs/reference/imazu.json differs from sb3_colregs/data/imazu.json"
