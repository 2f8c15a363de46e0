"""Load cases as data: the paper's Tables II–IV and its two parameter studies.

The default table is ``validation/data/cases.json``; a user case file has
the same structure (displacements in mm)::

    {"tables": [{"id": "X", "title": "...", "rows": [
        {"group": "mine", "nodes": [3, 6], "columns": [[2, 4], [5, 5]],
         "excluded_from_average": false}]}],
     "studies": []}
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from geometry.inputs import InputError, loads_json, read_text

__all__ = ["Row", "Table", "Study", "CaseSet", "load_cases", "CaseError"]


class CaseError(ValueError):
    """An invalid case file; the message names the table, row and field."""


#: The fields of a case file.
FILE_FIELDS = {"description", "units", "tables", "studies"}

#: The fields of a row of a case file.
ROW_FIELDS = {"group", "nodes", "columns", "excluded_from_average"}

#: Largest push [mm] a case may ask for: the default finger is 40 mm wide, and no push of the
#: model's fingers comes near a metre (a case in m read as mm would).
MAX_DISP_MM = 1000.0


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


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _list(value, where: str, what: str) -> list:
    if not isinstance(value, list):
        raise CaseError(f"{where}: {what} must be a JSON list, got {type(value).__name__} {value!r:.60}")
    return value


def _row(r, tid: str, where: str, n_nodes: int) -> Row:
    """One row of a case file; CaseError naming ``where`` and the field."""
    if not isinstance(r, dict):
        raise CaseError(f"{where}: a row is an object with 'nodes' and 'columns', got {r!r:.60}")
    unknown = sorted(set(r) - ROW_FIELDS)
    if unknown:
        raise CaseError(f"{where}: unknown field(s) {unknown}; a row has {sorted(ROW_FIELDS)}")
    nodes = _list(r.get("nodes", []), where, "'nodes'")
    if not nodes or any(isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= n_nodes for k in nodes):
        raise CaseError(f"{where}: 'nodes' must be contact labels 1..{n_nodes}, got {nodes}")
    if len(set(nodes)) != len(nodes):
        raise CaseError(f"{where}: 'nodes' must be distinct, got {nodes}")
    cols = _list(r.get("columns", []), where, "'columns' (displacements in mm)")
    if not cols:
        raise CaseError(f"{where}: 'columns' (displacements in mm) is empty")
    for c in cols:
        if not isinstance(c, list) or len(c) != len(nodes) or not all(_is_number(d) and d > 0 for d in c):
            raise CaseError(f"{where}: each column needs one positive displacement (mm) per node, got {c}")
        if max(c) > MAX_DISP_MM:
            raise CaseError(f"{where}: a displacement of {max(c):g} mm is beyond {MAX_DISP_MM:g} mm, more than "
                            "any finger of the model deflects (a unit error? columns are in mm)")
    excluded = r.get("excluded_from_average", False)
    if not isinstance(excluded, bool):
        raise CaseError(f"{where}: 'excluded_from_average' must be true or false, got {excluded!r}")
    return Row(table=tid, group=str(r.get("group", "")), nodes=tuple(nodes),
               columns=tuple(tuple(float(d) * 1e-3 for d in c) for c in cols), excluded_from_average=excluded)


def _table(t, i: int, source: str, n_nodes: int) -> Table:
    if not isinstance(t, dict):
        raise CaseError(f"{source}: table {i + 1} must be an object with 'id' and 'rows', got {t!r:.60}")
    tid = t.get("id")
    if not isinstance(tid, str) or not tid.strip():
        raise CaseError(f"{source}: table {i + 1} needs an 'id' (a non-empty string), got {tid!r}")
    rows = _list(t.get("rows", []), f"{source}: table {tid}", "'rows'")
    if not rows:
        raise CaseError(f"{source}: table {tid} has no rows")
    return Table(id=tid, title=str(t.get("title", tid)),
                 rows=tuple(_row(r, tid, f"{source}: table {tid} row {k + 1}", n_nodes) for k, r in enumerate(rows)))


def _study(s, i: int, source: str, ids: set) -> Study:
    where = f"{source}: study {i + 1}"
    if not isinstance(s, dict):
        raise CaseError(f"{where} must be an object with 'id', 'rows_from' and 'variants', got {s!r:.60}")
    for key in ("id", "rows_from"):
        if not isinstance(s.get(key), str):
            raise CaseError(f"{where}: '{key}' must be a string, got {s.get(key)!r}")
    variants = _list(s.get("variants", []), f"{where} ({s['id']})", "'variants'")
    if not variants or not all(isinstance(v, dict) for v in variants):
        raise CaseError(f"{where} ({s['id']}): 'variants' must be a non-empty list of beam-model objects")
    if s["rows_from"] not in ids:
        raise CaseError(f"{source}: study {s['id']} takes rows from unknown table {s['rows_from']!r}; "
                        f"tables are {sorted(ids)}")
    return Study(id=s["id"], title=str(s.get("title", s["id"])), rows_from=s["rows_from"], variants=tuple(variants))


def _parse(data: dict, n_nodes: int, source: str) -> CaseSet:
    if not isinstance(data, dict) or "tables" not in data:
        raise CaseError(f"{source}: a case file holds an object with a 'tables' list")
    unknown = sorted(set(data) - FILE_FIELDS)
    if unknown:
        raise CaseError(f"{source}: unknown field(s) {unknown}; a case file has {sorted(FILE_FIELDS)}")
    if data.get("units", {"columns": "mm"}) != {"columns": "mm"}:
        raise CaseError(f"{source}: 'units' must be {{\"columns\": \"mm\"}} (columns are in mm), got {data['units']!r}")
    tables = [_table(t, i, source, n_nodes) for i, t in enumerate(_list(data["tables"], source, "'tables'"))]
    if not tables:
        raise CaseError(f"{source}: 'tables' is empty")
    ids = [t.id for t in tables]
    if len(set(ids)) != len(ids):
        raise CaseError(f"{source}: table ids must be distinct, got {ids}")
    studies = tuple(_study(s, i, source, set(ids))
                    for i, s in enumerate(_list(data.get("studies", []), source, "'studies'")))
    clash = {s.id for s in studies} & set(ids)
    if clash:
        raise CaseError(f"{source}: study id(s) {sorted(clash)} are also table ids")
    return CaseSet(tables=tuple(tables), studies=studies)


def load_cases(path: str | Path | None = None, n_nodes: int = 9) -> CaseSet:
    """The default cases (the paper's), or a user's case file.

    Raises CaseError (one line naming the file, table, row and field) for a
    file that is missing, unreadable, not JSON or not of the documented shape.
    """
    if path is None:
        text = resources.files("validation").joinpath("data/cases.json").read_text()
        source = "cases.json"
    else:
        try:
            text = read_text(path, "case file")
        except InputError as exc:
            raise CaseError(str(exc)) from None
        source = str(path)
    try:
        data = loads_json(text, source)
    except InputError as exc:
        raise CaseError(str(exc)) from None
    return _parse(data, n_nodes, source)
