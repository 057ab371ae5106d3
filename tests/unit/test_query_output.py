"""query --format table where the width is unknown (a pipe, a file): every column at full width,
headers and values, not 27 columns squeezed into 80 characters."""

from typer.testing import CliRunner

from calibra.cli.main import app


def test_a_wide_table_piped_keeps_every_header_and_value(make_dataset, tmp_path):
    root = make_dataset(n_episodes=3)
    sql = "SELECT * FROM episode_metrics ORDER BY episode_index"
    piped = CliRunner().invoke(app, ["query", str(root), sql])
    assert piped.exit_code == 0, piped.output
    header = piped.stdout.splitlines()[1]
    for column in ("episode_index", "clipping_fraction", "jerk_spike_rate", "grasp_events"):
        assert f" {column} " in header
    out = tmp_path / "table.txt"
    assert CliRunner().invoke(app, ["query", str(root), sql, "--out", str(out)]).exit_code == 0
    assert out.read_text() == piped.stdout
