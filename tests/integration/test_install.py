"""The install layout: interface files, and executables resolved exactly as ``ros2 run`` does."""

import json
import os
import re
import subprocess

import pytest

from ebf_identifier.ros.ros2run import get_executable_path
from ebf_identifier.ros.ros2run import get_package_prefix
from tests.integration.helpers import REPO
from ebf_identifier.graph.harness import wait_until

pytestmark = pytest.mark.integration

MSGS = sorted(p.name for p in (REPO / 'msg_defs' / 'msg').glob('*.msg'))
SCENARIO = REPO / 'config' / 'spring_stiffness_step.yaml'


def console_scripts() -> list[str]:
    """The console scripts setup.py declares (the executables ros2 run can find)."""
    text = (REPO / 'setup.py').read_text()
    return re.findall(r"'(\w+) = ebf_identifier[\w.]*:main'", text)


def test_every_message_is_installed_with_its_type_hash():
    share = get_package_prefix('ebf_identifier_msgs') / 'share' / 'ebf_identifier_msgs' / 'msg'
    assert MSGS == sorted(['Identifiability.msg', 'IdentifierEstimate.msg',
                           'PlantDescription.msg', 'PlantSample.msg', 'RunStatus.msg',
                           'SampleHeader.msg', 'SampleRejection.msg'])
    for name in MSGS:
        installed = share / name
        assert installed.read_text() == (REPO / 'msg_defs' / 'msg' / name).read_text()
        meta = json.loads(installed.with_suffix('.json').read_text())
        hash_string = meta['type_hashes'][0]['hash_string']
        assert re.fullmatch(r'RIHS01_[0-9a-f]{64}', hash_string), hash_string
        assert installed.with_suffix('.idl').is_file()


def test_package_prefix_comes_from_the_ament_marker():
    prefix = get_package_prefix('ebf_identifier')
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'ebf_identifier'
    assert marker.is_file()
    assert str(prefix) in os.environ['AMENT_PREFIX_PATH'].split(os.pathsep)
    assert (prefix / 'share' / 'ebf_identifier' / 'package.xml').is_file()
    assert sorted(p.name for p in (prefix / 'share' / 'ebf_identifier' / 'config').glob(
        '*.yaml')) == sorted(p.name for p in (REPO / 'config').glob('*.yaml'))
    claims = prefix / 'share' / 'ebf_identifier' / 'config' / 'claims'    # not scenarios
    assert sorted(p.name for p in claims.glob('*.yaml')) == sorted(
        p.name for p in (REPO / 'config' / 'claims').glob('*.yaml'))
    layouts = prefix / 'share' / 'ebf_identifier' / 'config' / 'foxglove'
    assert sorted(p.name for p in layouts.glob('*.json')) == sorted(
        p.name for p in (REPO / 'config' / 'foxglove').glob('*.json')) != []


@pytest.mark.parametrize('exe', console_scripts())
def test_executable_resolves_under_lib_package(exe):
    path = get_executable_path('ebf_identifier', exe)
    assert path.parent == get_package_prefix('ebf_identifier') / 'lib' / 'ebf_identifier'
    assert path.name == exe and os.access(path, os.X_OK)


def test_unknown_package_and_executable_are_errors():
    from ebf_identifier.core.errors import UserError
    with pytest.raises(UserError, match="Package not found: 'no_such_pkg'"):
        get_executable_path('no_such_pkg', 'x')
    with pytest.raises(UserError, match="No executable found: 'no_such_exe'"):
        get_executable_path('ebf_identifier', 'no_such_exe')


def _run_until(procs, name, argv, pattern, timeout=60.0):   # a bound on a hang
    p = procs.start(name, argv)
    ok = wait_until(lambda: re.search(pattern, procs.log(name)) or p.poll() is not None,
                    timeout)
    return p, ok


# How each executable shows, with --ros-args --params-file, that it read the scenario:
# extra arguments, what its log says, its exit code after SIGINT (None: any non-zero).
RUNS = {
    'identifier': ([], r'scenario spring_stiffness_step: n = 2, m = 1, varying \[.g21.\]', 0),
    'plant_simulator': (['-p', 'wait_timeout:=0.5'],
                        r'(?s)scenario spring_stiffness_step: 2501 samples at dt = 0.02 s.*'
                        r'no subscribers after 0.5 s', 1),
    'recorder': (['-p', 'output:={tmp}/bag'], r'[Rr]ecording', 0),
    'replayer': (['-p', 'bag:={tmp}/no_such_bag'], r'no_such_bag', None),
    'foxglove_bridge': (['-p', 'port:=0'], r'Foxglove WebSocket server on ws://127\.0\.0\.1:'
                        r'\d+, this machine only', 0),
    # a mapping file beside the scenario (whose parameters it does not declare)
    'topic_adapter': (['--params-file', str(REPO / 'examples' / 'cart_pendulum_mapping.yaml')],
                      r'mapping cart_pendulum: n = 4, m = 1 from 2 topic\(s\)', 0),
}


@pytest.mark.parametrize('exe', [e for e in console_scripts() if e != 'ebf_identifier'])
def test_executable_runs_with_params_file(exe, procs, tmp_path):
    """``ros2 run ebf_identifier <exe> --ros-args --params-file <scenario>`` as ros2run runs it."""
    extra, pattern, expected_code = RUNS[exe]
    argv = [str(get_executable_path('ebf_identifier', exe)), '--ros-args', '--params-file',
            str(SCENARIO)] + [a.format(tmp=tmp_path) for a in extra]
    p, ok = _run_until(procs, exe, argv, pattern)
    assert ok, procs.log(exe)
    assert re.search(pattern, procs.log(exe)), procs.log(exe)
    if expected_code != 0:
        p.wait(60)            # it ends by itself (nobody listens / nothing to replay)
    code = procs.stop(exe)
    assert 'Traceback' not in procs.log(exe)
    if expected_code is None:
        assert code != 0, procs.log(exe)
    else:
        assert code == expected_code, procs.log(exe)


def test_cli_executable_runs():
    out = subprocess.run([str(get_executable_path('ebf_identifier', 'ebf_identifier')),
                          '--help'], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and 'offline' in out.stdout and 'run' in out.stdout
