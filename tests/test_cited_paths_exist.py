"""Every repository path that the code, the README or the design notes cite exists.

A citation is a path that starts with one of the repository's top-level folders and ends in a file
suffix (``docs/metric.md``, ``validation/data/gates.json``, ``tests/test_elastica.py``); the test
reads every Python and Markdown file of the repository.
"""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TOP = ("docs", "geometry", "corot", "reference_fem", "validation", "benchmarks", "examples", "tests")
CITATION = re.compile(r"(?<![\w./-])((?:%s)/[\w./-]*\w\.(?:py|md|json|csv|txt|toml))" % "|".join(TOP))


#: What the documentation build writes (docs/conf.py): neither a source nor a path that must exist before it.
BUILT = ("docs/_generated/", "docs/_build/")


def _sources():
    for folder in TOP:
        for path in [*(ROOT / folder).rglob("*.py"), *(ROOT / folder).rglob("*.md")]:
            if not path.relative_to(ROOT).as_posix().startswith(BUILT):
                yield path
    yield ROOT / "README.md"


def test_every_cited_path_exists():
    missing = []
    n = 0
    for src in _sources():
        for path in CITATION.findall(src.read_text(encoding="utf-8")):
            n += 1
            if not (ROOT / path).exists() and not path.startswith(BUILT):
                missing.append(f"{src.relative_to(ROOT)} cites {path}")
    assert n > 20  # the scan finds the citations at all (the docs alone cite more than that)
    assert not missing, "\n".join(missing)


def test_no_code_cites_a_design_file_outside_the_repository():
    needle = "DESIGN" + ".md"  # spelled apart so that this file does not cite it
    offenders = [str(p.relative_to(ROOT)) for p in _sources() if needle in p.read_text(encoding="utf-8")]
    assert not offenders, offenders
