"""A faster constructor for the frozen records an episode builds thousands of times.

A frozen dataclass sets each field in `__init__` through `object.__setattr__`, looked up and
called per field; for the records of the hot path (a world's Signals at every event, a Step per
decision) that is most of their cost. `fast_init` replaces the generated `__init__` of a frozen,
slotted dataclass by one that stores each field through its slot descriptor directly. The
record stays what it was: frozen (assignment raises FrozenInstanceError), the same fields,
defaults, default factories, equality, hash, repr and `dataclasses.replace`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

T = TypeVar("T")


def fast_init(cls: type[T]) -> type[T]:
    """Give a frozen, slotted dataclass an `__init__` that sets its slots directly."""
    params = getattr(cls, "__dataclass_params__", None)
    if params is None or not params.frozen or "__slots__" not in cls.__dict__:
        raise TypeError(f"fast_init needs a frozen dataclass with slots, not {cls.__name__}")
    if hasattr(cls, "__post_init__"):
        raise TypeError(f"fast_init does not run __post_init__ ({cls.__name__} has one)")
    ns: dict[str, Any] = {"_MISSING": dataclasses.MISSING}
    args, body = [], []
    for k, f in enumerate(dataclasses.fields(cls)):  # type: ignore[arg-type]
        if f.kw_only:
            raise TypeError(f"fast_init does not handle keyword-only fields ({f.name})")
        ns[f"_set{k}"] = getattr(cls, f.name).__set__
        if f.default is not dataclasses.MISSING:
            ns[f"_default{k}"] = f.default
            value = f.name if f.init else f"_default{k}"
            if f.init:
                args.append(f"{f.name}=_default{k}")
        elif f.default_factory is not dataclasses.MISSING:
            ns[f"_factory{k}"] = f.default_factory
            if f.init:
                args.append(f"{f.name}=_MISSING")
                value = f"_factory{k}() if {f.name} is _MISSING else {f.name}"
            else:
                value = f"_factory{k}()"
        else:
            if not f.init:
                raise TypeError(f"field {f.name} has init=False and no default")
            args.append(f.name)
            value = f.name
        body.append(f"    _set{k}(self, {value})")
    src = f"def __init__(self, {', '.join(args)}) -> None:\n" + "\n".join(body or ["    pass"])
    exec(src, ns)  # the way dataclasses itself builds __init__
    init = ns["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__module__ = cls.__module__
    init.__doc__ = cls.__init__.__doc__
    cls.__init__ = init  # type: ignore[method-assign]
    return cls
