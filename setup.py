"""The optional compiled build; everything else is in pyproject.toml.

A plain `pip install -e .` builds nothing (pure Python, no compiler needed). With COLEARN_MYPYC=1
mypyc compiles the event-level path (colearn_cli/compiled.py's MODULES) into extension modules
that shadow their sources; it needs mypy (the test extra) and a C compiler:

    pip install -e ".[test]"
    COLEARN_MYPYC=1 python setup.py build_ext --inplace
"""

import os
import runpy
from pathlib import Path

from setuptools import setup
from setuptools.command.build_ext import build_ext

compiled = runpy.run_path("colearn_cli/compiled.py")


class BuildAndRecord(build_ext):
    """build_ext, then the sha256 of each compiled source next to the modules: a source that
    differs later sets the build aside (colearn_cli/compiled.py)."""

    def run(self) -> None:
        super().run()
        if self.extensions:
            target = Path("." if self.inplace else self.build_lib) / "colearn_cli"
            compiled["record"](target, Path("colearn_cli"))


ext_modules = []
if os.environ.get("COLEARN_MYPYC") == "1":
    from mypyc.build import mypycify

    modules = compiled["MODULES"]
    ext_modules = mypycify(
        # the package's mypy settings apply; a subset of modules leaves some sections unused
        ["--no-warn-unused-configs", *(f"colearn_cli/{m}.py" for m in modules)],
        opt_level="3",
        # one shared library inside the package (colearn_cli/_mypyc__mypyc.*.so), not at the top
        group_name="colearn_cli._mypyc",
    )

    # single numpy Generator draws in C (core/draws.py: stream), linked against the numpy C
    # library numpy ships for extensions (numpy/random/lib/libnpyrandom.a): numpy's own
    # functions, so the same values
    import numpy as np
    from setuptools import Extension

    numpy_random = Path(np.__file__).parent / "random" / "lib"
    # the frozen records' __new__ in C (core/records.py: fast_init)
    ext_modules.append(Extension("colearn_cli.core._records", ["colearn_cli/core/_records.c"]))
    ext_modules.append(
        Extension(
            "colearn_cli.core._streams",
            ["colearn_cli/core/_streams.c"],
            include_dirs=[np.get_include()],
            library_dirs=[str(numpy_random)],
            libraries=["npyrandom", "m"],
        )
    )

setup(ext_modules=ext_modules, cmdclass={"build_ext": BuildAndRecord})
