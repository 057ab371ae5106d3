"""The numpy definitions registered as vectorised DuckDB functions (``calibra_*``), which the
macros call on each episode's trajectory, aggregated with ``list(... ORDER BY frame_index)``.

Each function receives one Arrow batch of episodes and returns one value per episode; an episode
whose value cannot be defined (too short, non-finite, ragged vectors) gets NULL.
"""

import math

import duckdb
import numpy as np
import pyarrow as pa

from calibra.metrics import coverage, integrity, smoothness, task_structure, temporal
from calibra.metrics.kinematics import velocity


def _matrix(batch: pa.ListArray, i: int) -> np.ndarray | None:
    """Row ``i`` of a LIST(FLOAT[]) batch as a (T, D) array; None for NULL or ragged rows."""
    if not batch[i].is_valid:
        return None
    rows = batch[i].values  # the episode's frames, each a list of floats
    if len(rows) == 0:
        return np.empty((0, 0))
    offsets = rows.offsets.to_numpy()
    widths = np.diff(offsets)
    if widths.min() != widths.max():
        return None
    flat = rows.values.slice(offsets[0], offsets[-1] - offsets[0])
    values = flat.to_numpy(zero_copy_only=False).astype(np.float64)
    return values.reshape(len(rows), widths[0])


def _vector(batch: pa.Array, i: int) -> np.ndarray | None:
    if not batch[i].is_valid:
        return None
    return batch[i].values.to_numpy(zero_copy_only=False).astype(np.float64)


def _scalar(batch: pa.Array, i: int):
    return batch[i].as_py()


def _finite(value):
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _vectorised(compute, decoders, returns: str):
    """An Arrow UDF applying ``compute`` to each episode's decoded arguments."""

    is_list = returns.endswith("[]")
    arrow_type = pa.list_(pa.float64()) if is_list else pa.float64()

    def udf(*batches):
        out = []
        for i in range(len(batches[0])):
            args = [decode(b, i) for decode, b in zip(decoders, batches, strict=True)]
            if any(a is None for a in args):
                out.append(None)
                continue
            try:
                value = compute(*args)
            except (ValueError, FloatingPointError, np.linalg.LinAlgError):
                value = None
            if is_list:
                out.append(None if value is None or not np.all(np.isfinite(value)) else value.tolist())
            else:
                out.append(_finite(value))
        return pa.array(out, type=arrow_type)

    # DuckDB reads the arity from the signature, so give the UDF exactly one name per argument.
    arity = {
        1: lambda a: udf(a),
        2: lambda a, b: udf(a, b),
        3: lambda a, b, c: udf(a, b, c),
        4: lambda a, b, c, d: udf(a, b, c, d),
    }
    return arity[len(decoders)]


M, V, S = _matrix, _vector, _scalar
TRAJ, LIST, INTS = "FLOAT[][]", "DOUBLE[]", "INTEGER[]"


def _columns(x: np.ndarray, dims) -> list[int]:
    return [int(d) - 1 for d in dims if 0 < int(d) <= x.shape[1]]  # SQL lists are 1-based


def ldlj(t, x):
    v, tv = velocity(x, t)
    return smoothness.compute_ldlj(v, timestamps=tv)


def sparc(t, x):
    v, tv = velocity(x, t)
    return smoothness.compute_sparc(v, timestamps=tv)


def clipping_fraction(x, grippers):
    return integrity.compute_clipping_fraction(x, exclude_dims=_columns(x, grippers))


def grasp_events(x, grippers, low, high):
    cols = _columns(x, grippers)
    if not cols:
        return None
    return task_structure.compute_grasp_events(x[:, cols], low[cols], high[cols])


# name -> (function of the decoded arguments, decoders, SQL parameter types, SQL return type)
FUNCTIONS = {
    "calibra_ldlj": (ldlj, (V, M), [LIST, TRAJ], "DOUBLE"),
    "calibra_sparc": (sparc, (V, M), [LIST, TRAJ], "DOUBLE"),
    "calibra_jerk_spike_rate": (lambda t, x, sigma: smoothness.compute_jerk_spike_rate(x, t, sigma),
                                (V, M, S), [LIST, TRAJ, "DOUBLE"], "DOUBLE"),
    "calibra_vel_disc_rate": (lambda t, x: smoothness.compute_velocity_discontinuity_rate(x, t),
                              (V, M), [LIST, TRAJ], "DOUBLE"),
    "calibra_action_state_divergence": (smoothness.compute_action_state_divergence, (M, M), [TRAJ, TRAJ],
                                        "DOUBLE"),
    "calibra_static_fraction": (lambda t, x: temporal.compute_static_fraction(x, t), (V, M), [LIST, TRAJ],
                                "DOUBLE"),
    "calibra_implied_dropout_rate": (temporal.compute_implied_dropout_rate, (M,), [TRAJ], "DOUBLE"),
    "calibra_action_obs_lag": (temporal.compute_action_obs_lag, (M, M, S), [TRAJ, TRAJ, "DOUBLE"], "DOUBLE"),
    "calibra_zero_variance_dims": (integrity.compute_zero_variance_dims, (M,), [TRAJ], "DOUBLE"),
    "calibra_frozen_state_fraction": (integrity.compute_frozen_state_fraction, (M, M), [TRAJ, TRAJ], "DOUBLE"),
    "calibra_stuck_joint_fraction": (integrity.compute_stuck_joint_fraction, (M, M), [TRAJ, TRAJ], "DOUBLE"),
    "calibra_clipping_fraction": (clipping_fraction, (M, V), [TRAJ, INTS], "DOUBLE"),
    "calibra_entropy": (coverage.compute_action_entropy, (M, V, V), [TRAJ, LIST, LIST], "DOUBLE"),
    "calibra_pca_top2_variance": (coverage.compute_pca_top2_variance, (M,), [TRAJ], "DOUBLE"),
    "calibra_grasp_events": (grasp_events, (M, V, V, V), [TRAJ, INTS, LIST, LIST], "DOUBLE"),
    "calibra_signature": (coverage.compute_signature, (M,), [TRAJ], "DOUBLE[]"),
}


def register(con: duckdb.DuckDBPyConnection) -> None:
    """Register every ``calibra_*`` function on ``con`` (a connection prepares itself with this)."""
    for name, (compute, decoders, params, returns) in FUNCTIONS.items():
        try:
            con.remove_function(name)
        except duckdb.Error:
            pass
        con.create_function(name, _vectorised(compute, decoders, returns), params, returns, type="arrow",
                            null_handling="special")
