"""Full and read-only output disks: one line, no partial file, and the retry succeeds.

Real file systems, not mocks: a small tmpfs filled up to a few KiB (a full disk) and a tmpfs
remounted read-only, mounted under ``tmp_path`` and unmounted at teardown. Mounting needs
root; otherwise each test is skipped with that reason (root ignores permission bits, so
``chmod`` would not make a read-only disk). Covers ``report``, ``offline``,
``replay --offline`` and ``run`` (the recorder writing into the full disk, a real graph).
"""

import os
import pathlib
import subprocess
import sys

import pytest

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.bag import BagWriter
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.studies.reproduce.runner import scaled
from ebf_identifier.io.results import from_history
from ebf_identifier.io.results import save_results
from ebf_identifier.io.scenario_file import load_scenario
from tests.integration.helpers import recorded_run

pytestmark = pytest.mark.integration

MiB = 1 << 20


class SmallDisk:
    """A tmpfs of ``size`` bytes at ``path``; :meth:`fill` leaves ``free`` bytes free."""

    def __init__(self, path: pathlib.Path, size: int):
        self.path = path
        self.filler = path / 'filler'
        path.mkdir()
        _mount('-t', 'tmpfs', '-o', f'size={size}', 'tmpfs', str(path))

    def fill(self, free: int) -> None:
        st = os.statvfs(self.path)
        room = st.f_bavail * st.f_frsize - free
        fd = os.open(self.filler, os.O_WRONLY | os.O_CREAT, 0o644)
        try:
            os.posix_fallocate(fd, 0, max(room, 1))
        finally:
            os.close(fd)

    def free(self) -> None:
        self.filler.unlink()

    def read_only(self) -> None:
        _mount('-o', 'remount,ro', str(self.path))

    def entries(self) -> list:
        """Every path on the disk but the filler, relative, sorted."""
        return sorted(str(p.relative_to(self.path)) for p in self.path.rglob('*')
                      if p != self.filler)

    def unmount(self) -> None:
        subprocess.run(['umount', '-l', str(self.path)], check=False)


def _mount(*args: str) -> None:
    proc = subprocess.run(['mount', *args], capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs ({proc.stderr.strip() or proc.returncode})')


@pytest.fixture
def disk(tmp_path):
    """Make a small tmpfs with ``disk(size)`` (root only; skipped otherwise)."""
    if os.geteuid() != 0:
        pytest.skip('needs root to mount a tmpfs (a real full or read-only disk)')
    made = []

    def make(size: int = 4 * MiB) -> SmallDisk:
        made.append(SmallDisk(tmp_path / f'disk{len(made)}', size))
        return made[-1]
    yield make
    for d in made:
        d.unmount()


@pytest.fixture(scope='module')
def results_npz(tmp_path_factory) -> pathlib.Path:
    """A results file of a short offline run (the report's source)."""
    scenario = scaled(load_scenario('spring_stiffness_step'), 0.2)
    plant = scenario.make_plant()
    data = from_history(run_sampled(scenario), plant.x_ref, plant.u_ref)
    return save_results(tmp_path_factory.mktemp('src') / 'results.npz', data,
                        scenario_yaml(scenario), 'offline-sampled')


@pytest.fixture(scope='module')
def recorded(tmp_path_factory, module_domain):
    """A real recorded run (RunResult) on an ordinary disk."""
    return recorded_run(tmp_path_factory.mktemp('runs'), module_domain)


def _cli(*argv, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-m', 'ebf_identifier', *map(str, argv)],
                          capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)


def _one_line(proc, command: str, reason: str) -> str:
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert 'Traceback' not in proc.stderr, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f'ebf_identifier {command}: error: '), lines[0]
    assert reason in lines[0], lines[0]
    assert proc.returncode != 0
    return lines[0]


def test_report_on_a_full_disk_leaves_nothing_and_the_retry_succeeds(disk, results_npz):
    d = disk()
    d.fill(free=40 * 1024)  # room for about one figure
    out = d.path / 'report'
    proc = _cli('report', results_npz, '--out', out)
    line = _one_line(proc, 'report', 'No space left on device')
    assert str(d.path) in line
    assert proc.returncode == 74
    assert d.entries() in ([], ['report']), d.entries()   # no PNG, no temporary file
    d.free()
    retry = _cli('report', results_npz, '--out', out)
    assert retry.returncode == 0, retry.stderr
    assert (out / 'summary.md').is_file() and (out / 'controls.png').stat().st_size > 0


def test_report_on_a_read_only_disk_is_one_line(disk, results_npz):
    d = disk()
    d.read_only()
    proc = _cli('report', results_npz, '--out', d.path / 'report')
    assert str(d.path / 'report') in _one_line(proc, 'report', 'Read-only file system')
    assert proc.returncode == 74


def test_offline_on_a_full_disk_leaves_nothing_and_the_retry_succeeds(disk):
    d = disk()
    d.fill(free=64 * 1024)  # less than the .npz and .csv together
    proc = _cli('offline', 'spring_stiffness_step', '--out', d.path)
    _one_line(proc, 'offline', 'No space left on device')
    assert d.entries() == [], d.entries()
    d.free()
    retry = _cli('offline', 'spring_stiffness_step', '--out', d.path)
    assert retry.returncode == 0, retry.stderr
    assert d.entries() == ['spring_stiffness_step-sampled.csv',
                           'spring_stiffness_step-sampled.npz']


def test_offline_on_a_read_only_disk_is_one_line(disk):
    d = disk()
    d.read_only()
    proc = _cli('offline', 'spring_stiffness_step', '--out', d.path / 'out')
    _one_line(proc, 'offline', 'Read-only file system')


def test_replay_offline_on_a_full_disk_removes_its_new_bag(disk, recorded):
    d = disk()
    d.fill(free=48 * 1024)
    proc = _cli('replay', recorded.bag, '--offline', '--out', d.path)
    _one_line(proc, 'replay', 'No space left on device')
    assert d.entries() == [], d.entries()   # the incomplete bag is gone
    d.free()
    retry = _cli('replay', recorded.bag, '--offline', '--out', d.path)
    assert retry.returncode == 0, retry.stderr
    name = f'{recorded.bag.name}-reid'   # the same name: nothing was left in its way
    assert (d.path / name / 'metadata.yaml').is_file()
    assert (d.path / f'{name}.npz').is_file()


def test_replay_offline_on_a_read_only_disk_is_one_line(disk, recorded):
    d = disk()
    d.read_only()
    proc = _cli('replay', recorded.bag, '--offline', '--out', d.path / 'out')
    _one_line(proc, 'replay', 'Read-only file system')


def test_run_whose_recorder_fills_the_disk_is_one_line_and_the_retry_succeeds(disk, domain):
    d = disk(16 * MiB)
    d.fill(free=256 * 1024)   # the bag outgrows it mid-run
    proc = _cli('run', 'spring_stiffness_step', '--out', d.path, '--domain-id', domain,
                '--no-report')
    line = _one_line(proc, 'run', 'No space left on device')
    assert 'recorder' in line and '.mcap' in line, line
    assert not [e for e in d.entries() if e.endswith('.tmp')], d.entries()
    assert not [e for e in d.entries() if e.endswith('results.npz')]
    d.free()
    retry = _cli('run', 'spring_stiffness_step', '--out', d.path, '--domain-id', domain,
                 '--no-report')
    assert retry.returncode == 0, retry.stderr
    runs = sorted(p for p in d.path.iterdir() if p.name.startswith('spring_stiffness_step-'))
    assert (runs[-1] / 'results.npz').is_file() and (runs[-1] / 'summary.txt').is_file()


def test_bag_writer_on_a_full_disk_fails_once_and_closes_what_it_can(disk):
    d = disk(1 * MiB)
    d.fill(free=96 * 1024)
    writer = BagWriter(d.path / 'bag', compression='none', chunk_size=4096)
    writer.add_topic('/ebf/plant/status', 'ebf_identifier_msgs/msg/RunStatus', [])
    with pytest.raises(OSError) as info:
        for k in range(100_000):
            writer.write('/ebf/plant/status', b'\0\1\0\0' + bytes(512), k + 1, k + 1)
    assert info.value.filename == str(d.path / 'bag' / 'bag_0.mcap')
    assert 'No space left on device (ENOSPC)' in str(info.value)
    writer.close()                      # does not raise a second time
    assert writer.error.startswith('No space left on device')
    assert d.entries() == ['bag', 'bag/bag_0.mcap']   # no metadata.yaml.tmp
    d.free()
    reader = BagReader(d.path / 'bag')  # every complete chunk is recovered
    assert reader.recovered
    assert sum(1 for _ in reader.messages(['/ebf/plant/status'])) > 0
