"""The shipped reference profiles: one per dataset in ../shared/data, each what `calibra profile`
makes of that dataset today (so a changed metric cannot leave stale references behind)."""

import json
import math

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app
from calibra.reports import references
from tests.conftest import NO_SHARED_DATA, SHARED_DATA, experiment

pytestmark = pytest.mark.integration


# experiments/make_references.py's table: each profile's source, options and control mode.
MADE_BY = experiment("make_references").DATASETS


def _datasets():
    return sorted(p.name for p in SHARED_DATA.iterdir() if p.is_dir()) if SHARED_DATA.is_dir() else []


@pytest.mark.skipif(not SHARED_DATA.is_dir(), reason=NO_SHARED_DATA)
def test_every_shared_dataset_has_a_shipped_profile():
    assert set(_datasets()) <= set(references.shipped())


@pytest.mark.parametrize("name", ["lerobot_v30_so101_record_test", "isaaclab_hdf5_indy7_reach",
                                  "mcap_rosbag2_sensor_msgs_testbag"])
def test_a_shipped_profile_is_what_profile_makes_now(name, tmp_path):
    if not (SHARED_DATA / name).is_dir():
        pytest.skip(NO_SHARED_DATA)
    shipped = references.shipped()[name]
    _, options, _, *inside = MADE_BY[name]
    source = SHARED_DATA / name / (inside[0] if inside else "")
    result = CliRunner().invoke(app, ["profile", str(source), "--name", name, "--json",
                                      "--control-mode", shipped["control_mode"], "--out-dir", str(tmp_path),
                                      "--workspace", str(tmp_path / "ws"), *options])
    assert result.exit_code == 0, result.output
    fresh = json.loads(result.stdout)
    assert fresh["n_episodes"] == shipped["n_episodes"] and fresh["n_frames"] == shipped["n_frames"]
    assert set(fresh["metrics"]) == set(shipped["metrics"]), "regenerate: python experiments/make_references.py"
    for metric, values in fresh["metrics"].items():
        for key in ("mean", "p10", "p50", "p90"):
            a, b = values[key], shipped["metrics"][metric][key]
            assert (a is None) == (b is None), (metric, key)
            if a is not None:
                assert math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-9), (metric, key, a, b)
