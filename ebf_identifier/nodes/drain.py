"""Take every message a subscription's reader already holds, in one executor wakeup.

rclpy's executors run one callback per wakeup and rebuild their wait set for the next one:
in fast mode, with hundreds of messages a second on each stream, that rebuild costs more
than what most callbacks do (bench/profile_graph.py). A callback that drains its reader --
``take_message`` on the subscription's handle, as the executor takes the first one -- lets
one wakeup serve a burst; after at most ``limit`` messages the executor runs timers and the
other subscriptions again. :func:`subscribe` creates such a subscription (the identifier's
sample reader, the plant simulator's estimates, the recorder, the monitors of a run and of a
fleet).

:class:`OwnWaitSet` waits on one subscription alone, without the executor: what the
identifier's main loop blocks on (:mod:`~ebf_identifier.nodes.lifecycle`), so that a sample
is taken as it arrives without the executor's rebuild of a wait set of every entity.
"""

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from ebf_identifier.core.clock import ns

__all__ = ['OwnWaitSet', 'drain', 'subscribe']


def drain(subscription, on_message, limit: int, with_info: bool = False) -> int:
    """Hand the messages ``subscription`` holds to ``on_message``, at most ``limit``.

    :param subscription: an rclpy subscription (raw or typed: messages come as it takes them).
    :param on_message: ``(msg)``, or ``(msg, info)`` with ``with_info``.
    :return: how many were taken.
    """
    handle, raw = subscription.handle, subscription.raw
    for k in range(limit):
        with handle:
            taken = handle.take_message(subscription.msg_type, raw)
        if taken is None:
            return k
        if with_info:
            on_message(*taken)
        else:
            on_message(taken[0])
    return limit


def subscribe(node, msg_type, topic: str, on_message, qos_profile, limit: int, *,
              raw: bool = False, with_info: bool = False):
    """``node.create_subscription`` whose callback hands ``on_message`` the message the
    executor took, then every other one the reader already holds: at most ``limit`` in one
    wakeup (:func:`drain`).

    :param on_message: ``(msg)``, or ``(msg, info)`` with ``with_info``.
    :return: the subscription.
    """
    subscription = None
    # rclpy passes the message info to a callback of two parameters only
    if with_info:
        def callback(msg, info) -> None:
            on_message(msg, info)
            drain(subscription, on_message, limit - 1, with_info=True)
    else:
        def callback(msg) -> None:
            on_message(msg)
            drain(subscription, on_message, limit - 1)
    subscription = node.create_subscription(msg_type, topic, callback, qos_profile, raw=raw)
    return subscription


class OwnWaitSet:
    """A wait set of one subscription, as ``rclpy.wait_for_message`` builds one.

    rclpy's executors build a wait set of every entity of the node at each wakeup (its
    subscriptions, timers, the six parameter services, QoS event handlers) and run the
    callback as a task: about 0.4 ms a wakeup on a cold cache, which is most of what the
    identifier added to a sample's latency beyond its own work (docs/graph_performance.md).
    This one holds the subscription only and is made once; :meth:`wait` is a few calls.
    """

    def __init__(self, subscription, context):
        self._subscription, self._context = subscription, context
        self._wait_set = _rclpy.WaitSet(1, 0, 0, 0, 0, 0, context.handle)

    def wait(self, timeout: float) -> bool:
        """Block until the subscription holds a message, or ``timeout`` s; whether it does."""
        handle, wait_set = self._subscription.handle, self._wait_set
        with handle, self._context.handle:
            wait_set.clear_entities()
            wait_set.add_subscription(handle)
            wait_set.wait(ns(timeout))
            return handle.pointer in wait_set.get_ready_entities('subscription')
