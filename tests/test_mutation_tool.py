"""tools/mutation.py's quick mode in a scratch git repository: an untested branch in association.py fails it.

The scratch repository holds the real ``akkf_plugin/association.py`` and ``tools/mutation.py`` with a one-file
``[tool.mutmut]`` configuration; the change adds a branch to ``fuse_score_entries``. Needs mutmut (the ``dev`` extra).
"""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MUTMUT = shutil.which("mutmut", path=str(Path(sys.executable).parent)) or shutil.which("mutmut")
pytestmark = pytest.mark.skipif(MUTMUT is None or shutil.which("git") is None,
                                reason="needs mutmut (pip install -e '.[dev]') and git")

PYPROJECT = """\
[tool.mutmut]
source_paths = ["akkf_plugin"]
only_mutate = ["akkf_plugin/association.py"]
pytest_add_cli_args = ["-p", "no:cacheprovider", "-q"]
pytest_add_cli_args_test_selection = ["tests"]
"""
# kills every mutant of today's fuse_score_entries: 1 - (1 - 0.25) * 0.5 = 0.625
FUSE_TEST = """\
import numpy as np
from akkf_plugin.association import fuse_score_entries


def test_fuse():
    assert np.allclose(fuse_score_entries(np.array([0.25, 0.5]), np.array([0.5, 0.8])), [0.625, 0.6])
"""
FUSED = "    return 1 - (1 - cost) * scores\n"
FUSE_DOC = "Score fusion"  # the start of fuse_score_entries' docstring
BRANCH = """\
    if np.max(scores) > 1:  # scores given in percent
        scores = scores / 100
"""
# the killing test of the branch: a maximum between 1 and 2 is rescaled (> 2 would not), a maximum of 1 is not
BRANCH_TEST = """\
import numpy as np
from akkf_plugin.association import fuse_score_entries


def test_percent_scores_are_rescaled():
    assert np.allclose(fuse_score_entries(np.array([0.25, 0.5]), np.array([2.0, 1.0])), [0.985, 0.995])


def test_a_score_of_one_is_a_fraction():
    assert np.allclose(fuse_score_entries(np.array([0.25]), np.array([1.0])), [0.25])
"""


def git(repo: Path, *args: str) -> None:
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=repo, check=True,
                   capture_output=True)


def quick(repo: Path, base: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "tools/mutation.py", "--changed", base, "--workers", "2"], cwd=repo,
                          text=True, capture_output=True, timeout=300, check=False)


def load_tool():
    """tools/mutation.py as a module (tools/ is not a package)."""
    spec = importlib.util.spec_from_file_location("mutation_tool", ROOT / "tools" / "mutation.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


PROSE = '''\
"""Module docstring."""
import numpy as np


def f(x):
    """One line
    and another."""
    # a comment
    y = x + 1  # a trailing comment

    return np.sqrt(y)


def g():
    """A docstring and code on one line."""; return 1
'''


def test_code_lines_leave_out_docstrings_comments_and_blank_lines():
    assert load_tool().code_lines(PROSE) == {2, 5, 9, 11, 14, 15}


def test_changed_lines_count_code_and_the_neighbours_of_a_deletion():
    tool = load_tool()
    # lines 6-8 changed (docstring and comment), line 9 changed (code), a deletion after line 7
    diff = "@@ -6,3 +6,3 @@\n@@ -10 +9 @@\n@@ -12,2 +7,0 @@\n"
    assert tool.changed_lines(diff, PROSE) == {7, 8, 9}  # code line 9; 7 and 8 beside the deletion
    assert tool.changed_lines(diff) == {6, 7, 8, 9}  # without the source every added or changed line counts


def test_quick_mode_fails_on_an_untested_branch_and_passes_with_its_test(tmp_path):
    repo = tmp_path / "repo"
    for sub in ("akkf_plugin", "tools", "tests"):
        (repo / sub).mkdir(parents=True)
    (repo / "akkf_plugin" / "__init__.py").write_text("")
    shutil.copy(ROOT / "akkf_plugin" / "association.py", repo / "akkf_plugin" / "association.py")
    shutil.copy(ROOT / "tools" / "mutation.py", repo / "tools" / "mutation.py")
    (repo / "pyproject.toml").write_text(PYPROJECT)
    (repo / "tests" / "test_fuse.py").write_text(FUSE_TEST)
    (repo / ".gitignore").write_text("mutants/\n__pycache__/\n")
    git(repo, "init", "-q")
    git(repo, "add", ".")
    git(repo, "commit", "-q", "-m", "base")

    unchanged = quick(repo, "HEAD")
    assert unchanged.returncode == 0, unchanged.stdout + unchanged.stderr
    assert "no mutated function changed" in unchanged.stdout

    module = repo / "akkf_plugin" / "association.py"
    source = module.read_text()
    assert source.count(FUSE_DOC) == 1 and source.count(FUSED) == 1
    module.write_text(source.replace(FUSE_DOC, "The score fusion").replace(FUSED, "    # both libraries'\n" + FUSED))
    git(repo, "commit", "-q", "-am", "prose only")
    prose = quick(repo, "HEAD~1")  # a docstring and a comment: mutmut makes the same mutants, nothing to run
    assert prose.returncode == 0, prose.stdout + prose.stderr
    assert "no mutated function changed" in prose.stdout

    module = repo / "akkf_plugin" / "association.py"
    source = module.read_text()
    assert source.count(FUSED) == 1
    module.write_text(source.replace(FUSED, BRANCH + FUSED))
    git(repo, "commit", "-q", "-am", "percent scores")

    untested = quick(repo, "HEAD~1")
    assert untested.returncode == 1, untested.stdout + untested.stderr
    assert "akkf_plugin.association.x_fuse_score_entries" in untested.stdout
    assert "FAIL:" in untested.stdout and "x_fuse_score_entries__mutmut_" in untested.stdout
    assert "x_gating_applies" not in untested.stdout  # only the changed function is mutated

    (repo / "tests" / "test_percent.py").write_text(textwrap.dedent(BRANCH_TEST))
    tested = quick(repo, "HEAD~1")
    assert tested.returncode == 0, tested.stdout + tested.stderr
    assert "FAIL:" not in tested.stdout and "mutation score 100.0%" in tested.stdout
