"""Relative links of the Markdown documentation point at something that exists.

For ``README.md`` and every ``docs/**/*.md``, each relative link — inline ``[text](path#anchor)``, ``(#anchor)``,
an image ``![alt](path)`` or a reference definition ``[label]: path`` — outside fenced code blocks and inline code
must name a file or folder of the repository (resolved from the linking file's folder), and an anchor into a
Markdown file (``#anchor`` alone means the linking file) must be the GitHub slug of one of its headings.
Links with a scheme (``https:``, ``mailto:``, …) are not checked.

:func:`github_slug` follows GitHub's heading anchors (github-slugger, as used on github.com):

1. the heading's *rendered* text: inline-code backticks dropped (their content kept as written), backslash
   escapes resolved (``D\\* Lite`` → ``D* Lite``), links and images reduced to their text, HTML tags and ``_`` /
   ``*`` emphasis markers dropped (an underscore inside a word or inside code stays);
2. lower-cased;
3. every character removed that is not a letter, a combining mark, a digit, a connector punctuation (``_``), a
   space or a hyphen-minus ``-`` (so ``:``, ``,``, ``.``, ``(``, ``)``, ``#``, ``*``, ``/``, backticks, the en
   dash ``–`` and emoji go; non-ASCII letters such as ``ü`` stay);
4. every space replaced by ``-`` (not collapsed: ``python -m`` → ``python--m``);
5. the n-th repeat of a slug in one file gets ``-n`` appended (``results``, ``results-1``, …).

Headings are ATX headings (``#`` … ``######``; the repository has no setext headings); ``<a name="…">`` and
``id="…"`` in the file count as anchors too.
"""

from __future__ import annotations

import re
import unicodedata
from pathlib import Path
from urllib.parse import unquote

import pytest

ROOT = Path(__file__).resolve().parent.parent

FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
ATX = re.compile(r"^ {0,3}(#{1,6})(?:[ \t]+(.*?))?(?:[ \t]+#+)?[ \t]*$")
#: An inline code span, not crossing a blank line.
CODE_SPAN = re.compile(r"(`+)((?:(?!\n[ \t]*\n).)+?)(?<!`)\1(?!`)", re.S)
HTML_ANCHOR = re.compile(r"<a\s[^>]*\bname=\"([^\"]+)\"|\bid=\"([^\"]+)\"")
REF_DEFINITION = re.compile(r"^ {0,3}\[[^\]]+\]:[ \t]*<?([^\s>]+)>?", re.M)
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:|^//")


def _rendered(text: str) -> str:
    """The text GitHub renders for a heading's Markdown (step 1 of the module docstring)."""
    out, pos = [], 0
    for m in CODE_SPAN.finditer(text):
        out.append(_rendered_prose(text[pos:m.start()]))
        out.append(m.group(2).strip() if m.group(2).strip() else m.group(2))
        pos = m.end()
    out.append(_rendered_prose(text[pos:]))
    return "".join(out)


def _rendered_prose(text: str) -> str:
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)  # links and images -> their text
    text = re.sub(r"<[^>]+>", "", text)  # HTML tags
    text = re.sub(r"(?<![\w\\])_+|(?<!\\)_+(?!\w)", "", text)  # _emphasis_ markers (not snake_case)
    text = re.sub(r"(?<!\\)\*+", "", text)  # *emphasis* markers
    return re.sub(r"\\([!-/:-@\[-`{-~])", r"\1", text)  # backslash escapes


def _keep(c: str) -> bool:
    return c in " -" or unicodedata.category(c)[0] in "LMN" or unicodedata.category(c) == "Pc"


def github_slug(heading: str) -> str:
    """GitHub's anchor for a heading's Markdown text, before de-duplication (module docstring, steps 1–4)."""
    return "".join(c for c in _rendered(heading.strip()).lower() if _keep(c)).replace(" ", "-")


def _blank_code(text: str) -> str:
    """``text`` with fenced code blocks and inline code spans blanked (line numbers kept)."""
    lines, fence = [], None
    for line in text.split("\n"):
        m = FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)
            lines.append("")
        elif fence is not None:
            if m and m.group(1)[0] == fence[0] and len(m.group(1)) >= len(fence) and not line.strip(fence[0] + " "):
                fence = None
            lines.append("")
        else:
            lines.append(line)
    return CODE_SPAN.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), "\n".join(lines))


def anchors(text: str) -> set[str]:
    """Every anchor a Markdown text defines: its headings' slugs (de-duplicated as GitHub does) and HTML anchors."""
    seen: dict[str, int] = {}
    out: set[str] = set()
    fence = None
    for line in text.split("\n"):
        m = FENCE.match(line)
        if fence is None and m:
            fence = m.group(1)
            continue
        if fence is not None:
            if m and m.group(1)[0] == fence[0] and len(m.group(1)) >= len(fence) and not line.strip(fence[0] + " "):
                fence = None
            continue
        h = ATX.match(line)
        if h:
            slug = github_slug(h.group(2) or "")
            n = seen.get(slug, 0)
            seen[slug] = n + 1
            out.add(slug if n == 0 else f"{slug}-{n}")
    for m in HTML_ANCHOR.finditer(_blank_code(text)):
        out.add(m.group(1) or m.group(2))
    return out


def _destinations(text: str) -> list[tuple[int, str]]:
    """(line, destination) of every inline link, image and reference definition outside code."""
    body = _blank_code(text)
    found = []
    for m in re.finditer(r"\]\(", body):
        i, depth = m.end(), 0
        while i < len(body) and body[i] not in " \t\n" and not (body[i] == ")" and depth == 0):
            depth += {"(": 1, ")": -1}.get(body[i], 0)
            i += 1
        dest = body[m.end():i].strip("<>")
        found.append((body.count("\n", 0, m.start()) + 1, dest))
    for m in REF_DEFINITION.finditer(body):
        found.append((body.count("\n", 0, m.start()) + 1, m.group(1)))
    return found


def broken_links(doc: Path, root: Path = ROOT) -> list[str]:
    """Messages for the relative links of ``doc`` whose file or heading anchor does not exist."""
    text = doc.read_text(encoding="utf-8")
    bad = []
    for line, dest in _destinations(text):
        if not dest or SCHEME.match(dest):
            continue
        path, _, anchor = dest.partition("#")
        target = (doc.parent / unquote(path)).resolve() if path else doc.resolve()
        where = f"{doc.relative_to(root).as_posix()}:{line}: ({dest})"
        if not target.is_relative_to(root.resolve()) or not target.exists():
            bad.append(f"{where}: no such file")
        elif anchor and target.suffix == ".md" and unquote(anchor) not in anchors(target.read_text(encoding="utf-8")):
            bad.append(f"{where}: no heading with this anchor in {target.relative_to(root.resolve()).as_posix()}")
    return bad


def _documents() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


@pytest.mark.parametrize(("heading", "slug"), [
    ("Simulator speed", "simulator-speed"),
    ("TE-SAC on the role-aware stack: learning the rules", "te-sac-on-the-role-aware-stack-learning-the-rules"),
    ("Global planner (D\\* Lite)", "global-planner-d-lite"),
    ("D\\* Lite", "d-lite"),
    ("Training TE-SAC on the 2-core machine (curriculum stage 1, `ColregsStatic-v0`)",
     "training-te-sac-on-the-2-core-machine-curriculum-stage-1-colregsstatic-v0"),
    ("Team training: one shared TE-SAC, the adversary pool, curriculum phases 3–4",
     "team-training-one-shared-te-sac-the-adversary-pool-curriculum-phases-34"),
    ("Evaluating team policies: `python -m sb3_colregs.evaluate` on a team task",
     "evaluating-team-policies-python--m-sb3_colregsevaluate-on-a-team-task"),
    ("Cost of a gradient step (issue #13, item 1)", "cost-of-a-gradient-step-issue-13-item-1"),
    ("Heuristic-vs-heuristic baselines (area defense 2 v 2)", "heuristic-vs-heuristic-baselines-area-defense-2-v-2"),
    ("**Bold** and _emphasis_ in [a link](https://example.org)", "bold-and-emphasis-in-a-link"),
    ("snake_case and `__dunder__` stay", "snake_case-and-__dunder__-stay"),
    ("Über die Straße 🚢 !", "über-die-straße--"),
])
def test_github_slug(heading, slug):
    assert github_slug(heading) == slug


def test_repeated_headings_and_code_blocks():
    text = "# Results\n\n```bash\n# not a heading\n```\n\n## Results\n### Results\n<a name=\"here\"></a>\n"
    assert anchors(text) == {"results", "results-1", "results-2", "here"}


def test_the_checker_finds_broken_links(tmp_path):
    (tmp_path / "guide").mkdir()
    (tmp_path / "guide" / "other.md").write_text("# Other\n\n## Simulator speed\n", encoding="utf-8")
    (tmp_path / "img.png").write_bytes(b"")
    doc = tmp_path / "README.md"
    doc.write_text(
        "# Top\n\n## Quick tour\n\n"
        "[ok](#quick-tour) [ok](guide/other.md#simulator-speed) ![ok](img.png) [ok](guide/other.md)\n"
        "[ok](https://example.org/#nowhere) `[code](#not-checked)`\n\n"
        "[bad anchor](#quick-tours) [bad anchor](guide/other.md#simulator-speeds)\n"
        "[bad file](guide/missing.md) [bad file](../outside.md)\n\n[ref]: guide/gone.md\n",
        encoding="utf-8",
    )
    bad = broken_links(doc, root=tmp_path)
    assert [b.split(": ", 1)[0] for b in bad] == ["README.md:8", "README.md:8", "README.md:9", "README.md:9",
                                                   "README.md:11"], bad
    assert sum("no such file" in b for b in bad) == 3 and sum("no heading" in b for b in bad) == 2


def test_documents_are_found():
    names = {p.relative_to(ROOT).as_posix() for p in _documents()}
    assert {"README.md", "docs/results.md", "docs/design.md"} <= names, names


@pytest.mark.parametrize("doc", _documents(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_resolve(doc):
    bad = broken_links(doc)
    assert not bad, "broken links:\n" + "\n".join(bad)
