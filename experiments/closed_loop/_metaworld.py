"""Metaworld 3 demonstrations recorded as LeRobot v2.1 datasets, and rollouts of a policy.

The expert is the task's scripted ``*V3Policy``; the operator's hand is a slow AR(1) drift on the
command it executes (band-limited, as a teleoperator's deviations are, not white noise). A failed
attempt is the expert steered at a wrong target (the object and the goal it sees moved by up to
15 cm): the source marks it ``next.success = false``, as a recorder would.
"""

import warnings

import numpy as np

warnings.filterwarnings("ignore", message=r"Constant\(s\) may be too high")  # the experts warn every step

FPS = 80.0  # Metaworld's control period: frame_skip 5 x 2.5 ms
MAX_STEPS = 150
OPERATOR_NOISE = 0.2  # stationary std of the operator's deviation on each action value (actions lie in [-1, 1])
OPERATOR_MEMORY = 0.92  # AR(1) coefficient per 12.5 ms step: a hand drifts and corrects, it does not flicker
TAIL_STEPS = 5  # frames kept after success, as an operator stops
# The arm's xyz actions move the end effector's mocap target by a delta each step: velocity-like
# commands (calibra's certify and score read them with their velocity thresholds and curves).
CONTROL_MODE = "velocity"


def _bench(task: str, seed: int):
    import metaworld

    bench = metaworld.MT1(task, seed=seed)
    return bench, bench.train_classes[task]()


def record(task: str, n: int, seed: int, failed: bool = False):
    """``n`` demonstrations (calibra.synth Episodes, success in ``detail``) of ``task``."""
    from metaworld.policies import ENV_POLICY_MAP

    from calibra.synth.arm import Episode

    bench, env = _bench(task, seed)
    expert = ENV_POLICY_MAP[task]()
    rng = np.random.default_rng(seed)
    out, variation = [], 0
    while len(out) < n and variation < 50 * 4:
        env.set_task(bench.train_tasks[variation % 50])
        variation += 1
        obs, _ = env.reset()
        offset = np.r_[rng.uniform(-0.15, 0.15, 2), 0.0] if failed else None
        states, actions, success, tail = [], [], False, 0
        drift = np.zeros(4)
        for _ in range(MAX_STEPS):
            seen = obs.copy()
            if offset is not None:  # the operator aims at the wrong place
                seen[4:7] += offset
                seen[36:39] += offset
            drift = OPERATOR_MEMORY * drift + np.sqrt(1 - OPERATOR_MEMORY ** 2) * rng.normal(0, OPERATOR_NOISE, 4)
            a = np.clip(expert.get_action(seen) + drift, -1, 1)
            states.append(obs.astype(np.float32))
            actions.append(a.astype(np.float32))
            obs, _, _, truncated, info = env.step(a)
            success = success or info["success"] > 0.5
            tail += success
            if tail > TAIL_STEPS or truncated:
                break
        if failed == success:  # a failed attempt that succeeded anyway (or the reverse): not this kind
            continue
        t = np.arange(len(states)) / FPS
        out.append(Episode(len(out), task, t, np.stack(actions), np.stack(states), detail={"success": success}))
    env.close()
    return out


def rollouts(task: str, act, n: int, seed: int) -> float:
    """Success rate of ``act(obs) -> action`` over ``n`` task variations the demonstrations never saw."""
    bench, env = _bench(task, 10_000 + seed)
    wins = 0
    for i in range(n):
        env.set_task(bench.train_tasks[i % 50])
        obs, _ = env.reset()
        for _ in range(MAX_STEPS):
            obs, _, _, truncated, info = env.step(np.clip(act(obs), -1, 1))
            if info["success"] > 0.5:
                wins += 1
                break
            if truncated:
                break
    env.close()
    return wins / n
