"""``ebf_identifier run SCENARIO``: one experiment end to end on a real ROS 2 graph."""

from ebf_identifier.orchestrate import DEFAULT_DOMAIN_ID
from ebf_identifier.orchestrate import format_summary
from ebf_identifier.orchestrate import run_scenario

HELP = ('run a scenario on a real graph (plant_simulator, identifier, recorder as separate '
        'processes), print the summary')


def add_arguments(parser):
    """Options of ``run``."""
    parser.add_argument('scenario', help='scenario name (see config/) or path to a scenario file')
    parser.add_argument('--mode', choices=('fast', 'realtime'), default='fast',
                        help='fast: as fast as possible with flow control (default); '
                             'realtime: one sample per dt of wall-clock time')
    parser.add_argument('--out', default='runs', help='output folder (default: runs/)')
    parser.add_argument('--domain-id', type=int, default=DEFAULT_DOMAIN_ID,
                        help=f'ROS domain of the run (default {DEFAULT_DOMAIN_ID})')
    parser.add_argument('--no-record', action='store_true', help='do not record a bag')
    parser.add_argument('--subnet', action='store_true',
                        help='discover nodes on the subnet too (default: this machine only)')
    parser.add_argument('--no-report', action='store_true', help='do not write the report')
    parser.add_argument('--timeout', type=float, default=None, help='s for the whole run')
    parser.add_argument('--no-live', action='store_true',
                        help='realtime mode: no live view, a progress line every 5 s (the '
                             'default when stdout is not a terminal)')


def main(args) -> int:
    """Run, print the summary and where everything is; 128 + signal if a signal stopped it.

    The summary is also written to ``summary.txt`` in the run folder, first (a terminal that
    hung up loses what is printed), with a ``PARTIAL:`` line when a signal stopped the run.
    """
    from ebf_identifier.scenario_io import load_scenario
    result = run_scenario(args.scenario, mode=args.mode, out_root=args.out,
                          domain_id=args.domain_id, record=not args.no_record,
                          localhost_only=not args.subnet, timeout=args.timeout,
                          live=not args.no_live)
    scenario = load_scenario(result.run_dir / 'scenario.yaml')
    lines = ([result.partial_note(), ''] if result.partial else []) + [
        format_summary(scenario, result.errors, result.coefficients), '',
        f'{result.estimates} estimates for {result.samples} samples in {result.elapsed:.1f} s',
        f'run folder: {result.run_dir}']
    if result.bag is not None:
        lines.append(f'bag:        {result.bag}   (inspect: python -m ebf_identifier info '
                     f'{result.bag})')
    lines.append(f'results:    {result.results}')
    (result.run_dir / 'summary.txt').write_text('\n'.join(lines) + '\n')
    _print('\n' + '\n'.join(lines))
    if result.partial:
        return 128 + result.stopped_by
    if not args.no_report:
        try:
            from ebf_identifier import report
        except ImportError:
            report = None
        if report is not None:
            out = report.write_report(result.results, result.run_dir / 'report')
            _print(f'report:     {out}')
    return 0


def _print(text: str) -> None:
    """Print, unless the terminal is gone (after SIGHUP a write to it fails)."""
    try:
        print(text, flush=True)
    except OSError:
        pass
