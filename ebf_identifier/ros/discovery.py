"""Where a run's nodes look for each other: ``--discovery`` and ``--peers`` of ``run``.

ROS 2 Jazzy reads two variables when a participant is created (rcl, ``discovery_options``):

- ``ROS_AUTOMATIC_DISCOVERY_RANGE``: ``SUBNET`` (multicast on every interface), ``LOCALHOST``
  (announcements to 127.0.0.1 only) or ``OFF`` (rmw_fastrtps: one participant per domain,
  so no process finds another, even on one machine; measured with two rclpy processes);
- ``ROS_STATIC_PEERS``: hosts announced to by unicast besides, separated by ``;`` (rcl splits
  on ``;``; each at most 255 characters). rmw_fastrtps uses them with LOCALHOST and SUBNET.

:class:`Discovery` is the choice of ``run``; :meth:`Discovery.apply` writes it into the
environment of the node processes and of the monitor. The shipped loopback Fast DDS profile
(``config/fastdds/localhost_only.xml``) is applied only with localhost discovery and no peers:
it binds every receiving socket to 127.0.0.1, which no other host can reach. With subnet
discovery or peers it is not applied (and dropped if the environment names it); a profile of
the user's own stays (e.g. the UDP-only one of docs/distributed.md).
"""

from dataclasses import dataclass
import re
import socket

from ebf_identifier.core.errors import UserError

__all__ = ['DISCOVERY_RANGES', 'Discovery', 'parse_peers']

#: ``--discovery`` value -> ``ROS_AUTOMATIC_DISCOVERY_RANGE``
DISCOVERY_RANGES = {'localhost': 'LOCALHOST', 'subnet': 'SUBNET', 'off': 'OFF'}
#: rcl's RMW_DISCOVERY_OPTIONS_STATIC_PEERS_MAX_LENGTH - 1
_PEER_MAX = 255
_PEER = re.compile(r'[A-Za-z0-9]([A-Za-z0-9.-]*[A-Za-z0-9])?')


def parse_peers(text: str | None) -> tuple[str, ...]:
    """``'host1,host2'`` as a tuple of host names or IPv4 addresses (None, '': none).

    Each must resolve to an IPv4 address here (rmw_fastrtps resolves them the same way and
    fails to create the participant otherwise).

    :raises UserError: naming the value: an empty item, a character a host name cannot have,
        or a name that does not resolve.
    """
    if not text:
        return ()
    peers = tuple(p.strip() for p in text.split(','))
    if not all(peer and len(peer) <= _PEER_MAX and _PEER.fullmatch(peer) for peer in peers):
        raise UserError(f'--peers: expected host names or IPv4 addresses separated by '
                        f'commas (host1,host2), got {text!r}')
    for peer in peers:
        try:
            socket.getaddrinfo(peer, None, socket.AF_INET)
        except (socket.gaierror, UnicodeError):
            raise UserError(f'--peers: cannot resolve {peer!r} to an IPv4 address') from None
    return peers


@dataclass(frozen=True)
class Discovery:
    """How the nodes of a run discover each other.

    :ivar range: ``'localhost'``, ``'subnet'`` or ``'off'`` (:data:`DISCOVERY_RANGES`).
    :ivar peers: static peers (host names or IPv4 addresses); () for none, in which case
        ``ROS_STATIC_PEERS`` of the environment is left as it is.
    """

    range: str = 'localhost'
    peers: tuple[str, ...] = ()

    def __post_init__(self):
        if self.range not in DISCOVERY_RANGES:
            raise UserError(f"--discovery: expected one of {', '.join(DISCOVERY_RANGES)}, "
                            f'got {self.range!r}')
        if self.range == 'off':
            raise UserError("--discovery off: ROS 2 then lets no process discover another "
                            "(one participant per domain), so a run's nodes never meet; "
                            "use localhost (this machine) or subnet")

    @property
    def loopback_only(self) -> bool:
        """Whether the shipped loopback profile applies: localhost discovery, no peers."""
        return self.range == 'localhost' and not self.peers

    @property
    def env_range(self) -> str:
        """The value of ``ROS_AUTOMATIC_DISCOVERY_RANGE``."""
        return DISCOVERY_RANGES[self.range]

    def describe(self) -> str:
        """``'localhost'``, ``'subnet'``, ``'subnet + peers a, b'``: for the first line of a run."""
        return self.range + (f' + peers {", ".join(self.peers)}' if self.peers else '')

    def apply(self, env: dict) -> None:
        """Set ``ROS_AUTOMATIC_DISCOVERY_RANGE`` and, with peers, ``ROS_STATIC_PEERS`` in ``env``."""
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = self.env_range
        if self.peers:
            env['ROS_STATIC_PEERS'] = ';'.join(self.peers)
