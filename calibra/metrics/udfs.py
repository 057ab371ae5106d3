"""The numpy definitions registered as vectorised DuckDB functions (``calibra_*``), which the
macros call on the ``trajectories`` view: one row per episode, its frames as lists.

Each function receives one Arrow batch of episodes, stacks their frames into a segments.Batch
(zero-copy where the batch is uniform) and runs the metric's ``*_batch`` definition over all of
them at once. An episode whose value cannot be defined (too short, non-finite, NULL, or vectors
of another width than the batch's) gets NULL.
"""

import duckdb
import numpy as np
import pyarrow as pa

from calibra.metrics import coverage, integrity, smoothness, task_structure, temporal
from calibra.metrics import segments as sg
from calibra.metrics.segments import Batch

# Frames per chunk of computation: about 7 MB per float64 column block of 14 dimensions.
CHUNK_FRAMES = 65536


def _plain(arr):
    if isinstance(arr, pa.ChunkedArray):
        return arr.chunk(0) if arr.num_chunks == 1 else arr.combine_chunks()  # combining copies
    return arr


class Episodes:
    """One Arrow batch of trajectories: which rows are usable, decoded a chunk of rows at a time.

    Nothing is converted up front: each chunk's frames are sliced out of the Arrow buffers and
    turned into float64 only when that chunk is computed, so no temporary is ever dataset-sized.
    """

    def __init__(self, timestamps, *matrices):
        self.size = len(timestamps)
        ts = _plain(timestamps)
        self.t_off = ts.offsets.to_numpy()
        self.t_flat = ts.values.to_numpy(zero_copy_only=False)
        valid = ts.is_valid().to_numpy(zero_copy_only=False).copy()
        lengths = np.diff(self.t_off)
        self.parts = []
        for m in (_plain(m) for m in matrices):
            valid &= m.is_valid().to_numpy(zero_copy_only=False)
            outer = m.offsets.to_numpy()
            inner = m.values.offsets.to_numpy()
            widths = np.diff(inner)
            # the batch's width: the most common one; rows with frames of another width are unusable
            width = int(np.bincount(widths).argmax()) if widths.size else 0
            # Frames of another width, or NULL frames (a dataset without state aggregates to lists
            # of NULLs), make their rows unusable; so does a batch with no vector data at all.
            odd = np.flatnonzero((widths != width) | ~m.values.is_valid().to_numpy(zero_copy_only=False))
            if odd.size:
                valid[np.unique(np.searchsorted(outer, odd, side="right") - 1)] = False
            if width == 0:
                valid[:] = False
            valid &= np.diff(outer) == lengths
            self.parts.append((outer, inner, m.values.values.to_numpy(zero_copy_only=False), width, odd.size == 0))
        self.valid = valid
        self.n = int(valid.sum())

    def _matrix(self, i: int, r0: int, r1: int, frames: np.ndarray) -> np.ndarray:
        outer, inner, flat, width, uniform = self.parts[i]
        f0, f1 = outer[r0], outer[r1]
        if uniform:
            x = flat[inner[f0]: inner[f1]].reshape(-1, width)
        else:
            x = flat[inner[f0:f1][:, None] + np.arange(width)]
        return sg.rows(x, frames).astype(np.float64)

    def per_chunk(self, compute, max_frames: int = CHUNK_FRAMES) -> np.ndarray:
        """``compute(batch, other_matrices)`` over runs of rows of at most ``max_frames`` frames
        (one episode may exceed it), for the usable rows, concatenated in row order."""
        out = []
        r0 = 0
        while r0 < self.size:
            r1 = max(r0 + 1, int(np.searchsorted(self.t_off, self.t_off[r0] + max_frames, side="right")) - 1)
            r1 = min(r1, self.size)
            rows = np.flatnonzero(self.valid[r0:r1]) + r0
            if rows.size:
                lengths = np.diff(self.t_off)[r0:r1]
                frames = np.repeat(self.valid[r0:r1], lengths)
                t = self.t_flat[self.t_off[r0]: self.t_off[r1]][frames].astype(np.float64)
                seg = np.repeat(np.arange(rows.size), lengths[rows - r0])
                mats = [self._matrix(i, r0, r1, frames) for i in range(len(self.parts))]
                out.append(np.asarray(compute(Batch(t, mats[0], seg, rows.size), mats[1:])))
            r0 = r1
        return np.concatenate(out) if out else np.empty((0,))

    def scatter(self, values: np.ndarray, dtype=pa.float64()) -> pa.Array:
        """Per-usable-episode ``values`` back to the batch's rows, NULL elsewhere."""
        if pa.types.is_list(dtype):
            out = [None] * self.size
            for row, v in zip(np.flatnonzero(self.valid), values, strict=True):
                out[row] = None if not np.all(np.isfinite(v)) else v.tolist()
            return pa.array(out, type=dtype)
        full = np.full(self.size, np.nan)
        full[self.valid] = values
        return pa.array(full, type=dtype, mask=~np.isfinite(full))


def _constant(arr, i=0):
    value = _plain(arr)[i].as_py() if len(arr) else None
    return value


def _columns(dims, width) -> list[int]:
    """0-based columns from 1-based SQL dimension numbers that exist at this width."""
    return [int(d) - 1 for d in (dims or []) if 0 < int(d) <= width]  # SQL lists are 1-based


def _motion(metric):
    """A metric of the velocity profile, given the commands."""
    def run(b: Batch):
        v, tv, sv = sg.derivative(b.x, b.t, b.seg)
        return metric(Batch(tv, v, sv, b.n))
    return run


class Constants:
    """The dataset_constants row, as the fused function receives it."""

    def __init__(self, fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high):
        self.fps = float(_constant(fps) or 0)
        self.jerk_sigma = float(_constant(jerk_sigma) or smoothness.JERK_SIGMA)
        self.grippers = _constant(gripper_dims) or []
        self.action_low, self.action_high = _constant(action_low), _constant(action_high)
        self.state_low, self.state_high = _constant(state_low), _constant(state_high)


def _entropy(b: Batch, low, high):
    if low is None or len(low) != b.x.shape[1]:
        return np.full(b.n, np.nan)
    return coverage.entropy_batch(b, low, high)


def _grasp_events(b: Batch, k: Constants):
    cols = _columns(k.grippers, b.x.shape[1])
    if not cols or k.action_low is None or len(k.action_low) != b.x.shape[1]:
        return np.full(b.n, np.nan)
    lo, hi = np.asarray(k.action_low)[cols], np.asarray(k.action_high)[cols]
    return task_structure.grasp_events_batch(b.with_x(b.x[:, cols]), lo, hi)


# field -> function of (actions Batch, constants); the actions' own metrics.
ACTION_METRICS = {
    "ldlj": lambda b, k: _motion(smoothness.ldlj_batch)(b),
    "sparc": lambda b, k: _motion(smoothness.sparc_batch)(b),
    "jerk_spike_rate": lambda b, k: smoothness.jerk_spike_rate_batch(b, k.jerk_sigma),
    "vel_disc_rate": lambda b, k: smoothness.vel_disc_rate_batch(b),
    "static_fraction": lambda b, k: temporal.static_fraction_batch(b),
    "implied_dropout_rate": lambda b, k: temporal.implied_dropout_rate_batch(b),
    "zero_variance_dims": lambda b, k: integrity.zero_variance_dims_batch(b),
    "clipping_fraction": lambda b, k: integrity.clipping_fraction_batch(b, _columns(k.grippers, b.x.shape[1])),
    "action_entropy_bits_per_dim": lambda b, k: _entropy(b, k.action_low, k.action_high),
    "pca_top2_variance": lambda b, k: coverage.pca_top2_variance_batch(b),
    "grasp_events": _grasp_events,
}
# field -> function of (actions Batch, states (N, D), constants); metrics of the pair.
PAIR_METRICS = {
    "action_state_divergence": lambda b, s, k: smoothness.action_state_divergence_batch(b, s),
    "action_obs_lag": lambda b, s, k: temporal.action_obs_lag_batch(b, s, k.fps),
    "frozen_state_fraction": lambda b, s, k: integrity.frozen_state_fraction_batch(b, s),
    "stuck_joint_fraction": lambda b, s, k: integrity.stuck_joint_fraction_batch(b, s),
    "contact_density": lambda b, s, k: smoothness.contact_density_batch(b, s),
}
# field -> function of (states Batch, constants).
STATE_METRICS = {
    "state_entropy_bits_per_dim": lambda b, k: _entropy(b, k.state_low, k.state_high),
}
# field -> function of the actions Batch giving a vector per episode ((E, k)); k must not depend
# on the episode (it is a multiple of the action width).
ACTION_VECTORS = {
    "action_signature": coverage.signature_batch,
    "action_dim_static": integrity.dim_static_fraction_batch,
}

RESULT_TYPE = pa.struct([(name, pa.float64()) for name in (*ACTION_METRICS, *PAIR_METRICS, *STATE_METRICS)]
                        + [(name, pa.list_(pa.float64())) for name in ACTION_VECTORS])


def _family(episodes: Episodes, metrics: dict, call, vectors: dict | None = None) -> dict:
    """Every metric of one family, each chunk decoded once for all of them: name -> Arrow column
    (and, for each of ``vectors``, its per-episode rows as a list column)."""
    names, vectors = list(metrics), vectors or {}
    widths: dict[str, int] = {}

    def chunk(b, rest):
        columns = [call(metrics[name], b, rest) for name in names]
        for name, vector in vectors.items():
            rows = vector(b)
            widths[name] = rows.shape[1]
            columns.append(rows)
        return np.column_stack(columns)

    stacked = episodes.per_chunk(chunk)
    stacked = stacked.reshape(episodes.n, -1) if episodes.n else np.empty((0, len(names)))
    out = {name: episodes.scatter(stacked[:, i]) for i, name in enumerate(names)}
    start = len(names)
    for name in vectors:
        width = widths.get(name, 0)
        out[name] = episodes.scatter(stacked[:, start:start + width], pa.list_(pa.float64()))
        start += width
    return out


def trajectory_metrics(timestamps, actions, states, fps, jerk_sigma, gripper_dims,
                       action_low, action_high, state_low, state_high):
    """Every trajectory metric of a batch of episodes, as one struct per episode.

    One function for all of them, so DuckDB converts each batch of trajectories to Arrow once; the
    macros each read their field, and DuckDB evaluates the shared call once per batch.
    """
    k = Constants(fps, jerk_sigma, gripper_dims, action_low, action_high, state_low, state_high)
    acts = Episodes(timestamps, actions)
    fields = _family(acts, ACTION_METRICS, lambda metric, b, rest: metric(b, k), vectors=ACTION_VECTORS)
    fields.update(_family(Episodes(timestamps, actions, states), PAIR_METRICS,
                          lambda metric, b, rest: metric(b, rest[0], k)))
    fields.update(_family(Episodes(timestamps, states), STATE_METRICS, lambda metric, b, rest: metric(b, k)))
    return pa.StructArray.from_arrays([fields[f.name] for f in RESULT_TYPE], fields=list(RESULT_TYPE))


def _sql_type(t: pa.DataType) -> str:
    return "DOUBLE[]" if pa.types.is_list(t) else "DOUBLE"


FUNCTIONS = {
    "calibra_trajectory_metrics": (
        trajectory_metrics,
        ["DOUBLE[]", "FLOAT[][]", "FLOAT[][]", "DOUBLE", "DOUBLE", "INTEGER[]",
         "DOUBLE[]", "DOUBLE[]", "DOUBLE[]", "DOUBLE[]"],
        "STRUCT(" + ", ".join(f'"{f.name}" {_sql_type(f.type)}' for f in RESULT_TYPE) + ")",
    ),
}


def register(con: duckdb.DuckDBPyConnection) -> None:
    """Register the ``calibra_*`` functions on ``con`` (a connection prepares itself with this)."""
    for name, (function, params, returns) in FUNCTIONS.items():
        try:
            con.remove_function(name)
        except duckdb.Error:
            pass
        con.create_function(name, function, params, returns, type="arrow", null_handling="special")
