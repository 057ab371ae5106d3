"""A command whose metrics are materialised answers from DuckDB: it imports neither numpy nor
pyarrow (together about a third of a warm audit's time). Checked in a process of its own."""

import json
import subprocess
import sys

import pytest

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


@pytest.mark.parametrize("command", ["audit", "score", "certify", "predict"])
def test_a_warm_report_imports_no_array_library(make_dataset, command):
    root = make_dataset(n_episodes=4)
    run = lambda *args: subprocess.run([sys.executable, "-c", PROBE, *args], capture_output=True, text=True)  # noqa: E731
    cold = run("audit", str(root), "--json")
    assert "numpy" in json.loads(cold.stderr.splitlines()[-1])  # the first audit computes the metrics
    warm = run(command, str(root), "--json")
    assert json.loads(warm.stdout)  # a real report
    assert json.loads(warm.stderr.splitlines()[-1]) == []
