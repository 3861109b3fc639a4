"""Performance indices (qt_bringup.metrics) on signals with closed forms, and `qt report`."""
import math
import os
from types import SimpleNamespace

import numpy as np
import pytest

from qt_bringup import metrics as qm

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIXTURE = os.path.join(ROOT, 'bags', 'fixtures', 'hover_short')
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize('e', [0.3, -0.7])
@pytest.mark.parametrize('t0', [0.0, 12.5])
def test_constant_error_closed_forms(e, t0):
    T = 4.0
    t = t0 + np.linspace(0.0, T, 401)
    err = np.full_like(t, e)
    assert qm.iae(t, err) == pytest.approx(abs(e) * T)
    assert qm.ise(t, err) == pytest.approx(e * e * T)
    # Time-weighted from the start of the window: independent of t0.
    assert qm.itae(t, err) == pytest.approx(abs(e) * T ** 2 / 2)
    assert qm.itse(t, err) == pytest.approx(e * e * T ** 2 / 2)
    assert qm.rmse(err) == pytest.approx(abs(e))


def test_non_uniform_sampling_is_trapezoidal():
    t = np.array([0.0, 0.1, 0.5, 2.0])
    err = 2.0 * t  # linear: the trapezoidal rule is exact
    assert qm.iae(t, err) == pytest.approx(4.0)  # int_0^2 2t = 4
    assert qm.ise(t, np.ones(4)) == pytest.approx(2.0)


def test_ramp_and_sine():
    t = np.linspace(0.0, 2 * math.pi, 20001)
    s = np.sin(t)
    assert qm.iae(t, s) == pytest.approx(4.0, rel=1e-6)
    assert qm.ise(t, s) == pytest.approx(math.pi, rel=1e-6)
    assert qm.rmse(s) == pytest.approx(math.sqrt(0.5), rel=1e-3)
    # int_0^T tau * |e| with e = tau: T^3 / 3
    ramp_t = np.linspace(0.0, 3.0, 3001)
    assert qm.itae(ramp_t, ramp_t) == pytest.approx(9.0, rel=1e-5)
    assert qm.itse(ramp_t, ramp_t) == pytest.approx(81.0 / 4, rel=1e-5)


def test_per_column_and_rmse():
    t = np.linspace(0.0, 1.0, 11)
    err = np.column_stack([np.full(11, 1.0), np.full(11, -2.0)])
    np.testing.assert_allclose(qm.iae(t, err), [1.0, 2.0])
    np.testing.assert_allclose(qm.itse(t, err), [0.5, 2.0])
    np.testing.assert_allclose(qm.rmse(np.array([[3.0, 1.0], [-4.0, 1.0]])),
                               [math.sqrt(12.5), 1.0])


def test_total_variation():
    assert qm.total_variation([1.0, 3.0, 2.0, 2.0, -1.0]) == pytest.approx(2 + 1 + 0 + 3)
    u = np.array([[0.0, 1.0], [1.0, 1.0], [0.0, 1.0]])
    np.testing.assert_allclose(qm.total_variation(u), [2.0, 0.0])
    assert qm.total_variation([5.0]) == 0.0
    # Oscillation +-a for n steps: TV = 2a (n - 1)
    assert qm.total_variation(0.5 * (-1.0) ** np.arange(10)) == pytest.approx(9.0)


def test_degenerate_inputs():
    assert qm.iae([0.0], [1.0]) == 0.0
    assert math.isnan(qm.rmse(np.array([])))
    with pytest.raises(ValueError):
        qm.iae([0.0, 1.0], [1.0])
    with pytest.raises(ValueError):
        qm.iae([1.0, 0.0], [1.0, 1.0])


def _stamp(t):
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(
        sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))))


def _effort(t, thrust, tz):
    m = _stamp(t)
    m.thrust, m.torque = thrust, SimpleNamespace(x=0.0, y=0.0, z=tz)
    return m


def _odom(t, x, yaw):
    m = _stamp(t)
    m.pose = SimpleNamespace(pose=SimpleNamespace(
        position=SimpleNamespace(x=x, y=0.0, z=1.0),
        orientation=SimpleNamespace(w=math.cos(yaw / 2), x=0.0, y=0.0, z=math.sin(yaw / 2))))
    return m


def _setpoint(t, x, yaw):
    m = _stamp(t)
    m.position, m.yaw = SimpleNamespace(x=x, y=0.0, z=1.0), yaw
    return m


def test_metrics_from_messages_window_yaw_wrap_and_compensation():
    ts = np.arange(0, 21) * 0.1  # 0 .. 2 s
    messages = {
        # x error 0.5 m throughout; yaw 179 deg against -179 deg: error 2 deg after wrapping.
        '/odom': [_odom(t, 1.5, math.radians(179)) for t in ts],
        '/reference': [_setpoint(0.0, 1.0, math.radians(-179))],
        '/control/nominal': [_effort(t, 1.0 + (k % 2), 0.0) for k, t in enumerate(ts)],
        '/control/compensation': [_effort(1.0, 0.5, 0.1)],
    }
    m = qm.metrics_from_messages(messages, after=1.0)
    assert m['state_topic'] == '/odom'
    assert m['window'] == pytest.approx([1.0, 2.0])
    assert m['axes']['x']['iae'] == pytest.approx(0.5)
    assert m['axes']['x']['itae'] == pytest.approx(0.25)
    assert m['axes']['z']['iae'] == pytest.approx(0.0)
    assert m['axes']['yaw']['rmse'] == pytest.approx(math.radians(2), rel=1e-6)
    assert m['tv']['nominal']['thrust'] == pytest.approx(10.0)  # 11 samples, alternating by 1
    assert m['tv']['compensation']['thrust'] == 0.0
    # total = nominal + compensation in force (from t = 1 s): thrust TV unchanged in the window,
    # torque z steps from 0 to 0.1 at t = 1 s, which is the window's first sample.
    assert m['tv']['total']['thrust'] == pytest.approx(10.0)
    assert m['tv']['total']['torque_z'] == pytest.approx(0.0)
    full = qm.metrics_from_messages(messages)
    assert full['tv']['total']['torque_z'] == pytest.approx(0.1)


def test_run_metrics_on_fixture_bag():
    m = qm.run_metrics(os.path.join(FIXTURE, 'bag'))
    assert m['state_topic'] == '/sim/ground_truth'  # the true state, preferred to odom
    for axis in qm.AXES:
        for index in qm.INDICES:
            assert math.isfinite(m['axes'][axis][index])
    # The fixture takes off towards z = 1 m from the ground: the z error dominates.
    assert m['axes']['z']['iae'] > 0.1 > m['axes']['x']['iae']
    assert set(m['tv']) == {'nominal'}
    assert m['tv']['nominal']['thrust'] > 0.0


def test_report_on_fixture_bag(tmp_path):
    from qt_bringup.cli import main
    from qt_bringup.report import write_report
    out = tmp_path / 'report'
    path, page = write_report([FIXTURE, os.path.join(FIXTURE, 'bag')], str(out))
    text = open(path, encoding='utf-8').read()
    assert '| run | scenario | law | mode |' in text
    assert 'z IAE' in text and 'x ITSE' in text and 'TV u1 thrust' in text
    table_rows = [line for line in text.splitlines()
                  if line.startswith('| hover_short') and '/sim/ground_truth' in line]
    assert len(table_rows) == 2  # one row per bag
    assert 'linear_feedback' in table_rows[0] and 'clip' in table_rows[0]
    for name in ('position', 'attitude', 'inputs'):
        png = out / f'{name}.png'
        assert f'({name}.png)' in text
        with open(png, 'rb') as stream:
            assert stream.read(8) == PNG_SIGNATURE
        assert png.stat().st_size > 10_000

    page = open(page, encoding='utf-8').read()  # the same figures, embedded in one page
    assert page.count('src="data:image/png;base64,') >= 6 and 'http' not in page

    cli_out = tmp_path / 'cli'
    assert main(['report', os.path.join(FIXTURE, 'bag'), '--out', str(cli_out)]) == 0
    assert (cli_out / 'report.md').is_file()
    assert main(['report', str(tmp_path / 'nothing-here')]) == 2


def test_report_default_out_is_next_to_the_first_run(tmp_path, capsys):
    import shutil
    from qt_bringup.cli import main
    run = tmp_path / 'hover-run'
    shutil.copytree(FIXTURE, run)
    (run / 'summary.json').write_text('{"scenario": "hover", "outcome": "passed"}')
    assert main(['report', str(run / 'bag')]) == 0
    report = tmp_path / 'report' / 'report.md'
    assert capsys.readouterr().out.split() == [str(report), str(report.with_suffix('.html'))]
    assert '| hover | hover | linear_feedback | clip |' in report.read_text()
