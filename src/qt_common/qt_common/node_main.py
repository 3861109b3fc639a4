"""The ``main()`` every node shares: start, spin lean, stop cleanly, never die silently."""
import faulthandler
import gc
import os
import signal
import subprocess
import sys
import time
import traceback

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from qt_common.lockstep import spin_lean
from qt_common.params import ParameterError, check_overrides

EXIT_BAD_PARAMETER = 2
EXIT_FAILURE = 1
FLUSH_TIMEOUT = 5.0  # [s] wall time a stopping node waits for its messages to be acknowledged


DUMP_SIGNAL = signal.SIGUSR1  # makes a node write every thread's Python stack to its log
STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}  # a node stops cleanly on either
# A stopping node's log line once every subscriber has what it published: its run lost nothing
# should it be killed after it (end_if_stuck; the bring-up's unclean_stop).
DELIVERED = 'every published message acknowledged'
DESTROY_DEADLINE = 3.0  # [s] destroy_node takes about 30 ms: past this it is deadlocked
DEADLOCKED = 'Fast DDS deadlock deleting the participant'  # the watchdog's log line has it


def end_if_stuck(pid, after=DESTROY_DEADLINE):
    """Start a watchdog process that, should process ``pid`` still live ``after`` s from now,
    says so in its log and kills it (SIGKILL).

    Fast DDS 2.14.5 (the pinned ``ros-fastrtps``) can deadlock deleting a participant, the
    last step of ``destroy_node``: ``rmw_fastrtps`` clears its listener with an infinite
    timeout, which ``DomainParticipant::set_listener`` turns into a deadline in the past, so
    its condition-variable wait returns at once without ever releasing the listener mutex,
    and it loops while a discovery callback in progress (a peer stopping at the same moment
    removed its writers) waits for that mutex to end. Seen in CI and in stress runs, about
    once in 600 stops; nothing in the process can end it.
    """
    script = (f'sleep {after}; [ -d /proc/{pid} ] || exit 0; '
              f'echo "stopping: still destroying the node after {after:g} s ({DEADLOCKED}): '
              f'killed by its watchdog" >> /proc/{pid}/fd/2; kill -KILL {pid}')
    # holding none of the node's descriptors: a reader of its output sees the end at its exit
    subprocess.Popen(['/bin/sh', '-c', script], stdin=subprocess.DEVNULL,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


class StopRequest:
    """Counts SIGINT/SIGTERM deliveries; the handlers only count, the loop polls ``count``.

    A handler that raised (KeyboardInterrupt) could interrupt a call into rclpy's C++ layer
    half way, which then failed with an unrelated RuntimeError and ended the node with status 1.
    ``DUMP_SIGNAL`` writes the stacks of all threads to stderr (faulthandler, which works
    while the main thread is blocked in native code): the bring-up sends it to a node that
    does not stop, before it kills it.
    """

    def __init__(self):
        """Install the handlers, then take the signals: the bring-up starts a node with them
        blocked, so one sent during start-up is pending until here and counts."""
        self.count = 0
        self.first_at = None  # monotonic time [s] of the first signal
        for number in STOP_SIGNALS:
            signal.signal(number, self._handle)
        faulthandler.register(DUMP_SIGNAL, all_threads=True)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)

    def _handle(self, number, frame):
        """Signal handler."""
        self.count += 1
        if self.first_at is None:
            self.first_at = time.monotonic()

    def since(self):
        """Seconds since the first signal (0 before it)."""
        return 0.0 if self.first_at is None else time.monotonic() - self.first_at


def flush_publishers(node, timeout=FLUSH_TIMEOUT):
    """Wait until every reliable subscriber (the recorder among them) acknowledged every
    message the node published, at most ``timeout`` in all; False, logged, if one did not.

    A DDS writer that is destroyed drops what its readers have not yet received: without this,
    a recorder that lags behind on a loaded machine lost the last messages of a run. A reader
    that is gone without a word (a killed process) is waited for until the timeout; whether
    the bag is complete is checked by the run's summary, not here.
    """
    deadline = time.monotonic() + timeout
    for publisher in node.publishers:
        left = max(0.0, deadline - time.monotonic())
        if not publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
            node.get_logger().warning(f'{publisher.topic_name}: messages not acknowledged by '
                                      f'every subscriber within {timeout:g} s of stopping')
            return False
    return True


def run_node(node_class, args=None):
    """Create ``node_class()``, spin it with :func:`spin_lean` (or the node's ``spin_loop``,
    a function of the same signature) until SIGINT or SIGTERM, return a status.

    On the signal the node stops computing, waits for its published messages to be delivered
    (:func:`flush_publishers`), and is destroyed. A refused parameter exits with status 2 and a
    message naming it and its accepted range; any other exception is logged with its traceback
    and exits with status 1.
    """
    # rclpy's own handlers would shut the context down at once, and a publisher of a shut-down
    # context can no longer wait for acknowledgements.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopRequest()
    node = None
    status = 0
    try:
        node = node_class()
        check_overrides(node)
        gc.freeze()  # what start-up built is never scanned again (docs/ARCHITECTURE.md)
        spin = getattr(node, 'spin_loop', spin_lean)
        spin(node, idle=getattr(node, 'on_idle', None),
             wait_timeout=getattr(node, 'wait_timeout', 0.01), stop=stop)
    except ParameterError as error:
        print(f'[FATAL] {error}', file=sys.stderr, flush=True)
        status = EXIT_BAD_PARAMETER
    except ExternalShutdownException:
        pass
    except Exception:  # noqa: BLE001 - a node must say why it dies
        message = traceback.format_exc()
        if node is not None:
            node.get_logger().fatal(f'node failed:\n{message}')
        print(f'[FATAL] {node_class.__name__} failed:\n{message}', file=sys.stderr, flush=True)
        status = EXIT_FAILURE
    finally:
        phases = [f'loop left {stop.since():.3f} s']
        if node is not None:
            if rclpy.ok():
                delivered = flush_publishers(node)
                phases.append(f'messages acknowledged {stop.since():.3f} s')
                if delivered:  # for the bring-up, should the node hang in destroy_node
                    print(f'stopping: {DELIVERED} {stop.since():.3f} s after the signal',
                          file=sys.stderr, flush=True)
            end_if_stuck(os.getpid())
            node.destroy_node()
            phases.append(f'node destroyed {stop.since():.3f} s')
        rclpy.try_shutdown()
        if stop.count:
            print(f'stopped: {", ".join(phases)} after the signal', file=sys.stderr,
                  flush=True)
    return status


def main_for(node_class):
    """A console-script entry point for ``node_class``.

    The process ends with ``os._exit`` once the node is destroyed and rclpy shut down: the
    interpreter's own teardown (garbage collection of native DDS, rclpy and solver objects in
    no set order, while middleware threads may still run) now and then crashed a node after
    its work was done (SIGSEGV when stopped), which a run reports as a failure.
    """
    def main(args=None):
        status = run_node(node_class, args)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)
    main.node_class = node_class  # for the bring-up's check of a run's parameters
    return main
