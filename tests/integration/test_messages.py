"""Every project message crosses Fast DDS between two processes unchanged, field by field."""

import pytest

from ebf_identifier.graph.harness import python
from tests.integration.helpers import REPO
from tests.integration.msg_cases import build
from tests.integration.msg_cases import TYPES
from tests.integration.msg_cases import VARIANTS
from tests.integration.peer_publisher import QOS

pytestmark = pytest.mark.integration


def fields_equal(a, b, path=''):
    """Compare two messages field by field; return the differing field paths."""
    diffs = []
    for name in a.get_fields_and_field_types():
        va, vb = getattr(a, name), getattr(b, name)
        if hasattr(va, 'get_fields_and_field_types'):
            diffs += fields_equal(va, vb, f'{path}{name}.')
        elif list(va) != list(vb) if hasattr(va, '__len__') and not isinstance(va, str) else \
                va != vb:
            diffs.append(f'{path}{name}')
    return diffs


@pytest.fixture(scope='module')
def received(tmp_path_factory, module_domain):
    """Run the peer publisher in its own process and collect everything it published."""
    from ebf_identifier.graph.harness import node_env
    from ebf_identifier.graph.harness import Processes
    from ebf_identifier.graph.harness import RclpyGraph
    domain = module_domain
    procs = Processes(tmp_path_factory.mktemp('peer'), node_env(domain, pythonpath=[REPO]))
    graph = RclpyGraph(domain)
    got: dict = {t: [] for t in TYPES}
    try:
        for t, cls in TYPES.items():
            graph.node.create_subscription(cls, f'/test/{t}', got[t].append, QOS)
        procs.start('peer', python('-m', 'tests.integration.peer_publisher', '60'))
        ok = graph.spin_until(
            lambda: all(len(v) == len(VARIANTS) for v in got.values()), timeout=120.0)
        assert ok, ({t: len(v) for t, v in got.items()}, procs.log('peer'))
    finally:
        graph.close()
        procs.close()
    return got


@pytest.mark.parametrize('variant', VARIANTS)
@pytest.mark.parametrize('type_name', sorted(TYPES))
def test_message_arrives_unchanged(received, type_name, variant):
    expected = build(type_name, variant)
    msgs = [m for m in received[type_name] if m.header.frame_id == expected.header.frame_id]
    assert len(msgs) == 1
    assert fields_equal(msgs[0], expected) == []
    assert msgs[0] == expected
    if variant == 'large':
        arrays = {n: t for n, t in expected.get_fields_and_field_types().items()
                  if t.startswith('sequence')}
        # 10,000 elements, or the bound of a bounded sequence (sequence<double, 64>)
        assert all(len(getattr(msgs[0], n)) == (int(t[:-1].split(', ')[1]) if ', ' in t
                                                 else 10_000) for n, t in arrays.items())
        # RunStatus and SampleRejection have no array field (their strings are 10,000 long)
        assert arrays or type_name in ('RunStatus', 'SampleRejection')
    if variant == 'empty':
        assert all(len(getattr(msgs[0], n)) == 0
                   for n, t in expected.get_fields_and_field_types().items()
                   if t.startswith('sequence'))
