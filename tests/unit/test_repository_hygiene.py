"""The repository speaks of the software alone: no absolute paths of a development machine, no web
addresses of package indexes, no words about the development process, and nothing that needs a
folder outside the checkout. Scans every file git tracks (text files)."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# assembled from parts, so that this file does not match itself
PATTERNS = {
    "a development machine's path": r"(^|[^A-Za-z0-9_.])/(" + "work|farm|" + "root)/",
    "a package index's web address": r"https?://[^ )>]*(" + "pypi|npm|" + "debian)",
    "the development process": r"\b" + "stop" + r" [0-9]+\b|\b" + "this " + r"session\b",
    "a folder outside the checkout": r"\.\./" + "shared",
}


def _tracked() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout (the check runs on the repository, not on an installed copy)")
    return [ROOT / p for p in out.decode().split("\0") if p]


@pytest.mark.parametrize("what", list(PATTERNS))
def test_tracked_files_are_clean(what):
    rx = re.compile(PATTERNS[what])
    hits = []
    for path in _tracked():
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue                                   # binary (pictures, meshes)
        for n, line in enumerate(text.splitlines(), 1):
            if rx.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()[:100]}")
    assert not hits, f"{what} in {len(hits)} lines:\n" + "\n".join(hits[:20])


def test_the_code_passes_the_linter():
    """ruff, configured in pyproject.toml (line length 120, pycodestyle and pyflakes rules)."""
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "src", "tests", "benchmarks"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-1000:]
