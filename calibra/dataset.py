"""The Python face: ``calibra.open(source)`` returns a Dataset, the handle notebooks use.

It is the same engine the CLI uses: every method here is what a command calls and renders.
"""

from pathlib import Path

import duckdb

from calibra.engine.open import Catalog, open_catalog
from calibra.reports import audit as audit_report
from calibra.reports import audit_html, references
from calibra.reports import card as card_report
from calibra.reports import certify as certify_report
from calibra.reports import compare as compare_report
from calibra.reports import profile as profile_report
from calibra.reports import score as score_report
from calibra.reports.profile import check_control_mode
from calibra.reports.query import run_sql


class Dataset:
    """A landed dataset with its views and metrics, queried through DuckDB."""

    def __init__(self, cat: Catalog):
        self._cat = cat

    @property
    def workspace(self) -> Path:
        """The dataset's workspace folder (holds calibra.duckdb, episode_metrics.parquet, …)."""
        return self._cat.folder

    @property
    def info(self) -> dict:
        """dataset.json: source, format, fps, features, keys, dimensions."""
        return self._cat.info

    @property
    def con(self) -> duckdb.DuckDBPyConnection:
        return self._cat.con

    def sql(self, query: str, params: dict | None = None):
        """Run SQL over the views (steps, episodes, episode_metrics, …) and return a polars DataFrame."""
        import polars as pl  # imported on use: the CLI's warm path never needs it

        return pl.from_arrow(run_sql(self._cat.con, query, params))

    @property
    def steps(self) -> duckdb.DuckDBPyRelation:
        """The steps view, lazily: nothing is read until you fetch from it."""
        return self._cat.con.table("steps")

    @property
    def episodes(self) -> duckdb.DuckDBPyRelation:
        return self._cat.con.table("episodes")

    @property
    def metrics(self) -> duckdb.DuckDBPyRelation:
        """episode_metrics, lazily."""
        return self._cat.con.table("episode_metrics")

    @property
    def materialisation(self) -> dict:
        """What the last open computed and what it reused."""
        return self._cat.materialisation.as_dict()

    def audit(self, outlier_limit: int = audit_report.OUTLIER_LIMIT, policy: str | None = None) -> dict:
        """The audit report as plain data (``calibra audit --json`` prints exactly this).

        Args:
            outlier_limit: how many outlier rows to return.
            policy: act, diffusion, gr00t, pi0 or bc: also list episodes shorter than its action chunk.
        """
        return audit_report.audit(self._cat, outlier_limit, policy)

    def audit_html(self, report: dict | None = None, policy: str | None = None) -> str:
        """The audit as one self-contained HTML page with plots (``calibra audit --html-out``)."""
        return audit_html.render_html(self._cat, report or self.audit(policy=policy))

    def _reference(self, reference: str | dict | None) -> dict | None:
        if reference is None or isinstance(reference, dict):
            return reference
        return references.load(reference, self._workspace_root)

    @property
    def _workspace_root(self) -> Path:
        return self._cat.folder.parents[1]  # <home>/datasets/<name>

    def score(self, reference: str | dict | None = None, control_mode: str | None = None) -> dict:
        """The 0-100 score over four dimensions (``calibra score --json`` prints exactly this).

        Args:
            reference: a reference profile's name or the profile itself: score against its spread.
            control_mode: position or velocity: the curves of that mode (default: the reference's,
                else what the frames show, else position).
        """
        return score_report.score(self._cat, self._reference(reference), check_control_mode(control_mode))

    def certify(self, reference: str | dict | None = None, policy: str | None = None,
                control_mode: str | None = None, strict: bool = False) -> dict:
        """CERTIFIED / PROVISIONALLY CERTIFIED / NOT CERTIFIED with warnings, failures and remediation.

        Args:
            reference: a reference profile's name or the profile: also warn where this dataset is worse.
            policy: act, diffusion, gr00t, pi0 or bc: apply that family's thresholds.
            control_mode: position or velocity (default: the reference's, else what the frames
                show, else position).
            strict: warnings count as failures.
        """
        return certify_report.certify(self._cat, self._reference(reference), policy, control_mode, strict)

    def episode_verdicts(self, episodes: list[int], policy: str | None = None, control_mode: str | None = None,
                         tolerance_s: float | None = None) -> list[dict]:
        """PASS / WARN / FAIL per episode, by certify's rules applied to each episode alone (what
        ``calibra watch`` prints); ``tolerance_s``: LeRobot's timestamp tolerance (default 1e-4 s)."""
        from calibra.reports.episode_verdict import LEROBOT_TOLERANCE_S, episode_verdicts

        return episode_verdicts(self._cat, episodes, policy, control_mode,
                                LEROBOT_TOLERANCE_S if tolerance_s is None else tolerance_s)

    def predict(self, policy: str | None = None, reference: str | dict | None = None,
                control_mode: str | None = None) -> dict:
        """The predicted success rate of ``policy`` trained on this dataset, with its interval,
        level, the features that cost the most and the recorded outcomes it leaned on;
        ``control_mode`` as for :meth:`score`."""
        from calibra.reports.predict import predict

        return predict(self._cat, policy, self._reference(reference), control_mode=check_control_mode(control_mode))

    def record_outcome(self, measured: float, policy: str | None = None, note: str | None = None,
                       reference: str | dict | None = None, control_mode: str | None = None) -> dict:
        """Store the success rate measured after training ``policy`` on this dataset."""
        from calibra.reports.predict import record_outcome

        return record_outcome(self._cat, measured, policy, note, self._reference(reference),
                              check_control_mode(control_mode))

    def compare(self, reference: str | dict) -> dict:
        """Per-metric yours / reference / delta, claim-backed interpretations and recommended actions."""
        return compare_report.compare(self._cat, self._reference(reference))

    def card(self, reference: str | dict | None = None, policy: str | None = None,
             control_mode: str | None = None) -> dict:
        """The Markdown quality card (``markdown``) with the verdict and score it shows."""
        return card_report.card(self._cat, self._reference(reference), policy, control_mode)

    def prune(self, keep: float = 0.3, strategy: str = "diversity", export=None, export_version: str | None = None,
              **options) -> dict:
        """Choose a coreset (``calibra prune --json`` prints exactly this; see calibra.coreset.prune)
        and keep it as the ``coreset`` table; with ``export``, also write it as a LeRobot dataset
        there first (a failed export keeps the previous coreset table)."""
        from calibra.coreset.prune import choose, write_table

        result = choose(self._cat, keep=keep, strategy=strategy, **options)
        if export is not None:
            result["export"] = self.export(result["keep_episode_ids"], export, export_version)
        write_table(self._cat, result)
        return result

    def save_coreset(self, episodes: list[int], strategy: str, parameters: dict) -> dict:
        """Keep ``episodes`` as this dataset's coreset table (chosen elsewhere, e.g. by sim2real)."""
        from calibra.coreset.prune import write_choice

        return write_choice(self._cat, episodes, strategy, parameters)

    def diagnose_regime(self) -> dict:
        """LOW / MODERATE / HIGH noise (contact or not), why, and the prune configuration to use."""
        from calibra.coreset.quality import diagnose_regime

        return diagnose_regime(self._cat)

    def export(self, episodes: list[int], out, version: str | None = None, transform=None,
               features: dict | None = None, video_offsets: dict[int, float] | None = None) -> dict:
        """Write ``episodes`` as a LeRobot dataset in ``out`` (re-indexed, meta/ and stats rewritten);
        ``transform``, ``features`` and ``video_offsets``: see :func:`calibra.coreset.export.export_lerobot`."""
        from calibra.coreset.export import export_lerobot

        return export_lerobot(self._cat, episodes, out, version, transform, features, video_offsets)

    def distribution(self) -> list[dict]:
        """Every metric's mean, 95% interval and 10th / 50th / 90th percentile over the episodes."""
        return profile_report.distribution(self._cat)

    def profile(self, name: str, control_mode: str | None = None, description: str | None = None) -> dict:
        """This dataset's reference profile (metric means, intervals, spread), as ``calibra profile`` saves it."""
        return profile_report.profile(self._cat, references.check_name(name), control_mode, description)

    def close(self) -> None:
        self._cat.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self) -> str:
        i = self.info
        return f"<calibra.Dataset {self.workspace.name}: {i['n_episodes']} episodes, {i['n_frames']} frames>"


def open_dataset(source, workspace=None, action_key=None, state_key=None, on_step=None,
                 gripper_dims=None, sigma_limit=None, source_options: dict | None = None, engine=None) -> Dataset:
    """Land (or reuse) ``source`` and return its :class:`Dataset`.

    Args:
        source: a local dataset folder or a Hub ID.
        workspace: overrides $CALIBRA_HOME.
        action_key, state_key: the source columns to use as ``action`` and ``state``.
        on_step: called with a description of each long step.
        gripper_dims: 0-based action dimensions that are grippers (default: named "gripper").
        sigma_limit: the jerk-spike threshold in MADs (default 5).
        source_options: how to read a non-LeRobot source: ``format`` (force an adapter), ``fps``,
            ``obs_key_pos`` / ``obs_key_quat`` (HDF5), ``state_topic`` / ``action_topic`` /
            ``split_gap_s`` / ``split_topic`` (MCAP). See ``calibra land --help``.
        engine: ``"ray"`` (or a started calibra.engine.distributed.RayEngine) to compute the
            per-episode metrics as Ray tasks; None or ``"embedded"`` computes them here.
    """
    if isinstance(engine, str):
        from calibra.engine.distributed import engine_of

        engine = engine_of(engine, None)
    return Dataset(open_catalog(str(source), workspace, action_key, state_key, on_step,
                                gripper_dims=gripper_dims, sigma_limit=sigma_limit, source_options=source_options,
                                engine=engine))
