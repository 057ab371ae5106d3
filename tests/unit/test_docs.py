"""Generated documentation stays in step with what it documents (like `cog --check`)."""

from pathlib import Path

from calibra.engine import macros

ROOT = Path(__file__).resolve().parents[2]


def test_metrics_doc_is_generated_from_the_macro_headers():
    assert (ROOT / "docs" / "metrics.md").read_text() == macros.markdown(), \
        "docs/metrics.md is stale: run `python -m calibra.engine.macros > docs/metrics.md`"


def test_every_metric_module_function_is_documented():
    from calibra import metrics

    for name in metrics.public_names():
        assert (getattr(metrics, name).__doc__ or "").strip(), f"calibra.metrics.{name} has no docstring"


def test_the_scheduled_audits_page_is_generated_from_the_code():
    from calibra.project import docs

    assert (ROOT / "docs" / "scheduled-audits.md").read_text() == docs.markdown(), \
        "docs/scheduled-audits.md is stale: run `python -m calibra.project.docs > docs/scheduled-audits.md`"
