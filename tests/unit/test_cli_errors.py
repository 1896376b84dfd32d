"""The command line's last line of defence: one line on stderr and the documented exit code."""

import errno

import pytest

from ebf_identifier import cli
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.core.errors import UserError


def _raising(exc):
    def main(args):
        raise exc
    return main


@pytest.fixture
def failing(monkeypatch):
    """``cli.main(['offline', 'x'])`` with the command raising the given exception."""
    def run(exc):
        parser = cli.build_parser()

        def build():
            parser.set_defaults(_main=_raising(exc))
            for action in parser._subparsers._group_actions:
                for sub in action.choices.values():
                    sub.set_defaults(_main=_raising(exc))
            return parser
        monkeypatch.setattr(cli, 'build_parser', build)
        return cli.main(['offline', 'x'])
    return run


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'Traceback' not in err, err
    return err.rstrip('\n')


@pytest.mark.parametrize(('exc', 'code', 'text'), [
    (UserError('bad.yaml: plant.model: expected one of ...'), 2,
     'ebf_identifier offline: error: bad.yaml: plant.model: expected one of ...'),
    (ConfigError('expected a float', parameter='simulation.dt', source='s.yaml'), 2,
     'ebf_identifier offline: error: s.yaml: simulation.dt: expected a float'),
    (OSError(errno.ENOSPC, 'No space left on device', 'out/a.png'), 74,
     'ebf_identifier offline: error: out/a.png: No space left on device (ENOSPC)'),
    (OSError(errno.EROFS, 'Read-only file system', 'out'), 74,
     'ebf_identifier offline: error: out: Read-only file system (EROFS)'),
    (FileNotFoundError(errno.ENOENT, 'No such file or directory', 'a', None, 'b'), 74,
     'ebf_identifier offline: error: a -> b: No such file or directory (ENOENT)'),
    (PermissionError(errno.EACCES, 'Permission denied', b'caf\xe9'), 74,
     'ebf_identifier offline: error: caf\\udce9: Permission denied (EACCES)'),
    (KeyboardInterrupt(), 130, 'ebf_identifier offline: interrupted'),
    (UserError('two\nlines'), 2, 'ebf_identifier offline: error: two\\nlines'),
], ids=['user', 'config', 'enospc', 'erofs', 'two-paths', 'bytes-path', 'ctrl-c',
        'newline'])
def test_every_failure_is_one_line_with_its_exit_code(failing, capsys, exc, code, text):
    assert failing(exc) == code
    assert _one_line(capsys) == text


def test_a_bug_says_so_in_one_line(failing, capsys, monkeypatch):
    monkeypatch.delenv('EBF_TRACEBACK', raising=False)
    assert failing(TypeError('unsupported operand')) == cli.EXIT_BUG
    assert _one_line(capsys) == ('ebf_identifier offline: internal error (a bug): TypeError: '
                                 'unsupported operand')


def test_ebf_traceback_shows_the_bug(failing, monkeypatch):
    monkeypatch.setenv('EBF_TRACEBACK', '1')
    with pytest.raises(TypeError):
        failing(TypeError('unsupported operand'))


def test_a_user_errors_exit_code_is_kept(failing, capsys):
    exc = UserError('stopped by SIGTERM')
    exc.exit_code = 143
    assert failing(exc) == 143
    _one_line(capsys)


def test_a_failed_nodes_message_keeps_its_own_error_lines():
    from ebf_identifier.commands.run import one_line_failure
    message = ('node recorder failed (exit code 1); its last log lines (logs/recorder.log):\n'
               '    [INFO] [1.0] [recorder]: recording to runs/x\n'
               '    recorder: error: [Errno 28] No space left on device (ENOSPC): \'b_0.mcap\'\n'
               '    [INFO] [2.0] [ebf_identifier.recorder]: bag runs/x: 5 messages\n'
               '      /ebf/plant/sample: 5\n')
    assert one_line_failure(message) == (
        'node recorder failed (exit code 1); its last log lines (logs/recorder.log): '
        "recorder: error: [Errno 28] No space left on device (ENOSPC): 'b_0.mcap'")
    assert one_line_failure('the run produced no estimate') == 'the run produced no estimate'
    assert one_line_failure('node identifier failed (exit code 1); log:\n  [WARN] x\n  last\n') \
        == 'node identifier failed (exit code 1); log: last'
