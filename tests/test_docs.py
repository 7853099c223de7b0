"""README.md is the front door and docs/ holds the rest: the README stays short, every relative link
in it and in docs/*.md resolves (a file, and for `#anchor` a heading of that file), its test command
is the one .ci/run runs, and every docs page is reachable from it. Reads files only: no fixtures."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
PAGES = [README, *DOCS]
MAX_README_LINES = 200

FENCE = re.compile(r"^(```|~~~).*?^\1\s*$", re.S | re.M)
CODE_SPAN = re.compile(r"(`+).+?\1", re.S)
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*#*\s*$", re.M)


def prose(text: str) -> str:
    """The Markdown without fenced code blocks and code spans, where brackets are not links."""
    return CODE_SPAN.sub("", FENCE.sub("", text))


def links(page: Path) -> list[str]:
    return LINK.findall(prose(page.read_text()))


def is_relative(target: str) -> bool:
    return not re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I) and not target.startswith("//")


def anchors(page: Path) -> set[str]:
    """GitHub's heading ids: lower case, punctuation dropped, spaces to hyphens, repeats numbered."""
    seen: dict[str, int] = {}
    out = set()
    for title in HEADING.findall(FENCE.sub("", page.read_text())):
        slug = re.sub(r"[^\w\- ]", "", title.strip().lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        out.add(slug if n == 0 else f"{slug}-{n}")
    return out


def resolve(page: Path, target: str) -> tuple[Path, str]:
    path, _, anchor = target.partition("#")
    return ((page.parent / path).resolve() if path else page), anchor


def test_readme_is_at_most_200_lines():
    n = len(README.read_text().splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines; move detail to docs/ (at most {MAX_README_LINES})"


def test_there_are_docs_pages():
    assert DOCS, "docs/*.md is empty"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page):
    broken = []
    for target in links(page):
        if not is_relative(target):
            continue
        path, anchor = resolve(page, target)
        if not path.exists():
            broken.append(f"{target}: no file {path}")
        elif anchor and path.suffix == ".md" and anchor.lower() not in anchors(path):
            broken.append(f"{target}: no heading #{anchor} in {path.name}")
    assert not broken, f"{page.relative_to(ROOT)}: " + "; ".join(broken)


def test_every_docs_page_is_linked_from_the_readme():
    linked = {resolve(README, t)[0] for t in links(README) if is_relative(t)}
    missing = [p.relative_to(ROOT).as_posix() for p in DOCS if p.resolve() not in linked]
    assert not missing, f"docs pages the README does not link: {missing}"


def _two_commands() -> list[str]:
    """The commands of the README's first code block under "Two commands", comments dropped."""
    text = README.read_text()
    section = text.split("## Two commands", 1)
    assert len(section) == 2, 'README has no "## Two commands" section'
    block = re.search(r"```\w*\n(.*?)```", section[1], re.S)
    assert block, 'no code block under "## Two commands"'
    return [line.split(" #", 1)[0].strip() for line in block.group(1).splitlines() if line.strip()]


def _ci_commands() -> list[str]:
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    return [line.strip() for line in lines if line.strip() and not line.lstrip().startswith("#")]


def test_the_readmes_test_command_is_what_ci_runs():
    commands = _two_commands()
    assert len(commands) == 2, commands
    assert commands[1] == _ci_commands()[-1]


def test_the_readmes_setup_command_is_the_setup_script_then_the_pipeline():
    setup = _two_commands()[0]
    assert setup.startswith("bash scripts/setup.sh && ") and setup.endswith("dvc repro"), setup
    assert "bash scripts/setup.sh" in _ci_commands()


def test_the_lines_other_tests_read_from_the_readme_are_there():
    text = README.read_text()
    exp_show = [line for line in text.splitlines() if line.strip().startswith("dvc exp show --no-pager --drop")]
    assert len(exp_show) == 1  # tests/test_user_paths.py runs it
    assert "/runs?workflowType=machine_learning" in text  # tests/test_user_paths.py opens it
