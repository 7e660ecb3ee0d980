"""The optional compiled build of the event-level path, and the way back to the sources.

`COLEARN_MYPYC=1 python setup.py build_ext --inplace` compiles the modules in `MODULES` with
mypyc into extension modules next to their sources (setup.py); Python's import system prefers
an extension module over a source file of the same name, so they shadow the .py files. The
sources stay the reference: the compiled modules must give the same numbers (tests/
test_compiled.py, bench/golden.py), and they are set aside, all of them, when

- COLEARN_PURE=1 is in the environment (the reference run of the identity test, the pure side
  of bench/simulate.py --both), or
- any of their sources is not the one that was compiled (an edited or checked-out source with a
  stale build: the compiled modules call each other directly, so one stale module cannot be set
  aside alone).

Everything here is the standard library: it runs as the package is imported, so what only a
built tree needs (hashlib, json, importlib.util) is imported when one is there (`importlib.abc`
alone cost `colearn --help` some 12 ms: it pulls in importlib.resources and tempfile).
"""

from __future__ import annotations

import importlib.machinery  # loaded by the interpreter itself: free
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType

PACKAGE_DIR = Path(__file__).resolve().parent
#: next to the compiled modules: the sha256 of each one's source as it was compiled (setup.py)
MANIFEST = "_mypyc_sources.json"

#: the modules mypyc compiles (paths under colearn_cli/, without .py): the event-level path of
#: `colearn simulate` (the episode loop, the learner, the signals, the outcome, the draws, the
#: humans and the event world)
MODULES: tuple[str, ...] = (
    "core/agent",
    "core/draws",
    "core/episode",
    "core/hand",
    "core/human_model",
    "core/human_profiles",
    "core/humans",
    "core/outcome",
    "core/signals",
    "core/spaces",
    "core/stepper",
    "store/rows",
    "worlds/event_hand",
    "worlds/event_human",
    "worlds/event_state",
    "worlds/events",
)

#: C extensions built beside them (paths under colearn_cli/, without .c), used only where the
#: compiled build runs: core/_streams, the single numpy draws of core/draws.py's `stream`;
#: core/_records, the frozen records' constructor (core/records.py's fast_init)
C_MODULES: tuple[str, ...] = ("core/_records", "core/_streams")


def dotted(module: str) -> str:
    return "colearn_cli." + module.replace("/", ".")


def built(package_dir: Path = PACKAGE_DIR) -> dict[str, Path]:
    """Compiled module (as in MODULES) -> its extension file, for those built next to a source."""
    out = {}
    for module in MODULES:
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            ext = package_dir / f"{module}{suffix}"
            if ext.is_file():
                out[module] = ext
                break
    return out


def digest(source: Path) -> str:
    import hashlib

    return hashlib.sha256(source.read_bytes()).hexdigest()


def record(package_dir: Path, source_dir: Path = PACKAGE_DIR) -> None:
    """After a build: the sha256 of every compiled module's source, as it was compiled."""
    import json

    sources = {m: digest(source_dir / f"{m}.py") for m in MODULES}
    sources.update(
        {
            f"{m}.c": digest(source_dir / f"{m}.c")
            for m in C_MODULES
            if (source_dir / f"{m}.c").is_file()
        }
    )
    (package_dir / MANIFEST).write_text(json.dumps(sources, indent=1, sort_keys=True) + "\n")


def stale(package_dir: Path = PACKAGE_DIR) -> list[str]:
    """The built modules whose source is not the one that was compiled (all, without a record)."""
    import json

    modules = list(built(package_dir))
    try:
        compiled_from = json.loads((package_dir / MANIFEST).read_text())
    except (OSError, ValueError):
        return modules
    old = [m for m in modules if compiled_from.get(m) != digest(package_dir / f"{m}.py")]
    for m in C_MODULES:  # a C extension built from another source sets the build aside too
        c_source = package_dir / f"{m}.c"
        if modules and c_source.is_file() and _extension(package_dir, m) is not None:
            if compiled_from.get(f"{m}.c") != digest(c_source):
                old.append(m)
    return old


def _extension(package_dir: Path, module: str) -> Path | None:
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        ext = package_dir / f"{module}{suffix}"
        if ext.is_file():
            return ext
    return None


def loaded() -> list[str]:
    """The compiled modules this process runs compiled (imported from an extension file)."""
    return [
        name
        for name in map(dotted, MODULES)
        if isinstance(
            getattr(sys.modules.get(name), "__loader__", None),
            importlib.machinery.ExtensionFileLoader,
        )
    ]


def variant() -> str:
    """'compiled' when the compiled modules this process imported run compiled, else 'pure'."""
    return "compiled" if loaded() else "pure"


def in_use() -> bool:
    """Whether this process runs the compiled build: it is there, and `choose()` did not set
    it aside (COLEARN_PURE=1, a stale build)."""
    return bool(built()) and not any(isinstance(f, SourceFinder) for f in sys.meta_path)


class SourceFinder:
    """Finds the compiled modules' sources ahead of their extension files (a meta path finder:
    `find_spec` is all the import system asks of one)."""

    names = frozenset(map(dotted, MODULES))

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in self.names or path is None:
            return None
        leaf = fullname.rpartition(".")[2]
        for folder in path:
            source = Path(folder) / f"{leaf}.py"
            if source.is_file():
                import importlib.util

                return importlib.util.spec_from_file_location(fullname, source)
        return None


def use_sources() -> None:
    """From now on this process imports the compiled modules from their sources."""
    if any(name in sys.modules for name in SourceFinder.names):
        raise RuntimeError("use_sources() after a compiled module was imported")
    if not any(isinstance(f, SourceFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, SourceFinder())


def choose() -> None:
    """At the package's import: set the compiled modules aside when asked to, or when stale."""
    if not built():
        return
    if os.environ.get("COLEARN_PURE") == "1":
        use_sources()
        return
    old = stale()
    if old:
        use_sources()
        print(
            f"colearn: note: compiled modules built from other sources ({', '.join(map(dotted, old))}): "
            "running the sources; rebuild: COLEARN_MYPYC=1 python setup.py build_ext --inplace",
            file=sys.stderr,
        )
