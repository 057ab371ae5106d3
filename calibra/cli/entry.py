"""The console script: as light as a module can be, so Ctrl-C while the command is still being
imported (the first second) ends with one line and exit code 3, not a traceback."""

import sys

INTERRUPTED = "Interrupted; nothing half-written was kept.\n"
ERROR = 3  # calibra.exit_codes.ExitCode.ERROR, not imported: nothing heavy before the guard


def run() -> None:
    try:
        from calibra.cli.main import run as main

        main()
    except KeyboardInterrupt:
        sys.stderr.write(INTERRUPTED)
        sys.exit(ERROR)
