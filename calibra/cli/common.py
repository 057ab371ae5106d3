"""What every command shares: the error handler, the consoles, dataset options, JSON output."""

import functools
import json
import math
import os
import sys
from contextlib import contextmanager
from typing import Annotated

import typer
from rich.console import Console

from calibra.errors import CalibraError
from calibra.exit_codes import ExitCode

out = Console(soft_wrap=False)
err = Console(stderr=True)

Workspace = Annotated[str | None, typer.Option("--workspace", envvar="CALIBRA_HOME",
                                               help="Workspace folder (default ~/.cache/calibra).")]
ActionKey = Annotated[str | None, typer.Option("--action-key", help="Source column to use as the action.")]
StateKey = Annotated[str | None, typer.Option("--state-key", help="Source column to use as the state.")]
JsonFlag = Annotated[bool, typer.Option("--json", help="Print the report as JSON on stdout.")]
GripperDims = Annotated[str | None, typer.Option(
    "--gripper-dims", help="0-based action dimensions that are grippers, e.g. 6,13 (default: named 'gripper').")]
SigmaLimit = Annotated[float | None, typer.Option("--sigma-limit", min=0.5,
                                                  help="Jerk-spike threshold in MADs (default 5).")]


def parse_dims(text: str | None) -> list[int] | None:
    """'6,13' -> [6, 13]; a bad list is the user's flag, not calibra's failure."""
    if text is None:
        return None
    try:
        return [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise typer.BadParameter(f"'{text}' is not a comma-separated list of integers",
                                 param_hint="--gripper-dims") from None


def debug_enabled() -> bool:
    return os.environ.get("CALIBRA_DEBUG", "") not in ("", "0")


def handle_errors(command):
    """Turn a CalibraError into ``Error: ...`` and exit code 3; keep the traceback under --debug."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except (typer.Exit, typer.Abort, typer.BadParameter, SystemExit):
            raise
        except CalibraError as exc:
            if debug_enabled():
                raise
            err.print(f"[bold red]Error:[/] {exc}", highlight=False, markup=True, soft_wrap=True)
            raise typer.Exit(ExitCode.ERROR) from None
        except KeyboardInterrupt:
            err.print("Interrupted; nothing half-written was kept.")
            raise typer.Exit(ExitCode.ERROR) from None
        except Exception as exc:
            if debug_enabled():
                raise
            err.print(f"[bold red]Error:[/] calibra failed: {type(exc).__name__}: {exc} "
                      "(set CALIBRA_DEBUG=1 for the traceback)", highlight=False, soft_wrap=True)
            raise typer.Exit(ExitCode.ERROR) from None

    return wrapper


@contextmanager
def progress(enabled: bool = True):
    """Yield a function that shows the current step of long work on stderr (a spinner on a TTY)."""
    if not enabled or not sys.stderr.isatty():
        yield lambda message: None
        return
    with err.status("working…") as status:
        yield lambda message: status.update(message)


def _json_default(value):
    return str(value)


def _finite(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def to_json(data) -> str:
    """JSON text with NaN and infinities as null, as strict parsers require."""
    return json.dumps(_finite(data), indent=2, default=_json_default, allow_nan=False)


def print_json(data) -> None:
    sys.stdout.write(to_json(data) + "\n")
