"""Offline re-identification of a recorded run.

:func:`reidentify` reads the ``/ebf/plant/sample`` messages of a bag and feeds them to the
core :class:`~ebf_identifier.core.identifier.Identifier` exactly as the identifier node does
(the same :func:`~ebf_identifier.ros.conversions.sample_from_msg` conversion and integer
stamps, the same index, one ``update()`` per sample, rejected samples skipped), so that with the
recorded configuration the estimates are bit for bit the ones recorded live. With other
gains (``overrides``) it answers "what would the identifier have estimated on this data?".
It writes a new bag (same layout) with the samples (their recorded bytes and times) and the
new estimates, the scenario it ran in the bag's custom data.

No ROS graph is involved: rclpy is used only for its (de)serialization functions, imported
when needed, so importing this module does not import rclpy.
"""

import contextlib
import os
from pathlib import Path
import shutil
from typing import Any
from typing import Callable
from typing import Mapping
from typing import Optional

import numpy as np
import yaml

from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.io import topics
from ebf_identifier.io.bag import BagError
from ebf_identifier.io.bag import BagReader
from ebf_identifier.io.bag import BagWriter
from ebf_identifier.ros.history import decode
from ebf_identifier.core.admission import SampleRejected
from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.estimate import history_from_estimates
from ebf_identifier.core.errors import UserError
from ebf_identifier.io.paths import fresh_path
from ebf_identifier.io.paths import output_dir
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.io.scenario_file import scenario_from_text
from ebf_identifier.io.results import from_history

__all__ = ['parse_set', 'reidentify', 'scenario_of_bag']

SAMPLE_TYPE = 'ebf_identifier_msgs/msg/PlantSample'
ESTIMATE_TYPE = 'ebf_identifier_msgs/msg/IdentifierEstimate'

#: What the identifier offers on the estimate topic (nodes/qos.py STREAM), for a bag that had
#: no recorded estimates.
_ESTIMATE_OFFER = {'history': 'unknown', 'depth': 0, 'reliability': 'reliable',
                   'durability': 'volatile'}


def parse_set(items: Optional[list]) -> dict:
    """``['identifier.Gamma=[0.0, 1.0]', ...]`` -> ``{'identifier.Gamma': [0.0, 1.0]}``.

    The value is YAML, so lists and numbers come out typed as in a parameter file (write
    doubles as ``2.0``: the core refuses an integer where a double is expected).

    :raises UserError: For an item without ``=``, an empty name or a value that is not YAML.
    """
    out = {}
    for item in items or ():
        name, sep, text = item.partition('=')
        name = name.strip()
        if not sep or not name:
            raise UserError(f'--set {item!r}: expected NAME=VALUE, e.g. '
                            "'identifier.Gamma=[0.0, 0.0, 200.0, 200.0]'")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
            raise UserError(f'--set {name}: the value {text!r} is not YAML ({problem})') \
                from None
        out[name] = value
    return out


def scenario_of_bag(reader: BagReader, scenario: Any = None,
                    overrides: Optional[Mapping[str, Any]] = None):
    """The scenario to re-identify with: a given file or name, else the bag's own.

    :param reader: The bag.
    :param scenario: A scenario file or shipped name; None: the bag's ``scenario_yaml``.
    :param overrides: Dotted parameter changes, validated by the core.
    :raises UserError: If the bag has no scenario and none is given, or a value is invalid.
    """
    try:
        if scenario is not None:
            base = load_scenario(scenario)
        else:
            text = reader.custom_data().get('scenario_yaml')
            if not text:
                raise UserError(f'{reader.path}: the bag holds no scenario (no scenario_yaml '
                                'in its custom data); give one with --scenario FILE')
            # the same parse (and bounds) as for a scenario file
            base = scenario_from_text(text, source=f'{reader.path} (its scenario_yaml)')
        if overrides:
            return base.with_parameters(**dict(overrides))
        return base
    except ConfigError as exc:
        raise UserError(f'scenario: {exc}') from None


def _new_bag_path(out: Path, name: str) -> Path:
    """``out/name`` (or ``name-2``, ``-3``...: never an existing path), checked to stay in out."""
    root = out.expanduser().resolve()
    candidate = (root / name).resolve()
    if not candidate.is_relative_to(root) or candidate == root:
        raise UserError(f'output {name!r} resolves to {candidate}, which is not inside the '
                        f'output folder {root}')
    return fresh_path(candidate)


@contextlib.contextmanager
def _removed_on_failure(writer: BagWriter):
    """Close the new bag; if the block (or closing) fails, remove it: no partial bag is left.

    The new bag is derived data (the source bag is never touched), so a failure -- a full
    disk, Ctrl-C -- removes it, and the retry writes it again under the same name.
    """
    try:
        yield
        writer.close()
    except BaseException:
        with contextlib.suppress(Exception):
            writer.close()
        shutil.rmtree(writer.path, ignore_errors=True)
        raise


def reidentify(bag: 'os.PathLike[str] | str', *, scenario: Any = None,
               overrides: Optional[Mapping[str, Any]] = None,
               out: 'os.PathLike[str] | str | None' = None, name: Optional[str] = None,
               progress: Optional[Callable[[int, int], None]] = None) -> tuple[dict, Path]:
    """Run the identifier again over a bag's samples; write a new bag with the new estimates.

    :param bag: A bag directory or ``.mcap`` file with ``/ebf/plant/sample`` messages.
    :param scenario: Scenario file or shipped name to use instead of the bag's own.
    :param overrides: Dotted parameter changes, e.g. ``{'identifier.Gamma': [...]}``.
    :param out: Folder for the new bag (default: the folder of ``bag``); created if needed.
        If the re-identification fails or is interrupted, the new bag is removed again.
    :param name: Name of the new bag directory inside ``out`` (default ``<bag>-reid``; a
        number is appended rather than overwrite anything); it must stay inside ``out``.
    :param progress: Called as ``progress(done, total)`` with sample counts.
    :return: ``(data, path)``: the arrays of the accepted samples and their estimates, keyed
        as :data:`ebf_identifier.io.results.KEYS` (plus ``rejected``, a dict of counts by
        reason), and the new bag's directory.
    :raises UserError: (one line) a missing or unreadable bag, no samples in it, an invalid
        scenario or override, an output outside ``out``.
    """
    from ebf_identifier.ros.conversions import estimate_msg
    from ebf_identifier.ros.conversions import sample_from_msg
    from ebf_identifier_msgs.msg import PlantSample
    from rclpy.serialization import deserialize_message
    from rclpy.serialization import serialize_message

    reader = BagReader(bag)
    infos = {t.name: t for t in reader.topics()}
    sample_info = infos.get(topics.SAMPLE)
    if sample_info is None or sample_info.type != SAMPLE_TYPE:
        raise BagError(f'{reader.path}: no {topics.SAMPLE} [{SAMPLE_TYPE}] topic to '
                       're-identify from (topics: ' + (', '.join(sorted(infos)) or 'none')
                       + ')')
    total = sample_info.count
    if total == 0:
        raise BagError(f'{reader.path}: {topics.SAMPLE} has no messages')
    sc = scenario_of_bag(reader, scenario, overrides)
    core = sc.make_identifier()

    if reader.path.is_dir():
        bag_dir, bag_name = reader.path, reader.path.name
    else:  # a bare .mcap: beside its bag directory if it is in one
        bag_dir, bag_name = reader.path.parent, reader.path.stem
        if not (bag_dir / 'metadata.yaml').is_file():
            bag_dir = bag_dir / bag_name
    out_dir = Path(out) if out is not None else bag_dir.parent
    path = _new_bag_path(out_dir, name or f'{bag_name}-reid')
    est_info = infos.get(topics.ESTIMATE)
    custom = {'scenario_name': sc.name, 'scenario_yaml': scenario_yaml(sc),
              'replay_source': str(reader.path.resolve()),
              'replay_overrides': yaml.safe_dump(dict(overrides or {}), sort_keys=True,
                                                 default_flow_style=True).strip()}
    compression = 'none' if reader.compression == 'none' else 'zstd'

    estimates, accepted = [], []
    rejected: dict[str, int] = {}
    done = 0
    output_dir(path.parent, 'output folder')
    writer = BagWriter(path, compression=compression, custom_data=custom)
    with _removed_on_failure(writer):
        writer.add_topic(topics.SAMPLE, SAMPLE_TYPE, sample_info.offered_qos,
                         type_hash=sample_info.type_hash or None)
        writer.add_topic(topics.ESTIMATE, ESTIMATE_TYPE,
                         est_info.offered_qos if est_info else [_ESTIMATE_OFFER],
                         type_hash=(est_info.type_hash or None) if est_info else None)
        for m in reader.messages(topics=[topics.SAMPLE]):
            done += 1
            msg = decode(reader, m, done - 1, PlantSample, deserialize_message)
            writer.write(topics.SAMPLE, m.data, m.log_time, m.publish_time)
            # As IdentifierNode.on_sample: message -> sample -> one update -> message.
            try:
                sample = sample_from_msg(msg, core.config.n, core.config.m)
                est = core.update(sample.t_ns, sample.x, sample.u, index=sample.index)
            except SampleRejected as exc:
                rejected[exc.reason] = rejected.get(exc.reason, 0) + 1
            else:
                data = serialize_message(estimate_msg(est, msg.header.frame_id))
                # the estimate is "received" when its sample was: it follows it in the bag
                writer.write(topics.ESTIMATE, data, m.log_time, m.log_time)
                estimates.append(est)
                accepted.append(sample)
            if progress is not None:
                progress(done, total)
    if not estimates:
        raise UserError(f'{reader.path}: the identifier rejected every sample ({rejected}); '
                        f'the new bag {path} holds the samples only')
    history = history_from_estimates(estimates, [s.x for s in accepted],
                                     [s.u for s in accepted])
    result = from_history(history, x_abs=np.array([s.x_abs for s in accepted]),
                          u_abs=np.array([s.u_abs for s in accepted]))
    result['rejected'] = rejected
    return result, path
