"""The local pool's dispatch of sweep cases: the cases of one TVMS table set to one worker, whatever the order of
the axes, every case run once, the workers kept busy, and a dead worker's cases taken by the others."""

from __future__ import annotations

import os
from collections import defaultdict
from typing import Any

import pytest

from pg_sim_ros.apps.sweep.case import CaseTask, tables_key
from pg_sim_ros.apps.sweep.runner import _Dispatch, _local_results
from pg_sim_ros.apps.sweep.spec import parse_spec

PITS = [0.05, 0.1, 0.15, 0.2]
SPEEDS = [700, 950, 1234, 1500]


def tasks_of(axes: dict[str, Any]) -> list[CaseTask]:
    spec = parse_spec({"duration": 0.1, "settle": 0.0, "axes": axes})
    return [CaseTask(case_id=c.case_id, base=spec.base, overrides=c.overrides, duration=spec.duration,
                     settle=spec.settle, fmt="npz", out="/nonexistent") for c in spec.cases()]


def drain(dispatch: _Dispatch, workers: int, die: dict[int, int] | None = None) -> dict[int, list[CaseTask]]:
    """Run the dispatch with cases of equal length, the workers finishing in turn; ``die`` maps a worker to the
    number of cases after which it dies (its next case is handed back)."""
    done: dict[int, list[CaseTask]] = defaultdict(list)
    alive = set(range(workers))
    while alive:
        for worker in sorted(alive):
            task = dispatch.next_for(worker)
            if task is None:
                alive.discard(worker)
            elif die and len(done[worker]) == die.get(worker):
                dispatch.retire(worker, task)
                alive.discard(worker)
            else:
                done[worker].append(task)
    return done


@pytest.mark.parametrize("axes", [{"fault.r": PITS, "operating.sun_speed_rpm": SPEEDS},
                                  {"operating.sun_speed_rpm": SPEEDS, "fault.r": PITS}],
                         ids=["pit-major", "speed-major"])
def test_cases_of_one_table_set_go_to_one_worker_in_either_axis_order(axes: dict[str, Any]) -> None:
    tasks = tasks_of(axes)
    done = drain(_Dispatch(tasks, 2), 2)
    assert sorted(t.case_id for run in done.values() for t in run) == [t.case_id for t in tasks]
    owners = defaultdict(set)
    for worker, run in done.items():
        for task in run:
            owners[tables_key(task)].add(worker)
    assert len(owners) == 4 and all(len(w) == 1 for w in owners.values())   # 4 table builds, not 8
    assert sorted(len(run) for run in done.values()) == [8, 8]
    for run in done.values():   # a worker runs its groups one after the other, each in the spec's order
        keys = [tables_key(t) for t in run]
        assert [k for i, k in enumerate(keys) if i == 0 or keys[i - 1] != k] == list(dict.fromkeys(keys))
        for key in set(keys):
            ids = [t.case_id for t in run if tables_key(t) == key]
            assert ids == sorted(ids)


def test_one_table_set_is_split_so_that_every_worker_runs() -> None:
    tasks = tasks_of({"operating.sun_speed_rpm": [600, 700, 800, 900, 1000, 1100, 1200]})
    done = drain(_Dispatch(tasks, 3), 3)
    assert sorted(t.case_id for run in done.values() for t in run) == [t.case_id for t in tasks]
    assert len(done) == 3 and max(len(run) for run in done.values()) <= 4


def test_a_case_that_breaks_a_rule_is_dispatched_alone() -> None:
    tasks = tasks_of({"fault.planet": [1, 4, 2]})   # the paper set has 3 planets: case 1 fails on its worker
    done = drain(_Dispatch(tasks, 2), 2)
    assert sorted(t.case_id for run in done.values() for t in run) == ["case_0000", "case_0001", "case_0002"]


def test_a_dead_workers_cases_go_to_the_others() -> None:
    tasks = tasks_of({"fault.r": PITS[:2], "operating.sun_speed_rpm": SPEEDS})
    dispatch = _Dispatch(tasks, 2)
    done = drain(dispatch, 2, die={0: 1})
    assert len(done[0]) == 1 and len(done[1]) == 7
    assert sorted(t.case_id for run in done.values() for t in run) == [t.case_id for t in tasks]
    assert dispatch.unassigned() == []


def fake_case(task: CaseTask) -> dict[str, Any]:
    """A case that only says which process ran it; case_0005's worker dies."""
    if task.case_id == "case_0005":
        os._exit(3)
    return {"case": task.case_id, "status": "ok", "pid": os.getpid(), "key": tables_key(task)}


def test_local_pool_runs_each_table_set_in_one_process_and_survives_a_dead_worker() -> None:
    tasks = tasks_of({"operating.sun_speed_rpm": SPEEDS[:3], "fault.r": PITS[:3]})
    rows = {row["case"]: row for row in _local_results(tasks, 2, run=fake_case)}
    assert sorted(rows) == [t.case_id for t in tasks]
    assert rows["case_0005"]["status"] == "failed" and "worker failed" in rows["case_0005"]["error"]
    ok = [row for row in rows.values() if row["status"] == "ok"]
    assert len(ok) == 8
    pids = defaultdict(set)
    for row in ok:
        pids[row["key"]].add(row["pid"])
    # every table set in one process, except the set whose worker died: the survivor took its last cases
    assert sum(len(p) == 1 for p in pids.values()) >= 2 and len({pid for p in pids.values() for pid in p}) == 2
