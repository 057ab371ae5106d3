"""calibra fix DATASET --out DIR: a LeRobot dataset whose meta/ agrees with its data."""

from pathlib import Path
from typing import Annotated

import typer

from calibra.cli import common
from calibra.transforms.fix import SEVERITIES
from calibra.transforms.fix import fix as run_fix


@common.handle_errors
@common.dataset_options()
def fix(
    dataset: common.Source,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", help="The repaired dataset's folder (new or empty).")] = None,
    drop_episodes: Annotated[str | None, typer.Option(
        "--drop-episodes", help="Episodes to leave out, e.g. 3,7 (the rest are re-indexed from 0).")] = None,
    drop_flagged: Annotated[str | None, typer.Option(
        "--drop-flagged", help="Leave out every episode with a flag this severe: critical, or warning "
                               "(warning and critical).")] = None,
    in_place: Annotated[bool, typer.Option(
        "--in-place", help="Replace the source; the original folder is kept whole as the backup.")] = False,
    backup: Annotated[Path | None, typer.Option(
        "--backup", help="With --in-place: where the original goes (default <dataset>.calibra-backup-<time>).")] = None,
    keep_missing_videos: Annotated[bool, typer.Option(
        "--keep-missing-videos",
        help="Keep video features whose files are absent (LeRobot cannot load them).")] = False,
    to_version: Annotated[str | None, typer.Option(
        "--to-version",
        help="Write LeRobot v2.1 or v3.0 (default: the source's; LeRobot 0.4 loads v3.0 only).")] = None,
    json_out: common.JsonFlag = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Repair a LeRobot dataset's metadata from its data: info.json totals and splits, episode
    lengths and index ranges, the global index, stats.json and per-episode stats, tasks; video
    features with no files are dropped. Writes a new dataset (the source is never modified unless
    --in-place, which keeps the original as a backup), audits it, and prints each finding's count
    before and after.

    Example: calibra fix ../shared/data/lerobot_v30_piper_smolvla_carrot_mango --out smolvla_fixed
    """
    if drop_flagged is not None and drop_flagged not in SEVERITIES:
        raise typer.BadParameter(f"'{drop_flagged}' is not one of {', '.join(SEVERITIES)}", param_hint="--drop-flagged")
    if out is None and not in_place:
        raise typer.BadParameter("name the repaired dataset's folder, or pass --in-place", param_hint="--out")
    if backup is not None and not in_place:
        raise typer.BadParameter("--backup goes with --in-place", param_hint="--backup")
    dropped = common.parse_dims(drop_episodes, "--drop-episodes")
    with common.opened(dataset, src, quiet=json_out) as ds:
        result = run_fix(ds, out, dropped, drop_flagged, in_place, backup, keep_missing_videos, to_version)
    if json_out:
        common.print_json(result)
        return
    for key, change in result["info_json"].items():
        common.out.print(f"info.json {key}: {change['before']} -> {change['after']}", highlight=False)
    for key in result["video_features_dropped"]:
        common.out.print(f"video feature {key} dropped: most episodes have no file of it", highlight=False)
    for key in result["features_declared"]:
        common.out.print(f"feature {key} declared in info.json: the data holds it", highlight=False)
    for d in result["episodes_dropped"][:20]:
        common.out.print(f"dropped episode {d['episode_index']}: {d['why']}", highlight=False)
    rows = [[f["check"], f["before"], f["after"], f["repair"]] for f in result["findings"]]
    if rows:
        common.print_table(["finding", "before", "after", "repair"], rows)
    else:
        common.out.print("no metadata finding before or after: the output is a re-indexed copy", highlight=False)
    for f in result["findings_after"]:
        common.out.print(f"still: {f['check']}: {f['message']}", highlight=False, soft_wrap=True)
    where = f"{result['path']} (the original is {result['backup']})" if result["backup"] else result["path"]
    common.out.print(f"{result['episodes_kept']} episodes written as LeRobot {result['codebase_version']} to {where}",
                     highlight=False)
