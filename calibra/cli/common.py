"""What every command shares: the error handler, the consoles, dataset options, JSON output."""

import functools
import inspect
import os
import sys
import traceback
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Annotated

import typer

from calibra.errors import CalibraError
from calibra.exit_codes import ExitCode
from calibra.reports.jsonable import to_json  # noqa: F401 - the commands' JSON, as calibra.cli.common.to_json


class LazyConsole:
    """A rich Console made on first use: a command that only prints JSON never imports rich's
    renderers (30-40 ms, as long as a warm audit takes to answer from its tables)."""

    def __init__(self, **options):
        self._options, self._console = options, None

    @property
    def console(self):
        if self._console is None:
            from rich.console import Console

            self._console = Console(**self._options)
        return self._console

    def __getattr__(self, name):
        return getattr(self.console, name)


# A pipe or a file (cron's `>> log`) has no width: rich would squeeze every table into 80 columns.
out = LazyConsole(soft_wrap=False, width=None if sys.stdout.isatty() or os.environ.get("COLUMNS") else 160)
err = LazyConsole(stderr=True)

Source = Annotated[str, typer.Argument(
    help="A LeRobot folder, a Hub ID (lerobot/pusht), an HDF5 file or folder, a TFDS folder, or MCAP bags.")]
Workspace = Annotated[str | None, typer.Option("--workspace", envvar="CALIBRA_HOME",
                                               help="Workspace folder (default ~/.cache/calibra).")]
ActionKey = Annotated[str | None, typer.Option("--action-key", help="Source column to use as the action.")]
StateKey = Annotated[str | None, typer.Option("--state-key", help="Source column to use as the state.")]
JsonFlag = Annotated[bool, typer.Option("--json", help="Print the report as JSON on stdout.")]
GripperDims = Annotated[str | None, typer.Option(
    "--gripper-dims", help="0-based action dimensions that are grippers, e.g. 6,13 (default: named 'gripper').")]
Reference = Annotated[str | None, typer.Option(
    "--reference", help="A reference profile's name (see `calibra references`).")]
ControlMode = Annotated[str | None, typer.Option(
    "--control-mode", help="position or velocity (end-effector deltas count as velocity): how the actions command "
                           "the robot, which picks the thresholds and score curves (default: the reference's, "
                           "else what the frames show, else position).")]
Engine = Annotated[str | None, typer.Option(
    "--engine", envvar="CALIBRA_ENGINE", help="embedded (default: this process) or ray (the per-episode metrics "
                                               "as Ray tasks; pip install 'calibra-robotics[ray]').")]
Address = Annotated[str | None, typer.Option(
    "--address", envvar="CALIBRA_RAY_ADDRESS", help="With --engine ray: auto (a running cluster) or "
                                                    "ray://head:10001 (default: a local Ray on this machine's cores).")]
SigmaLimit = Annotated[float | None, typer.Option("--sigma-limit", min=0.5,
                                                  help="Jerk-spike threshold in MADs (default 5).")]


# How to read a source that is not LeRobot: flag name -> (parameter name, type, help).
SOURCE_FLAGS = (
    ("--format", "format", str | None, "Force the source format: lerobot, hdf5, rlds or mcap (default: detected)."),
    ("--fps", "fps", float | None, "Control rate in Hz where the source stores none (HDF5, RLDS) or to declare "
                                   "the nominal rate of an MCAP bag."),
    ("--obs-key-pos", "obs_key_pos", str | None, "HDF5: obs dataset holding the end-effector position; with "
                                                 "--obs-key-quat it makes the state."),
    ("--obs-key-quat", "obs_key_quat", str | None, "HDF5: obs dataset holding the end-effector quaternion."),
    ("--state-topic", "state_topic", str | None, "MCAP: the JointState topic that is the state."),
    ("--action-topic", "action_topic", str | None, "MCAP: the command topic that is the action."),
    ("--split-gap-s", "split_gap_s", float | None, "MCAP: start a new episode after a gap this long in the state."),
    ("--split-topic", "split_topic", str | None, "MCAP: start a new episode at each message on this topic."),
)


@dataclass
class SourceArgs:
    """Where a command finds its dataset: the workspace, the action / state columns, and how to read
    a source that is not LeRobot (the SOURCE_FLAGS, None where unset)."""

    workspace: str | None = None
    action_key: str | None = None
    state_key: str | None = None
    options: dict = field(default_factory=dict)
    engine: str | None = None  # embedded or ray
    address: str | None = None  # where Ray runs, with engine ray


# The options every dataset command takes besides SOURCE_FLAGS: parameter name -> its annotation.
DATASET_FLAGS = {"workspace": Workspace, "action_key": ActionKey, "state_key": StateKey, "engine": Engine,
                 "address": Address}


def dataset_options(format_flag: str = "--format"):
    """Give a command --workspace, --action-key, --state-key and the SOURCE_FLAGS; it receives them
    as one ``src`` (SourceArgs).

    typer reads a command's signature, so the wrapper's signature is the command's plus these flags
    (``format_flag`` renames --format where a command already uses it for its output).
    """

    def decorate(command):
        signature = inspect.signature(command)
        kept = [p for p in signature.parameters.values() if p.name != "src"]
        added = [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=None, annotation=kind)
                 for name, kind in DATASET_FLAGS.items()]
        for flag, name, kind, help_text in SOURCE_FLAGS:
            option = typer.Option(format_flag if name == "format" else flag, help=help_text,
                                  rich_help_panel="Reading other formats")
            added.append(inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=None,
                                           annotation=Annotated[kind, option]))

        @functools.wraps(command)
        def wrapper(*args, **kwargs):
            src = SourceArgs(**{name: kwargs.pop(name, None) for name in DATASET_FLAGS},
                             options={name: kwargs.pop(name, None) for _, name, _, _ in SOURCE_FLAGS})
            return command(*args, src=src, **kwargs)

        wrapper.__signature__ = signature.replace(parameters=kept + added)
        return wrapper

    return decorate


def parse_dims(text: str | None, flag: str = "--gripper-dims") -> list[int] | None:
    """'6,13' -> [6, 13]; a bad list is the user's flag, not calibra's failure."""
    if text is None:
        return None
    try:
        return [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise typer.BadParameter(f"'{text}' is not a comma-separated list of integers",
                                 param_hint=flag) from None


def debug_enabled() -> bool:
    return os.environ.get("CALIBRA_DEBUG", "") not in ("", "0")


def _escape(exc: BaseException) -> str:
    """An error's text as rich prints it: [brackets] (pip extras, SQL lists) kept, not read as markup."""
    from rich.markup import escape

    return escape(str(exc))


def handle_errors(command):
    """Turn a CalibraError into ``Error: ...`` and exit code 3; keep the traceback under --debug."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except (typer.Exit, typer.Abort, SystemExit):
            raise
        except typer.BadParameter as exc:
            # A bad flag value is bad input (exit 3): 2 belongs to the verdicts (NOT CERTIFIED, score < 40).
            err.print(f"[bold red]Error:[/] {_escape(exc.format_message())}", highlight=False, markup=True,
                      soft_wrap=True)
            raise typer.Exit(ExitCode.ERROR) from None
        except CalibraError as exc:
            if debug_enabled():  # the traceback too, and still exit 3: a debug run exits as a plain one
                traceback.print_exc()
            err.print(f"[bold red]Error:[/] {_escape(exc)}", highlight=False, markup=True, soft_wrap=True)
            raise typer.Exit(ExitCode.ERROR) from None
        except KeyboardInterrupt:
            err.print("Interrupted; nothing half-written was kept.")
            raise typer.Exit(ExitCode.ERROR) from None
        except Exception as exc:
            if debug_enabled():
                traceback.print_exc()
            err.print(f"[bold red]Error:[/] calibra failed: {type(exc).__name__}: {_escape(exc)} "
                      "(set CALIBRA_DEBUG=1 for the traceback)", highlight=False, soft_wrap=True)
            raise typer.Exit(ExitCode.ERROR) from None

    return wrapper


@contextmanager
def progress(enabled: bool = True):
    """Yield ``step(message, done=None, total=None)`` that shows long work on stderr, on a TTY only.

    Counted work (``total`` given) gets a bar with done/total; other steps a spinner.
    """
    if not enabled or not sys.stderr.isatty():
        yield lambda message, done=None, total=None: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    columns = (SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn())
    with Progress(*columns, console=err.console, transient=True) as bar:
        task = bar.add_task("working…", total=None)

        def step(message: str, done: int | None = None, total: int | None = None) -> None:
            bar.update(task, description=message, completed=done or 0, total=total)

        yield step


@contextmanager
def opened(source: str, src: SourceArgs, quiet: bool = False, side: str | None = None, **options):
    """Open a dataset for a command, with the progress display, and close it afterwards.
    ``side`` names it where a command opens two (sim2real's sim, say) and has --<side>-option."""
    from calibra.dataset import open_dataset

    with progress(not quiet) as step:
        ds = open_dataset(source, src.workspace, src.action_key, src.state_key, on_step=step,
                          source_options=src.options, engine=start_engine(src.engine, src.address), **options)
    remembered = ds._cat.remembered
    if remembered:
        who, flag = (f"{side} read", f"--{side}-option") if side else ("read", "options")
        err.print(f"[dim]note: {who} as it was landed ({describe_options(remembered)}); pass {flag} to "
                  "change that[/]", highlight=False, soft_wrap=True)
    try:
        yield ds
    finally:
        ds.close()


def start_engine(name: str | None, address: str | None):
    """The engine a command's --engine / --address ask for (None: the embedded one), started."""
    from calibra.engine.distributed import engine_of

    return engine_of(name, address)


def describe_options(options: dict) -> str:
    """Landing options as the flags that set them: {'source': {'action_topic': '/x'}} -> --action-topic /x."""
    flat = {**{k: v for k, v in options.items() if k != "source"}, **(options.get("source") or {})}
    flags = {name: flag for flag, name, _, _ in SOURCE_FLAGS}
    flags.update({"action_key": "--action-key", "state_key": "--state-key", "gripper_dims": "--gripper-dims",
                  "sigma_limit": "--sigma-limit"})
    shown = []
    for name, value in flat.items():
        if value is None:
            continue
        text = ",".join(map(str, value)) if isinstance(value, list) else str(value)
        shown.append(f"{flags.get(name, '--' + name.replace('_', '-'))} {text}")
    return " ".join(shown)


def print_line(text: str) -> None:
    """Plain text on stdout, never wrapped or styled (badges, Markdown, paths for scripts)."""
    sys.stdout.write(text + "\n")


def print_json(data) -> None:
    sys.stdout.write(to_json(data) + "\n")


def print_table(columns: list[str], rows: list[list], title: str | None = None) -> None:
    """Rows as a plain table on stdout (a transform's before / after, say)."""
    from rich.table import Table

    t = Table(box=None, pad_edge=False, title=title, title_justify="left")
    for c in columns:
        t.add_column(c)
    for row in rows:
        t.add_row(*(str(v) for v in row))
    out.print(t)
