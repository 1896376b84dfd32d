"""The report of a real recorded bag: a spring run on a real graph, decoded independently.

The run is made here by the orchestrator (plant_simulator, identifier and recorder as separate
processes, fast mode, a private domain). The bag is then decoded with ``mcap_ros2`` -- not the
project's reader, not rclpy -- and every number of ``summary.json`` is recomputed from those
messages with numpy (:func:`tests.unit.test_report.expected_summary`).
"""

import json
import pathlib

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest

from ebf_identifier.io.scenario_file import scenario_yaml

from tests.unit.test_report import assert_numbers_match
from tests.unit.test_report import expected_summary
from tests.unit.test_report import HEIGHT
from tests.unit.test_report import png_size
from tests.unit.test_report import SPRING_FIGURES
from tests.unit.test_report import WIDTH

pytestmark = pytest.mark.integration


@pytest.fixture(scope='module')
def recorded_run(tmp_path_factory, module_domain):
    """A 10 s spring run (stiffness + input, g21 and h21 vary), recorded, with its bag."""
    from ebf_identifier.io.scenario_file import load_scenario
    from ebf_identifier.graph.orchestrate import run_scenario
    root = tmp_path_factory.mktemp('bagrun')
    scenario = load_scenario('spring_stiffness_input_step').with_parameters(
        **{'simulation.duration': 10.0})
    path = root / 'spring_short.yaml'
    path.write_text(scenario_yaml(scenario))
    result = run_scenario(path, mode='fast', out_root=root / 'runs', domain_id=module_domain,
                          echo=lambda *a: None)
    assert result.bag is not None and result.estimates == scenario.samples_total
    return result


def decode_bag(bag: pathlib.Path) -> tuple[dict, str]:
    """Arrays paired by sample index, and the scenario text, read with mcap / mcap_ros2."""
    samples, estimates, scenario_yaml = {}, {}, None
    for f in sorted(bag.glob('*.mcap')):
        with open(f, 'rb') as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for rec in reader.iter_metadata():
                if rec.name == 'ebf_identifier' and 'scenario_yaml' in rec.metadata:
                    scenario_yaml = rec.metadata['scenario_yaml']
            for _, channel, _, msg in reader.iter_decoded_messages(
                    topics=['/ebf/plant/sample', '/ebf/identifier/estimate']):
                target = samples if channel.topic == '/ebf/plant/sample' else estimates
                target[msg.index] = msg
    idx = sorted(set(samples) & set(estimates))
    S, E = [samples[i] for i in idx], [estimates[i] for i in idx]
    n, m = E[0].n, E[0].m
    arr = {
        't': np.array([s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in S]),
        'x': np.array([s.x for s in S], float), 'x_abs': np.array([s.x_abs for s in S], float),
        'e': np.array([e.e for e in E], float),
        'e_linear': np.array([e.e_linear for e in E], float),
        'pct': np.array([e.percent_error for e in E], float),
        'pct_lin': np.array([e.percent_error_linear for e in E], float),
        'G': np.array([e.g for e in E], float).reshape(-1, n, n),
        'H': np.array([e.h for e in E], float).reshape(-1, n, m),
        'lyap': np.array([e.lyapunov for e in E], float)}
    return arr, scenario_yaml


@pytest.fixture(scope='module')
def bag_report(recorded_run):
    from ebf_identifier.offline.report import write_report
    out = recorded_run.run_dir / 'report_from_bag'
    md = write_report(recorded_run.bag, out)
    return md.parent


def test_bag_report_figures(bag_report):
    for name in SPRING_FIGURES:
        assert png_size(bag_report / name) == (WIDTH, HEIGHT), name


def test_bag_report_numbers_equal_independent_decoding(recorded_run, bag_report):
    a, scenario_yaml = decode_bag(recorded_run.bag)
    assert scenario_yaml, 'no scenario in the bag metadata'
    assert len(a['t']) == 501
    want = expected_summary(a['t'], a['x'], a['x_abs'], a['e'], a['e_linear'], a['pct'],
                            a['pct_lin'], a['G'], a['H'], a['lyap'], scenario_yaml)
    got = json.loads((bag_report / 'summary.json').read_text())
    assert got['source']['kind'] == 'bag'
    assert [c['element'] for c in got['coefficients']] == ['g21', 'h21']
    assert assert_numbers_match(got, want) > 40


def test_mcap_file_gives_the_same_report(recorded_run, bag_report, tmp_path):
    from ebf_identifier.offline.report import write_report
    mcap = next(recorded_run.bag.glob('*.mcap'))
    out = write_report(mcap, tmp_path / 'r').parent
    a = json.loads((bag_report / 'summary.json').read_text())
    b = json.loads((out / 'summary.json').read_text())
    for key in ('errors', 'coefficients', 'lyapunov', 'samples'):
        assert a[key] == b[key]
