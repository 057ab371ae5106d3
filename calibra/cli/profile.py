"""calibra profile DATASET --name NAME: save the dataset's reference profile."""

from pathlib import Path
from typing import Annotated

import typer

from calibra.cli import common
from calibra.reports import references
from calibra.reports.profile import CONTROL_MODES


@common.handle_errors
@common.dataset_options()
def profile(
    dataset: common.Source,
    name: Annotated[str, typer.Option("--name", help="The reference's name (its file is NAME.json).")],
    control_mode: Annotated[str | None, typer.Option(
        "--control-mode", help="position or velocity: how the actions command the robot.")] = None,
    description: Annotated[str | None, typer.Option(help="One line saying what the dataset is.")] = None,
    out_dir: Annotated[Path | None, typer.Option(
        "--out-dir", help="Write NAME.json here (default $CALIBRA_HOME/references).")] = None,
    json_out: common.JsonFlag = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Write a reference profile: metric means, intervals and spread, fps, dims, episodes, source, date.

    Example: calibra profile ../shared/data/lerobot_v21_unitree_g1_inspire --name unitree_g1 --control-mode position
    """
    if control_mode is not None and control_mode not in CONTROL_MODES:
        raise typer.BadParameter(f"'{control_mode}' is not one of {', '.join(CONTROL_MODES)}",
                                 param_hint="--control-mode")
    references.check_name(name)
    with common.opened(dataset, src, quiet=json_out) as ds:
        result = ds.profile(name, control_mode, description)
    path = references.save(result, out_dir, src.workspace)
    if json_out:
        common.print_json({**result, "path": str(path)})
        return
    common.out.print(f"reference {name}: {result['n_episodes']} episodes, {len(result['metrics'])} metrics")
    read = result["control_mode_read"]
    if result["control_mode"] not in CONTROL_MODES and read:
        common.out.print(f"control mode: not recorded; the frames read {read['mode']} ({read['velocity_episodes']} "
                         f"of {read['episodes']} episodes read velocity): pass --control-mode {read['mode']} "
                         "to record it")
    common.out.print(f"written    {path}")
