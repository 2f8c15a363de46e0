"""The documentation site builds with warnings as errors, the README stays a front page, and the pages
name only modules and objects that exist.

The build (``docs/conf.py``: Sphinx, MyST, numpydoc, furo; ``pip install -e ".[docs]"``) takes one to
two minutes on 2 cores, so it runs with ``--runslow``; without the docs extra it is skipped. The
front-page checks are quick and always run.
"""

import importlib
import os
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("geometry", "corot", "reference_fem", "validation")


def _public_modules():
    """Every public module of the four packages, found by walking their folders (not by importing them)."""
    names = set()
    for package in PACKAGES:
        names.add(package)
        for info in pkgutil.walk_packages([str(ROOT / package)], prefix=f"{package}."):
            if not any(part.startswith("_") for part in info.name.split(".")):
                names.add(info.name)
    return names


@pytest.mark.slow
def test_docs_build_with_warnings_as_errors(tmp_path):
    for module in ("sphinx", "myst_parser", "numpydoc", "furo"):
        pytest.importorskip(module, reason='the docs extra: pip install -e ".[docs]"')
    out = tmp_path / "html"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                           str(ROOT / "docs"), str(out)], capture_output=True, text=True, env=env, cwd=ROOT,
                          timeout=900)
    assert done.returncode == 0, done.stderr[-5000:]
    # the API reference has a page for every public module the packages hold today
    pages = {p.stem for p in (out / "_autosummary").glob("*.html")}
    assert _public_modules() <= pages, sorted(_public_modules() - pages)
    # the gallery has a page for every example, and the examples that draw have their figure
    gallery = out / "_generated" / "gallery"
    for example in (ROOT / "examples").glob("*.py"):
        assert (gallery / f"{example.stem}.html").exists(), example.name
    assert list((out / "_images").glob("*.png"))
    # the command reference is the CLI's own --help, every subcommand of it
    cli = (out / "_generated" / "cli.html").read_text(encoding="utf-8")
    for command in ("sense", "push", "tables", "designs"):
        assert f"finray {command}" in cli


def test_readme_is_a_front_page_that_starts_with_the_two_commands():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert lines[2:6] == ["```bash", "./install.sh && finray tables --out finray-out",
                          "./install.sh && python3 -m pytest -q", "```"]
    assert len(lines) <= 170  # a front page; the rest lives in docs/ (the site)


def test_every_site_page_is_in_the_toctree():
    index = (ROOT / "docs" / "index.md").read_text(encoding="utf-8")
    entries = {line.strip() for line in index.splitlines()}
    pages = {p.stem for p in (ROOT / "docs").glob("*.md")} - {"index"}
    assert pages <= entries, sorted(pages - entries)


#: a dotted name of the packages in a page: ``corot.spec.load_spec``, ``validation.fit.depth_fit``, ``reference_fem.PadAt``
DOTTED = re.compile(r"(?<![\w./-])((?:%s)(?:\.[A-Za-z_]\w*)+)" % "|".join(PACKAGES))


def _resolves(name):
    """Import the longest module prefix of ``name`` and look the rest up as attributes."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        try:
            for part in parts[k:]:
                obj = getattr(obj, part)
        except AttributeError:
            return False
        return True
    return False


def test_every_module_and_object_the_pages_name_exists():
    # tests/test_cited_paths_exist.py checks paths (docs/metric.md); this checks dotted names
    # (`python -m validation.fit.depth_fit`, `corot.spec.load_spec`), which a module moved into a room breaks
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    cited = {(page.name, name) for page in pages for name in DOTTED.findall(page.read_text(encoding="utf-8"))}
    assert len(cited) > 30  # the scan finds the names at all (the pages name more than that)
    missing = sorted(f"{page} names {name}" for page, name in cited if not _resolves(name))
    assert not missing, "\n".join(missing)
