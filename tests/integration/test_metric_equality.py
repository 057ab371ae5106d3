"""On every real LeRobot dataset, the metrics as the engine materialises them (SQL macros in
DuckDB, Python metrics on streamed chunks of episodes) equal calibra.metrics' one-episode helpers
applied to the episodes read straight from the Parquet files with pyarrow, and numpy oracles
written in tests/reference.py for the SQL macros. This is what lets a notebook user and
`calibra audit` quote the same numbers."""

import json
import math

import numpy as np
import pytest

import calibra
from calibra import metrics
from calibra.adapters.lerobot_layout import ACTION_KEYS, STATE_KEYS
from calibra.metrics import compute_signature
from tests import reference
from tests.conftest import real_dataset_params

pytestmark = pytest.mark.integration


def _close(sql_value, numpy_value, name, ep):
    if numpy_value is None or (isinstance(numpy_value, float) and not math.isfinite(numpy_value)):
        assert sql_value is None, f"{name} episode {ep}: SQL {sql_value}, numpy undefined"
        return
    assert sql_value is not None, f"{name} episode {ep}: SQL NULL, numpy {numpy_value}"
    assert math.isclose(sql_value, numpy_value, rel_tol=1e-6, abs_tol=1e-9), \
        f"{name} episode {ep}: SQL {sql_value} != numpy {numpy_value}"


@pytest.mark.parametrize("root", real_dataset_params("lerobot_"))
def test_sql_macros_equal_numpy_functions(root):
    info = json.loads((root / "meta" / "info.json").read_text())
    features = info["features"]
    action_key = next(k for k in ACTION_KEYS if k in features)
    state_key = next(k for k in STATE_KEYS if k in features)
    fps = float(info["fps"])
    with calibra.open(root) as ds:
        rows = {r["episode_index"]: r for r in ds.sql("SELECT * FROM episode_metrics").to_dicts()}
        signatures = dict(ds.sql("SELECT episode_index, action_signature FROM episode_features").rows())
        grippers = ds.info["gripper_dims"]
    frames = reference.frames_by_episode(reference.frame_files(root, action_key), fps, (action_key, state_key))
    episodes = {ep: (e["timestamp"], e[action_key], e[state_key]) for ep, e in frames.items()}
    assert set(episodes) == set(rows)
    actions = np.concatenate([a for _, a, _ in episodes.values()])
    states = np.concatenate([s for _, _, s in episodes.values()])
    a_lo, a_hi = np.nanmin(actions, axis=0), np.nanmax(actions, axis=0)
    s_lo, s_hi = np.nanmin(states, axis=0), np.nanmax(states, axis=0)
    for ep, (t, a, s) in episodes.items():
        v, tv = metrics.velocity(a, t)
        expected = {
            "ldlj": metrics.compute_ldlj(v, timestamps=tv),
            "sparc": metrics.compute_sparc(v, timestamps=tv),
            "jerk_spike_rate": metrics.compute_jerk_spike_rate(a, t),
            "vel_disc_rate": metrics.compute_velocity_discontinuity_rate(a, t),
            "static_fraction": metrics.compute_static_fraction(a, t),
            "implied_dropout_rate": metrics.compute_implied_dropout_rate(a),
            "zero_variance_dims": metrics.compute_zero_variance_dims(a),
            "clipping_fraction": metrics.compute_clipping_fraction(a, grippers, a_lo, a_hi),
            "action_entropy_bits_per_dim": metrics.compute_action_entropy(a, a_lo, a_hi),
            "state_entropy_bits_per_dim": metrics.compute_state_entropy(s, s_lo, s_hi),
            "pca_top2_variance": metrics.compute_pca_top2_variance(a),
            "action_state_divergence": metrics.compute_action_state_divergence(a, s),
            "action_obs_lag": metrics.compute_action_obs_lag(a, s, fps),
            "frozen_state_fraction": metrics.compute_frozen_state_fraction(a, s),
            "stuck_joint_fraction": metrics.compute_stuck_joint_fraction(a, s, s_lo, s_hi),
            "command_offset": metrics.compute_command_offset(a, s, fps),
            "contact_density": metrics.compute_contact_density(a, s),
            # SQL macros: numpy oracles written here and in tests/reference.py, not the definitions
            "nan_count": int(np.size(a) + np.size(s) - np.isfinite(a).sum() - np.isfinite(s).sum()),
            "jitter_cv": reference.jitter_cv(t),
            "dropout_rate": reference.dropout_rate(t, fps),
            "grasp_events": (metrics.compute_grasp_events(a[:, grippers], a_lo[grippers], a_hi[grippers])
                             if grippers else None),
        }
        for name, value in expected.items():
            _close(rows[ep][name], None if value is None else float(value), name, ep)
        assert np.allclose(signatures[ep], compute_signature(a), rtol=1e-6)


@pytest.mark.parametrize("root", real_dataset_params("lerobot_"))
def test_the_control_mode_read_from_the_frames_is_position(root):
    # Every shared LeRobot arm records joint position targets (experiments/make_references.py).
    with calibra.open(root) as ds:
        read = ds.info["control_mode_read"]
    assert read["mode"] == "position", read
