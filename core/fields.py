# SPDX-License-Identifier: GPL-3.0-or-later
"""Fields of a JSON input checked one by one: each returns the value or raises one ResectionError that
names the field (``what``) and shows the bad value briefly. Shared by every JSON contract of the core.
"""

import math
import numbers

from .errors import ResectionError


def shown(value, limit=60):
    """A short repr for messages: a huge or deeply nested value is cut, never expanded."""
    try:
        text = repr(value)
    except (RecursionError, ValueError):  # ValueError: an int too long to print
        text = f"a {type(value).__name__}"
    return text if len(text) <= limit else text[: limit - 5] + " ...)"


def as_number(value, what):
    if type(value) is float and math.isfinite(value):  # the common case, fast for a million points
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ResectionError(f"{what} must be a number, got {shown(value)}")
    try:
        x = float(value)
    except OverflowError:  # an integer with hundreds of digits
        raise ResectionError(f"{what} is too large: beyond double precision (about 1.8e308)") from None
    if not math.isfinite(x):
        raise ResectionError(f"{what} must be a finite number, got {shown(value)}")
    return x


def as_flag(value, what):
    if not isinstance(value, bool):
        raise ResectionError(f"{what} must be true or false, got {shown(value)}")
    return value


def as_vector(value, length, what):
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise ResectionError(f"{what} must be a list of {length} numbers, got {shown(value)}")
    return [as_number(v, what) for v in value]


def as_mapping(value, what, keys):
    if not isinstance(value, dict):
        raise ResectionError(f"{what} must be an object, got {shown(value)}")
    # Keys of mixed types (a Python caller's): strings in their order, then the others by their text.
    unknown = sorted(set(value) - keys, key=lambda k: (not isinstance(k, str), str(k)))
    if unknown:
        raise ResectionError(
            f"{what} has unknown key(s) {', '.join(shown(k, 40) for k in unknown[:5])}; known keys are "
            f"{', '.join(sorted(keys))}"
        )
    return value


def required(data, key, what):
    if key not in data:
        raise ResectionError(f"{what} is missing the required field {key!r}")
    return data[key]
