"""The cases of ``test_contract_by_class.py``, by class of issue #25, as data.

Each list names every command or option its class touches: a new command or option is covered by adding
one line to the list of its class. ``{name}`` is a file of ``test_contract_by_class.FILES`` (written into a
temporary folder), ``{tmp}`` that folder, ``{f}`` the file or path under test; ``{9x5000}`` is "9" written
5000 times (put in after the line is split into arguments).
"""

from __future__ import annotations

# ------------------------------------------------------------------ 1. the error boundary: input files
#: Every file option of every command (``{f}`` the file), with what else it needs to parse.
INPUT_OPTIONS = [
    "sense --node 5 --disp 2mm --design {f}",
    "push --node 5 --force 0.1N --design {f}",
    "sense --node 5 --stream --design {f}",
    "estimate --markers {markers.csv} --design {f}",
    "reference --node 5 --disp 2mm --quick --design {f}",
    "convergence --node 5 --design {f}",
    "tables --out {tmp}/o --no-progress --design {f}",
    "calibrate --no-progress --design {f}",
    "sense --node 5 --disp 2mm --model {f}",
    "push --node 5 --force 0.1N --model {f}",
    "estimate --markers {markers.csv} --model {f}",
    "designs --out {tmp}/o --no-progress --model {f}",
    "designs --out {tmp}/o --no-progress --designs {f}",
    "calibrate --family --no-progress --designs {f}",
    "tables --out {tmp}/o --no-progress --cases {f}",
    "calibrate --no-progress --cases {f}",
    "solve {f}",
    "estimate --markers {f}",
    "grasp --quick --design {f}",
    "see {a_file.txt} --camera {cam.json} --layout {markers.csv} --design {f}",
    "see {a_file.txt} --camera {f} --layout {markers.csv}",
    "see {a_file.txt} --camera {cam.json} --layout {f}",
]

#: Bad input files: (kind, the file, a word of the one-line message).
BAD_FILES = [
    ("folder", "{a_folder}", "directory"),
    ("missing", "{tmp}/missing.json", "does not exist"),
    ("symlink loop", "{loop.json}", "symbolic links"),
    ("100k-character path", "{tmp}/{ax100000}", "too long"),
    ("not UTF-8", "{latin1.json}", "UTF-8"),
    ("JSON 100000 deep", "{deep.json}", "nested"),
    ("17 MB, one CSV field", "{big.csv}", "MiB"),
    ("empty", "{empty.json}", ""),
]

# ------------------------------------------------------------------ 1. the error boundary: output paths
#: Every output folder option ({f} the folder).
OUTPUT_DIRS = [
    "snap --out {f} --quick",
    "idealisation --out {f} --quick",
    "estimate-validate --out {f} --quick",
    "grasp --out {f}",
    "camera render --out {f}",
    "grasp --fingers 2 --out {f}",
    "tables --out {f} --no-progress",
    "designs --out {f} --no-progress",
    "optimise --out {f} --quick --no-progress",
]
BAD_DIRS = [
    ("an existing file", "{a_file.txt}"),
    ("under a file", "{a_file.txt}/sub"),
    ("under /proc", "/proc/finray-no-such/out"),
    ("a 300-character name", "{tmp}/{dx300}"),
]
#: Every output file option ({f} the file) and the name ending it takes.
OUTPUT_FILES = [
    ("sense --node 5 --disp 2mm --plot {f}", ".png"),
    ("push --node 5 --force 0.1N --plot {f}", ".png"),
    ("reference --node 5 --disp 2mm --quick --plot {f}", ".png"),
    ("reference --node 5 --disp 2mm --quick --vtu {f}", ".vtu"),
    ("calibrate --no-progress --write {f}", ".json"),
    ("see {a_file.txt} --camera {cam.json} --layout {markers.csv} --annotate {f}", ".mp4"),
    ("camera calibrate {a_file.txt} --write {f}", ".json"),
    ("grasp --fingers 2 --stroke 1mm --plot {f}", ".png"),
    ("grasp --fingers 2 --stroke 1mm --vtu {f}", ".vtu"),
]
BAD_OUTPUT_FILES = [
    ("a folder", "{a_folder}"),
    ("missing folder", "{tmp}/no/such/f{ext}"),
    ("under /proc", "/proc/finray-no-such{ext}"),
    ("a foreign ending", "{tmp}/out.txt"),
]

# ------------------------------------------------------------------ 2. output that cannot be written
#: Every command's quickest run that writes to stdout: (command line, stdin).
OUTPUT_COMMANDS = [
    ("sense --node 5 --disp 2mm", None),
    ("sense --node 5 --disp 2mm --json", None),
    ("push --node 5 --force 0.1N", None),
    ("push --node 5 --force 0.1N --json", None),
    ("solve {frame.json}", None),
    ("solve {frame.json} --json", None),
    ("estimate --markers {markers.csv}", None),
    ("estimate --markers {markers.csv} --json", None),
    ("sense --node 5 --stream", "[0.002]\n"),
    ("estimate --markers {markers.csv} --stream", "{frame_line}\n"),
    ("sense --help", None),
]
#: stdout that fails: full disk, a pipe closed early, a closed file, a closed fd 1 at start (None).
BROKEN_STDOUTS = ["full", "broken pipe", "closed", "none"]
#: The same in a real process (a shell's redirections).
REAL_OUTPUT_COMMANDS = ["sense --node 5 --disp 2mm --json", "sense --node 5 --stream --backend numpy"]
REAL_BROKEN = ["/dev/full", "read end closed", "stdout closed"]

# ------------------------------------------------------------------ 3. Ctrl-C
#: Every command, in a run long enough to be interrupted after INTERRUPT_S: (command line, stdin).
#: stdin "block": a pipe that never delivers a line.
INTERRUPT_COMMANDS = [
    ("sense --node 5 --disp 10mm --steps 10000", None),
    ("sense --node 5 --disp 10mm --steps 10000 --backend numba", None),
    ("push --node 5 --force 1N --steps 10000", None),
    ("sense --node 5 --stream", "block"),
    ("estimate --markers {markers.csv} --stream", "block"),
    ("solve {long_frame.json}", None),
    ("reference --node 5 --disp 10mm --quick", None),
    ("convergence --node 5 --sizes 1mm,0.9mm,0.8mm", None),
    ("tables --out {tmp}/ti --cases {cases.json} --quick --no-cache --no-progress --jobs 1", None),
    ("calibrate --cases {cases_II.json} --quick --no-cache --no-progress --jobs 1", None),
    ("designs --out {tmp}/di --quick --only t05-n5 --no-e --no-cache --no-progress --jobs 1", None),
    ("estimate-validate --out {tmp}/ei --quick --trials 1", None),
    ("snap --out {tmp}/si --mesh-size 1mm --case 9", None),
    ("idealisation --out {tmp}/ii --quick --nodes 5 --mesh-size 1mm --layers 1", None),
]

# ------------------------------------------------------------------ 4. bounded work
#: (command line, stdin, a word of the message): each refused, exit 2, the option or field and its limit named.
BOUNDS = [
    ("sense --node 5 --disp 2mm --steps 100000000", None, "--steps must be at most 10000"),
    ("push --node 5 --force 0.1N --steps 100000000", None, "--steps must be at most 10000"),
    ("estimate --markers {markers.csv} --steps 100000000", None, "--steps must be at most 10000"),
    ("sense --node 5 --stream --steps 100000000", "[0.001]\n", "--steps must be at most 10000"),
    ("sense --node 5 --disp 2mm --steps 10001", None, "--steps must be at most 10000"),
    ("sense --node 5 --disp 2mm --steps {9x5000}", None, "--steps must be an integer"),
    ("sense --node 5 --disp 2mm --mesh 200000", None, "--mesh"),
    ("push --node 5 --force 0.1N --mesh 200000", None, "--mesh"),
    ("estimate --markers {markers.csv} --mesh 200000", None, "--mesh"),
    ("sense --node 5 --disp 2mm --mesh 101", None, "1..100"),
    ("sense --node 5 --disp 2mm --mesh {7x5000}", None, "--mesh"),
    ("solve {frame_steps_huge.json}", None, "'steps' must be a positive integer of at most 10000"),
    ("solve {frame_steps_10001.json}", None, "at most 10000"),
    ("solve {frame_steps_digits.json}", None, "'steps'"),
    ("sense --node {5x5000} --disp 2mm", None, "--node"),
    ("reference --node {5x5000} --disp 2mm --quick", None, "--node"),
    ("sense --node 5 --disp {1x1000000}", None, "--disp"),
    ("push --node 5 --force {1x1000000}N", None, "--force"),
    ("reference --node 5 --disp 2mm --quick --3d --layers 1000000", None, "--layers must be at most 16"),
    ("idealisation --out {tmp}/ib --quick --layers 1000000", None, "--layers"),
    ("estimate-validate --out {tmp}/eb --trials 1000000000", None, "--trials must be at most 10000"),
    ("tables --out {tmp}/tb --no-progress --mesh-size 1e-9", None, "elements through"),
    ("optimise --out {tmp}/ob --evaluations 100000000", None, "--evaluations must be at most 1000000"),
    ("optimise --out {tmp}/ob --pop 100000", None, "--pop must be at most 1000"),
    ("reference --node 5 --disp 2mm --mesh-size 1e-9", None, "elements through"),
    ("convergence --node 5 --sizes 1e-9,1e-9,1e-9", None, "elements through"),
    ("idealisation --out {tmp}/ib --quick --mesh-size 1e-9", None, "--mesh-size"),
    ("sense --node 5 --disp 2mm --design {design_digits.json}", None, "E"),
    ("sense --node 5 --disp 2mm --model {model_digits.json}", None, "model file"),
    ("tables --out {tmp}/tb --no-progress --cases {cases_digits.json}", None, "column"),
    ("estimate --markers {markers_digits.csv}", None, "s_mm"),
    ("sense --node 5 --disp 2mm --design {design_deep65.json}", None, "the limit of 64"),
    ("solve {frame_deep65.json}", None, "the limit of 64"),
    ("tables --out {tmp}/tb --no-progress --cases {cases_deep65.json}", None, "the limit of 64"),
]
#: --stream lines beyond a bound: each answered by a line with "error", exit 2 at the end.
STREAM_BOUNDS = [
    ("sense --node 5 --stream", "[" * 65 + "]" * 65),
    ("sense --node 5 --stream", "[" + "1" * 100_000 + "]"),
    ("estimate --markers {markers.csv} --stream", '{"disp_mm": ' + "[" * 70 + "]" * 70 + "}"),
]

# ------------------------------------------------------------------ 5. errors name what the user typed
NAMES = [
    ("sense --node 5 --disp 2mm --steps 0", "--steps"),
    ("push --node 5 --force 0.1N --steps 0", "--steps"),
    ("estimate --markers {markers.csv} --steps 0", "--steps"),
    ("sense --node 5 --stream --steps -3", "--steps"),
    ("estimate --markers {markers_bad_line5.csv}", "line 5"),
    ("estimate --markers {markers_extra_line4.csv}", "line 4"),
    ("sense --node 5 --disp 2mm --model {model_mu_abc.json}", "mu"),
    ("push --node 5 --force 0.1N --model {model_mu_abc.json}", "mu"),
    ("sense --node 5 --disp 2mm --design {design_E_abc.json}", "E must be a number"),
    ("solve {frame_E_abc.json}", "'E'"),
    ("sense --node 5 --disp 2mm --design {design_E_1M_digits.json}", "E must be a finite number"),
    ("solve {frame_E_1M_digits.json}", "'E'"),
    ("estimate --markers {markers_latin1.csv}", "not UTF-8"),
    ("sense --node 5 --disp 2mm --design {latin1.json}", "not UTF-8"),
    # issue #33: the value as typed, with its unit, never a derived quantity
    ("sense --node 5 --disp 50mm", "--disp 50mm is beyond"),
    ("push --node 5 --force 2kN", "--force 2kN is beyond"),
    ("grasp --quick --node=-2", "--node -2"),
    ("grasp --quick --height 0.2", "--height 0.2 must"),
    ("grasp --quick --indent 25mm --indent 2mm", "--indent 25mm"),
    ("reference --node 5 --disp 1mm --quick --layers 3", "--layers 3"),
    ("reference --node 5 --disp 50mm --quick", "--disp 50mm is beyond 0.04 m"),
    ("reference --node 5 --force 1e9 --quick", "--force 1e9 is beyond"),
    ("estimate-validate --out {tmp}/en --seed 12345678901234567890", "--seed"),
]

# ------------------------------------------------------------------ 6. strict parsing, one rule per field
STRICT = [
    ("estimate --markers {markers_extra_line4.csv}", None, "values for the header's"),
    ("estimate --markers {markers_short_line3.csv}", None, "line 3"),
    ("sense --node 5 --disp 2mm --model {model_mu_true.json}", None, "mu"),
    ("estimate --markers {markers_s_true.json}", None, "s_mm must be a number"),
    ("estimate --markers {markers_sigma_false.json}", None, "sigma_mm must be a number"),
    ("solve {frame_A_true.json}", None, "'A'"),
    ("sense --node 5 --disp 2mm --design {design_nu_true.json}", None, "nu"),
    ("convergence --node 5 --sizes ''", None, "--sizes"),
    ("convergence --node 5 --sizes ,", None, "--sizes"),
    ("tables --out {tmp}/ts --no-progress --only ''", None, "--only"),
    ("sense --node 5 --disp ''", None, "--disp"),
    ("push --node 5 --force ''", None, "--force"),
    ("sense --node 5 --disp 0.5", None, "beyond 0.04 m"),
    ("optimise --out {tmp}/os --objectives grip,beauty", None, "--objectives"),
    ("optimise --out {tmp}/os --vary h_front,colour", None, "--vary"),
    ("optimise --out {tmp}/os --stroke -2mm", None, "--stroke"),
]
#: --stream samples checked as the options are: (command line, the bad line); exit 2 at the end.
STRICT_STREAM = [
    ("sense --node 5 --stream", "[0.5]"),
    ("sense --node 5 --stream", "[-0.5]"),
    ("sense --node 5 --stream", '{"disp_m": [0.5]}'),
    ("sense --node 5 --stream", "[NaN]"),
    ("sense --node 5 --stream", "[true]"),
    ("sense --node 5 --stream", "[0.001, 0.002]"),
    ("estimate --markers {markers.csv} --stream", "{bool_frame_line}"),
    ("estimate --markers {markers.csv} --stream", "{sigma_true_frame_line}"),
    ("estimate --markers {markers.csv} --stream", "{sigma_tiny_frame_line}"),
    ("estimate --markers {markers.csv} --stream", "{huge_frame_line}"),
]

# ------------------------------------------------------------------ 7. inputs read once (a pipe, as <(cat f))
#: (command line with {pipe:NAME} for a file given through a pipe, expected exit code, a word of the output).
READ_ONCE = [
    ("sense --node 5 --disp 2mm --design {pipe:design.json}", 0, "converged"),
    ("push --node 5 --force 0.1N --design {pipe:design.json}", 0, "converged"),
    ("sense --node 5 --stream --design {pipe:design.json}", 0, ""),
    ("estimate --markers {markers.csv} --design {pipe:design.json}", 0, "model"),
    ("sense --node 5 --disp 2mm --model {pipe:model.json}", 0, "converged"),
    ("push --node 5 --force 0.1N --model {pipe:model.json}", 0, "converged"),
    ("estimate --markers {pipe:markers.csv}", 0, "model"),
    ("solve {pipe:frame.json}", 0, "converged"),
    ("tables --out {tmp}/tp --no-progress --cases {pipe:cases.json} --only XI", 2, "unknown ['XI']"),
    ("convergence --node 5 --design {pipe:design.json} --sizes ,", 2, "--sizes"),
    ("reference --node 5 --disp 1mm --quick --design {pipe:design.json}", 0, "converged"),
]

# ------------------------------------------------------------------ 8. live caches
#: Claim files that are abandoned: (kind, claim text or None for a folder, age [s]); each is taken over.
ABANDONED_CLAIMS = [
    ("empty", "", 60.0),
    ("pid 1", '{"pid": 1, "host": "{host}"}', 0.0),
    ("a live process that is no finray run", '{"pid": {sleeper}, "host": "{host}", "run": "finray", "started": "0"}',
     0.0),
    ("older than CLAIM_STALE_S", '{"pid": {sleeper}, "host": "elsewhere", "run": "finray", "started": "0"}',
     25 * 3600.0),
    ("not JSON", "{pid", 60.0),
    ("a dead process", '{"pid": {dead}, "host": "{host}", "run": "finray", "started": "0"}', 0.0),
]
#: The commands that take the cache folder from FINRAY_CACHE.
CACHE_COMMANDS = [
    "tables --out {tmp}/tc --no-progress --cases {cases.json} --quick",
    "calibrate --no-progress --quick --cases {cases_II.json}",
    "designs --out {tmp}/dc --no-progress --quick --only t05-n5",
]

# ------------------------------------------------------------------ 9. environment
#: Commands whose output holds θ, σ, µ or ·, run with PYTHONIOENCODING=ascii: (command line, a word of stdout).
ASCII_COMMANDS = [
    ("solve {frame.json}", "theta"),
    ("estimate --markers {markers.csv}", "sigma"),
    ("sense --node 5 --disp 2N", ""),  # the error lists um and µm
    ("push --node 5 --force 0.1N", "converged"),
]

# ------------------------------------------------------------------ 10. nothing foreign in the output
FOREIGN = [
    ("reference --node 5 --disp 2mm --quick --vtu {tmp}/x.txt", "--vtu"),
    ("sense --node 5 --disp 2mm --plot {tmp}/x.txt", "--plot"),
    ("estimate --markers {markers_sigma_tiny.csv}", "sigma"),
    ("estimate --markers {markers_sigma_tiny.csv} --json", "sigma"),
]

# ------------------------------------------------------------------ 11. every subcommand runs
#: The quickest real run of every subcommand: (command line, exit code, files it writes into {tmp}/NAME).
SMOKE = {
    "sense": ("sense --node 5 --disp 2mm --json", 0, ()),
    "push": ("push --node 5 --force 0.1N --json", 0, ()),
    "solve": ("solve {frame.json} --json", 0, ()),
    "estimate": ("estimate --markers {markers.csv} --json", 0, ()),
    "reference": ("reference --node 5 --disp 1mm --quick --json", 0, ()),
    "convergence": ("convergence --node 5 --sizes 1mm,0.9mm,0.8mm --json", 0, ()),
    "tables": ("tables --out {tmp}/tables --cases {cases.json} --quick --no-cache --no-progress --jobs 1", 0,
               ("tables/report.md",)),
    "calibrate": ("calibrate --cases {cases_II.json} --quick --no-cache --no-progress --jobs 1 --write "
                  "{tmp}/cal.json", 0, ("cal.json",)),
    "estimate-validate": ("estimate-validate --out {tmp}/ev --quick --trials 1", 0, ("ev/estimate.md",)),
    "snap": ("snap --out {tmp}/snap --mesh-size 1mm --case 9", 0, ("snap/snap.md", "snap/snap_9_path.png")),
    "idealisation": ("idealisation --out {tmp}/ideal --quick --nodes 5 --mesh-size 1mm --layers 1", 0,
                     ("ideal/idealisation.md", "ideal/idealisation.png")),
}
#: Subcommands whose quickest real run is a test elsewhere in the default suite (module, test function).
SMOKE_ELSEWHERE = {
    "designs": ("test_design_family", "test_held_out_gate_on_the_quick_mesh"),
    "grasp": ("test_grasp_gate", "test_grasp_cli_runs_and_converges"),
    "see": ("test_camera_cli", "test_see_images_one_json_line_per_frame_and_an_annotated_video"),
    "camera": ("test_camera_cli", "test_camera_calibrate_writes_a_camera_file"),
    "optimise": ("test_optimise", "test_optimise_cli_quick_writes_the_front"),
}

# ====================================================================== issue #33: a hostile new user's classes
# ------------------------------------------------------------------ 12. outputs are transactions
#: Every output file option in a run that fails after its pre-check ({f} the output, a bad value later on):
#: the target (an existing file, or a dangling symlink's target) is left exactly as it was.
FAILED_RUNS = [
    ("sense --node 5 --disp 0.5 --plot {f}", ".png"),
    ("push --node 5 --force 1e9 --plot {f}", ".png"),
    ("reference --node 5 --disp 1mm --quick --layers 4 --plot {f}", ".png"),
    ("reference --node 5 --disp 1mm --quick --layers 4 --vtu {f}", ".vtu"),
    ("estimate --place 6 --layout {f} --sigma 0", ".csv"),
    ("calibrate --no-progress --write {f} --family --design {design.json}", ".json"),
]
#: Quick runs that write an output file, with the write made to fail (a full disk): exit 1, the target unchanged.
FULL_DISK_RUNS = [
    ("sense --node 5 --disp 2mm --plot {f}", ".png"),
    ("reference --node 5 --disp 1mm --quick --vtu {f}", ".vtu"),
    ("estimate --place 4 --layout {f}", ".csv"),
]
#: Outputs that are no regular file: (kind, how it is made); each refused by its pre-check at once.
NOT_REGULAR = ["fifo", "symlink to /dev/full", "/dev/null", "symlink to a fifo"]

# ------------------------------------------------------------------ 13. streams are bounded
#: (command line, stdin, the line number the error names): a line over the limit, no newline.
LONG_LINES = [
    ("sense --node 5 --stream", "{long}", "line 1"),
    ("sense --node 5 --stream", "[0.001]\n{long}", "line 2"),
    ("estimate --markers {markers.csv} --stream", "{long}", "line 1"),
    ("estimate --markers {markers.csv} --stream", "{frame_line}\n\n{long}\n{frame_line}\n", "line 3"),
]
#: --stream commands with stdin closed (``<&-``): one line, exit 2.
CLOSED_STDIN = ["sense --node 5 --stream", "estimate --markers {markers.csv} --stream"]
#: Strings where a stream takes numbers: an error line each, exit 2.
STRING_STREAM = [
    ("sense --node 5 --stream", '["0.001"]'),
    ("sense --node 5 --stream", '{"disp_m": ["0.001"]}'),
    ("estimate --markers {markers.csv} --stream", "{string_frame_line}"),
    ("estimate --markers {markers.csv} --stream", "{string_sigma_frame_line}"),
]

# ------------------------------------------------------------------ 14. exit codes by cause, whatever stderr is
#: Bad input, run with stderr closed, full or None: exit 2 all the same.
BAD_WITH_BROKEN_STDERR = [
    "push --node 5 --force 1e9",
    "sense --node 5 --disp abc",
    "reference --node 5 --disp 1mm --quick --layers 4",
    "grasp --quick --node=-2",
    "estimate --markers {tmp}/missing.csv",
]
BROKEN_STDERRS = ["full", "closed", "none"]

# ------------------------------------------------------------------ 15. strict JSON from every --json output
#: Every quick --json (or --stream) output: (command line, stdin), parsed with a strict parser.
JSON_OUTPUTS = [
    ("sense --node 5 --disp 2mm --json", None),
    ("sense --node 5 --node 7 --disp 4mm --disp 2mm --json", None),
    ("push --node 5 --force 0.1N --json", None),
    ("solve {frame.json} --json", None),
    ("estimate --markers {markers.csv} --json", None),
    ("push --node 9 --force 0.5N --json", None),
    ("sense --node 5 --stream", "[0.002]\n[0.5]\n[0.003]\n"),
    ("estimate --markers {markers.csv} --stream", "{frame_line}\n{huge_frame_line}\n"),
    ("reference --node 5 --disp 1mm --quick --json", None),
]
