"""The repository and its installed package stand alone (issue 32 item 7): no tracked file
outside tests/ and .ci/ refers to a file beyond the repository (the rig specification is
the project's own copy in docs/spec/), and every relative link of README.md and
docs/**/*.md names a file that exists."""
import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
# a path that climbs out of the repository to the shared specification or data
OUTSIDE = re.compile(r"\.\./shared|\.\./\.\./spec|shared/spec|/work/shared")
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def tracked_files() -> list[str]:
    out = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True)
    if out.returncode != 0:
        pytest.skip("not a git checkout")
    return [f for f in out.stdout.splitlines() if not f.startswith(("tests/", ".ci/"))]


def test_no_tracked_file_refers_beyond_the_repository():
    hits = []
    for name in tracked_files():
        path = REPO / name
        if not path.is_file():
            continue   # deleted in the work tree, not yet committed
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue   # binary
        hits += [f"{name}:{n}: {line.strip()}" for n, line in enumerate(text.splitlines(), 1)
                 if OUTSIDE.search(line)]
    assert hits == []


def markdown_files() -> list[Path]:
    return [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]


def relative_links(path: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)   # not code blocks
    links = [m.group(1) for m in LINK.finditer(text)]
    return [link for link in links if not re.match(r"[a-z][a-z0-9+.-]*:|#", link)]   # no URLs, anchors


def test_every_relative_markdown_link_names_an_existing_file():
    broken = []
    for path in markdown_files():
        for link in relative_links(path):
            target = (path.parent / link.split("#")[0]).resolve()
            if not target.exists():
                broken.append(f"{path.relative_to(REPO)}: {link}")
    assert broken == []


def test_the_links_are_checked_at_all():
    """The scan finds the links it is meant to check (a regex that matched nothing would
    pass the test above)."""
    assert "docs/spec/cli-contract.md" in relative_links(REPO / "README.md")
    assert "spec/physics.md" in relative_links(REPO / "docs" / "severity.md")


def test_the_specification_is_the_projects_copy():
    for name in ("physics.md", "drop-record.md", "cli-contract.md"):
        head = (REPO / "docs" / "spec" / name).read_text(encoding="utf-8")[:200]
        assert "the project's copy of the rig specification, version as of 0.4.0, 2026-12-24" in head.lower()
    assert (REPO / "rotordrop" / "rigs" / "reference.toml").is_file()   # the spec's reference rig
