"""ROS domains claimed per run, so that runs on one machine never hear each other.

Every ``./qt run`` (and the test suite) talks on a ROS domain of its own: a free id is claimed
by taking an exclusive ``flock`` on ``<lock dir>/<id>.lock`` and released when the claim is
closed or the process ends, however it ends (the kernel drops the lock). ``ROS_DOMAIN_ID`` set
by the user wins and claims nothing. Discovery stays on localhost (``./qt`` sets
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``).
"""
import fcntl
import glob
import os
import tempfile

# Fast DDS maps domain d to UDP ports 7400 + 250 d + ...: 232 is the last domain whose ports
# fit. Domain 0 is left to the user's own graphs.
DOMAINS = range(1, 233)
LOCK_DIR = os.path.join(tempfile.gettempdir(), 'qt-ros-domains')


class DomainError(RuntimeError):
    """No domain could be claimed, or ROS_DOMAIN_ID is not a domain id."""


def user_domain(environ=os.environ):
    """The ROS_DOMAIN_ID the user set, as an int, or None when unset."""
    text = environ.get('ROS_DOMAIN_ID', '').strip()
    if not text:
        return None
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= DOMAINS[-1]:
        raise DomainError(f'ROS_DOMAIN_ID={text!r}: expected an integer in 0..{DOMAINS[-1]}')
    return value


class DomainClaim:
    """A ROS domain id held for as long as the claim is open (a context manager).

    ``id`` is the user's ROS_DOMAIN_ID when set (``claimed`` False), else the first id of
    DOMAINS whose lock file no other process holds.
    """

    def __init__(self, environ=os.environ, lock_dir=LOCK_DIR):
        self._file = None
        self.id = user_domain(environ)
        self.claimed = self.id is None
        if self.claimed:
            self.id = self._claim(lock_dir)

    def _claim(self, lock_dir):
        os.makedirs(lock_dir, exist_ok=True)
        for domain in DOMAINS:
            stream = open(os.path.join(lock_dir, f'{domain}.lock'), 'w', encoding='ascii')
            try:
                fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                stream.close()
                continue
            stream.write(f'{os.getpid()}\n')
            stream.flush()
            self._file = stream
            return domain
        raise DomainError(f'every ROS domain {DOMAINS[0]}..{DOMAINS[-1]} is claimed by another '
                          f'run (locks in {lock_dir}); set ROS_DOMAIN_ID to share one')

    def close(self):
        """Release the domain (nothing to do for the user's own)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def held_domains(lock_dir=LOCK_DIR):
    """The ROS domains a ``./qt run`` (or a test suite) holds now, sorted."""
    held = []
    for path in glob.glob(os.path.join(lock_dir, '*.lock')):
        try:
            with open(path, 'a+') as stream:
                try:
                    fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    held.append(int(os.path.basename(path)[:-len('.lock')]))
                else:
                    fcntl.flock(stream, fcntl.LOCK_UN)
        except (OSError, ValueError):
            continue
    return sorted(held)
