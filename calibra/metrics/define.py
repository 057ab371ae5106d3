"""The decorator a Python metric carries: its header lives on the function that computes it.

    @metric(name="ldlj", version=1, analyzer="smoothness", unit="nats", better="higher",
            needs=("timestamp", "action"), description="...", citation="...", negligible=0.5)
    def ldlj(f: Frames) -> np.ndarray: ...

The function receives a :class:`calibra.metrics.frames.Frames` chunk (whole episodes, flat
arrays) and returns one value per episode, (E,), or one vector per episode, (E, k), for a
feature (``table="episode_features"``). The registry (``calibra.engine.macros``) finds these by
scanning ``macros/<analyzer>/*.py``: no list of metrics is kept anywhere else.
"""

from collections.abc import Callable
from dataclasses import dataclass

INPUTS = ("timestamp", "action", "state")
ATTRIBUTE = "__calibra_metric__"


@dataclass(frozen=True)
class MetricSpec:
    name: str
    version: int
    analyzer: str
    unit: str
    better: str  # lower | higher | none
    needs: tuple[str, ...]  # of INPUTS
    description: str
    citation: str = ""
    negligible: float = 0.0
    relative: bool = False  # reads the dataset's ranges: recomputed whenever the dataset changes
    table: str = "episode_metrics"  # episode_features for a vector per episode


def spec_of(header: dict) -> MetricSpec:
    """A header as given to ``@metric``, checked."""
    spec = MetricSpec(**{**header, "needs": tuple(header.get("needs", ()))})
    unknown = set(spec.needs) - set(INPUTS)
    if unknown:
        raise ValueError(f"metric {spec.name}: needs {sorted(unknown)}, not one of {INPUTS}")
    return spec


def metric(**header) -> Callable:
    """Mark ``function(frames) -> values per episode`` as the definition of one metric."""
    spec = spec_of(header)

    def mark(function: Callable) -> Callable:
        setattr(function, ATTRIBUTE, spec)
        return function

    return mark
