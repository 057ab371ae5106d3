"""The pairs step (near-duplicate pairs and each episode's nearest neighbour) against the exact
float64 distance matrix and against the k-d tree on 16 principal components that calibra used
beyond 20,000 episodes before f1ba198.

Simulates ``--episodes`` episodes of the demo arm (calibra.synth, its default defect mix: 6% near
duplicates), takes their action signatures as the engine does, then times, in this process:

  screened      calibra.metrics.neighbours.pairs_and_nearest: one float32 screen, exact rechecks
  float64       the same pairs, and the nearest by full float64 distance blocks (the exact baseline)
  kd_tree_16    the nearest by a k-d tree on the 16 leading principal components, each neighbour's
                full distance reported (no exactness)

and reports each one's seconds, its mean nearest distance (what ``trajectory_diversity`` reads)
and how many episodes it gives another nearest distance than the float64 baseline (by more than
1e-6 relative: the expansion itself rounds near-duplicates' tiny distances at about 1e-8).

    python experiments/bench_neighbours.py --episodes 20000
"""

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine, params  # noqa: E402


def signatures(episodes: int, frames: int, dim: int, seed: int):
    import numpy as np

    from calibra.metrics import compute_signature
    from calibra.synth import simulate_dataset

    return np.stack([compute_signature(ep.action) for ep in simulate_dataset(episodes, frames, dim, 50.0, seed)])


def float64_nearest(z, block_values: int = 1_000_000):
    """Every episode's nearest distance by full float64 blocks |a|^2 + |b|^2 - 2 a.b."""
    import numpy as np

    squared = np.einsum("ij,ij->i", z, z)
    out = np.empty(len(z))
    step = max(1, block_values // len(z))
    for start in range(0, len(z), step):
        block = squared[start: start + step, None] + squared[None, :] - 2 * z[start: start + step] @ z.T
        block[np.arange(len(block)), np.arange(start, start + len(block))] = np.inf
        out[start: start + step] = np.sqrt(np.maximum(block.min(axis=1), 0))
    return out


def kd_tree_nearest(z, axes: int = 16):
    import numpy as np
    from scipy.spatial import cKDTree

    mean = z.mean(axis=0)
    _, vectors = np.linalg.eigh(z.T @ z / len(z) - np.outer(mean, mean))
    projected = z @ vectors[:, ::-1][:, :axes]
    _, neighbour = cKDTree(projected).query(projected, k=2)
    return np.linalg.norm(z - z[neighbour[:, 1]], axis=1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=20000)
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--dim", type=int, default=14)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    args = ap.parse_args()

    import numpy as np

    from calibra.engine.pairs import NEAR_DUPLICATE_RMS
    from calibra.metrics import neighbours

    t = time.perf_counter()
    x = signatures(args.episodes, args.frames, args.dim, args.seed)
    simulate_s = time.perf_counter() - t
    z = neighbours.standardise_signatures(x)  # every simulated signature is finite
    scale = np.sqrt(z.shape[1])
    results = {}
    t = time.perf_counter()
    pairs, nearest = neighbours.pairs_and_nearest(x, NEAR_DUPLICATE_RMS)
    results["screened"] = {"seconds": time.perf_counter() - t, "nearest": nearest, "pairs": len(pairs)}
    for name, method in (("float64", float64_nearest), ("kd_tree_16", kd_tree_nearest)):
        t = time.perf_counter()
        value = method(z) / scale
        results[name] = {"seconds": time.perf_counter() - t, "nearest": value}
    exact = results["float64"]["nearest"]
    report = {}
    for name, r in results.items():
        off = np.abs(r["nearest"] - exact) > 1e-6 * np.maximum(exact, 1e-12)
        report[name] = {"seconds": round(r["seconds"], 2), "mean_nearest": float(np.mean(r["nearest"])),
                        "episodes_off": int(off.sum()), "share_off": round(float(off.mean()), 4),
                        **({"pairs": r["pairs"]} if "pairs" in r else {})}
    emit({"params": params(args), "machine": machine(), "simulate_s": round(simulate_s, 1),
          "signature_width": int(x.shape[1]), "results": report}, args.out)


if __name__ == "__main__":
    main()
