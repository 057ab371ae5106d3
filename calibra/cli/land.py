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
    result = {
        "workspace": str(ds.workspace),
        "database": str(ds.workspace / "calibra.duckdb"),
        "views": list(LANDING_VIEWS + METRIC_VIEWS),
        "n_episodes": ds.info["n_episodes"],
        "n_frames": ds.info["n_frames"],
        "materialisation": ds.materialisation,
    }
    ds.close()
    if json_out:
        common.print_json(result)
        return
    common.out.print(f"landed {result['n_episodes']} episodes, {result['n_frames']:,} frames")
    common.out.print(f"workspace  {result['workspace']}")
    common.out.print(f"database   {result['database']}")
    common.out.print(f"views      {', '.join(result['views'])}")
