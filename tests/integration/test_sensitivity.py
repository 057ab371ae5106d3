"""Sensitivity on the real datasets: each defect planted by `calibra corrupt` moves the metric meant
for it by more than that metric's bootstrap interval, and metrics that cannot depend on the
defect stay within theirs. Datasets with fewer than 10 episodes give intervals too wide to judge."""

import json

import numpy as np
import pytest

import calibra
from calibra.corruption import corrupt
from calibra.synth.corrupt import Corruption
from tests.conftest import NO_SHARED_DATA, SHARED_DATA, shared_datasets

pytestmark = pytest.mark.integration

ACTION_ONLY = ["ldlj", "sparc", "jerk_spike_rate", "vel_disc_rate", "static_fraction", "implied_dropout_rate",
               "zero_variance_dims", "clipping_fraction", "action_entropy_bits_per_dim", "pca_top2_variance",
               "jitter_cv", "dropout_rate", "n_frames"]
# defect -> (corruption, the metric meant for it, metrics that must not move)
CASES = {
    "drop_frames": (Corruption(drop_frames=0.1), "dropout_rate", ["zero_variance_dims", "nan_count"]),
    "inject_spikes": (Corruption(inject_spikes=0.05), "jerk_spike_rate",
                      ["jitter_cv", "dropout_rate", "n_frames", "median_dt_s", "state_entropy_bits_per_dim",
                       "zero_variance_dims"]),
    "add_jitter_ms": (Corruption(add_jitter_ms=4.0), "jitter_cv",
                      ["implied_dropout_rate", "zero_variance_dims", "clipping_fraction", "n_frames",
                       "action_entropy_bits_per_dim", "state_entropy_bits_per_dim", "pca_top2_variance"]),
    "freeze_joint": (None, "stuck_joint_fraction", ACTION_ONLY),  # the joint that moves most
}


def _big_enough():
    found = [p for p in shared_datasets("lerobot_")
             if json.loads((p / "meta" / "info.json").read_text()).get("total_episodes", 0) >= 10]
    return [pytest.param(p, id=p.name) for p in found] or [pytest.param(None, marks=pytest.mark.skip(NO_SHARED_DATA))]


@pytest.mark.parametrize("defect", list(CASES))
@pytest.mark.parametrize("root", _big_enough())
def test_defect_moves_its_metric_and_only_related_ones(root, defect, tmp_path):
    corruption, meant, unmoved = CASES[defect]
    if corruption is None:
        with calibra.open(root) as ds:
            low, high = ds.sql("SELECT state_low, state_high FROM dataset_constants").row(0)
        corruption = Corruption(freeze_joint=int(np.argmax(np.subtract(high, low))))
    result = corrupt(str(root), corruption, out=tmp_path / "corrupted")
    rows = {r["metric"]: r for r in result["metrics"]}
    if rows[meant]["reacted"] is None:
        pytest.skip(f"{meant} is undefined on {root.name} (e.g. action and state widths differ)")
    assert rows[meant]["reacted"], f"{meant} did not react to {defect}: {rows[meant]}"
    moved = [m for m in unmoved if rows.get(m, {}).get("reacted")]
    assert not moved, f"{defect} moved metrics it cannot affect: {[rows[m] for m in moved]}"


def test_shared_data_is_where_the_readme_says():
    if not SHARED_DATA.is_dir():
        pytest.skip(NO_SHARED_DATA)
    assert (SHARED_DATA / "README.md").exists()
