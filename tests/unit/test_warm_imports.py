"""A command whose metrics are materialised answers from DuckDB: it imports neither numpy nor
pyarrow (together about a third of a warm audit's time). Checked in a process of its own."""

import json
import subprocess
import sys

PROBE = """
import json, sys
from calibra.cli.entry import run
sys.argv = ["calibra", *sys.argv[1:]]
try:
    run()
except SystemExit:
    pass
print(json.dumps(sorted(m for m in ("numpy", "pyarrow", "polars", "scipy") if m in sys.modules)), file=sys.stderr)
"""


def test_warm_reports_import_no_array_library(make_dataset):
    root = make_dataset(n_episodes=4)
    run = lambda *args: subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True)  # noqa: E731
    cold = run("audit", str(root), "--json")
    assert "numpy" in json.loads(cold.stderr.splitlines()[-1])  # the first audit computes the metrics
    for command in ("audit", "score", "certify", "predict"):
        warm = run(command, str(root), "--json")
        assert json.loads(warm.stdout), command  # a real report
        assert json.loads(warm.stderr.splitlines()[-1]) == [], command
