"""The headline run, pursuit_demo: camera-only pursuit of the ground robot through a gust, a
30 % rotor fault and a push, with the UDE, the fault observer and the thesis's QP.

Flown once as the file is (36 s simulated) and read back from the bag. The opt-in test flies
it again with ``allocator.mode=clip`` up to 29 s (past the push at 25 s), which must track
worse (`./qt test --opt-in -m opt_in tests/test_pursuit_demo.py`).
"""
import base64
from html.parser import HTMLParser
import json

import numpy as np
import pytest

from conftest import qt_run
from qt_bringup.bag_reader import odometry_positions, read_messages, stamps

TOPICS = ['/target/track', '/target/odom', '/sim/ground_truth', '/motors/command',
          '/observer/rotor_faults', '/reference']
FAULT, PUSH = 14.0, 25.0   # [s] the scenario's rotor_loss and push
CLIP_END = PUSH + 4.0      # [s] the clip flight's duration


def fly(root, mode, *extra):
    """(CompletedProcess, summary, decoded messages) of pursuit_demo flown with ``extra``."""
    out = root / mode
    result = qt_run('pursuit_demo', '--out', str(out), *extra)
    summary = json.loads((out / 'summary.json').read_text())
    return result, summary, read_messages(out / 'bag', TOPICS)


@pytest.fixture(scope='module')
def flights(tmp_path_factory):
    return {'thesis_qp': fly(tmp_path_factory.mktemp('pursuit'), 'thesis_qp')}


@pytest.fixture(scope='module')
def clipped(tmp_path_factory):
    return fly(tmp_path_factory.mktemp('pursuit_clip'), 'clip', '--set', 'allocator.mode=clip',
               '--set', f'plant.duration={CLIP_END}')


def horizontal_distance(messages):
    """(t [s], horizontal distance [m] from the vehicle's true position to the AGV's)."""
    t, vehicle = odometry_positions(messages['/sim/ground_truth'])
    t_agv, agv = odometry_positions(messages['/target/odom'])
    return t, np.hypot(*(vehicle[:, i] - np.interp(t, t_agv, agv[:, i]) for i in (0, 1)))


def acquisition(messages):
    tracks = messages['/target/track']
    detected = np.array([m.detected for m in tracks])
    return stamps(tracks)[np.argmax(detected)], detected


def test_it_passes_its_criteria_as_recorded(flights):
    result, summary, _ = flights['thesis_qp']
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert summary['outcome'] == 'passed' and summary['problems'] == []
    assert {c['name'] for c in summary['criteria']} == {
        'no_crash', 'target_detected', 'target_distance', 'fault_named', 'motors_saturated'}


def test_only_the_plant_and_the_recorder_see_the_robot_and_the_true_state(flights):
    """The pursuit runs on the camera: target/odom and sim/ground_truth have no reader but the
    recorder; the replanner reads the tracker's target/track and the controller the replanner's
    reference."""
    graph = flights['thesis_qp'][1]['graph']
    for topic in ('/target/odom', '/sim/ground_truth'):
        assert graph[topic] == {'publishers': ['plant'], 'subscribers': ['recorder']}
    assert graph['/target/track']['publishers'] == ['tracker']
    assert set(graph['/target/track']['subscribers']) == {'recorder', 'replanner'}
    assert graph['/reference']['publishers'] == ['replanner']
    assert 'controller' in graph['/reference']['subscribers']
    assert 'tracker' in graph['/camera/image_raw']['subscribers']


def test_the_robot_starts_out_of_view_and_stays_in_view_once_acquired(flights):
    """From the bag, not the criteria's code: nothing is detected in the first second (on the
    ground, the robot 1.5 m away), then at least 95 % of the frames after acquisition."""
    _, _, messages = flights['thesis_qp']
    acquired, detected = acquisition(messages)
    t = stamps(messages['/target/track'])
    assert 1.0 < acquired < 4.0
    assert detected[t >= acquired].mean() >= 0.95


def test_the_vehicle_stays_over_the_robot_through_the_gust_the_fault_and_the_push(flights):
    _, _, messages = flights['thesis_qp']
    acquired, _ = acquisition(messages)
    t, gap = horizontal_distance(messages)
    assert np.sqrt(np.mean(gap[t >= acquired] ** 2)) <= 0.15
    after_fault = gap[(t >= FAULT) & (t < FAULT + 5.0)]
    assert np.sqrt(np.mean(after_fault ** 2)) <= 0.25
    _, agv = odometry_positions(messages['/target/odom'])
    laps = np.sum(np.abs(np.diff(np.unwrap(np.arctan2(agv[:, 1], agv[:, 0]))))) / (2 * np.pi)
    assert laps >= 2.0


def test_the_fault_is_named_and_the_qp_meets_the_motor_bounds(flights):
    _, _, messages = flights['thesis_qp']
    faults = messages['/observer/rotor_faults']
    named = stamps(faults)[[m.faulty_rotor == 1 for m in faults]]
    assert named.size and FAULT <= named[0] <= FAULT + 0.5
    commands = messages['/motors/command']
    saturated = np.array([any(m.saturated) for m in commands])
    assert saturated.any()  # the disturbances ask for more than the motors give ...
    throttle = np.array([m.command for m in commands])
    assert throttle.min() >= 0.0 and throttle.max() <= 1.0  # ... and the QP keeps them in


@pytest.mark.opt_in
def test_clipping_the_motor_commands_instead_of_the_qp_tracks_worse(flights, clipped):
    """Same file, allocator.mode=clip: from the fault to 29 s the vehicle strays further from
    the robot (measured: 0.111 m RMS after acquisition with the QP, 0.315 m clipped)."""
    qp, clip = flights['thesis_qp'][2], clipped[2]
    clip_summary = clipped[1]

    def rms_from_fault(messages):
        t, gap = horizontal_distance(messages)
        window = gap[(t >= FAULT) & (t < CLIP_END)]
        return float(np.sqrt(np.mean(window ** 2)))
    assert clip_summary['crashed'] or rms_from_fault(clip) > 2 * rms_from_fault(qp)
    assert rms_from_fault(clip) > rms_from_fault(qp)


def test_the_report_page_holds_every_figure_and_needs_no_network(flights, tmp_path):
    """`qt report` on the flight: report.html embeds each figure a reader needs as a PNG data
    URI, the criteria's verdicts and the indices, and refers to nothing outside itself."""
    from qt_bringup.report import write_report
    result, summary, _ = flights['thesis_qp']
    run_dir = result.args[result.args.index('--out') + 1]
    _, page = write_report([run_dir], str(tmp_path / 'report'))

    class Page(HTMLParser):
        def __init__(self):
            super().__init__()
            self.images, self.links, self.text = [], [], []

        def handle_starttag(self, tag, attrs):
            attrs = dict(attrs)
            if tag == 'img':
                self.images.append(attrs)
            for name in ('href', 'src'):
                if name in attrs and tag != 'img':
                    self.links.append(attrs[name])
            if tag in ('script', 'link', 'iframe'):
                self.links.append(tag)

        def handle_data(self, data):
            self.text.append(data)
    parsed = Page()
    parsed.feed(open(page, encoding='utf-8').read())
    assert parsed.links == []
    captions = [image['alt'] for image in parsed.images]
    for needed in ('3-D path', 'downward camera', 'distance from the vehicle to the target',
                   "observer's estimates", 'motor commands', 'Position vs reference',
                   'Target in the image'):
        assert any(needed in caption for caption in captions), (needed, captions)
    for image in parsed.images:
        prefix = 'data:image/png;base64,'
        assert image['src'].startswith(prefix)
        assert base64.b64decode(image['src'][len(prefix):])[:8] == b'\x89PNG\r\n\x1a\n'
    text = ' '.join(parsed.text)
    for criterion in summary['criteria']:
        assert criterion['detail'] in text
    assert 'Performance indices' in text and 'x RMSE' in text
