"""Signals to a real ``python -m ebf_identifier run``: every node stops, the bag is finished.

Each test starts a realtime run of a 20 s scenario copy on its own domain, waits until the
orchestrator has reported estimates (so the run is mid-way), sends one signal, and checks the
exit code, that no node outlives the orchestrator, and -- for the signals it handles -- that
the bag got its ``metadata.yaml`` and reads back, and that the results are written and
marked partial. For SIGKILL the orchestrator cannot do anything: the nodes' parent-death
signal (SIGTERM) must still stop them, and the recorder must still close its bag.
"""

import os
import pathlib
import signal
import subprocess
import sys

import numpy as np
import pytest

from ebf_identifier.graph.harness import node_env
from tests.integration.helpers import REPO
from ebf_identifier.graph.harness import scenario_copy
from ebf_identifier.graph.harness import wait_until

#: s a node may take to be gone after its orchestrator died: it stops in well under a second
#: on an idle machine (a recorder finishing its bag takes longest); the bound only ends a wait
#: for a node that would never stop, so it is generous for a loaded machine
GONE_TIMEOUT = 120.0


def _children(pid: int) -> list[int]:
    """Pids whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in pathlib.Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
        except OSError:
            continue
        # pid (comm) state ppid ...: comm may hold spaces, so split after the last ')'
        if int(stat.rsplit(')', 1)[1].split()[1]) == pid:
            out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie waiting for its reaper counts as gone)."""
    try:
        stat = pathlib.Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return stat.rsplit(')', 1)[1].split()[0] != 'Z'


def _kill_all(pids) -> None:
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


@pytest.fixture
def run(tmp_path, domain):
    """Start a realtime run; yield (process, stdout path, run root, node pids); clean up."""
    scenario = scenario_copy(tmp_path, 'spring_stiffness_step', **{'simulation.duration': 20.0})
    out = tmp_path / 'stdout.txt'
    err = tmp_path / 'stderr.txt'
    root = tmp_path / 'runs'
    # no profile named: the orchestrator picks the installed loopback profile itself
    env = {k: v for k, v in node_env(domain).items() if k != 'FASTRTPS_DEFAULT_PROFILES_FILE'}
    with open(out, 'wb') as fo, open(err, 'wb') as fe:
        proc = subprocess.Popen(
            [sys.executable, '-m', 'ebf_identifier', 'run', str(scenario), '--mode', 'realtime',
             '--out', str(root), '--domain-id', str(domain), '--no-report'],
            env=env, cwd=REPO, stdout=fo, stderr=fe, stdin=subprocess.DEVNULL,
            start_new_session=True)
    nodes: list[int] = []
    state = {'proc': proc, 'out': out, 'err': err, 'root': root, 'nodes': nodes}
    try:
        # mid-run: the orchestrator reports a non-zero estimate count every 5 s
        assert wait_until(lambda: _reported_estimates(out) > 0 or proc.poll() is not None,
                          timeout=90.0, interval=0.1), 'no estimates reported'
        assert proc.poll() is None, f'run ended early:\n{err.read_text()}'
        nodes.extend(_children(proc.pid))
        assert len(nodes) == 3, f'expected 3 nodes, found {nodes}'
        yield state
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        wait_until(lambda: not any(_alive(p) for p in nodes), timeout=GONE_TIMEOUT)
        _kill_all(p for p in nodes if _alive(p))


def _reported_estimates(out: pathlib.Path) -> int:
    """The latest ``  N/M estimates`` count the orchestrator printed (0 if none yet)."""
    lines = [line for line in out.read_text(errors='replace').splitlines()
             if line.strip().endswith('estimates') and '/' in line]
    return int(lines[-1].split('/')[0]) if lines else 0


def _run_dir(root: pathlib.Path) -> pathlib.Path:
    (run_dir,) = root.iterdir()
    return run_dir


def _check_bag(run_dir: pathlib.Path) -> None:
    """The bag has metadata.yaml and reads back with samples and estimates."""
    from ebf_identifier.io.bag import BagReader
    from ebf_identifier.io import topics
    bag = run_dir / 'spring_stiffness_step'
    assert (bag / 'metadata.yaml').is_file(), sorted(p.name for p in bag.iterdir())
    reader = BagReader(bag)
    assert not reader.recovered, reader.warnings
    counts = {}
    for message in reader.messages([topics.SAMPLE, topics.ESTIMATE]):
        counts[message.topic] = counts.get(message.topic, 0) + 1
    assert counts.get(topics.SAMPLE, 0) > 0 and counts.get(topics.ESTIMATE, 0) > 0, counts


@pytest.mark.parametrize('signum, code', [
    (signal.SIGTERM, 143), (signal.SIGHUP, 129), (signal.SIGINT, 130),
], ids=['SIGTERM', 'SIGHUP', 'SIGINT'])
def test_signal_stops_nodes_finishes_bag_writes_partial_results(run, signum, code):
    proc = run['proc']
    proc.send_signal(signum)
    assert proc.wait(timeout=60.0) == code
    stderr = run['err'].read_text(errors='replace')
    assert 'Traceback' not in stderr, stderr
    assert wait_until(lambda: not any(_alive(p) for p in run['nodes']), timeout=GONE_TIMEOUT)
    run_dir = _run_dir(run['root'])
    _check_bag(run_dir)
    # results of what was collected, marked partial in the summary (file and stdout)
    from ebf_identifier.io.results import load_results
    data, _, source = load_results(run_dir / 'results.npz')
    assert 0 < len(data['index']) < 1001
    assert np.all(np.diff(data['index']) > 0)
    summary = (run_dir / 'summary.txt').read_text()
    name = signal.Signals(signum).name
    assert summary.startswith(f'PARTIAL: stopped by {name}; results hold {len(data["index"])} '
                              f'of 1001 samples'), summary
    assert f'PARTIAL: stopped by {name}' in run['out'].read_text()


def _environ(pid: int) -> dict:
    raw = pathlib.Path(f'/proc/{pid}/environ').read_bytes()
    return dict(item.split('=', 1) for item in raw.decode(errors='replace').split('\0')
                if '=' in item)


def test_sigkill_of_orchestrator_stops_every_node(run):
    proc = run['proc']
    # the nodes of an installed run use the installed Fast DDS loopback profile
    from ebf_identifier.ros.ros2run import get_package_prefix
    installed = (get_package_prefix('ebf_identifier') / 'share' / 'ebf_identifier' / 'config'
                 / 'fastdds' / 'localhost_only.xml')
    source = REPO / 'config' / 'fastdds' / 'localhost_only.xml'
    assert installed.read_text() == source.read_text()
    for pid in run['nodes']:
        assert _environ(pid)['FASTRTPS_DEFAULT_PROFILES_FILE'] == str(installed)
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(timeout=60) == -signal.SIGKILL
    # the kernel sends every node SIGTERM (parent-death signal): all stop by themselves
    assert wait_until(lambda: not any(_alive(p) for p in run['nodes']), timeout=GONE_TIMEOUT), \
        [p for p in run['nodes'] if _alive(p)]
    # SIGTERM is a stop request for the recorder too: its bag is finished
    _check_bag(_run_dir(run['root']))
    assert not (_run_dir(run['root']) / 'results.npz').exists()
