"""Real-time scheduling of the flight nodes of a real-time run (``qt run --realtime``).

On the wall clock a step's chain (plant -> controller [-> observer] -> allocator -> plant)
must finish within one control period, 2 ms at 500 Hz, while the recorder, the bring-up and
the rest of the machine compete for the same cores. As flight stacks on Linux do (PX4's work
queues, ros2_control's update loop), a real-time run starts its flight nodes under
SCHED_FIFO at ``FLIGHT_PRIORITY`` (``--priority``), all their threads (the middleware's
receive threads are created later and inherit it); the recorder and the bring-up stay at
normal priority. Linux leaves normal processes 5 % of every second (``sched_rt_runtime_us``),
so a node that spun could not freeze the machine. Where the policy is not permitted (it needs
root, CAP_SYS_NICE or ``ulimit -r`` of at least the priority) the nodes run at normal
priority and the run says so in a warning.
"""
import os
import shutil
import subprocess

FLIGHT_PRIORITY = 20  # SCHED_FIFO 1-99: below the threaded interrupts of PREEMPT_RT (50)
MAX_PRIORITY = 99


def fifo_prefix(priority):
    """(command prefix that starts a process under SCHED_FIFO ``priority`` (1-99), None), or
    ([], why not) when it cannot."""
    chrt = shutil.which('chrt')
    if chrt is None:
        return [], 'chrt (util-linux) is not installed'
    prefix = [chrt, '--fifo', str(priority)]
    probe = subprocess.run(prefix + ['true'], capture_output=True, text=True, check=False)
    if probe.returncode != 0:
        return [], (f'SCHED_FIFO {priority} is not permitted here ({probe.stderr.strip()}): it '
                    f'needs root, CAP_SYS_NICE or `ulimit -r` >= {priority}')
    return prefix, None


def policy_of(pid):
    """'SCHED_FIFO <priority>', 'normal' or 'exited' for the main thread of process ``pid``."""
    try:
        if os.sched_getscheduler(pid) == os.SCHED_FIFO:
            return f'SCHED_FIFO {os.sched_getparam(pid).sched_priority}'
    except ProcessLookupError:
        return 'exited'
    return 'normal'
