"""The lean loop as it was before the fast message path (commit 8a9cf8b), frozen: the yardstick
of ``./qt bench``'s ``relay_floor_typed``.

Do not change this file: it is kept so that the benchmark floor of typed messages in the old
loop stays the same whatever later changes do to :func:`qt_common.lockstep.spin_lean`. Its
housekeeping runs a stock executor every 20 ms, whenever the node has waitables (every node
with a publisher has rclpy's default QoS event handlers), which rebuilds a wait set of every
entity for each callback.
"""
import gc
import time

from rclpy import _rclpy_pybind11 as _rclpy
from rclpy.executors import SingleThreadedExecutor


class _FrozenHousekeeping:
    """The node's other work (parameter services, timers, /clock, QoS events), checked cheaply.

    A stock executor's ``spin_once`` rebuilds its wait set for every call (about 0.3 ms even
    with nothing to do); so a small kept wait set is polled first, and the executor runs only
    when one of those entities is ready, or every time when the node has QoS event handlers
    (waitables, e.g. a liveliness callback), which that wait set cannot hold.
    """

    def __init__(self, node, executor):
        self.executor = executor
        self.clock = [s for s in node.subscriptions if s.topic_name == '/clock']
        self.timers, self.services = list(node.timers), list(node.services)
        self.has_waitables = bool(list(node.waitables))
        self.wait_set = _rclpy.WaitSet(len(self.clock), 0, len(self.timers), 0,
                                       len(self.services), 0, node.context.handle)

    def ready(self):
        if self.has_waitables:
            return True
        wait_set = self.wait_set
        wait_set.clear_entities()
        for sub in self.clock:
            wait_set.add_subscription(sub.handle)
        for timer in self.timers:
            wait_set.add_timer(timer.handle)
        for service in self.services:
            wait_set.add_service(service.handle)
        wait_set.wait(0)
        return any(wait_set.get_ready_entities(kind)
                   for kind in ('subscription', 'timer', 'service'))

    def run(self, limit=8):
        """Serve what is ready, at most ``limit`` callbacks."""
        for _ in range(limit):
            if not self.ready():
                return
            self.executor.spin_once(timeout_sec=0)


def frozen_spin_lean(node, idle=None, housekeeping_period=0.02, wait_timeout=0.01, stop=None):
    """Spin ``node`` with one kept wait set over its topic subscriptions.

    The stock executor rebuilds its wait set for every callback (about 0.5 ms of CPU per
    message on our machines); here the subscriptions are waited on directly and every ready
    message is taken and handed to the subscription's callback. Everything else (parameter
    services, timers, the /clock subscription of the time source) is checked every
    ``housekeeping_period`` [s] and served by a stock executor when ready. ``idle()``, if
    given, runs after each wake-up, for wall-clock timeouts. It returns when the context is
    shut down or ``stop.count`` (a ``node_main.StopRequest``) is non-zero.
    """
    gc.unfreeze()  # the nodes' main freezes the start-up heap since; the yardstick did not
    context = node.context
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    housekeeping = _FrozenHousekeeping(node, executor)
    subscriptions = [s for s in node.subscriptions if s.topic_name != '/clock']
    wait_set = _rclpy.WaitSet(len(subscriptions), 0, 0, 0, 0, 0, context.handle)
    timeout_ns = int(wait_timeout * 1e9)
    next_housekeeping = 0.0
    try:
        while context.ok() and not (stop is not None and stop.count):
            wait_set.clear_entities()
            for sub in subscriptions:
                wait_set.add_subscription(sub.handle)
            wait_set.wait(timeout_ns)
            ready = wait_set.get_ready_entities('subscription')
            for sub in subscriptions:
                if sub.handle.pointer in ready:
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
                    while taken is not None:
                        sub.callback(taken[0])
                        taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if idle is not None:
                idle()
            now = time.monotonic()
            if now >= next_housekeeping:
                next_housekeeping = now + housekeeping_period
                housekeeping.run()
    finally:
        # Release the kept wait sets before the node's subscriptions are destroyed.
        wait_set.destroy_when_not_in_use()
        housekeeping.wait_set.destroy_when_not_in_use()
        executor.remove_node(node)
        executor.shutdown()

