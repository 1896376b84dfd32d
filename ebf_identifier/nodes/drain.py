"""Take every message a subscription's reader already holds, in one executor wakeup.

rclpy's executors run one callback per wakeup and rebuild their wait set for the next one:
in fast mode, with hundreds of messages a second on each stream, that rebuild costs more
than what most callbacks do (bench/profile_graph.py). A callback that drains its reader --
``take_message`` on the subscription's handle, as the executor takes the first one -- lets
one wakeup serve a burst; after at most ``limit`` messages the executor runs timers and the
other subscriptions again. The identifier's sample reader
(:mod:`~ebf_identifier.nodes.sample_reader`) does the same with its pre-check.
"""

__all__ = ['drain']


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
