"""The one ``main`` of every node process: init, build, spin, stop deterministically.

:func:`main` has the Jazzy demos' shape -- ``rclpy.init(args=args)``, build the node, spin in
``try``, catch ``KeyboardInterrupt`` and ``ExternalShutdownException``, and in ``finally``
``destroy_node()`` then ``rclpy.try_shutdown()`` -- with two changes:

- Signals. rclpy's own handler shuts the context down from inside the signal, and Python's
  SIGINT handler raises ``KeyboardInterrupt`` at whatever bytecode runs, also inside a
  pybind11 call such as ``take_message`` (which then ends in ``RuntimeError: Unable to
  convert call argument``, exit 1). So rclpy gets no handlers, and SIGINT, SIGTERM and
  SIGHUP only set a flag; the ``spin`` handed to the node raises :class:`Stopped` at its next
  call, a point of the node's choosing with a valid context, and the ``finally`` can still
  use ROS.
- Garbage collection. Once the node is built, every object made so far (modules, the node,
  its entities, the message classes: some hundred thousand) is frozen out of the collector
  (``gc.freeze()``), which would otherwise walk them all again in each of its older
  collections: at 100 Hz these came once every few seconds and held one sample back by 1.5
  to 2.5 ms (measured in the identifier with ``gc.callbacks``). What the node allocates per
  sample is freed by reference counting, as before.
- Errors. A bad ``--ros-args`` or parameter file, a bad scenario (``ConfigError``) or node
  setting (``UserError``, rclpy's parameter exceptions) ends as one line
  ``<prog>: invalid scenario: ...`` / ``<prog>: error: ...`` on stderr and exit code 2, never
  a traceback. An ``OSError`` (a full or read-only disk) is one line and exit 1.

The node class's contract (duck-typed):

- ``node_class(parameter_overrides=[...])`` declares and validates its parameters.
- ``node.run(spin) -> int`` (optional) does the node's job, calling ``spin(timeout_s)`` to run
  callbacks, and returns the exit code (0 done, 1 failed). Without ``run`` the node spins
  until it is stopped: stopping is how it ends, exit 0 (identifier, recorder).
- ``node.spin_pause`` (optional, s): without ``run``, sleep this long after each callback,
  so that messages gather and one wakeup takes them all (the recorder: a wait-set rebuild
  per message cost more than writing it; its messages keep their DDS receive times).
- ``node.wait_samples(timeout_s)`` (optional): without ``run``, the main loop blocks in this
  instead of the executor (the identifier: a wait set of its sample reader alone, which takes
  the samples as they come), for at most :data:`SERVICE_PERIOD`, and runs whatever else is
  ready (timers, parameter services, other subscriptions) with a non-blocking ``spin_once``
  once every :data:`SERVICE_PERIOD`: in realtime after each sample (they come 10 ms apart),
  in fast mode after the burst that ends the period, not after each one.
- ``node.stopped_code(signum) -> int`` (optional): the exit code when a stop signal ended
  ``run``; default ``128 + signum`` (130 for SIGINT, 143 for SIGTERM).
- ``node.close()`` (optional) runs before ``destroy_node()`` (last diagnostics, closing a
  bag); an error there is one line and exit 1.

Every node also takes ``cpu_affinity`` (:mod:`~ebf_identifier.nodes.affinity`), applied once
it is built: the CPUs its process runs on.
"""

import gc
import re
import signal
import sys
import time
from typing import Optional

import rclpy
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.exceptions import InvalidParameterValueException
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import ExternalShutdownException
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.errors import UserError
from ebf_identifier.nodes.affinity import declare_cpu_affinity
from ebf_identifier.nodes.affinity import pin_process

try:
    from rclpy._rclpy_pybind11 import RCLError
except ImportError:  # pragma: no cover
    RCLError = RuntimeError

__all__ = ['Stopped', 'STOP_SIGNALS', 'main', 'stop_requested']

#: Signals that request a stop.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

#: s at most between two turns of the executor for a node with ``wait_samples``: its
#: timers, parameter services and other subscriptions wait at most this long
SERVICE_PERIOD = 0.01

#: the stop signal that arrived first (empty: none yet). A list, not a ``threading.Event``:
#: the handler must take no lock. Python runs a handler between two bytecodes of the main
#: thread, also inside another run of the handler, and a process can get one signal twice in
#: a row (a SIGKILLed parent's threads die one by one, and the kernel hands the child on to
#: the next one with its parent-death signal again: seen). ``Event.set`` holds a lock while it
#: notifies, so a second SIGTERM there waited for that lock forever: a recorder that never
#: stopped after its orchestrator was SIGKILLed, under load.
_SIGNUM: list = []


class Stopped(Exception):
    """Raised by ``spin`` once a stop signal has arrived; ``signum`` is the signal."""

    def __init__(self, signum: int):
        super().__init__(f'stopped by {signal.Signals(signum).name}')
        self.signum = signum


def _request_stop(signum, frame):
    if not _SIGNUM:  # the first signal is the one reported (a nested run may add a second)
        _SIGNUM.append(signum)


def _install_handlers() -> None:
    _SIGNUM.clear()
    for sig in STOP_SIGNALS:
        signal.signal(sig, _request_stop)


def stop_requested() -> bool:
    """Whether a stop signal has arrived."""
    return bool(_SIGNUM)


def _one_line(exc: BaseException, limit: int = 200) -> str:
    # rcl's messages end in source locations (", at /project/src/parse.c:782")
    text = ' '.join(re.sub(r', at \S+:\d+', '', str(exc)).split())
    return text if len(text) <= limit else text[:limit - 3] + '...'


def main(node_class, args: Optional[list] = None, *, prog: str,
         parameter_overrides: Optional[list] = None) -> int:
    """Run one node of ``node_class`` in this process; return its exit code (see the module).

    :param args: rclpy arguments (None: ``sys.argv``).
    :param prog: the name errors are reported under (``<prog>: error: ...``).
    :param parameter_overrides: :class:`rclpy.parameter.Parameter` values for the node.
    """
    _install_handlers()
    node = executor = None
    code = 0
    try:
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        except (RCLError, RuntimeError, ValueError) as exc:
            raise ConfigError('cannot start ROS (bad --ros-args or parameter file?): '
                              f'{_one_line(exc)}') from None
        try:
            node = node_class(parameter_overrides=parameter_overrides or [])
        except (InvalidParameterTypeException, InvalidParameterValueException,
                ParameterUninitializedException, RCLError) as exc:
            raise UserError(f'invalid parameter: {_one_line(exc)}') from None
        cpus = declare_cpu_affinity(node)
        if cpus:
            node.get_logger().info(f'cpu_affinity: {pin_process(cpus)} threads on CPU '
                                   f'{", ".join(map(str, sorted(set(cpus))))}')
        executor = SingleThreadedExecutor(context=node.context)
        executor.add_node(node)
        gc.collect()
        gc.freeze()

        def check_stop() -> None:
            if _SIGNUM:
                raise Stopped(_SIGNUM[0])

        def spin(timeout: float) -> None:
            check_stop()
            executor.spin_once(timeout_sec=timeout)

        run = getattr(node, 'run', None)
        wait_samples = getattr(node, 'wait_samples', None)
        if run is None and wait_samples is not None:
            turned = time.monotonic()
            while True:
                wait_samples(SERVICE_PERIOD)
                now = time.monotonic()
                if now - turned >= SERVICE_PERIOD:
                    spin(0.0)
                    turned = now
                else:
                    check_stop()
        elif run is None:
            pause = float(getattr(node, 'spin_pause', 0.0))
            while True:
                spin(0.1)
                if pause:
                    time.sleep(pause)
        code = int(run(spin) or 0)
    except ConfigError as exc:
        print(f'{prog}: invalid scenario: {exc}', file=sys.stderr)
        code = 2
    except UserError as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        code = 2
    except OSError as exc:  # a disk that is full or read-only: one line naming the path
        print(f'{prog}: error: {exc}', file=sys.stderr)
        code = 1
    except (Stopped, KeyboardInterrupt, ExternalShutdownException) as exc:
        signum = getattr(exc, 'signum', signal.SIGINT)
        if node is not None and getattr(node, 'run', None) is None:
            code = 0
        elif hasattr(node, 'stopped_code'):
            code = node.stopped_code(signum)
        else:
            code = 128 + signum
    finally:
        if node is not None:
            try:
                if hasattr(node, 'close'):
                    node.close()
            except Exception as exc:  # a failure to finish (disk full) is one line, exit 1
                print(f'{prog}: error while stopping: {_one_line(exc)}', file=sys.stderr)
                code = code or 1
            finally:
                if executor is not None:
                    executor.shutdown()
                node.destroy_node()
        rclpy.try_shutdown()
    return code


def entry_points(node_class, prog: str):
    """``run(args=None, parameter_overrides=None)`` and ``main(args=None)`` of a node module.

    ``run`` is :func:`main` for ``node_class`` (the commands call it with parameter
    overrides); ``main`` is the console script's entry point (Jazzy demo shape).
    """
    def run(args=None, parameter_overrides=None) -> int:
        return main(node_class, args, prog=prog, parameter_overrides=parameter_overrides)

    def entry(args=None) -> int:
        return run(args)
    run.__doc__ = (f'Init rclpy, run the {prog} until it ends or SIGINT/SIGTERM/SIGHUP, shut '
                   'down; return the exit code.')
    entry.__doc__ = f'Entry point of the ``{prog}`` executable.'
    return run, entry
