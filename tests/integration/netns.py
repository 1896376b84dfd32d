"""Two Linux network namespaces joined by a veth pair, for tests of the graph's network.

:func:`namespace_pair` makes them (root needed: ``ip netns add``), assigns the addresses
10.200.<k>.1/30 and .2/30 to the two ends, and deletes both afterwards (the veth pair goes
with them); nothing touches the host's interfaces. Without root, or when ``ip netns add``
fails, the test is skipped with the reason.
"""

import contextlib
import os
import subprocess

import pytest

__all__ = ['ip', 'namespace_pair']


def ip(*args, check=True) -> subprocess.CompletedProcess:
    """``ip args...``, output captured."""
    return subprocess.run(['ip', *args], capture_output=True, text=True, check=check)


@contextlib.contextmanager
def namespace_pair(first: str, second: str, multicast: bool = False):
    """Yield ``(ns1, ns2, address1, address2)``: two namespaces joined by a veth pair.

    :param first: prefix of the first namespace's name (the test's pid is appended).
    :param multicast: also route 224.0.0.0/4 to the veth in each, so that multicast
        discovery (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET) crosses it.
    """
    if os.geteuid() != 0:
        pytest.skip('network namespaces need root (ip netns add)')
    k = os.getpid() % 250
    a, b = f'{first}_{os.getpid()}', f'{second}_{os.getpid()}'
    try:
        ip('netns', 'add', a)
    except (OSError, subprocess.CalledProcessError) as exc:
        pytest.skip(f'ip netns add failed: {getattr(exc, "stderr", exc)}')
    try:
        ip('netns', 'add', b)
        ip('-n', a, 'link', 'add', 'veth_v', 'type', 'veth', 'peer', 'name', 'veth_r',
           'netns', b)
        ip('-n', a, 'addr', 'add', f'10.200.{k}.1/30', 'dev', 'veth_v')
        ip('-n', b, 'addr', 'add', f'10.200.{k}.2/30', 'dev', 'veth_r')
        for ns, dev in ((a, 'veth_v'), (b, 'veth_r')):
            ip('-n', ns, 'link', 'set', dev, 'up')
            ip('-n', ns, 'link', 'set', 'lo', 'up')
            if multicast:
                ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev)
        yield a, b, f'10.200.{k}.1', f'10.200.{k}.2'
    finally:
        ip('netns', 'del', b, check=False)     # the veth pair goes with it
        ip('netns', 'del', a, check=False)
