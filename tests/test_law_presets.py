"""The gain presets of src/qt_control/config/controller.yaml against the laws' gains dataclasses.

Pure (no ROS graph): the controller node declares every gain as ``<law>.<field>`` with the
dataclass default and the bring-up loads controller.yaml before the scenario's overrides, so
the preset is what runs. These tests keep the two from drifting apart.
"""
import dataclasses
import os

import pytest
import yaml

from qt_common.camera import DownwardCamera
from qt_common.vehicle import load_vehicle
from qt_control.laws import LAWS
from qt_sim.camera import CameraModel, R_BODY_OPTICAL

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PRESET_FILE = os.path.join(ROOT, 'src', 'qt_control', 'config', 'controller.yaml')
VEHICLE = load_vehicle('ardrone2')
CAMERA = CameraModel()


def preset_parameters():
    """The controller's ros__parameters of controller.yaml (the ``/**`` section)."""
    with open(PRESET_FILE, encoding='utf-8') as stream:
        return yaml.safe_load(stream)['/**']['ros__parameters']


def preset_gains(name):
    """The gains dataclass of law ``name`` built from its controller.yaml section.

    Lists become tuples (as declare_gains in the controller node gives them); a nested
    dataclass field (ibvs ``attitude``) keeps its default, as the node does.
    """
    _, gains_class = LAWS[name]
    section = preset_parameters()[name]
    return gains_class(**{key: tuple(value) if isinstance(value, list) else value
                          for key, value in section.items()})


def law_extra(name):
    """Constructor arguments besides the gains: the plant's camera for ibvs."""
    if name != 'ibvs':
        return {}
    return dict(camera=DownwardCamera((CAMERA.fx, CAMERA.fy), (CAMERA.cx, CAMERA.cy),
                                      R_BODY_OPTICAL, CAMERA.offset_body, 0.10))


def parameter_fields(gains_class):
    """The fields that become node parameters (nested dataclasses do not)."""
    defaults = gains_class()
    return {f.name for f in dataclasses.fields(gains_class)
            if not dataclasses.is_dataclass(getattr(defaults, f.name))}


def test_every_section_of_the_preset_file_is_a_registered_law():
    """Every mapping in the controller's parameters is the gains section of a registered law,
    and every registered law has one."""
    sections = {key for key, value in preset_parameters().items() if isinstance(value, dict)}
    assert sections == set(LAWS)


@pytest.mark.parametrize('name', sorted(LAWS))
def test_every_preset_key_is_a_field_of_the_gains_dataclass(name):
    """Given the law's section of controller.yaml, its keys are exactly the parameter fields of
    the law's gains dataclass (none unknown, none missing), and each value has the parameter
    type the node declares (floats as floats, so that ROS does not refuse an integer)."""
    _, gains_class = LAWS[name]
    section = preset_parameters()[name]
    assert set(section) == parameter_fields(gains_class)
    defaults = gains_class()
    for key, value in section.items():
        default = getattr(defaults, key)
        if isinstance(default, tuple):
            assert isinstance(value, list) and len(value) == len(default), key
            assert all(type(v) is float for v in value), (key, value)
        else:
            assert type(value) is type(default), (key, value)


@pytest.mark.parametrize('name', sorted(LAWS))
def test_the_preset_equals_the_dataclass_defaults(name):
    """The preset is the dataclass default, field by field (exactly)."""
    _, gains_class = LAWS[name]
    assert preset_gains(name) == gains_class()


@pytest.mark.parametrize('name', sorted(LAWS))
def test_every_law_builds_from_its_preset(name):
    """Given the preset gains, the law's constructor runs its bound checks and accepts them."""
    law_class, _ = LAWS[name]
    gains = preset_gains(name)
    gains.check()
    law = law_class(VEHICLE, gains=gains, **law_extra(name))
    assert law.name == name
