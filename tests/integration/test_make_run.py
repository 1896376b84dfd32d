"""``make run`` killed: the run under a make-like parent stops when that parent dies.

GNU make passes no SIGTERM on to its recipe; ``run`` with ``MAKELEVEL`` set asks for SIGTERM
when its parent dies (``PR_SET_PDEATHSIG``). The parent here is a small Python process that
starts ``python -m ebf_identifier run`` with ``MAKELEVEL=1`` and waits, as make does; it is
killed with SIGTERM, and the run must stop as on its own SIGTERM: nodes gone, bag finished,
``summary.txt`` marked partial.
"""

import signal
import subprocess
import sys

import pytest

from ebf_identifier.graph.harness import node_env
from tests.integration.helpers import REPO
from ebf_identifier.graph.harness import scenario_copy
from ebf_identifier.graph.harness import wait_until
from tests.integration.test_signals import GONE_TIMEOUT
from tests.integration.test_signals import _alive
from tests.integration.test_signals import _children
from tests.integration.test_signals import _check_bag
from tests.integration.test_signals import _kill_all
from tests.integration.test_signals import _reported_estimates
from tests.integration.test_signals import _run_dir

pytestmark = pytest.mark.integration

#: The make-like parent: start the run, print its pid, wait for it (make's recipe shape).
PARENT = ('import subprocess, sys\n'
          'child = subprocess.Popen(sys.argv[1:])\n'
          'print(child.pid, flush=True)\n'
          'sys.exit(child.wait())\n')


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='PR_SET_PDEATHSIG is Linux')
def test_run_under_make_stops_when_make_is_terminated(tmp_path, domain):
    scenario = scenario_copy(tmp_path, 'spring_stiffness_step', **{'simulation.duration': 20.0})
    root, out = tmp_path / 'runs', tmp_path / 'stdout.txt'
    env = {k: v for k, v in node_env(domain, MAKELEVEL=1).items()
           if k != 'FASTRTPS_DEFAULT_PROFILES_FILE'}
    with open(out, 'wb') as fo:
        parent = subprocess.Popen(
            [sys.executable, '-c', PARENT, sys.executable, '-m', 'ebf_identifier', 'run',
             str(scenario), '--mode', 'realtime', '--out', str(root), '--domain-id',
             str(domain), '--no-report'],
            env=env, cwd=REPO, stdout=fo, stderr=subprocess.DEVNULL,
            stdin=subprocess.DEVNULL, start_new_session=True)
    run_pid, nodes = None, []
    try:
        assert wait_until(lambda: _reported_estimates(out) > 0 or parent.poll() is not None,
                          timeout=90.0, interval=0.1), 'no estimates reported'
        assert parent.poll() is None, out.read_text()
        run_pid = int(out.read_text().split()[0])
        nodes = _children(run_pid)
        assert len(nodes) == 3, nodes
        parent.send_signal(signal.SIGTERM)          # make alone, not its process group
        assert parent.wait(timeout=60) == -signal.SIGTERM
        assert wait_until(lambda: not _alive(run_pid), timeout=60.0), 'the run went on'
        assert wait_until(lambda: not any(_alive(p) for p in nodes), timeout=GONE_TIMEOUT)
        run_dir = _run_dir(root)
        _check_bag(run_dir)
        assert (run_dir / 'summary.txt').read_text().startswith('PARTIAL: stopped by SIGTERM')
    finally:
        if parent.poll() is None:
            parent.kill()
        parent.wait()
        _kill_all(p for p in [run_pid, *nodes] if p is not None and _alive(p))
