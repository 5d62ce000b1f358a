"""The manual (docs/, mkdocs.yml) builds with ``mkdocs build --strict``, so a broken link, a
missing page or a page left out of the nav fails here; the README stays a front page; the
benchmark tables are written into docs/benchmarks.md by ``make bench``."""

import importlib.util
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
BENCH_PARTS = ("router", "slm", "wording", "kiosk", "scale", "languages", "distributed", "live", "venues")


def _mkdocs(config: Path, site: Path):
    if importlib.util.find_spec("mkdocs") is None:
        pytest.skip("mkdocs is not installed: `make test` installs it from requirements.lock (the docs extra)")
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(config), "--site-dir", str(site)],
                          capture_output=True, text=True, cwd=config.parent, env={"NO_MKDOCS_2_WARNING": "1", "PATH": ""},
                          timeout=600)


def test_the_manual_builds_strictly(tmp_path):
    done = _mkdocs(ROOT / "mkdocs.yml", tmp_path / "site")
    assert done.returncode == 0, done.stderr[-3000:]
    pages = {p.stem for p in DOCS.glob("*.md")}
    built = {p.stem for p in (tmp_path / "site").glob("*.html")}
    assert pages <= built, pages - built
    assert "g2g_build.routing.pieces" in (tmp_path / "site" / "api.html").read_text()     # the API from the docstrings


def _copy(tmp_path) -> Path:
    """mkdocs.yml and docs/ in tmp_path, the API page without its modules (fast), the hook kept."""
    (tmp_path / "tools").mkdir()
    shutil.copy(ROOT / "tools" / "mkdocs_hooks.py", tmp_path / "tools")
    shutil.copy(ROOT / "mkdocs.yml", tmp_path)
    shutil.copytree(DOCS, tmp_path / "docs")
    (tmp_path / "docs" / "api.md").write_text("# API\n")
    return tmp_path / "mkdocs.yml"


@pytest.mark.parametrize("breakage, said", [("a link to a missing page", "no-such-page.md"),
                                             ("a link to a missing heading", "no-such-heading"),
                                             ("a page not in the nav", "stray.md")])
def test_a_broken_link_or_a_missing_page_fails(tmp_path, breakage, said):
    config = _copy(tmp_path)
    docs = tmp_path / "docs"
    if breakage == "a link to a missing page":
        (docs / "index.md").write_text((docs / "index.md").read_text() + "\nSee [gone](no-such-page.md).\n")
    elif breakage == "a link to a missing heading":
        (docs / "index.md").write_text((docs / "index.md").read_text() + "\nSee [gone](cli.md#no-such-heading).\n")
    else:
        (docs / "stray.md").write_text("# Stray\n")
    done = _mkdocs(config, tmp_path / "site")
    warnings = [line for line in done.stderr.splitlines() if line.startswith("WARNING")]
    assert done.returncode == 1 and len(warnings) == 1 and said in done.stderr, done.stderr[-2000:]


def test_the_readme_is_a_front_page():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 200
    for cmd in ("make venue VENUE=orio", "make test", "make bench", "make docs"):
        assert cmd in readme, cmd
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", readme):
        if "://" not in target:
            assert (ROOT / target).exists(), target                            # every local link resolves


def test_every_bench_part_has_its_block_in_benchmarks_md():
    page = (DOCS / "benchmarks.md").read_text()
    for part in BENCH_PARTS:
        assert page.count(f"<!-- bench:{part} -->") == 1 and page.count(f"<!-- /bench:{part} -->") == 1, part


def test_make_bench_replaces_only_the_parts_it_ran():
    from bench.__main__ import write_docs
    page = (DOCS / "benchmarks.md").read_text()
    new = write_docs(page, "router", ["### Router now\n\n| a |\n|---|\n| 1 |\n", "### Then\n\n| b |\n|---|\n| 2 |\n"])
    before, _, after = page.partition("<!-- bench:router -->")
    assert new.startswith(before) and "### Router now" in new and "Moving AI ground truth" not in new
    assert "| 1 |\n\n### Then" in new                  # a table, a blank line, the next heading
    assert new.split("<!-- /bench:router -->")[1] == after.split("<!-- /bench:router -->")[1]
    with pytest.raises(SystemExit, match="no <!-- bench:nope --> block"):
        write_docs(page, "nope", ["x"])
