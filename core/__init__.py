"""socsim core: the road-network simulator, its signals and controllers.

The model and one run of it: this package imports numpy and numba only (and the standard
library, and platformdirs for the user's cache folder); experiments, the web service and the UI
layers live in ``app/``, and nothing here imports them (tests/test_layout.py).

Compiled kernels are cached on disk (``cache=True``), once per machine: in the user's cache
folder (``~/.cache/socsim/kernels`` on Linux), keyed by a hash of the source files of this
package, numba's version and the CPU, and located by content, so every checkout, virtual
environment and installed wheel of the same code shares them (:mod:`core.kernel_cache`; the
keying matters because numba invalidates a cached kernel only when *its own* source file
changes, not when a function it calls in another file does, so any edit to ``core/`` starts a
fresh folder instead of silently running stale machine code). One run's orchestration and the
statistics (``run.py``, ``stats.py``, the deprecated ``experiments.py``) hold no kernels and no
kernel module imports them, so editing them keeps the cache. ``SOCSIM_KERNEL_CACHE`` moves the
root folder; ``NUMBA_CACHE_DIR``, set by the user, is used as it is.

LLVM's loop vectorizer is told not to interleave (``-force-vector-interleave=1``, set here
before any kernel compiles). By default it unrolls each vectorised loop fourfold, so a loop
handles 16 vehicles per iteration and a lane of fewer (nearly all of ours: 40-cell links)
runs in the scalar remainder; without interleaving 4 at a time are vectorised. The
interval agents' runs get faster (bench/bench_sim.py's run: soc2m by 13 %, socm by 2 %);
results are unchanged, since only the schedule of the same integer operations differs. The
option is global to the process's LLVM, which compiles nothing but numba kernels here.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

__version__ = "0.2.0"

_PACKAGE_DIR = Path(__file__).resolve().parent


_NO_KERNELS = {"experiments.py", "run.py", "stats.py"}
LLVM_OPTIONS = ("-force-vector-interleave=1",)


def _source_hash() -> str:
    digest = hashlib.sha1(__version__.encode())
    digest.update(" ".join(LLVM_OPTIONS).encode())
    for path in sorted(_PACKAGE_DIR.rglob("*.py")):
        if path.relative_to(_PACKAGE_DIR).as_posix() in _NO_KERNELS:
            continue
        digest.update(path.relative_to(_PACKAGE_DIR).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def _configure_numba_cache() -> None:
    from core import kernel_cache

    kernel_cache.configure(_source_hash())


def _configure_llvm() -> None:
    import llvmlite.binding as llvm

    for option in LLVM_OPTIONS:
        llvm.set_option("socsim", option)


_configure_numba_cache()
_configure_llvm()
