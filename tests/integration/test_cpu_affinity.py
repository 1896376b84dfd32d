"""``cpu_affinity`` on real node processes: every thread moves onto the CPUs asked for
(the DDS threads too, which run before the parameter is read), and a CPU the process may
not use stops the node with one line naming the parameter and the value."""

import os
import pathlib
import sys
import subprocess

import pytest

from ebf_identifier.ros.ros2run import get_executable_path
from ebf_identifier.graph.harness import node_env
from tests.integration.helpers import REPO
from ebf_identifier.graph.harness import wait_until

SCENARIO = REPO / 'config' / 'spring_stiffness_step.yaml'
ALLOWED = sorted(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else []


def _cpus_of_threads(pid: int) -> dict[int, str]:
    """``{thread id: Cpus_allowed_list}`` of every thread of ``pid``."""
    out = {}
    for task in pathlib.Path(f'/proc/{pid}/task').iterdir():
        try:
            status = (task / 'status').read_text()
        except OSError:   # the thread ended meanwhile
            continue
        for line in status.splitlines():
            if line.startswith('Cpus_allowed_list:'):
                out[int(task.name)] = line.split(':', 1)[1].strip()
    return out


def _node_argv(name: str, tmp_path) -> list[str]:
    exe = str(get_executable_path('ebf_identifier', name))
    if name == 'recorder':
        return [exe, '--ros-args', '-p', f'output:={tmp_path / "bag"}']
    return [exe, '--ros-args', '--params-file', str(SCENARIO)]


@pytest.mark.skipif(len(ALLOWED) < 2, reason='needs 2 CPUs: on one, a pinned process looks '
                                             'like one that was not moved')
@pytest.mark.parametrize('name', ['identifier', 'recorder'])
@pytest.mark.parametrize('started_on', ['all', 'another'])
def test_every_thread_of_the_node_moves_onto_the_cpu_asked_for(procs, tmp_path, name,
                                                               started_on):
    cpu = ALLOWED[-1]
    # started on every CPU of this test, or on another CPU only (taskset -c 0 style): the
    # node itself moves its threads, also onto a CPU it was not started on
    start = {} if started_on == 'all' else {
        'preexec_fn': lambda: os.sched_setaffinity(0, {ALLOWED[0]})}
    proc = procs.start(name, [*_node_argv(name, tmp_path), '-p', f'cpu_affinity:=[{cpu}]'],
                       **start)
    assert wait_until(lambda: 'cpu_affinity:' in procs.log(name) or proc.poll() is not None,
                      timeout=120), procs.log(name)
    assert proc.poll() is None, procs.log(name)
    threads = _cpus_of_threads(proc.pid)
    assert len(threads) > 3, threads       # the DDS threads were running before the parameter
    assert set(threads.values()) == {str(cpu)}, threads
    assert f'threads on CPU {cpu}' in procs.log(name)


@pytest.mark.skipif(not ALLOWED, reason='no CPU affinity on this system')
@pytest.mark.parametrize('value, says', [
    (f'[0, {os.cpu_count()}]', f'CPU {os.cpu_count()} is not a CPU of this machine'),
    ('[-1]', 'CPU -1 is not a CPU of this machine'),
    ('1', 'expected a list of CPU numbers like [1]'),
    ("['a']", 'expected a list of CPU numbers like [1]'),
], ids=['beyond', 'negative', 'scalar', 'strings'])
def test_a_bad_cpu_affinity_stops_the_node_naming_it(domain, value, says):
    proc = subprocess.run(
        [*_node_argv('identifier', None), '-p', f'cpu_affinity:={value}'],
        env=node_env(domain), capture_output=True, text=True, stdin=subprocess.DEVNULL,
        timeout=300)
    assert proc.returncode == 2, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith('identifier: ')]
    assert len(errors) == 1 and 'cpu_affinity' in errors[0] and says in errors[0], proc.stderr
    assert 'Traceback' not in proc.stderr


@pytest.mark.skipif(not ALLOWED, reason='no CPU affinity on this system')
@pytest.mark.parametrize('fleet', [[], ['--fleet', '2']], ids=['run', 'fleet'])
def test_run_pins_the_identifier_and_only_the_identifier(tmp_path, domain, fleet):
    # --identifier-cpu of `run` reaches every identifier the run starts as its cpu_affinity
    cpu = ALLOWED[-1]
    proc = subprocess.run(
        [sys.executable, '-m', 'ebf_identifier', 'run', 'spring_stiffness_step', '--no-report',
         '--no-record', '--out', str(tmp_path / 'runs'), '--domain-id', str(domain),
         '--identifier-cpu', str(cpu), *fleet],
        env=node_env(domain), cwd=REPO, capture_output=True, text=True,
        stdin=subprocess.DEVNULL, timeout=600)
    assert proc.returncode == 0, proc.stderr
    (run_dir,) = (tmp_path / 'runs').iterdir()
    logs = {p.relative_to(run_dir / 'logs').as_posix(): p.read_text(errors='replace')
            for p in (run_dir / 'logs').rglob('*.log')}
    identifiers = sorted(name for name in logs if name.endswith('identifier.log'))
    assert len(identifiers) == (2 if fleet else 1), sorted(logs)
    for name, text in logs.items():
        pinned = 'cpu_affinity: ' in text and f'threads on CPU {cpu}' in text
        assert pinned == (name in identifiers), (name, text[-500:])


CPUSET = pathlib.Path('/sys/fs/cgroup/cpuset')   # the cgroup v1 cpuset hierarchy


@pytest.fixture
def cpuset(tmp_path, domain):
    """A cpuset cgroup of this test holding only the first CPU; removed afterwards."""
    if len(ALLOWED) < 2:
        pytest.skip('needs 2 CPUs: a cpuset of one CPU must leave another to ask for')
    if os.geteuid() != 0 or not (CPUSET / 'tasks').is_file():
        pytest.skip('needs root and the cgroup v1 cpuset hierarchy to make a cpuset')
    group = CPUSET / f'ebf_identifier_test_{os.getpid()}_{domain}'
    group.mkdir()
    try:
        (group / 'cpuset.mems').write_text((CPUSET / 'cpuset.mems').read_text())
        (group / 'cpuset.cpus').write_text(str(ALLOWED[0]))
        yield group
    finally:
        # its processes are gone by now (the test waits for them); then the group goes
        wait_until(lambda: not (group / 'tasks').read_text().strip(), timeout=60)
        group.rmdir()


def test_a_cpu_the_cpuset_refuses_stops_the_node_naming_it(cpuset, domain):
    # the node may only use CPU ALLOWED[0] (its cgroup): asking for another is refused by the
    # system, and the node says so instead of running on CPUs it was not given
    tasks = str(cpuset / 'tasks')

    def join_cpuset():
        with open(tasks, 'w') as fh:
            fh.write(str(os.getpid()))
    proc = subprocess.run(
        [*_node_argv('identifier', None), '-p', f'cpu_affinity:=[{ALLOWED[-1]}]'],
        env=node_env(domain), capture_output=True, text=True, stdin=subprocess.DEVNULL,
        preexec_fn=join_cpuset, timeout=300)
    assert proc.returncode == 2, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith('identifier: ')]
    assert len(errors) == 1, proc.stderr
    assert (f'cpu_affinity: the system does not let this process run on CPU {ALLOWED[-1]}'
            in errors[0]), errors
