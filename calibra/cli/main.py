"""The calibra command: every command composed into one typer app."""

import ctypes
import sys
from typing import Annotated

import typer

from calibra import __version__
from calibra.cli import (
    audit,
    card,
    certify,
    claims,
    compare,
    corrupt,
    demo,
    land,
    profile,
    prune,
    query,
    references,
    score,
)
from calibra.exit_codes import ExitCode

app = typer.Typer(
    name="calibra",
    help="Dataset observability and coreset selection for robot imitation learning. "
         "`calibra DATASET` runs `calibra audit DATASET`.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)
for module in (audit, query, demo, land, corrupt, score, certify, profile, references, claims, compare, card, prune):
    name = module.__name__.rsplit(".", 1)[1]
    app.command(name=name)(getattr(module, name))  # each module holds one command, named as the module


def _version(value: bool) -> None:
    if value:
        typer.echo(f"calibra {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Calibra: find what is wrong with robot demonstration data, before training on it."""


def _with_default_command(argv: list[str]) -> list[str]:
    # `calibra DATASET [options]` is `calibra audit DATASET [options]`.
    commands = {c.name for c in app.registered_commands}
    if argv and not argv[0].startswith("-") and argv[0] not in commands:
        return ["audit", *argv]
    return argv


# typer raises click's UsageError (vendored in recent typer): find the class without naming its module.
_USAGE_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "UsageError")


def _tune_malloc() -> None:
    """Let glibc keep freed memory for reuse instead of returning it at once: the metrics allocate
    and free many temporaries of a few MB, and each fresh page is a fault (about 0.5 s of a cold
    audit of a million frames). Only the command does this; importing calibra changes nothing."""
    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return  # not glibc
    libc.mallopt(-3, 64 << 20)  # M_MMAP_THRESHOLD: blocks under 64 MB come from the heap
    libc.mallopt(-1, 128 << 20)  # M_TRIM_THRESHOLD: keep up to 128 MB free before trimming


def run() -> None:
    """The console-script entry point. Usage errors exit 3, as bad input: 1 and 2 are verdicts."""
    _tune_malloc()
    try:
        code = app(args=_with_default_command(sys.argv[1:]), prog_name="calibra", standalone_mode=False)
    except _USAGE_ERROR as exc:
        exc.show()
        sys.exit(ExitCode.OK if type(exc).__name__ == "NoArgsIsHelpError" else ExitCode.ERROR)
    except typer.Abort:
        sys.exit(ExitCode.ERROR)
    sys.exit(code or 0)
