"""Scenario files outside the core: one bounded parse path, the shipped files, the ament lookup.

Hostile texts (an alias bomb, a self-referencing map, deep nesting, a huge file, a FIFO) end
in one ConfigError line naming the source, through a file, through a bag's stored scenario
and through a results file, and the two commands people use most (``run``, ``offline``) print
that line and exit 2.
"""

import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.io import ament
from ebf_identifier.io import scenario_file as scenario_io
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.core.errors import UserError
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.io.scenario_file import parse_parameter_text
from ebf_identifier.io.scenario_file import scenario_from_text

REPO = pathlib.Path(__file__).resolve().parents[2]
SPRING_TEXT = (REPO / 'config' / 'spring_stiffness_step.yaml').read_text()


def _billion_laughs() -> str:
    """The classic alias bomb: 9 levels of 9 aliases, 9^9 strings if expanded, in a parameter."""
    lines = ['/**:', '  ros__parameters:', '    identifier:',
             '      a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]']
    for k in range(1, 9):
        refs = ', '.join([f'*a{k - 1}'] * 9)
        lines.append(f'      a{k}: &a{k} [{refs}]')
    lines.append('      vary: *a8')
    return '\n'.join(lines) + '\n'


BOMB = _billion_laughs()
HOSTILE = {
    'billion_laughs': (BOMB, 4, r"anchor 'a0': anchors and aliases are not allowed"),
    'self_reference': ('/**:\n  ros__parameters: &r\n    scenario: *r\n', 2,
                       r"anchor 'r': anchors and aliases are not allowed"),
    'merge_key': (SPRING_TEXT.replace('    identifier:\n', '    base: &g {x: 1}\n    '
                                      'identifier:\n      <<: *g\n'),
                  SPRING_TEXT[:SPRING_TEXT.index('    identifier:\n')].count('\n') + 1,
                  r"anchor 'g'"),
    'deep_nesting': ('/**:\n  ros__parameters:\n    x: ' + '[' * 50000 + ']' * 50000 + '\n', 3,
                     r'nested deeper than 32 levels'),
}


def test_the_bomb_is_as_small_as_the_issues():
    assert len(BOMB.encode()) < 1024          # the one reported was 968 bytes


@pytest.mark.parametrize('case', sorted(HOSTILE))
def test_hostile_text_is_one_line_naming_source_and_line(case):
    text, line, problem = HOSTILE[case]
    with pytest.raises(ConfigError, match=rf'^runs/x \(scenario_yaml\): invalid YAML at line '
                                          rf'{line}: .*{problem}') as info:
        scenario_from_text(text, source='runs/x (scenario_yaml)')
    assert '\n' not in str(info.value) and len(str(info.value)) < 300


@pytest.mark.parametrize('case', sorted(HOSTILE))
def test_hostile_file_is_one_line_naming_the_file(case, tmp_path):
    text, line, problem = HOSTILE[case]
    path = tmp_path / 'hostile.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=rf'^{path}: invalid YAML at line {line}: .*{problem}'):
        load_scenario(path)


def test_size_bound_refuses_before_parsing_and_can_be_changed(tmp_path):
    big = tmp_path / 'big.yaml'
    big.write_text(SPRING_TEXT + '#' * scenario_io.MAX_BYTES + '\n')
    with pytest.raises(ConfigError, match=rf'^{big}: \d+ bytes or more, over the 1048576 bytes'):
        load_scenario(big)
    with pytest.raises(ConfigError, match=r'^bag: \d+ bytes or more, over the 1048576 bytes'):
        scenario_from_text(big.read_text(), source='bag')
    small = len(SPRING_TEXT.encode()) - 1
    with pytest.raises(ConfigError, match=rf'over the {small} bytes'):
        load_scenario(REPO / 'config' / 'spring_stiffness_step.yaml', max_bytes=small)
    with pytest.raises(ConfigError, match=rf'over the {small} bytes'):
        scenario_from_text(SPRING_TEXT, 'bag', max_bytes=small)
    assert load_scenario(big, max_bytes=2 * scenario_io.MAX_BYTES).name == 'spring_stiffness_step'


def test_non_regular_files_are_refused_without_opening(tmp_path):
    fifo = tmp_path / 'fifo.yaml'
    os.mkfifo(fifo)
    # in a child, so that a loader that opened the FIFO would block there, not here
    code = ('import sys; from ebf_identifier.io.scenario_file import parse_parameter_file\n'
            'try:\n    parse_parameter_file(sys.argv[1])\n'
            'except Exception as exc:\n    print(type(exc).__name__, exc)\n')
    out = subprocess.run([sys.executable, '-c', code, str(fifo)], capture_output=True, text=True,
                         timeout=120)
    assert out.stdout.strip() == f'ConfigError {fifo}: not a regular file', out.stderr
    with pytest.raises(ConfigError, match=rf"scenario '{tmp_path}': not a regular file"):
        load_scenario(tmp_path)


def test_text_errors_begin_with_the_source():
    with pytest.raises(ConfigError, match=r"^bag b1: expected a ROS 2 parameter file"):
        scenario_from_text('[1, 2]', 'bag b1')
    bad = SPRING_TEXT.replace('P: [100.0, 0.0, 0.0, 100.0]', 'P: [100.0, 0.0, 0.0, -100.0]')
    with pytest.raises(ConfigError, match=r'^bag b1: identifier.P: expected positive definite') \
            as info:
        scenario_from_text(bad, 'bag b1')
    assert info.value.parameter == 'identifier.P' and info.value.source == 'bag b1'
    with pytest.raises(ConfigError, match=r'^bag b1: expected the text of a parameter file'):
        parse_parameter_text(b'/**: {}', 'bag b1')


@pytest.mark.parametrize('name', scenario_io.list_scenarios())
def test_to_yaml_reads_back_as_the_same_parameters(name):
    sc = load_scenario(name)
    assert parse_parameter_text(scenario_yaml(sc), 'written') == sc.parameters
    assert scenario_from_text(scenario_yaml(sc), 'written').parameters == sc.parameters


def test_the_core_imports_no_yaml_library():
    code = ('import sys; import ebf_identifier.core.scenario, ebf_identifier.core.build, '
            'ebf_identifier.core.schema; print("yaml" in sys.modules)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert out.stdout.strip() == 'False', out.stderr


# ------------------------------------------------------------------ through a bag, a report
def test_bag_with_a_hostile_scenario_is_one_user_error(tmp_path):
    from ebf_identifier.io.bag import BagReader
    from ebf_identifier.io.bag import BagWriter
    from ebf_identifier.offline.replay import scenario_of_bag
    for name, text in (('bomb', BOMB), ('loop', HOSTILE['self_reference'][0])):
        with BagWriter(tmp_path / name, custom_data={'scenario_yaml': text}):
            pass
        with pytest.raises(UserError, match=r'anchors and aliases are not allowed') as info:
            scenario_of_bag(BagReader(tmp_path / name))
        assert '\n' not in str(info.value) and str(tmp_path / name) in str(info.value)


def test_results_file_with_a_hostile_scenario_is_one_user_error(tmp_path):
    from ebf_identifier.core.simulate import run_sampled
    from ebf_identifier.offline.report import load_run
    from ebf_identifier.io.results import from_history
    from ebf_identifier.io.results import save_results
    scenario = load_scenario('spring_stiffness_step').with_parameters(
        **{'simulation.duration': 0.2})
    plant = scenario.make_plant()
    data = from_history(run_sampled(scenario), plant.x_ref, plant.u_ref)
    path = save_results(tmp_path / 'r.npz', data, BOMB, 'offline-sampled')
    with pytest.raises(UserError, match=rf'^{path} \(its scenario\): invalid YAML at line 4: '
                                        r"anchor 'a0'"):
        load_run(path)


# ------------------------------------------------------------------ the commands: exit 2
def _cli(*args, cwd):
    return subprocess.run([sys.executable, '-m', 'ebf_identifier', *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd,
                          env=dict(os.environ, PYTHONPATH=os.pathsep.join(
                              [str(REPO), os.environ.get('PYTHONPATH', '')])))


@pytest.mark.parametrize('command', ['run', 'offline'])
@pytest.mark.parametrize('case', ['missing', 'invalid', 'bomb'])
def test_bad_scenario_is_one_line_and_exit_2(command, case, tmp_path):
    if case == 'missing':
        arg, expected = 'NOSUCH', r"scenario 'NOSUCH': not a file and not one of the shipped"
    elif case == 'invalid':
        arg, expected = 'BAD.yaml', r'BAD.yaml: identifier.P: expected positive definite'
        (tmp_path / arg).write_text(SPRING_TEXT.replace('P: [100.0, 0.0, 0.0, 100.0]',
                                                        'P: [100.0, 0.0, 0.0, -100.0]'))
    else:
        arg, expected = 'bomb.yaml', r"bomb.yaml: invalid YAML at line 4: anchor 'a0'"
        (tmp_path / arg).write_text(BOMB)
    out = _cli(command, arg, '--out', str(tmp_path / 'out'), cwd=tmp_path)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and 'Traceback' not in out.stderr, out.stderr
    assert lines[0].startswith(f'ebf_identifier {command}: error: ')
    import re
    assert re.search(expected, lines[0]), lines[0]
    assert not (tmp_path / 'out').exists() or not any((tmp_path / 'out').iterdir())


# ------------------------------------------------------------------ the one ament lookup
def test_one_lookup_serves_scenarios_executables_and_message_definitions(tmp_path, monkeypatch):
    from ebf_identifier.io.bag.schema import package_share_directory
    from ebf_identifier.ros.ros2run import get_package_prefix
    prefix = tmp_path / 'prefix'
    (prefix / 'share/ament_index/resource_index/packages').mkdir(parents=True)
    (prefix / 'share/ament_index/resource_index/packages/ebf_identifier').write_text('')
    (prefix / 'share/ebf_identifier/config').mkdir(parents=True)
    (prefix / 'share/ebf_identifier/config/only_here.yaml').write_text(SPRING_TEXT)
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep.join(['', str(prefix), '']))
    assert ament.package_prefix('ebf_identifier') == prefix
    assert get_package_prefix('ebf_identifier') == prefix
    assert package_share_directory('ebf_identifier') == prefix / 'share/ebf_identifier'
    assert scenario_io.config_dir() == prefix / 'share/ebf_identifier/config'
    assert scenario_io.list_scenarios() == ['only_here']
    assert ament.package_prefix('ebf_identifier_msgs') is None


def test_empty_prefix_entries_never_mean_the_current_directory(tmp_path, monkeypatch):
    from ebf_identifier.ros.ros2run import get_package_prefix
    (tmp_path / 'share/ament_index/resource_index/packages').mkdir(parents=True)
    (tmp_path / 'share/ament_index/resource_index/packages/ghost').write_text('')
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv('AMENT_PREFIX_PATH', os.pathsep)
    assert ament.prefixes() == [] and ament.share_dir('ghost') is None
    with pytest.raises(UserError, match=r"Package not found: 'ghost' \(searched "
                                        r'AMENT_PREFIX_PATH=:'):
        get_package_prefix('ghost')
    # without an installed package, the shipped scenarios come from the source tree
    assert scenario_io.config_dir() == REPO / 'config'
    assert 'spring_stiffness_step' in scenario_io.list_scenarios()


def test_shipped_scenarios_come_from_the_install_when_there_is_one():
    share = ament.share_dir('ebf_identifier')
    assert share is not None, ament.search_path_text()
    assert scenario_io.config_dir() == share / 'config'
    assert np.array_equal(sorted(p.stem for p in (REPO / 'config').glob('*.yaml')),
                          scenario_io.list_scenarios())
