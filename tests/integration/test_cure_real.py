"""calibra cure on corrupted copies of three real datasets (dropped frames, action spikes and
timestamp jitter planted by calibra corrupt's writer): the clock is back within the original's
interval, at least half of the added jerk spikes go, and no metric the corruption left alone is
pushed out; on the clean sets calibra certifies, BC trained on the cured data does no harm.
experiments/cure_proof.py runs the same and prints the figures."""

from pathlib import Path

import pytest

from calibra.synth.corrupt import Corruption
from tests.conftest import experiment, shared_path

pytestmark = pytest.mark.integration


PROOF = experiment("cure_proof")
CORRUPTION = Corruption(drop_frames=0.1, inject_spikes=0.02, add_jitter_ms=3.0, seed=0)


@pytest.mark.parametrize("name", PROOF.DATASETS)
def test_cure_repairs_a_corrupted_copy(name, tmp_path, real_home):
    r = PROOF.repair(Path(shared_path(name)), CORRUPTION, tmp_path, real_home)
    assert r["clock_ok"], r["clock_within"]
    assert r["jerk_ok"], r["jerk_spike_rate"]
    assert r["none_pushed_out"], {m: r["metrics"][m] for m in r["pushed_out"]}
    assert r["metrics"]["dropout_rate"]["corrupted_vs_interval"] == "worse"  # the corruption did break it


@pytest.mark.parametrize("name", ["lerobot_v21_unitree_g1_inspire", "lerobot_v30_piper_act_grape"])
def test_cure_does_no_harm_to_a_clean_set(name, tmp_path, real_home):
    r = PROOF.no_harm(Path(shared_path(name)), tmp_path, real_home, seeds=2, steps=800)
    assert r["certify"] == "CERTIFIED"
    assert r["ok"], r["heldout_mse"]
