"""``ebf_identifier.paths``: a new output path never lands on anything that is there."""

import pytest

from ebf_identifier import paths
from ebf_identifier.paths import fresh_dir
from ebf_identifier.paths import fresh_path


def test_free_path_is_kept_and_nothing_is_created(tmp_path):
    assert fresh_path(tmp_path / 'run') == tmp_path / 'run'
    assert not (tmp_path / 'run').exists()


@pytest.mark.parametrize('kind', ['dir', 'file', 'dangling-link'])
def test_anything_there_counts_as_taken(tmp_path, kind):
    target = tmp_path / 'bag'
    if kind == 'dir':
        target.mkdir()
    elif kind == 'file':
        target.write_text('')
    else:
        target.symlink_to(tmp_path / 'nowhere')
    assert fresh_path(target) == tmp_path / 'bag-2'


def test_suffix_counts_up_past_taken_names_and_goes_on_the_last_component(tmp_path):
    (tmp_path / 'run.v1').mkdir()
    (tmp_path / 'run.v1-2').mkdir()
    (tmp_path / 'run.v1-3').symlink_to(tmp_path / 'nowhere')        # dangling: taken
    assert fresh_path(tmp_path / 'run.v1') == tmp_path / 'run.v1-4'
    assert fresh_path(str(tmp_path / 'other')) == tmp_path / 'other'


def test_fresh_dir_creates_an_empty_folder_and_its_parents(tmp_path):
    made = fresh_dir(tmp_path / 'a' / 'b')
    assert made == tmp_path / 'a' / 'b' and made.is_dir() and not any(made.iterdir())
    (made / 'keep').write_text('x')
    again = fresh_dir(tmp_path / 'a' / 'b')
    assert again == tmp_path / 'a' / 'b-2' and not any(again.iterdir())
    assert (made / 'keep').read_text() == 'x'


def test_fresh_dir_skips_a_folder_made_between_the_check_and_mkdir(tmp_path, monkeypatch):
    (tmp_path / 'run').mkdir()
    (tmp_path / 'run-2').mkdir()
    monkeypatch.setattr(paths, '_taken', lambda path: False)       # the check always loses
    assert fresh_dir(tmp_path / 'run') == tmp_path / 'run-3'


def test_fresh_dir_under_a_file_raises_instead_of_counting_forever(tmp_path):
    (tmp_path / 'file').write_text('')
    with pytest.raises(NotADirectoryError):
        fresh_dir(tmp_path / 'file' / 'run')
