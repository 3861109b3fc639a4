"""The ``main()`` every node shares: start, spin lean, stop cleanly, never die silently."""
import os
import sys
import traceback

import rclpy
from rclpy.executors import ExternalShutdownException

from qt_common.lockstep import spin_lean
from qt_common.params import ParameterError

EXIT_BAD_PARAMETER = 2
EXIT_FAILURE = 1


def run_node(node_class, args=None):
    """Create ``node_class()``, spin it with :func:`spin_lean` until shutdown, return a status.

    A refused parameter exits with status 2 and a message naming it and its accepted range;
    any other exception is logged with its traceback and exits with status 1.
    """
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        node = node_class()
        spin_lean(node, idle=getattr(node, 'on_idle', None),
                  wait_timeout=getattr(node, 'wait_timeout', 0.01))
    except ParameterError as error:
        print(f'[FATAL] {error}', file=sys.stderr, flush=True)
        status = EXIT_BAD_PARAMETER
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: BLE001 - a node must say why it dies
        message = traceback.format_exc()
        if node is not None:
            node.get_logger().fatal(f'node failed:\n{message}')
        print(f'[FATAL] {node_class.__name__} failed:\n{message}', file=sys.stderr, flush=True)
        status = EXIT_FAILURE
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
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
    return main
