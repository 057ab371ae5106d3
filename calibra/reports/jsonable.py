"""Reports as strict JSON: NaN and infinities become null, anything else unknown its text."""

import json
import math


def finite(value):
    """``value`` with every non-finite float, however deep in dicts and lists, replaced by None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite(v) for v in value]
    return value


def to_json(data, indent: int | None = 2) -> str:
    """JSON text with NaN and infinities as null, as strict parsers require."""
    return json.dumps(finite(data), indent=indent, default=str, allow_nan=False)
