"""Counter-based random numbers for the kernels.

Every random draw is a pure function of ``(stream key, a, b)``: ``uniform(key, entry, t)``
for arrivals and classes, ``uniform(key, vehicle serial, t)`` for braking,
``draw53(key, vehicle serial, intersections passed)`` for a vehicle's turns. Nothing is
consumed, so a draw never depends on how many draws came before it. That is what makes
common random numbers hold by construction: the arrivals and vehicle classes at an entry
depend on the seed alone, never on the controller, and a given vehicle sees the same
braking draw at the same second under every controller, as far as it is in a state where
the draw matters.

The mixer is SplitMix64's finaliser (Steele, Lea & Flood 2014), applied once per key
component; the top 53 bits become a double in [0, 1). A draw compared with a fixed
probability (braking) stays an integer: ``draw53(…) < threshold53(p)`` is exactly
``uniform(…) < p``.
"""

from __future__ import annotations

import numpy as np

from core.jit import inline_kernel

STREAM_ARRIVAL = 1
STREAM_CLASS = 2
STREAM_BRAKE = 3
STREAM_TURN = 4

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@inline_kernel
def mix64(z):
    """SplitMix64 finaliser: a bijective avalanche of a 64-bit word."""
    z = (z + _GOLDEN)
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@inline_kernel
def stream_key(seed, stream):
    """Key of one named stream of a run."""
    return mix64(mix64(np.uint64(seed)) ^ np.uint64(stream))


@inline_kernel
def draw53(key, a, b):
    """The 53-bit integer k behind :func:`uniform` (uniform = k · 2⁻⁵³)."""
    h = mix64(mix64(key ^ np.uint64(a)) ^ np.uint64(b))
    return np.int64(h >> _S11)


@inline_kernel
def uniform(key, a, b):
    """Uniform double in [0, 1) determined by (key, a, b) alone."""
    return float(draw53(key, a, b)) * _INV53  # via int64: one instruction, unlike uint64


def threshold53(p: float) -> int:
    """The integer T with uniform(…) < p  ⇔  draw53(…) < T, exactly: k · 2⁻⁵³ < p ⇔ k < p · 2⁵³
    (scaling by a power of two is exact) ⇔ k < ⌈p · 2⁵³⌉ for an integer k."""
    return int(np.ceil(p * 9007199254740992.0))
