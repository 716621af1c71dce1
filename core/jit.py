"""How socsim compiles its kernels: two decorators, used by every jitted function of ``core``,
and one index cast.

* :func:`kernel` — ``numba.njit(cache=True, _nrt=False)``;
* :func:`inline_kernel` — the same, inlined into its callers by LLVM (``forceinline``);
* :func:`stage_kernel` — a stage of the step loop, spliced into its one caller by numba
  (``inline="always"``);
* :func:`parallel_kernel` — :func:`kernel` with ``prange`` loops shared among numba's
  threads (``parallel=True``); used only where the iterations are independent and the result
  is the serial loop's, bit for bit (tests/core/test_threads.py);
* :data:`nonneg` — an index known to be ≥ 0, as an unsigned integer;
* :data:`prange_index` — a ``prange`` index as the serial loop's integer type;
* :data:`ON` / :data:`OFF` — compile-time switches: code behind an ``OFF`` switch is never
  compiled.

Why ``_nrt=False``: no kernel allocates; every array is made in Python and passed in, and
every kernel returns numbers. Numba's runtime (NRT) would still count references to each
array a kernel touches: an atomic increment whenever an array is bound to a name (an
argument, ``xs = xlo if … else xhi``, a namedtuple field, the arguments of an inlined call)
and a decrement when the name dies. Inside the hot loops that was a quarter of a run's time
(perf: 27 % of the samples of a SOC_M run on the two atomic instructions of
``NRT_incref``/``NRT_decref``). Without NRT the kernels borrow the caller's arrays, which
stay alive for the whole call, so nothing is lost; a kernel that tried to allocate would
fail to compile ("NRT required"), so the rule is checked, not assumed.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit


def kernel(fn):
    """A cached, compiled kernel that borrows its arrays (no reference counting)."""
    return njit(cache=True, _nrt=False)(fn)


def inline_kernel(fn):
    """:func:`kernel`, inlined into its callers by LLVM (``forceinline``: LLVM's ``alwaysinline``).

    Compiled once per argument types, as a kernel of its own, and copied into each caller's machine
    code by LLVM, which then optimises it in place as it would its own code. Numba's own inlining
    (``inline="always"``) copies the callee's *numba IR* at every call site instead, and its copy
    deep-copies every variable's scope once per block: quadratic in the size of the callee with
    everything it inlines in turn, and redone at each site. That copying was half of a cold SOC_2M
    compile (bench/bench_compile.py, bench/results/); the run time is the same within the noise
    (the A/B in the README's performance table)."""
    return njit(cache=True, _nrt=False, forceinline=True)(fn)


def stage_kernel(fn):
    """A stage of the step loop (``engine.begin_step`` / ``end_step``, a controller's ``decide``,
    the observation): spliced into its one caller, the controller's ``run_chunk``, by numba
    (``inline="always"``). Each has one call site, so nothing is copied twice, and its body calls
    kernels and :func:`inline_kernel` functions, so the copy is short. As a kernel of its own (or
    LLVM-inlined) it would add a level of LLVM modules: numba links every callee's module into its
    caller's and optimises the result again, so each level re-optimises all the code below it."""
    return njit(cache=True, _nrt=False, inline="always")(fn)


def parallel_kernel(fn):
    """:func:`kernel` whose ``prange`` loops run on numba's threads (as many as
    ``numba.set_num_threads`` allows the calling thread)."""
    return njit(cache=True, _nrt=False, parallel=True)(fn)


def numba_threads() -> int:
    """The most threads a parallel kernel can use in this process (``NUMBA_NUM_THREADS``,
    by default the machine's cores): the rows per-thread scratch needs."""
    return int(numba.config.NUMBA_NUM_THREADS)


# numba starts its thread pool (the threading layer) when it compiles a parallel kernel or
# when asked for it; a kernel that calls a parallel one and is loaded from the cache does
# neither, and crashed the process (a segfault, even on the serial path). Starting the pool
# here, before any kernel loads, costs ~1 ms; worker pools are spawned (app.lab.executors),
# never forked, so no child inherits a started pool.
numba.get_num_threads()

prange_index = np.int64
"""``kernel(prange_index(i), …)`` in a ``prange`` body: numba types a prange's index as an
unsigned integer where a serial loop's is ``int64``, so a kernel called with the bare index
compiles a second time for the other type (``decide_one``: ~55 s of a cold start, and the
parallel path's copy was the one not shared with the serial path). Cast, the body calls the
serial path's compiled kernel.
"""

ON = True
OFF = None
"""Compile-time switches: ``kernel(…, flag)`` with ``flag`` either ``ON`` or ``OFF``.

An ``OFF`` argument is ``None``, typed as numba's none type, and numba's dead-branch pruning
removes every ``if flag is None`` / ``if flag is not None`` on it before type inference (in the
kernel that takes it as an argument, and in the inline kernels it is passed to unchanged), so the
code behind it is never typed, lowered or optimised. ``ON`` is ``True``: the test stays and is
always taken. A kernel so switched has one specialisation per combination it is called with, and
a process compiles only the combinations its runs use. Used where a path costs compile time that
most runs never take: the threaded variants (``threads``: ON only with ``Simulation(threads > 1)``),
the predictive agents' traffic models (:mod:`core.controllers.agent`). The test must name the
argument itself (``if threads is not None``), not a value computed from it.
"""

nonneg = np.uint64
"""``a[nonneg(i)]``: the index ``i`` is known to be ≥ 0 (a position, a cell, a ring slot).

Numba maps a negative index to one from the end (i + len) unless it can prove i ≥ 0, which
it can only for loop counters; an index read from an array costs a compare and an add at
every access, and the extra registers made the vehicle update spill. As an unsigned integer
the index is used as it is (the cast is free). Used in the vehicle update's inner loop
(core/ca.py), where it made the fixed controller's run 23 % faster; a negative index there
would be a bug either way.
"""
