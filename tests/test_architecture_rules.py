"""The layout keeps its rules: counted from the source by ``tests/architecture_rules.py``.

Each rule is checked twice: on the project (no offender), and on a small package written in the test
that breaks it once (the counter finds exactly that offender), so that a counter that finds nothing
cannot pass unnoticed.
"""
from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import architecture_rules as rules  # noqa: E402

MODULES = rules.project_modules()


@pytest.mark.parametrize("rule", list(rules.report(MODULES)))
def test_the_project_keeps_the_rule(rule):
    assert rules.report(MODULES)[rule] == []


def _package(tmp_path, files: dict) -> dict:
    for name, text in files.items():
        path = tmp_path / "validation" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    for pkg in rules.PACKAGES:
        (tmp_path / pkg).mkdir(exist_ok=True)
    return rules.project_modules(tmp_path)


def test_each_counter_finds_what_breaks_its_rule(tmp_path, monkeypatch):
    monkeypatch.setattr(rules, "ROOT", tmp_path)
    long_body = "\n".join(f"    x{i} = {i}" for i in range(rules.MAX_FUNCTION_LINES + 1))
    mods = _package(tmp_path, {
        "__init__.py": "",
        "a.py": "from validation.b import _hidden\n\n\ndef f():\n    from validation import c\n    return c\n",
        "b.py": "import validation.a\n\n_hidden = 1\n",
        "c.py": "def g():\n" + long_body + "\n" + "\n" * (rules.MAX_VALIDATION_LINES + 1),
        "cli/__init__.py": "",
        "cli/main.py": "def run():\n    from validation import c\n    return c\n",
    })
    assert rules.import_circles(mods) == [["validation.a", "validation.b"]]
    assert [s.split()[1] for s in rules.private_imports(mods)] == ["validation.b._hidden"]
    assert [s.split()[1] for s in rules.function_imports(mods)] == ["validation.c"]  # not the CLI's
    assert [s.split()[1] for s in rules.long_functions(mods)] == ["g"]
    assert [s.split()[0] for s in rules.large_validation_modules(mods)] == [str(Path("validation", "c.py"))]
