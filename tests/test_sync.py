"""The controller's sample matching and the reference node's send schedule (pure, no DDS)."""
from __future__ import annotations

import numpy as np
import pytest

from spline_controller.sync import ReferenceSchedule, SampleSync


# -- SampleSync -----------------------------------------------------------------------------------
def test_a_state_is_matched_with_the_reference_of_its_own_sample_time_whichever_comes_first():
    sync = SampleSync()
    assert sync.add_reference(0.0, np.array([1.0])) is None
    t, x, r = sync.add_state(0.0, np.array([5.0]))
    assert (t, x[0], r[0]) == (0.0, 5.0, 1.0)
    assert sync.add_state(0.01, np.array([6.0])) is None  # its reference comes second
    t, x, r = sync.add_reference(0.01, np.array([2.0]))
    assert (t, x[0], r[0]) == (0.01, 6.0, 2.0)
    assert sync.counters == {"matched": 2, "states_dropped": 0, "references_dropped": 0}


def test_a_state_superseded_before_its_reference_is_dropped_and_counted():
    sync = SampleSync()
    assert sync.add_state(0.0, np.array([1.0])) is None
    assert sync.add_state(0.0, np.array([1.0])) is None  # a repeat of x_0 replaces it
    assert sync.counters["states_dropped"] == 1
    assert sync.add_reference(0.0, np.array([3.0]))[0] == 0.0


def test_references_are_kept_up_to_the_horizon_and_consumed_up_to_the_matched_time():
    sync = SampleSync(horizon=4)
    for k in range(6):  # sample times are exact products k * dt on every node; dt = 1/8 here
        sync.add_reference(k * 0.125, np.array([float(k)]))
    assert sync.counters["references_dropped"] == 2  # r(t_0), r(t_1) fell out
    assert sync.add_state(0.125, np.array([0.0])) is None
    t, _, r = sync.add_state(0.375, np.array([0.0]))
    assert (t, r[0]) == (0.375, 3.0)
    assert sync.add_state(0.25, np.array([0.0])) is None  # consumed with t_3's match
    with pytest.raises(ValueError, match="horizon"):
        SampleSync(horizon=0)


# -- ReferenceSchedule ----------------------------------------------------------------------------
def test_each_reference_sample_is_sent_once_and_the_lookahead_runs_ahead_of_the_state():
    sched = ReferenceSchedule(lookahead=3)
    assert list(sched.on_state(0)) == [0, 1, 2, 3]
    assert list(sched.on_state(1)) == [4]
    assert list(sched.on_state(2)) == [5]
    assert list(sched.on_state(7)) == [7, 8, 9, 10]  # states 3..6 never arrived: 6 is not sent late
    sent = [0, 1, 2, 3, 4, 5, 7, 8, 9, 10]
    assert sched.last_sent == max(sent) and sched.resent == 0


def test_a_repeated_state_gets_its_own_reference_again_and_nothing_else():
    sched = ReferenceSchedule(lookahead=10)
    assert list(sched.on_state(0)) == list(range(11))
    assert list(sched.on_state(0)) == [0]  # the plant repeats x_0 until u_0 arrives
    assert list(sched.on_state(0)) == [0]
    assert sched.resent == 2
    assert list(sched.on_state(1)) == [11]  # the schedule goes on where it was
    assert list(sched.on_state(1)) == [1]
    assert sched.last_sent == 11 and sched.resent == 3


def test_lookahead_zero_sends_the_current_sample_only():
    sched = ReferenceSchedule(lookahead=0)
    assert [list(sched.on_state(k)) for k in range(3)] == [[0], [1], [2]]
    with pytest.raises(ValueError, match="lookahead"):
        ReferenceSchedule(lookahead=-1)
