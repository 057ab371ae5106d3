"""Run one metric on one episode's arrays, through the registry's own definition."""

from __future__ import annotations

from calibra.lazy import np


def compute(name: str, timestamps=None, action=None, state=None, fps: float | None = None,
            gripper_dims=(), frame_index=None, macro_dir=None):
    """One metric of one episode, as ``calibra audit`` computes it.

    A SQL macro runs in DuckDB on a one-episode table shaped like the ``step_intervals`` view; a
    Python metric runs on a one-episode Frames. Relative metrics use the episode's own ranges.

    Args:
        name: a metric of the registry (``calibra query DATASET "FROM metrics_catalog"``).
        timestamps: (T,) seconds; defaults to frame numbers / fps.
        action, state: (T, D) arrays (or (T,)).
        fps: the declared rate; defaults to 1 / median interval.
        gripper_dims: 0-based action dimensions that are grippers.
        frame_index: (T,) defaults to 0..T-1.
        macro_dir: a macros/ folder other than the shipped one.

    Returns:
        A float (NaN where undefined), or a numpy vector for a feature.
    """
    from calibra.engine import macros
    from calibra.metrics.frames import Constants, Frames, Options

    registry = macros.scan(macro_dir)
    if name not in registry:
        raise KeyError(f"no metric named {name!r}; known: {', '.join(registry)}")
    m = registry[name]
    length = next(len(x) for x in (timestamps, action, state, frame_index) if x is not None)
    if timestamps is None:
        timestamps = np.arange(length) / float(fps or 1.0)
    t = np.asarray(timestamps, dtype=np.float64)
    if fps is None:
        fps = 1.0 / float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    if m.is_python:
        one = Frames.one(t, action, state, Options(fps=fps, gripper_dims=tuple(gripper_dims)))
        ranges = {f"{role}_{e}": None if x is None else getattr(np, f"nan{fn}")(x, axis=0)
                  for role, x in (("action", one.action), ("state", one.state))
                  for e, fn in (("low", "min"), ("high", "max"))}
        one.constants = Constants(**ranges)
        value = np.asarray(m.kernel(one), dtype=np.float64)[0]
        return value if value.ndim else float(value)
    return _sql(m, registry, t, fps, frame_index)


def _sql(m, registry, t, fps, frame_index):
    import duckdb
    import pyarrow as pa

    frames = np.arange(len(t)) if frame_index is None else np.asarray(frame_index)

    dt = np.r_[np.nan, np.diff(t)]
    table = pa.table({
        "episode_index": pa.array(np.zeros(len(t), dtype=np.int64)), "frame_index": pa.array(frames, pa.int64()),
        "timestamp": pa.array(t), "camera_timestamps": pa.array([None] * len(t), pa.list_(pa.float64())),
        "dt": pa.array(dt, mask=np.isnan(dt)), "period": pa.array(np.full(len(t), 1.0 / fps)),
    })
    con = duckdb.connect()
    try:
        for other in registry.values():
            if not other.is_python:
                con.execute(other.body)
        con.register(m.view, table)
        value = con.sql(f"SELECT {m.call} FROM {m.view} GROUP BY episode_index").fetchall()[0][0]
    finally:
        con.close()
    return float("nan") if value is None else float(value)
