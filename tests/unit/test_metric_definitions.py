"""The numpy definitions in calibra.metrics: published check values, and each metric reacting to
the defect it is meant for on hand-made signals. SQL-vs-numpy equality on real data is in
tests/integration/test_metric_equality.py."""

import numpy as np
import pytest

from calibra import metrics
from calibra.engine import macros
from calibra.metrics import compute_signature
from calibra.metrics.frames import Constants, Frames, Options
from calibra.metrics.neighbours import near_duplicate_pairs, pairs_and_nearest
from calibra.metrics.segments import Batch
from tests.conftest import delta_commands

FS = 100.0


@pytest.fixture
def gaussian_speed():
    t = np.arange(-1, 1, 1 / FS)
    return np.exp(-5 * t**2)


def test_ldlj_check_value(gaussian_speed):
    # siva82kb/smoothness: LDLJ of exp(-5 t^2), t in [-1, 1) at 100 Hz
    assert metrics.compute_ldlj(gaussian_speed, fs=FS) == pytest.approx(-5.81636, abs=5e-6)


def test_sparc_check_value(gaussian_speed):
    assert metrics.compute_sparc(gaussian_speed, fs=FS) == pytest.approx(-1.41403, abs=5e-6)


def _reach(n=300, dim=6, seed=0):
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, n)[:, None]
    q0, q1 = rng.uniform(-1, 1, dim), rng.uniform(-1, 1, dim)
    x = q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)
    return x + rng.normal(0, 1e-4, x.shape), np.arange(n) / 50.0


def test_jerk_spikes_raise_the_spike_rate_and_lower_smoothness():
    x, t = _reach()
    spiky = x.copy()
    spiky[[50, 120, 200], 2] += 0.2
    assert metrics.compute_jerk_spike_rate(spiky, t) > metrics.compute_jerk_spike_rate(x, t) + 0.01
    v, tv = metrics.velocity(x, t)
    vs, _ = metrics.velocity(spiky, t)
    assert metrics.compute_ldlj(vs, timestamps=tv) < metrics.compute_ldlj(v, timestamps=tv) - 1
    assert metrics.compute_sparc(vs, timestamps=tv) < metrics.compute_sparc(v, timestamps=tv)


def test_dropped_frames_on_a_synthetic_clock_are_implied_by_the_motion():
    x, _ = _reach(400)
    dropped = np.delete(x, np.arange(20, 380, 10), axis=0)  # 36 frames gone, clock re-gridded
    assert metrics.compute_implied_dropout_rate(x) < 0.01
    assert metrics.compute_implied_dropout_rate(dropped) == pytest.approx(36 / (len(dropped) + 36), abs=0.03)


def test_stuck_joint_and_frozen_state():
    x, _ = _reach()
    stuck = x.copy()
    stuck[100:, 1] = stuck[100, 1]
    assert metrics.compute_stuck_joint_fraction(x, x) == 0
    assert metrics.compute_stuck_joint_fraction(x, stuck) > 0.5
    frozen = x.copy()
    frozen[150:] = frozen[150]
    assert metrics.compute_frozen_state_fraction(x, frozen) > 0.4
    assert metrics.compute_frozen_state_fraction(x, x) == 0


def test_lag_clipping_dead_dimensions_and_nan():
    x, _ = _reach()
    assert metrics.compute_action_obs_lag(x, np.vstack([np.repeat(x[:1], 4, 0), x[:-4]]), fps=50) == 4
    clipped = np.minimum(x, np.quantile(x, 0.8, axis=0))
    assert metrics.compute_clipping_fraction(clipped) > 0.15 and metrics.compute_clipping_fraction(x) == 0
    dead = x.copy()
    dead[:, 3] = 0.5
    assert metrics.compute_zero_variance_dims(dead) == 1
    broken = x.copy()
    broken[5, 0] = np.nan
    assert metrics.compute_nan_count(broken) == 1


def test_entropy_bounds_and_grasps():
    x, _ = _reach()
    assert 0 < metrics.compute_action_entropy(x) <= 5
    assert metrics.compute_action_entropy(np.zeros((50, 3))) == 0
    g = np.r_[np.zeros(20), np.ones(20), np.zeros(20), np.ones(20), np.zeros(20)]
    assert metrics.compute_grasp_events(g) == 2


def test_a_dimension_without_range_leaves_the_entropy_where_the_moving_ones_put_it():
    # Metaworld's state pads its second object with zeros: 14 of its 39 dimensions never move.
    moving = np.random.default_rng(3).uniform(-1, 1, size=(200, 2))
    padded = np.c_[moving, np.zeros((200, 3))]
    low, high = np.r_[-1.0, -1.0, 0, 0, 0], np.r_[1.0, 1.0, 0, 0, 0]
    assert metrics.compute_state_entropy(padded, low, high) == pytest.approx(
        metrics.compute_state_entropy(moving, low[:2], high[:2]))
    assert metrics.compute_state_entropy(moving, low[:2], high[:2]) > 4.5
    assert metrics.compute_state_entropy(np.zeros((50, 3)), np.zeros(3), np.zeros(3)) == 0


def test_an_episodes_entropy_does_not_depend_on_the_episodes_beside_it():
    # The Ray engine computes an episode in a chunk of its own: its value must be the same bits.
    from calibra.metrics.histogram import entropy_batch
    from calibra.metrics.segments import Batch

    rng = np.random.default_rng(5)
    episodes = [np.c_[rng.normal(size=(90, 17)), np.zeros((90, 2))] for _ in range(5)]
    low, high = np.r_[np.full(17, -4.0), 0, 0], np.r_[np.full(17, 4.0), 0, 0]
    together = entropy_batch(Batch.stack([np.arange(90.0)] * 5, episodes), low, high)
    alone = [entropy_batch(Batch.one(x), low, high)[0] for x in episodes]
    assert together.tolist() == alone


def test_near_duplicates_are_found_and_only_they():
    episodes = [_reach(300, seed=s)[0] for s in range(12)]
    episodes.append(episodes[3] + 1e-5)
    pairs = near_duplicate_pairs(np.stack([compute_signature(e) for e in episodes]), 0.05)
    assert [(i, j) for i, j, _ in pairs] == [(3, 12)]


def test_the_nearest_neighbour_is_exact_where_a_float32_screen_cannot_tell():
    # Wide, isotropic signatures (no few components hold their spread), an exact copy, and an
    # episode whose two nearest differ by less than float32 resolves: the distances are the exact
    # ones (scipy's cdist in float64), each to the truly nearest.
    from scipy.spatial.distance import cdist

    rng = np.random.default_rng(5)
    x = rng.normal(size=(300, 448))
    x[7] = x[3]
    x[20] = x[10] + 1e-3 * rng.normal(size=448)
    x[21] = x[10] + (1e-3 + 1e-9) * (x[20] - x[10]) / 1e-3  # farther from 10 by a hair: 1e-9 relative
    _, nearest = pairs_and_nearest(x, 0.05)
    from calibra.metrics.neighbours import standardise_signatures

    z = standardise_signatures(x)
    d = cdist(z, z)
    np.fill_diagonal(d, np.inf)
    expected = d.min(axis=1) / np.sqrt(z.shape[1])
    assert nearest[3] == nearest[7] == 0.0
    np.testing.assert_allclose(nearest, expected, rtol=1e-12, atol=1e-15)


def test_a_chunk_of_episodes_equals_one_episode_at_a_time():
    # Every Python metric of the registry, run on four episodes stacked in one Frames chunk (as
    # the engine runs it), equals calibra.metrics.compute on each episode alone.
    rng = np.random.default_rng(4)
    xs = [np.cumsum(rng.normal(size=(n, 4)), 0) for n in (40, 300, 7, 123)]
    ss = [x + rng.normal(scale=0.1, size=x.shape) for x in xs]
    ts = [np.arange(len(x)) / 30.0 for x in xs]
    b = Batch.stack(ts, xs)
    chunk = Frames(b.t, b.x, np.concatenate(ss), b.seg, b.n, Options(fps=30.0))
    chunk.constants = Constants(np.min(b.x, 0), np.max(b.x, 0), np.min(chunk.state, 0), np.max(chunk.state, 0))
    for m in macros.scan().values():
        if not m.is_python or m.relative:  # relative: the episode alone has other ranges
            continue
        together = np.asarray(m.kernel(chunk), dtype=np.float64).reshape(b.n, -1)
        alone = np.array([np.ravel(metrics.compute(m.name, timestamps=t, action=x, state=s, fps=30.0))
                          for x, s, t in zip(xs, ss, ts, strict=True)]).reshape(b.n, -1)
        assert np.allclose(together, alone, equal_nan=True), m.name


def test_clipping_ignores_binary_parked_and_resting_dimensions():
    x, _ = _reach()
    n = len(x)
    binary = np.c_[x, np.where(np.arange(n) % 40 < 20, -1.0, 1.0)]  # a two-valued command
    parked = np.c_[x, np.r_[np.zeros(n - 10), np.linspace(0, 0.1, 10)]]  # an unused joint, one twitch
    rest = np.r_[np.repeat(x[:1], 20, axis=0), x, np.repeat(x[-1:], 20, axis=0)]  # still before and after
    base = metrics.compute_clipping_fraction(x)
    assert metrics.compute_clipping_fraction(binary) == base
    assert metrics.compute_clipping_fraction(parked) == base
    assert metrics.compute_clipping_fraction(rest) == base
    clipped = np.minimum(x, np.quantile(x, 0.8, axis=0))
    assert metrics.compute_clipping_fraction(np.c_[clipped, binary[:, -1]]) > 0.15


def test_unpaired_widths_lag_follows_the_delay():
    a, s = delta_commands()
    assert metrics.compute_action_obs_lag(a, s, fps=50) == 1  # the command moves the hand into the next frame
    late = np.vstack([np.repeat(s[:1], 6, 0), s[:-6]])
    assert metrics.compute_action_obs_lag(a, late, fps=50) == 7


def test_command_offset_recovers_a_constant_bias():
    a, s = delta_commands()
    assert metrics.compute_command_offset(a, s, fps=50) < 0.05
    biased = a + 0.5 * a.std(axis=0)
    assert metrics.compute_command_offset(biased, s, fps=50) == pytest.approx(0.5, abs=0.1)
    assert np.isnan(metrics.compute_command_offset(a, a, fps=50))  # equal widths: a position target


def test_command_offset_reads_a_spring_response_and_ignores_a_held_command():
    # A hand that follows its command through a spring (velocity = 0.7 of the last + 0.3 of the
    # command) on a reach that commands one direction on average: fitted step against step, the
    # gain came out short and the mean command read as an offset of 0.2.
    rng = np.random.default_rng(0)
    length = 300
    a = np.zeros((length, 3))
    for t in range(1, length):
        a[t] = 0.9 * a[t - 1] + rng.normal(0, 0.3, 3)
    a += [0.8, -0.5, 0.3]
    v = np.zeros((length, 3))
    for t in range(1, length):
        v[t] = 0.7 * v[t - 1] + 0.3 * a[t - 1]
    s = np.c_[np.cumsum(v, axis=0) * 0.01, np.minimum(np.arange(length) / 20.0, 1.0)]
    assert metrics.compute_command_offset(a, s, fps=50) < 0.1
    assert metrics.compute_command_offset(a + 0.5 * a.std(axis=0), s, fps=50) == pytest.approx(0.5, abs=0.1)
    # A gripper squeezed shut: its command held near 1 with a little noise, the fingers still at
    # their limit save the noise. Its standstill is the grip, many deviations out: not an offset.
    grip = 1.0 + rng.normal(0, 0.05, length)
    fingers = np.r_[0.0, np.cumsum(grip[:-1] - 1.0) * 0.01]
    from calibra.metrics.response import command_offsets

    resp = Frames.one(action=np.c_[a, grip], state=np.c_[s, fingers], options=Options(fps=50.0)).response
    assert resp.velocity[0, 3] and resp.state_dim[0, 3] == 4  # the grip is paired with the fingers
    assert np.isnan(command_offsets(resp, 50.0)[0, 3])


def test_unpaired_stuck_joint_ignores_rest_and_limits():
    a, s = delta_commands()
    low, high = s.min(axis=0), s.max(axis=0)
    # The object at rest before it is touched and the gripper closed against its limit are no fault.
    assert metrics.compute_stuck_joint_fraction(a, s, low, high) == 0
    stuck = s.copy()
    stuck[180:, 0] = stuck[180, 0]
    assert metrics.compute_stuck_joint_fraction(a, stuck, low, high) == pytest.approx(0.4, abs=0.05)


def test_stuck_joint_ignores_a_value_that_only_flickers_at_float32_resolution():
    # A resting object's quaternion w: 1.0, now and then one float32 step off, then at rest for
    # good. Its runs between flickers are no stuck joint; a frozen hand still is.
    a, s = delta_commands()
    below = np.nextafter(np.float32(1.0), np.float32(0.0))
    w = np.full(len(a), below, dtype=np.float32)  # at rest between the extremes, not held at one
    w[:60:7], w[3:60:7] = np.float32(1.0), np.nextafter(below, np.float32(0.0))
    flicker = np.c_[s, w.astype(np.float64)]
    low, high = flicker.min(axis=0), flicker.max(axis=0)
    assert metrics.compute_stuck_joint_fraction(a, flicker, low, high) == 0
    frozen = flicker.copy()
    frozen[180:, 0] = frozen[180, 0]
    assert metrics.compute_stuck_joint_fraction(a, frozen, low, high) == pytest.approx(0.4, abs=0.05)


def test_unpaired_values_do_not_depend_on_the_episodes_beside_them():
    """Ray and the embedded engine cut episodes into different chunks: each episode's pairing and
    offset must be the same, bit for bit, whichever episodes share its chunk."""
    from calibra.metrics.response import command_offsets

    episodes = [delta_commands(length=length, seed=i) for i, length in enumerate((300, 120, 257, 64))]

    def run(subset):
        a = np.vstack([episodes[i][0] for i in subset])
        s = np.vstack([episodes[i][1] for i in subset])
        seg = np.repeat(np.arange(len(subset)), [len(episodes[i][0]) for i in subset])
        resp = Frames(np.arange(len(seg), dtype=np.float64), a, s, seg, len(subset), Options(fps=50.0)).response
        return resp.lag, resp.r, command_offsets(resp)

    together = run([0, 1, 2, 3])
    apart = [np.concatenate(x) for x in zip(run([0, 1]), run([2, 3]), strict=True)]
    for whole, parts in zip(together, apart, strict=True):
        assert np.array_equal(whole, parts, equal_nan=True)


def test_a_step_across_dropped_frames_counts_per_period_not_per_row():
    # Over a step of k periods the state moves k times as far for one command: read per row, 40%
    # of frames dropped left no pairing at all (NULL offset and lag); per period it pairs as before.
    from calibra.metrics.response import elapsed_periods

    registry = macros.scan()
    a, s = delta_commands(length=400, seed=1)
    t = np.arange(len(a)) / 50.0
    keep = np.sort(np.r_[0, np.random.default_rng(0).choice(np.arange(1, len(a)), size=239, replace=False)])
    dropped = Frames.one(timestamps=t[keep], action=a[keep], state=s[keep], options=Options(fps=50.0))
    assert float(registry["command_offset"].kernel(dropped)[0]) < 0.1  # its negligible difference
    assert float(registry["action_obs_lag"].kernel(dropped)[0]) == 1
    spans = elapsed_periods(t[keep], np.zeros(keep.size, dtype=np.int64), 1, 50.0)
    assert np.array_equal(spans, np.diff(keep).astype(float))
    # A clock whose stamps wander by up to 0.45 of a period: no frame was dropped, none is read so.
    jittered = t + np.random.default_rng(1).uniform(-0.009, 0.009, t.size)
    assert (elapsed_periods(jittered, np.zeros(t.size, dtype=np.int64), 1, 50.0) == 1).all()
    # A steady rate below the nominal (every other frame kept throughout) is no drop either.
    assert (elapsed_periods(t[::2], np.zeros(t[::2].size, dtype=np.int64), 1, 50.0) == 1).all()
