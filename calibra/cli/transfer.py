"""calibra transfer SOURCE TARGET: can one embodiment's demonstrations train another's policy."""

from typing import Annotated

import typer
from rich.table import Table

from calibra.cli import common, pair
from calibra.reports import transfer as report

STYLE = {"DIRECT": "green", "ADAPT": "cyan", "DIFFICULT": "yellow", "INCOMPATIBLE": "bold red", "unmeasured": "dim"}


@common.handle_errors
def transfer(
    source: Annotated[str, typer.Argument(help="The dataset to transfer from (any format).")],
    target: Annotated[str, typer.Argument(help="The dataset of the embodiment to train for.")],
    source_option: Annotated[list[str] | None, typer.Option(
        "--source-option", help="How to read SOURCE: KEY=VALUE, repeatable.")] = None,
    target_option: Annotated[list[str] | None, typer.Option(
        "--target-option", help="How to read TARGET, likewise.")] = None,
    workspace: common.Workspace = None,
    json_out: common.JsonFlag = False,
) -> None:
    """Cross-embodiment compatibility over action dimensionality, control frequency, trajectory
    smoothness, episode length and action range overlap (and action type where it can be told):
    each DIRECT / ADAPT / DIFFICULT / INCOMPATIBLE. Exit 0 DIRECT or ADAPT, 1 DIFFICULT, 2 INCOMPATIBLE.

    Example: calibra transfer ../shared/data/lerobot_v30_piper_act_grape ../shared/data/lerobot_v30_so101_record_test
    """
    options = pair.parse(source_option, "--source-option"), pair.parse(target_option, "--target-option")
    with pair.opened_pair(source, target, *options, workspace, json_out, ("source", "target")) as (s, t):
        with common.progress(not json_out) as step:
            step("comparing the two catalogs")
            result = report.compare(s, t)
    if json_out:
        common.print_json(result)
    else:
        common.out.print(f"[{STYLE[result['level']]}]{result['level']}[/] transfer from {result['source']} to "
                         f"{result['target']} (actions: {result['action_type']['source']} → "
                         f"{result['action_type']['target']})", highlight=False, soft_wrap=True)
        t = Table(box=None, pad_edge=False)
        for col in ("dimension", "level", "why"):
            t.add_column(col, no_wrap=col != "why")
        for name, d in result["dimensions"].items():
            t.add_row(name, f"[{STYLE.get(d['level'], '')}]{d['level']}[/]", d["why"])
        common.out.print(t)
        pair.print_steps_and_notes(result)
    raise typer.Exit(result["exit_code"])
