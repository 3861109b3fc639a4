"""The ``tracker`` node: tracks the AGV in ``camera/image_raw`` and publishes ``target/track``.

Every image gives exactly one ``qt_msgs/TargetTrack`` stamped with the image's stamp and
frame_id, in arrival order (``lockstep`` only selects the QoS: there is nothing to wait for).
The work is :class:`qt_vision.tracker.TargetTracker`; this node decodes the image with
:func:`qt_vision.tracker.decode_image` and copies :meth:`Track.message_fields`.

Bad input never kills the node: an unsupported encoding, a wrong size or step, a truncated
or corrupt buffer give ``detected = false`` with ``reason = 'bad_image: <why>'`` (the filter
still predicts to the image's stamp), logged throttled; the next good image is tracked again.

No NaN is published. Where the tracker has no value, the message carries:
- ``u, v, u_rate, v_rate`` = 0 when the Kalman filter has no estimate (before the first
  detection, after ``tracker.lost_timeout_s`` without one); while it merely predicts
  through missed frames they are the (finite) prediction, with ``detected = false``.
- ``raw_u, raw_v`` = 0 when the frame gave no corners.
- ``covariance`` all 0 except ``covariance[0] = -1`` when the filter has no estimate (the
  sensor_msgs convention for "no estimate"); a real covariance always has covariance[0] > 0.
So ``detected`` decides whether (u, v) is a measurement of the target, and
``covariance[0] > 0`` whether (u, v, u_rate, v_rate) is an estimate at all.

``camera/camera_info`` is optional: the latest one is kept and an image whose size differs
from it is logged (throttled), tracked anyway (the tracker works in the image's pixels).

Parameters (read at start): ``preset`` ('thesis' = THESIS, 'recommended_320x240' =
RECOMMENDED_320x240) gives the defaults of the ``tracker.<field>`` parameters, one per field
of :class:`TrackerParams`, each overriding the preset.
"""
import dataclasses
import math

from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image

from qt_common import qos, wire
from qt_common.conventions import stamp_to_ns
from qt_common.node_main import main_for
from qt_common.params import ParameterError, declare
from qt_msgs.msg import TargetTrack
from qt_vision.tracker import (RECOMMENDED_320x240, REASON_BAD_IMAGE, REASON_NO_IMAGE, THESIS,
                               TargetTracker, TrackerParams, decode_image)

PRESETS = {'thesis': THESIS, 'recommended_320x240': RECOMMENDED_320x240}

# tracker.<field>: description, unit, low, high (TrackerParams checks the finer rules).
FIELDS = {
    'max_corners': ('Shi-Tomasi corners at most', 'corners', 1, 10000),
    'quality_level': ('Shi-Tomasi quality relative to the strongest corner', '', 1e-6, 0.999),
    'min_corner_strength': ('absolute floor on the corner minimum eigenvalue (OpenCV units)',
                            '', 0.0, 10.0),
    'min_distance_px': ('least distance between detected corners', 'px', 0.0, 1000.0),
    'block_size': ('Shi-Tomasi block size (odd)', 'px', 3, 31),
    'subpix_window_px': ('cornerSubPix half window (0 disables)', 'px', 0, 50),
    'lk_window_px': ('Lucas-Kanade window (odd)', 'px', 3, 201),
    'lk_levels': ('Lucas-Kanade pyramid levels above the image', 'levels', 0, 10),
    'lk_iterations': ('Lucas-Kanade iterations at most', 'iterations', 1, 1000),
    'lk_epsilon': ('Lucas-Kanade convergence threshold', 'px', 1e-6, 10.0),
    'fb_max_px': ('forward-backward error limit (0 disables the check)', 'px', 0.0, 100.0),
    'detection_radius_px': ('detection rule: corners counted within this of the centroid',
                            'px', 1.0, 10000.0),
    'min_corners': ('detection rule: this many corners within detection_radius_px',
                    'corners', 1, 10000),
    'cluster_radius_px': ('mean-shift window, above the apparent target radius', 'px',
                          1.0, 10000.0),
    'outlier_k': ('outlier gate in median distances', '', 0.1, 100.0),
    'redetect_fraction': ('re-detect below this fraction of the corners at detection', '',
                          0.0, 1.0),
    'redetect_period_s': ('re-detect at least this often (0 disables)', 's', 0.0, 3600.0),
    'max_gap_s': ('longest gap to the previous frame that is still tracked', 's',
                  1e-3, 3600.0),
    'border_px': ('corners this close to the edge make every frame re-detect', 'px',
                  0.0, 1000.0),
    'min_contrast_dn': ('an image spanning fewer gray levels is blank', 'DN', 0.0, 255.0),
    'q': ('Kalman white-noise acceleration spectral density per axis', 'px^2/s^3',
          1e-6, 1e12),
    'r': ('Kalman centroid measurement variance per axis', 'px^2', 1e-9, 1e6),
    'initial_rate_std': ('Kalman initial rate standard deviation', 'px/s', 1e-6, 1e6),
    'lost_timeout_s': ('the filter forgets the target after this long undetected', 's',
                       1e-3, 3600.0),
    'reset_gate': ('squared Mahalanobis innovation that restarts the filter', '',
                   1e-3, 1e9),
}


def tracker_params(node, preset):
    """TrackerParams from ``preset`` overridden by the ``tracker.<field>`` parameters."""
    values = {}
    for field in dataclasses.fields(TrackerParams):
        default = getattr(preset, field.name)
        description, unit, low, high = FIELDS[field.name]
        if isinstance(default, float):
            low, high = float(low), float(high)
        values[field.name] = declare(node, f'tracker.{field.name}', default,
                                     f'tracker {description}', unit, low, high)
    try:
        return TrackerParams(**values)
    except ValueError as error:
        raise ParameterError(f'{node.get_name()}: tracker parameters refused: {error}')


def finite(value):
    return value if math.isfinite(value) else 0.0


def fill_track_message(msg, header, fields):
    """Fill a TargetTrack ``msg`` with ``header`` and :meth:`Track.message_fields`, NaN
    replaced (module docstring); return it."""
    msg.header = header
    msg.detected = fields['detected']
    msg.feature_count = fields['feature_count']
    for name in ('u', 'v', 'u_rate', 'v_rate', 'raw_u', 'raw_v'):
        setattr(msg, name, finite(fields[name]))
    covariance = fields['covariance']
    if all(math.isfinite(c) for c in covariance):
        msg.covariance = covariance
    else:
        msg.covariance = [-1.0] + [0.0] * 15
    msg.reason = fields['reason']
    return msg


class Tracker(Node):
    """Thin shell around :class:`TargetTracker`: Image in, TargetTrack out, one per image."""

    def __init__(self):
        super().__init__('tracker')
        preset = declare(self, 'preset', 'thesis', 'defaults of the tracker.* parameters',
                         choices=tuple(PRESETS))
        lockstep = declare(self, 'lockstep', True,
                           'images on the reliable lockstep QoS (else best-effort sensor QoS)')
        self.params = tracker_params(self, PRESETS[preset])
        self.tracker = TargetTracker(self.params)
        self.camera_info = None
        self.frames = self.bad_frames = self.detected_frames = 0
        self.was_detected = False
        image_qos = qos.LOCKSTEP if lockstep else qos.SENSOR
        self.publisher = wire.Publisher(self, TargetTrack, 'target/track', qos.LIVELY)
        self.create_subscription(Image, 'camera/image_raw', self.on_image, image_qos)
        self.create_subscription(CameraInfo, 'camera/camera_info', self.on_camera_info,
                                 image_qos)
        self.get_logger().info(
            f'preset {preset}: detected when {self.params.min_corners} corners lie within '
            f'{self.params.detection_radius_px:g} px, {"lockstep" if lockstep else "real time"}')

    def on_camera_info(self, msg):
        self.camera_info = msg

    def on_image(self, msg):
        self.publisher.publish(self.track(msg))

    def track(self, msg):
        """The TargetTrack of one image (never raises on bad image content)."""
        self.frames += 1
        stamp_s = stamp_to_ns(msg.header.stamp) / 1e9
        problem = None
        try:
            gray = decode_image(msg.encoding, msg.height, msg.width, msg.step, msg.data)
        except (ValueError, TypeError) as error:
            gray, problem = None, f'{REASON_BAD_IMAGE}: {error}'
        info = self.camera_info
        if gray is not None and info is not None and (info.width, info.height) != (
                msg.width, msg.height):
            self.get_logger().warn(f'image {msg.width} x {msg.height} px but camera_info says '
                                   f'{info.width} x {info.height} px', throttle_duration_sec=5.0)
        track = self.tracker.update(gray, stamp_s)   # None: the filter predicts only
        if problem is not None and track.reason_code == REASON_NO_IMAGE:
            track = dataclasses.replace(track, reason=problem)
        if problem is not None:
            self.bad_frames += 1
            self.get_logger().error(f'image at {stamp_s:.3f} s refused: {track.reason} '
                                    f'({self.bad_frames} bad of {self.frames} images)',
                                    throttle_duration_sec=1.0)
        if track.detected:
            self.detected_frames += 1
        if track.detected != self.was_detected:
            what = 'found' if track.detected else f'lost ({track.reason})'
            self.get_logger().info(f'target {what} at {stamp_s:.3f} s',
                                   throttle_duration_sec=1.0)
            self.was_detected = track.detected
        return fill_track_message(self.publisher.new(), msg.header, track.message_fields())


main = main_for(Tracker)
