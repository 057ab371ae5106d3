"""calibra prune DATASET --keep 0.3: choose the episodes worth training on."""

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from calibra.cli import common
from calibra.coreset.export import check_destination
from calibra.coreset.prune import DEFAULT_ENTROPY_WEIGHT, STRATEGIES, check_options
from calibra.coreset.quality import Thresholds
from calibra.engine import workspace as ws
from calibra.errors import BadInput
from calibra.policies import POLICY_NAMES
from calibra.reports.audit import check_policy
from calibra.reports.profile import check_control_mode

_T = Thresholds()


def print_prune(console, r: dict) -> None:
    g = r["regime"]
    console.print(f"[bold]regime[/] {g['regime']} noise{' (contact)' if g['contact'] else ''}: {g['explanation']}",
                  highlight=False)
    console.print(f"[bold]quality filter[/] {'applied' if r['quality_filter']['applied'] else 'not applied'}: "
                  f"{r['quality_filter']['why']}", highlight=False)
    t = Table(box=None, pad_edge=False)
    for col in ("original", "quality failures", "diversity pruned", "coreset", "method"):
        t.add_column(col, justify="left" if col == "method" else "right")
    s = r["summary"]
    t.add_row(str(s["original"]), str(s["quality_failures"]), str(s["diversity_pruned"]), str(s["coreset"]),
              s["method"])
    console.print(t)
    if r.get("note"):
        console.print(f"[yellow]note:[/] {r['note']}")
    for e, why in (r.get("reasons") or {}).items():
        console.print(f"  episode {e}: {why}", highlight=False)
    shown = ", ".join(map(str, r["keep_episode_ids"][:30])) + (" …" if len(r["keep_episode_ids"]) > 30 else "")
    console.print(f"kept: {shown}", highlight=False)


@common.handle_errors
@common.dataset_options()
def prune(
    dataset: common.Source,
    keep: Annotated[float, typer.Option(help="Fraction of the episodes to keep.")] = 0.3,
    strategy: Annotated[str, typer.Option(help=f"{', '.join(STRATEGIES)}.")] = "diversity",
    out: Annotated[Path | None, typer.Option("--out", "-o", help="Write coreset.json here.")] = None,
    quality_only: Annotated[bool, typer.Option("--quality-only", help="Quality filter and ranking only.")] = False,
    quality_filter: Annotated[bool | None, typer.Option(
        "--quality-filter/--no-quality-filter", help="Force Stage 1 on or off (default: when the regime calls "
                                                     "for it).")] = None,
    max_spike_rate: Annotated[float, typer.Option(help="Stage 1: jerk_spike_rate limit.")] = _T.max_spike_rate,
    max_vel_disc_rate: Annotated[float, typer.Option(
        help="Stage 1: vel_disc_rate limit (x3 when the data is contact-driven).")] = _T.max_vel_disc_rate,
    max_dropout: Annotated[float, typer.Option(help="Stage 1: dropout_rate limit.")] = _T.max_dropout,
    min_ldlj: Annotated[float, typer.Option(help="Stage 1: lowest ldlj.")] = _T.min_ldlj,
    min_length: Annotated[int | None, typer.Option(
        help="Stage 1: fewest frames (default: half the median episode).")] = None,
    policy: Annotated[str | None, typer.Option(
        help=f"{POLICY_NAMES}: weight the diversity strategy by action entropy.")] = None,
    entropy_weight: Annotated[float, typer.Option(
        help="With --policy: the entropy's weight.")] = DEFAULT_ENTROPY_WEIGHT,
    keep_failed: Annotated[bool, typer.Option(
        "--keep-failed", help="Keep demonstrations the source marks success=False (dropped by default).")] = False,
    control_mode: common.ControlMode = None,
    seed: Annotated[int, typer.Option(help="Random seed (kcenter's start, random).")] = 0,
    export: Annotated[Path | None, typer.Option(
        "--export", help="Write the coreset as a LeRobot dataset in DIR.")] = None,
    export_version: Annotated[str | None, typer.Option(
        "--export-version", help="v2.1 or v3.0 (default: the source's own).")] = None,
    json_out: common.JsonFlag = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Select a coreset: a quality filter (when the regime calls for it), then a selection strategy.

    Example: calibra prune ../shared/data/lerobot_v21_unitree_g1_inspire --keep 0.3 --out coreset.json
    """
    # Every option is checked before landing: a bad value costs nothing and overwrites nothing.
    check_policy(policy)
    check_options(keep, strategy)
    check_control_mode(control_mode)
    if not 0 <= entropy_weight <= 1:
        raise BadInput(str(entropy_weight), "--entropy-weight must be in [0, 1]")
    if export:
        check_destination(export, export_version)
    thresholds = Thresholds(max_spike_rate, max_vel_disc_rate, max_dropout, min_ldlj, min_length)
    with common.opened(dataset, src, quiet=json_out) as ds:
        result = ds.prune(keep=keep, strategy=strategy, thresholds=thresholds, quality_filter=quality_filter,
                          quality_only=quality_only, policy=policy, entropy_weight=entropy_weight, seed=seed,
                          keep_failed=keep_failed, control_mode=control_mode, export=export,
                          export_version=export_version)
    if out:
        ws.write_text(out, common.to_json(result) + "\n")
    if json_out:
        common.print_json(result)
    else:
        print_prune(common.out, result)
        if out:
            common.out.print(f"coreset written to {out}")
        if export:
            common.out.print(f"exported {result['export']['n_episodes']} episodes to {export} "
                             f"(LeRobot {result['export']['codebase_version']})")
