"""Fast DDS's shared-memory data segments in /dev/shm, and removing the ones left behind.

Each DDS participant maps a data segment ``/dev/shm/fastrtps_<hex>`` and holds an exclusive
``flock`` on ``fastrtps_<hex>_el`` while it lives; deleting the participant unlinks both. A
killed node never deletes it, and leaves about 0.5 MB of RAM in /dev/shm for good (a
machine that had flown the suite a few times held 300 such segments). The bring-up removes
them after each run. (The port segments ``fastrtps_port<N>`` are reused by later processes.)
"""
import time
from pathlib import Path

SHM = Path('/dev/shm')
SETTLE = 10.0  # [s] age under which an unlocked segment may still be being created


def flock_holders():
    """{inode: pid} of the flock locks held now (``/proc/locks``)."""
    holders = {}
    for line in Path('/proc/locks').read_text().splitlines():
        fields = line.split()
        if 'FLOCK' not in fields or '->' in fields:  # '->': a waiter, not a holder
            continue
        at = fields.index('FLOCK')
        holders[int(fields[at + 4].split(':')[2])] = int(fields[at + 3])
    return holders


def data_segments(shm=SHM):
    """(segment, lock file) of every Fast DDS data segment (port segments aside)."""
    for lock in sorted(shm.glob('fastrtps_*_el')):
        segment = lock.with_name(lock.name[:-len('_el')])
        if not segment.name.startswith('fastrtps_port'):
            yield segment, lock


def remove_segments(shm=SHM):
    """Unlink the data segments no process holds that are older than SETTLE (left by killed
    processes); mappings still open stay valid. Returns the number removed."""
    holders = flock_holders()
    removed = 0
    for segment, lock in data_segments(shm):
        try:
            info = lock.stat()
            if info.st_ino in holders or time.time() - info.st_mtime < SETTLE:
                continue
            segment.unlink(missing_ok=True)
            lock.unlink(missing_ok=True)
            removed += 1
        except FileNotFoundError:  # removed meanwhile by its owner or another sweep
            continue
    return removed
