"""calibra history DATASET: the trend of every metric over the recorded runs."""

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from calibra.cli import common, render
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.project import config
from calibra.project.trend import trend


def _home(project: Path | None, workspace: str | None) -> tuple[Path, str | None]:
    """The workspace whose history to read: the project's (named, or calibra.yml here: its own
    `workspace:` first, as `calibra run` does), else --workspace / $CALIBRA_HOME."""
    if project is not None or any(Path(n).is_file() for n in config.PROJECT_FILES):
        spec = config.load(project)
        return ws.home(spec.workspace or workspace), spec.name
    return ws.home(workspace), None


@common.handle_errors
def history(
    dataset: Annotated[str, typer.Argument(help="A dataset's name in the project (or its source path).")],
    metric: Annotated[str | None, typer.Option("--metric", "-m", help="Only this metric.")] = None,
    since: Annotated[str | None, typer.Option(help="Only runs since: 30d, 12h, 2w or a date.")] = None,
    project: Annotated[Path | None, typer.Option(
        "--project", help="The project file (default: ./calibra.yml).")] = None,
    workspace: common.Workspace = None,
    json_out: common.JsonFlag = False,
) -> None:
    """Show each metric's mean over the recorded runs of a dataset, as a sparkline, oldest first;
    a run where the metric's definition changed is marked (a jump there is not drift).

    Example: calibra history grape --since 30d --metric jitter_cv
    """
    home, name = _home(project, workspace)
    result = trend(home, dataset, metric, since, name)
    if json_out:
        common.print_json(result)
        return
    if not result["runs"]:
        raise BadInput(dataset, f"no run since {since}")
    runs = result["runs"]
    common.out.print(f"[bold]{result['dataset']}[/]  {len(runs)} runs, {runs[0]['started_at'][:19]} → "
                     f"{runs[-1]['started_at'][:19]}  (score {render.fmt(runs[-1]['score'], 3)}, "
                     f"{runs[-1]['verdict']})", highlight=False, soft_wrap=True)
    t = Table(box=None, pad_edge=False)
    for col in ("metric", "first", "last", "trend", "note"):
        t.add_column(col, justify="right" if col in ("first", "last") else "left", no_wrap=col != "note")
    for m in result["metrics"]:
        note = f"redefined at {', '.join(m['redefined_at'])}" if m["redefined_at"] else ""
        t.add_row(m["metric"], render.fmt(m["first"]), render.fmt(m["last"]), m["sparkline"], note)
    common.out.print(t)
