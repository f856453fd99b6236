"""The lockstep and realtime schedules, in-process without DDS (DESIGN 4)."""

import pytest

from mr_runtime.schedule import LockstepSchedule, RealtimeSchedule, Samples

H = 1e-3


def run(sched: RealtimeSchedule, ticks: list[float], step_s: float = 0.0) -> list[int]:
    """Drive the schedule with tick times; every step takes ``step_s``; return the step indices run."""
    ran = []
    for now in ticks:
        for k in sched.take(now):
            sched.begin(k, now)
            now += step_s
            sched.end(k, now)
            ran.append(k)
    return ran


def test_lockstep_fires_when_every_input_holds_a_message():
    s = LockstepSchedule(["a", "b"], steps=2)
    assert not s.ready()
    s.push("a", 1.0)
    assert not s.ready() and s.waiting_for() == ["b"] and s.pending()
    s.push("b", 2.0)
    s.push("a", 3.0)
    assert s.ready() and s.pop() == {"a": 1.0, "b": 2.0}
    s.advance()
    assert not s.ready() and s.waiting_for() == ["b"]
    s.push("b", 4.0)
    assert s.pop() == {"a": 3.0, "b": 4.0}
    s.advance()
    assert s.finished


def test_lockstep_node_without_inputs_never_fires_on_inputs():
    s = LockstepSchedule([])
    assert not s.ready() and not s.finished  # steps = 0: until stopped


def test_realtime_on_time_steps_are_neither_late_nor_caught_up():
    s = RealtimeSchedule(H, max_catchup=5, steps=100)
    s.start(10.0)
    ran = run(s, [10.0 + k * H + 1e-5 for k in range(100)], step_s=1e-4)
    assert ran == list(range(100)) and s.finished
    assert s.counts() == {"steps_due": 100, "steps_run": 100, "late": 0, "caught_up": 0, "skipped": 0,
                          "deadline_miss_rate": 0.0}


def test_realtime_late_tick_is_caught_up_with_the_schedule_kept():
    s = RealtimeSchedule(H, max_catchup=5)
    s.start(0.0)
    ticks = [k * H for k in range(10)] + [13.5 * H] + [k * H for k in range(14, 20)]
    ran = run(s, ticks, step_s=1e-5)
    assert ran == list(range(20))  # nothing lost: steps 10..13 ran back to back in the late tick
    c = s.counts()
    assert c["caught_up"] == 3 and c["skipped"] == 0 and c["steps_run"] == 20
    assert c["late"] == 3  # steps 10, 11 and 12 finished after their deadlines; 13 within its own
    assert s.next_due() == pytest.approx(20 * H)  # the schedule did not drift


def test_realtime_backlog_beyond_max_catchup_is_skipped_and_the_index_jumps():
    s = RealtimeSchedule(H, max_catchup=2)
    s.start(0.0)
    assert run(s, [0.0, 1e-3]) == [0, 1]
    ks = s.take(10.2e-3)  # steps 2..10 are due: 9 > max_catchup + 1
    assert ks == [8, 9, 10]
    assert s.skipped == 6 and s.caught_up == 2
    for k in ks:
        s.begin(k, 10.2e-3)
        s.end(k, 10.3e-3)
    assert s.k == 11 and s.due_count == 11
    assert s.counts()["deadline_miss_rate"] == pytest.approx(6 / 11)


def test_realtime_due_steps_are_counted_exactly_whatever_the_ticks():
    """steps run + skipped = steps due, for any tick pattern (the identity the graph tests check)."""
    import random

    rng = random.Random(3)
    s = RealtimeSchedule(H, max_catchup=4, steps=5000)
    s.start(0.0)
    now = 0.0
    while not s.finished:
        now += rng.choice([0.2e-3, 1e-3, 1e-3, 1e-3, 3e-3, 12e-3])
        run(s, [now], step_s=rng.choice([1e-5, 4e-4, 2e-3]))
    c = s.counts()
    assert c["steps_run"] + c["skipped"] == c["steps_due"] == 5000


def test_realtime_start_lateness_is_recorded_from_the_due_time():
    s = RealtimeSchedule(H, max_catchup=5)
    s.start(1.0)
    run(s, [1.0003])
    assert s.start_lateness.values()[0] == pytest.approx(3e-4)


def test_realtime_refuses_bad_settings():
    with pytest.raises(ValueError, match="h = 0"):
        RealtimeSchedule(0.0, 5)
    with pytest.raises(ValueError, match="max_catchup"):
        RealtimeSchedule(H, -1)


def test_realtime_nothing_due_before_start():
    s = RealtimeSchedule(H, 5)
    assert s.take(123.0) == [] and not s.started
    s.start(200.0)
    assert s.take(199.0) == []


def test_samples_keep_the_last_values_in_fixed_memory():
    s = Samples(size=4)
    assert len(s) == 0 and s.values().size == 0
    for v in range(6):
        s.append(float(v))
    assert len(s) == 4 and s.values().tolist() == [2.0, 3.0, 4.0, 5.0] and s.values(last=2).tolist() == [4.0, 5.0]
