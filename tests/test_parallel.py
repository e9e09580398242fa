"""planner.parallel: independent pieces of a plan on forked processes."""
import os
import time

import pytest

from planner.parallel import PlanningProcessDied, beside, map_forked

PARENT = os.getpid()
ITEM_S = 0.1     # long enough that every forked process gets items before the parent takes them all


def _square_and_pid(x):
    time.sleep(ITEM_S)
    return x * x, os.getpid()


@pytest.mark.parametrize("processes", [1, 2, 3])
def test_results_come_back_in_order_from_other_processes(processes):
    got = map_forked(_square_and_pid, range(7), processes)
    assert [v for v, _ in got] == [x * x for x in range(7)]
    pids = {pid for _, pid in got}
    assert len(pids) == processes and PARENT in pids


def test_unequal_items_keep_every_process_busy():
    # one long item and short ones: while one process is on the long item, the other takes the
    # rest (a fixed split would leave half of the short ones queued behind the long one)
    def item(x):
        time.sleep(2.0 if x == 0 else 0.05)
        return os.getpid()

    pids = map_forked(item, range(9), 2)
    assert pids.count(pids[0]) == 1 and len(set(pids)) == 2


def test_progress_reaches_the_total():
    seen = []
    map_forked(_square_and_pid, range(5), 2, progress=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (5, 5) and all(t == 5 and 0 < d <= 5 for d, t in seen)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)


def _fails_in_a_child(x):
    time.sleep(ITEM_S)
    if os.getpid() != PARENT:
        raise ValueError(f"item {x} failed")
    return x


def test_an_exception_in_a_child_is_raised_as_itself_with_its_traceback():
    with pytest.raises(ValueError, match="item .* failed") as e:
        map_forked(_fails_in_a_child, range(4), 2)
    assert any("forked planning process" in n and "_fails_in_a_child" in n for n in e.value.__notes__)


def _dies_in_a_child(x):
    time.sleep(ITEM_S)
    if os.getpid() != PARENT:
        os._exit(3)
    return x


def test_a_child_that_dies_is_a_named_error_not_a_short_list():
    with pytest.raises(PlanningProcessDied, match="exit code 3"):
        map_forked(_dies_in_a_child, range(4), 2)


def test_one_item_or_one_process_runs_here():
    assert map_forked(_square_and_pid, [3], 4) == [(9, PARENT)]
    assert map_forked(_square_and_pid, [], 2) == []


def _unpicklable_in_a_child(x):
    time.sleep(ITEM_S)
    return x if os.getpid() == PARENT else (lambda: x)


def test_a_result_that_does_not_pickle_is_a_named_error():
    with pytest.raises(PlanningProcessDied, match="could not send its results"):
        map_forked(_unpicklable_in_a_child, range(4), 2)


def _counts_to_three(progress):
    for done in (1, 2, 3):
        time.sleep(ITEM_S)
        progress(done, 3)
    return os.getpid()


def test_beside_computes_in_another_process_while_this_one_works():
    seen = []
    with beside(_counts_to_three, 2) as job:
        started = os.getpid()        # this process's own work, meanwhile
        pid = job.result(lambda done, total: seen.append((done, total)))
    assert started == PARENT and pid != PARENT
    assert seen[-1] == (3, 3) and [d for d, _ in seen] == sorted(d for d, _ in seen)


def test_map_forked_beside_a_running_child_solves_every_item():
    # the child of `beside` ends while map_forked's processes work: every item done, once
    for _ in range(3):
        with beside(lambda progress: time.sleep(0.3) or os.getpid(), 2) as job:
            got = map_forked(_square_and_pid, range(12), 2)
            assert job.result() != PARENT
        assert [v for v, _ in got] == [x * x for x in range(12)]


def _started_by(x):
    time.sleep(0.25)
    return os.getpid(), time.monotonic()


def test_map_forked_leaves_a_computing_beside_child_its_process():
    # 2 processes, one of them the beside child's for its first 1.5 s: until then one forked
    # process takes the items and this one only waits; then this one takes items too
    with beside(lambda progress: time.sleep(1.5) or time.monotonic(), 2) as job:
        got = map_forked(_started_by, range(16), 2)
        beside_done = job.result()
    here = [t for pid, t in got if pid == PARENT]
    assert len(got) == 16 and len({pid for pid, _ in got}) == 2
    assert here and min(here) - 0.25 >= beside_done - 1e-3


def test_beside_on_one_process_is_the_plain_call_at_result():
    calls = []

    def fn(progress):
        calls.append("fn")
        return _counts_to_three(progress)

    seen = []
    with beside(fn, 1) as job:
        calls.append("work")
        assert job.result(lambda done, total: seen.append(done)) == PARENT
    assert calls == ["work", "fn"] and seen == [1, 2, 3]


def test_beside_raises_the_childs_exception_as_itself():
    def fails(progress):
        raise ValueError("the averaging failed")

    with pytest.raises(ValueError, match="the averaging failed") as e, beside(fails, 2) as job:
        job.result()
    assert any("forked planning process" in n for n in e.value.__notes__)


def test_leaving_beside_on_an_error_ends_its_child():
    with pytest.raises(RuntimeError, match="the relaxation failed"), beside(lambda p: time.sleep(60), 2) as job:
        child = job._proc
        raise RuntimeError("the relaxation failed")
    assert not child.is_alive() and child.exitcode is not None


def _without_timings(doc):
    """A plan's JSON without what depends on the clock."""
    if isinstance(doc, dict):
        return {k: _without_timings(v) for k, v in doc.items()
                if "time" not in k and "timing" not in k and k not in ("solve_s", "build")}
    if isinstance(doc, list):
        return [_without_timings(v) for v in doc]
    return doc


@pytest.mark.slow     # two quick plans: 30 s
def test_a_plan_on_two_processes_is_the_plan_of_one():
    """compute_plan's schedule (the averaging sweep and the periodic method up to its best cycle
    beside the relaxation, the periodic checks beside its sweep, the curves split) changes the
    time, not the plan: the quick plan of every method, F4PM at theta 0, is the same on 1 and 2
    processes, number for number."""
    from aircraft.registry import facts
    from aircraft.tables import load_model
    from planner.plan import QUICK_N_ENERGIES, PlanRequest, compute_plan

    model = load_model("F4PM")
    req = PlanRequest(theta_N_per_s=0.0, energy_range_m=facts("F4PM").energy_range_m, quick=True,
                      n_energies=QUICK_N_ENERGIES)
    one, two = (compute_plan(model, req, processes=n) for n in (1, 2))
    assert one.periodic is not None and one.relaxation is not None and one.averaging is not None
    assert _without_timings(one.to_json()) == _without_timings(two.to_json())
