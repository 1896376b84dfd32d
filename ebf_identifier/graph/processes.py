"""Node processes that stop in order and die with their parent; signals that request a stop.

:class:`NodeProcesses` starts each node in its own session (a Ctrl-C in the terminal reaches
only the parent, which stops the nodes in the order it chooses) and with a parent-death
signal: on Linux each child calls ``prctl(PR_SET_PDEATHSIG, SIGTERM)`` (:func:`die_with_parent`)
before it executes the node, so the kernel sends it SIGTERM when the parent dies in any way,
SIGKILL included. SIGTERM is a stop request for every node
(:mod:`ebf_identifier.nodes.lifecycle`), so a recorder still closes its bag. The death
signal survives ``execve`` -- the node executable's and the ROS wheels' bootstrapper's, which
re-executes the interpreter -- and is cleared only for set-user-ID programs. It is tied to the
*thread* that forked the child: start nodes from a thread that lives as long as they should
(the command line's main thread). A pipe that each node watches for end-of-file would work
on every POSIX system, but needs code in every node; the death signal needs none, and a
SIGKILLed parent cannot skip it. On other systems there is no death signal (the nodes are
then stopped only by :meth:`NodeProcesses.stop`).

:class:`StopSignals` turns SIGINT, SIGTERM and SIGHUP into a flag (as the nodes' own handlers
do), so the parent's loop stops at a point of its choosing instead of inside a ROS call.
"""

import ctypes
import os
import pathlib
import signal
import subprocess
import sys
import threading

__all__ = ['NodeProcesses', 'STOP_SIGNALS', 'StopSignals', 'die_with_parent']

#: Signals that request an orderly stop (nodes, bag, results) instead of killing the parent.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
#: prctl(2) option: the signal a child gets when its parent (thread) dies
_PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL(None, use_errno=True) if sys.platform.startswith('linux') else None


def die_with_parent(parent_pid: int):
    """A ``preexec_fn``: the child gets SIGTERM when the thread that forked it dies (Linux).

    Runs in the child between fork and exec, so it only calls prctl through the C library
    loaded in the parent. If the parent died before the call, the child exits at once.
    """
    def preexec():
        if _LIBC is not None:
            # prctl(PR_SET_PDEATHSIG, SIGTERM): kept across execve, cleared by fork
            _LIBC.prctl(_PR_SET_PDEATHSIG, ctypes.c_ulong(signal.SIGTERM), ctypes.c_ulong(0),
                        ctypes.c_ulong(0), ctypes.c_ulong(0))
        if os.getppid() != parent_pid:
            os._exit(1)
    return preexec


class NodeProcesses:
    """A group of node processes -- a run's, a test's, a benchmark's: start (each in its own
    session, dying with the thread that started it), watch, stop in order.

    :param env: the processes' environment (:func:`start` may give one its own).
    :param log_dir: where ``<name>.log`` goes (a ``name`` with ``/`` in it: a sub-folder,
        which must exist).
    :param stop_timeout: s a process gets to exit after SIGINT before it is killed.
    """

    def __init__(self, env: dict, log_dir: pathlib.Path, stop_timeout: float = 4.0):
        self.env, self.log_dir, self.stop_timeout = env, pathlib.Path(log_dir), stop_timeout
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, pathlib.Path] = {}

    def start(self, name: str, argv: list[str], *, env: dict | None = None,
              preexec_fn=None, **popen) -> subprocess.Popen:
        """Start ``argv`` as process ``name``, its output to ``<log_dir>/<name>.log``.

        :param env: its environment (default: the group's).
        :param preexec_fn: run in the child after :func:`die_with_parent`'s set-up (e.g. a
            CPU affinity).
        :param popen: further arguments of :class:`subprocess.Popen` (``cwd``).
        """
        log = self.log_dir / f'{name}.log'
        self.logs[name] = log
        die = die_with_parent(os.getpid())

        def preexec():
            die()
            if preexec_fn is not None:
                preexec_fn()
        with open(log, 'wb') as fh:
            proc = self.procs[name] = subprocess.Popen(
                argv, env=self.env if env is None else env, stdout=fh,
                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True,
                preexec_fn=preexec, **popen)
        return proc

    def log(self, name: str) -> str:
        """What process ``name`` has written so far (its ``<log_dir>/<name>.log``)."""
        return self.logs.get(name, self.log_dir / f'{name}.log').read_text(errors='replace')

    def failed(self) -> tuple[str, int] | None:
        """``(name, exit code)`` of the first process that ended with a non-zero code, or
        None."""
        for name, p in self.procs.items():
            code = p.poll()
            if code is not None and code != 0:
                return name, code
        return None

    def stop(self, *names: str, timeout: float | None = None) -> int | None:
        """Stop ``names`` one after the other (none given: all, the last started first).

        Each gets SIGINT and ``timeout`` s (default :attr:`stop_timeout`) to exit, then
        SIGKILL.

        :return: the exit code of the last one named (None: none named, or not started).
        """
        timeout = self.stop_timeout if timeout is None else timeout
        code = None
        for name in names or list(reversed(self.procs)):
            p = self.procs.get(name)
            if p is None:
                code = None
                continue
            if p.poll() is None:
                try:
                    p.send_signal(signal.SIGINT)
                    p.wait(timeout=timeout)
                except ProcessLookupError:
                    pass
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
            code = p.returncode
        return code if names else None

    def close(self) -> None:
        """Stop every process (the last started first)."""
        self.stop()


class StopSignals:
    """SIGINT, SIGTERM and SIGHUP set :attr:`signum` while installed (main thread only)."""

    def __init__(self):
        self.signum: int | None = None
        self._previous = {}

    def _handler(self, signum, frame):
        if self.signum is None:
            self.signum = signum

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in STOP_SIGNALS:
                self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc):
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
        return False
