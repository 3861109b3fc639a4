"""World scenarios: the downward camera and the AGV, read back from the bag."""
import json

import numpy as np
import pytest

from conftest import qt_run
from qt_bringup.bag_reader import odometry_positions, read_messages, stamps


@pytest.fixture(scope='module')
def vision_detect(tmp_path_factory):
    out = tmp_path_factory.mktemp('vision') / 'run'
    result = qt_run('ch4_vision_detect', '--out', str(out))
    assert result.returncode == 0, result.stderr[-3000:]
    messages = read_messages(out / 'bag', ['/camera/image_raw', '/camera/camera_info',
                                           '/target/odom', '/sim/ground_truth',
                                           '/target/track'])
    messages['run_dir'] = out
    return messages


def test_downward_camera_films_the_agv_chessboard(vision_detect):
    """Given the vehicle hovering at 1.5 m over the AGV, the recorded mono8 frames show the
    chessboard: OpenCV finds its corners in every frame once the vehicle is above 1.2 m."""
    import cv2
    frames, infos = vision_detect['/camera/image_raw'], vision_detect['/camera/camera_info']
    assert len(frames) == len(infos) == 8.0 * 500 // 17 + 1  # 29.4 Hz: every 17th step
    frame = frames[0]
    assert (frame.encoding, frame.width, frame.height, frame.step) == ('mono8', 320, 240, 320)
    assert infos[0].k[0] == pytest.approx(160 / np.tan(np.radians(32)))
    t_truth = stamps(vision_detect['/sim/ground_truth'])
    z = np.array([m.pose.pose.position.z for m in vision_detect['/sim/ground_truth']])
    found = []
    for frame in frames:
        if np.interp(stamps([frame])[0], t_truth, z) > 1.2:
            image = np.frombuffer(frame.data, np.uint8).reshape(frame.height, frame.width)
            found.append(cv2.findChessboardCorners(image, (4, 3))[0])
    assert len(found) > 100 and all(found)


def test_agv_turns_in_place(vision_detect):
    """Given turn_in_place 0.5 rad/s, target/odom stays at the origin and turns at that rate."""
    odometry = vision_detect['/target/odom']
    t, position = odometry_positions(odometry)
    assert np.abs(position).max() < 1e-3
    yaw = np.unwrap([2 * np.arctan2(m.pose.pose.orientation.z, m.pose.pose.orientation.w)
                     for m in odometry])
    assert np.polyfit(t, yaw, 1)[0] == pytest.approx(0.5, rel=0.01)


def test_losing_a_rotor_crashes_and_the_run_records_it(tmp_path):
    """Given hover and then the total loss of M1 (scheduled through --set as YAML), the plain
    linear feedback cannot hold the vehicle: sim/status reports the crash and so does the
    summary, and `qt run` fails."""
    out = tmp_path / 'run'
    result = qt_run('hover', '--out', str(out), '--set', 'plant.duration=6',
                    '--set', 'plant.schedule=[{t: 3.0, kind: rotor_loss, rotor: 1, value: 1.0}]')
    assert result.returncode == 1
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['crashed'] is True and summary['crash_reason']
    statuses = read_messages(out / 'bag', ['/sim/status'])['/sim/status']
    crashed_at = [stamps([m])[0] for m in statuses if m.crashed]
    assert crashed_at and crashed_at[0] > 3.0


def test_tracker_detects_the_turning_agv_and_the_report_plots_it(vision_detect, tmp_path):
    """Given the tracker with the thesis's rule (15 corners within 20 px) at 1.5 m, the AGV is
    detected in at least 95 % of the frames once the vehicle is above 1.4 m, one track per
    frame; `qt report` plots raw against Kalman-filtered centroid and velocity."""
    import subprocess
    import sys
    from conftest import ROOT
    tracks, frames = vision_detect['/target/track'], vision_detect['/camera/image_raw']
    assert stamps(tracks).tolist() == stamps(frames).tolist()
    truth = vision_detect['/sim/ground_truth']
    z = np.interp(stamps(tracks), stamps(truth), [m.pose.pose.position.z for m in truth])
    detected = np.array([m.detected for m in tracks])
    assert detected[z > 1.4].mean() >= 0.95
    report = subprocess.run([sys.executable, '-m', 'qt_bringup.cli', 'report',
                             str(vision_detect['run_dir']), '--out', str(tmp_path / 'report')],
                            capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert report.returncode == 0, report.stderr
    assert (tmp_path / 'report' / 'target_track.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'raw vs Kalman' in (tmp_path / 'report' / 'report.md').read_text()
