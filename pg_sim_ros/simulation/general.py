"""The general integration path and the point loop of the engine (numba).

Every internal point that the transition maps (:func:`pg_sim_ros.simulation.integrator.build_blocks`) do not
cover is integrated by RK4 in ``NONLINEAR`` mode: a speed schedule or ramp, ``solver.table_memory_mb = 0``, a
block near contact loss, a rewind. :func:`general_steps` computes exactly what
:func:`pg_sim_ros.simulation.integrator.rk4_steps` computes in that mode (the same stages of the same
right-hand side, the steps split at the same contact events), so the two agree to rounding (1e-12), at less
work per step:

- *Three stiffness evaluations per step instead of four* (the two middle stages share the angle), the
  Chebyshev series of all meshes side by side (their coefficients stored mesh-innermost, :class:`GeneralIndex`).
- *No calls that pass the system by value:* the stage and the helpers are inlined (a call passing the
  :class:`~pg_sim_ros.simulation.integrator.KernelSystem` costs about 0.2 us, a fifth of a stage), and the
  sparse rows are read through unsigned indices, ``A0``'s entries taken row by row in turn
  (:class:`GeneralIndex`).

Taking the filters out of the stages was measured too and does not pay: RK4 on the linear time-invariant
cascade is exactly a linear map of its state and of the four stage inputs, and that dense map costs as much as
the sections' own stages; advancing each cascade exactly instead (the exponential of the cascade and the
responses to the quadratic through the stage inputs) is more accurate (filtered primitives 1.2-1.5e-3 RMS
against RK4 at a quarter step, RK4 1.9-2.4e-3) but no cheaper either (70 states through a block triangular
10 x 10 map and 3 input gains per step: 0.7 us, as much as the four stages of the sections).

:func:`advance` integrates a run of internal points: block by block through the transition maps where every
mesh keeps its contact margin, by :func:`general_steps` elsewhere.

References
----------
W. Kutta, "Beitrag zur naeherungsweisen Integration totaler Differentialgleichungen", Z. Math. Phys. 46:435-453,
1901. C. W. Clenshaw, "A note on the summation of Chebyshev series", Math. Tables Aids Comput. 9:118-120, 1955.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np
from numpy.typing import NDArray

from . import integrator
from .integrator import _JIT, KernelSystem, _observe_primitives, _observe_state, _filter_sections

__all__ = ["DIVERGED", "OK", "GeneralIndex", "GeneralWork", "advance", "general_index", "general_steps",
           "general_work"]

OK, DIVERGED = 0, 1

# the integrator's helpers compiled again to be inlined (module notes)
_local, _step_parts, _worn_deflection = (nb.njit(inline="always", **_JIT)(f.py_func) for f in (
    integrator._local, integrator._step_parts, integrator._worn_deflection))


class GeneralIndex(NamedTuple):
    """The sparse rows of a :class:`~pg_sim_ros.simulation.integrator.KernelSystem` with unsigned indices, and
    ``A0`` as entries taken row by row in turn.

    numba guards every access through a signed index loaded from memory against a negative (wrapped) index,
    which keeps LLVM from vectorising the sparse dot products: unsigned indices halve the cost of
    ``A0 [q; q']`` on the paper set. Row by row (CSR), each row's sum is one chain of dependent additions (5.6
    entries a row on the paper set); the entries in turn (the first of every row, then the second, ...) keep
    the additions of consecutive entries independent, which cuts the product's cost by another third."""

    a_row: NDArray[np.uint32]      #: state index ``n + i`` of each entry's row, rows in turn
    a_col: NDArray[np.uint32]      #: its column
    a_val: NDArray[np.float64]     #: its value
    mesh_q: NDArray[np.uint32]     #: (2N, k) state index of each mesh row's coordinates
    mesh_rate: NDArray[np.uint32]  #: (2N, k) state index of their rates (``n + mesh_q``)
    coef: NDArray[np.float64]      #: (S, d, 2N) the stiffness series ``system.coef``, meshes side by side


class GeneralWork(NamedTuple):
    """Scratch space of :func:`general_steps` for one system."""

    stages: NDArray[np.float64]    #: (5, size): k1 .. k4 and the stage state
    forces: NDArray[np.float64]    #: (2N,): the mesh forces of a stage
    stiff: NDArray[np.float64]     #: (3, 2 x meshes): k_j at a step's start, middle and end (and scratch)
    parts: NDArray[np.float64]     #: (pieces + 2, 4): the parts of a step split at contact events


def general_index(system: KernelSystem) -> GeneralIndex:
    """The :class:`GeneralIndex` of ``system``."""
    n = system.force.size
    rows = np.repeat(np.arange(n), np.diff(system.a_ptr))
    turn = np.lexsort((rows, np.arange(rows.size) - system.a_ptr[rows]))   # by place in the row, then row
    return GeneralIndex(a_row=(n + rows[turn]).astype(np.uint32), a_col=system.a_idx[turn].astype(np.uint32),
                        a_val=system.a_val[turn].copy(), mesh_q=system.mesh_idx.astype(np.uint32),
                        mesh_rate=(n + system.mesh_idx).astype(np.uint32),
                        coef=np.ascontiguousarray(system.coef.transpose(1, 2, 0)))


def general_work(system: KernelSystem) -> GeneralWork:
    """Fresh :class:`GeneralWork` for ``system``."""
    size = 2 * system.force.size + system.prim_acc.size * 2 * system.f_w0.size
    meshes = system.mesh_idx.shape[0]
    return GeneralWork(stages=np.empty((5, size)), forces=np.empty(meshes), stiff=np.empty((3, 2 * meshes)),
                       parts=np.empty((system.breaks.size + 1, 4)))


@nb.njit(inline="always", **_JIT)
def _stiffness(index, piece, local, out):  # type: ignore[no-untyped-def]
    """``out[j] = k_j`` (N/m) of every mesh on ``piece`` at ``local`` in [-1, 1]; ``out[meshes:]`` scratch."""
    c = index.coef[piece]
    meshes = c.shape[1]
    b1 = out
    b2 = out[meshes:]
    for j in range(meshes):
        b1[j] = 0.0
        b2[j] = 0.0
    two_x = 2.0 * local
    for k in range(c.shape[0] - 1, 0, -1):
        for j in range(meshes):
            b0 = two_x * b1[j] - b2[j] + c[k, j]
            b2[j] = b1[j]
            b1[j] = b0
    for j in range(meshes):
        out[j] = local * b1[j] - b2[j] + c[0, j]


@nb.njit(inline="always", **_JIT)
def _stage(x, dx, k_row, sin_mesh, cos_mesh, piece, local, system, index, forces):  # type: ignore[no-untyped-def]
    """``dx = F(x)`` in ``NONLINEAR`` mode (:func:`pg_sim_ros.simulation.integrator.rhs`, the same terms) with
    the stiffnesses ``k_row`` and the mesh phase's sine and cosine given."""
    a_row, a_col, a_val, f0 = index.a_row, index.a_col, index.a_val, system.force
    mesh_q, mesh_rate, mesh_val, mesh_val_m = index.mesh_q, index.mesh_rate, system.mesh_val, system.mesh_val_m
    amp, phase_sin, phase_cos = system.amp, system.phase_sin, system.phase_cos
    damping, half_backlash = system.damping, system.half_backlash
    n = f0.size
    te_rate = system.zp * system.rate
    worn = system.wear.shape[0] > 0
    for i in range(n):
        dx[i] = x[n + i]
        dx[n + i] = f0[i]
    for k in range(a_val.size):
        dx[a_row[k]] += a_val[k] * x[a_col[k]]
    nonzero = mesh_q.shape[1]
    for j in range(mesh_q.shape[0]):
        delta = amp[j] * (sin_mesh * phase_cos[j] + cos_mesh * phase_sin[j])
        rate_j = amp[j] * te_rate * (cos_mesh * phase_cos[j] - sin_mesh * phase_sin[j])
        for k in range(nonzero):
            delta += mesh_val[j, k] * x[mesh_q[j, k]]
            rate_j += mesh_val[j, k] * x[mesh_rate[j, k]]
        if worn:
            delta, rate_j = _worn_deflection(system, j, piece, local, delta, rate_j)
        b = half_backlash[j]
        force = 0.0
        if delta > b:
            force = k_row[j] * (delta - b) + damping[j] * rate_j
        elif delta < -b:
            force = k_row[j] * (delta + b) + damping[j] * rate_j
        forces[j] = force
        for k in range(nonzero):
            dx[mesh_rate[j, k]] -= force * mesh_val_m[j, k]
    prim_acc, prim_force, prim_off = system.prim_acc, system.prim_force, system.prim_off
    f_w0, f_iq = system.f_w0, system.f_iq
    base = 2 * n
    for s in range(prim_acc.size):
        u = prim_off[s]
        if prim_acc[s] >= 0:
            u += dx[n + prim_acc[s]]
        if prim_force[s] >= 0:
            u += forces[prim_force[s]]
        base = _filter_sections(x, dx, base, u, f_w0, f_iq)


@nb.njit(inline="always", **_JIT)
def _fused_step(x, theta, wrapped, span, hs, piece, work, system, index):  # type: ignore[no-untyped-def]
    """One RK4 step of time ``hs`` over the rotation ``span`` (rad) within ``piece`` (module notes)."""
    k1, k2, k3, k4, y = work.stages[0], work.stages[1], work.stages[2], work.stages[3], work.stages[4]
    stiff, forces = work.stiff, work.forces
    size = x.size
    half = 0.5 * span
    zp = system.zp
    local0 = _local(system, piece, wrapped)
    local1 = _local(system, piece, wrapped + half)
    local2 = _local(system, piece, wrapped + span)
    _stiffness(index, piece, local0, stiff[0])
    _stiffness(index, piece, local1, stiff[1])
    _stiffness(index, piece, local2, stiff[2])
    s1, c1 = math.sin(zp * (theta + half)), math.cos(zp * (theta + half))
    _stage(x, k1, stiff[0], math.sin(zp * theta), math.cos(zp * theta), piece, local0, system, index, forces)
    for i in range(size):
        y[i] = x[i] + 0.5 * hs * k1[i]
    _stage(y, k2, stiff[1], s1, c1, piece, local1, system, index, forces)
    for i in range(size):
        y[i] = x[i] + 0.5 * hs * k2[i]
    _stage(y, k3, stiff[1], s1, c1, piece, local1, system, index, forces)
    for i in range(size):
        y[i] = x[i] + hs * k3[i]
    _stage(y, k4, stiff[2], math.sin(zp * (theta + span)), math.cos(zp * (theta + span)), piece, local2, system,
           index, forces)
    for i in range(size):
        x[i] += hs / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@nb.njit(**_JIT)
def general_steps(x, theta, step_angle, count, h, work, system, index):  # type: ignore[no-untyped-def]
    """Advance ``x`` in place by ``count`` RK4 steps of time ``h`` and rotation ``step_angle`` from ``theta`` in
    ``NONLINEAR`` mode, each split at the contact events it straddles: ``integrator.rk4_steps(..., NONLINEAR,
    ...)`` to rounding (module notes). ``work`` is a :class:`GeneralWork`, ``index`` the :class:`GeneralIndex`
    of ``system``."""
    parts = work.parts
    for s in range(count):
        for p in range(_step_parts(theta + s * step_angle, step_angle, system, parts)):
            span = parts[p, 2]
            _fused_step(x, parts[p, 0], parts[p, 1], span, h * span / step_angle, int(parts[p, 3]), work, system,
                        index)


@nb.njit(**_JIT)
def _margin_ok(deflection, theta, system, threshold):  # type: ignore[no-untyped-def]
    """Whether every mesh is beyond its backlash by more than ``threshold`` (m) at rotation ``theta``."""
    half_backlash, side, amp, zp = system.half_backlash, system.side, system.amp, system.zp
    phase_sin, phase_cos = system.phase_sin, system.phase_cos
    sin_mesh = math.sin(zp * theta)
    cos_mesh = math.cos(zp * theta)
    worn = system.wear.shape[0] > 0
    piece, local = 0, 0.0
    if worn:
        wrapped = integrator._wrapped(theta, system)
        piece = integrator._piece(wrapped, system)
        local = _local(system, piece, wrapped)
    for j in range(deflection.size):
        delta = deflection[j] + amp[j] * (sin_mesh * phase_cos[j] + cos_mesh * phase_sin[j])
        if worn:
            delta = _worn_deflection(system, j, piece, local, delta, 0.0)[0]
        if side[j] * delta - half_backlash[j] <= threshold[j]:
            return False
    return True


@nb.njit(**_JIT)
def _diverged(x, system, limit):  # type: ignore[no-untyped-def]
    mesh_idx, mesh_val = system.mesh_idx, system.mesh_val
    for i in range(x.size):
        if not math.isfinite(x[i]):
            return True
    for j in range(mesh_idx.shape[0]):
        delta = 0.0
        for k in range(mesh_idx.shape[1]):
            delta += mesh_val[j, k] * x[mesh_idx[j, k]]
        if abs(delta) > limit[j]:
            return True
    return False


# inlined into advance (a call passing the system by value costs about 0.2 us, module notes)
_margin_ok_inline, _diverged_inline, _observe_state_inline = (nb.njit(inline="always", **_JIT)(f.py_func) for f in (
    _margin_ok, _diverged, _observe_state))


@nb.njit(**_JIT)
def advance(x, thetas, dthetas, dts, block, map_ids, use_tables, phi, g, obs_p, obs_p_g, obs_s, obs_s_g, steps,
            stride, shaft_idx, threshold, limit, out_primitive, out_state, out_record, out_fast, starts, system,
            index, general):  # type: ignore[no-untyped-def]
    """Integrate ``len(thetas)`` internal points (a multiple of ``block``) from ``x``, advanced in place.

    Point ``j`` starts at planet rotation ``thetas[j]`` and advances it by ``dthetas[j]`` (rad) in ``dts[j]``
    (s), in ``steps`` RK4 steps that divide both evenly (a speed that varies is taken as constant within a
    point). At each point off the maps the filtered primitives go to ``out_primitive[j]`` (those of the map
    blocks are left to :func:`pg_sim_ros.simulation.blocks.block_primitives`, from ``starts``, which
    :class:`~pg_sim_ros.simulation.engine.PointEngine` calls next: ``obs_p`` and ``obs_p_g`` are not read
    here), and the shaft coordinates and mesh
    deflections to ``out_state[j]`` (on the tables only at the block's every ``stride``-th point; the other rows
    are left as they are), ``[q, q']`` to ``out_record[j]`` when it has rows. With ``use_tables``, block ``k`` uses map
    ``map_ids[k]`` (:func:`build_blocks`) when every mesh keeps ``threshold`` beyond its backlash at each of its
    observed points and its end; otherwise :func:`general_steps` (``index`` and ``general`` its
    :class:`GeneralIndex` and :class:`GeneralWork`). ``starts[k]`` receives the state at the
    start of block ``k``, ``out_fast[j]`` whether point ``j`` came from the tables.

    Returns
    -------
    (status, points) : (int, int)
        ``OK`` and the point count, or ``DIVERGED`` and the point after which the state became non-finite or a
        mesh deflection exceeded ``limit`` (m).
    """
    size = x.size
    nx = 2 * system.force.size
    primitives = system.prim_acc.size
    states = shaft_idx.size + system.mesh_idx.shape[0]
    shafts = shaft_idx.size
    order = 2 * system.f_w0.size
    observed = block // stride
    blocks = thetas.size // block
    candidate = np.empty(size)
    now_p = np.empty(primitives)
    now_s = np.empty(states)
    record = out_record.shape[0] > 0
    for k in range(blocks):
        first = k * block
        starts[k, :] = x
        fast = False
        u = map_ids[k]
        if use_tables:
            _observe_state_inline(x, out_state[first], system, shaft_idx)
            fast = _margin_ok_inline(out_state[first, shafts:], thetas[first], system, threshold)
        for i in range(observed - 1 if fast else 0):
            j = first + (i + 1) * stride
            for r in range(states):
                acc = obs_s_g[u, i, r]
                for c in range(nx):
                    acc += obs_s[u, i, r, c] * x[c]
                out_state[j, r] = acc
            if not _margin_ok_inline(out_state[j, shafts:], thetas[j], system, threshold):
                fast = False
                break
        if fast:
            for r in range(size):
                acc = g[u, r]
                for c in range(nx):
                    acc += phi[u, r, c] * x[c]
                candidate[r] = acc
            for s in range(primitives):
                base = nx + s * order
                for r in range(order):
                    acc = 0.0
                    for c in range(order):
                        acc += phi[u, nx + r, nx + c] * x[base + c]
                    candidate[base + r] += acc
            _observe_state_inline(candidate, now_s, system, shaft_idx)
            end = thetas[first + block - 1] + dthetas[first + block - 1]
            fast = _margin_ok_inline(now_s[shafts:], end, system, threshold)
        if fast:
            for i in range(block):
                out_fast[first + i] = True
            x[:] = candidate
        else:
            for i in range(block):
                j = first + i
                _observe_state_inline(x, now_s, system, shaft_idx)
                for r in range(states):
                    out_state[j, r] = now_s[r]
                if record:
                    for r in range(nx):
                        out_record[j, r] = x[r]
                _observe_primitives(x, now_p, system, order)
                for s in range(primitives):
                    out_primitive[j, s] = now_p[s]
                out_fast[j] = False
                general_steps(x, thetas[j], dthetas[j] / steps, steps, dts[j] / steps, general, system, index)
        if _diverged_inline(x, system, limit):
            return DIVERGED, first + block
    return OK, thetas.size
