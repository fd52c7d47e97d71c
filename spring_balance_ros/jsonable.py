"""Results as JSON: what ``--json`` prints and ``summary.json`` holds."""

from __future__ import annotations

import math
from typing import Any, Mapping


def json_safe(value: Any) -> Any:
    """Return ``value`` with numpy types made plain and non-finite floats made ``None``.

    JSON has no NaN or infinity; ``None`` (``null``) stands where a value is undefined.
    """
    if isinstance(value, Mapping):
        return {str(key): json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(item) for item in value]
    if hasattr(value, 'tolist'):
        return json_safe(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
