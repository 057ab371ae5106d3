"""calibra run: audit every dataset of the project, run its checks, keep the results as history."""

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table
from rich.text import Text

from calibra.cli import common
from calibra.engine import workspace as ws
from calibra.exit_codes import ExitCode
from calibra.project import config
from calibra.project.junit import junit_xml
from calibra.project.run import FAIL_ON
from calibra.project.run import run as run_project

STATUS_STYLE = {"pass": "green", "fail": "bold red", "error": "bold red", "skipped": "dim"}


def _print(report: dict) -> None:
    t = Table(title=f"calibra run {report['project']} ({report['run_id']})", title_justify="left")
    for col in ("dataset", "episodes computed/reused", "recomputed", "score", "verdict", "checks"):
        t.add_column(col, justify="right" if col not in ("dataset", "verdict", "checks") else "left",
                     no_wrap=col != "checks")
    for d in report["datasets"]:
        counts = {}
        for r in d["results"]:
            counts[r["status"]] = counts.get(r["status"], 0) + 1
        shown = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
        reused = "—" if d["computed_episodes"] is None else f"{d['computed_episodes']} / {d['reused_episodes']}"
        t.add_row(d["name"], reused, str(len(d["recomputed_columns"])),
                  "—" if d["score"] is None else f"{d['score']:.0f}", d["verdict"] or "—", shown)
    common.out.print(t)
    for d in report["datasets"]:
        for r in d["results"]:
            if r["status"] in ("fail", "error"):
                mark = Text(f"{r['status']} ({r['severity']})", style=STATUS_STYLE[r["status"]])
                common.out.print(Text.assemble("  ", mark, f"  {d['name']}: {r['check']}: {r['message']}"))
                for row in r["sample"]:
                    common.out.print(f"      {row}", highlight=False, soft_wrap=True)
    verdict = "all checks passed" if report["ok"] else f"{report['failed_checks']} checks failed"
    common.out.print(f"{verdict} at --fail-on {report['fail_on']}; recorded in {report['history']}",
                     highlight=False, soft_wrap=True)


@common.handle_errors
def run(
    project: Annotated[Path | None, typer.Argument(help="The project file or its folder (default: here).")] = None,
    select: Annotated[list[str] | None, typer.Option(
        "--select", "-s", help="Only these datasets (repeatable).")] = None,
    fail_on: Annotated[str, typer.Option(help="warn or error: the lowest severity that fails the run.")] = "error",
    junit: Annotated[Path | None, typer.Option("--junit-xml", help="Also write the results as JUnit XML.")] = None,
    engine: common.Engine = None,
    address: common.Address = None,
    json_out: common.JsonFlag = False,
) -> None:
    """Audit every dataset of calibra.yml (only new or changed episodes), run every check, print the
    results and append them to the history tables. Exit 0 when no check at --fail-on fails, else 1.

    Example: calibra run --fail-on warn --junit-xml calibra-results.xml
    """
    if fail_on not in FAIL_ON:
        raise typer.BadParameter(f"'{fail_on}' is not one of {', '.join(FAIL_ON)}", param_hint="--fail-on")
    spec = config.load(project)
    with common.progress(not json_out) as step:
        report = run_project(spec, select, fail_on, on_step=step, engine=common.start_engine(engine, address))
    if junit:
        ws.write_text(junit, junit_xml(report))
    if json_out:
        common.print_json(report)
    else:
        _print(report)
    raise typer.Exit(ExitCode.OK if report["ok"] else ExitCode.WARN)
