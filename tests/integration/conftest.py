"""Integration tests share one workspace per test run: each real dataset in ../shared/data is
landed and materialised once, then every test that opens it reuses that (as a user's second
command would). Tests that write (corrupted copies, exports) write to their own tmp_path."""

import pytest


@pytest.fixture(scope="session")
def real_home(tmp_path_factory):
    return tmp_path_factory.mktemp("calibra_home_real")


@pytest.fixture(autouse=True)
def _shared_real_workspace(_private_workspace, real_home, monkeypatch):
    monkeypatch.setenv("CALIBRA_HOME", str(real_home))
    yield
