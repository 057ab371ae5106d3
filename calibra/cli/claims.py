"""calibra claims: the claim registry with confidence derived from the reference profiles."""

from typing import Annotated

import typer

from calibra.cli import common
from calibra.engine import macros
from calibra.exit_codes import ExitCode
from calibra.reports import claims as registry
from calibra.reports import references

CONFIDENCE_STYLE = {"STRONG": "bold green", "HIGH": "green", "MEDIUM": "yellow", "LOW": "orange3",
                    "NOT VALIDATED": "red"}


@common.handle_errors
def claims(
    check: Annotated[bool, typer.Option("--check", help="Fail (exit 1) when the registry is not sound.")] = False,
    update: Annotated[bool, typer.Option("--update", help="Recompute every claim's evidence from the shipped "
                                                          "reference profiles and rewrite the claim files.")] = False,
    json_out: common.JsonFlag = False,
) -> None:
    """List the claims, their evidence and confidence; --check is what CI runs.

    --check fails when active claims outnumber the reference profiles, a claim cites a reference
    that does not exist, a claim's evidence is not what the profiles give, or a shipped profile was
    made with a metric definition (version and code hash) that is no longer the code's.

    Example: calibra claims --check
    """
    profiles = references.shipped()
    found = registry.load_all()
    changed = registry.update(found, profiles) if update else []
    problems = registry.check(found, profiles, macros.scan(macros.shipped()))
    summaries = [registry.summary(c) for c in found]
    if json_out:
        common.print_json({"claims": summaries, "problems": problems, "updated": changed,
                           "n_references": len(profiles)})
    else:
        for s in summaries:
            style = CONFIDENCE_STYLE[s["confidence"]]
            common.out.print(f"[bold]{s['id']}[/] [{style}]{s['confidence']}[/] ({s['supporting']} supporting, "
                             f"{s['contradicting']} contradicting) {s['assertion']}", highlight=False)
            if s["contradicted_by"]:
                common.out.print(f"      [red]contradicted by {', '.join(s['contradicted_by'])}[/]", highlight=False)
        if changed:
            common.out.print(f"updated the evidence of {', '.join(changed)}")
        for p in problems:
            common.err.print(f"[red]problem:[/] {p}", highlight=False)
        if not problems:
            common.out.print(f"{len(found)} claims, {len(profiles)} reference profiles: sound")
    if check and problems:
        raise typer.Exit(ExitCode.WARN)
