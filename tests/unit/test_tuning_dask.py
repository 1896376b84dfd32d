"""Dask: batches on a real ``dask scheduler`` and two ``dask worker`` processes, started here
on the loopback interface, give the same results as in-process, bit for bit."""

import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from ebf_identifier.studies.tuning.problem import load_source
from ebf_identifier.studies.tuning.runners import DaskRunner
from ebf_identifier.studies.tuning.runners import InProcess
from ebf_identifier.studies.tuning.search import GainSpace
from ebf_identifier.studies.tuning.search import cma_search

pytest.importorskip('distributed')

HANG = 120.0          # s: a bound on every wait, never a pace


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _dask(*args, cwd):
    # the dask command of this interpreter's environment, in a session of its own; its
    # scratch space (dask's temporary-directory: lock files) under the test's folder
    env = dict(os.environ, DASK_TEMPORARY_DIRECTORY=str(cwd))
    return subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_' + args[0]]
                            + list(args[1:]), cwd=cwd, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def _wait(predicate, what: str, procs) -> None:
    deadline = time.monotonic() + HANG
    while not predicate():
        dead = [p.args for p in procs if p.poll() is not None]
        if dead:
            pytest.fail(f'{what}: a dask process ended early: {dead}')
        if time.monotonic() > deadline:
            pytest.fail(f'{what}: not within {HANG:.0f} s')
        time.sleep(0.1)


@pytest.fixture(scope='module')
def cluster(tmp_path_factory):
    """``tcp://127.0.0.1:PORT`` of a scheduler with two single-threaded workers."""
    cwd = tmp_path_factory.mktemp('dask')
    port = _free_port()
    address = f'tcp://127.0.0.1:{port}'
    procs = [_dask('scheduler', '--host', '127.0.0.1', '--port', str(port), '--no-dashboard',
                   cwd=cwd)]
    try:
        def listening():
            with socket.socket() as s:
                s.settimeout(1.0)
                return s.connect_ex(('127.0.0.1', port)) == 0
        _wait(listening, 'the scheduler listens', procs)
        for i in range(2):
            procs.append(_dask('worker', address, '--host', '127.0.0.1', '--nthreads', '1',
                               '--no-nanny', '--no-dashboard', '--name', f'w{i}',
                               '--local-directory', str(cwd / f'w{i}'), cwd=cwd))
        from distributed import Client
        with Client(address, timeout=HANG, set_as_default=False) as client:
            _wait(lambda: len(client.scheduler_info(n_workers=-1)['workers']) == 2,
                  'two workers joined', procs)
        yield address
    finally:
        _stop(procs)


def _stop(procs) -> None:
    """SIGTERM to each process group (workers first), a bounded wait, then SIGKILL."""
    for p in reversed(procs):
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    deadline = time.monotonic() + 10.0
    for p in reversed(procs):
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)


@pytest.fixture(scope='module')
def problems():
    a = load_source('spring_stiffness_G0_zero_step', changes={'simulation.duration': 8.0})
    b = load_source('spring_stiffness_step', changes={'simulation.duration': 8.0})
    return a, b


def _batches(src):
    space = GainSpace(elements=('g21', 'g22'), base=src.parameters, tune_c=True)
    grid = [(1.0, 1.0, 1.0), (2.0, 1.5, 1.3), (3.0, 2.5, 1.7), (2.5, 3.0, 0.5)]
    return [[space.member(z) for z in grid[:2]], [space.member(z) for z in grid[2:]]]


def test_batches_on_dask_equal_in_process(cluster, problems):
    ps, bs = [], []
    for src in problems:
        for batch in _batches(src):
            ps.append(src.whole())
            bs.append(batch)
    here = InProcess().map(ps, bs, metrics='all')
    with DaskRunner(cluster) as runner:
        there = runner.map(ps, bs, metrics='all')
        workers = runner.client.scheduler_info(n_workers=-1)['workers']
    assert len(workers) == 2
    assert there == here                      # every member, every score, bit for bit
    assert all(r.error is None for batch in here for r in batch)


def test_a_tuning_on_dask_equals_in_process(cluster, problems):
    src = problems[0]
    problem = src.problem(0.5)
    space = GainSpace(elements=('g21', 'g22'), base=src.parameters)

    def search(runner):
        r = cma_search(lambda ms: runner.map([problem], [ms])[0], space, budget=12, seed=7)
        return [(v, res.objective, res.scores) for _, v, res in r.evaluated()]
    with DaskRunner(cluster) as runner:
        there = search(runner)
    assert there == search(InProcess())


@pytest.mark.parametrize('address, match', [
    ('127.0.0.1:8786', r'--scheduler 127.0.0.1:8786: expected tcp://HOST:PORT'),
    ('tcp://127.0.0.1:{port}', r'--scheduler tcp://127.0.0.1:\d+: no Dask scheduler answered')],
    ids=['no-scheme', 'nobody-listens'])
def test_a_scheduler_that_cannot_be_reached_is_one_line(address, match):
    from ebf_identifier.core.errors import UserError
    with pytest.raises(UserError, match=match) as info:
        DaskRunner(address.format(port=_free_port()), timeout=2.0)
    assert '\n' not in str(info.value)
