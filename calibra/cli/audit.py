"""calibra audit DATASET: the diagnostic report."""

import time
from pathlib import Path
from typing import Annotated

import typer

from calibra.cli import common
from calibra.engine import workspace as ws
from calibra.policies import POLICY_CHUNKS, POLICY_NAMES


@common.handle_errors
@common.dataset_options()
def audit(
    dataset: common.Source,
    json_out: common.JsonFlag = False,
    outliers: Annotated[int, typer.Option(help="How many outlier rows to show.")] = 25,
    policy: Annotated[str | None, typer.Option(
        help=f"{POLICY_NAMES}: list episodes shorter than its action chunk.")] = None,
    gripper_dims: common.GripperDims = None,
    sigma_limit: common.SigmaLimit = None,
    html_out: Annotated[Path | None, typer.Option(
        "--html-out", help="Also write the report as one self-contained HTML page with plots.")] = None,
    src: common.SourceArgs | None = None,
) -> None:
    """Audit a dataset: summary, metric means with 95% intervals, findings, outlier episodes.

    Example: calibra audit ../shared/data/lerobot_v30_so101_record_test --json
    """
    if policy is not None and policy not in POLICY_CHUNKS:
        raise typer.BadParameter(f"'{policy}' is not one of {', '.join(POLICY_CHUNKS)}", param_hint="--policy")
    started = time.perf_counter()
    with common.opened(dataset, src, quiet=json_out,
                       gripper_dims=common.parse_dims(gripper_dims), sigma_limit=sigma_limit) as ds:
        report = ds.audit(outlier_limit=outliers, policy=policy)
        if html_out:
            ws.write_text(html_out, ds.audit_html(report))
            report["html"] = str(html_out)
    report["elapsed_s"] = time.perf_counter() - started
    if json_out:
        common.print_json(report)
    else:
        from calibra.cli import render  # rich's tables: not imported for JSON

        render.print_audit(common.out, report)
