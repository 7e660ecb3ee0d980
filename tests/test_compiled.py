"""The optional mypyc build (colearn_cli/compiled.py, setup.py): the compiled modules give the
same numbers as their sources, which stay the reference; COLEARN_PURE=1 and a stale build run
the sources."""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from colearn_cli import compiled

#: stamped with the machine's clock or the command line (bench/golden.py leaves them out; and
#: the time each migration was applied)
WALL = {"created_wall", "updated_wall", "at_wall", "command", "applied_at"}

VARIANT = (
    "import colearn_cli.compiled as c, colearn_cli.sweeps.simulate, colearn_cli.worlds.events;"
    "print(c.variant(), len(c.loaded()))"
)


def run(args: list[str], pure: bool) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "COLEARN_PURE": "1" if pure else "0"}
    return subprocess.run(args, capture_output=True, text=True, env=env, timeout=300)


def tables(path: Path) -> dict[str, list[tuple[object, ...]]]:
    """Every table's rows in rowid order, the wall-clock columns left out."""
    conn = sqlite3.connect(path)
    out = {}
    names = [r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")]
    for t in names:
        cols = [r[1] for r in conn.execute(f"PRAGMA table_info([{t}])") if r[1] not in WALL]
        out[t] = list(conn.execute(f"SELECT {', '.join(cols)} FROM [{t}] ORDER BY rowid"))
    conn.close()
    return out


def test_colearn_pure_runs_the_sources(tmp_path: Path):
    done = run([sys.executable, "-c", VARIANT], pure=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["pure", "0"]


def test_use_sources_finds_the_source_ahead_of_an_extension_file(tmp_path: Path):
    # a package whose module has a "compiled" twin that would fail to import: the finder must
    # take the source, and without it Python takes the extension file
    pkg = tmp_path / "colearn_cli" / "core"
    pkg.mkdir(parents=True)
    (pkg / "episode.py").write_text("WHERE = 'source'\n")
    ext = pkg / f"episode{compiled.importlib.machinery.EXTENSION_SUFFIXES[0]}"
    ext.write_bytes(b"not an extension module")
    spec = compiled.SourceFinder().find_spec("colearn_cli.core.episode", [str(pkg)])
    assert spec is not None and spec.origin == str(pkg / "episode.py")
    assert compiled.SourceFinder().find_spec("colearn_cli.core.protocol", [str(pkg)]) is None
    default = compiled.importlib.machinery.PathFinder.find_spec("episode", [str(pkg)])
    assert default is not None and default.origin == str(ext)


def test_a_build_from_other_sources_is_stale(tmp_path: Path):
    suffix = compiled.importlib.machinery.EXTENSION_SUFFIXES[0]
    (tmp_path / "core").mkdir()
    for module in compiled.MODULES:
        (tmp_path / f"{module}.py").parent.mkdir(exist_ok=True)
        (tmp_path / f"{module}.py").write_text(f"# {module}\n")
    for module in ("core/episode", "core/agent"):
        (tmp_path / f"{module}{suffix}").write_bytes(b"")
    assert set(compiled.built(tmp_path)) == {"core/episode", "core/agent"}
    assert compiled.stale(tmp_path) == ["core/agent", "core/episode"]  # no record: all of them
    compiled.record(tmp_path, tmp_path)
    assert compiled.stale(tmp_path) == []
    os.utime(tmp_path / "core/agent.py", (1, 1))  # a checkout's new time, the same text
    assert compiled.stale(tmp_path) == []
    (tmp_path / "core/agent.py").write_text("# edited after the build\n")
    assert compiled.stale(tmp_path) == ["core/agent"]


@pytest.fixture
def build() -> None:
    """A current compiled build, or a skip; with COLEARN_MYPYC=1 (CI after building), a failure."""
    if compiled.built() and not compiled.stale():
        return
    why = "no current compiled build (COLEARN_MYPYC=1 python setup.py build_ext --inplace)"
    if os.environ.get("COLEARN_MYPYC") == "1":
        pytest.fail(f"COLEARN_MYPYC=1 but {why}")
    pytest.skip(why)


@pytest.mark.usefixtures("build")
def test_the_build_runs_compiled_unless_told_otherwise():
    done = run([sys.executable, "-c", VARIANT], pure=False)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["compiled", str(len(compiled.MODULES))]


@pytest.mark.usefixtures("build")
@pytest.mark.parametrize("extra", [[], ["--set", "decomposition=false"]], ids=["thesis", "flat"])
def test_compiled_and_pure_write_the_same_tables(tmp_path: Path, extra: list[str]):
    colearn = str(Path(sys.executable).with_name("colearn"))
    got = {}
    for pure in (False, True):
        db = tmp_path / f"{pure}.db"
        args = [colearn, "simulate", "-n", "6", "--seed", "5", "--db", str(db), "-q", *extra]
        done = run(args, pure)
        assert done.returncode == 0, done.stderr
        got[pure] = tables(db)
    assert got[False].keys() == got[True].keys()
    assert sum(len(rows) for rows in got[True].values()) > 1_000  # steps, episodes, Q-tables
    for t in got[True]:
        assert got[False][t] == got[True][t], t


def test_a_c_extension_from_another_source_is_stale(tmp_path: Path):
    suffix = compiled.importlib.machinery.EXTENSION_SUFFIXES[0]
    for module in compiled.MODULES:
        (tmp_path / f"{module}.py").parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / f"{module}.py").write_text(f"# {module}\n")
        (tmp_path / f"{module}{suffix}").write_bytes(b"")
    (tmp_path / "core/_streams.c").write_text("/* as built */\n")
    (tmp_path / f"core/_streams{suffix}").write_bytes(b"")
    compiled.record(tmp_path, tmp_path)
    assert compiled.stale(tmp_path) == []
    (tmp_path / "core/_streams.c").write_text("/* edited after the build */\n")
    assert compiled.stale(tmp_path) == ["core/_streams"]


def _streams() -> object:
    """core/_streams.c's Stream type, or a skip (a failure in CI's compiled run)."""
    try:
        from colearn_cli.core._streams import Stream  # type: ignore[import-not-found]
    except ImportError:
        why = "core/_streams is not built (COLEARN_MYPYC=1 python setup.py build_ext --inplace)"
        if os.environ.get("COLEARN_MYPYC") == "1":
            pytest.fail(f"COLEARN_MYPYC=1 but {why}")
        pytest.skip(why)
    return Stream


def test_a_stream_draws_numpys_values_and_leaves_numpys_state():
    # numpy's Generator against a Stream over a twin generator, the kinds of draw mixed as an
    # episode mixes them (and integers, numpy's own, on the Stream's bit generator between)
    stream_type = _streams()
    for seed in range(5):
        ref, twin = np.random.default_rng(seed), np.random.default_rng(seed)
        s = stream_type(twin)
        pick = np.random.default_rng(100 + seed)
        for _ in range(4000):
            kind = int(pick.integers(5))
            if kind == 0:
                want, got = ref.standard_normal(), s.standard_normal()
            elif kind == 1:
                want, got = ref.random(), s.random()
            elif kind == 2:
                scale = float(pick.uniform(0.1, 5.0))
                want, got = ref.exponential(scale), s.exponential(scale)
            elif kind == 3:
                want, got = ref.integers(7), s.integers(7)  # the generator's own, delegated
            else:
                want, got = ref.integers(1 << 40), twin.integers(1 << 40)
            assert got == want and type(got) is type(want)
        assert twin.bit_generator.state == ref.bit_generator.state
    assert s.bit_generator is twin.bit_generator and s.generator is twin
    with pytest.raises(TypeError):
        s.exponential("one")


def test_the_compiled_world_draws_from_streams_and_the_sources_from_numpy():
    # draws.stream is the Stream exactly where core/draws runs compiled
    code = (
        "import numpy as np, colearn_cli.core.draws as d;"
        "print(type(d.stream(np.random.default_rng(0))).__name__)"
    )
    done = run([sys.executable, "-c", code], pure=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["Generator"]
    if compiled.built() and not compiled.stale():
        _streams()
        done = run([sys.executable, "-c", code], pure=False)
        assert done.returncode == 0, done.stderr
        assert done.stdout.split() == ["Stream"]


def _record_new() -> object:
    """core/_records.c's record_new, or a skip (a failure in CI's compiled run)."""
    try:
        from colearn_cli.core._records import record_new  # type: ignore[import-not-found]
    except ImportError:
        why = "core/_records is not built (COLEARN_MYPYC=1 python setup.py build_ext --inplace)"
        if os.environ.get("COLEARN_MYPYC") == "1":
            pytest.fail(f"COLEARN_MYPYC=1 but {why}")
        pytest.skip(why)
    return record_new


def _record_pair() -> tuple[type, type]:
    """The same frozen record twice: with the sources' __new__ and with the C one."""
    import dataclasses

    from colearn_cli.core import records

    def make() -> type:
        @dataclasses.dataclass(frozen=True, slots=True)
        class Rec:
            a: float
            b: str
            c: tuple[int, ...] = (1, 2)
            d: list[int] = dataclasses.field(default_factory=lambda: [7])

        return Rec

    saved = records._record_new
    try:
        records._record_new = None  # the sources' __new__
        py = records.fast_init(make())
        records._record_new = _record_new()
        c = records.fast_init(make())
    finally:
        records._record_new = saved
    return py, c


def test_the_c_record_constructor_binds_and_builds_as_the_sources_do():
    import copy
    import dataclasses

    py, c = _record_pair()
    assert type(c.__dict__["__new__"].__func__).__name__ == "RecordNew"
    assert type(py.__dict__["__new__"].__func__).__name__ == "function"
    calls = [((1.0, "x"), {}), ((2.0,), {"b": "y", "c": (3,)}), ((), {"a": 0, "b": ""})]
    calls += [((1.5, "z", (4,), [1]), {}), ((0.5,), {"d": [2], "b": "w"})]
    for args, kw in calls:
        p, k = py(*args, **kw), c(*args, **kw)
        assert type(k) is c and dataclasses.astuple(k) == dataclasses.astuple(p)
        assert repr(k) == repr(p) and k == c(*args, **kw)
    one, two = c(1.0, "x"), c(1.0, "x")
    assert one.d == [7] and one.d is not two.d and one.c is py(1.0, "x").c  # same default object
    with pytest.raises(dataclasses.FrozenInstanceError):
        one.a = 2.0  # type: ignore[misc]
    for again in (copy.copy(one), copy.deepcopy(one)):  # (a local class does not pickle)
        assert type(again) is c and again == one
    assert dataclasses.replace(one, b="q") == c(1.0, "q")
    for args, kw in [((1.0,), {}), ((1.0, "x"), {"e": 3}), ((1.0, "x"), {"a": 2.0})]:
        with pytest.raises(TypeError):
            py(*args, **kw)
        with pytest.raises(TypeError):
            c(*args, **kw)
    with pytest.raises(TypeError):
        c(1.0, "x", (1,), [1], 5)


def test_the_compiled_build_builds_the_hot_records_in_c_and_the_sources_in_python():
    code = (
        "from colearn_cli.core.signals import Signals;"
        "print(type(Signals.__dict__['__new__'].__func__).__name__)"
    )
    done = run([sys.executable, "-c", code], pure=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["function"]
    if compiled.built() and not compiled.stale():
        _record_new()
        done = run([sys.executable, "-c", code], pure=False)
        assert done.returncode == 0, done.stderr
        assert done.stdout.split() == ["RecordNew"]
