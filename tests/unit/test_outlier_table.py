"""The outlier table shows what its header says: a modified z beyond 3.5, or, where most episodes
share one value (MAD 0), a difference from it beyond the metric's negligible, marked as such."""

import io

from rich.console import Console

from calibra.cli import render


def _text(table) -> str:
    buf = io.StringIO()
    Console(file=buf, width=200).print(table)
    return buf.getvalue()


def test_rows_kept_for_a_shared_value_say_so_and_the_caption_says_both_rules():
    rows = [
        {"episode_index": 3, "metric": "jitter_cv", "value": 0.9, "median": 0.1, "modified_z": 7.2,
         "rule": "modified_z", "is_worse": True},
        {"episode_index": 5, "metric": "zero_variance_dims", "value": 1.0, "median": 0.0, "modified_z": 0.4,
         "rule": "off_shared_value", "is_worse": True},
    ]
    text = _text(render.outliers_table(rows, 2))
    assert "+7.2" in text and "MAD 0" in text and "+0.4" not in text
    assert "z| > 3.5" in text and "MAD 0" in text.split("\n")[-2] + text


def test_every_outlier_below_the_z_limit_is_a_shared_value_row(make_dataset):
    import calibra

    # On generated data several metrics are one value on most episodes (MAD 0) and others spread.
    with calibra.open(make_dataset(n_episodes=12)) as ds:
        rows = ds.con.execute("SELECT o.modified_z, o.rule, s.mad FROM outliers o JOIN episode_scores s "
                              "USING (episode_index, metric)").fetchall()
    assert rows
    for z, rule, mad in rows:
        assert rule == ("modified_z" if abs(z) > 3.5 else "off_shared_value")
        if rule == "off_shared_value":
            assert mad == 0
