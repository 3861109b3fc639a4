"""The registry of control laws the controller node can run: name -> (law class, gains class).

Every law is built as ``Law(vehicle, gains=gains, **extra)``; its gains are a frozen dataclass
whose fields become the node parameters ``<law>.<field>`` (see config/controller.yaml). A
field that is itself a dataclass (ibvs's ``attitude``) keeps its default. ``extra`` is empty
except for ``ibvs``, which also takes ``camera``, a :class:`qt_common.camera.DownwardCamera`
(the controller's ``camera.*`` parameters).
"""
from qt_control.backstepping import LinearBackstepping, LinearBacksteppingGains
from qt_control.backstepping import NonlinearBackstepping, NonlinearBacksteppingGains
from qt_control.finite_time import FiniteTimeGains, FiniteTimeSlidingMode
from qt_control.geometric import GeometricControl, GeometricGains
from qt_control.hyperbolic import HyperbolicGains, HyperbolicSaturation
from qt_control.ibvs import ImageBasedVisualServoing, ImageServoGains
from qt_control.linear_feedback import LinearFeedback, LinearFeedbackGains
from qt_control.nested_saturation import NestedSaturation, NestedSaturationGains
from qt_control.quaternion_backstepping import QuaternionBackstepping
from qt_control.quaternion_backstepping import QuaternionBacksteppingGains

LAWS = {law.name: (law, gains) for law, gains in (
    (LinearFeedback, LinearFeedbackGains),
    (LinearBackstepping, LinearBacksteppingGains),
    (NonlinearBackstepping, NonlinearBacksteppingGains),
    (NestedSaturation, NestedSaturationGains),
    (HyperbolicSaturation, HyperbolicGains),
    (QuaternionBackstepping, QuaternionBacksteppingGains),
    (FiniteTimeSlidingMode, FiniteTimeGains),
    (ImageBasedVisualServoing, ImageServoGains),
    (GeometricControl, GeometricGains),
)}
