"""calibra score DATASET: the 0-100 score with a bar per dimension; the exit code is the verdict."""

from typing import Annotated

import typer
from rich.table import Table

from calibra.cli import common, render
from calibra.reports import references
from calibra.reports import score as score_report
from calibra.reports.profile import check_control_mode

BAR_WIDTH = 30


def _bar(points: float | None, max_points: float) -> str:
    if points is None:
        return "[dim]not measured[/]"
    filled = round(BAR_WIDTH * points / max_points)
    return "█" * filled + "[dim]" + "░" * (BAR_WIDTH - filled) + "[/]"


def print_score(console, result: dict) -> None:
    against = f", against reference {result['reference']}" if result["reference"] else ""
    console.print(f"[bold]{result['dataset']}[/] ({result['control_mode']} control{against})")
    t = Table(show_header=True, box=None, pad_edge=False)
    t.add_column("dimension")
    t.add_column("", no_wrap=True)
    t.add_column("points", justify="right")
    for name, d in result["dimensions"].items():
        points = "—" if d["points"] is None else f"{d['points']:.1f}"
        t.add_row(name, _bar(d["points"], d["max_points"]), f"{points} / {d['max_points']}")
    console.print(t)
    console.print(f"[bold]score {result['score']:.1f} / 100 — {result['category']}[/]")
    if result["unmeasured"]:
        console.print(f"[dim]not measured (no metric defined on this data), left out of the total: "
                      f"{', '.join(result['unmeasured'])}[/]")
    for note in result["notes"]:
        console.print(f"[dim]{note}[/]")
    weak = sorted((m for d in result["dimensions"].values() for m in d["metrics"]
                   if m["n_episodes"] and m["points"] < 0.75), key=lambda m: m["points"])
    if weak:
        console.print("weakest metrics: " + ", ".join(
            f"{m['metric']} {m['points']:.2f} (mean {render.fmt(m['mean'])}, {m['episodes_below_half']} "
            "episode(s) below half)" for m in weak[:5]))


@common.handle_errors
@common.dataset_options()
def score(
    dataset: common.Source,
    reference: common.Reference = None,
    control_mode: common.ControlMode = None,
    json_out: common.JsonFlag = False,
    badge: Annotated[bool, typer.Option("--badge", help="Print a shields.io Markdown badge only.")] = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Score a dataset 0-100: temporal 25, smoothness 35, coverage 25, task structure 15.

    Exit code 0 at 75 or more, 1 from 40 to 74, 2 below 40 (curves: docs/scoring.md).

    Example: calibra score ../shared/data/lerobot_v30_so101_record_test --badge

    Example: calibra score ../shared/data/isaaclab_hdf5_franka_stack_cube --control-mode velocity
    """
    check_control_mode(control_mode)
    profile = references.load(reference, src.workspace) if reference else None  # an unknown name fails first
    with common.opened(dataset, src, quiet=json_out or badge) as ds:
        result = ds.score(reference=profile, control_mode=control_mode)
    if json_out:
        common.print_json(result)
    elif badge:
        common.print_line(score_report.badge(result))
    else:
        print_score(common.out, result)
    raise typer.Exit(score_report.exit_code(result["score"]))
