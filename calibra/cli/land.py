"""calibra land SOURCE: land a source and say where its catalog is."""



from calibra.cli import common
from calibra.dataset import open_dataset
from calibra.engine.catalog import LANDING_VIEWS, METRIC_VIEWS


@common.handle_errors
@common.source_options()
def land(
    source: common.Source,
    json_out: common.JsonFlag = False,
    workspace: common.Workspace = None,
    action_key: common.ActionKey = None,
    state_key: common.StateKey = None,
    source_options: dict | None = None,
) -> None:
    """Land a source (or reuse its landing) and print its workspace folder and views.

    Example: calibra land lerobot/pusht && duckdb ~/.cache/calibra/datasets/lerobot__pusht-*/calibra.duckdb
    """
    with common.progress(not json_out) as step:
        ds = open_dataset(source, workspace, action_key, state_key, on_step=step, source_options=source_options)
    steps_dir = ds.workspace / "steps"
    result = {
        "format": ds.info["format"],
        "format_version": ds.info["format_version"],
        "workspace": str(ds.workspace),
        "database": str(ds.workspace / "calibra.duckdb"),
        "views": list(LANDING_VIEWS + METRIC_VIEWS),
        "n_episodes": ds.info["n_episodes"],
        "n_frames": ds.info["n_frames"],
        # Parquet formats are read where they lie; the others were streamed into steps/.
        "steps_files": [f for f in ds.info["steps"]["files"] if str(steps_dir) in f],
        "materialisation": ds.materialisation,
    }
    ds.close()
    if json_out:
        common.print_json(result)
        return
    common.out.print(f"landed {result['n_episodes']} episodes, {result['n_frames']:,} frames "
                     f"({result['format']} {result['format_version']})")
    if result["steps_files"]:
        common.out.print(f"steps      {steps_dir}/ ({len(result['steps_files'])} Parquet file(s))")
    else:
        common.out.print("steps      read in place from the source's Parquet")
    common.out.print(f"workspace  {result['workspace']}")
    common.out.print(f"database   {result['database']}")
    common.out.print(f"views      {', '.join(result['views'])}")
