"""calibra outcomes: the success rates recorded with calibra predict --record-outcome."""

from pathlib import Path
from typing import Annotated

import typer

from calibra.cli import common
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.project import outcomes as outcome_store
from calibra.reports.jsonable import to_json


@common.handle_errors
def outcomes(
    policy: Annotated[str | None, typer.Option(help="Only this policy family's outcomes.")] = None,
    export: Annotated[Path | None, typer.Option("--export", help="Write them as JSON lines to this file.")] = None,
    workspace: common.Workspace = None,
    json_out: common.JsonFlag = False,
) -> None:
    """List the measured outcomes in the workspace, oldest first: when, dataset, policy, the control
    mode its features were scored by, measured and predicted success, the predictor's version and
    the note.

    Example: calibra outcomes --policy act --export outcomes.jsonl
    """
    rows = outcome_store.load(ws.home(workspace), policy)
    if export is not None:
        if not export.parent.is_dir():
            raise BadInput(export, "is in a folder that does not exist")
        ws.write_text(export, "".join(to_json(r, indent=None) + "\n" for r in rows))
    if json_out:
        common.print_json(rows)
        return
    if not rows:
        wrote = f" (wrote an empty {export})" if export is not None else ""
        common.out.print(f"no outcome recorded yet: calibra predict DATASET --record-outcome RATE{wrote}")
        return
    common.print_table(["recorded", "dataset", "policy", "control", "measured", "predicted", "predictor", "note"],
                       [[str(r["recorded_at"])[:19], r["dataset"], r["policy"] or "any", r["control_mode"],
                         f"{r['measured']:.2f}",
                         f"{r['predicted']:.2f}" if r["predicted"] is not None else "—", r["predictor_version"],
                         r["note"] or ""] for r in rows])
    if export is not None:
        common.out.print(f"wrote {len(rows)} outcome(s) to {export}")
