"""calibra compare DATASET REFERENCE: yours vs the reference, with claim-backed interpretations."""

from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from calibra.cli import common, render
from calibra.reports import references

READING_STYLE = {"worse": "red", "better": "green", "similar": "dim", "different": "yellow"}


def print_comparison(console, result: dict) -> None:
    console.print(f"[bold]{result['dataset']}[/] vs reference [bold]{result['reference']}[/] "
                  f"({result['n_worse']} worse, {result['n_better']} better)")
    t = Table(box=None, pad_edge=False)
    for col, justify in (("metric", "left"), ("yours", "right"), ("reference", "right"), ("Δ", "right"),
                         ("", "left"), ("reading", "left")):
        t.add_column(col, justify=justify, no_wrap=True)
    for r in result["metrics"]:
        style = READING_STYLE[r["reading"]]
        t.add_row(r["metric"], render.fmt(r["yours"]), render.fmt(r["reference"]), render.fmt(r["delta"], 3),
                  f"[{style}]{r['arrow']}[/]", f"[{style}]{r['reading']}[/]")
    console.print(t)
    read = [r for r in result["metrics"] if r["interpretation"]]
    if read:
        console.print("\n[bold]What it means[/] (each reading backed by a claim)")
        for r in read:
            c = r["claim"]
            against = f"; contradicted by {', '.join(c['contradicted_by'])}" if c["contradicted_by"] else ""
            console.print(f"  • {r['metric']} ({r['reading']}): {r['interpretation']} "
                          f"[dim][{c['id']}, {c['confidence']}{against}][/]", highlight=False)
    if result["actions"]:
        console.print("\n[bold]Recommended actions[/]")
        for i, a in enumerate(result["actions"], 1):
            episodes = f": episodes {', '.join(map(str, a['episodes']))}" if a["episodes"] else ""
            console.print(f"  {i}. {escape('[' + a['kind'] + ']')} {a['text']}{episodes}", highlight=False)


@common.handle_errors
@common.dataset_options()
def compare(
    dataset: common.Source,
    reference: Annotated[str, typer.Argument(help="A reference profile's name (see `calibra references`).")],
    json_out: common.JsonFlag = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Compare a dataset with a reference: per-metric yours / reference / Δ with ▲▼, what it means, what to do.

    Example: calibra compare ../shared/data/lerobot_v30_piper_smolvla_carrot_mango lerobot_v30_piper_act_grape
    """
    profile = references.load(reference, src.workspace)
    with common.opened(dataset, src, quiet=json_out) as ds:
        result = ds.compare(profile)
    if json_out:
        common.print_json(result)
    else:
        print_comparison(common.out, result)
