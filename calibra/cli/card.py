"""calibra card DATASET: the Markdown quality card; --push puts it in the Hub dataset's README."""

from pathlib import Path
from typing import Annotated

import typer

from calibra.adapters import hub
from calibra.cli import common
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.policies import POLICY_NAMES
from calibra.reports import references
from calibra.reports.audit import check_policy
from calibra.reports.card import replace_card
from calibra.reports.profile import check_control_mode


@common.handle_errors
@common.dataset_options()
def card(
    dataset: common.Source,
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Write the card to FILE (else stdout).")] = None,
    push: Annotated[bool, typer.Option("--push", help="Put the card in the Hub dataset's README.md "
                                                      "(replacing an earlier card).")] = False,
    repo_id: Annotated[str | None, typer.Option(
        "--repo-id", help="The Hub dataset to push to (default: DATASET when it is a Hub ID).")] = None,
    reference: common.Reference = None,
    policy: Annotated[str | None, typer.Option(help=f"{POLICY_NAMES}: that family's thresholds.")] = None,
    control_mode: common.ControlMode = None,
    json_out: common.JsonFlag = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Write the dataset's quality card: certification badge, score, per-metric status table.

    Example: calibra card lerobot/pusht --push
    """
    check_policy(policy)
    check_control_mode(control_mode)
    target = repo_id or (hub.parse_hub_id(dataset) or (None,))[0]
    if push and target is None:
        raise BadInput(dataset, "is not a Hub dataset: name the repo to push to with --repo-id")
    if push:
        hub.check_push(target)  # before the card is computed: a push that cannot happen costs nothing
    profile = references.load(reference, src.workspace) if reference else None
    with common.opened(dataset, src, quiet=json_out) as ds:
        result = ds.card(profile, policy, control_mode)
    if out:
        ws.write_text(out, result["markdown"])
        result["out"] = str(out)
    if push:
        result["commit"] = hub.replace_readme(target, lambda readme: replace_card(readme, result["markdown"]),
                                              f"Calibra quality card: {result['verdict']}, score {result['score']:.0f}")
        result["repo_id"] = target
    if json_out:
        common.print_json(result)
    elif not out and not push:
        common.print_line(result["markdown"].rstrip("\n"))
    else:
        for line in ([f"card written to {out}"] if out else []) + ([f"README updated: {result['commit']}"]
                                                                     if push else []):
            common.out.print(line, highlight=False)
