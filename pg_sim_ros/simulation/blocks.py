"""The filtered primitives inside the blocks that the transition maps advanced (numba).

At constant speed :func:`pg_sim_ros.simulation.general.advance` takes a run of blocks through the transition
maps (:func:`pg_sim_ros.simulation.integrator.build_blocks`): block by block it propagates the state with the
block map and checks the contact margins, which is sequential. The primitives at a block's inner points are
affine in the state at its start (``obs_p``, ``obs_p_g``) and nothing later depends on them, so they are left
out of that loop: :class:`~pg_sim_ros.simulation.engine.PointEngine` computes them afterwards for all the
run's map blocks at once by :func:`block_primitives`, grouped by map. Each row of a map's observation matrix is
read once per run and applied to the start states of every block that uses the map (a small matrix product per
map, the row held in the L1 cache), instead of the whole matrix (80 kB for the paper preset) streamed from the
outer caches for every block. (A separate kernel rather than a call inside ``advance``: numba's cache of a
caller does not see a change to its callee's file.)
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .integrator import _JIT

__all__ = ["block_primitives"]


@nb.njit(**_JIT)
def block_primitives(fast, map_ids, starts, obs_p, obs_p_g, block, nx, order, out):  # type: ignore[no-untyped-def]
    """The filtered primitives at every point of the blocks ``k`` with ``fast[k]`` into ``out[k block ..]``.

    Block ``k`` starts in the state ``starts[k]`` ``[q, q', z]`` and uses map ``map_ids[k]``; at its inner point
    ``i + 1`` primitive ``s`` is ``obs_p_g[u, i, s] + obs_p[u, i, s, :nx] . q_q' + obs_p[u, i, 0, nx:] . z_s``
    (``nx = 2 n``; every primitive's filter block ``z_s``, of ``order`` states, evolves by the first one's
    columns), at its first point the last filter section's output of ``z_s``. Rows of ``out`` of the other
    blocks are left as they are.
    """
    chosen = np.flatnonzero(fast)
    if chosen.size == 0:
        return
    chosen = chosen[np.argsort(map_ids[chosen], kind="mergesort")]   # grouped by map
    primitives = out.shape[1]
    lo = 0
    while lo < chosen.size:
        u = map_ids[chosen[lo]]
        hi = lo + 1
        while hi < chosen.size and map_ids[chosen[hi]] == u:
            hi += 1
        for i in range(block - 1):
            for s in range(primitives):
                base = nx + s * order
                offset = obs_p_g[u, i, s]
                for m in range(lo, hi):
                    k = chosen[m]
                    acc = offset
                    for c in range(nx):
                        acc += obs_p[u, i, s, c] * starts[k, c]
                    for c in range(order):
                        acc += obs_p[u, i, 0, nx + c] * starts[k, base + c]
                    out[k * block + i + 1, s] = acc
        for m in range(lo, hi):
            k = chosen[m]
            for s in range(primitives):
                out[k * block, s] = starts[k, nx + s * order + order - 2]
        lo = hi
