"""Exit codes shared by every command (DESIGN.md, "Exit codes and errors")."""

from enum import IntEnum


class ExitCode(IntEnum):
    """What a CI job reads from a calibra command.

    Verdict commands own 0, 1 and 2 (certify: CERTIFIED / PROVISIONAL / NOT CERTIFIED; score:
    >=75 / 40-74 / <40). ERROR means the check itself could not run: bad input or a crash, so a
    pipeline can tell "the data failed" from "calibra could not look at the data".
    """

    OK = 0
    WARN = 1
    FAIL = 2
    ERROR = 3
