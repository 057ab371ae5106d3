"""Open a dataset's catalog: land or reuse it, bring the metrics up to date, connect."""

from dataclasses import dataclass, field
from pathlib import Path

import duckdb

from calibra.engine import catalog, control_mode, landing, macros, memory, pairs
from calibra.engine import workspace as ws
from calibra.engine.materialise import Materialisation, materialise, options_of


@dataclass
class Catalog:
    """A landed dataset: its folder, dataset.json, a DuckDB connection with every view defined."""

    folder: Path
    info: dict
    con: duckdb.DuckDBPyConnection
    reused_landing: bool
    materialisation: Materialisation = field(default_factory=Materialisation)
    remembered: dict | None = None  # the landing options reused because the command gave none

    def close(self) -> None:
        self.con.close()


# What a catalog build writes (the coreset is prune's, read by a view).
BUILT_FILES = (ws.CATALOG_DB, ws.EPISODE_METRICS_PARQUET, ws.DATASET_METRICS_PARQUET, ws.NEAR_DUPLICATES_PARQUET,
               ws.EPISODE_NEIGHBOURS_PARQUET, ws.CORESET_PARQUET)


def _up_to_date(folder: Path, info: dict, registry: dict) -> bool:
    # A file changed since the build (overwritten by a user's COPY, say) makes the catalog rebuild:
    # the materialiser then recomputes whatever it cannot read.
    return (info.get("catalog_signature") == catalog.signature(registry)
            and all((folder / name).exists() for name in BUILT_FILES[:4])
            and ws.stamps_match(folder, info.get("catalog_stamps"))
            and info.get("history_views", False) == (catalog.history_runs(folder) is not None)
            and info.get("outcomes_view", False) == (catalog.outcomes_folder(folder) is not None))


def open_catalog(source: str, workspace=None, action_key=None, state_key=None, on_step=None,
                 macro_dir: Path | None = None, gripper_dims=None, sigma_limit=None,
                 source_options: dict | None = None, engine=None) -> Catalog:
    """Land (or reuse) ``source``, materialise what changed, and return its catalog.

    Args:
        source: a local dataset folder or a Hub ID.
        workspace: overrides $CALIBRA_HOME.
        action_key, state_key: the source columns to use as ``action`` and ``state``.
        on_step: called with a short description of each long step, for progress display.
        macro_dir: a macros/ folder to use instead of the shipped one.
        gripper_dims, sigma_limit, source_options: see :func:`calibra.engine.landing.land`.
        engine: a started RayEngine to run the per-episode passes as Ray tasks (None: here).
    """
    landed = landing.land(source, workspace, action_key, state_key, on_step, gripper_dims, sigma_limit,
                          source_options, mapper=engine)
    registry = macros.scan(macro_dir)
    folder, info = landed.folder, landed.info
    if landed.reused and _up_to_date(folder, info, registry):
        report = Materialisation(reused_columns=list(registry), reused_episodes=info["n_episodes"])
        return Catalog(folder, info, catalog.connect(folder, read_only=True), True, report, landed.remembered)

    con, tmp = catalog.build_temporary(folder)
    try:
        catalog.define_landing(con, folder, info, registry)
        report, constants, metrics = materialise(con, folder, registry, info, on_step, engine)
        memory.release()
        catalog.define_constants(con, folder, info, constants)
        info["control_mode_read"] = control_mode.read(con, folder, info, metrics["episode_index"].to_list(),
                                                     options_of(info))
        # Only the signature from here on: the other columns (a third of the table) go first.
        metrics = metrics.select([c for c in ("episode_index", pairs.FEATURE) if c in metrics.columns])
        memory.release()
        pairs.write_pairs(folder, metrics)
        del metrics
        memory.release()  # the distance blocks and the Parquet reader's buffers
        catalog.define_metric_views(con, folder, info, registry)
        catalog.publish(con, tmp, folder)
    except BaseException:  # an error or Ctrl-C: the temporary database and its side files go
        con.close()
        catalog.discard_temporary(tmp)
        raise
    info["macro_versions"] = {m.name: m.version for m in registry.values()}
    info["macro_keys"] = {m.name: m.key for m in registry.values()}  # version:code hash of each definition
    info["catalog_signature"] = catalog.signature(registry)
    info["catalog_stamps"] = ws.stamps(folder, BUILT_FILES)
    info["history_views"] = catalog.history_runs(folder) is not None
    info["outcomes_view"] = catalog.outcomes_folder(folder) is not None
    ws.write_json(folder / ws.DATASET_JSON, info)
    return Catalog(folder, info, catalog.connect(folder, read_only=True), landed.reused, report,
                   landed.remembered)
