"""``cpu_affinity``: the CPUs a node's process runs on, a parameter of every node (Linux).

A realtime node is usually kept on CPUs of its own, as ros2_control's controller manager
does with its ``cpu_affinity``: a process that wakes on another CPU than the one it slept on
finds that CPU's cache cold, and at 100 Hz on a 2-core machine that made one sample in five
0.7 ms slower (docs/graph_performance.md, "Realtime latency"). ``taskset -c 1 ros2 run ...``
does the same from outside; the parameter does it from the node's parameter file, with the
rest of its settings:

    ros2 run ebf_identifier identifier --ros-args --params-file S.yaml -p cpu_affinity:=[1]

Empty (the default): the process keeps the CPUs it was started with. The node is already
running its DDS threads when it reads its parameters, and Linux sets the CPUs of one thread
at a time, so every thread of the process is moved (``/proc/self/task``); threads started
later inherit their creator's CPUs.
"""

import os
import threading

from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import ParameterType
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter

from ebf_identifier.core.errors import UserError

__all__ = ['PARAMETER', 'check_cpus', 'declare_cpu_affinity', 'parameter_override',
           'parse_cpus', 'pin_process']

#: the parameter's name on every node
PARAMETER = 'cpu_affinity'


def declare_cpu_affinity(node) -> list[int]:
    """Declare ``cpu_affinity`` on ``node`` and return its CPUs ([]: not set); whether they
    are CPUs of this machine, :func:`pin_process` checks.

    :raises UserError: naming the parameter, for a value that is not a list of integers.
    """
    descriptor = ParameterDescriptor(
        name=PARAMETER, type=ParameterType.PARAMETER_INTEGER_ARRAY, read_only=True,
        description='CPUs this node\'s process runs on, e.g. [1] (empty: the ones it was '
                    'started with; Linux)')
    try:
        value = node.declare_parameter(PARAMETER, Parameter.Type.INTEGER_ARRAY,
                                       descriptor).value
    except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
        got = ' '.join(str(exc).split())[:200]
        raise UserError(f'{PARAMETER}: expected a list of CPU numbers like [1]; {got}') from None
    return [] if value is None else [int(c) for c in value]


def check_cpus(cpus, name: str = PARAMETER) -> None:
    """:raises UserError: ``cpus`` holds a number that is not a CPU of this machine (or CPU
    affinity is not available here), naming it under ``name`` (the parameter, or an
    option)."""
    if not hasattr(os, 'sched_setaffinity'):
        raise UserError(f'{name}: CPU affinity is not available on this system; '
                        'leave it out')
    count = os.cpu_count() or 1
    bad = sorted({c for c in cpus if not 0 <= c < count})
    if bad:
        raise UserError(f'{name}: CPU {", ".join(map(str, bad))} is not a CPU of this '
                        f'machine (it has CPU 0 to {count - 1}), got {list(cpus)}')


def parse_cpus(text: str, name: str) -> list[int]:
    """CPU numbers from ``'1'`` or ``'0,1'`` (the command line's form), checked as
    :func:`check_cpus` checks them.

    :raises UserError: naming option ``name`` and the text.
    """
    try:
        cpus = [int(part) for part in text.split(',')]
    except ValueError:
        raise UserError(f'{name}: expected CPU numbers like 1 or 0,1, got {text!r}') from None
    check_cpus(cpus, name)
    return cpus


def parameter_override(cpus) -> list[str]:
    """``['-p', 'cpu_affinity:=[...]']`` for a node's command line ([] for no CPUs)."""
    return ['-p', f'{PARAMETER}:=[{", ".join(map(str, cpus))}]'] if cpus else []


def pin_process(cpus) -> int:
    """Move every thread of this process onto ``cpus``; how many threads were moved.

    Any CPU of the machine may be asked for, not only the ones the process was started on
    (as with ``taskset``), as long as the system lets this process use it (its cgroup's
    cpuset).

    :raises UserError: the system does not let this process run on all of ``cpus``; the
        process is left as it was.
    """
    check_cpus(cpus)
    cpus = set(cpus)
    before = os.sched_getaffinity(0)
    try:
        os.sched_setaffinity(0, cpus)
        granted = os.sched_getaffinity(0)
    except OSError as exc:
        granted, reason = set(), exc.strerror
    else:
        reason = 'not in its cpuset?'
    if granted != cpus:
        os.sched_setaffinity(0, before)
        refused = sorted(cpus - granted)
        raise UserError(f'{PARAMETER}: the system does not let this process run on CPU '
                        f'{", ".join(map(str, refused))} ({reason}), got {sorted(cpus)}')
    moved = 1
    me = threading.get_native_id()   # the thread sched_setaffinity(0) moved
    for entry in os.listdir('/proc/self/task'):
        if int(entry) == me:
            continue
        try:
            os.sched_setaffinity(int(entry), cpus)
        except ProcessLookupError:   # a thread that ended meanwhile
            continue
        moved += 1
    return moved
