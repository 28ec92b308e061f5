"""The README is for users: at most 300 lines, no development history, its two commands the ones CI runs.

ROS-free and fast: reads README.md, docs/, bench/, config/, ``run`` and ``.ci/run``, and runs
``./run help`` (which only prints the usage, no setup).
"""

from __future__ import annotations

import re
import shlex
import subprocess
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
README = REPO_ROOT / "README.md"
MAX_README_LINES = 300
QUICK_START = ["./run demo", "./run test"]

# Numbered work sessions, as the before-stop hook greps them, in every user-facing tree.
SESSION_NUMBERS = re.compile(r"session[ -]?[0-9]+|sessions? [0-9]+|the session notes", re.IGNORECASE)
# A commit hash: 7-40 hex characters with at least one digit and one letter.
COMMIT_HASH = r"\b(?=[0-9a-f]*[0-9])(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}\b"
# Words that tell the story of the code's development rather than how to use it.
HISTORY = {
    "a work session": r"\bsessions?\b",
    "'used to'": r"\bused to\b",
    "'no longer'": r"\bno longer\b",
    "'earlier'": r"\bearlier\b",
    "'old'": r"\bold\b",
    "a numbered round of work": r"\brounds?\b",
    "'now' (the product as it is needs no 'now')": r"\bnow\b",
    "'before <a change>'": r"\bbefore (?:the |its |this |that )?(?:compiled )?"
    r"(?:kernels?|changes?|code|version|fix|commit|merge|refactor|rewrite|session)\b",
    "a commit hash": COMMIT_HASH,
}
# In docs/ the words above also have user meanings (a robot's session, 'before launching'); these do not.
DOCS_HISTORY = {k: HISTORY[k] for k in ("'used to'", "'no longer'", "a commit hash")}


def _hits(path: Path, patterns: dict[str, str]) -> list[str]:
    """``file:line: what`` for every line of ``path`` matching one of ``patterns`` (case-insensitive)."""
    hits = []
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        for what, pattern in patterns.items():
            if re.search(pattern, line, re.IGNORECASE):
                hits.append(f"{path.relative_to(REPO_ROOT)}:{n}: {what}: {line.strip()[:100]}")
    return hits


def _first_bash_block_after(text: str, heading: str) -> list[str]:
    """The lines of the first fenced bash block after the Markdown heading ``heading``."""
    start = text.index(f"\n{heading}\n")
    block = re.search(r"```bash\n(.*?)```", text[start:], re.DOTALL)
    assert block, f"README.md: no ```bash block after {heading!r}"
    return [line.strip() for line in block.group(1).splitlines() if line.strip()]


def test_readme_is_at_most_300_lines() -> None:
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_README_LINES, (
        f"README.md has {n} lines, more than {MAX_README_LINES}: move long material into docs/"
    )


def test_readme_tells_no_development_history() -> None:
    hits = _hits(README, HISTORY)
    assert not hits, "README.md describes the product for users, not its history:\n" + "\n".join(hits)


def test_docs_tell_no_development_history() -> None:
    hits = [h for p in sorted((REPO_ROOT / "docs").glob("*.md")) for h in _hits(p, DOCS_HISTORY)]
    assert not hits, "docs/ describe the product, not its history:\n" + "\n".join(hits)


@pytest.mark.parametrize("tree", ["README.md", "docs", "bench", "config"])
def test_no_session_numbers(tree: str) -> None:
    root = REPO_ROOT / tree
    files = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file())
    hits = []
    for path in files:
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue  # images
        hits += [
            f"{path.relative_to(REPO_ROOT)}:{n}: {line.strip()[:100]}"
            for n, line in enumerate(text.splitlines(), 1)
            if SESSION_NUMBERS.search(line)
        ]
    assert not hits, "numbered work sessions in user-facing files:\n" + "\n".join(hits)


def test_readme_quick_start_is_demo_and_test() -> None:
    commands = _first_bash_block_after(README.read_text(encoding="utf-8"), "## Quick start")
    assert commands == QUICK_START, f"README.md, Quick start: {commands}, expected {QUICK_START}"


def test_ci_runs_the_readme_test_command() -> None:
    """.ci/run's one ./run invocation is the README's test command, with no extra arguments."""
    lines = [
        line.strip()
        for line in (REPO_ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
        if line.strip() and not line.strip().startswith("#")
    ]
    runs = [line for line in lines if shlex.split(line)[0] == "./run"]
    assert runs == [QUICK_START[1]], f".ci/run invokes {runs}; the README's test command: {QUICK_START[1]!r}"


def test_run_offers_the_readme_commands() -> None:
    """``./run help`` (usage only, no setup) lists both subcommands of the README's quick start."""
    out = subprocess.run(
        ["bash", str(REPO_ROOT / "run"), "help"], capture_output=True, text=True, timeout=30, check=True
    ).stdout
    listed = {" ".join(line.split()[:2]) for line in out.splitlines() if line.strip().startswith("./run ")}
    missing = [c for c in QUICK_START if c not in listed]
    assert not missing, f"./run help does not list {missing}:\n{out}"


def test_readme_links_resolve() -> None:
    """Every relative link and image of the README names a file of this tree."""
    text = README.read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    local = [t for t in targets if "://" not in t]
    assert local, "README.md links no docs"
    missing = [t for t in local if not (REPO_ROOT / t).exists()]
    assert not missing, f"README.md links files that do not exist: {missing}"
