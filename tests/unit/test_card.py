"""calibra card: the Markdown card, written to a file or pushed into a Hub README (a fake Hub)."""

import json

import pytest
from typer.testing import CliRunner

from calibra.cli.main import app
from calibra.reports.card import END, START, replace_card
from tests.fake_hub import FakeHub


@pytest.fixture
def online(monkeypatch, tmp_path):
    """A process started online, talking to the fake Hub (huggingface-hub reads HF_HUB_OFFLINE at import)."""
    import huggingface_hub.constants

    def connect(hub):
        monkeypatch.setenv("HF_HUB_OFFLINE", "0")
        monkeypatch.setenv("HF_ENDPOINT", hub.url)
        monkeypatch.setenv("HF_TOKEN", "hf_fake_token_for_tests")
        monkeypatch.setenv("HF_HOME", str(tmp_path / "hf_home"))
        monkeypatch.setattr(huggingface_hub.constants, "HF_HUB_OFFLINE", False)

    return connect


def test_card_holds_badge_score_and_a_status_per_metric(make_dataset, tmp_path):
    root = make_dataset(n_episodes=8)
    out = tmp_path / "card.md"
    result = CliRunner().invoke(app, ["card", str(root), "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    text = out.read_text()
    assert text.startswith(START) and text.rstrip().endswith(END)
    assert "https://img.shields.io/badge/calibra-" in text and "calibra%20score-" in text
    assert f"**{data['verdict']}**" in text and f"{data['score']:.0f}/100" in text
    for metric in ("jerk_spike_rate", "dropout_rate", "ldlj", "nan_count"):
        assert f"| `{metric}` |" in text
    stdout = CliRunner().invoke(app, ["card", str(root)]).stdout
    assert stdout.strip() == text.strip()


def test_replace_card_keeps_the_rest_of_the_readme():
    card = f"{START}\nnew card\n{END}\n"
    readme = f"---\nlicense: mit\n---\n# My data\n\n{START}\nold card\n{END}\n\nMore text.\n"
    replaced = replace_card(readme, card)
    assert "old card" not in replaced and "new card" in replaced
    assert replaced.startswith("---\nlicense: mit\n---\n# My data") and replaced.endswith("More text.\n")
    assert replace_card("", card) == card
    assert replace_card("# Title\n", card) == f"# Title\n\n{card}"


def test_push_updates_the_hub_readme_through_huggingface_hub(make_dataset, online):
    root = make_dataset(n_episodes=6)
    (root / "README.md").write_text("# Lab dataset\n\nRecorded in 2026.\n")
    with FakeHub({"lab/arm": root}) as hub:
        online(hub)
        first = CliRunner().invoke(app, ["card", "lab/arm", "--push", "--json"])
        assert first.exit_code == 0, first.output
        second = CliRunner().invoke(app, ["card", "lab/arm", "--push", "--json"])
        assert second.exit_code == 0, second.output
    assert [c["repo"] for c in hub.commits] == ["lab/arm", "lab/arm"]
    assert hub.commits[0]["authorization"] == "Bearer hf_fake_token_for_tests"
    readme = hub.commits[-1]["files"]["README.md"].decode()
    assert readme.startswith("# Lab dataset\n\nRecorded in 2026.\n")
    assert readme.count(START) == 1 and readme.count(END) == 1  # the second push replaced the first card
    assert "Calibra quality card" in hub.commits[0]["summary"]
    assert json.loads(second.stdout)["repo_id"] == "lab/arm"


def test_push_needs_a_hub_dataset(make_dataset):
    root = make_dataset(n_episodes=4)
    result = CliRunner().invoke(app, ["card", str(root), "--push"])
    assert result.exit_code == 3 and "--repo-id" in result.stderr


@pytest.mark.parametrize("repo_id, env, words", [
    ("not a repo!", {"HF_TOKEN": "hf_x", "HF_HUB_OFFLINE": "0"}, ["not a Hub repo id"]),
    ("lab/arm", {"HF_HUB_OFFLINE": "0"}, ["token", "HF_TOKEN", "hf auth login"]),
    ("lab/arm", {"HF_TOKEN": "hf_x", "HF_HUB_OFFLINE": "1"}, ["HF_HUB_OFFLINE"]),
])
def test_a_push_that_cannot_happen_is_refused_before_any_work(make_dataset, monkeypatch, tmp_path, home,
                                                              repo_id, env, words):
    monkeypatch.delenv("HF_TOKEN", raising=False)
    monkeypatch.setenv("HF_HOME", str(tmp_path / "no_login"))  # no saved token either
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    root = make_dataset(n_episodes=4)
    result = CliRunner().invoke(app, ["card", str(root), "--push", "--repo-id", repo_id])
    assert result.exit_code == 3, result.output
    for word in words:
        assert word in result.stderr
    assert not (home / "datasets").exists()  # nothing was landed or computed
