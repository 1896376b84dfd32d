"""``ebf_identifier identify BAG --map M --config C --out DIR``: identify a system from any bag.

The mapping (the ``topic_adapter``'s file) says which fields are x and u; the bag is decoded
with its own schemas, so its types need not be installed (:mod:`ebf_identifier.offline.identify`).
Writes into DIR (a fresh folder: ``DIR-2`` if DIR exists):

- ``<name>/``: a bag (rosbag2 layout, the project's writer) of the samples, their
  description and the estimates, as the live graph records them;
- ``results.npz``: the trajectories (:mod:`ebf_identifier.io.results`);
- ``report/summary.md``: which linear model was used, errors, free-run errors.
"""

import numpy as np

from ebf_identifier.core.errors import ConfigError
from ebf_identifier.core.errors import UserError

HELP = 'identify a system from a rosbag2 bag recorded elsewhere, through a mapping file'


def add_arguments(parser):
    """Options of ``identify``."""
    parser.add_argument('bag', help='a rosbag2 MCAP bag folder (or one .mcap file)')
    parser.add_argument('--map', required=True, help='the mapping file (see docs/own_system.md)')
    parser.add_argument('--config', required=True,
                        help='a parameter file with the identifier.* parameters (C, P, Gamma, '
                             'Lambda, vary, ...) for the n states and m inputs of the mapping')
    parser.add_argument('--out', required=True, help='output folder (a fresh one)')
    parser.add_argument('--train', type=float, default=0.5,
                        help='fraction of the samples the linear model is fitted on (default '
                             '0.5); the errors are reported over the rest')
    parser.add_argument('--horizon', type=float, default=1.0,
                        help='free-run prediction horizon, s (default 1.0)')


def main(args) -> int:
    """Identify; print where everything went."""
    from rclpy.serialization import serialize_message

    from ebf_identifier.io import topics
    from ebf_identifier.io.bag.foreign import ForeignBag
    from ebf_identifier.io.bag.writer import BagWriter
    from ebf_identifier.ros.conversions import estimate_msg
    from ebf_identifier.ros.conversions import sample_msg
    from ebf_identifier.core.simulate import PlantSample
    from ebf_identifier.core.identifier_file import fit_model
    from ebf_identifier.core.identifier_file import identifier_config
    from ebf_identifier.offline.identify import run_identifier
    from ebf_identifier.offline.identify import samples_from_bag
    from ebf_identifier.offline.identify import summary_lines
    from ebf_identifier.ros.mapping_file import load_mapping
    from ebf_identifier.ros.mapping_file import mapping_description_msg
    from ebf_identifier.io.paths import fresh_dir
    from ebf_identifier.io.results import from_history
    from ebf_identifier.io.results import save_results
    from ebf_identifier.io.scenario_file import parse_parameter_file
    from ebf_identifier.io.scenario_file import to_yaml

    if not 0.0 < args.train < 1.0:
        raise UserError(f'--train: expected a fraction between 0 and 1, got {args.train}')
    if not args.horizon > 0:
        raise UserError(f'--horizon: expected a positive number of seconds, got {args.horizon}')
    mapping = load_mapping(args.map)
    flat = parse_parameter_file(args.config)
    bag = ForeignBag(args.bag)
    samples, adapter = samples_from_bag(bag, mapping)
    X = np.array([s[3] for s in samples])
    U = np.array([s[4] for s in samples])
    model = fit_model(X, U, mapping.dt, args.train, [s[0].index for s in samples])
    try:
        config = identifier_config(flat, mapping.n, mapping.m, mapping.dt, model)
    except ConfigError as exc:
        raise exc.at(str(args.config)) from None
    history, accepted, rejected = run_identifier(samples, config, model, flat)
    out = fresh_dir(args.out)
    ref = adapter.reference
    description = mapping_description_msg(mapping, ref.x_ref, ref.u_ref, [
        f'{"header.stamp" if s.topic in adapter.header_topics else "receive time"} of '
        f'{s.topic}' for s in mapping.signals])
    with BagWriter(out / mapping.name, custom_data={'mapping_yaml': to_yaml(
            mapping.parameters), 'identify_source': str(bag.path)}) as writer:
        writer.add_topic(topics.DESCRIPTION, 'ebf_identifier_msgs/msg/PlantDescription')
        writer.add_topic(topics.SAMPLE, 'ebf_identifier_msgs/msg/PlantSample')
        writer.add_topic(topics.ESTIMATE, 'ebf_identifier_msgs/msg/IdentifierEstimate')
        first = int(samples[0][0].source_ns)
        writer.write(topics.DESCRIPTION, serialize_message(description), first, first)
        by_index = {int(i): k for k, i in enumerate(history.index)}
        for point, x_abs, u_abs, x, u in samples:
            t = int(point.source_ns)
            writer.write(topics.SAMPLE, serialize_message(sample_msg(PlantSample(
                index=point.index, t_ns=point.t_ns, x_abs=x_abs, u_abs=u_abs, x=x, u=u),
                mapping.name)), t, t)
            k = by_index.get(point.index)
            if k is not None:
                est = _estimate(history, k, flat.get('identifier.method', 'lyapunov'))
                writer.write(topics.ESTIMATE, serialize_message(estimate_msg(
                    est, mapping.name)), t, t)
    data = from_history(history, x_abs=np.array([a[1] for a in accepted]),
                        u_abs=np.array([a[2] for a in accepted]))
    npz = save_results(out / 'results.npz', data, to_yaml(mapping.parameters), 'identify')
    report = out / 'report'
    report.mkdir()
    (report / 'summary.md').write_text('\n'.join(summary_lines(
        mapping, history, model, args.horizon, args.train, dict(adapter.missed))) + '\n')
    print(f'{mapping.name}: {len(samples)} samples from {len(bag.files)} file(s) of {bag.path}'
          f'; {sum(adapter.missed.values())} grid times missed; rejected {rejected or "none"}')
    print(f'linear model: {model.description}')
    print(f'bag: {out / mapping.name}\nresults: {npz}\nreport: {report / "summary.md"}')
    return 0


def _estimate(history, k: int, method: str):
    from ebf_identifier.core.estimate import Estimate
    from ebf_identifier.core.estimate import FIELDS
    return Estimate(**{s.name: (getattr(history, s.name)[k].item() if s.shape == 'scalar'
                                else getattr(history, s.name)[k]) for s in FIELDS},
                    method=method)
