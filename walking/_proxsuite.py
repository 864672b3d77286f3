"""Which build of proxsuite the package runs: the one adapter for proxsuite's loader.

proxsuite 0.8.0 ships three builds of its bindings (proxsuite_pywrap_avx512,
proxsuite_pywrap_avx2 and the portable proxsuite_pywrap), and its package `__init__`
loads the first one the CPU supports, asking `proxsuite.instructionset`. The AVX builds'
results depend on where a solver's buffers sit in memory: the same QP solved by two new
solvers differs by up to 7e-10 in x, so two runs of one walk in one process differ by
about 1e-9 N in the contact forces (RESEARCH.md). The portable build's do not; it is
about 20% slower per QP solve.

`WALKING_PROXSUITE_BUILD=portable` (or `avx2`, `avx512`: at most that) in the
environment, before proxsuite is first imported, picks the build: this module stands in
for `proxsuite.instructionset` while proxsuite loads, answering the real checks capped at
the level asked for, then puts the real module back. Checked against proxsuite 0.8.0.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import os
import sys
import types
from pathlib import Path

ENVIRONMENT_VARIABLE = "WALKING_PROXSUITE_BUILD"
BUILDS = ("portable", "avx2", "avx512")  # in increasing order of instructions


def _real_instructionset() -> types.ModuleType:
    """proxsuite's compiled CPU check, loaded from its file (importing it the usual way
    would run the package's __init__, which loads a build)."""
    spec = importlib.util.find_spec("proxsuite")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("proxsuite is not installed")
    folder = Path(next(iter(spec.submodule_search_locations)))
    files = sorted(folder.glob("instructionset*.so")) + sorted(folder.glob("instructionset*.pyd"))
    if not files:
        raise ImportError(f"no instructionset module in {folder}")
    name = "proxsuite.instructionset"
    loader = importlib.machinery.ExtensionFileLoader(name, str(files[0]))
    module_spec = importlib.util.spec_from_file_location(name, files[0], loader=loader)
    if module_spec is None:
        raise ImportError(f"cannot load {files[0]}")
    module = importlib.util.module_from_spec(module_spec)
    loader.exec_module(module)
    return module


def choose_build() -> None:
    """Load proxsuite with the build WALKING_PROXSUITE_BUILD names (nothing if unset, or
    if proxsuite is already loaded: `build()` then says which one runs)."""
    wanted = os.environ.get(ENVIRONMENT_VARIABLE, "")
    if not wanted or "proxsuite" in sys.modules:
        return
    if wanted not in BUILDS:
        raise ImportError(f"{ENVIRONMENT_VARIABLE}={wanted!r}: expected one of {list(BUILDS)}")
    level = BUILDS.index(wanted)
    real = _real_instructionset()
    capped = types.ModuleType("proxsuite.instructionset")
    capped.has_AVX512F = lambda: level >= 2 and real.has_AVX512F()  # type: ignore[attr-defined]
    capped.has_AVX2 = lambda: level >= 1 and real.has_AVX2()  # type: ignore[attr-defined]
    sys.modules["proxsuite.instructionset"] = capped
    try:
        import proxsuite
    finally:
        sys.modules["proxsuite.instructionset"] = real
    proxsuite.instructionset = real  # type: ignore[attr-defined]


def build() -> str:
    """The proxsuite build this process runs: "avx512", "avx2" or "portable"."""
    import proxsuite

    module = proxsuite.proxqp.Results.__module__  # proxsuite.<build module>.proxqp
    for suffix, name in (("_avx512", "avx512"), ("_avx2", "avx2")):
        if module.split(".")[1].endswith(suffix):
            return name
    return "portable"
