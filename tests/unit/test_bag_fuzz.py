"""Valid bags mutated and truncated 600 ways (fixed seed): ``info``, BagReader and the offline
replayer only ever fail with a clear one-line error (BagError / UserError) or succeed --
never another exception, a traceback or a hang.

The valid bags are the same bytes on every run: fixed messages, fixed stamps, CDR with zeroed
padding, and chunks closed by size only (the writer's wall-clock flush is pushed out of reach),
so every numbered case is the same mutation of the same file everywhere. Three chunkings (zstd
in chunks of 4 KiB and 1 KiB, uncompressed in 4 KiB) put chunk boundaries, indexes and CRCs in
different places. (Case ``257-zstd1k-flip`` flips a high bit of a chunk index's offset: a reader
that seeks there without checking gets ``OSError: [Errno 22]`` on ext4.)

No ROS graph is needed (messages are encoded from the installed definitions). Most mutations
run in-process; a sample of 20 runs the command line as subprocesses to check exit codes and
stderr.
"""

import hashlib
import os
import pathlib
import random
import shutil
import signal
import subprocess
import sys

import pytest

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagError
from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.bag import BagWriter
from ebf_identifier.io.bag import format_info
from ebf_identifier.io.bag import message_definition
from ebf_identifier.core.errors import UserError

SEED = 20261213
MUTATIONS = 600
SUBPROCESS_SAMPLE = 20
PER_CASE_TIMEOUT = 20.0        # s, in-process (SIGALRM)

#: The valid bags: name -> (compression, chunk size in bytes).
CHUNKINGS = {'zstd': ('zstd', 4096), 'none': ('none', 4096), 'zstd1k': ('zstd', 1024)}

#: Longer than any run: chunks are closed by size alone, never by wall time.
NO_TIME_FLUSH = 1e9

SAMPLE_TYPE = 'ebf_identifier_msgs/msg/PlantSample'
ESTIMATE_TYPE = 'ebf_identifier_msgs/msg/IdentifierEstimate'


class Hang(Exception):
    pass


def _write_valid_bags(root: pathlib.Path) -> dict:
    """Small bags of a spring run, one per :data:`CHUNKINGS` entry, several chunks each.

    Messages are encoded by mcap_ros2 from the installed definitions: rclpy's
    serialize_message() leaves the CDR alignment padding uninitialised, so its bytes (and every
    compressed chunk after them) would differ from one process to the next.
    """
    from mcap_ros2._dynamic import serialize_dynamic
    from ebf_identifier.io.scenario_file import load_scenario
    from ebf_identifier.core.simulate import PlantSimulation
    from ebf_identifier.ros.conversions import estimate_msg
    from ebf_identifier.ros.conversions import sample_msg
    scenario = load_scenario('spring_stiffness_step')
    encoders = {}
    for name in (SAMPLE_TYPE, ESTIMATE_TYPE):
        encoders.update(serialize_dynamic(name, message_definition(name)[1]))
    offer = [{'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
              'durability': 'volatile'}]
    bags = {}
    for key, (compression, chunk_size) in CHUNKINGS.items():
        path = root / f'bag_{key}'
        core = scenario.make_identifier()
        custom = {'scenario_name': scenario.name, 'scenario_yaml': scenario_yaml(scenario)}
        with BagWriter(path, compression=compression, chunk_size=chunk_size,
                       flush_period=NO_TIME_FLUSH, custom_data=custom) as w:
            w.add_topic(topics.SAMPLE, SAMPLE_TYPE, offer)
            w.add_topic(topics.ESTIMATE, ESTIMATE_TYPE, offer)
            for k, s in enumerate(PlantSimulation(scenario)):
                if k >= 150:
                    break
                msg = sample_msg(s, scenario.name)
                t_ns = 10**18 + k * 10**7
                w.write(topics.SAMPLE, encoders[SAMPLE_TYPE](msg), t_ns, t_ns)
                est = core.update(s.t_ns, s.x, s.u, index=k)
                w.write(topics.ESTIMATE, encoders[ESTIMATE_TYPE](
                    estimate_msg(est, scenario.name)), t_ns + 1, t_ns + 1)
        bags[key] = path
    return bags


def _digest(bag: pathlib.Path) -> str:
    return hashlib.sha256(b''.join(p.read_bytes() for p in sorted(bag.iterdir()))).hexdigest()


@pytest.fixture(scope='module')
def valid_bags(tmp_path_factory):
    return _write_valid_bags(tmp_path_factory.mktemp('valid'))


def test_fuzz_input_is_the_same_bytes_on_every_run(valid_bags, tmp_path):
    """Written again (later, at another wall time), every valid bag is byte for byte equal."""
    again = _write_valid_bags(tmp_path)
    for key, bag in valid_bags.items():
        assert _digest(again[key]) == _digest(bag), key
    chunks = {key: len(BagReader(bag).files[0].chunks) for key, bag in valid_bags.items()}
    assert all(n >= 4 for n in chunks.values()), chunks
    assert chunks['zstd1k'] > chunks['zstd'], chunks


def mutations(bags):
    """(name, bag key, file to change, new bytes or None to delete) for every case."""
    rng = random.Random(SEED)
    out = []
    for i in range(MUTATIONS):
        key = list(CHUNKINGS)[i % len(CHUNKINGS)]
        mcap = bags[key] / f'{bags[key].name}_0.mcap'
        meta = bags[key] / 'metadata.yaml'
        data = bytearray(mcap.read_bytes())
        kind = rng.choice(['truncate', 'truncate', 'flip', 'flip', 'overwrite', 'zero',
                           'insert', 'delete', 'duplicate', 'metadata'])
        target = mcap
        if kind == 'truncate':
            data = data[:rng.randrange(len(data))]
        elif kind == 'flip':
            for _ in range(rng.randint(1, 8)):
                pos = rng.randrange(len(data))
                data[pos] ^= 1 << rng.randrange(8)
        elif kind in ('overwrite', 'zero'):
            pos = rng.randrange(len(data))
            n = rng.randint(1, 64)
            data[pos:pos + n] = (bytes(rng.randrange(256) for _ in range(n))
                                 if kind == 'overwrite' else bytes(n))[:len(data) - pos]
        elif kind == 'insert':
            pos = rng.randrange(len(data))
            data[pos:pos] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 32)))
        elif kind == 'delete':
            pos = rng.randrange(len(data))
            del data[pos:pos + rng.randint(1, 32)]
        elif kind == 'duplicate':
            a = rng.randrange(len(data))
            data[a:a] = data[a:a + rng.randint(1, 200)]
        else:
            target = meta
            text = bytearray(meta.read_bytes())
            how = rng.choice(['truncate', 'garbage', 'flip', 'delete', 'count'])
            if how == 'truncate':
                data = text[:rng.randrange(len(text))]
            elif how == 'garbage':
                data = bytearray(rng.choice([b'{', b'- - -', b'rosbag2_bagfile_information: 5',
                                             b'\x00\xff', b'[]', b'']))
            elif how == 'flip':
                pos = rng.randrange(len(text))
                text[pos] = rng.choice(b':-[]{}#&*!|>\'"%@ \n0')
                data = text
            elif how == 'count':
                data = bytearray(text.replace(b'message_count: ', b'message_count: 9', 1))
            else:
                data = None
        out.append((f'{i:03d}-{key}-{kind}', key, target.name, data))
    return out


def _apply(case, bags, work: pathlib.Path) -> pathlib.Path:
    name, key, filename, data = case
    bag = work / name / bags[key].name
    shutil.copytree(bags[key], bag)
    if data is None:
        (bag / filename).unlink()
    else:
        (bag / filename).write_bytes(bytes(data))
    return bag


def _alarm(signum, frame):
    raise Hang()


def test_fuzzed_bags_fail_clearly_or_succeed(valid_bags, tmp_path):
    from ebf_identifier.offline.replay import reidentify
    cases = mutations(valid_bags)
    assert len(cases) >= 500
    outcome = {'ok': 0, 'error': 0}
    previous = signal.signal(signal.SIGALRM, _alarm)
    try:
        for case in cases:
            bag = _apply(case, valid_bags, tmp_path / 'cases')
            signal.setitimer(signal.ITIMER_REAL, PER_CASE_TIMEOUT)
            try:
                try:
                    reader = BagReader(bag)
                    reader.verify()
                    text = format_info(reader)
                    assert 'Messages:' in text
                    list(reader.messages())
                    reidentify(bag, out=tmp_path / 'out' / case[0])
                    outcome['ok'] += 1
                except (BagError, UserError) as exc:
                    message = str(exc)
                    assert message and '\n' not in message and 'Traceback' not in message, \
                        (case[0], message)
                    outcome['error'] += 1
            except Hang:
                pytest.fail(f'{case[0]}: no answer within {PER_CASE_TIMEOUT} s')
            except AssertionError:
                raise
            except BaseException as exc:  # anything but the documented errors is a bug
                pytest.fail(f'{case[0]}: {type(exc).__name__}: {exc}')
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            shutil.rmtree(bag.parent)
    finally:
        signal.signal(signal.SIGALRM, previous)
    print(f'{len(cases)} mutations: {outcome["ok"]} read and replayed, {outcome["error"]} '
          f'refused with a one-line error')
    assert outcome['error'] > 0 and outcome['ok'] > 0


def _cli(*args, timeout=60):
    env = dict(os.environ)
    return subprocess.run([sys.executable, '-m', 'ebf_identifier', *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env)


def test_fuzzed_bags_on_the_command_line(valid_bags, tmp_path):
    cases = mutations(valid_bags)
    rng = random.Random(SEED + 1)
    sample = rng.sample(cases, SUBPROCESS_SAMPLE)
    codes = {}
    for case in sample:
        bag = _apply(case, valid_bags, tmp_path / 'cases')
        for command in (['info', bag], ['replay', bag, '--offline', '--out',
                                        tmp_path / 'out' / case[0]]):
            out = _cli(*command)
            codes.setdefault(command[0], []).append(out.returncode)
            assert out.returncode in (0, 2), (case[0], command[0], out.stderr)
            assert 'Traceback' not in out.stderr + out.stdout, (case[0], out.stderr)
            if out.returncode == 2:
                lines = [line for line in out.stderr.splitlines()
                         if not line.startswith('reidentify [')]
                assert len(lines) == 1, (case[0], out.stderr)
                assert lines[0].startswith(f'ebf_identifier {command[0]}: error: '), out.stderr
    print({k: f'{v.count(0)} ok, {v.count(2)} refused' for k, v in codes.items()})
