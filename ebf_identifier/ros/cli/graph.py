"""A short-lived rclpy node for one ``ebf_identifier ros`` command, and graph queries.

:class:`GraphNode` is ros2cli's ``DirectNode`` (there is no daemon): a hidden node
(``_ebf_identifier_ros_<pid>``) in a private context on the environment's ``ROS_DOMAIN_ID``
or the one given. Listing commands spin ``spin_time`` s for discovery first, as
``ros2 ... --spin-time``; commands about one node or topic wait until it appears, at most
``timeout`` s.
"""

import os
import sys
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.expand_topic_name import expand_topic_name
from rclpy.node import HIDDEN_NODE_PREFIX
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSPresetProfiles
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from ebf_identifier.core.errors import UserError

__all__ = ['GraphNode', 'absolute_node_name', 'echo_qos']

#: s a listing waits on, after ``spin_time``, for the nodes it knows to be known whole
DISCOVERY_PATIENCE = 4.0


def absolute_node_name(name: str) -> str:
    """``'identifier'`` -> ``'/identifier'`` (ros2cli's ``get_absolute_node_name``)."""
    return name if name.startswith('/') else '/' + name


class GraphNode:
    """A hidden rclpy node on a domain, used as a context manager.

    :param domain_id: ROS domain (default: ``ROS_DOMAIN_ID``, else 0).
    """

    def __init__(self, domain_id: int | None = None):
        if domain_id is not None and not 0 <= domain_id <= 232:
            raise UserError(f'domain id: expected 0..232, got {domain_id}')
        self.context = Context()
        init = {} if domain_id is None else {'domain_id': domain_id}
        rclpy.init(context=self.context, args=[], **init)
        self.node = rclpy.create_node(f'{HIDDEN_NODE_PREFIX}ebf_identifier_ros_{os.getpid()}',
                                      context=self.context, start_parameter_services=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def __enter__(self) -> 'GraphNode':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Destroy the node and shut its context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    def spin(self, seconds: float) -> None:
        """Handle callbacks for up to ``seconds`` s."""
        self.executor.spin_once(timeout_sec=seconds)

    def spin_for(self, seconds: float) -> None:
        """Spin ``seconds`` s (discovery before a listing, as ros2cli's ``--spin-time``)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.spin(0.05)

    def discover(self, spin_time: float) -> None:
        """Spin ``spin_time`` s for discovery before a listing, as ros2cli's ``--spin-time``.

        On a busy machine that is not always enough: a participant's first announcements
        can go unanswered (Fast DDS repeats them 3 s later), and a node's name can be known
        before its endpoints. So it waits on, at most :data:`DISCOVERY_PATIENCE` s, until
        another node is known and every node known has its publishers known too (every
        rclpy or rclcpp node has at least ``/rosout``).
        """
        self.spin_for(spin_time)
        self.spin_until(self._discovered, DISCOVERY_PATIENCE)

    def _discovered(self) -> bool:
        own = self.node.get_fully_qualified_name()
        others = [(name, ns) for name, ns in self.node.get_node_names_and_namespaces()
                  if ns.rstrip('/') + '/' + name != own]
        for name, ns in others:
            try:
                if not self.node.get_publisher_names_and_types_by_node(name, ns):
                    return False
            except RuntimeError:
                pass          # gone meanwhile (rclpy's NodeNameNonExistentError)
        return bool(others)

    def spin_until(self, predicate, timeout: float | None) -> bool:
        """Spin until ``predicate()`` is true or ``timeout`` s (None: forever) have passed."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not predicate():
            if deadline is not None and time.monotonic() > deadline:
                return bool(predicate())
            self.spin(0.05)
        return True

    def topics(self, include_hidden: bool = False) -> list[tuple[str, list[str]]]:
        """``(name, types)`` of every topic, sorted by name, hidden ones left out."""
        return [(name, types) for name, types in self.node.get_topic_names_and_types()
                if include_hidden or not topic_or_service_is_hidden(name)]

    def node_names(self, include_hidden: bool = False) -> list[str]:
        """Sorted full names of the nodes (``/ns/name``), hidden ones left out."""
        return sorted(
            ns + ('' if ns.endswith('/') else '/') + name
            for name, ns in self.node.get_node_names_and_namespaces()
            if include_hidden or (name and not name.startswith(HIDDEN_NODE_PREFIX)))

    def wait_for_node(self, full_name: str, timeout: float) -> None:
        """Wait until node ``full_name`` is on the graph.

        :raises UserError: ``node /x not found`` after ``timeout`` s.
        """
        if not self.spin_until(lambda: full_name in self.node_names(include_hidden=True),
                               timeout):
            raise UserError(f'node {full_name} not found (waited {timeout:g} s)')

    def topic_type(self, topic: str, timeout: float) -> tuple[str, str]:
        """The full name and the one type of ``topic``, waiting for it to appear.

        :raises UserError: If the name is invalid, the topic does not appear within
            ``timeout`` s, or it has more than one type.
        """
        try:
            name = expand_topic_name(topic, self.node.get_name(), self.node.get_namespace())
        except ValueError as exc:
            raise UserError(f'topic {topic!r}: {exc}') from None
        found: list[str] = []

        def known() -> bool:
            found[:] = dict(self.topics(include_hidden=True)).get(name, [])
            return bool(found)

        if not self.spin_until(known, timeout):
            raise UserError(f'topic {name} not found (no publisher or subscriber of it '
                            f'appeared in {timeout:g} s)')
        if len(found) > 1:
            raise UserError(f'topic {name} has more than one type: [{", ".join(found)}]')
        return name, found[0]


def echo_qos(node, topic: str, stream=sys.stderr) -> QoSProfile:
    """The profile ``ros2 topic echo`` subscribes with: sensor data, adapted to the publishers.

    Reliable if every publisher offers reliable, transient local if every one offers it
    (so a latched topic's last message arrives), else best effort / volatile, which
    connect to all; a mix is reported on ``stream`` as ros2cli does.
    """
    profile = QoSPresetProfiles.get_from_short_key('sensor_data')
    offers = [info.qos_profile for info in node.get_publishers_info_by_topic(topic)]
    if not offers:
        return profile
    for field, wanted, fallback in (
            ('reliability', ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT),
            ('durability', DurabilityPolicy.TRANSIENT_LOCAL, DurabilityPolicy.VOLATILE)):
        offering = sum(getattr(q, field) == wanted for q in offers)
        if 0 < offering < len(offers):
            policy = type(wanted).__name__.replace('Policy', '')
            print(f'Some, but not all, publishers are offering QoS{policy}Policy.{wanted.name}. '
                  f'Falling back to QoS{policy}Policy.{fallback.name} as it will connect to all '
                  'publishers', file=stream)
        setattr(profile, field, wanted if offering == len(offers) else fallback)
    return profile
