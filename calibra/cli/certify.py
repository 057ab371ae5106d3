"""calibra certify DATASET: the verdict, its reasons and a numbered remediation checklist."""

from typing import Annotated

import typer

from calibra.cli import common
from calibra.policies import POLICY_NAMES
from calibra.reports import references
from calibra.reports.audit import check_policy
from calibra.reports.profile import check_control_mode

VERDICT_STYLE = {"CERTIFIED": "bold green", "PROVISIONALLY CERTIFIED": "bold yellow", "NOT CERTIFIED": "bold red"}


def print_certificate(console, result: dict) -> None:
    against = f", against {result['reference']}" if result["reference"] else ""
    policy = f", policy {result['policy']}" if result["policy"] else ""
    console.print(f"[bold]{result['dataset']}[/] ({result['control_mode']} control{policy}{against})")
    console.print(f"[{VERDICT_STYLE[result['verdict']]}]{result['verdict']}[/]")
    for note in result["notes"]:
        console.print(f"[dim]note: {note}[/]")
    for title, items, style in (("Critical failures", result["failures"], "red"),
                                ("Warnings", result["warnings"], "yellow")):
        if items:
            console.print(f"\n[{style}]{title} ({len(items)})[/]")
            for item in items:
                console.print(f"  • {item['message']}", highlight=False)
    if result["remediation"]:
        console.print("\n[bold]Remediation[/]")
        for step in result["remediation"]:
            console.print(f"  {step}", highlight=False)


@common.handle_errors
@common.dataset_options()
def certify(
    dataset: common.Source,
    reference: common.Reference = None,
    policy: Annotated[str | None, typer.Option(help=f"{POLICY_NAMES}: that family's thresholds.")] = None,
    control_mode: common.ControlMode = None,
    strict: Annotated[bool, typer.Option("--strict", help="Warnings count as failures.")] = False,
    json_out: common.JsonFlag = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Certify a dataset for training: exit 0 CERTIFIED, 1 PROVISIONALLY CERTIFIED, 2 NOT CERTIFIED.

    Example: calibra certify ../shared/data/lerobot_v30_piper_act_grape --policy act --strict
    """
    check_policy(policy)
    check_control_mode(control_mode)
    profile = references.load(reference, src.workspace) if reference else None
    with common.opened(dataset, src, quiet=json_out) as ds:
        result = ds.certify(profile, policy, control_mode, strict)
    if json_out:
        common.print_json(result)
    else:
        print_certificate(common.out, result)
    raise typer.Exit(result["exit_code"])
