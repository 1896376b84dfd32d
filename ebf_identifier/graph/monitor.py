"""The in-process side of a running graph: an rclpy node of its own, and the run's monitor.

:class:`GraphNode` is an rclpy node in a context of its own, with its executor: the base of
the run's monitor and of the harness's in-process test node
(:class:`~ebf_identifier.graph.harness.RclpyGraph`). :class:`Monitor` watches every member
of a run (one plant simulator and identifier pair per ROS namespace; ``run`` has one, in the
root namespace, ``run --fleet N`` has N): their latched status, samples and estimates, and
the ``/diagnostics`` of every node.

Samples and estimates come raw (their bytes, :class:`RawMessages`; only the index is read in
place, :func:`~ebf_identifier.io.cdr.read_index`), each wakeup taking every one received
(:func:`~ebf_identifier.nodes.drain.subscribe`): converting each into a Python message as it
came cost the orchestrator more CPU than the identifier's own work in fast mode
(bench/profile_graph.py).
"""

from collections.abc import Mapping
import functools
import time

from ebf_identifier.graph import roles
from ebf_identifier.io import topics
from ebf_identifier.io.cdr import read_index
from ebf_identifier.nodes.drain import subscribe

__all__ = ['DRAIN_MAX', 'Feed', 'GraphNode', 'MONITOR_PAUSE', 'Monitor', 'RawMessages']

#: messages a wakeup of the monitor takes from one subscription at most
DRAIN_MAX = 1000
#: s the monitor sleeps between two wakeups while it watches a run: in fast mode (a thousand
#: samples and estimates a second) each wakeup then takes a few of them instead of one, and
#: an estimate's receive time is late by at most this much (the flight of a run is measured
#: on them; 0.1 % of a 5 s flight). A wakeup serves one of the 2 N streams of N members, so
#: with a fleet it is late by up to 2 N pauses (80 ms for N = 8; the throughput spans seconds)
MONITOR_PAUSE = 0.005


class GraphNode:
    """An in-process rclpy node in a context of its own, with its executor.

    :param domain_id: the ROS domain.
    :param name: the node's name.
    """

    def __init__(self, domain_id: int, name: str):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        self.rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, args=[])
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin(self, seconds: float = 0.02) -> None:
        """Run what is ready, waiting at most ``seconds`` for something to be."""
        self.executor.spin_once(timeout_sec=seconds)

    def nodes(self) -> set:
        """``(namespace, name)`` of every node on the graph."""
        return {(ns, name) for name, ns in self.node.get_node_names_and_namespaces()}

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


class RawMessages(Mapping):
    """Serialized messages of one type by index; each is deserialized when it is first
    looked at (and kept). The monitor receives every sample and estimate of a run but looks
    at few of them while it runs."""

    def __init__(self, msg_class):
        from rclpy.serialization import deserialize_message
        self._deserialize = deserialize_message
        self._class = msg_class
        self._raw: dict[int, bytes] = {}
        self._msgs: dict[int, object] = {}

    def add(self, data: bytes) -> bool:
        """Keep serialized message ``data`` under its index (read in place,
        :func:`~ebf_identifier.io.cdr.read_index`; a later one of the same index replaces it);
        False, and nothing kept, for bytes that have no index (not one of the run's)."""
        index = read_index(data)
        if index is None:
            return False
        self.put(index, data)
        return True

    def put(self, index: int, data: bytes) -> None:
        """Keep ``data`` as message ``index`` (a later one of the same index replaces it)."""
        self._raw[index] = data
        self._msgs.pop(index, None)

    def __getitem__(self, index):
        msg = self._msgs.get(index)
        if msg is None:
            msg = self._msgs[index] = self._deserialize(self._raw[index], self._class)
        return msg

    def __contains__(self, index) -> bool:
        return index in self._raw

    def __iter__(self):
        return iter(self._raw)

    def __len__(self) -> int:
        return len(self._raw)


class Feed:
    """What the monitor received of one member (one namespace).

    :ivar samples: its samples by index (:class:`RawMessages`); ``estimates`` likewise.
    :ivar sample_count: samples received, duplicates counted; ``estimate_count`` likewise.
    :ivar status: the plant's latest latched RunStatus (None: none yet).
    """

    def __init__(self, namespace: str, sample_class, estimate_class):
        self.namespace = namespace
        self.samples = RawMessages(sample_class)
        self.estimates = RawMessages(estimate_class)
        self.sample_count = 0
        self.estimate_count = 0
        self.status = None


class Monitor(GraphNode):
    """The run's in-process node (named :data:`~ebf_identifier.graph.roles.MONITOR`): every
    member's status, samples and estimates, and every node's ``/diagnostics``.

    :param namespaces: the members' namespaces (``''``: the root namespace).
    :ivar feeds: ``{namespace: Feed}``.
    :ivar estimate_times: steady-clock receive time of every estimate (all members), s.
    :ivar diagnostics: the latest DiagnosticStatus by name (the live view's).
    """

    def __init__(self, domain_id: int, namespaces=('',)):
        from diagnostic_msgs.msg import DiagnosticArray
        from ebf_identifier_msgs.msg import IdentifierEstimate
        from ebf_identifier_msgs.msg import PlantSample
        from ebf_identifier_msgs.msg import RunStatus
        from ebf_identifier.nodes import qos
        super().__init__(domain_id, roles.MONITOR)
        self.feeds = {ns: Feed(ns, PlantSample, IdentifierEstimate) for ns in namespaces}
        self.estimate_times: list[float] = []
        self.diagnostics: dict[str, object] = {}
        self.node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diagnostics,
                                      qos.DIAGNOSTICS)
        # partial, not a lambda with a default: rclpy passes the message info to a callback
        # that takes two arguments (the status's; the drains call theirs with the bytes only)
        for ns, feed in self.feeds.items():
            subscribe(self.node, PlantSample, topics.in_namespace(topics.SAMPLE, ns),
                      functools.partial(self._on_sample, feed), qos.STREAM_DEEP, DRAIN_MAX,
                      raw=True)
            subscribe(self.node, IdentifierEstimate, topics.in_namespace(topics.ESTIMATE, ns),
                      functools.partial(self._on_estimate, feed), qos.STREAM_DEEP, DRAIN_MAX,
                      raw=True)
            self.node.create_subscription(RunStatus, topics.in_namespace(topics.STATUS, ns),
                                          functools.partial(self._on_status, feed), qos.LATCHED)

    @staticmethod
    def _on_sample(feed, data):
        if feed.samples.add(data):
            feed.sample_count += 1

    def _on_estimate(self, feed, data):
        if feed.estimates.add(data):
            feed.estimate_count += 1
            self.estimate_times.append(time.monotonic())

    @staticmethod
    def _on_status(feed, msg):
        feed.status = msg

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.diagnostics[status.name] = status

    def estimates_received(self) -> int:
        """Distinct estimates received, all members together."""
        return sum(len(f.estimates) for f in self.feeds.values())
