"""The README is a one-page front door: short, its links resolve, its commands are CI's, its tables are generated."""

import importlib.util
import re
import shutil
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
DOCS = REPO / "docs"
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def report_module():
    path = REPO / "benchmarks" / "_report.py"
    if not path.is_file():
        pytest.skip("benchmarks/ is not next to the tests (installed from a wheel)")
    spec = importlib.util.spec_from_file_location("akkf_benchmarks_report", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def slug(heading: str) -> str:
    """GitHub's anchor of a markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def local_links(page: Path) -> list[tuple[Path, str]]:
    """(target file, anchor) of every relative link in ``page``; web links and pure anchors left out."""
    out = []
    for target in LINK.findall(page.read_text()):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        file, _, anchor = target.partition("#")
        out.append(((page.parent / file).resolve(), anchor))
    return out


def test_readme_is_at_most_200_lines():
    n = len(README.read_text().splitlines())
    assert n <= 200, f"README.md has {n} lines; move detail into a docs/ page"


def test_every_page_the_readme_links_to_exists():
    links = local_links(README)
    docs = [f for f, _ in links if DOCS in f.parents]
    assert len({f.name for f in docs}) >= 8, docs  # the front door points into docs/
    for file, _ in links:
        assert file.exists(), f"README.md links to {file.relative_to(REPO)}, which does not exist"


@pytest.mark.parametrize("page", sorted(p.name for p in DOCS.glob("*.md")) + ["../README.md", "../CHANGELOG.md"])
def test_links_and_anchors_of_each_page_resolve(page):
    for file, anchor in local_links(DOCS / page):
        assert file.exists(), f"{page} links to {file}, which does not exist"
        if anchor and file.suffix == ".md":
            anchors = {slug(h) for h in re.findall(r"^#+ (.+)$", file.read_text(), flags=re.M)}
            assert anchor in anchors, f"{page} links to {file.name}#{anchor}; its headings give {sorted(anchors)}"


def test_the_docs_index_links_every_page():
    linked = {f for f, _ in local_links(DOCS / "README.md")}
    pages = {p.resolve() for p in DOCS.iterdir() if p.suffix in {".md", ".json"} and p.name != "README.md"}
    assert pages - linked == set(), f"docs/README.md does not link {sorted(p.name for p in pages - linked)}"


def test_the_readme_set_up_and_test_commands_are_what_ci_runs():
    install = 'python3 -m venv .venv && . .venv/bin/activate && pip install -e ".[all,test]"'
    test = ". .venv/bin/activate && YOLO_OFFLINE=1 python -m pytest -n 2"
    blocks = re.findall(r"```bash\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks[:2] == [install + "\n", test + "\n"], blocks[:2]
    ci = (REPO / ".ci" / "run").read_text().splitlines()
    assert install in ci and test in ci


@pytest.mark.parametrize("name", ["swarm", "real", "peers"])
def test_readme_tables_are_cut_from_their_docs_pages(name):
    report = report_module()
    assert report.read_block(name, README) == report.README_TABLES[name](), (
        f"README's {name} table is stale: run python benchmarks/_report.py {name}")


def test_a_changed_docs_table_changes_the_readme_table(tmp_path):
    """Each small table follows its page: a new number on the page shows in the README block after the sync."""
    report = report_module()
    page = tmp_path / "results_real.md"
    row = "| hotspot (`--detector-args svanstrom_ir`) + akkf.yaml | "
    text = (DOCS / "results_real.md").read_text()
    hota = text.split(row, 1)[1].split(" |", 1)[0]  # the first row's HOTA, whatever today's figure is
    page.write_text(text.replace(row + hota + " |", row + "12.3 |", 1))
    readme = tmp_path / "README.md"
    shutil.copy(README, readme)
    report.README_TABLES = {**report.README_TABLES, "real": lambda: report.real_summary(page)}
    report.sync_readme("real", readme=readme)
    block = report.read_block("real", readme)
    assert row + "12.3 |" in block and row + hota + " |" not in block
    assert report.read_block("swarm", readme) == report.read_block("swarm", README)  # the others untouched


def test_sync_without_markers_is_an_error_naming_them(tmp_path):
    report = report_module()
    readme = tmp_path / "README.md"
    readme.write_text("# no tables here\n")
    with pytest.raises(ValueError, match="<!-- peers -->"):
        report.sync_readme("peers", readme=readme)
    assert readme.read_text() == "# no tables here\n"
