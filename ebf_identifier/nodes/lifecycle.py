"""Start and stop a node process deterministically on SIGINT and SIGTERM.

rclpy's own signal handler shuts the context down from inside the signal, so whatever the
node does next -- spin, publish its last diagnostics, close a bag -- can meet an invalid
context ("failed to initialize wait set: context is not valid"), depending on where the
signal landed. Instead, :func:`init` tells rclpy not to install its handlers and installs
handlers that only set a flag; :func:`spin` spins in short slices until the flag is set (or
the node says it is done), so shutdown always starts from the same place with a valid
context, and the node's ``finally`` can still use ROS.
"""

import signal
import threading

import rclpy
from rclpy.signals import SignalHandlerOptions

__all__ = ['init', 'spin', 'stop_requested']

_STOP = threading.Event()


def _request_stop(signum, frame):
    _STOP.set()


def init(args=None) -> None:
    """``rclpy.init`` without rclpy's signal handlers; SIGINT/SIGTERM request a stop."""
    _STOP.clear()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _request_stop)
    signal.signal(signal.SIGTERM, _request_stop)


def stop_requested() -> bool:
    """Whether SIGINT or SIGTERM has arrived."""
    return _STOP.is_set()


def spin(node, done=lambda: False, period: float = 0.05) -> None:
    """Spin ``node`` until a stop is requested, ``done()`` is true, or rclpy shuts down."""
    while not _STOP.is_set() and not done() and rclpy.ok():
        rclpy.spin_once(node, timeout_sec=period)
