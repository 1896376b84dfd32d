"""Helpers for tests on a real rclpy graph: private domains, processes, waiting.

Every test gets its own ROS domain (:func:`new_domain`) and localhost-only discovery, so
tests, parallel runs and other programs on the machine do not see each other. Processes
are started through :class:`Processes`, which stops (SIGINT, then SIGKILL) every one of
them at teardown: no test leaves a process behind.
"""

import itertools
import os
import pathlib
import signal
import subprocess
import sys
import time

REPO = pathlib.Path(__file__).resolve().parents[2]
# Domains 1..59 for this suite (0 is every default node's). Offset by pid so two pytest
# processes on one machine rarely share a domain.
_DOMAINS = itertools.cycle([1 + (os.getpid() * 7 + i) % 59 for i in range(59)])


def new_domain() -> int:
    """A ROS domain id for one test."""
    return next(_DOMAINS)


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
    from ebf_identifier.orchestrate import run_scenario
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
