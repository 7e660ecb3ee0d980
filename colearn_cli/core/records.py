"""A faster constructor for the frozen records an episode builds thousands of times.

A frozen dataclass sets each field in `__init__` through `object.__setattr__`, looked up and
called per field; for the records of the hot path (a world's Signals at every event, a Step per
decision) that is most of their cost. `fast_init` builds the record in `__new__` instead: a
plain slotted twin of the class (the same slots, so the same memory layout) is filled by
ordinary attribute stores, which the interpreter specialises to a direct slot write, and then
becomes the record by one `__class__` assignment. The record stays what it was: frozen
(assignment raises FrozenInstanceError), the same fields, defaults, default factories,
equality, hash, repr, `dataclasses.replace`, copy and pickle.

Where the optional compiled build runs (colearn_cli/compiled.py), `__new__` is the same
constructor in C instead (core/_records.c: the record allocated and its slots written, the
arguments bound as this `__new__` binds them), about a fifth of the cost; the sources
(COLEARN_PURE=1, a stale or no build) keep the generated Python one.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, TypeVar

T = TypeVar("T")


def fast_init(cls: type[T]) -> type[T]:
    """Give a frozen, slotted dataclass a `__new__` that fills its slots directly."""
    params = getattr(cls, "__dataclass_params__", None)
    if params is None or not params.frozen or "__slots__" not in cls.__dict__:
        raise TypeError(f"fast_init needs a frozen dataclass with slots, not {cls.__name__}")
    if hasattr(cls, "__post_init__"):
        raise TypeError(f"fast_init does not run __post_init__ ({cls.__name__} has one)")
    if cls.__bases__ != (object,):
        raise TypeError(f"fast_init takes a dataclass without base classes ({cls.__name__})")
    # the twin: nothing but the same slots, so an instance of one can become the other
    twin = type(f"_{cls.__name__}Fields", (), {"__slots__": cls.__dict__["__slots__"]})
    ns: dict[str, Any] = {"_MISSING": dataclasses.MISSING, "_twin": twin, "_new": object.__new__}
    args, body, init_names = [], [], []
    for k, f in enumerate(dataclasses.fields(cls)):  # type: ignore[arg-type]
        if f.kw_only:
            raise TypeError(f"fast_init does not handle keyword-only fields ({f.name})")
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
        if f.init:
            init_names.append(f.name)
        body.append(f"    self.{f.name} = {value}")
    src = (
        f"def __new__(cls, {', '.join(args)}):\n"
        "    self = _new(_twin)\n"
        + "\n".join(body)
        + "\n    self.__class__ = cls\n    return self\n"
    )
    exec(src, ns)  # the way dataclasses itself builds __init__
    new = ns["__new__"]
    new.__qualname__ = f"{cls.__qualname__}.__new__"
    new.__module__ = cls.__module__
    new.__doc__ = cls.__init__.__doc__
    compiled_new = _compiled_new()
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    if compiled_new is not None and all(f.init for f in fields):
        new = compiled_new(
            cls,
            tuple(f.name for f in fields),
            tuple(f.default for f in fields),
            tuple(
                None if f.default_factory is dataclasses.MISSING else f.default_factory
                for f in fields
            ),
            dataclasses.MISSING,
        )
    cls.__new__ = staticmethod(new)  # type: ignore[method-assign]
    # the fields are in place when __new__ returns: object's __init__ (which accepts the
    # arguments, since __new__ is overridden) leaves them as they are
    cls.__init__ = object.__init__  # type: ignore[method-assign]
    getters = [getattr(cls, name).__get__ for name in init_names]

    def __reduce__(self: Any) -> tuple[Any, tuple[Any, ...]]:
        # copy and pickle rebuild the record through __new__ with its fields
        return cls, tuple(g(self) for g in getters)

    cls.__reduce__ = __reduce__  # type: ignore[method-assign]
    return cls


def _compiled_new() -> Any:
    """core/_records.c's record_new where the compiled build runs, else None (decided once)."""
    global _record_new
    if _record_new is _UNDECIDED:
        _record_new = None
        from colearn_cli import compiled

        if compiled.in_use():
            try:
                from colearn_cli.core._records import record_new  # type: ignore[import-not-found]
            except ImportError:
                pass
            else:
                _record_new = record_new
    return _record_new


_UNDECIDED: Any = object()
_record_new: Any = _UNDECIDED


# `mypyc_attr` marks a class for mypyc when the optional compiled build compiles its module
# (colearn_cli/compiled.py): mypyc reads the decorator and never calls it; run from the source
# it changes nothing. A compiled module imports it from here, not from mypy_extensions, which
# only the test extra installs.
if TYPE_CHECKING:
    from mypy_extensions import mypyc_attr as mypyc_attr
else:
    try:
        from mypy_extensions import mypyc_attr
    except ImportError:  # a plain install: no mypy, so no compiled build either

        def mypyc_attr(*attrs, **kwattrs):
            return lambda cls: cls
