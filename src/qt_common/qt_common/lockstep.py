"""Lockstep time: step indices from stamps, stamped-input synchronization and the lean loop.

In lockstep the plant publishes the state stamped t_k and waits for the motor command stamped
t_k; every node between computes step k only from inputs stamped t_k (or, for an input that
comes every p steps, the one stamped at the last multiple of p), and stamps its outputs t_k.
The result does not depend on timing: the same scenario and seed give the same messages.
In real-time mode (a real vehicle) nothing waits: each input is simply the latest received.
"""
import collections
import time

import yaml
from rclpy import _rclpy_pybind11 as _rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.parameter import Parameter

from qt_common import qos, wire
from qt_common.conventions import stamp_to_ns
from qt_common.params import ParameterError, change_problem, declare, parse_parameter_schedule

# Starts the log line of a lockstep node that goes on without an input on its wall-clock
# timeout: from there on the run depends on timing (the bring-up reports such a run).
LOCKSTEP_BROKEN = 'lockstep broken'
# [s] default wall time a lockstep node waits for a missing input (the plant for its command).
# Only a dead or hung node should reach it (the bring-up sees a node's death at once): on a
# 2-core machine with a load average of 28, a step took 80 ms on average.
LOCKSTEP_TIMEOUT = 10.0
# [s] how long a publisher reported lost by its liveliness lease must stay lost to count as
# dead (LostPublishers): a starved one comes back within the next assertion, a third of a second
LOSS_CONFIRM = 1.0


def is_due(t, stamp):
    """Whether something scheduled at ``t`` [s] happens at the step stamped ``stamp`` [ns] (or
    came due before it): the rule of the plant's events and the nodes' parameter changes."""
    return t <= stamp / 1e9 + 1e-12


def step_period_ns(control_rate):
    """Length of one control step [ns] at ``control_rate`` [Hz] (an integer number of ns)."""
    return round(1e9 / control_rate)


class StampedInput:
    """One input of a lockstep node: messages keyed by stamp, needed every ``period`` steps.

    ``period`` = 1: a message stamped t_k is needed at every step k; p > 1: at steps that are
    multiples of p (in between, the one stamped at the last multiple is used); 0: never waited
    for (the latest one stamped at or before t_k is used, if any). ``lag`` = 1 asks for the
    message of the step before (t_{k-1}, e.g. the motor command applied until t_k); at step 0
    there is none and nothing is waited for. The newest ``keep`` messages are kept: as many as
    the lockstep QoS history, so that an input that runs ahead of the trigger (a bag played at
    the recorded pace into a node that lags) is not lost before its step comes.
    """

    def __init__(self, period, lag=0, keep=qos.LOCKSTEP.depth):
        self.period = period
        self.lag = lag
        self._messages = collections.OrderedDict()
        self._keep = keep

    def push(self, stamp, msg):
        self._messages[stamp] = msg
        while len(self._messages) > self._keep:
            self._messages.popitem(last=False)

    def needed_at(self, step):
        step -= self.lag
        return self.period > 0 and step >= 0 and step % self.period == 0

    def at(self, stamp):
        """The message stamped exactly ``stamp``, or None."""
        return self._messages.get(stamp)

    def latest_until(self, stamp):
        """The newest message stamped at or before ``stamp``, or None."""
        for msg_stamp in reversed(self._messages):
            if msg_stamp <= stamp:
                return self._messages[msg_stamp]
        return None


class LockstepSync:
    """Pairs each trigger message (stamped t_k) with the other inputs of step k.

    ``inputs`` maps a name to a :class:`StampedInput`. :meth:`next_step` returns
    ``(stamp, trigger, {name: msg or None})`` once every input needed at that step is there,
    or None while one is missing. With ``lockstep`` false nothing is waited for.
    """

    def __init__(self, step_ns, inputs, lockstep=True):
        self.step_ns = step_ns
        self.inputs = inputs
        self.lockstep = lockstep
        self._triggers = collections.deque()
        self.waiting_since = None  # wall time [s] the oldest trigger started waiting

    def push_trigger(self, msg):
        self._triggers.append((stamp_to_ns(msg.header.stamp), msg))
        if self.waiting_since is None:
            self.waiting_since = time.monotonic()

    def push(self, name, msg):
        self.inputs[name].push(stamp_to_ns(msg.header.stamp), msg)

    def missing(self):
        """Names of the inputs the oldest pending trigger still waits for."""
        if not self._triggers:
            return []
        stamp = self._triggers[0][0]
        step = round(stamp / self.step_ns)
        return [name for name, entry in self.inputs.items()
                if self.lockstep and entry.needed_at(step)
                and entry.at(stamp - entry.lag * self.step_ns) is None]

    def next_step(self, force=False):
        """The oldest pending step if its inputs are complete (or ``force``), else None."""
        if not self._triggers or (self.missing() and not force):
            return None
        stamp, trigger = self._triggers.popleft()
        self.waiting_since = time.monotonic() if self._triggers else None
        if self.lockstep:
            values = {name: entry.latest_until(stamp - entry.lag * self.step_ns)
                      for name, entry in self.inputs.items()}
        else:
            values = {name: entry.latest_until(float('inf')) for name, entry in self.inputs.items()}
        return stamp, trigger, values


def _run_coroutine(coroutine):
    """Run a coroutine that never suspends (an rclpy event handler's ``execute``)."""
    try:
        coroutine.send(None)
    except StopIteration:
        pass


class _Housekeeping:
    """The node's other entities, served without an executor: the /clock subscription of the
    time source, timers, services (parameters) and waitables (QoS event handlers such as the
    allocator's liveliness callback, and rclpy's default incompatible-QoS warnings).

    They live in their own kept wait set, polled without waiting every housekeeping period;
    what is ready is served as rclpy's executor would serve it. (The stock executor rebuilt a
    wait set of every entity of the node for each call: a quarter of a node's CPU.)
    """

    def __init__(self, node):
        self.clock = [s for s in node.subscriptions if s.topic_name == '/clock']
        self.timers, self.services = list(node.timers), list(node.services)
        self.waitables = list(node.waitables)
        events = 0
        for waitable in self.waitables:
            count = waitable.get_num_entities()
            if (count.num_subscriptions or count.num_guard_conditions or count.num_timers
                    or count.num_clients or count.num_services):
                raise TypeError(f'spin_lean serves waitables made of events only, not '
                                f'{type(waitable).__name__}')
            events += count.num_events
        self.wait_set = _rclpy.WaitSet(len(self.clock), 0, len(self.timers), 0,
                                       len(self.services), events, node.context.handle)

    def run(self):
        """Serve every entity that is ready now."""
        wait_set = self.wait_set
        wait_set.clear_entities()
        for sub in self.clock:
            wait_set.add_subscription(sub.handle)
        for timer in self.timers:
            wait_set.add_timer(timer.handle)
        for service in self.services:
            wait_set.add_service(service.handle)
        for waitable in self.waitables:
            waitable.add_to_wait_set(wait_set)
        wait_set.wait(0)
        ready = wait_set.get_ready_entities('subscription')
        for sub in self.clock:
            if sub.handle.pointer in ready:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is not None:
                    sub.callback(taken[0])
        ready = wait_set.get_ready_entities('timer')
        for timer in self.timers:
            if timer.handle.pointer in ready:
                timer.handle.call_timer()
                timer.callback()
        ready = wait_set.get_ready_entities('service')
        for service in self.services:
            if service.handle.pointer in ready:
                request, header = service.handle.service_take_request(service.srv_type.Request)
                if header is not None:
                    response = service.callback(request, service.srv_type.Response())
                    service.send_response(response, header)
        for waitable in self.waitables:
            if waitable.is_ready(wait_set):
                _run_coroutine(waitable.execute(waitable.take_data()))


def _take_all(sub):
    """Hand every message waiting on ``sub`` to its callback."""
    handle, msg_type, raw, callback = sub.handle, sub.msg_type, sub.raw, sub.callback
    taken = handle.take_message(msg_type, raw)
    while taken is not None:
        callback(taken[0])
        taken = handle.take_message(msg_type, raw)


def spin_lean(node, idle=None, housekeeping_period=0.1, wait_timeout=0.01, stop=None):
    """Spin ``node`` with one kept wait set over its topic subscriptions.

    The wait set holds the subscriptions ``node.wanted_subscriptions()`` names (all topic
    subscriptions when the node has no such method): a lockstep node wakes only for the
    message that can complete its next step. At every wake-up every message waiting on any
    subscription is taken (raw bytes for a raw subscription) and handed to the subscription's
    callback, those not waited on first, so that a trigger meets the freshest inputs. A
    delivery that wakes a node costs about 35 µs of CPU on the 2-core machine, the same again
    in the middleware's receive thread, which runs in any case. Everything else (parameter
    services, timers, the /clock subscription of the time source, QoS event handlers) is
    polled every ``housekeeping_period`` [s] and served directly (:class:`_Housekeeping`).
    ``idle()``, if given, runs after each wake-up, for wall-clock timeouts. It returns when the
    context is shut down or ``stop.count`` (a ``node_main.StopRequest``) is non-zero.
    """
    context = node.context
    housekeeping = _Housekeeping(node)
    subscriptions = [s for s in node.subscriptions if s.topic_name != '/clock']
    wanted = getattr(node, 'wanted_subscriptions', lambda: subscriptions)
    wait_set = _rclpy.WaitSet(len(subscriptions), 0, 0, 0, 0, 0, context.handle)
    timeout_ns = int(wait_timeout * 1e9)
    next_housekeeping = 0.0
    try:
        while context.ok() and not (stop is not None and stop.count):
            waited = wanted()
            wait_set.clear_entities()
            for sub in waited:
                wait_set.add_subscription(sub.handle)
            wait_set.wait(timeout_ns)
            ready = wait_set.get_ready_entities('subscription')
            for sub in subscriptions:
                if sub not in waited:
                    _take_all(sub)
            for sub in waited:
                if sub.handle.pointer in ready:
                    _take_all(sub)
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


class LostPublishers:
    """Publishers reported lost by their liveliness lease, confirmed dead once they stayed
    lost for ``confirm`` wall seconds.

    The middleware asserts a live publisher's liveliness every 2/3 of its 0.5 s lease, so a
    process starved of CPU for a moment on a loaded machine is reported lost and then alive
    again (seen with two graphs flown at once); a killed one stays lost. Only publishers seen
    alive once count.
    """

    def __init__(self, confirm):
        self.confirm = confirm
        self._seen, self._since = set(), {}
        self.recoveries = collections.Counter()  # name -> times reported lost, then alive

    def update(self, name, info):
        """A liveliness event of the publisher(s) of ``name``."""
        if info.alive_count > 0:
            self._seen.add(name)
            if self._since.pop(name, None) is not None:
                self.recoveries[name] += 1
        elif name in self._seen:
            self._since.setdefault(name, time.monotonic())

    def lost_for(self, name):
        """Seconds since ``name`` was reported lost, or None while it is alive."""
        since = self._since.get(name)
        return None if since is None else time.monotonic() - since

    def confirmed(self, name):
        """``name`` has been lost for ``confirm`` seconds."""
        lost = self.lost_for(name)
        return lost is not None and lost >= self.confirm

    def describe(self, name):
        """How the loss of ``name`` was reported, for the log line that acts on it."""
        lost = self.lost_for(name)
        when = 'not reported itself' if lost is None else f'reported lost {lost:.2f} s ago'
        return f'liveliness: {when}, {self.recoveries[name]} recoveries before'


class LockstepNode:
    """The input side every lockstep node shares; mix it into an rclpy Node before ``Node``.

    The node sets ``self.sync`` (a :class:`LockstepSync`), declares ``input_timeout`` [s]
    with :meth:`declare_input_timeout`, subscribes its trigger topic with
    :meth:`subscribe_trigger` and each other input with :meth:`subscribe_input`,
    and implements ``on_step(stamp, trigger, inputs)``, called once per complete step in order.
    An input still missing after ``input_timeout`` wall seconds is logged and gone on without.
    """

    parameter_schedule = ()  # [(t [s], name, value)] still to come (declare_parameter_schedule)

    def subscribe_trigger(self, msg_class, topic, profile, **kwargs):
        """Subscribe the trigger topic to :meth:`on_trigger` (through :mod:`qt_common.wire`)."""
        self._trigger_subscription = wire.create_subscription(
            self, msg_class, topic, self.on_trigger, profile, **kwargs)

    def subscribe_input(self, name, msg_class, topic, profile, hold_when_lost=False):
        """Subscribe the input ``name`` of ``self.sync`` to :meth:`on_input`. With a profile
        that has a liveliness lease (qos.LIVELY), a publisher that was alive and is lost
        (:class:`LostPublishers`) takes the input out of the step (:meth:`input_lost`): its
        steps get None, or with ``hold_when_lost`` its last message."""
        if not hasattr(self, '_input_subscriptions'):
            self._input_subscriptions = {}
            self.lost_inputs = LostPublishers(LOSS_CONFIRM)
            self.held_inputs = set()  # lost inputs whose last message is held
            self._hold_when_lost = set()
        if hold_when_lost:
            self._hold_when_lost.add(name)
        kwargs = {}
        if profile.liveliness_lease_duration.nanoseconds > 0:  # 0: the default, no lease
            kwargs['event_callbacks'] = SubscriptionEventCallbacks(
                liveliness=lambda info: self.lost_inputs.update(name, info))
        self._input_subscriptions[name] = wire.create_subscription(
            self, msg_class, topic, lambda msg: self.on_input(name, msg), profile, **kwargs)

    def input_lost(self, name):
        """The publisher of input ``name`` is dead: steps go on without it from now on (with
        its last message when it is held)."""
        held = name in self._hold_when_lost
        self.get_logger().error(f'{LOCKSTEP_BROKEN}: {name}: its publisher is lost '
                                f'({self.lost_inputs.describe(name)}): going on '
                                f'{"with its last message" if held else "without it"}')
        if held:
            self.sync.inputs[name].period = 0  # never waited for: the latest is used
            self.held_inputs.add(name)
        else:
            del self.sync.inputs[name]
        self.compute()

    def drop_dead_inputs(self):
        """Take out of the step each input whose publisher's loss is confirmed."""
        lost = getattr(self, 'lost_inputs', None)
        if lost is None:
            return
        for name in [n for n in self.sync.inputs if lost.confirmed(n)]:
            if name in self.sync.inputs and name not in self.held_inputs:
                self.input_lost(name)  # which may take out several

    def wanted_subscriptions(self):
        """What :func:`spin_lean` waits on now: the inputs the oldest pending step still lacks,
        else the trigger (the other inputs are taken at each wake-up)."""
        missing = self.sync.missing()
        if missing:
            return [self._input_subscriptions[name] for name in missing]
        return [self._trigger_subscription]

    def declare_input_timeout(self, missing='a missing input'):
        """Declare and set ``input_timeout`` [s], the wait for ``missing``."""
        self.input_timeout = declare(self, 'input_timeout', LOCKSTEP_TIMEOUT,
                                     f'lockstep wait for {missing} before going on without it',
                                     's', 0.01, 600.0)

    def on_trigger(self, msg):
        self.sync.push_trigger(msg)
        self.compute()

    def on_input(self, name, msg):
        if name in self.sync.inputs and name not in self.held_inputs:  # still an input
            self.sync.push(name, msg)
            self.compute()

    def on_idle(self):
        self.drop_dead_inputs()
        waiting = self.sync.waiting_since
        if waiting is not None and time.monotonic() - waiting > self.input_timeout:
            self.get_logger().error(f'{LOCKSTEP_BROKEN}: inputs {self.sync.missing()} missing '
                                    f'for {self.input_timeout:g} s: going on without them',
                                    throttle_duration_sec=1.0)
            self.compute(force=True)

    def declare_parameter_schedule(self):
        """Declare ``parameter_schedule`` (a YAML list of {t [s], name, value}) and refuse, at
        start, a change the node would refuse at run time (:func:`params.change_problem`);
        call it last in ``__init__``. Each change is made at the first step stamped t or
        later, before that step is computed, by the call the parameter service makes
        (``set_parameters_atomically``), so it is logged, announced on /parameter_events and
        takes effect at the same step in every run."""
        text = declare(self, 'parameter_schedule', '[]', 'parameter changes at simulated '
                       'times: a YAML list of {t [s], name, value}')
        try:
            schedule = parse_parameter_schedule(yaml.safe_load(text))
        except (yaml.YAMLError, ValueError) as error:
            raise ParameterError(f"{self.get_name()}: parameter 'parameter_schedule': {error}")
        for t, name, value in schedule:
            problem = change_problem(self, name, value)
            if problem:
                raise ParameterError(f'{problem} (parameter_schedule, t = {t:g} s)')
        self.parameter_schedule = schedule

    def apply_parameter_schedule(self, stamp):
        """Make the scheduled changes due at the step stamped ``stamp`` [ns]."""
        schedule = self.parameter_schedule
        while schedule and is_due(schedule[0][0], stamp):
            t, name, value = schedule.pop(0)
            result = self.set_parameters_atomically([Parameter(name, value=value)])
            if result.successful:
                self.get_logger().info(f'scheduled at {t:g} s: {name} = {value!r} from the '
                                       f'step at {stamp / 1e9:.3f} s')
            else:  # checked at start: the node's state refuses it now
                self.get_logger().error(f'scheduled at {t:g} s: {name} = {value!r} refused: '
                                        f'{result.reason}')

    def compute(self, force=False):
        item = self.sync.next_step(force)
        while item is not None:
            if self.parameter_schedule:
                self.apply_parameter_schedule(item[0])
            self.on_step(*item)
            item = self.sync.next_step()
