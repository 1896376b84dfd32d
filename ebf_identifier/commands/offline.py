"""``ebf_identifier offline SCENARIO``: the core alone, no ROS; trajectories to .npz and .csv."""


from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.core.errors import UserError
from ebf_identifier.io.paths import OutputGroup
from ebf_identifier.io.paths import output_dir

HELP = 'run a scenario with the numpy core only (no ROS) and write its trajectories'


def add_arguments(parser):
    """Options of ``offline``."""
    parser.add_argument('scenario', help='scenario name (see config/) or path')
    parser.add_argument('--out', default='runs/offline', help='output folder')
    parser.add_argument('--integration', choices=('sampled', 'joint'), default='sampled',
                        help='sampled: the identifier sees only samples, as the node does '
                             '(default); joint: plant and identifier in one ODE (the thesis)')
    parser.add_argument('--set', action='append', metavar='NAME=VALUE', dest='set',
                        help="change a scenario parameter (YAML value), e.g. "
                             "'identifier.method=rls'; repeatable")


def main(args) -> int:
    """Run and write ``<out>/<scenario>-<integration>.npz`` and ``.csv``.

    Both files or neither: each is written under a temporary name, and if the second cannot
    be written (a full disk) the first is removed again, so a retry is not refused.
    """
    from ebf_identifier.io.scenario_file import load_scenario
    from ebf_identifier.core.simulate import run_joint
    from ebf_identifier.core.simulate import run_sampled
    from ebf_identifier.io.results import from_history
    from ebf_identifier.io.results import save_csv
    from ebf_identifier.io.results import save_results
    from ebf_identifier.core.config import ConfigError
    from ebf_identifier.offline.replay import parse_set
    scenario = load_scenario(args.scenario)
    changes = parse_set(args.set)
    if changes:
        try:
            scenario = scenario.with_parameters(**changes)
        except ConfigError as exc:
            raise UserError(f'--set: {exc}') from None
    out = output_dir(args.out, '--out')
    stem = out / f'{scenario.name}-{args.integration}'
    for suffix in ('.npz', '.csv'):
        if stem.with_suffix(suffix).exists():
            raise UserError(f'{stem.with_suffix(suffix)}: exists; remove it or choose --out')
    history = run_joint(scenario) if args.integration == 'joint' else run_sampled(scenario)
    plant = scenario.make_plant()
    data = from_history(history, plant.x_ref, plant.u_ref)
    with OutputGroup() as group:
        npz = save_results(stem.with_suffix('.npz'), data, scenario_yaml(scenario),
                           f'offline-{args.integration}', group=group)
        csv = save_csv(stem.with_suffix('.csv'), data, group=group)
    print(f'{scenario.name}: {len(data["t"])} samples, {args.integration} integration, '
          f'method {scenario.parameters["identifier.method"]}')
    print(f'numpy:  {npz}   (numpy.load)')
    print(f'pandas: {csv}   (pandas.read_csv)')
    return 0
