"""The adapter registry: a registered adapter is asked before the built-in ones (the plugin hook)."""

from types import SimpleNamespace

from calibra.adapters import registry


def test_a_registered_adapter_is_picked_for_the_sources_it_detects(tmp_path, monkeypatch):
    monkeypatch.setattr(registry, "ADAPTERS", list(registry.ADAPTERS))
    source = tmp_path / "bag.custom"
    source.write_text("x")
    custom = SimpleNamespace(NAME="custom", detect=lambda p: p.suffix == ".custom",
                             fingerprint=lambda p: "f", land=None)
    registry.register_adapter(custom)
    assert registry.resolve(str(source)).adapter is custom
    assert registry.ADAPTERS[0] is custom and registry.ADAPTERS.count(custom) == 1
    registry.register_adapter(custom)
    assert registry.ADAPTERS.count(custom) == 1
