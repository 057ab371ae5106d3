"""calibra predict DATASET: the success rate a policy trained on it should reach, before training."""

from typing import Annotated

import typer

from calibra.cli import common, render
from calibra.exit_codes import ExitCode
from calibra.policies import POLICY_NAMES
from calibra.reports import references
from calibra.reports.audit import check_policy
from calibra.reports.profile import check_control_mode

STYLE = {"GOOD": "green", "FAIR": "yellow", "POOR": "red", "CRITICAL": "bold red"}
EXIT = {"GOOD": ExitCode.OK, "FAIR": ExitCode.WARN, "POOR": ExitCode.FAIL, "CRITICAL": ExitCode.FAIL}


def print_prediction(console, r: dict) -> None:
    policy = f" for {r['policy']}" if r["policy"] else ""
    lo, hi = r["interval"]
    style = STYLE[r["level"]]
    console.print(f"[bold]{r['dataset']}[/]{policy}: predicted success [{style}]{100 * r['predicted']:.0f}% "
                  f"({100 * lo:.0f}–{100 * hi:.0f}%) {r['level']}[/]  [dim]predictor {r['predictor_version']}[/]",
                  highlight=False, soft_wrap=True)
    used = r["outcomes_used"]
    if used["n"]:
        nearest = used["nearest"][0]
        console.print(f"blended with {used['n']} recorded outcome(s) (weight {used['weight']:.2f}; nearest "
                      f"{nearest['dataset']} at distance {nearest['distance']:.3f}, measured "
                      f"{100 * nearest['measured']:.0f}%)", highlight=False, soft_wrap=True)
    else:
        console.print("[dim]no recorded outcome yet: the heuristic alone (record one with --record-outcome RATE)[/]")
    if r["penalties"]:
        console.print("costs the most:")
        for p in r["penalties"][:5]:
            console.print(f"  −{p['points']:.1f} pts  {p['feature']} = {render.fmt(p['value'])}: {p['why']}",
                          highlight=False, soft_wrap=True)
    for note in r["notes"]:
        console.print(f"[dim]{note}[/]")
    for i, step in enumerate(r["next_steps"], 1):
        console.print(f"{i}. {step}", highlight=False, soft_wrap=True)


@common.handle_errors
@common.dataset_options()
def predict(
    dataset: common.Source,
    policy: Annotated[str | None, typer.Option(help=f"{POLICY_NAMES}: that family's weights.")] = None,
    reference: common.Reference = None,
    control_mode: common.ControlMode = None,
    record_outcome: Annotated[float | None, typer.Option(
        "--record-outcome", help="Store the success rate (0-1) measured after training on this dataset.")] = None,
    note: Annotated[str | None, typer.Option(help="With --record-outcome: a note kept with it.")] = None,
    json_out: common.JsonFlag = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Predict the success rate of a policy trained on a dataset: an interval, a level (GOOD ≥ 75%,
    FAIR ≥ 50%, POOR ≥ 25%, else CRITICAL), what costs the most and what to do.

    Exit code 0 GOOD, 1 FAIR, 2 POOR or CRITICAL. With --record-outcome, stores the measured rate
    (the outcomes table) and exits 0.

    Example: calibra predict ../shared/data/lerobot_v30_piper_act_grape --policy act
    """
    check_policy(policy)
    check_control_mode(control_mode)
    profile = references.load(reference, src.workspace) if reference else None
    if record_outcome is not None:
        from calibra.project.outcomes import check_rate

        check_rate(record_outcome)
    with common.opened(dataset, src, quiet=json_out) as ds:
        if record_outcome is not None:
            stored = ds.record_outcome(record_outcome, policy, note, profile, control_mode)
        result = ds.predict(policy, profile, control_mode)
    if record_outcome is not None:
        if json_out:
            common.print_json({k: v for k, v in stored.items() if k != "prediction"})
        else:
            common.out.print(f"recorded: {100 * record_outcome:.0f}% for {policy or 'any policy'} on "
                             f"{result['dataset']} (predicted {100 * stored['predicted']:.0f}%) in {stored['file']}",
                             highlight=False, soft_wrap=True)
        return
    if json_out:
        common.print_json(result)
    else:
        print_prediction(common.out, result)
    raise typer.Exit(int(EXIT[result["level"]]))
