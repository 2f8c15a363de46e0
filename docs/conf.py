"""Sphinx configuration of the finray documentation site.

Build: ``python3 -m pip install -e ".[docs]"`` and then
``python3 -m sphinx -W --keep-going -b html docs docs/_build/html`` (``tests/test_docs_build.py`` does
it with warnings as errors).

What is generated at build time, so that nothing here lists a module, an example or a command by name
(the packages can be rearranged without touching this file):

- the API reference: ``autosummary`` recursive over the four packages (``api.rst``), stubs written to
  ``docs/_autosummary/``;
- the gallery: one page per ``examples/*.py`` (its docstring, its source, and, for an example whose
  ``main`` takes a ``plot`` file, the figure and printed output of running it), written to
  ``docs/_generated/gallery/``;
- the command reference: ``python3 -m validation --help`` and each subcommand's ``--help``, run in
  a subprocess, written to ``docs/_generated/cli.md``.

The generated folders are not committed (``.gitignore``).
"""

from __future__ import annotations

import contextlib
import importlib.util
import inspect
import io
import os
import re
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
GENERATED = DOCS / "_generated"
sys.path.insert(0, str(ROOT))  # the packages of this checkout, ahead of any installed copy
os.environ.setdefault("MPLBACKEND", "Agg")

project = "finray"
author = "finray contributors"
copyright = "finray contributors"

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
]

root_doc = "index"
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
templates_path = ["_templates"]
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
html_theme = "furo"
html_title = "finray"

# MyST: the existing pages are GitHub Markdown; headings get anchors so that pages can link to sections
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 3

# API reference: every public module of the four packages, found by walking them
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"  # numpydoc's Parameters sections state the types and units
numpydoc_show_class_members = False  # autodoc documents the members; numpydoc's tables would repeat them
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()  # the docstrings state contracts; no numpydoc lint here
numpydoc_xref_param_type = False
# a package's __main__ runs its command line when imported; autosummary imports every submodule it lists
autosummary_mock_imports = sorted(
    ".".join(p.relative_to(ROOT).with_suffix("").parts)
    for package in ("geometry", "corot", "reference_fem", "validation")
    for p in (ROOT / package).rglob("__main__.py"))


# ---------------------------------------------------------------------------------------------
# The gallery: examples/*.py, with the figures of those that draw one
# ---------------------------------------------------------------------------------------------

def _docstring(path: Path) -> tuple[str, str]:
    """The example's title (first docstring line) and the rest of its docstring."""
    import ast

    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or path.stem
    title, _, body = doc.partition("\n")
    return title.strip().rstrip("."), body.strip()


def _run_example(path: Path, figure: Path) -> str | None:
    """Run the example's ``main(plot=figure)`` if it takes a ``plot`` file; its printed output, else None."""
    spec = importlib.util.spec_from_file_location(f"_example_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    main = getattr(module, "main", None)
    if main is None or "plot" not in inspect.signature(main).parameters:
        return None
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        main(plot=str(figure))
    import matplotlib.pyplot as plt

    plt.close("all")
    return out.getvalue()


def _example_page(path: Path, folder: Path) -> str:
    title, body = _docstring(path)
    figure = folder / f"{path.stem}.png"
    output = _run_example(path, figure)
    rel = os.path.relpath(path, folder)
    lines = [f"# {title}", "", f"`examples/{path.name}` (pinned by `tests/test_examples.py`)", "", body, ""]
    if output is not None and figure.exists():
        lines += [f"![{title}]({figure.name})", "", "Printed when the docs were built:", "", "```text",
                  output.rstrip(), "```", ""]
    lines += ["```{literalinclude} " + rel, ":language: python", "```", ""]
    return "\n".join(lines)


def write_gallery() -> None:
    folder = GENERATED / "gallery"
    folder.mkdir(parents=True, exist_ok=True)
    examples = sorted((ROOT / "examples").glob("*.py"))
    index = ["# Examples", "",
             "Runnable scripts in `examples/`, each pinned by a test of `tests/test_examples.py` that checks "
             "one number against an independent fact. An example whose `main` takes a `plot` file was run "
             "when these pages were built, and its figure is shown.", "",
             "```{toctree}", ":maxdepth: 1", ""]
    for path in examples:
        (folder / f"{path.stem}.md").write_text(_example_page(path, folder), encoding="utf-8")
        index.append(path.stem)
    index += ["```", ""]
    (folder / "index.md").write_text("\n".join(index), encoding="utf-8")


# ---------------------------------------------------------------------------------------------
# The command reference: the CLI's own --help, so that it cannot drift
# ---------------------------------------------------------------------------------------------

def _help(*args: str) -> str:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
               COLUMNS="100")
    done = subprocess.run([sys.executable, "-m", "validation", *args, "--help"], capture_output=True,
                          text=True, env=env, cwd=ROOT, timeout=120)
    if done.returncode != 0:
        raise RuntimeError(f"finray {' '.join(args)} --help exited {done.returncode}: {done.stderr.strip()}")
    return done.stdout.rstrip()


def write_cli_reference() -> None:
    top = _help()
    match = re.search(r"\{([\w,-]+)\}", top)
    if match is None:
        raise RuntimeError("finray --help lists no subcommands")
    commands = match.group(1).split(",")
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(4) as pool:  # each --help is a fresh interpreter, mostly waiting on imports
        helps = list(pool.map(_help, commands))
    lines = ["# Command reference", "",
             "The output of `finray --help` and of each subcommand's `--help`, as the command printed it when "
             "these pages were built (`python3 -m validation` is the same program). What the commands do, "
             "with examples, is in [Using finray](../usage.md).", "", "```text", top, "```", ""]
    for command, text in zip(commands, helps):
        lines += [f"## finray {command}", "", "```text", text, "```", ""]
    GENERATED.mkdir(exist_ok=True)
    (GENERATED / "cli.md").write_text("\n".join(lines), encoding="utf-8")


# ---------------------------------------------------------------------------------------------
# |x| in a docstring is a magnitude (|e|, |ln λ|), as in the paper, not a reST substitution
# ---------------------------------------------------------------------------------------------

_LITERAL = re.compile(r"(``.+?``|:\w+:`[^`]+`|`[^`]+`)")  # inline literals and roles keep their bars


def _magnitudes(app, what, name, obj, options, lines) -> None:
    """Escape the bars of magnitudes outside inline literals; the project's docstrings use no substitutions."""
    for i, line in enumerate(lines):
        if "|" in line:
            parts = _LITERAL.split(line)
            lines[i] = "".join(p if k % 2 else p.replace("|", r"\|") for k, p in enumerate(parts))


def _clean(app) -> None:
    """Remove the pages generated by an earlier build: a module or an example since moved leaves none behind."""
    import shutil

    for folder in (GENERATED, DOCS / "_autosummary"):
        shutil.rmtree(folder, ignore_errors=True)


def _generate(app) -> None:
    write_gallery()
    write_cli_reference()


def setup(app):
    app.connect("builder-inited", _clean, priority=100)  # before autosummary writes its stubs (500)
    app.connect("builder-inited", _generate)
    app.connect("autodoc-process-docstring", _magnitudes, priority=600)  # after numpydoc's rewrite
    return {"parallel_read_safe": True}
