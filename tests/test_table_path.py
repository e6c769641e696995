"""The constant-speed path of the engine (:func:`pg_sim_ros.simulation.general.advance`: blocks through the
transition maps; :func:`pg_sim_ros.simulation.blocks.block_primitives`: their primitives afterwards, grouped by
map) against an independent reference: the block maps applied one block at a time in NumPy (state, observed
states, primitives at every point, the contact margins), and the RK4 branch from the same start state for the
blocks near contact loss."""

from __future__ import annotations

import numpy as np
import pytest

from pg_sim_ros.config import resolve_config
from pg_sim_ros.simulation import general
from pg_sim_ros.simulation.blocks import block_primitives
from pg_sim_ros.simulation.engine import BlockStarts
from pg_sim_ros.simulation.solver import Simulator

#: Agreement with the reference, relative to the rounding scale of each quantity: for a primitive or an observed
#: state the largest sum of the magnitudes of its affine terms (the ring's accelerations are 4e4 times smaller
#: than their terms, so another order of summation moves them by 1e-11 of their own size), for the state the
#: larger of that (its terms in the block map) and the largest magnitude of its group (q, q', each primitive's
#: filter states).
TOLERANCE = 1e-12


def _inputs(overrides: dict) -> dict:
    """The arguments of ``general.advance`` for a planet revolution and three blocks of the paper preset from its
    settled state, as the engine passes them (the maps they use built)."""
    sim = Simulator(resolve_config("paper", overrides=overrides))
    sim.advance(3000)
    engine, segment = sim._engine, sim._engine.segment
    s = segment.setup
    assert s.use_tables and s.system.wear.shape[0] == 0     # the reference's margin check has no wear term
    block = s.block
    blocks = s.revolution // block + 3
    n = np.arange(engine.computed - segment.first, engine.computed - segment.first + blocks * block)
    assert segment.grid_index(int(n[0])) % block == 0
    _, theta, dtheta, dt = segment.kinematics_of(n)
    grid = segment.grid_index(int(n[0])) + np.arange(blocks) * block
    map_ids = s.map_of_block[(grid // block) % s.map_of_block.size]
    tables = engine._tables(s, np.unique(map_ids))
    return {"sim": sim, "setup": s, "x": engine.x.copy(), "theta": theta, "dtheta": dtheta, "dt": dt,
            "map_ids": map_ids, "tables": tables}


def _advance(inp: dict, lo: int, hi: int, x: np.ndarray, use_tables: bool = True) -> dict:
    """``general.advance`` over blocks ``lo .. hi - 1`` from ``x``, then the primitives of its map blocks, as the
    engine runs them."""
    s, block = inp["setup"], inp["setup"].block
    points = slice(lo * block, hi * block)
    count = (hi - lo) * block
    out = {"primitive": np.full((count, s.system.prim_acc.size), np.nan), "state": np.full((count, s.states), np.nan),
           "fast": np.zeros(count, dtype=np.bool_), "starts": np.empty((hi - lo, s.size)), "x": x.copy()}
    status, done = general.advance(out["x"], inp["theta"][points], inp["dtheta"][points], inp["dt"][points], block,
                                   inp["map_ids"][lo:hi], use_tables, *inp["tables"], s.steps, s.stride, s.shaft_idx,
                                   s.threshold, s.limit, out["primitive"], out["state"], np.empty((0, 0)),
                                   out["fast"], out["starts"], s.system, s.general_index,
                                   general.general_work(s.system))
    assert (status, done) == (general.OK, count)
    if use_tables:
        block_primitives(out["fast"][::block], inp["map_ids"][lo:hi], out["starts"], inp["tables"][2],
                         inp["tables"][3], block, 2 * s.system.force.size, 2 * s.system.f_w0.size, out["primitive"])
    return out


def _observe(s, x: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Shaft coordinates and mesh deflections of the state ``x``."""
    system = s.system
    deflection = np.sum(system.mesh_val * x[system.mesh_idx], axis=1)
    return np.concatenate([x[s.shaft_idx], deflection])


def _margin_ok(s, observed: np.ndarray, theta: float) -> bool:  # type: ignore[no-untyped-def]
    """Every mesh beyond its backlash by more than the threshold, the transmission error at ``theta`` added."""
    system = s.system
    delta = observed[s.shaft_idx.size:] + system.amp * np.sin(system.zp * theta + np.arctan2(system.phase_sin,
                                                                                           system.phase_cos))
    return bool(np.all(system.side * delta - system.half_backlash > s.threshold))


def _reference(inp: dict, lo: int, hi: int) -> dict:
    """Blocks ``lo .. hi - 1`` one at a time: a block whose margins hold goes through its map (NumPy), any other by
    the RK4 branch of ``general.advance`` from the same state."""
    s = inp["setup"]
    phi, g, obs_p, obs_p_g, obs_s, obs_s_g = inp["tables"]
    block, stride, nx, order = s.block, s.stride, 2 * s.system.force.size, 2 * s.system.f_w0.size
    primitives = s.system.prim_acc.size
    x = inp["x"].copy()
    parts = []
    scale_p, scale_s, scale_x = np.zeros(primitives), np.zeros(s.states), np.zeros(s.size)
    for k in range(lo, hi):
        u, first = inp["map_ids"][k], k * block
        theta = inp["theta"][first:first + block]
        end = theta[-1] + inp["dtheta"][first + block - 1]
        inner = obs_s[u, :, :, :nx] @ x[:nx] + obs_s_g[u]                       # observed points 1 .. B/stride - 1
        scale_s = np.maximum(scale_s, np.max(np.abs(obs_s[u, :, :, :nx]) @ np.abs(x[:nx]) + np.abs(obs_s_g[u]), axis=0))
        new = phi[u, :, :nx] @ x[:nx] + g[u]
        filters = x[nx:].reshape(primitives, order)
        new[nx:] += (filters @ phi[u, nx:nx + order, nx:].T).ravel()
        terms = np.abs(phi[u, :, :nx]) @ np.abs(x[:nx]) + np.abs(g[u])
        terms[nx:] += (np.abs(filters) @ np.abs(phi[u, nx:nx + order, nx:]).T).ravel()
        scale_x = np.maximum(scale_x, terms)
        ok = (_margin_ok(s, _observe(s, x), theta[0])
              and all(_margin_ok(s, inner[i], theta[(i + 1) * stride]) for i in range(inner.shape[0]))
              and _margin_ok(s, _observe(s, new), end))
        if not ok:
            parts.append(_advance(inp, k, k + 1, x, use_tables=False))
            x = parts[-1]["x"]
            continue
        prim = np.empty((block, primitives))
        prim[0] = filters[:, order - 2]
        prim[1:] = obs_p[u, :, :, :nx] @ x[:nx] + obs_p_g[u] + obs_p[u, :, 0, nx:] @ filters.T
        terms = (np.abs(obs_p[u, :, :, :nx]) @ np.abs(x[:nx]) + np.abs(obs_p_g[u])
                 + np.abs(obs_p[u, :, 0, nx:]) @ np.abs(filters).T)
        scale_p = np.maximum(scale_p, np.max(terms, axis=0))
        state = np.full((block, s.states), np.nan)
        state[0] = _observe(s, x)
        state[stride::stride] = inner
        parts.append({"primitive": prim, "state": state, "fast": np.ones(block, dtype=np.bool_),
                      "starts": x[None, :].copy(), "x": new})
        x = new
    out = {key: np.concatenate([p[key] for p in parts]) for key in ("primitive", "state", "fast", "starts")}
    out["x"] = x
    groups = [slice(0, nx // 2), slice(nx // 2, nx)] + [slice(nx + p * order, nx + (p + 1) * order)
                                                         for p in range(primitives)]
    for group in groups:
        scale_x[group] = np.maximum(scale_x[group], np.max(np.abs(out["starts"][:, group])))
    out["scale"] = {"primitive": np.maximum(scale_p, np.max(np.abs(out["primitive"]), axis=0)),
                    "state": np.maximum(scale_s, np.nanmax(np.abs(out["state"]), axis=0)), "starts": scale_x}
    return out


def _assert_agree(got: dict, ref: dict, stride: int) -> None:
    assert np.array_equal(got["fast"], ref["fast"])
    observed = np.zeros(got["fast"].size, dtype=np.bool_)
    observed[::stride] = True
    observed |= ~got["fast"]                                    # RK4 blocks give the state at every point
    for key, rows in (("primitive", slice(None)), ("state", observed), ("starts", slice(None))):
        a, b = got[key][rows], ref[key][rows]
        assert np.all(np.isfinite(a))
        assert np.all(np.abs(a - b) <= TOLERANCE * ref["scale"][key]), key
    assert np.all(np.abs(got["x"] - ref["x"]) <= TOLERANCE * ref["scale"]["starts"])


@pytest.mark.parametrize(("overrides", "fallback"), [
    ({"operating.sun_speed_rpm": 800.0}, False),
    ({"operating.sun_speed_rpm": 1234.0}, False),
    ({"operating.sun_speed_rpm": 800.0, "solver.contact_margin": 0.9}, True),   # blocks near contact loss
])
def test_map_blocks_agree_with_the_reference(overrides: dict, fallback: bool) -> None:
    """A whole planet revolution (every map, the pit's among them) in one call and in two calls split inside
    it (a chunk boundary) against the block-by-block reference: fast flags equal, primitives, observed states,
    block starts and the final state to 1e-12 of each one's largest magnitude."""
    inp = _inputs(overrides)
    s = inp["setup"]
    blocks = inp["map_ids"].size
    assert inp["sim"].model.tables.pit_planet is not None
    assert np.unique(inp["map_ids"]).size == s.map_theta.size         # every map, the pit's included
    ref = _reference(inp, 0, blocks)
    fast = ref["fast"].reshape(blocks, s.block)[:, 0]
    assert fast.any()
    assert (~fast).any() == fallback
    whole = _advance(inp, 0, blocks, inp["x"])
    _assert_agree(whole, ref, s.stride)
    cut = blocks // 3
    head = _advance(inp, 0, cut, inp["x"])
    tail = _advance(inp, cut, blocks, head["x"])
    split = {key: np.concatenate([head[key], tail[key]]) for key in ("primitive", "state", "fast", "starts")}
    split["x"] = tail["x"]
    _assert_agree(split, ref, s.stride)


def test_block_starts_match_a_list_of_every_start() -> None:
    """The runs of block starts against a plain list of ``(point, state)`` under the engine's operations (runs
    of blocks added, cut before a point, dropped before a start): the same last start at or before any point."""
    rng = np.random.default_rng(7)
    runs, plain = BlockStarts(), []
    point = 0
    for _ in range(300):
        action = rng.integers(3)
        if action == 0 or not plain:
            step, count = int(rng.choice([1, 32])), int(rng.integers(1, 6))
            states = rng.normal(size=(count, 3))
            runs.add(point, step, states)
            plain += [(point + i * step, states[i]) for i in range(count)]
            point += step * count
        elif action == 1:
            point = int(rng.integers(plain[0][0], point + 1))
            runs.keep_before(point)
            plain = [item for item in plain if item[0] < point]
        else:
            start = plain[int(rng.integers(len(plain)))][0]
            runs.drop_before(start)
            plain = [item for item in plain if item[0] >= start]
        for probe in range(max(plain[0][0] - 2, 0) if plain else 0, point + 3):
            expected = next((item for item in reversed(plain) if item[0] <= probe), None)
            got = runs.last_at(probe)
            assert (got is None) == (expected is None)
            if got is not None:
                assert got[0] == expected[0] and np.array_equal(got[1], expected[1])
