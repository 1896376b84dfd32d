"""Helpers for tests on a real rclpy graph: private domains, processes, waiting.

Every test gets its own ROS domain (:func:`new_domain`) and localhost-only discovery, so
tests, parallel runs and other programs on the machine do not see each other: a domain is
claimed with an exclusive lock on a file in the temporary directory, held until the test
gives it back (or its process ends), so two test runs on one machine never share one. Processes
are started through :class:`Processes`, which stops (SIGINT, then SIGKILL) every one of
them at teardown: no test leaves a process behind.
"""

import fcntl
import os
import pathlib
import signal
import subprocess
import sys
import tempfile
import time

REPO = pathlib.Path(__file__).resolve().parents[2]
#: Domains for this suite: 1..101 (safe port range on Linux), except 0 (every default node's)
#: and 47 (the default of ``tools/env.sh`` and ``run``, so a run by hand is never seen).
DOMAINS = tuple(d for d in range(1, 102) if d != 47)
_LOCK_DIR = pathlib.Path(tempfile.gettempdir()) / 'ebf_identifier-test-domains'
_held: dict[int, int] = {}   # domain -> fd of its lock file, for this process


def new_domain() -> int:
    """Claim a ROS domain id no other test (in this process or any other) is using.

    :raises RuntimeError: If every domain of :data:`DOMAINS` is in use.
    """
    _LOCK_DIR.mkdir(exist_ok=True)
    start = os.getpid() % len(DOMAINS)   # processes start their search at different places
    for k in range(len(DOMAINS)):
        domain = DOMAINS[(start + k) % len(DOMAINS)]
        if domain in _held:
            continue
        fd = os.open(_LOCK_DIR / f'{domain}.lock', os.O_RDWR | os.O_CREAT, 0o666)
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


def node_env(domain: int, **extra) -> dict:
    """The environment of a node process of a test: its domain, localhost discovery."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    env['PYTHONPATH'] = os.pathsep.join([str(REPO / 'tests' / '..'), env.get('PYTHONPATH', '')])
    env.update({k: str(v) for k, v in extra.items()})
    return env


def wait_until(predicate, timeout: float, interval: float = 0.02, spin=None) -> bool:
    """Poll ``predicate`` (spinning ``spin(interval)`` if given) until true or timeout."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if spin is not None:
            spin(interval)
        else:
            time.sleep(interval)
    return bool(predicate())


class Processes:
    """Processes of one test; all stopped at :meth:`close`."""

    def __init__(self, log_dir: pathlib.Path, env: dict):
        self.log_dir, self.env = log_dir, env
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, argv: list[str], **kw) -> subprocess.Popen:
        log = open(self.log_dir / f'{name}.log', 'wb')
        p = subprocess.Popen(argv, env=kw.pop('env', self.env), stdout=log,
                             stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                             start_new_session=True, **kw)
        log.close()
        self.procs[name] = p
        return p

    def log(self, name: str) -> str:
        return (self.log_dir / f'{name}.log').read_text(errors='replace')

    def stop(self, name: str, timeout: float = 10.0) -> int:
        p = self.procs[name]
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        return p.returncode

    def close(self) -> None:
        for name in list(self.procs):
            self.stop(name, timeout=5.0)


def python(*args) -> list[str]:
    """``python args...`` with this interpreter."""
    return [sys.executable, *args]


class RclpyGraph:
    """An in-process rclpy context, node and executor on a given domain (for tests)."""

    def __init__(self, domain: int, name: str = 'test_node'):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain, args=[])
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, seconds: float = 0.02) -> None:
        self.executor.spin_once(timeout_sec=seconds)

    def spin_until(self, predicate, timeout: float) -> bool:
        return wait_until(predicate, timeout, spin=self.spin)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def recorded_run(out_root, domain: int, scenario: str = 'spring_stiffness_step'):
    """A real recorded run of ``scenario`` on its own domain (RunResult with .bag, .results)."""
    from ebf_identifier.graph.orchestrate import run_scenario
    return run_scenario(scenario, mode='fast', out_root=out_root, domain_id=domain,
                        echo=lambda *a: None)


def message_fields(msg) -> dict:
    """Every field of a message, arrays as their bytes: equal dicts are bit-for-bit equal."""
    import array
    out = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, 'get_fields_and_field_types'):
            out[name] = message_fields(value)
        elif isinstance(value, array.array):
            out[name] = (value.typecode, value.tobytes())
        else:
            out[name] = value
    return out


def scratch(prefix: str) -> pathlib.Path:
    """A fresh temporary folder (``prefix`` + random) for a benchmark's logs and bags,
    removed with everything in it when the interpreter exits (a benchmark run writes a
    100 s flight's bag and the nodes' logs; none should stay behind in the temp folder)."""
    import atexit
    import shutil
    path = pathlib.Path(tempfile.mkdtemp(prefix=prefix))
    atexit.register(shutil.rmtree, path, True)
    return path


def envelope_left_for_good(X, window: int = 8) -> tuple:
    """An ``identifier.limits.x_max`` that states ``X`` (samples x n) leave from a point on,
    to the last sample, and those samples' indices: one state's limit lies between its
    early peak and its late floor, the others' far above. Asserts that the stretch is a
    trailing one, at least ten flow-control windows long. Returns ``(x_max as a list,
    indices as an array)``."""
    import numpy as np
    A = np.abs(np.asarray(X, dtype=float))
    head, tail = len(A) // 4, len(A) // 2
    j = int(np.argmax(A[tail:].min(axis=0) / A[:head].max(axis=0)))
    x_max = 10 * A.max(axis=0) + 1.0
    x_max[j] = 0.5 * (A[:head, j].max() + A[tail:, j].min())
    bad = np.flatnonzero(A[:, j] > x_max[j])
    assert len(bad) >= 10 * window and np.array_equal(bad, np.arange(bad[0], len(A))), bad
    return [float(v) for v in x_max], bad


def scenario_copy(tmp_path, name, **changes) -> pathlib.Path:
    """A copy of a shipped scenario with some ``section.key`` values changed (or added)."""
    import yaml
    doc = yaml.safe_load((REPO / 'config' / f'{name}.yaml').read_text())
    params = doc['/**']['ros__parameters']
    for dotted, value in changes.items():
        node = params
        *parents, last = dotted.split('.')
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = value
    path = tmp_path / f'{name}-copy.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path
