"""The graph's protocols without DDS: flow control, start gate, stall watch, join buffer, and
the flow-controlled sender composed of them."""

import subprocess
import sys

import pytest

from ebf_identifier.core.clock import ns as t
from ebf_identifier.protocols import AckWindow
from ebf_identifier.protocols import GO
from ebf_identifier.protocols import JoinBuffer
from ebf_identifier.protocols import StallActions
from ebf_identifier.protocols import StallWatch
from ebf_identifier.protocols import StartGate
from ebf_identifier.protocols import TIMEOUT
from ebf_identifier.protocols import WAIT
from ebf_identifier.protocols.sender import Ack
from ebf_identifier.protocols.sender import Decision
from ebf_identifier.protocols.sender import FlowSender
from ebf_identifier.protocols.sender import POLL_NS


def test_protocols_import_no_rclpy():
    code = ('import sys; import ebf_identifier.protocols; '
            'bad = [m for m in ("rclpy", "rcl_interfaces", "yaml") if m in sys.modules]; '
            'print(",".join(bad)); sys.exit(1 if bad else 0)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert out.returncode == 0, f'protocols imported {out.stdout.strip()} {out.stderr}'


# ------------------------------------------------------------------ AckWindow
def pump(window, start, stop):
    """Send while the window allows, from ``start``; return the next index not sent."""
    k = start
    while k < stop and window.can_send(k):
        window.sent(k)
        k += 1
    return k


def test_window_sends_at_most_window_ahead_and_each_ack_opens_it():
    w = AckWindow(3)
    assert w.all_acked and w.can_send(0)
    nxt = pump(w, 0, 100)
    assert nxt == 3 and w.unacked == 3 and not w.all_acked
    assert w.ack(0) and w.acked == 0
    assert pump(w, nxt, 100) == 4
    assert w.ack(3) and w.all_acked and w.unacked == 0


def test_window_counts_from_the_first_sample_sent_before_any_ack():
    w = AckWindow(2)
    assert pump(w, 500, 1000) == 502          # a replay that starts at sample 500


@pytest.mark.parametrize('rogue', [10 ** 9, 3, -1, 7], ids=['far_future', 'ahead_of_last_sent',
                                                           'negative', 'never_sent'])
def test_an_ack_of_a_sample_never_sent_is_ignored_and_counted(rogue):
    w = AckWindow(4)
    for k in (0, 1, 2, 5, 6):                  # 3, 4 never sent (a gap), nothing past 6
        w.sent(k)
    if rogue == 3:
        w = AckWindow(4)
        for k in (0, 1, 2):
            w.sent(k)
    before = (w.acked, w.unacked, w.can_send(w.last_sent + 1))
    assert not w.ack(rogue)
    assert w.rogue == 1
    assert (w.acked, w.unacked, w.can_send(w.last_sent + 1)) == before
    assert not w.all_acked                      # a rogue ack cannot end the run


def test_a_rogue_ack_cannot_open_a_full_window_but_the_real_one_does():
    w = AckWindow(2)
    nxt = pump(w, 0, 10)
    assert not w.can_send(nxt)
    assert not w.ack(int(1e9)) and not w.can_send(nxt)
    assert w.ack(1) and w.can_send(nxt)


def test_acks_out_of_order_an_older_one_changes_nothing():
    w = AckWindow(8)
    pump(w, 0, 8)
    assert w.ack(5) and w.acked == 5 and w.unacked == 2
    assert not w.ack(2) and w.acked == 5 and w.stale == 1 and w.rogue == 0
    assert not w.ack(5) and w.stale == 2
    assert w.ack(7) and w.all_acked


def test_an_ack_acknowledges_everything_before_it_across_gaps():
    w = AckWindow(100)
    for k in (0, 1, 2, 10, 11, 20):
        w.sent(k)
    assert w.unacked == 6
    assert w.ack(11) and w.unacked == 1
    assert not w.ack(15) and w.rogue == 1       # inside the gap: never sent
    assert w.ack(20) and w.all_acked


def test_indices_sent_must_increase():
    w = AckWindow(2)
    w.sent(4)
    with pytest.raises(ValueError, match='sample 4 sent after sample 4'):
        w.sent(4)
    with pytest.raises(ValueError, match='window: expected >= 1, got 0'):
        AckWindow(0)


# ------------------------------------------------------------------ StartGate
S, E = 'on /ebf/plant/sample', 'on /ebf/identifier/estimate'


def test_gate_goes_after_the_counts_held_for_the_settle_time():
    gate = StartGate({S: 2, E: 1}, settle_ns=t(0.5), timeout_ns=t(30.0))
    assert gate.update(t(0.0), {S: 1, E: 1}) == WAIT
    assert gate.reason == f'1/2 {S}, 1/1 {E}'
    assert gate.update(t(1.0), {S: 2, E: 1}) == WAIT       # settle starts now
    assert gate.update(t(1.4), {S: 2, E: 1}) == WAIT
    assert gate.update(t(1.5), {S: 2, E: 1}) == GO
    assert gate.update(t(99.0), {}) == GO                   # final


def test_gate_a_count_that_drops_restarts_the_settle_time():
    gate = StartGate({S: 1}, settle_ns=t(0.5), timeout_ns=t(30.0))
    gate.update(t(0.0), {S: 1})
    gate.update(t(0.4), {S: 0})
    assert gate.update(t(0.6), {S: 1}) == WAIT
    assert gate.update(t(1.0), {S: 1}) == WAIT
    assert gate.update(t(1.1), {S: 1}) == GO


def test_gate_times_out_naming_the_counts():
    gate = StartGate({S: 2, E: 1}, settle_ns=t(0.5), timeout_ns=t(3.0))
    assert gate.update(t(10.0), {S: 1}) == WAIT             # the clock starts at the first update
    assert gate.update(t(12.9), {S: 1}) == WAIT
    assert gate.update(t(13.0), {S: 1}) == TIMEOUT
    assert gate.reason == f'1/2 {S}, 0/1 {E}'
    assert gate.update(t(14.0), {S: 2, E: 1}) == TIMEOUT    # final


def test_gate_with_nothing_required_goes_after_the_settle_time_only():
    gate = StartGate({S: 0}, settle_ns=t(0.0), timeout_ns=t(0.0))
    assert gate.update(t(5.0), {}) == GO


# ------------------------------------------------------------------ StallWatch
def test_stall_publishes_the_resume_once_then_trickles_every_period():
    w = StallWatch(stall_timeout_ns=t(0.5), trickle_period_ns=t(0.25), ack_timeout_ns=t(10.0))
    assert w.poll(t(0.0)) == StallActions()                 # not started
    w.start(t(0.0))
    assert w.poll(t(0.25)) == StallActions()
    assert w.poll(t(0.5)) == StallActions(resume=True, trickle=True)
    assert w.poll(t(0.625)) == StallActions()
    assert w.poll(t(0.75)) == StallActions(trickle=True)
    assert w.poll(t(0.875)) == StallActions()
    assert w.poll(t(1.25)) == StallActions(trickle=True)
    assert w.stalled and w.stalls == 1


def test_an_ack_ends_the_stall_and_a_new_stall_resumes_again():
    w = StallWatch(stall_timeout_ns=t(0.5), trickle_period_ns=t(0.1), ack_timeout_ns=t(10.0))
    w.start(t(0.0))
    assert w.poll(t(1.0)).resume
    assert w.ack(t(1.2)) is True and not w.stalled
    assert w.ack(t(1.3)) is False
    assert w.poll(t(1.7)) == StallActions()
    assert w.poll(t(1.8)) == StallActions(resume=True, trickle=True)
    assert w.stalls == 2


def test_stall_fails_after_the_ack_timeout_once():
    w = StallWatch(stall_timeout_ns=t(0.5), trickle_period_ns=t(0.1), ack_timeout_ns=t(2.0))
    w.start(t(0.0))
    w.poll(t(1.0))
    assert w.poll(t(2.0)) == StallActions(fail=True)
    assert w.failed and w.poll(t(3.0)) == StallActions()


def test_stall_realtime_resume_only():
    w = StallWatch(stall_timeout_ns=t(0.5))
    w.start(t(0.0))
    assert w.poll(t(100.0)) == StallActions(resume=True)
    assert w.poll(t(200.0)) == StallActions()


def test_stall_ack_timeout_only_fails_without_resume():
    w = StallWatch(ack_timeout_ns=t(1.0))
    w.start(t(5.0))
    assert w.poll(t(5.9)) == StallActions() and w.quiet(t(5.9)) == t(0.9)
    assert w.poll(t(6.0)) == StallActions(fail=True)


# ------------------------------------------------------------------ JoinBuffer
def buffer(**kw):
    args = dict(max_count=5, max_bytes=1000, timeout_ns=t(3.0), settle_ns=t(0.5), created_ns=0)
    args.update(kw)
    return JoinBuffer(**args)


def test_join_waits_for_ready_and_settled_then_releases_in_order_and_frees():
    b = buffer()
    assert b.poll(t(1.0), ready=True) == WAIT               # nothing held: nothing to decide
    assert b.peek() is None
    b.hold(t(0.1), 'a', 10)
    b.hold(t(0.2), 'b', 10)
    assert b.peek() == 'a' and len(b) == 2 and b.nbytes == 20
    assert b.poll(t(0.3), ready=True) == WAIT               # not settled
    assert b.poll(t(0.6), ready=False) == WAIT
    assert b.poll(t(0.6), ready=True) == GO
    assert b.release() == ['a', 'b']
    assert len(b) == 0 and b.nbytes == 0 and b.closed and b.released == 2
    assert b.poll(t(0.7), ready=True) == WAIT
    with pytest.raises(RuntimeError, match='closed'):
        b.hold(t(0.8), 'c', 10)


def test_join_times_out_from_the_first_item_held():
    b = buffer()
    b.hold(t(1.0), 'a', 10)
    assert b.poll(t(3.9), ready=False) == WAIT
    assert b.poll(t(4.0), ready=False) == TIMEOUT


def test_join_count_bound_evicts_the_oldest_and_counts_them():
    b = buffer(max_count=3)
    for k in range(10):
        b.hold(t(0.0), k, 1)
    assert len(b) == 3 and b.evicted == 7
    assert b.release() == [7, 8, 9]
    assert b.released + b.evicted == 10


def test_join_byte_bound_evicts_and_an_oversized_item_is_never_held():
    b = buffer(max_count=1000, max_bytes=100)
    for k in range(5):
        b.hold(t(0.0), k, 30)                               # 150 bytes offered
    assert len(b) == 3 and b.nbytes == 90 and b.evicted == 2 and b.evicted_bytes == 60
    b.hold(t(0.0), 'huge', 10 ** 9)
    assert len(b) == 3 and b.evicted == 3 and b.evicted_bytes == 60 + 10 ** 9
    assert b.release() == [2, 3, 4]
    assert b.released + b.evicted == 6


# ------------------------------------------------------------------ FlowSender
DT = t(0.01)


def sender(fast, **kw):
    args = dict(fast=fast, window=3, required={S: 1}, settle_ns=t(0.5),
                wait_timeout_ns=t(30.0))
    args.update(kw)
    return FlowSender(**args)


def test_sender_starts_when_the_gate_opens_and_not_before():
    f = sender(False)
    assert f.wait(t(1.0), {S: 1}) == WAIT and f.t_start is None
    assert f.wait(t(1.5), {S: 1}) == GO and f.t_start == t(1.5)
    late = sender(False, wait_timeout_ns=t(2.0))
    assert late.wait(t(0.0), {S: 0}) == WAIT and late.wait(t(2.0), {S: 0}) == TIMEOUT
    assert late.t_start is None


def test_paced_items_go_on_their_integer_schedule_never_early_and_none_skipped():
    f = sender(False)
    f.start(t(100.0))
    # sample k at t_start + k dt_ns: 1 us early is on time, 2 us early waits for the rest
    assert f.decide(t(100.0) + 5 * DT - 1_000, 5, 5 * DT).send
    early = f.decide(t(100.0) + 5 * DT - 2_000, 5, 5 * DT)
    assert not early.send and early.wait_ns == 1_000
    # far ahead: the wait is cut to the watch's resolution
    assert f.decide(t(100.0), 9, 90 * DT).wait_ns == POLL_NS
    # a wakeup 1 s late: every one of the 100 samples that are due goes at once, in order
    now = t(101.0)
    assert all(f.decide(now, k, k * DT).send for k in range(101))
    assert not f.decide(now, 101, 101 * DT).send
    # no drift: the schedule of sample 10**6 is exact in ns (k * dt in float is not)
    k = 10 ** 6
    assert f.decide(t(100.0) + k * DT - 1_000, k, k * DT).send
    assert not f.decide(t(100.0) + k * DT - 1_001, k, k * DT).send
    assert f.decide_end(now).send                     # paced: the end needs no ack


def test_fast_sends_at_most_window_ahead_a_rogue_ack_opens_nothing_others_go_at_once():
    f = sender(True, stall_timeout_ns=t(0.5), trickle_period_ns=t(0.1),
               ack_timeout_ns=t(10.0))
    f.start(0)
    k = 0
    while f.decide(0, k).send:
        f.sent(k)
        k += 1
    assert k == 3 and f.decide(0, 3).wait_ns == POLL_NS
    assert f.decide(0, None).send                      # not flow-controlled: at once
    assert f.ack(10 ** 9, 1) == Ack(False, rogue=True) and not f.decide(1, 3).send
    assert f.ack(0, 2) == Ack(True) and f.decide(2, 3).send and f.acked == 0
    assert f.ack(0, 3) == Ack(False)                   # again: stale, not rogue
    assert f.rogue == 1 and f.last_sent == 2


def test_fast_stall_resumes_once_trickles_past_the_full_window_then_fails():
    f = sender(True, window=1, stall_timeout_ns=t(0.5), trickle_period_ns=t(0.25),
               ack_timeout_ns=t(2.0))
    f.start(0)
    f.sent(0)
    assert f.decide(t(0.4), 1) == Decision(False, wait_ns=POLL_NS)
    first = f.decide(t(0.5), 1)
    assert first.send and first.resume and first.trickle and f.trickled == 1
    f.sent(1)
    assert f.decide(t(0.6), 2) == Decision(False, wait_ns=POLL_NS)     # no resume again
    assert f.decide(t(0.75), 2).trickle
    f.sent(2)
    assert f.ack(2, t(0.8)) == Ack(True, stall_ended=True)
    assert f.decide(t(0.8), 3).send and not f.decide(t(0.8), 3).trickle
    f.sent(3)
    assert not f.decide_end(t(1.0)).send               # sample 3 not yet acknowledged
    assert f.decide_end(t(2.8)).fail                   # 2 s after the last acknowledgement
    assert f.quiet(t(2.8)) == t(2.0)


def test_fast_end_waits_for_every_ack_and_a_new_pass_or_run_starts_the_window_again():
    f = sender(True, ack_timeout_ns=t(10.0))
    f.start(0)
    for k in range(3):
        f.sent(k)
    assert not f.decide_end(1).send
    f.ack(2, 2)                                        # acknowledges 0, 1 and 2
    assert f.decide_end(3).send
    f.new_window()                                     # a new run in the bag: indices again
    assert f.decide(4, 0).send and f.t_start == 0
    f.start(t(50.0))                                   # a new pass: schedule, window, watch
    assert f.t_start == t(50.0) and f.last_sent is None and f.quiet(t(51.0)) == t(1.0)


def test_sender_refuses_a_window_below_one():
    with pytest.raises(ValueError, match='window: expected >= 1, got 0'):
        sender(True, window=0)
