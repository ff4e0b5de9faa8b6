"""The user docs describe the code as it is, and every page and file they point to exists.

The user docs are README.md, every page under docs/ except the decision
records (which are dated history on purpose), and the plugins' READMEs. They
hold no session words, commit hashes, dated screens or references to a design
document outside the repository: history lives in docs/decisions/
(docs/decisions/0077-user-docs-hold-no-history.md). In those pages and in the
decision records, every markdown link to a local file, every anchor into a
page, and every repository path in code spans and code blocks must exist.
"""

from __future__ import annotations

import fnmatch
import re
from collections import Counter
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DECISIONS = REPO / "docs" / "decisions"

#: Pages other branches write, linked from here before they land; the entry goes once they exist.
#: Generated pages whose provenance section names commits by design, and the heading that starts it.
PROVENANCE = {"docs/reproduction.md": "## Provenance"}

SESSION = re.compile(r"\bsessions?\b", re.IGNORECASE)
# 7-40 hex digits with at least one digit and one letter: what a commit hash looks like, and not a seed or a word
HASH = re.compile(r"(?<![0-9A-Za-z_])(?=[0-9a-f]*[0-9])(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}(?![0-9A-Za-z_])")
DATE = re.compile(r"(?<![\d.])(?:19|20)\d{2}-\d{2}(?:-\d{2})?(?![\d])")
DESIGN = re.compile(r"\bDESIGN\b")
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)|!\[[^\]]*\]\(([^)\s]+)\)")
CODE_SPAN = re.compile(r"`([^`\n]+)`")
FENCE = re.compile(r"^\s*(```|~~~)")
#: Top-level entries of the repository: a token starting with one of these and a slash is a repository path.
#: What a checkout leaves out of the repository (runs, builds): a page's ``runs/...`` is an output, wherever one lies.
_IGNORED = [line.strip().rstrip("/") for line in (REPO / ".gitignore").read_text(encoding="utf-8").splitlines()
            if line.strip() and not line.startswith("#")] if (REPO / ".gitignore").exists() else []
TOP_LEVEL = sorted(p.name for p in REPO.iterdir() if (not p.name.startswith(".") or p.name == ".ci")
                   and not any(fnmatch.fnmatch(p.name, pattern) for pattern in _IGNORED))


def user_docs() -> list[Path]:
    pages = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md")), *sorted(REPO.glob("plugins/*/README.md"))]
    return [p for p in pages if DECISIONS not in p.parents and ".venv" not in p.parts]


def _name(path: Path) -> str:
    return path.relative_to(REPO).as_posix()


def _prose_and_code(text: str) -> tuple[list[tuple[int, str]], list[tuple[int, str]]]:
    """(lines outside code blocks, lines inside them), each with its line number."""
    prose, code, fenced = [], [], False
    for number, line in enumerate(text.splitlines(), start=1):
        if FENCE.match(line):
            fenced = not fenced
            continue
        (code if fenced else prose).append((number, line))
    return prose, code


def _checked_text(path: Path) -> str:
    """The page's text, without the section that may name commits (generated pages only)."""
    text = path.read_text(encoding="utf-8")
    heading = PROVENANCE.get(_name(path))
    return text.split(heading)[0] if heading and heading in text else text


def slugs(path: Path) -> set[str]:
    """The anchors of a markdown page's headings, as GitHub makes them."""
    prose, _ = _prose_and_code(path.read_text(encoding="utf-8"))
    seen: Counter[str] = Counter()
    out = set()
    for _, line in prose:
        match = re.match(r"^(#{1,6})\s+(.*?)\s*#*\s*$", line)
        if not match:
            continue
        slug = re.sub(r"[^\w\- ]", "", match.group(2).lower()).replace(" ", "-")
        out.add(slug if not seen[slug] else f"{slug}-{seen[slug]}")
        seen[slug] += 1
    return out


def _exists(target: Path) -> bool:
    return target.exists()


def broken_links(path: Path) -> list[str]:
    """Markdown links and images of ``path`` to local files (or anchors) that do not exist."""
    prose, _ = _prose_and_code(path.read_text(encoding="utf-8"))
    problems = []
    for number, line in prose:
        for match in LINK.finditer(line):
            target = match.group(1) or match.group(2)
            if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
                continue
            file_part, _, anchor = target.partition("#")
            resolved = (path.parent / file_part).resolve() if file_part else path.resolve()
            if REPO != resolved and REPO not in resolved.parents:
                problems.append(f"{_name(path)}:{number}: {target} points outside the repository")
            elif not _exists(resolved):
                problems.append(f"{_name(path)}:{number}: {target}: no such file")
            elif anchor and resolved.suffix == ".md" and resolved.exists() and anchor not in slugs(resolved):
                problems.append(f"{_name(path)}:{number}: {target}: no heading with anchor #{anchor}")
    return problems


def _repo_paths(fragment: str) -> list[str]:
    """The tokens of a code span or code line that name a file or folder of this repository."""
    found = []
    for token in re.split(r"[\s=,;()'\"]+", fragment):
        token = token.strip().rstrip(".:`")
        if not token or any(c in token for c in "*<>{}[]$|"):
            continue  # a pattern or a placeholder, not a path
        head = token.split("/")[0]
        if head in TOP_LEVEL and ("/" in token or (REPO / head).is_file()):
            found.append(token.split("::")[0].split("@")[0])
    return found


def missing_paths(path: Path) -> list[str]:
    """Repository paths named in code spans and code blocks of ``path`` that exist neither from the
    repository's root nor from the page's folder."""
    prose, code = _prose_and_code(path.read_text(encoding="utf-8"))
    problems = []
    fragments = [(n, span) for n, line in prose for span in CODE_SPAN.findall(line)] + code
    for number, fragment in fragments:
        for token in _repo_paths(fragment):
            # from the repository's root, or from the page's folder (a plugin's README names its own files)
            if not ((REPO / token).exists() or (path.parent / token).exists()):
                problems.append(f"{_name(path)}:{number}: {token}: not in the repository")
    return problems


PAGES = user_docs()
#: Links and paths are checked in the decision records too: a record that points to a page that is gone misleads.
LINKED = [*PAGES, *sorted(DECISIONS.glob("*.md"))]


@pytest.mark.parametrize("path", PAGES, ids=_name)
def test_a_page_holds_no_history(path):
    problems = []
    for number, line in enumerate(_checked_text(path).splitlines(), start=1):
        for pattern, what in ((SESSION, "a session word"), (HASH, "a commit hash"), (DATE, "a dated screen"),
                              (DESIGN, "a design document outside the repository")):
            problems += [f"{_name(path)}:{number}: {what}: {m.group(0)!r}" for m in pattern.finditer(line)]
        if "../shared/" in line:
            problems.append(f"{_name(path)}:{number}: a path outside the repository: ../shared/")
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("path", LINKED, ids=_name)
def test_every_link_of_a_page_exists(path):
    problems = broken_links(path)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("path", LINKED, ids=_name)
def test_every_repository_path_a_page_names_exists(path):
    problems = missing_paths(path)
    assert not problems, "\n".join(problems)


def test_the_checks_catch_what_they_are_for(tmp_path, monkeypatch):
    """Each rule on a page that breaks it: history, a dead link, a dead anchor, a missing path."""
    page = REPO / "docs" / "concepts.md"
    assert "the-hierarchy-update-algorithm-1" in slugs(page) and "the-judges" in slugs(page)
    for text in ("measured this session", "since `a13dfdc`", "screened on 2026-12-18", "DESIGN §6"):
        assert any(p.search(text) for p in (SESSION, HASH, DATE, DESIGN)), text
    for text in ("seed 3757552657", "a decade of 1400–2700 iterations", "the added offset", "`deadbeef`"):
        assert not any(p.search(text) for p in (SESSION, HASH, DATE, DESIGN)), text
    fake = REPO / "docs" / "_probe_for_test_docs.md"
    monkeypatch.setattr(Path, "read_text", lambda self, encoding=None: (
        "[a](concepts.md#no-such-heading) [b](gone.md) [c](../../shared/x.md)\n"
        "see `docs/gone.md` and `specs/paper-chime.yaml`\n```bash\nchime run specs/nothing.yaml\n```\n"
        if self == fake else Path.read_bytes(self).decode(encoding or "utf-8")))
    links = broken_links(fake)
    assert len(links) == 3 and "no heading with anchor #no-such-heading" in links[0]
    assert "gone.md: no such file" in links[1] and "outside the repository" in links[2]
    assert [p.split(": ")[1] for p in missing_paths(fake)] == ["docs/gone.md", "specs/nothing.yaml"]


def test_the_decision_index_lists_every_record():
    """docs/decisions/README.md indexes every record: a record left out of it is found by no reader."""
    index = (DECISIONS / "README.md").read_text(encoding="utf-8")
    records = sorted(p.name for p in DECISIONS.glob("[0-9][0-9][0-9][0-9]-*.md"))
    missing = [name for name in records if f"({name})" not in index]
    assert not missing, f"records missing from docs/decisions/README.md: {missing}"
