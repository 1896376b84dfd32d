"""The stop-signal handlers take no lock, so a signal inside a handler cannot deadlock it.

Python runs a signal handler between two bytecodes of the main thread, also inside another
run of the same handler, and a node can get SIGTERM twice in a row (a SIGKILLed parent's
threads die one by one and the kernel sends the parent-death signal again at each hand-on).
A handler that takes a lock (``threading.Event.set`` does) then waits for a lock its own
thread holds: the recorder that never stopped. The rule checked here, for every handler the
project installs, is the one that makes that impossible: no lock is entered while it runs.
"""

import signal
import sys
import threading

import pytest

from ebf_identifier.graph import processes as node_processes
from ebf_identifier.nodes import lifecycle

_LOCK_TYPES = (type(threading.Lock()), type(threading.RLock()))


def _locks_entered(handler, signum) -> list[str]:
    """Names of the lock methods called while ``handler(signum, None)`` runs."""
    entered = []

    def profile(frame, event, arg):
        if event == 'c_call' and isinstance(getattr(arg, '__self__', None), _LOCK_TYPES):
            entered.append(f'{type(arg.__self__).__name__}.{arg.__name__}')

    sys.setprofile(profile)
    try:
        handler(signum, None)
    finally:
        sys.setprofile(None)
    return entered


def test_profile_sees_a_lock_taken_by_a_handler():
    # the check itself: a handler that sets a threading.Event is caught
    event = threading.Event()
    assert _locks_entered(lambda signum, frame: event.set(), signal.SIGTERM)


@pytest.fixture
def lifecycle_handlers():
    lifecycle._SIGNUM.clear()
    yield
    lifecycle._SIGNUM.clear()


@pytest.mark.parametrize('signum', lifecycle.STOP_SIGNALS)
def test_node_handler_takes_no_lock(lifecycle_handlers, signum):
    assert _locks_entered(lifecycle._request_stop, signum) == []
    assert lifecycle.stop_requested()


def test_node_handler_reports_the_first_signal_of_several(lifecycle_handlers):
    assert not lifecycle.stop_requested()
    for signum in (signal.SIGTERM, signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        lifecycle._request_stop(signum, None)
    assert lifecycle.stop_requested()
    assert lifecycle._SIGNUM[0] == signal.SIGTERM


def test_node_handler_nested_in_itself_returns():
    # a signal between two bytecodes of the handler: run it again at every line it executes
    lifecycle._SIGNUM.clear()
    nested = []

    def trace(frame, event, arg):
        if event == 'call' and frame.f_code is lifecycle._request_stop.__code__:
            return trace
        if event == 'line' and not nested:
            nested.append(True)
            lifecycle._request_stop(signal.SIGHUP, None)
        return trace

    sys.settrace(trace)
    try:
        lifecycle._request_stop(signal.SIGTERM, None)
    finally:
        sys.settrace(None)
    assert nested and lifecycle.stop_requested()
    assert lifecycle._SIGNUM[0] in (signal.SIGTERM, signal.SIGHUP)
    lifecycle._SIGNUM.clear()


@pytest.mark.parametrize('signum', node_processes.STOP_SIGNALS)
def test_orchestrator_handler_takes_no_lock(signum):
    stops = node_processes.StopSignals()
    assert _locks_entered(stops._handler, signum) == []
    assert stops.signum == signum
    stops._handler(signal.SIGINT, None)
    assert stops.signum == signum  # the first one is kept
