"""tools/mutation.py's quick mode in a scratch git repository: an untested branch in association.py fails it.

The scratch repository holds the real ``akkf_plugin/association.py`` and ``tools/mutation.py`` with a one-file
``[tool.mutmut]`` configuration; the change adds a branch to ``fuse_score_entries``. Needs mutmut (the ``dev`` extra).
"""

from __future__ import annotations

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
