"""A battery of bad input: every subcommand and the public API refuse it in one line, naming what is wrong.

Each case is data: the input (a command line, or a call of the public API),
the expected outcome (exit code 2 for bad input, 1 for no solution, or the
exception type) and a word that the one-line message must contain (the
field, the file, the option or the unit). The claim of every CLI case is
the contract of ``finray`` (README and docs/usage.md, "Bad input prints one line and exits 2;
non-convergence prints why and exits 1"): the exit code, the word, one line,
no traceback. Nothing wrong exits 0.

``{name}`` in a command line is the path of the file ``name`` of ``FILES``
(written into a temporary folder); ``{tmp}`` is that folder. Reference runs
that get as far as a mesh use ``--quick``; the cases stop before any solve, but one: node 1 pushed
16 mm, beyond the material law's validity (exit 1, about 5 s).

Rows for ``sense``, ``push`` and ``solve`` cover frame files with float or
boolean node indices, strings where numbers belong, NaN coordinates, a node
in no element, a mechanism (named by its node) and loads whose solution lies
far beyond the beam model's validity (exit 1, the strain named).
"""

from __future__ import annotations

import json
import shlex

import numpy as np
import pytest

from validation.cli import main
from validation.run import cache, executor

_FRAME = {"nodes": [[0, 0], [0.5, 0], [1, 0]], "elements": [[0, 1], [1, 2]], "E": 2e11, "A": 1e-4, "I": 1e-8,
          "supports": [[0, [1, 1, 1]]], "loads": [[2, [0, -100, 0]]], "steps": 2}


def _frame(**changes):
    return json.dumps({**_FRAME, **changes})


def _cases(tables=None, **top):
    rows = [{"group": "g", "nodes": [5], "columns": [[1]]}]
    return json.dumps({"tables": [{"id": "X", "rows": rows}] if tables is None else tables, **top})


def _row(**changes):
    return _cases([{"id": "X", "rows": [{"group": "g", "nodes": [5], "columns": [[1]], **changes}]}])


#: Files the command lines refer to as {name}. None: a folder of that name.
FILES = {
    "nu_str.json": '{"nu": "0.3"}',
    "E_bool.json": '{"E": true}',
    "mu_null.json": '{"mu": null}',
    "width_nan.json": '{"width": NaN}',
    "height_inf.json": '{"height": Infinity}',
    "b_list.json": '{"b": [0.02]}',
    "n_float.json": '{"n_crossbeams": 2.5}',
    "n_zero.json": '{"n_crossbeams": 0}',
    "n_huge.json": '{"n_crossbeams": 100000}',
    "nu_half.json": '{"nu": 0.5}',
    "alpha_big.json": '{"alpha": 2.0}',
    "h_neg.json": '{"h_front": -0.001}',
    "R_big.json": '{"R_node": 0.01}',
    "unknown_field.json": '{"colour": "red"}',
    "design_list.json": "[1, 2]",
    "not_json.json": "{width: 1",
    "no_spec_fields.json": json.dumps({"zone_factr": 1.2}),
    "binary.json": "\udcff\udcfe garbage",
    "empty.json": "",
    "a_folder": None,
    "a_file.txt": "I am a file",
    # case files
    "cases_list.json": "[]",
    "cases_no_tables.json": '{"studies": []}',
    "cases_tables_obj.json": '{"tables": {"id": "X"}}',
    "cases_empty_tables.json": '{"tables": []}',
    "cases_table_str.json": '{"tables": ["X"]}',
    "cases_no_id.json": _cases([{"rows": [{"nodes": [5], "columns": [[1]]}]}]),
    "cases_id_int.json": _cases([{"id": 2, "rows": [{"nodes": [5], "columns": [[1]]}]}]),
    "cases_dup_id.json": _cases([{"id": "X", "rows": [{"nodes": [5], "columns": [[1]]}]}] * 2),
    "cases_no_rows.json": _cases([{"id": "X", "rows": []}]),
    "cases_rows_obj.json": _cases([{"id": "X", "rows": {"nodes": [5]}}]),
    "cases_row_list.json": _cases([{"id": "X", "rows": [[5, 1]]}]),
    "cases_nodes_str.json": _row(nodes="5"),
    "cases_nodes_bool.json": _row(nodes=[True]),
    "cases_nodes_float.json": _row(nodes=[5.5]),
    "cases_nodes_12.json": _row(nodes=[12]),
    "cases_nodes_dup.json": _row(nodes=[5, 5], columns=[[1, 1]]),
    "cases_cols_empty.json": _row(columns=[]),
    "cases_cols_flat.json": _row(columns=[1, 2]),
    "cases_cols_str.json": _row(columns=[["1"]]),
    "cases_cols_bool.json": _row(columns=[[True]]),
    "cases_cols_neg.json": _row(columns=[[-2]]),
    "cases_cols_len.json": _row(columns=[[1, 2]]),
    "cases_cols_huge.json": _row(columns=[[5000]]),
    "cases_cols_wide.json": _row(columns=[[2], [45]]),
    "cases_excl_str.json": _row(excluded_from_average="no"),
    "cases_row_unknown.json": _row(colour="red"),
    "cases_top_unknown.json": _cases(colour="red"),
    "cases_units_m.json": _cases(units={"columns": "m"}),
    "cases_study_rows_from.json": _cases(studies=[{"id": "s", "rows_from": "II", "variants": [{}]}]),
    "cases_study_no_variants.json": _cases(studies=[{"id": "s", "rows_from": "X", "variants": []}]),
    "cases_study_str.json": _cases(studies=["s"]),
    "cases_study_clash.json": _cases(studies=[{"id": "X", "rows_from": "X", "variants": [{}]}]),
    "cases_user.json": _cases(),
    # frame files
    "frame_list.json": "[1, 2]",
    "frame_unknown.json": _frame(colour="red"),
    "frame_no_I.json": json.dumps({k: v for k, v in _FRAME.items() if k != "I"}),
    "frame_neg_E.json": _frame(E=-1.0),
    "frame_nan_A.json": _frame(A=float("nan")),
    "frame_idx_out.json": _frame(elements=[[0, 1], [1, 5]]),
    "frame_support_short.json": _frame(supports=[[0, [1, 1]]]),
    "frame_support_idx.json": _frame(supports=[[7, [1, 1, 1]]]),
    "frame_load_short.json": _frame(loads=[[2, [0, -100]]]),
    "frame_dof.json": _frame(prescribed=[[1, 5, 0.01]]),
    "frame_shear.json": _frame(shear=True),
    "frame_steps0.json": _frame(steps=0),
    "frame_steps_str.json": _frame(steps="2"),
    "frame_idx_float.json": _frame(elements=[[0, 1], [1, 1.7]]),
    "frame_idx_bool.json": _frame(elements=[[0, 1], [True, 2]]),
    "frame_idx_str.json": _frame(loads=[["2", [0, -100, 0]]]),
    "frame_E_str.json": _frame(E="2e11"),
    "frame_I_bool.json": _frame(I=True),
    "frame_nodes_nan.json": _frame(nodes=[[0, 0], [float("nan"), 0], [1, 0]]),
    "frame_nodes_str.json": _frame(nodes=[[0, 0], [0.5, "0"], [1, 0]]),
    "frame_nodes_3d.json": _frame(nodes=[[0, 0, 0], [0.5, 0, 0], [1, 0, 0]]),
    "frame_loose_node.json": _frame(nodes=[[0, 0], [0.5, 0], [1, 0], [2, 0]]),
    "frame_no_elements.json": _frame(elements=[]),
    "frame_load_str.json": _frame(loads=[[2, [0, "-100", 0]]]),
    "frame_load_huge.json": _frame(loads=[[2, [0, -1e12, 0]]]),
    "frame_support_flag.json": _frame(supports=[[0, [1, 1, 2]]]),
    "frame_shear_str.json": _frame(shear="yes", nu=0.3),
    "frame_nu_big.json": _frame(shear=True, nu=0.7),
    "frame_prescribed_str.json": _frame(loads=[], prescribed=[[2, 1, "0.01"]]),
    "frame_dof_bool.json": _frame(loads=[], prescribed=[[2, True, 0.01]]),
    "frame_loads_dict.json": _frame(loads={"2": [0, -100, 0]}),
    "frame_mechanism.json": json.dumps({"nodes": [[0, 0], [1, 0]], "elements": [[0, 1]], "E": 1e9, "A": 1e-4,
                                        "I": 1e-8, "supports": [[0, [1, 1, 0]]], "loads": [[1, [0, -1.0, 0]]],
                                        "steps": 2}),
}

FILES["h_front_tiny.json"] = '{"h_front": 1e-7}'
FILES["design_ok.json"] = "{}"
FILES["frame_steps_5000_digits.json"] = _frame(steps=1)[:-1].replace('"steps": 1', '"steps": ' + "9" * 5000) + "}"

REF = "reference --node 5 --quick"
TAB = "tables --out {tmp}/out --cache {tmp}/cache --no-progress"
CAL = "calibrate --cache {tmp}/cache --no-progress"

#: (command line, exit code, a word of the one-line message). Code 1: the word is in stdout or stderr.
CLI = [
    # --- design files: types, values, files (every subcommand that reads one)
    ("sense --node 5 --disp 2mm --design {nu_str.json}", 2, "nu must be a number in -"),
    ("push --node 5 --force 0.1N --design {nu_str.json}", 2, "nu must be a number"),
    (f"{REF} --disp 2mm --design {{nu_str.json}}", 2, "nu must be a number"),
    (f"{TAB} --design {{nu_str.json}}", 2, "nu must be a number"),
    (f"{CAL} --design {{nu_str.json}}", 2, "nu must be a number"),
    ("convergence --node 5 --design {nu_str.json}", 2, "nu must be a number"),
    ("sense --node 5 --disp 2mm --design {E_bool.json}", 2, "E must be a number in Pa"),
    (f"{REF} --disp 2mm --design {{E_bool.json}}", 2, "a bool"),
    ("sense --node 5 --disp 2mm --design {mu_null.json}", 2, "is not a design field"),
    (f"{REF} --disp 2mm --design {{width_nan.json}}", 2, "width must be a finite number in m"),
    (f"{TAB} --design {{height_inf.json}}", 2, "height must be a finite number in m"),
    ("sense --node 5 --disp 2mm --design {b_list.json}", 2, "b must be a number in m"),
    ("sense --node 5 --disp 2mm --design {n_float.json}", 2, "n_crossbeams must be an integer"),
    (f"{REF} --disp 2mm --design {{n_zero.json}}", 2, "n_crossbeams must lie in 1..100"),
    (f"{REF} --disp 2mm --design {{n_huge.json}}", 2, "n_crossbeams must lie in 1..100"),
    ("sense --node 5 --disp 2mm --design {nu_half.json}", 2, "Poisson's ratio"),
    ("push --node 5 --force 0.1N --design {alpha_big.json}", 2, "alpha"),
    (f"{REF} --disp 2mm --design {{h_neg.json}}", 2, "h_front must be positive"),
    ("sense --node 5 --disp 2mm --design {R_big.json}", 2, "R_node"),
    (f"{TAB} --design {{unknown_field.json}}", 2, "unknown design field"),
    ("sense --node 5 --disp 2mm --design {design_list.json}", 2, "JSON object"),
    (f"{REF} --disp 2mm --design {{not_json.json}}", 2, "not valid JSON"),
    ("sense --node 5 --disp 2mm --design {binary.json}", 2, "design file"),
    (f"{CAL} --design {{empty.json}}", 2, "not valid JSON"),
    ("sense --node 5 --disp 2mm --design {a_folder}", 2, "is a directory"),
    (f"{REF} --disp 2mm --design {{a_folder}}", 2, "is a directory"),
    (f"{TAB} --design {{a_folder}}", 2, "is a directory"),
    ("convergence --node 5 --design {a_folder}", 2, "is a directory"),
    ("push --node 5 --force 0.1N --design {tmp}/missing.json", 2, "does not exist"),
    (f"{CAL} --design {{tmp}}/missing.json", 2, "does not exist"),
    # --- case files of the wrong shape
    (f"{TAB} --cases {{cases_list.json}}", 2, "'tables' list"),
    (f"{TAB} --cases {{cases_no_tables.json}}", 2, "'tables' list"),
    (f"{TAB} --cases {{cases_tables_obj.json}}", 2, "'tables' must be a JSON list"),
    (f"{TAB} --cases {{cases_empty_tables.json}}", 2, "'tables' is empty"),
    (f"{TAB} --cases {{cases_table_str.json}}", 2, "table 1 must be an object"),
    (f"{TAB} --cases {{cases_no_id.json}}", 2, "needs an 'id'"),
    (f"{TAB} --cases {{cases_id_int.json}}", 2, "needs an 'id'"),
    (f"{TAB} --cases {{cases_dup_id.json}}", 2, "distinct"),
    (f"{TAB} --cases {{cases_no_rows.json}}", 2, "has no rows"),
    (f"{TAB} --cases {{cases_rows_obj.json}}", 2, "'rows' must be a JSON list"),
    (f"{TAB} --cases {{cases_row_list.json}}", 2, "table X row 1"),
    (f"{TAB} --cases {{cases_nodes_str.json}}", 2, "'nodes' must be a JSON list"),
    (f"{TAB} --cases {{cases_nodes_bool.json}}", 2, "'nodes' must be contact labels 1..9"),
    (f"{TAB} --cases {{cases_nodes_float.json}}", 2, "'nodes' must be contact labels"),
    (f"{TAB} --cases {{cases_nodes_12.json}}", 2, "table X row 1: 'nodes'"),
    (f"{TAB} --cases {{cases_nodes_dup.json}}", 2, "distinct"),
    (f"{TAB} --cases {{cases_cols_empty.json}}", 2, "'columns' (displacements in mm) is empty"),
    (f"{TAB} --cases {{cases_cols_flat.json}}", 2, "positive displacement (mm)"),
    (f"{TAB} --cases {{cases_cols_str.json}}", 2, "positive displacement (mm)"),
    (f"{TAB} --cases {{cases_cols_bool.json}}", 2, "positive displacement (mm)"),
    (f"{TAB} --cases {{cases_cols_neg.json}}", 2, "positive displacement (mm)"),
    (f"{TAB} --cases {{cases_cols_len.json}}", 2, "one positive displacement (mm) per node"),
    (f"{TAB} --cases {{cases_cols_huge.json}}", 2, "5000 mm"),
    (f"{TAB} --cases {{cases_cols_wide.json}}", 2, "table X row 1 pushes by 45 mm, further than the finger's width"),
    (f"{TAB} --cases {{cases_excl_str.json}}", 2, "excluded_from_average"),
    (f"{TAB} --cases {{cases_row_unknown.json}}", 2, "unknown field(s) ['colour']"),
    (f"{TAB} --cases {{cases_top_unknown.json}}", 2, "unknown field(s) ['colour']"),
    (f"{TAB} --cases {{cases_units_m.json}}", 2, "columns are in mm"),
    (f"{TAB} --cases {{cases_study_rows_from.json}}", 2, "unknown table 'II'"),
    (f"{TAB} --cases {{cases_study_no_variants.json}}", 2, "'variants'"),
    (f"{TAB} --cases {{cases_study_str.json}}", 2, "study 1 must be an object"),
    (f"{TAB} --cases {{cases_study_clash.json}}", 2, "also table ids"),
    (f"{TAB} --cases {{a_folder}}", 2, "is a directory"),
    (f"{TAB} --cases {{not_json.json}}", 2, "not valid JSON"),
    (f"{TAB} --cases {{binary.json}}", 2, "case file"),
    # --- design family files and the designs / calibrate --family options
    ("designs --out {tmp}/out --no-progress --designs {a_folder}", 2, "is a directory"),
    ("designs --out {tmp}/out --no-progress --designs {not_json.json}", 2, "not valid JSON"),
    ("designs --out {tmp}/out --no-progress --designs {tmp}/missing.json", 2, "does not exist"),
    ("designs --out {tmp}/out --no-progress --only nope", 2, "no design 'nope'"),
    ("designs --out {a_file.txt} --no-progress --only t05-n5", 2, "--out"),
    ("designs --out {tmp}/out --no-progress --model {tmp}/missing.json", 2, "model file"),
    ("sense --node 5 --disp 2mm --model {not_json.json}", 2, "model file"),
    ("sense --node 5 --disp 2mm --model {no_spec_fields.json}", 2, "needs fields of BeamSpec"),
    (f"{CAL} --family --design {{nu_str.json}}", 2, "not both"),
    # --- options of tables / calibrate: ids, gates, folders, scheduler, workers
    (f"{TAB} --cases {{cases_user.json}} --gates", 2, "--gates checks Tables II, III, IV"),
    (f"{TAB} --only ,", 2, "--only needs at least one id"),
    (f"{TAB} --only II,XI", 2, "unknown ['XI']"),
    (f"{TAB} --cases {{cases_user.json}} --only II", 2, "unknown ['II']"),
    ("tables --out {a_file.txt} --no-progress", 2, "--out"),
    ("tables --out {a_file.txt}/sub --no-progress", 2, "--out"),
    ("tables --out {tmp}/out --cache {a_file.txt} --no-progress", 2, "--cache"),
    ("calibrate --cache {a_file.txt} --no-progress", 2, "--cache"),
    (f"{CAL} --write {{a_folder}}", 2, "--write"),
    (f"{CAL} --write {{tmp}}/no/such/folder/c.json", 2, "does not exist"),
    (f"{TAB} --jobs 0", 2, "--jobs must be at least 1"),
    (f"{CAL} --jobs -3", 2, "--jobs"),
    (f"{TAB} --jobs two", 2, "invalid int value"),
    (f"{TAB} --scheduler ''", 2, "--scheduler needs an address"),
    (f"{TAB} --mesh-size 0mm", 2, "--mesh-size must be a positive length"),
    (f"{TAB} --mesh-size 1N", 2, "--mesh-size: unit 'N'"),
    (f"{TAB} --mesh-size 1", 2, "--mesh-size 1 must give 1-16 elements"),
    (f"{CAL} --mesh-size 1e-6", 2, "elements through the thinnest wall (1 mm)"),
    (f"{CAL} --mesh-size nan", 2, "--mesh-size"),
    (f"{TAB} --contact glue", 2, "invalid choice: 'glue'"),
    ("tables --no-progress", 2, "--out"),
    # --- reference: quantities, loads, labels, plausibility, output files
    (f"{REF} --disp '10 mm'", 2, "without a space"),
    (f"{REF} --disp 2N", 2, "--disp: unit 'N' is not a unit of m"),
    (f"{REF} --force 2mm", 2, "--force: unit 'mm' is not a unit of N"),
    (f"{REF} --disp abc", 2, "--disp"),
    (f"{REF} --disp nan", 2, "--disp"),
    (f"{REF} --disp inf", 2, "--disp"),
    (f"{REF} --disp 1e", 2, "--disp"),
    (f"{REF} --disp ''", 2, "--disp"),
    (f"{REF} --disp 50mm", 2, "--disp 50mm is beyond 0.04 m"),
    (f"{REF} --disp -1e9", 2, "--disp -1e9 is beyond 0.04 m"),
    (f"{REF} --force 1e4N", 2, "--force 1e4N is beyond 400 N"),
    (f"{REF} --force -1kN", 2, "E·b·h"),
    ("reference --node 5 --disp 2mm --mesh-size 1", 2, "elements through"),
    ("reference --node 5 --disp 2mm --mesh-size 1e-6", 2, "elements through"),
    ("reference --node 5 --disp 2mm --mesh-size 0mm", 2, "--mesh-size must be a positive length"),
    ("reference --node 5 --disp 2mm --mesh-size 1kg", 2, "--mesh-size"),
    ("reference --node 5 --disp 2mm --quick --mesh-size 1mm", 2, "not allowed with argument"),
    ("reference --node 12 --disp 2mm --quick", 2, "node label 12 does not exist"),
    ("reference --node 0 --disp 2mm --quick", 2, "node label 0 does not exist"),
    ("reference --node -1 --disp 2mm --quick", 2, "node label -1 does not exist"),
    ("reference --node 1.5 --disp 2mm --quick", 2, "invalid int value: '1.5'"),
    ("reference --node 5 --node 6 --disp 2mm --quick", 2, "one --force or --disp per --node"),
    ("reference --node 5 --node 6 --disp 2mm --force 1N --quick", 2, "all --force or all --disp"),
    ("reference --node 5 --node 5 --disp 2mm --disp 3mm --quick", 2, "distinct"),
    ("reference --node 5 --quick", 2, "one --force or --disp per --node"),
    ("reference --disp 2mm --quick", 2, "required: --node"),
    (f"{REF} --disp 2mm --material rubber", 2, "invalid choice: 'rubber'"),
    (f"{REF} --disp 2mm --vtu {{a_folder}}", 2, "--vtu"),
    (f"{REF} --disp 2mm --plot {{tmp}}/no/such/f.png", 2, "--plot"),
    # --- convergence
    ("convergence --node 12", 2, "node label 12 does not exist"),
    ("convergence --node 5 --disp 2N", 2, "--disp: unit 'N'"),
    ("convergence --node 5 --sizes 0.5mm,abc", 2, "--sizes"),
    ("convergence --node 5 --sizes 0.5mm,-1mm", 2, "--sizes must be positive lengths"),
    # --- sense / push / solve
    ("sense --node 12 --disp 2mm", 2, "node label 12 does not exist"),
    # beyond what the finger can take: a contact point pushed past its width, a force stretching a wall 2×
    ("sense --node 5 --disp 1e9", 2, "beyond 0.04 m, the finger's width"),
    ("sense --node 5 --disp=-50mm", 2, "beyond 0.04 m"),
    ("sense --node 5 --disp=-1e9", 2, "beyond 0.04 m"),
    ("push --node 5 --force 1e9", 2, "beyond 400 N"),
    ("push --node 5 --force=-401N", 2, "beyond 400 N"),
    ("sense --node 3 --disp 2N", 2, "--disp: unit 'N' is not a unit of m"),
    ("sense --node 3 --disp '10 mm'", 2, "without a space"),
    ("sense --node 3 --disp abc", 2, "--disp"),
    ("sense --node 3 --disp nan", 2, "--disp: 'nan' is not a number"),
    ("sense --node 3 --disp 2mm --node 4", 2, "one disp per --node"),
    ("sense --node 3 --disp 2mm --mesh fine", 2, "mesh must be 'sparse', 'dense'"),
    ("sense --node 3 --disp 2mm --method magic", 2, "invalid choice: 'magic'"),
    ("sense --node 3 --disp 2mm --steps x", 2, "--steps must be an integer"),
    # the paper's method controls displacements only through its load ratios: here node 1 ends at 4.3 mm
    ("sense --node 1 --disp 2mm --node 2 --disp 10mm --method paper", 1, "no closer than its start"),
    ("sense --node 3 --disp 2mm --steps 0", 2, "--steps must be at least 1"),
    ("push --node 3 --force 0.1N --steps -1", 2, "--steps must be at least 1"),
    ("sense --disp 2mm", 2, "required: --node"),
    ("push --node 3 --force abc", 2, "is not a number"),
    ("push --node 3 --force 2mm", 2, "--force: unit 'mm' is not a unit of N"),
    ("push --node 3 --force inf", 2, "--force: 'inf' is not a number"),
    ("push --node 3 --node 4 --force 1N", 2, "one force per --node"),
    ("solve {tmp}/missing.json", 2, "does not exist"),
    ("solve {frame_list.json}", 2, "JSON object"),
    ("solve {not_json.json}", 2, "not valid JSON"),
    ("solve {frame_unknown.json}", 2, "unknown frame field(s) ['colour']"),
    ("solve {frame_no_I.json}", 2, "'I' is missing"),
    ("solve {frame_neg_E.json}", 2, "'E' must be positive (Pa)"),
    ("solve {frame_nan_A.json}", 2, "'A' must hold finite numbers (m²)"),
    ("solve {frame_idx_out.json}", 2, "0..2 (0-based)"),
    ("solve {frame_support_short.json}", 2, "supports"),
    ("solve {frame_support_idx.json}", 2, "supports"),
    ("solve {frame_load_short.json}", 2, "loads"),
    ("solve {frame_dof.json}", 2, "dof must be 0 (ux), 1 (uy) or 2"),
    ("solve {frame_shear.json}", 2, "needs 'G' (Pa) or 'nu'"),
    ("solve {frame_steps0.json}", 2, "'steps' must be a positive integer"),
    ("solve {frame_steps_str.json}", 2, "'steps' must be a positive integer"),
    ("solve {frame_mechanism.json}", 1, "singular at frame node 0 (θz"),  # the pin at node 0 leaves θz free
    ("solve {frame_idx_float.json}", 2, "elements[1]: node index 1.7"),
    ("solve {frame_idx_bool.json}", 2, "elements[1]: node index True"),
    ("solve {frame_idx_str.json}", 2, "loads[0]: node index '2'"),
    ("solve {frame_E_str.json}", 2, "'E' must hold numbers (Pa)"),
    ("solve {frame_I_bool.json}", 2, "'I' must hold numbers (m⁴)"),
    ("solve {frame_nodes_nan.json}", 2, "'nodes' must hold finite numbers (m)"),
    ("solve {frame_nodes_str.json}", 2, "'nodes' must hold numbers (m)"),
    ("solve {frame_nodes_3d.json}", 2, "[x, y] pairs (m)"),
    ("solve {frame_loose_node.json}", 2, "node 3 belongs to no element"),
    ("solve {frame_no_elements.json}", 2, "at least one [i, j]"),
    ("solve {frame_load_str.json}", 2, "loads[0]' must hold numbers (N, N·m)"),
    ("solve {frame_load_huge.json}", 1, "beyond the beam model's validity"),
    ("sense --node 1 --disp 16mm", 1, "beyond the beam model's validity"),
    ("reference --node 1 --disp 16mm --quick", 1, "beyond the material law's validity"),
    ("solve {frame_support_flag.json}", 2, "supports[0]: each entry is [node, [fx, fy, fr]]"),
    ("solve {frame_shear_str.json}", 2, "'shear' must be true or false"),
    ("solve {frame_nu_big.json}", 2, "'nu' (Poisson's ratio, -)"),
    ("solve {frame_prescribed_str.json}", 2, "prescribed[0]' must hold numbers (m or rad)"),
    ("solve {frame_dof_bool.json}", 2, "prescribed[0]: dof must be 0 (ux)"),
    ("solve {frame_loads_dict.json}", 2, "'loads' must be a list of [node, [Fx, Fy, Mz]]"),
    # --- the command itself
    ("", 2, "required: command"),
    ("bend --node 5", 2, "invalid choice: 'bend'"),
    # --- the camera, the optimiser: files, options and values named as typed
    ("see {tmp}/no.mp4 --camera {tmp}/no.json --layout {tmp}/no.csv", 2, "--camera: camera file"),
    ("see {nu_str.json} --camera {tmp}/no.json --layout {nu_str.json}", 2, "--camera"),
    ("camera calibrate {tmp}/no.png --write {tmp}/cam.json", 2, "image"),
    ("camera render --out {tmp}/cr --size 0x0", 2, "--size must be 64..8192 x 48..8192 px, got '0x0'"),
    ("camera render --out {tmp}/cr --size abc", 2, "--size"),
    ("optimise --out {tmp}/op --objectives grip,bogus", 2, "--objectives: ['bogus'] unknown"),
    ("optimise --out {tmp}/op --stroke 50mm", 2, "--stroke must lie in (0, 20] mm, got 50mm"),
    ("optimise --out {tmp}/op --stroke abc", 2, "--stroke"),
    ("sense --node 5 --disp 2mm --colour red", 2, "unrecognized arguments: --colour"),
    # --- issue #33: an option the chosen mode ignores is refused; sizes bounded by the finger's own scale
    ("reference --node 5 --disp 1mm --quick --layers 4", 2, "--layers 4"),
    ("grasp --quick --object plate --radius abc", 2, "--radius abc: a plate has no radius"),
    ("grasp --quick --object plate --radius 5mm", 2, "a plate has no radius"),
    ("grasp --quick --radius 1e9", 2, "--radius 1e9 must lie in 0.1..800 mm"),
    ("grasp --quick --radius 0.01mm", 2, "--radius 0.01mm"),
    ("grasp --quick --radius abc", 2, "--radius"),
    ("grasp --quick --indent 30mm", 2, "--indent 30mm must lie in (0, 20) mm"),
    ("grasp --quick --indent abc", 2, "--indent"),
    ("grasp --quick --node=-2", 2, "--node -2 must lie in 0.5..9.906"),
    ("grasp --quick --height 2mm", 2, "--height 2mm must lie in 4..79.25 mm"),
    ("grasp --quick --node 11", 2, "--node 11"),
    ("grasp --quick --node abc", 2, "--node must be a number, got 'abc'"),
    ("grasp --quick --height 90mm", 2, "--height 90mm must lie in 4..79.25 mm"),
    ("grasp --quick --mu nan", 2, "--mu must be a finite number"),
    ("grasp --quick --mu 3", 2, "--mu 3 must lie in 0..2"),
    ("grasp --out {tmp}/g --indent abc", 2, "it takes no --indent"),
    ("grasp --out {tmp}/g --json --object box", 2, "--object, --json"),
    ("calibrate --no-progress --design {design_ok.json} --cases {cases_user.json}", 2, "--cases"),
    ("calibrate --no-progress --design {design_ok.json} --fit-E", 2, "--fit-E"),
    ("calibrate --no-progress --family --cases {cases_user.json}", 2, "--cases"),
    ("estimate-validate --out {tmp}/ev --seed 99999999999999999999", 2, "--seed"),
    ("estimate-validate --out {tmp}/ev --seed -1", 2, "--seed must be at least 0"),
    ("reference --node 5 --disp 1mm --quick --design {h_front_tiny.json}", 2, "h_front"),
    ("solve {frame_steps_5000_digits.json}", 2, "frame_steps_5000_digits.json"),
    ("tables --out '' --no-progress", 2, "--out ''"),
    ("snap --out '' --quick", 2, "--out ''"),
    ("designs --out '' --no-progress", 2, "--out ''"),
    ("idealisation --out '' --quick", 2, "--out ''"),
    ("estimate-validate --out '' --quick", 2, "--out ''"),
    ("grasp --out ''", 2, "--out ''"),
    ("sense --node 5 --disp 2mm --plot ''", 2, "--plot ''"),
    ("estimate --place 6 --layout ''", 2, "--layout ''"),
    ("calibrate --no-progress --write ''", 2, "--write ''"),
]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bad")
    paths = {"tmp": str(tmp)}
    for name, text in FILES.items():
        p = tmp / name
        if text is None:
            p.mkdir()
        else:
            p.write_bytes(text.encode("utf-8", "surrogateescape"))
        paths[name] = str(p)
    return paths


@pytest.fixture(autouse=True)
def _fast_scheduler_timeout(monkeypatch):
    monkeypatch.setattr(executor, "SCHEDULER_TIMEOUT_S", 1.0)


def _argv(line: str, files: dict) -> list[str]:
    for name, path in files.items():
        line = line.replace("{" + name + "}", shlex.quote(path))
    return shlex.split(line)


@pytest.mark.parametrize("line, code, word", CLI, ids=[f"{i:03d}" for i in range(len(CLI))])
def test_bad_command_line(capsys, files, line, code, word):
    got = main(_argv(line, files))
    out, err = capsys.readouterr()
    assert got == code, (out, err)
    assert "Traceback" not in err
    if code == 2:
        assert word in err, err
        assert len(err.strip().splitlines()) == 1, err  # one line, no usage block
    else:
        assert word in out + err


# ------------------------------------------------------------------ the public API

def _mesh():
    from reference_fem import build_mesh

    if not hasattr(_mesh, "value"):
        _mesh.value = build_mesh(quick=True)  # one quick mesh for every case that needs one
    return _mesh.value


def load_design(**kw):
    from geometry import FinRayDesign

    return FinRayDesign(**kw)


def _load_cases(files, name):
    from validation.cases import load_cases

    return load_cases(files[name])


def _solve(**kw):
    from reference_fem import solve_reference

    return solve_reference(_mesh(), **{"nodes": [5], **kw})


def _quantity(text, unit="m"):
    from geometry import parse_quantity

    return parse_quantity(text, unit, "--disp")


def _from_dict(d):
    from geometry import FinRayDesign

    return FinRayDesign.from_dict(d)


def _sense(labels, disp, **kw):
    from corot import from_design, sense

    return sense(from_design(load_design(), mesh="sparse", length_model="rigid", mu=0.4), labels, disp, **kw)


def _controls(**flat):
    from corot import PathControls

    return PathControls.of(n_inc=2, **flat)


def _frame_model(**kw):
    from corot import FrameModel

    args = {"X": [[0, 0], [1, 0]], "conn": [[0, 1]], "EA": 1e6, "EI": 1e2, "kGA": None, "arm": None, "cut": None,
            "fixed": [True] * 3 + [False] * 3, **kw}
    return FrameModel(**args)


def _push(labels, forces):
    from corot import from_design, push

    return push(from_design(load_design(), mesh="sparse", length_model="rigid", mu=0.4), labels, forces)


def _exc(name):
    """The exception class ``name`` ("module.Class")."""
    import importlib

    mod, _, cls = name.rpartition(".")
    return getattr(importlib.import_module(mod or "builtins"), cls)


#: (call, exception, a word of its message). ``call`` takes the files fixture.
API = [
    (lambda f: load_design(nu="0.3"), "geometry.DesignError", "nu must be a number in -"),
    (lambda f: load_design(E=True), "geometry.DesignError", "E must be a number in Pa"),
    (lambda f: load_design(width=float("nan")), "geometry.DesignError", "width must be a finite number in m"),
    (lambda f: load_design(n_crossbeams=True), "geometry.DesignError", "n_crossbeams"),
    (lambda f: load_design(n_crossbeams=9.0), "geometry.DesignError", "n_crossbeams must be an integer"),
    (lambda f: load_design(alpha=float("inf")), "geometry.DesignError", "alpha"),
    (lambda f: _from_dict({"nu": "0.3"}), "geometry.DesignError", "nu"),
    (lambda f: _from_dict({"n_crossbeams": float("nan")}), "geometry.DesignError", "n_crossbeams"),
    (lambda f: _from_dict(["nu"]), "geometry.DesignError", "field: value pairs"),
    (lambda f: _from_dict({"shape": 1}), "geometry.DesignError", "unknown design field"),
    (lambda f: load_design().check_label(True), "geometry.DesignError", "node label True"),
    (lambda f: load_design().check_label(5.0), "geometry.DesignError", "node label 5.0"),
    (lambda f: _quantity("10 mm"), "geometry.QuantityError", "without a space"),
    (lambda f: _quantity("2N"), "geometry.QuantityError", "not a unit of m"),
    (lambda f: _quantity(float("nan")), "geometry.QuantityError", "finite"),
    (lambda f: _load_cases(f, "cases_cols_str.json"), "validation.cases.CaseError", "table X row 1"),
    (lambda f: _load_cases(f, "a_folder"), "validation.cases.CaseError", "is a directory"),
    (lambda f: _load_cases(f, "cases_list.json"), "validation.cases.CaseError", "'tables' list"),
    (lambda f: _solve(disp=[0.05]), "ValueError", "at most 0.04 m"),
    (lambda f: _solve(force=[1e9]), "ValueError", "at most 400 N"),
    (lambda f: _solve(disp=[[1e-3], [-1e9]]), "ValueError", "beyond what the model represents"),
    (lambda f: _solve(disp=[float("nan")]), "ValueError", "finite (in m)"),
    (lambda f: _solve(disp=["2mm"]), "ValueError", "must be numbers (in m)"),
    (lambda f: _solve(disp=[1e-3, 1e-3]), "ValueError", "n_pad = 1"),
    (lambda f: _solve(disp=np.empty((0, 1))), "ValueError", "at least one waypoint"),
    (lambda f: _solve(), "ValueError", "exactly one of force (N) or disp (m)"),
    (lambda f: _solve(nodes=[5, 5], disp=[1e-3, 1e-3]), "ValueError", "distinct"),
    (lambda f: _solve(nodes=[12], disp=[1e-3]), "geometry.DesignError", "node label 12"),
    (lambda f: _solve(force=[0.1], guide_disp=[0.5]), "ValueError", "guide_disp of 0.5 m"),
    (lambda f: _solve(disp=[1e-3], max_step=float("nan")), "ValueError", "max_step must be a positive length"),
    (lambda f: cache.DiskCache(f["a_file.txt"]), "validation.run.cache.CacheDirError", "is a file"),
    (lambda f: _sense([12], [1e-3]), "corot.ModelError", "node label 12 does not exist"),
    (lambda f: _sense([3, 3], [1e-3, 1e-3]), "corot.ModelError", "repeated"),
    (lambda f: _push([3], [float("nan")]), "corot.ModelError", "finite numbers (N)"),
    (lambda f: _push([3, 4], [0.1]), "corot.ModelError", "forces (N)"),
    (lambda f: _sense([True], [1e-3]), "corot.ModelError", "node labels must be integers"),
    (lambda f: _sense(["5"], [1e-3]), "corot.ModelError", "node labels must be integers"),
    (lambda f: _sense([5], [1e-3], controls=_controls(tol=1e3)), "corot.ModelError", "tol (relative residual tolerance, -)"),
    (lambda f: _sense([5], [1e-3], controls=_controls(tol=float("nan"))), "corot.ModelError", "tol (relative"),
    (lambda f: _sense([5], [1e-3], controls=_controls(tol=True)), "corot.ModelError", "tol (relative"),
    (lambda f: _sense([5], [1e-3], controls=_controls(atol=float("nan"))), "corot.ModelError", "atol (absolute residual tolerance, N)"),
    (lambda f: _sense([5], [1e-3], controls=_controls(max_iter=2.5)), "corot.ModelError", "max_iter"),
    (lambda f: _frame_model(EA=True), "corot.ModelError", "A·E (EA) must be a number"),
    (lambda f: _frame_model(EI="1e3"), "corot.ModelError", "E·I (EI) must be a number"),
]


@pytest.mark.parametrize("call, exc, word", API, ids=[f"api{i:02d}" for i in range(len(API))])
def test_bad_api_call(files, call, exc, word):
    with pytest.raises(_exc(exc)) as info:
        call(files)
    msg = str(info.value)
    assert word in msg
    assert len(msg.splitlines()) == 1


def test_the_battery_has_at_least_100_cases_over_every_subcommand():
    import argparse

    from validation.cli.app import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    commands = {shlex.split(line)[0] for line, _, _ in CLI if line}
    assert commands >= set(sub.choices), set(sub.choices) - commands  # every subcommand, and "bend" (none)
    assert len(CLI) + len(API) >= 100


def test_a_negative_push_with_a_unit_is_a_value(capsys):
    # "--disp -2mm" used to be an argparse error (it looks like an option); the reference pulls the pad
    # back by 2 mm, and pulling takes a force of the opposite sign (+x is into the finger)
    assert main(["reference", "--node", "5", "--disp", "-2mm", "--quick", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["displacements_m"][0][0] == pytest.approx(-2e-3, abs=1e-12)  # exact displacement control
    assert d["forces_N"][0][0] < 0


def test_reference_json_never_holds_nan(capsys, monkeypatch):
    # a path that reaches no waypoint has NaN forces inside: the JSON must say null (RFC 8259 has no NaN),
    # and the table must not print a row of nan
    import reference_fem

    real = reference_fem.solve_reference

    def short(mesh, nodes, **kw):
        return real(mesh, nodes, max_substeps=1, max_cutbacks=0, max_step=1e-4, **kw)

    monkeypatch.setattr(reference_fem, "solve_reference", short)
    assert main(["reference", "--node", "5", "--disp", "2mm", "--quick", "--json"]) == 1
    text = capsys.readouterr().out
    d = json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in the JSON output"))
    assert d["forces_N"] == [[None]] and not d["converged"]
    assert main(["reference", "--node", "5", "--disp", "2mm", "--quick"]) == 1
    out = capsys.readouterr().out
    assert "nan" not in out.lower() and "no waypoint reached" in out


def test_ctrl_c_in_tables_is_one_line_with_what_was_saved(capsys, files, monkeypatch):
    def interrupted(self, jobs, desc=""):
        self.n_saved = 3
        raise executor.RunInterrupted(f"interrupted during {desc}: 3 reference result(s) of this run saved to "
                                    f"the cache {self.cache.dir}; run again to resume")

    monkeypatch.setattr(executor.Runner, "run", interrupted)
    argv = _argv(f"{TAB} --cases {{cases_user.json}} --quick", files)
    assert main(argv) == 130  # 128 + SIGINT, as a shell reports a command stopped by Ctrl-C
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "3 reference result(s)" in err and "cache" in err


def test_an_unreachable_scheduler_is_one_line_exit_2(capsys, files):
    # nothing listens on port 1; the runner says so after SCHEDULER_TIMEOUT_S (1 s here) instead of a traceback
    argv = _argv(f"{TAB} --cases {{cases_user.json}} --quick --scheduler tcp://127.0.0.1:1 --cache {{tmp}}/empty",
                 files)
    pytest.importorskip("distributed")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "unreachable" in err and "tcp://127.0.0.1:1" in err and len(err.strip().splitlines()) == 1
