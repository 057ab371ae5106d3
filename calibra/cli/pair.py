"""What the two-dataset commands (sim2real, transfer) share: each side's reading options, given
as --<side>-option KEY=VALUE, checked before any work, and the two datasets opened."""

from contextlib import ExitStack, contextmanager

import typer

from calibra.cli import common
from calibra.errors import BadInput
from calibra.reports.two_datasets import check_pair

# Keys a side's option may set: the source flags, and the action / state columns.
KEYS = {name: kind for _, name, kind, _ in common.SOURCE_FLAGS} | {"action_key": str | None, "state_key": str | None}
NUMBERS = {"fps", "split_gap_s"}


def parse(items: list[str] | None, flag: str) -> dict:
    """['fps=5', 'action_topic=/cmd'] -> {'fps': 5.0, 'action_topic': '/cmd'}."""
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or key not in KEYS:
            raise typer.BadParameter(f"'{item}' is not KEY=VALUE with KEY one of {', '.join(KEYS)}", param_hint=flag)
        if key in NUMBERS:
            try:
                out[key] = float(value)
            except ValueError:
                raise typer.BadParameter(f"'{item}': {key} is a number", param_hint=flag) from None
        else:
            out[key] = value
    return out


def print_steps_and_notes(result: dict) -> None:
    """A two-dataset report's numbered recommendations, then its notes."""
    for i, step in enumerate(result["recommendations"], 1):
        common.out.print(f"  {i}. {step}", highlight=False)
    for note in result["notes"]:
        common.out.print(f"[yellow]note:[/] {note}", highlight=False)


@contextmanager
def opened_pair(first: str, second: str, options_first: dict, options_second: dict, workspace, quiet: bool,
                sides: tuple[str, str]):
    """Both datasets, opened (landed and materialised), closed afterwards. A side's bad input
    names the side and its own option flag."""
    check_pair(first, second, options_first, options_second)
    with ExitStack() as stack:
        opened = []
        for source, options, side in ((first, options_first, sides[0]), (second, options_second, sides[1])):
            keys = {k: options.pop(k) for k in ("action_key", "state_key") if k in options}
            src = common.SourceArgs(workspace, keys.get("action_key"), keys.get("state_key"), options)
            try:
                opened.append(stack.enter_context(common.opened(source, src, quiet, side=side)))
            except BadInput as exc:
                raise BadInput(exc.path, f"({side}) " + exc.problem.replace("--format", f"--{side}-option format=…")
                               .replace("pass --fps", f"pass --{side}-option fps=HZ")) from None
        yield opened
