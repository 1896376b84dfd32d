"""What the tests and the benchmarks need to put nodes on a real graph: private domains, node
environments, process groups, an in-process node, waiting on conditions, scratch folders.

The pieces are the graph runner's own (:mod:`ebf_identifier.graph.runner`): a process group
is :class:`~ebf_identifier.graph.processes.NodeProcesses` (each process in its own session,
dying with the thread that started it, stopped with SIGINT then SIGKILL), the in-process
node is :class:`~ebf_identifier.graph.monitor.GraphNode`. What this module adds is what a
test needs besides a run:

- a private ROS domain per test (:func:`new_domain`), claimed with an exclusive lock on a
  file in a folder every process of the machine shares (``<temp>/ebf_identifier-test-domains``)
  and held until it is given back or the process ends, so two test runs on one machine
  never share one; with localhost-only discovery (:func:`node_env`), tests, parallel runs
  and other programs on the machine do not see each other;
- :func:`wait_until`: wait on a condition (spinning a node meanwhile), never a fixed sleep;
- :func:`scratch` (a benchmark's temporary folder, removed at exit) and
  :func:`scenario_copy` (a shipped scenario with some values changed).
"""

import atexit
import fcntl
import os
import pathlib
import shutil
import sys
import tempfile
import time

from ebf_identifier.graph.monitor import GraphNode
from ebf_identifier.graph.processes import NodeProcesses

__all__ = ['DOMAINS', 'Processes', 'RclpyGraph', 'new_domain', 'node_env', 'python',
           'release_domain', 'scenario_copy', 'scratch', 'wait_until']

#: Domains for tests and benchmarks: 1..101 (safe port range on Linux), except 0 (every
#: default node's) and 47 (the default of ``tools/env.sh`` and ``run``, so a run by hand is
#: never seen).
DOMAINS = tuple(d for d in range(1, 102) if d != 47)
#: the machine-wide folder of the domains' lock files
LOCK_DIR = pathlib.Path(tempfile.gettempdir()) / 'ebf_identifier-test-domains'
_held: dict[int, int] = {}   # domain -> fd of its lock file, for this process


def new_domain() -> int:
    """Claim a ROS domain id no other test (in this process or any other) is using.

    :raises RuntimeError: If every domain of :data:`DOMAINS` is in use.
    """
    LOCK_DIR.mkdir(exist_ok=True)
    start = os.getpid() % len(DOMAINS)   # processes start their search at different places
    for k in range(len(DOMAINS)):
        domain = DOMAINS[(start + k) % len(DOMAINS)]
        if domain in _held:
            continue
        fd = os.open(LOCK_DIR / f'{domain}.lock', os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        _held[domain] = fd
        return domain
    raise RuntimeError(f'all {len(DOMAINS)} test domains are in use on this machine')


def release_domain(domain: int) -> None:
    """Give a domain of :func:`new_domain` back (its processes must have stopped)."""
    fd = _held.pop(domain, None)
    if fd is not None:
        os.close(fd)   # closing drops the lock


def node_env(domain: int, *, pythonpath=(), **extra) -> dict:
    """The environment of a node process of a test: its domain, localhost discovery.

    :param pythonpath: folders put first on ``PYTHONPATH`` (a test's own modules run as
        processes: ``python -m tests.integration.peer_publisher``).
    :param extra: further variables (values made strings).
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    if pythonpath:
        env['PYTHONPATH'] = os.pathsep.join([*map(str, pythonpath), env.get('PYTHONPATH', '')])
    env.update({k: str(v) for k, v in extra.items()})
    return env


def wait_until(predicate, timeout: float, interval: float = 0.02, spin=None) -> bool:
    """Poll ``predicate`` (spinning ``spin(interval)`` if given) until true or timeout;
    whether it became true."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if spin is not None:
            spin(interval)
        else:
            time.sleep(interval)
    return bool(predicate())


class Processes(NodeProcesses):
    """The processes of one test (or benchmark), logs in ``log_dir``; :meth:`close` stops
    them all (SIGINT, then SIGKILL after ``stop_timeout`` s)."""

    def __init__(self, log_dir: pathlib.Path, env: dict, stop_timeout: float = 10.0):
        super().__init__(env, log_dir, stop_timeout)


def python(*args) -> list[str]:
    """``python args...`` with this interpreter."""
    return [sys.executable, *args]


class RclpyGraph(GraphNode):
    """An in-process rclpy context, node and executor on ``domain``, localhost discovery."""

    def __init__(self, domain: int, name: str = 'test_node'):
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        super().__init__(domain, name)

    def spin_until(self, predicate, timeout: float) -> bool:
        """:func:`wait_until` spinning this node."""
        return wait_until(predicate, timeout, spin=self.spin)


def scratch(prefix: str) -> pathlib.Path:
    """A fresh temporary folder (``prefix`` + random) for a benchmark's logs and bags,
    removed with everything in it when the interpreter exits (a benchmark run writes a
    100 s flight's bag and the nodes' logs; none should stay behind in the temp folder)."""
    path = pathlib.Path(tempfile.mkdtemp(prefix=prefix))
    atexit.register(shutil.rmtree, path, True)
    return path


def scenario_copy(folder, name: str, **changes) -> pathlib.Path:
    """A copy of shipped scenario ``name`` in ``folder`` (``<name>-copy.yaml``) with some
    ``section.key`` values changed (or added)."""
    import yaml
    from ebf_identifier.io.scenario_file import find_scenario
    doc = yaml.safe_load(find_scenario(name).read_text())
    params = doc['/**']['ros__parameters']
    for dotted, value in changes.items():
        node = params
        *parents, last = dotted.split('.')
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = value
    path = pathlib.Path(folder) / f'{name}-copy.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path
