"""calibra calibrate: re-fit the predictor on the workspace's measured outcomes."""

from typing import Annotated

import typer

from calibra.cli import common
from calibra.engine import workspace as ws


@common.handle_errors
def calibrate(
    policy: Annotated[str | None, typer.Option(help="Fit this policy family's outcomes only (default: all).")] = None,
    workspace: common.Workspace = None,
    json_out: common.JsonFlag = False,
) -> None:
    """Re-fit the predictor's weights on the recorded outcomes (10 at least): a monotone model
    regularised toward the heuristic, scored by leave-one-out before and after, stored versioned
    for calibra predict to use.

    Example: calibra calibrate --policy act
    """
    from calibra.reports.calibrate import calibrate as fit

    result = fit(ws.home(workspace), policy)
    if json_out:
        common.print_json(result)
        return
    b, a = result["before"], result["after_leave_one_out"]

    def rho(v):
        return "—" if v is None else f"{v:.2f}"

    common.out.print(f"fitted {result['version']} on {result['n_outcomes']} outcomes: leave-one-out error "
                     f"{a['mae']:.3f} (before {b['mae']:.3f}, {b['version']}), Spearman {rho(a['spearman'])} "
                     f"(before {rho(b['spearman'])})", highlight=False, soft_wrap=True)
    for c in result["largest_changes"]:
        common.out.print(f"  {c['feature']}: weight {c['change']:+.3f}", highlight=False)
    common.out.print(f"stored in {result['file']}; calibra predict uses it from now on", highlight=False)
