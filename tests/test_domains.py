"""ROS domain claims (qt_bringup.domains): one run, one domain."""
import subprocess
import sys

import pytest

from qt_bringup.domains import DOMAINS, DomainClaim, DomainError


def test_claims_are_distinct_released_and_survive_no_process(tmp_path):
    """Given a lock directory, two claims get two ids; a closed claim's id is free again; a
    claim held by a process that was killed is free as soon as it is gone."""
    first, second = DomainClaim({}, tmp_path), DomainClaim({}, tmp_path)
    assert first.claimed and second.claimed and first.id != second.id
    assert {first.id, second.id} == {DOMAINS[0], DOMAINS[1]}
    first.close()
    with DomainClaim({}, tmp_path) as third:
        assert third.id == DOMAINS[0]
    second.close()
    holder = subprocess.Popen([sys.executable, '-c', f'''
import sys, time
from qt_bringup.domains import DomainClaim
claim = DomainClaim({{}}, {str(tmp_path)!r})
print(claim.id, flush=True)
time.sleep(60)'''], stdout=subprocess.PIPE, text=True)
    held = int(holder.stdout.readline())
    with DomainClaim({}, tmp_path) as other:
        assert other.id != held
    holder.kill()
    holder.wait()
    with DomainClaim({}, tmp_path) as again:
        assert again.id == held


def test_the_users_domain_wins_and_a_bad_one_is_refused(tmp_path):
    """ROS_DOMAIN_ID set by the user is used as it is (nothing claimed); one that is not an
    integer in 0..232 is refused, naming what is accepted."""
    claim = DomainClaim({'ROS_DOMAIN_ID': '7'}, tmp_path)
    assert claim.id == 7 and not claim.claimed
    assert not list(tmp_path.iterdir())
    for bad in ('x', '-1', '233'):
        with pytest.raises(DomainError, match=r'integer in 0\.\.232'):
            DomainClaim({'ROS_DOMAIN_ID': bad}, tmp_path)
