"""Load cases as data: the paper's Tables II–IV and its two parameter studies.

The default table is ``validation/data/cases.json``; a user case file has
the same structure (displacements in mm)::

    {"tables": [{"id": "X", "title": "...", "rows": [
        {"group": "mine", "nodes": [3, 6], "columns": [[2, 4], [5, 5]],
         "excluded_from_average": false}]}],
     "studies": []}
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

__all__ = ["Row", "Table", "Study", "CaseSet", "load_cases", "CaseError"]


class CaseError(ValueError):
    """An invalid case file; the message names the table, row and field."""


@dataclass(frozen=True)
class Row:
    """One node group of a table over its displacement columns.

    ``columns[j][i]`` is the push of node ``nodes[i]`` in column j [m].
    """

    table: str
    group: str
    nodes: tuple[int, ...]
    columns: tuple[tuple[float, ...], ...]
    excluded_from_average: bool

    @property
    def name(self) -> str:
        """The node group as the records and tables spell it: ``"2+3"``."""
        return "+".join(str(k) for k in self.nodes)

    def column_label(self, j: int) -> str:
        """Column ``j``'s pushes in mm as the records spell them: ``"2/10"``."""
        return "/".join(f"{d * 1e3:g}" for d in self.columns[j])


@dataclass(frozen=True)
class Table:
    """A table of the paper (or of a case file): rows of node groups over displacement columns."""

    id: str
    title: str
    rows: tuple[Row, ...]


@dataclass(frozen=True)
class Study:
    """A parameter study: the rows of table ``rows_from`` with each of ``variants`` (beam-model dicts)."""

    id: str
    title: str
    rows_from: str
    variants: tuple[dict, ...]


@dataclass(frozen=True)
class CaseSet:
    """The tables and studies of a case file."""

    tables: tuple[Table, ...]
    studies: tuple[Study, ...]

    def table(self, id: str) -> Table:
        for t in self.tables:
            if t.id == id:
                return t
        raise CaseError(f"no table {id!r}; tables are {[t.id for t in self.tables]}")

    def study(self, id: str) -> Study:
        for s in self.studies:
            if s.id == id:
                return s
        raise CaseError(f"no study {id!r}; studies are {[s.id for s in self.studies]}")

    def study_table(self, id: str) -> Table:
        """Study ``id`` as a table of its own id over the rows it takes from another table."""
        s = self.study(id)
        return Table(id=s.id, title=s.title, rows=self.table(s.rows_from).rows)


def _parse(data: dict, n_nodes: int, source: str) -> CaseSet:
    if not isinstance(data, dict) or "tables" not in data:
        raise CaseError(f"{source}: a case file holds an object with a 'tables' list")
    tables = []
    for t in data["tables"]:
        tid = t.get("id")
        if not tid:
            raise CaseError(f"{source}: every table needs an 'id'")
        rows = []
        for i, r in enumerate(t.get("rows", [])):
            where = f"{source}: table {tid} row {i + 1}"
            nodes = tuple(r.get("nodes", ()))
            if not nodes or any(not isinstance(k, int) or not 1 <= k <= n_nodes for k in nodes):
                raise CaseError(f"{where}: 'nodes' must be contact labels 1..{n_nodes}, got {list(nodes)}")
            cols = r.get("columns", ())
            if not cols:
                raise CaseError(f"{where}: 'columns' (displacements in mm) is empty")
            for c in cols:
                if len(c) != len(nodes) or any(not isinstance(d, (int, float)) or d <= 0 for d in c):
                    raise CaseError(f"{where}: each column needs one positive displacement (mm) per node, got {c}")
            rows.append(Row(table=tid, group=str(r.get("group", "")), nodes=nodes,
                            columns=tuple(tuple(float(d) * 1e-3 for d in c) for c in cols),
                            excluded_from_average=bool(r.get("excluded_from_average", False))))
        tables.append(Table(id=tid, title=t.get("title", tid), rows=tuple(rows)))
    studies = tuple(Study(id=s["id"], title=s.get("title", s["id"]), rows_from=s["rows_from"],
                          variants=tuple(s["variants"])) for s in data.get("studies", []))
    ids = {t.id for t in tables}
    for s in studies:
        if s.rows_from not in ids:
            raise CaseError(f"{source}: study {s.id} takes rows from unknown table {s.rows_from!r}")
    return CaseSet(tables=tuple(tables), studies=studies)


def load_cases(path: str | Path | None = None, n_nodes: int = 9) -> CaseSet:
    """The default cases (the paper's), or a user's case file."""
    if path is None:
        text = resources.files("validation").joinpath("data/cases.json").read_text()
        source = "cases.json"
    else:
        try:
            text = Path(path).read_text()
        except FileNotFoundError:
            raise CaseError(f"case file {path} does not exist") from None
        source = str(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CaseError(f"{source} is not valid JSON: {exc}") from None
    return _parse(data, n_nodes, source)
