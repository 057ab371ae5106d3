"""A teleoperated arm doing minimum-jerk reaches, with planted defects whose ground truth is kept.

Each episode is a chain of joint-space minimum-jerk segments (Flash & Hogan 1985) between random
waypoints, plus band-limited operator tremor on the command. The measured state tracks the command
through a first-order servo with a few frames of lag and encoder noise. Timestamps come from a
clock with sub-millisecond jitter, as a real recorder's do. Defects are planted on chosen episodes
and listed in ``Episode.defects`` so tests can check that an audit names them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from calibra.lazy import np

TASKS = ("pick the red cube", "place the cube in the bin", "open the drawer")

# Defect kinds and the fraction of episodes that carry each one in the default mix.
DEFAULT_DEFECT_MIX = {
    "dropped_frames": 0.06,
    "jerk_spikes": 0.06,
    "stuck_joint": 0.05,
    "timestamp_jitter": 0.05,
    "near_duplicate": 0.06,
}


@dataclass
class Episode:
    index: int
    task: str
    timestamp: np.ndarray  # (T,) seconds
    action: np.ndarray  # (T, D) float32
    state: np.ndarray  # (T, D) float32
    defects: list[str] = field(default_factory=list)
    detail: dict = field(default_factory=dict)


def _min_jerk(q0: np.ndarray, q1: np.ndarray, n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    return q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def _tremor(rng: np.random.Generator, n: int, dim: int, fps: float, amplitude: float) -> np.ndarray:
    # Operator tremor: white noise smoothed by a moving average of about 0.1 s.
    width = max(1, int(0.1 * fps))
    white = rng.normal(0.0, amplitude, size=(n + width, dim))
    kernel = np.ones(width) / width
    return np.stack([np.convolve(white[:, d], kernel, mode="valid")[:n] for d in range(dim)], axis=1)


def _clean_episode(rng: np.random.Generator, index: int, n_frames: int, dim: int, fps: float) -> Episode:
    joints = dim - 1  # the last dimension is the gripper
    n_segments = int(rng.integers(2, 5))
    bounds = np.linspace(0, n_frames, n_segments + 1).astype(int)
    waypoints = rng.uniform(-1.2, 1.2, size=(n_segments + 1, joints))
    arm = np.concatenate(
        [_min_jerk(waypoints[i], waypoints[i + 1], bounds[i + 1] - bounds[i]) for i in range(n_segments)]
    )
    arm = arm + _tremor(rng, n_frames, joints, fps, amplitude=0.004)
    # Gripper closes after the first reach and opens before the last one, smoothed over 0.2 s.
    gripper = np.zeros(n_frames)
    gripper[bounds[1] : bounds[-2] if n_segments > 2 else bounds[-1]] = 1.0
    ramp = max(1, int(0.2 * fps))
    gripper = np.convolve(np.pad(gripper, (ramp, ramp), mode="edge"), np.ones(ramp) / ramp, mode="same")
    gripper = gripper[ramp:-ramp]
    action = np.concatenate([arm, gripper[:, None]], axis=1)

    # The follower tracks the command through a first-order servo with a lag of 2 frames.
    lag, alpha = 2, 0.35
    state = np.empty_like(action)
    state[0] = action[0]
    for t in range(1, n_frames):
        target = action[max(0, t - lag)]
        state[t] = state[t - 1] + alpha * (target - state[t - 1])
    state += rng.normal(0.0, 2e-4, size=state.shape)

    period = 1.0 / fps
    timestamp = np.arange(n_frames) * period + rng.normal(0.0, 0.0003, size=n_frames)
    timestamp[0] = 0.0
    timestamp = np.maximum.accumulate(timestamp)
    task = TASKS[index % len(TASKS)]
    return Episode(index, task, timestamp, action.astype(np.float32), state.astype(np.float32))


def _plant(rng: np.random.Generator, ep: Episode, kind: str, fps: float, source: Episode | None) -> None:
    n, dim = ep.action.shape
    if kind == "dropped_frames":
        drop = np.sort(rng.choice(np.arange(1, n - 1), size=max(2, int(0.12 * n)), replace=False))
        keep = np.setdiff1d(np.arange(n), drop)
        ep.timestamp, ep.action, ep.state = ep.timestamp[keep], ep.action[keep], ep.state[keep]
        ep.detail[kind] = {"dropped": int(drop.size)}
    elif kind == "jerk_spikes":
        frames = rng.choice(np.arange(5, n - 5), size=max(3, n // 60), replace=False)
        dims = rng.integers(0, dim - 1, size=frames.size)
        ep.action[frames, dims] += rng.choice([-1.0, 1.0], size=frames.size) * 0.25
        ep.detail[kind] = {"frames": sorted(int(f) for f in frames)}
    elif kind == "stuck_joint":
        joint = int(rng.integers(0, dim - 1))
        start = int(n * 0.3)
        ep.state[start:, joint] = ep.state[start, joint]
        ep.detail[kind] = {"joint": joint, "from_frame": start}
    elif kind == "timestamp_jitter":
        # A tenth of a period: clearly uneven, yet no frame lands before its predecessor.
        jitter = rng.normal(0.0, 0.1 / fps, size=n)
        jitter[0] = 0.0
        ep.timestamp = np.maximum.accumulate(ep.timestamp + jitter)
        ep.detail[kind] = {"std_s": 0.1 / fps}
    elif kind == "near_duplicate" and source is not None:
        ep.timestamp = source.timestamp.copy()
        ep.action = (source.action + rng.normal(0, 1e-4, source.action.shape)).astype(np.float32)
        ep.state = (source.state + rng.normal(0, 1e-4, source.state.shape)).astype(np.float32)
        ep.task = source.task
        ep.detail[kind] = {"of_episode": source.index}
    else:
        return
    ep.defects.append(kind)


def simulate_dataset(
    n_episodes: int = 60,
    n_frames: int = 250,
    dim: int = 7,
    fps: float = 50.0,
    seed: int = 0,
    defects: dict[str, float] | None = None,
) -> list[Episode]:
    """Simulate a teleoperated dataset with planted defects.

    Args:
        n_episodes: how many episodes.
        n_frames: mean episode length in frames (each episode varies by up to ±20%).
        dim: action and state width, the last dimension being the gripper.
        fps: the nominal control rate.
        seed: everything is reproducible from it.
        defects: defect kind -> fraction of episodes carrying it; ``{}`` for a clean dataset,
            None for ``DEFAULT_DEFECT_MIX``.

    Returns:
        The episodes, each with ``defects`` naming what was planted in it.
    """
    if dim < 2:
        raise ValueError("dim must be at least 2 (joints plus a gripper)")
    rng = np.random.default_rng(seed)
    mix = DEFAULT_DEFECT_MIX if defects is None else defects
    lengths = rng.integers(int(n_frames * 0.8), int(n_frames * 1.2) + 1, size=n_episodes)
    episodes = [_clean_episode(rng, i, int(lengths[i]), dim, fps) for i in range(n_episodes)]

    # Each defect goes on its own episodes, never on episode 0, so every kind stays separable.
    candidates = list(rng.permutation(np.arange(1, n_episodes)))
    for kind, fraction in mix.items():
        count = int(round(fraction * n_episodes))
        if fraction > 0:
            count = max(1, count)
        chosen, candidates = candidates[:count], candidates[count:]
        for i in chosen:
            source = episodes[int(rng.integers(0, i))] if kind == "near_duplicate" else None
            if source is not None and source.defects:
                source = episodes[0]
            _plant(rng, episodes[int(i)], kind, fps, source)
    return episodes
