"""calibra audit DATASET: the diagnostic report."""

import time
from typing import Annotated

import typer

from calibra.cli import common, render
from calibra.dataset import open_dataset


@common.handle_errors
def audit(
    dataset: Annotated[str, typer.Argument(help="A LeRobot folder or a Hub ID (lerobot/pusht).")],
    json_out: common.JsonFlag = False,
    workspace: common.Workspace = None,
    action_key: common.ActionKey = None,
    state_key: common.StateKey = None,
    outliers: Annotated[int, typer.Option(help="How many outlier rows to show.")] = 25,
) -> None:
    """Audit a dataset: summary, metric means with 95% intervals, findings, outlier episodes.

    Example: calibra audit ../shared/data/lerobot_v30_so101_record_test --json
    """
    started = time.perf_counter()
    with common.progress(not json_out) as step:
        ds = open_dataset(dataset, workspace, action_key, state_key, on_step=step)
        report = ds.audit(outlier_limit=outliers)
        ds.close()
    report["elapsed_s"] = time.perf_counter() - started
    if json_out:
        common.print_json(report)
    else:
        render.print_audit(common.out, report)
