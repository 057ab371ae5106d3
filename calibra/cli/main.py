"""The calibra command: every command composed into one typer app (the command line builds it
with only the command asked for, so a command imports only what it needs)."""

import ctypes
import importlib
import os
import sys
from typing import Annotated

import typer

from calibra import __version__
from calibra.exit_codes import ExitCode


def _new_app() -> typer.Typer:
    return typer.Typer(
        name="calibra",
        help="Dataset observability and coreset selection for robot imitation learning. "
             "`calibra DATASET` runs `calibra audit DATASET`.",
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
        rich_markup_mode=None,
    )


# Each module of calibra/cli/ named here holds one command, named as the module.
COMMANDS = ("audit", "query", "demo", "land", "corrupt", "score", "certify", "profile", "references", "claims",
            "compare", "card", "prune", "init", "run", "history", "sim2real", "transfer",
            "retarget", "fix", "cure", "sql", "serve", "watch", "predict", "outcomes", "calibrate")


def _register(target: typer.Typer, names) -> typer.Typer:
    for name in names:
        module = importlib.import_module(f"calibra.cli.{name}")
        target.command(name=name)(getattr(module, name))
    return target


def _version(value: bool) -> None:
    if value:
        typer.echo(f"calibra {__version__}")
        raise typer.Exit()


def main(
    version: Annotated[bool, typer.Option("--version", callback=_version, is_eager=True,
                                          help="Print the version and exit.")] = False,
) -> None:
    """Calibra: find what is wrong with robot demonstration data, before training on it."""


def build(names=COMMANDS) -> typer.Typer:
    """The calibra app with the commands ``names`` (all of them by default)."""
    target = _register(_new_app(), names)
    target.callback()(main)
    return target


def __getattr__(name: str):
    if name == "app":  # the whole app, built on first use (tests, notebooks)
        globals()["app"] = build()
        return globals()["app"]
    raise AttributeError(f"module 'calibra.cli.main' has no attribute '{name}'")


def _with_default_command(argv: list[str]) -> list[str]:
    # `calibra DATASET [options]` is `calibra audit DATASET [options]`.
    if argv and not argv[0].startswith("-") and argv[0] not in COMMANDS:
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
    # Arrow's buffers from glibc too, which memory.release() can trim: its default pool (mimalloc)
    # kept what it freed, 56 MB more at the peak of a 10 M-frame audit (566 against 510 MB), and
    # was no faster on a million frames. Read when pyarrow loads; a user's own choice stands.
    os.environ.setdefault("ARROW_DEFAULT_MEMORY_POOL", "system")


def run() -> None:
    """The console-script entry point. Usage errors exit 3, as bad input: 1 and 2 are verdicts."""
    _tune_malloc()
    argv = _with_default_command(sys.argv[1:])
    # Only the command asked for is imported (each pulls in what it needs); help lists them all.
    asked = [argv[0]] if argv and argv[0] in COMMANDS and "--help" not in argv[:1] else COMMANDS
    try:
        code = build(asked)(args=argv, prog_name="calibra", standalone_mode=False)
    except _USAGE_ERROR as exc:
        exc.show()
        sys.exit(ExitCode.OK if type(exc).__name__ == "NoArgsIsHelpError" else ExitCode.ERROR)
    except typer.Abort:
        sys.exit(ExitCode.ERROR)
    sys.exit(code or 0)
