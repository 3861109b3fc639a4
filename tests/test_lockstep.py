"""Stamped-input synchronization: step k is computed from the inputs of step k only."""
from types import SimpleNamespace

from qt_common.conventions import ns_to_stamp
from qt_common.lockstep import LockstepSync, StampedInput, step_period_ns

STEP = step_period_ns(500.0)


def message(step, value=None):
    header = SimpleNamespace(stamp=ns_to_stamp(step * STEP, SimpleNamespace(sec=0, nanosec=0)))
    return SimpleNamespace(header=header, value=value)


def test_step_waits_for_the_input_of_the_same_stamp():
    """Given odom of step 3 and a reference of step 2 only, nothing is computed; once the
    reference of step 3 arrives, step 3 is computed with it."""
    sync = LockstepSync(STEP, {'reference': StampedInput(1)})
    sync.push('reference', message(2, 'old'))
    sync.push_trigger(message(3))
    assert sync.next_step() is None
    assert sync.missing() == ['reference']
    sync.push('reference', message(3, 'new'))
    stamp, _, inputs = sync.next_step()
    assert stamp == 3 * STEP and inputs['reference'].value == 'new'


def test_periodic_input_uses_the_last_multiple_in_between():
    """Given a reference every 5 steps, step 7 uses the one of step 5 without waiting."""
    sync = LockstepSync(STEP, {'reference': StampedInput(5)})
    sync.push('reference', message(5, 'five'))
    sync.push('reference', message(10, 'ten'))  # arrived early: must not be used at step 7
    sync.push_trigger(message(7))
    assert sync.next_step()[2]['reference'].value == 'five'


def test_real_time_mode_takes_the_latest():
    sync = LockstepSync(STEP, {'reference': StampedInput(1)}, lockstep=False)
    sync.push('reference', message(9, 'latest'))
    sync.push_trigger(message(3))
    assert sync.next_step()[2]['reference'].value == 'latest'


def test_forcing_goes_on_without_the_missing_input():
    sync = LockstepSync(STEP, {'reference': StampedInput(1)})
    sync.push_trigger(message(0))
    assert sync.next_step(force=True)[2]['reference'] is None


def test_lagged_input_is_the_one_of_the_previous_step():
    """Given an input with lag 1 (the command applied until t_k), step 5 waits for the one
    stamped at step 4 and uses it even when the one of step 5 is already there; step 0 waits
    for nothing."""
    sync = LockstepSync(STEP, {'command': StampedInput(1, lag=1)})
    sync.push_trigger(message(0))
    assert sync.next_step()[2]['command'] is None
    sync.push('command', message(5, 'too new'))
    sync.push_trigger(message(5))
    assert sync.next_step() is None and sync.missing() == ['command']
    sync.push('command', message(4, 'applied'))
    assert sync.next_step()[2]['command'].value == 'applied'


def liveliness(alive_count):
    """The field of rclpy's QoSLivelinessChangedInfo that LostPublishers reads."""
    return SimpleNamespace(alive_count=alive_count)


def test_a_lost_publisher_is_dead_only_once_it_stayed_lost(monkeypatch):
    """Given a publisher seen alive, reported lost, alive again (a starved process) and lost
    again, then it is confirmed dead only `confirm` s after the last report, the recovery is
    counted, and the log text says both; a publisher never seen alive is never confirmed."""
    from qt_common import lockstep
    now = [100.0]
    monkeypatch.setattr(lockstep.time, 'monotonic', lambda: now[0])
    lost = lockstep.LostPublishers(confirm=1.0)
    lost.update('never', liveliness(0))
    lost.update('observer', liveliness(1))
    lost.update('observer', liveliness(0))
    now[0] += 0.6
    lost.update('observer', liveliness(1))
    assert lost.lost_for('observer') is None and not lost.confirmed('observer')
    lost.update('observer', liveliness(0))
    now[0] += 0.9
    assert not lost.confirmed('observer')
    now[0] += 0.2
    assert lost.confirmed('observer') and not lost.confirmed('never')
    assert lost.describe('observer') == 'liveliness: reported lost 1.10 s ago, 1 recoveries before'
    assert lost.describe('never') == 'liveliness: not reported itself, 0 recoveries before'
