"""Cheap pickling for the frozen, slotted value classes that cross the server -> worker pipe.

A slotted dataclass pickles through dataclasses' Python ``__getstate__`` / ``__setstate__``
(``fields()`` and a getattr or setattr per field, per object), and a plan job holds dozens of
them (every pose and shape of its world): ~70 us to pickle an MBM job, as much to load it.
Reducing to the constructor's arguments, read by one C ``attrgetter``, pickles in C.
"""

from __future__ import annotations

import dataclasses
from operator import attrgetter
from typing import Any, TypeVar

T = TypeVar("T")


def by_constructor(cls: type[T]) -> type[T]:
    """Class decorator, written above ``@dataclass`` (it needs the final, slotted class):
    instances pickle as ``cls(*fields)``."""
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    if any(not f.init or f.kw_only for f in fields):
        raise TypeError(f"{cls.__name__}: every field must be a positional __init__ argument")
    names = tuple(f.name for f in fields)
    read = attrgetter(*names)
    one = len(names) == 1

    def __reduce__(self: Any) -> tuple[Any, tuple[Any, ...]]:  # noqa: N807 (pickle's name)
        values = read(self)
        return cls, (values,) if one else values

    cls.__reduce__ = __reduce__  # type: ignore[method-assign,assignment]
    return cls
