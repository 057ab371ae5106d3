"""calibra land SOURCE: land a source and say where its catalog is."""



from calibra.cli import common
from calibra.engine.catalog import CONSTANT_VIEWS, LANDING_VIEWS, METRIC_VIEWS


@common.handle_errors
@common.dataset_options()
def land(
    source: common.Source,
    json_out: common.JsonFlag = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Land a source (or reuse its landing) and print its workspace folder and views.

    Example: calibra land lerobot/pusht && duckdb ~/.cache/calibra/datasets/lerobot__pusht-*/calibra.duckdb
    """
    with common.opened(source, src, quiet=json_out) as ds:
        steps_dir = ds.workspace / "steps"
        result = {
            "format": ds.info["format"],
            "format_version": ds.info["format_version"],
            "workspace": str(ds.workspace),
            "database": str(ds.workspace / "calibra.duckdb"),
            "views": list(LANDING_VIEWS + ("dataset_constants", *CONSTANT_VIEWS) + METRIC_VIEWS),
            "n_episodes": ds.info["n_episodes"],
            "n_frames": ds.info["n_frames"],
            # Parquet formats are read where they lie; the others were streamed into steps/.
            "steps_files": [f for f in ds.info["steps"]["files"] if str(steps_dir) in f],
            "materialisation": ds.materialisation,
        }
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
