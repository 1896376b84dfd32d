"""``ebf_identifier.io.paths``: a new output path never lands on anything that is there."""

import pytest

from ebf_identifier.io import paths
from ebf_identifier.io.paths import fresh_dir
from ebf_identifier.io.paths import fresh_path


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


# ---------------------------------------------------------------------------- atomic_write
def test_atomic_write_puts_the_whole_file_in_place_with_umask_permissions(tmp_path):
    import os
    target = tmp_path / 'a.txt'
    with paths.atomic_write(target) as fh:
        fh.write('complete\n')
        assert not target.exists()       # not visible until complete
    assert target.read_text() == 'complete\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a.txt']   # no temporary left
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask


def test_atomic_write_leaves_nothing_when_the_block_fails(tmp_path):
    target = tmp_path / 'a.bin'
    with pytest.raises(RuntimeError, match='half-way'):
        with paths.atomic_write(target, 'wb') as fh:
            fh.write(b'partial')
            raise RuntimeError('half-way')
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize('kind', ['file', 'dangling-link'])
def test_atomic_write_never_overwrites(tmp_path, kind):
    target = tmp_path / 'a.txt'
    if kind == 'file':
        target.write_text('old')
    else:
        target.symlink_to(tmp_path / 'elsewhere')
    with pytest.raises(FileExistsError):
        with paths.atomic_write(target) as fh:
            fh.write('new')
    assert not (tmp_path / 'elsewhere').exists()
    if kind == 'file':
        assert target.read_text() == 'old'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a.txt']


def test_atomic_write_refuses_a_target_that_appears_while_writing(tmp_path):
    target = tmp_path / 'a.txt'
    with pytest.raises(FileExistsError):
        with paths.atomic_write(target) as fh:
            fh.write('mine')
            target.write_text('theirs')       # another process got there first
    assert target.read_text() == 'theirs'
    assert sorted(p.name for p in tmp_path.iterdir()) == ['a.txt']


def test_output_group_removes_what_it_wrote_when_a_later_file_fails(tmp_path):
    (tmp_path / 'before.txt').write_text('kept')
    with pytest.raises(OSError):
        with paths.OutputGroup() as group:
            with paths.atomic_write(tmp_path / 'one.txt', group=group) as fh:
                fh.write('1')
            with paths.atomic_write(tmp_path / 'two.txt', group=group):
                raise OSError(28, 'No space left on device')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['before.txt']


def test_a_write_error_names_the_file(tmp_path):
    with pytest.raises(OSError) as info:
        with paths.atomic_write(tmp_path / 'a.txt'):
            raise OSError(28, 'No space left on device')
    assert info.value.filename == str(tmp_path / 'a.txt')


def test_output_dir_refuses_a_file_in_the_way(tmp_path):
    from ebf_identifier.core.errors import UserError
    (tmp_path / 'f').write_text('')
    assert paths.output_dir(tmp_path / 'new' / 'deep') == tmp_path / 'new' / 'deep'
    with pytest.raises(UserError, match='--out .*f: exists and is not a folder'):
        paths.output_dir(tmp_path / 'f', '--out')
    with pytest.raises(UserError, match='not a folder'):
        paths.output_dir(tmp_path / 'f' / 'sub', '--out')
