"""An option left out costs no pydantic: Typer's coercion of an absent value, without the adapter.

Typer (0.2x) converts every non-flag parameter's value through a pydantic TypeAdapter it
builds on first use, and it builds it even when the value is absent (None), although its
coercion then returns None (or an empty tuple for a parameter taking many values) whatever
the adapter would say. Building it imports pydantic, about 80 ms of CPU, so a command run
with its defaults (`colearn participant list`) paid for a library it never used. Here a
parameter whose value is absent, and whose adapter does not exist yet, gets exactly that
result without the adapter; every given value still goes through Typer's own coercion.

On a Typer without these internals (older or newer) nothing is changed: the import audit in
tests/cli/test_main.py then shows pydantic back in `participant list`.
"""

from __future__ import annotations

from typing import Any

_INSTALLED = "_colearn_absent_values"


class _AbsentValue:
    """What Typer's RuntimeParam.coerce returns for None, in place of the runtime param."""

    @staticmethod
    def coerce(value: Any, param: Any, ctx: Any) -> Any:
        assert value is None
        return () if (param.multiple or param.nargs == -1) else None


def install() -> bool:
    """Patch Typer's parameter class once; False where its internals are not the known ones."""
    try:
        from typer.core import _TyperParameter  # type: ignore[attr-defined]
    except ImportError:
        return False
    original = getattr(_TyperParameter, "process_value", None)
    if original is None or "get_runtime_param" not in vars(_TyperParameter):
        return False
    if getattr(original, _INSTALLED, False):
        return True

    def process_value(self: Any, ctx: Any, value: Any) -> Any:
        if value is not None or getattr(self, "_runtime_param", None) is not None:
            return original(self, ctx, value)
        self._runtime_param = _AbsentValue
        try:
            return original(self, ctx, value)
        finally:
            self._runtime_param = None  # a later call with a value builds the real one

    setattr(process_value, _INSTALLED, True)
    _TyperParameter.process_value = process_value  # type: ignore[method-assign]
    return True
