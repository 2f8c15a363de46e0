import os
import sys

try:
    from validation.cli import main
except KeyboardInterrupt:  # Ctrl-C while the command line loads: one line, as inside the command
    sys.stderr.write("finray: interrupted (Ctrl-C)\n")
    sys.exit(130)

code = main()
if code in (130, 143):
    # Interrupted, and said so. A KeyboardInterrupt that once crossed an evaluation inside a library (while the
    # packages load) leaves CPython's "unhandled Ctrl-C" flag set, and the interpreter would then end itself by
    # SIGINT after finalising (exit -2, not 130): flush and leave with the code the run decided.
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):
            pass
    os._exit(code)
sys.exit(code)
