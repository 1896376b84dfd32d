"""A valid bag mutated and truncated 600 ways (fixed seed): ``info``, BagReader and the offline
replayer only ever fail with a clear one-line error (BagError / UserError) or succeed --
never another exception, a traceback or a hang.

Most mutations run in-process (fast); a sample of 20 runs the command line as subprocesses to
check exit codes and stderr.
"""

import os
import pathlib
import random
import shutil
import signal
import subprocess
import sys

import pytest

from ebf_identifier import topics
from ebf_identifier.bag import BagError
from ebf_identifier.bag import BagReader
from ebf_identifier.bag import BagWriter
from ebf_identifier.bag import format_info
from ebf_identifier.errors import UserError

pytestmark = pytest.mark.integration     # needs the built interface package (rclpy serialize)

SEED = 20261213
MUTATIONS = 600
SUBPROCESS_SAMPLE = 20
PER_CASE_TIMEOUT = 20.0        # s, in-process (SIGALRM)


class Hang(Exception):
    pass


@pytest.fixture(scope='module')
def valid_bags(tmp_path_factory):
    """Two small bags of a spring run (zstd and uncompressed), several chunks each."""
    from rclpy.serialization import serialize_message
    from ebf_identifier.scenario_io import load_scenario
    from ebf_identifier.core.simulate import PlantSimulation
    from ebf_identifier.conversions import estimate_msg
    from ebf_identifier.conversions import sample_msg
    scenario = load_scenario('spring_stiffness_step')
    root = tmp_path_factory.mktemp('valid')
    offer = [{'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
              'durability': 'volatile'}]
    bags = {}
    for compression in ('zstd', 'none'):
        path = root / f'bag_{compression}'
        core = scenario.make_identifier()
        custom = {'scenario_name': scenario.name, 'scenario_yaml': scenario.to_yaml()}
        with BagWriter(path, compression=compression, chunk_size=4096,
                       custom_data=custom) as w:
            w.add_topic(topics.SAMPLE, 'ebf_identifier_msgs/msg/PlantSample', offer)
            w.add_topic(topics.ESTIMATE, 'ebf_identifier_msgs/msg/IdentifierEstimate', offer)
            for k, s in enumerate(PlantSimulation(scenario)):
                if k >= 150:
                    break
                msg = sample_msg(s, scenario.name)
                t_ns = 10**18 + k * 10**7
                w.write(topics.SAMPLE, serialize_message(msg), t_ns, t_ns)
                est = core.update(s.t_ns, s.x, s.u, index=k)
                w.write(topics.ESTIMATE, serialize_message(
                    estimate_msg(est, scenario.name)), t_ns + 1, t_ns + 1)
        bags[compression] = path
    return bags


def mutations(bags):
    """(name, bag key, file to change, new bytes or None to delete) for every case."""
    rng = random.Random(SEED)
    out = []
    for i in range(MUTATIONS):
        key = 'zstd' if i % 2 == 0 else 'none'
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
    from ebf_identifier.replay import reidentify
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
