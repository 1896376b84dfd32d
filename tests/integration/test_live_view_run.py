"""The live view of a real realtime ``run`` on a terminal (a pseudo-terminal here), and its
plain fallback: ``run`` as its own process, its stdout a pty."""

import os
import pty
import select
import subprocess
import sys

import pytest

from ebf_identifier.graph.harness import node_env
from ebf_identifier.graph.harness import scenario_copy

pytestmark = pytest.mark.integration


def _run_on_a_terminal(tmp_path, domain, *extra) -> str:
    """Everything ``run`` (2 s of the spring in realtime) writes to its terminal."""
    scenario = scenario_copy(tmp_path, 'spring_stiffness_step', **{'simulation.duration': 2.0})
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [sys.executable, '-m', 'ebf_identifier', 'run', str(scenario), '--mode', 'realtime',
         '--out', str(tmp_path / 'runs'), '--domain-id', str(domain), '--no-record',
         '--no-report', *extra], stdout=slave, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
        env=node_env(domain, COLUMNS=100, LINES=40))
    os.close(slave)
    out = b''
    try:
        while True:   # read until the terminal closes (the process has ended)
            ready, _, _ = select.select([master], [], [], 120.0)
            assert ready, 'run wrote nothing for 120 s'
            try:
                chunk = os.read(master, 65536)
            except OSError:          # EIO: the other side is closed
                break
            if not chunk:
                break
            out += chunk
        assert proc.wait(60) == 0, proc.stderr.read().decode()
    finally:
        os.close(master)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return out.decode(errors='replace')


def test_realtime_run_redraws_one_screen_and_leaves_the_final_frame(tmp_path, domain):
    out = _run_on_a_terminal(tmp_path, domain)
    assert out.count('\x1b[?25l') == 1 and '\x1b[?25h' in out     # cursor hidden, restored
    frames = out.split('\x1b[?25h')[0].split('\x1b[2Kprogress [')
    assert len(frames) >= 3, out                                    # redrawn, not printed once
    final = frames[-1]
    assert '101/101 estimates' in final and 't = 2.00 s' in final   # 2 s / 0.02 s + 1 samples
    assert 'plant    FINISHED' in final
    assert 'g21' in final and 'identifier: identifier' in final     # element, diagnostics
    assert 'Identification error' in out.split('\x1b[?25h')[1]      # the summary after it


def test_no_live_prints_plain_lines(tmp_path, domain):
    out = _run_on_a_terminal(tmp_path, domain, '--no-live')
    assert '\x1b[' not in out and 'Identification error' in out
