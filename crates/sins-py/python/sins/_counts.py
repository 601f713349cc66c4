"""The checks of a count the Python API takes (worker processes, sources shown), in the words of the
command line's flag for the same count: a ``TypeError`` for what is not an integer (a bool, a
float, a string), a :class:`sins.SinsError` for a value out of range."""

from __future__ import annotations

from typing import Any

from sins import _sins


def at_least_one(value: Any, name: str, why: str) -> int:
    """``value`` as an integer >= 1; below 1 the error says ``{name} = {value} {why}``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"{name} must be an integer, not {type(value).__name__} ({value!r})")
    if value < 1:
        raise _sins.SinsError(f"{name} = {value} {why}")
    return value
