"""Benchmark the selection strategies on the features of 50,000 episodes (keep 30%).

The features are what `calibra prune` selects on, made by calibra's own code: simulated episodes
(calibra.synth, 40 frames x 7-D, with near-duplicates planted) -> action signatures
(the action_signature metric, macros/coverage/action_signature.py) -> standardised and projected on 16 principal
components (calibra.coreset.features.project). Measured in this one run:

  numpy strategies on all N episodes: farthest-point (diversity), k-center, facility location
  (lazy greedy on a sparse 20-nearest-neighbour similarity), herding, random
  plain-Python farthest-point loop against the numpy one on a subset (--python-n episodes)
  apricot-select's FacilityLocationSelection against calibra's on a subset (--apricot-n episodes),
  where apricot installs: time, and the objective of both choices scored by the same function

Prints one JSON document.

    python experiments/bench_prune.py --episodes 50000 --keep 0.3
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine, params  # noqa: E402

from calibra.coreset import features, strategies  # noqa: E402
from calibra.engine import macros  # noqa: E402
from calibra.metrics.frames import Frames  # noqa: E402
from calibra.synth import simulate_dataset  # noqa: E402


def make_features(n: int, frames: int, seed: int) -> np.ndarray:
    episodes = simulate_dataset(n, frames, 7, 20.0, seed, defects={"near_duplicate": 0.05})
    x = np.concatenate([ep.action for ep in episodes]).astype(np.float64)
    seg = np.repeat(np.arange(n), [len(ep.action) for ep in episodes])
    t = np.concatenate([ep.timestamp for ep in episodes])
    signature = macros.scan()["action_signature"].kernel  # the shipped definition, on one chunk
    return features.project(signature(Frames(t, x, None, seg, n)))


def timed(fn, *args):
    start = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50_000)
    parser.add_argument("--frames", type=int, default=40, help="frames per simulated episode")
    parser.add_argument("--keep", type=float, default=0.3)
    parser.add_argument("--python-n", type=int, default=2000, help="episodes for the plain-Python comparison")
    parser.add_argument("--apricot-n", type=int, default=5000, help="episodes for the apricot comparison")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()

    X, make_s = timed(make_features, args.episodes, args.frames, args.seed)
    k = int(round(args.keep * len(X)))
    rng = np.random.default_rng(args.seed)
    results = {}
    for name, fn in (("farthest_point", lambda: strategies.farthest_point(X, k, 0)),
                     ("kcenter", lambda: strategies.kcenter(X, k, rng)[0]),
                     ("facility_location", lambda: strategies.facility_location(X, k)[0]),
                     ("herding", lambda: strategies.herding(X, k)),
                     ("random", lambda: list(rng.permutation(len(X))[:k]))):
        chosen, seconds = timed(fn)
        results[name] = {"seconds": seconds, "selected": len(set(chosen))}

    sub = X[: args.python_n]
    ks = int(round(args.keep * len(sub)))
    py, py_s = timed(strategies.greedy_python, sub.tolist(), ks, 0)
    vec, vec_s = timed(strategies.farthest_point, sub, ks, 0)
    python = {"episodes": len(sub), "keep": ks, "python_seconds": py_s, "numpy_seconds": vec_s,
              "speedup": py_s / vec_s, "same_choice": py == vec}

    apricot = {"episodes": args.apricot_n, "installed": False}
    try:
        from apricot import FacilityLocationSelection
    except ImportError as exc:
        apricot["error"] = f"{type(exc).__name__}: {exc}"
    else:
        sub = X[: args.apricot_n]
        ka = int(round(args.keep * len(sub)))
        ours, ours_s = timed(lambda: strategies.facility_location(sub, ka)[0])
        selector = FacilityLocationSelection(ka, metric="euclidean", optimizer="lazy")
        _, theirs_s = timed(selector.fit, sub)
        theirs = [int(i) for i in selector.ranking]
        apricot.update({"installed": True, "keep": ka, "calibra_seconds": ours_s, "apricot_seconds": theirs_s,
                        # both choices scored on calibra's similarity graph (dense at this size)
                        "calibra_objective": strategies.facility_objective(sub, ours),
                        "apricot_objective": strategies.facility_objective(sub, theirs)})

    report = {
        "machine": machine(),
        "params": params(args),
        "features": {"episodes": len(X), "dims": int(X.shape[1]), "seconds_to_make": make_s},
        "keep": k,
        "strategies": results,
        "plain_python": python,
        "apricot": apricot,
    }
    emit(report, args.out)


if __name__ == "__main__":
    main()
