"""Demand (SPEC §1): Bernoulli arrivals at every entry, two vehicle classes, FIFO entry queues.

Each second, entry ``e`` generates a vehicle with probability ``q / 3600``; the vehicle is
slow with probability ``f``. Both draws come from counter-based streams keyed by
``(seed, entry, t)`` (:mod:`core.rng`), so the same seed gives the same arrivals and classes
whatever the controller does (common random numbers). A generated vehicle joins its entry's
unbounded FIFO queue and enters the network when the entry link's first cell is free; its
time in the queue counts as delay and as stopped time. No generated vehicle is ever dropped.

Queues are ring buffers; the Python layer grows them between chunks of steps
(:func:`queue_room`), so inside a chunk a push always has room.
"""

from __future__ import annotations

import numpy as np

from core.jit import inline_kernel, kernel
from core.rng import uniform

FAST, SLOW = 0, 1
CLASS_NAMES = ("fast", "slow")


@kernel
def generate_arrivals(t, keys, demand_prob, slow_fraction, q_gen, q_cls, q_head, q_count, generated):
    """Draw this second's arrivals at every entry and append them to the entry queues.

    ``keys`` = [arrival stream key, class stream key]; ``generated[c]`` counts vehicles of class c.
    """
    cap = q_gen.shape[1]
    for e in range(demand_prob.shape[0]):
        if uniform(keys[0], e, t) < demand_prob[e]:
            cls = SLOW if uniform(keys[1], e, t) < slow_fraction[0] else FAST
            slot = (q_head[e] + q_count[e]) % cap
            q_gen[e, slot] = t
            q_cls[e, slot] = cls
            q_count[e] += 1
            generated[cls] += 1


@inline_kernel
def vehicle_serial(t_gen, entry, n_entries):
    """A vehicle's identity across controllers: who it is depends only on where and when it
    was generated, so its braking draws are common random numbers too."""
    return np.int64(t_gen) * n_entries + entry


def queue_room(q_gen: np.ndarray, q_cls: np.ndarray, q_head: np.ndarray, q_count: np.ndarray, steps: int):
    """Return queue buffers with room for ``steps`` more arrivals per entry (grown if needed)."""
    cap = q_gen.shape[1]
    need = int(q_count.max(initial=0)) + steps
    if need <= cap:
        return q_gen, q_cls, q_head
    new_cap = max(need, 2 * cap)
    n = q_gen.shape[0]
    new_gen = np.zeros((n, new_cap), q_gen.dtype)
    new_cls = np.zeros((n, new_cap), q_cls.dtype)
    for e in range(n):
        idx = (q_head[e] + np.arange(q_count[e])) % cap
        new_gen[e, : q_count[e]] = q_gen[e, idx]
        new_cls[e, : q_count[e]] = q_cls[e, idx]
    return new_gen, new_cls, np.zeros_like(q_head)
