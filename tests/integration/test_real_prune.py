"""prune on the real datasets: the regime diagnosis reads contact where the data says so, and
every strategy keeps the asked share."""

import pytest

import calibra
from calibra.coreset.prune import STRATEGIES
from calibra.coreset.quality import CONTACT_RELAX, Thresholds
from tests.conftest import NO_SHARED_DATA, SHARED_DATA

pytestmark = pytest.mark.integration


def _open(name):
    if not (SHARED_DATA / name).is_dir():
        pytest.skip(NO_SHARED_DATA)
    return calibra.open(SHARED_DATA / name)


def test_contact_driven_discontinuities_relax_the_threshold():
    # The cloth set: velocity discontinuities outnumber jerk spikes several times over (grasping cloth).
    with _open("lerobot_v21_so101_bimanual_cloth") as ds:
        regime = ds.diagnose_regime()
        ratio = regime["metrics"]["vel_disc_to_spike"]
    assert ratio > 3 and regime["contact"]
    assert regime["recommended"]["thresholds"]["max_vel_disc_rate"] == pytest.approx(
        Thresholds().max_vel_disc_rate * CONTACT_RELAX)
    assert "contact-driven" in regime["explanation"]


@pytest.mark.parametrize("strategy", STRATEGIES)
def test_every_strategy_on_a_real_dataset(strategy):
    with _open("lerobot_v21_unitree_g1_inspire") as ds:
        result = ds.prune(keep=0.3, strategy=strategy)
    kept = result["keep_episode_ids"]
    assert len(set(kept)) == len(kept) == min(30, 100 - len(result["quality_fail_ids"]))
    assert not set(kept) & set(result["quality_fail_ids"])
