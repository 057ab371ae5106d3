"""Calibra's metric definitions for notebooks and scripts: the same definitions the audit runs.

Every metric is one file in macros/ (SQL, or Python with the ``@metric`` decorator); nothing
here copies one. ``compute`` runs any metric on one episode's arrays through its own definition
(a SQL macro on a one-episode DuckDB table, a Python metric on a one-episode Frames), and the
``compute_*`` helpers a Python metric's file defines are found by scanning and exposed here:

    from calibra.metrics import compute, compute_ldlj, velocity
    compute("jitter_cv", timestamps=t)
    v, t = velocity(actions, timestamps)
    compute_ldlj(v, timestamps=t)
"""

from calibra.metrics.kinematics import speed, velocity
from calibra.metrics.single import compute

__all__ = ["compute", "speed", "velocity"]  # and every compute_* of public_names(), found on use


def _helpers() -> dict:
    """Every public ``compute_*`` function of the shipped Python metrics, by name."""
    from calibra.engine import macros

    found = {}
    for m in macros.scan(macros.shipped()).values():
        module = macros.module_of(m)
        for name, value in (vars(module) if module else {}).items():
            if name.startswith("compute_") and callable(value):
                found[name] = value
    return found


def __getattr__(name: str):
    if name.startswith("compute_"):
        helpers = _helpers()
        if name in helpers:
            return helpers[name]
    raise AttributeError(f"module 'calibra.metrics' has no attribute '{name}'")


def __dir__() -> list[str]:
    return sorted([*globals(), *_helpers()])


def public_names() -> list[str]:
    """What this module offers: compute, velocity, speed and every metric's compute_* helper."""
    return sorted(["compute", "speed", "velocity", *_helpers()])
