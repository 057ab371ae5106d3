"""A bounded load test of `calibra serve` on localhost: --clients concurrent clients send
--requests requests in all to a server started in its own process, over the real datasets
landed in a fresh workspace. Reports errors, throughput, and p50 / p95 / p99 latency per kind of
request, beside the same figures for the OpenAPI schema (a fixed document: the server's own
floor, measured in the same run). Every loop is bounded; the server binds 127.0.0.1 only.

    python experiments/bench_serve.py --data ../shared/data --clients 50 --requests 2000
"""

import argparse
import itertools
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine, params  # noqa: E402

DATASETS = ("lerobot_v30_so101_record_test", "lerobot_v21_so101_bimanual_cloth", "lerobot_v30_lingzu_bimanual_open50",
            "isaaclab_hdf5_indy7_reach/datasets/dataset.hdf5")
HOST = "127.0.0.1"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def _requests(names: list[str]) -> list[tuple[str, str, str, dict | None]]:
    """(kind, method, path, body): the mix a dashboard and scripts send."""
    out = [("datasets", "GET", "/api/v1/datasets", None), ("openapi", "GET", "/openapi.json", None)]
    for n in names:
        out += [("score", "GET", f"/api/v1/datasets/{n}/score", None),
                ("certify", "GET", f"/api/v1/datasets/{n}/certify", None),
                ("flags", "GET", f"/api/v1/datasets/{n}/flags", None),
                ("metrics", "GET", f"/api/v1/datasets/{n}/metrics", None),
                ("trace", "GET", f"/api/v1/datasets/{n}/episodes/1/trace", None),
                ("sql", "POST", "/api/v1/sql", {"dataset": n, "sql": "SELECT episode_index, n_frames, jerk_spike_rate "
                                                                     "FROM episode_metrics ORDER BY jerk_spike_rate "
                                                                     "DESC LIMIT 10"})]
    return out


def _percentiles(values: list[float]) -> dict:
    if not values:
        return {}
    s = sorted(values)
    pick = lambda q: s[min(len(s) - 1, int(q * len(s)))]  # noqa: E731
    return {"n": len(s), "p50_ms": round(1000 * pick(0.50), 2), "p95_ms": round(1000 * pick(0.95), 2),
            "p99_ms": round(1000 * pick(0.99), 2), "max_ms": round(1000 * s[-1], 2)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "data")
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--requests", type=int, default=2000)
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    args = ap.parse_args()
    import httpx

    import calibra

    home = Path(tempfile.mkdtemp(prefix="calibra-bench-serve-"))
    server = None
    try:
        names = []
        for d in DATASETS:
            with calibra.open(str(args.data / d), workspace=home) as ds:
                names.append(ds.workspace.name)
        port = _free_port()
        log = open(home / "server.log", "w+")  # a file, not a pipe nobody reads: a full pipe would stall the server
        server = subprocess.Popen([sys.executable, "-m", "calibra", "serve", "--host", HOST, "--port", str(port),
                                   "--workspace", str(home)], stdout=log, stderr=log)
        base = f"http://{HOST}:{port}"
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(base + "/openapi.json", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        else:
            raise SystemExit("the server did not start within 60 s")
        mix = _requests(names)
        budget = itertools.count()  # shared: each client takes the next number until --requests are taken
        lock = threading.Lock()
        latencies: dict[str, list[float]] = {}
        errors: list[str] = []

        def client(offset: int) -> None:
            with httpx.Client(base_url=base, timeout=60) as http:
                for i in itertools.count(offset):
                    with lock:
                        if next(budget) >= args.requests:
                            return
                    kind, method, path, body = mix[i % len(mix)]
                    started = time.perf_counter()
                    try:
                        r = http.request(method, path, json=body)
                        ok = r.status_code == 200
                    except httpx.HTTPError as e:
                        ok, r = False, e
                    took = time.perf_counter() - started
                    with lock:
                        latencies.setdefault(kind, []).append(took)
                        if not ok:
                            errors.append(f"{kind}: {getattr(r, 'status_code', r)}")

        started = time.perf_counter()
        threads = [threading.Thread(target=client, args=(c,)) for c in range(args.clients)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall = time.perf_counter() - started
        every = [x for v in latencies.values() for x in v]
        log.flush()
        server_errors = [line for line in (home / "server.log").read_text().splitlines() if "Error" in line]
        report = {
            "server_error_lines": server_errors[:5],
            "params": params(args), "machine": machine(), "datasets": names,
            "requests": len(every), "errors": len(errors), "error_samples": errors[:5],
            "wall_s": round(wall, 2), "requests_per_s": round(len(every) / wall, 1),
            "latency": _percentiles(every),
            "by_kind": {k: _percentiles(v) for k, v in sorted(latencies.items())},
            "note": "openapi is a fixed document: the framework's own floor under this load, measured in the "
                    "same run; the first request of each report computes it, later ones are cached until the "
                    "dataset is landed again",
        }
    finally:
        if server is not None:
            server.terminate()
            server.wait(10)
        shutil.rmtree(home, ignore_errors=True)
    emit(report, args.out)


if __name__ == "__main__":
    main()
