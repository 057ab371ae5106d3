"""calibra audit --html-out: one self-contained page, rendered in headless Chromium."""

import re

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app
from tests.browser import chromium, needs_chromium, png_size


@pytest.fixture
def report(make_dataset, tmp_path):
    root = make_dataset(n_episodes=20, defects={"jerk_spikes": 0.15, "dropped_frames": 0.15, "near_duplicate": 0.1},
                        seed=11)
    out = tmp_path / "report.html"
    result = CliRunner().invoke(app, ["audit", str(root), "--html-out", str(out)])
    assert result.exit_code == 0, result.output
    return out


def test_the_page_is_self_contained_and_holds_every_part(report):
    html = report.read_text()
    external = re.findall(r"""(?:src|href)\s*=\s*["'](?!#)([^"']+)["']|url\((?!#)""", html)
    assert external == [], external  # no script, style, font or image fetched from anywhere
    for section in ("summary", "findings", "distributions", "strip", "traces", "metrics", "outliers"):
        assert f'id="{section}"' in html
    assert html.count('class="plot"') >= 20  # one distribution per metric
    assert 'class="plot trace"' in html and "<polyline" in html
    assert "near_duplicate" in html and "jerk_spike_rate" in html


@needs_chromium
def test_headless_chromium_renders_every_plot(report, tmp_path):
    dom = chromium("--dump-dom", report.as_uri(), tmp_path=tmp_path).stdout
    n_svg = report.read_text().count("<svg")
    rendered = re.search(r'data-rendered-plots="(\d+)"', dom)
    assert rendered, dom[:500]
    assert int(rendered.group(1)) == n_svg  # every plot has a real size once laid out
    assert "<title>rendered" in dom
    shot = tmp_path / "report.png"
    chromium(f"--screenshot={shot}", "--window-size=1100,2400", report.as_uri(), tmp_path=tmp_path)
    data = shot.read_bytes()
    assert png_size(data) == (1100, 2400)
    assert len(data) > 50_000  # a page of plots, not a blank one


def test_the_strip_shows_the_outliers_views_z_where_the_mad_is_zero(make_dataset):
    # 30 episodes, 20% with dropped frames: most episodes' dropout_rate is 0, so its MAD is 0 and
    # the outliers view scores with the mean absolute deviation; the strip must show that z.
    import calibra
    from calibra.reports.audit_html import strip

    root = make_dataset(n_episodes=30, defects={"dropped_frames": 0.2}, seed=3)
    with calibra.open(root) as ds:
        mad = ds.sql("SELECT mad FROM episode_scores WHERE metric = 'dropout_rate' LIMIT 1").item()
        flagged = ds.sql("SELECT episode_index, modified_z FROM outliers "
                         "WHERE metric = 'dropout_rate' AND is_worse").rows()
        cells = strip(ds._cat, [{"metric": m, "better": b} for m, b in
                                ds.sql("SELECT name, better FROM metrics_catalog").rows()])["cells"]
    assert mad == 0 and len(flagged) >= 3
    shown = {c["episodes"][0]: c["z"] for c in cells if c["metric"] == "dropout_rate"}
    for episode, z in flagged:
        assert z > 3.5 and shown[episode] == pytest.approx(z)
