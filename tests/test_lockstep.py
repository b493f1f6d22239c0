"""The plant node's bookkeeping without DDS: latency log, lockstep resend rule, safe-command rule."""
from __future__ import annotations

import math

import numpy as np
import pytest

from spline_plant.lockstep import GateAction, LatencyLog, LockstepRetry, RetryAction, StartGate
from spline_plant.stepper import PlantStepper, StepperConfig, safe_command_values


# -- LatencyLog ---------------------------------------------------------------------------------
def test_latency_percentiles_equal_numpys_on_known_data():
    rng = np.random.default_rng(7)
    n = 501
    sent = np.cumsum(rng.uniform(1e-3, 2e-3, n))
    lat = rng.exponential(2e-4, n)
    log = LatencyLog(n)
    for k in range(n):
        assert log.record_sent(k, sent[k])
        assert log.record_command(k, sent[k] + lat[k])
    assert log.count == n
    np.testing.assert_allclose(log.latencies, lat, rtol=0, atol=1e-15)
    ms = log.latencies * 1e3
    assert log.summary() == {"latency_ms_p50": float(np.percentile(ms, 50)),
                             "latency_ms_p99": float(np.percentile(ms, 99)), "latency_ms_max": float(ms.max())}
    assert log.summary()["latency_ms_max"] == pytest.approx(lat.max() * 1e3)


def test_latency_of_small_known_set():
    log = LatencyLog(4)
    for k, (t_sent, t_cmd) in enumerate([(0.0, 0.001), (1.0, 1.003), (2.0, 2.002), (3.0, 3.010)]):
        log.record_sent(k, t_sent)
        log.record_command(k, t_cmd)
    s = log.summary()
    assert s["latency_ms_p50"] == pytest.approx(2.5)  # median of 1, 3, 2, 10 ms
    assert s["latency_ms_max"] == pytest.approx(10.0)
    assert s["latency_ms_p99"] == pytest.approx(float(np.percentile([1.0, 3.0, 2.0, 10.0], 99)))


def test_latency_counts_from_the_first_send_and_each_sample_once():
    log = LatencyLog(3)
    assert log.last_sent == -1
    assert not log.record_command(0, 0.5)  # x_0 not sent yet: nothing to measure
    assert log.record_sent(0, 1.0)
    assert not log.record_sent(0, 2.0)  # a resend does not restart the clock
    assert not log.record_command(1, 2.5)  # x_1 not sent yet
    assert log.record_command(0, 3.0)
    assert not log.record_command(0, 3.1)  # a second command for t_0
    np.testing.assert_array_equal(log.latencies, [2.0])
    assert log.record_sent(1, 4.0) and log.record_sent(2, 5.0) and log.last_sent == 2
    assert log.record_command(2, 5.5)  # x_1's command never came, x_2's did
    assert not log.record_command(1, 6.0)  # older than a measured sample: ignored
    np.testing.assert_array_equal(log.latencies, [2.0, 0.5])


def test_latency_summary_is_empty_without_measurements():
    log = LatencyLog(10)
    log.record_sent(0, 0.0)
    assert log.summary() == {} and log.count == 0


# -- LockstepRetry ------------------------------------------------------------------------------
def drive(retry: LockstepRetry, tick: float, until: float) -> list[tuple[float, RetryAction]]:
    """Poll on a timer of period ``tick`` while no command comes, resending as told (the node's
    loop); the actions other than WAIT, with their times, up to the first GIVE_UP."""
    events = []
    for i in range(1, int(until / tick) + 1):
        now = i * tick
        action = retry.poll(now)
        if action is RetryAction.RESEND:
            retry.sent(now)
        if action is not RetryAction.WAIT:
            events.append((now, action))
        if action is RetryAction.GIVE_UP:
            break
    return events


def test_resend_exactly_after_each_timeout_then_give_up_after_n_resends():
    retry = LockstepRetry(timeout=1.0, max_retries=3, now=0.0)
    events = drive(retry, tick=0.25, until=20.0)
    # a resend at the first tick past each timeout (1.0 after a send is not past it), then give up
    assert events == [(1.25, RetryAction.RESEND), (2.5, RetryAction.RESEND), (3.75, RetryAction.RESEND),
                      (5.0, RetryAction.GIVE_UP)]
    assert retry.retries == 3 and retry.retransmits == 3


def test_poll_waits_until_the_timeout_has_passed_since_the_latest_send():
    retry = LockstepRetry(timeout=2.0, max_retries=1, now=10.0)
    assert retry.poll(11.0) is RetryAction.WAIT
    retry.sent(11.5)  # the first send of x_k restarts the wait
    assert retry.poll(13.5) is RetryAction.WAIT
    assert retry.poll(math.nextafter(13.5, math.inf)) is RetryAction.RESEND
    assert retry.poll(13.6) is RetryAction.GIVE_UP  # the caller did not resend: the wait is not restarted
    assert retry.poll(13.7) is RetryAction.GIVE_UP  # and stays given up until the plant advances
    assert retry.retransmits == 1


def test_advancing_resets_the_resends_of_the_sample_not_the_run_total():
    retry = LockstepRetry(timeout=1.0, max_retries=2, now=0.0)
    assert [a for _, a in drive(retry, 0.5, 10.0)] == [RetryAction.RESEND, RetryAction.RESEND, RetryAction.GIVE_UP]
    retry.advanced()
    retry.sent(10.0)
    assert retry.retries == 0 and retry.retransmits == 2
    assert retry.poll(11.5) is RetryAction.RESEND and retry.retries == 1 and retry.retransmits == 3


def test_zero_retries_gives_up_at_the_first_timeout():
    retry = LockstepRetry(timeout=1.0, max_retries=0, now=0.0)
    assert drive(retry, 0.25, 10.0) == [(1.25, RetryAction.GIVE_UP)]
    assert retry.retransmits == 0


def test_timeout_must_be_positive():
    with pytest.raises(ValueError, match="timeout"):
        LockstepRetry(timeout=0.0, max_retries=5, now=0.0)


# -- safe_command -------------------------------------------------------------------------------
def test_a_single_safe_value_applies_to_every_input():
    assert safe_command_values([0.0], ("a", "b", "c")) == (0.0, 0.0, 0.0)
    assert safe_command_values([1.5], ("a", "b")) == (1.5, 1.5)
    assert safe_command_values([2.0], ("u",)) == (2.0,)


def test_one_safe_value_per_input_is_taken_as_given():
    assert safe_command_values([1.0, -2.0], ("elevator", "throttle")) == (1.0, -2.0)
    assert safe_command_values((1, 2, 3), ("a", "b", "c")) == (1.0, 2.0, 3.0)


@pytest.mark.parametrize("values", [[1.0, 2.0], [], [1.0, 2.0, 3.0, 4.0]])
def test_a_safe_command_of_another_length_names_the_field_the_length_and_the_inputs(values):
    with pytest.raises(ValueError) as exc:
        safe_command_values(values, ("elevator", "aileron", "throttle"))
    msg = str(exc.value)
    assert msg.startswith("safe_command:")
    assert "expected 3 values" in msg and "elevator, aileron, throttle" in msg
    assert f"got {len(values)}" in msg


def test_a_two_value_safe_command_for_one_input_is_rejected():
    with pytest.raises(ValueError, match=r"^safe_command: expected 1 value, one per input \(u\)"):
        safe_command_values([1.0, 2.0], ("u",))


@pytest.mark.parametrize("values", [[math.nan], [0.0, math.inf], [-math.inf, 1.0]])
def test_a_non_finite_safe_command_is_rejected_naming_the_field(values):
    with pytest.raises(ValueError, match=r"^safe_command: must be finite.*inputs: a, b"):
        safe_command_values(values, ("a", "b"))


class _Integrator:
    """``xdot = u`` with two states and two inputs (what :class:`PlantStepper` uses of a plant)."""

    n_states = n_inputs = 2

    def step(self, t, x, u, h, substeps):
        return x + h * substeps * np.asarray(u)

    def output(self, x):
        return x.copy()


def test_the_resolved_safe_command_is_what_the_stepper_applies():
    safe = safe_command_values([0.25], ("a", "b"))
    st = PlantStepper(_Integrator(), [0.0, 0.0], StepperConfig(0.5, 1, 1.0, 0.0, safe))
    st.advance()  # no command ever arrived: the safe command is held
    np.testing.assert_array_equal(st.applied, [0.25, 0.25])
    np.testing.assert_array_equal(st.x, [0.125, 0.125])
    assert st.counters["safe_steps"] == 1


# ------------------------------------------------------------------------------ StartGate
def test_the_gate_opens_only_with_every_peer_and_the_named_nodes() -> None:
    gate = StartGate(3, 1, ("recorder", "controller"), timeout=10.0, now=0.0)
    names = {"recorder", "controller", "reference"}
    assert gate.poll(3, 1, names, now=1.0) is GateAction.START
    assert gate.poll(2, 1, names, now=1.0) is GateAction.WAIT  # a subscriber short
    assert gate.poll(3, 0, names, now=1.0) is GateAction.WAIT  # the controller's writer not seen yet
    # three subscribers, but one of them is a `ros2 topic echo`, not the recorder
    assert gate.poll(3, 1, {"echo", "controller", "reference"}, now=1.0) is GateAction.WAIT


def test_the_gate_gives_up_after_its_timeout_and_says_what_is_missing() -> None:
    gate = StartGate(3, 1, ("recorder",), timeout=10.0, now=5.0)
    assert gate.poll(1, 0, {"echo"}, now=15.0) is GateAction.WAIT  # exactly at the deadline: still waiting
    assert gate.poll(1, 0, {"echo"}, now=15.001) is GateAction.GIVE_UP
    assert gate.poll(3, 1, {"recorder"}, now=99.0) is GateAction.START  # peers present win over the clock
    msg = gate.shortfall(1, 0, {"echo"})
    assert msg == ("after 10.0 s: 1 of 3 subscribers on /plant/state (missing ['recorder']), "
                   "0 of 1 publishers on /controller/command")


def test_a_gate_with_nothing_to_wait_for_opens_at_once() -> None:
    assert StartGate(0, 0, (), timeout=0.0, now=0.0).poll(0, 0, frozenset(), now=0.0) is GateAction.START


# -- command_timeout ----------------------------------------------------------------------------
@pytest.mark.parametrize("dt, timeout", [(0.01, 0.2), (0.001, 0.2), (0.001, 0.02), (0.1, 0.3), (0.01, 0.0),
                                         (1.0 / 3.0, 1.0)])
def test_no_command_is_held_longer_than_command_timeout(dt, timeout):
    from spline_plant.models import make_model
    from spline_plant.stepper import LATE, ON_TIME, SAFE

    cfg = StepperConfig(dt=dt, substeps=1, duration=100 * dt, command_timeout=timeout, safe_command=(0.0,))
    st = PlantStepper(make_model("scalar_affine"), [0.1], cfg)
    for _ in range(7):  # a few on-time steps, then the controller falls silent after t_7's command
        assert st.command(st.t, [1.0])
        assert st.advance() == ON_TIME
    t_cmd = st.t
    assert st.command(t_cmd, [2.0])
    statuses = [st.advance() for _ in range(round(timeout / dt) + 5)]
    held = round(timeout / dt)  # periods from t_cmd to the end of the last interval it is held over
    assert statuses[0] == ON_TIME
    assert statuses[1:held] == [LATE] * (held - 1)
    assert set(statuses[max(held, 1):]) == {SAFE}
    assert st.counters["safe_steps"] == len(statuses) - max(held, 1)
    assert st.counters["deadline_misses"] == len(statuses) - 1
    # a fresh command ends the safe rule at once
    assert st.command(st.t, [3.0]) and st.advance() == ON_TIME
