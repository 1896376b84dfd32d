"""``ebf_identifier.io.progress.Progress``: what the bar writes, on a terminal and in a log."""

import io

from ebf_identifier.io.progress import Progress


class Terminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self) -> bool:
        return True


def test_a_short_job_prints_nothing():
    out = io.StringIO()
    bar = Progress(10, 'replay', unit='msgs', stream=out, delay=1e9)
    bar.update(5)
    bar.close()
    assert out.getvalue() == ''


def test_in_a_log_a_draw_is_a_line_and_the_same_state_is_not_repeated():
    out = io.StringIO()
    bar = Progress(10, 'reidentify', unit='samples', stream=out, delay=0.0)
    bar.update(5)
    bar.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 1 and '\r' not in out.getvalue()
    assert lines[0].startswith('reidentify [' + '#' * 15 + '.' * 15 + ']  50%  5/10 samples')


def test_on_a_terminal_one_line_is_redrawn_and_close_shows_the_end():
    out = Terminal()
    bar = Progress(2.0, 'replay', unit='s', stream=out, delay=0.0, max_rate=1e-9)
    bar.update(1.0)
    bar.update(2.0)                      # within the redraw period: drawn by close
    assert '2.0/2.0 s' not in out.getvalue()
    bar.close()
    text = out.getvalue()
    assert text.startswith('\rreplay [') and text.endswith('\n') and text.count('\n') == 1
    assert '1.0/2.0 s' in text and text.rstrip('\n').split('\r')[-1].count('2.0/2.0 s') == 1


def test_an_empty_job_is_done():
    out = io.StringIO()
    bar = Progress(0, 'replay', stream=out, delay=0.0)
    bar.update(0)
    assert '100%' in out.getvalue()
