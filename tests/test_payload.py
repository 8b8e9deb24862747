"""A robot from example-robot-data mounted on the platform as a payload."""

import xml.etree.ElementTree as ET
from importlib.metadata import distribution

import numpy as np
import pytest

from stewart_apc.dynamics import make_model
from stewart_apc.errors import InputError
from stewart_apc.model.kinematics import leg_geometry
from stewart_apc.model.payload import mount_payload

ROBOTS = distribution("example-robot-data").locate_file(
    "cmeel.prefix/share/example-robot-data/robots"
)
PANDA = ROBOTS / "panda_description/urdf/panda.urdf"


def urdf_mass(path):
    """Sum of the <mass> of every link, read from the XML without Pinocchio."""
    root = ET.parse(path).getroot()
    return sum(float(m.get("value")) for m in root.iter("mass"))


def test_mounted_payload_adds_its_weight_to_what_the_legs_carry(upper):
    loaded = mount_payload(upper, PANDA, placement=(0, 0, 20, 0, 0, 90))
    m = urdf_mass(PANDA)
    assert loaded.platform_mass == pytest.approx(upper.platform_mass + m, rel=1e-9)
    light = [p.with_massless_legs() for p in (upper, loaded)]
    geo = leg_geometry(upper, upper.home)
    J = geo.jacobian[0, :6]
    f = [make_model("static", p).affine(p.home).leg_forces([0.0])[0] for p in light]
    support = J.T @ (f[1] - f[0])  # the extra wrench the legs supply, about o
    assert support[2] == pytest.approx(m * 9.81, rel=1e-9)
    # Its moment is the payload's weight about o at its centre of mass.
    c = loaded.platform_com * loaded.platform_mass - upper.platform_com * upper.platform_mass
    np.testing.assert_allclose(support[3:], np.cross(c / m, [0, 0, m * 9.81]), atol=1e-9)


def test_payload_inertia_enters_the_rigid_model(upper):
    loaded = mount_payload(upper, PANDA)
    accel = np.array([0, 0, 0, 0, 0, 2.0])  # spin about z: only inertia answers
    zero = np.zeros(6)
    f0 = make_model("rigid", upper).affine(upper.home, zero, accel, zero).a
    f1 = make_model("rigid", loaded).affine(loaded.home, zero, accel, zero).a
    static = [make_model("static", p).affine(p.home).a for p in (upper, loaded)]
    extra = (f1 - static[1]) - (f0 - static[0])
    assert np.abs(extra).max() > 1.0  # the arm's inertia about z is not negligible


def test_bad_payload_input(upper, tmp_path):
    with pytest.raises(InputError, match="no such URDF"):
        mount_payload(upper, tmp_path / "missing.urdf")
    with pytest.raises(InputError, match="placement"):
        mount_payload(upper, PANDA, placement=(0, 0, 0))
