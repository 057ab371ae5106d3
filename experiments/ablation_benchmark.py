"""Does coreset selection help? Behaviour cloning on each strategy's coreset against random.

For every real dataset in ../shared/data with at least --min-episodes episodes, and each seed:
hold out 20% of the episodes (seeded), choose a coreset of the rest with each `calibra prune`
strategy (default quality-filter rule) at each keep fraction, train a small behaviour-cloning MLP
(state -> action, numpy, two hidden layers of 64 ReLU units, Adam, a fixed number of gradient steps
whatever the coreset's size) on the coreset and on the full training split, and report the
held-out action MSE (actions standardised with the training set's statistics). Writes JSON that
experiments/aggregate_ablation.py turns into the table.

    python experiments/ablation_benchmark.py --seeds 5 --out experiments/results/ablation.json
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine, params  # noqa: E402

import calibra  # noqa: E402
from calibra.coreset.prune import STRATEGIES, choose  # noqa: E402

OPTIONS = {"rlds_bridge_v2_octo_debug": {"fps": 5}}
HIDDEN = 64


def episodes_of(ds) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    rows = ds.sql("SELECT episode_index, list(state ORDER BY frame_index) AS s, list(action ORDER BY frame_index) AS a "
                  "FROM steps GROUP BY episode_index").to_dicts()
    out = {}
    for r in rows:
        if r["s"] and r["s"][0] is not None:
            s, a = np.array(r["s"], dtype=np.float64), np.array(r["a"], dtype=np.float64)
            if s.ndim == 2 and a.ndim == 2 and np.isfinite(s).all() and np.isfinite(a).all():
                out[r["episode_index"]] = (s, a)
    return out


class MLP:
    def __init__(self, n_in: int, n_out: int, rng: np.random.Generator):
        sizes = [n_in, HIDDEN, HIDDEN, n_out]
        self.w = [rng.normal(0, np.sqrt(2.0 / a), (a, b)) for a, b in zip(sizes, sizes[1:], strict=False)]
        self.b = [np.zeros(b) for b in sizes[1:]]
        self.m = [np.zeros_like(p) for p in self.w + self.b]
        self.v = [np.zeros_like(p) for p in self.w + self.b]
        self.t = 0

    def forward(self, x):
        hs = [x]
        for i, (w, b) in enumerate(zip(self.w, self.b, strict=True)):
            x = x @ w + b
            if i < len(self.w) - 1:
                x = np.maximum(x, 0)
            hs.append(x)
        return x, hs

    def step(self, x, y, lr=1e-3):
        pred, hs = self.forward(x)
        grad = 2 * (pred - y) / len(x)
        gw, gb = [], []
        for i in reversed(range(len(self.w))):
            gw.insert(0, hs[i].T @ grad)
            gb.insert(0, grad.sum(axis=0))
            if i:
                grad = (grad @ self.w[i].T) * (hs[i] > 0)
        self.t += 1
        for j, (p, g) in enumerate(zip(self.w + self.b, gw + gb, strict=True)):
            self.m[j] = 0.9 * self.m[j] + 0.1 * g
            self.v[j] = 0.999 * self.v[j] + 0.001 * g * g
            p -= lr * (self.m[j] / (1 - 0.9 ** self.t)) / (np.sqrt(self.v[j] / (1 - 0.999 ** self.t)) + 1e-8)


def bc_mse(train, test, steps: int, rng) -> float:
    s = np.concatenate([e[0] for e in train])
    a = np.concatenate([e[1] for e in train])
    s_mu, s_sd = s.mean(0), np.where(s.std(0) > 0, s.std(0), 1.0)
    a_mu, a_sd = a.mean(0), np.where(a.std(0) > 0, a.std(0), 1.0)
    model = MLP(s.shape[1], a.shape[1], rng)
    xs, ys = (s - s_mu) / s_sd, (a - a_mu) / a_sd
    for _ in range(steps):
        idx = rng.integers(0, len(xs), size=min(256, len(xs)))
        model.step(xs[idx], ys[idx])
    ts = np.concatenate([e[0] for e in test])
    ta = np.concatenate([e[1] for e in test])
    pred, _ = model.forward((ts - s_mu) / s_sd)
    return float(np.mean((pred - (ta - a_mu) / a_sd) ** 2))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "data")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--keeps", type=float, nargs="+", default=[0.1, 0.3, 0.5])
    parser.add_argument("--steps", type=int, default=1500, help="gradient steps per training")
    parser.add_argument("--min-episodes", type=int, default=25)
    parser.add_argument("--strategies", nargs="+", default=list(STRATEGIES))
    parser.add_argument("--workspace", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()

    started = time.perf_counter()
    results = {}
    for folder in sorted(p for p in args.data.iterdir() if p.is_dir()) if args.data.is_dir() else []:
        try:
            ds = calibra.open(folder, workspace=args.workspace, source_options=OPTIONS.get(folder.name))
        except Exception as exc:  # a dataset calibra cannot land is reported, not fatal
            results[folder.name] = {"skipped": f"{type(exc).__name__}: {exc}"}
            continue
        with ds:
            data = episodes_of(ds)
            if len(data) < args.min_episodes:
                results[folder.name] = {"skipped": f"{len(data)} episodes with state and action"}
                continue
            ids = np.array(sorted(data))
            runs = {"full": {}, **{s: {} for s in args.strategies}}
            for seed in range(args.seeds):
                rng = np.random.default_rng(seed)
                test_ids = set(rng.choice(ids, size=max(1, len(ids) // 5), replace=False).tolist())
                pool = [int(e) for e in ids if e not in test_ids]
                test = [data[e] for e in sorted(test_ids)]
                runs["full"].setdefault("1.0", []).append(
                    bc_mse([data[e] for e in pool], test, args.steps, np.random.default_rng(1000 + seed)))
                for strategy in args.strategies:
                    for keep in args.keeps:
                        chosen = choose(ds._cat, keep=keep, strategy=strategy, seed=seed, candidates=pool)
                        kept = chosen["keep_episode_ids"] or pool[:1]
                        mse = bc_mse([data[e] for e in kept], test, args.steps, np.random.default_rng(1000 + seed))
                        runs[strategy].setdefault(str(keep), []).append(mse)
            results[folder.name] = {"episodes": len(ids), "runs": runs}
        print(f"{folder.name}: done ({time.perf_counter() - started:.0f} s)", file=sys.stderr)
    report = {"machine": machine(), "params": params(args),
              "model": f"MLP state->action, 2x{HIDDEN} ReLU, Adam 1e-3, batch 256, numpy",
              "seconds": time.perf_counter() - started, "datasets": results}
    emit(report, args.out)


if __name__ == "__main__":
    main()
