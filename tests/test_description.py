import copy
import tomllib

import numpy as np
import pytest

from stewart_apc.description import URDF_DIR, available_presets, load_platform, platform_from_dict
from stewart_apc.errors import InputError


@pytest.fixture
def table():
    return tomllib.loads((URDF_DIR / "paper-upper.toml").read_text())


def test_presets_carry_tables_1_and_2_in_si(upper, inner):
    assert upper.base_joints[1] == pytest.approx([0.341, -0.1431, 0.0])
    assert upper.platform_joints[2] == pytest.approx([0.030, -0.2093, 0.0])
    assert upper.redundant_base_joints[0] == pytest.approx([0, 0, 1.5731])
    assert inner.redundant_base_joints[0] == pytest.approx([0, 0, -0.5917])
    assert inner.redundant_platform_joints[0] == pytest.approx([0, 0, -0.1365])
    assert upper.home == pytest.approx([0, 0, 0.4907, 0, 0, 0])
    assert upper.limits.threshold == 70.0 and upper.limits.resolution == 2.0
    assert set(available_presets()) >= {"paper-upper", "paper-inner"}


def test_toml_round_trip_is_lossless(upper):
    again = platform_from_dict(upper.to_toml_dict())
    for name in ("base_joints", "platform_joints", "home", "platform_inertia", "gravity"):
        np.testing.assert_allclose(getattr(again, name), getattr(upper, name), atol=1e-12)
    assert again.limits == upper.limits and again.stroke == pytest.approx(upper.stroke)


@pytest.mark.parametrize(
    ("edit", "field", "reason"),
    [
        (lambda t: t["geometry"].pop("home_pose"), "geometry.home_pose", "missing"),
        (lambda t: t["legs"].update(colour="red"), "legs.colour", "unknown key"),
        (
            lambda t: t["geometry"].update(base_joints_mm=[[0, 0, 0]] * 5),
            "base_joints_mm",
            "wrong shape",
        ),
        (lambda t: t["platform"].update(mass_kg=float("nan")), "platform.mass_kg", "finite"),
        (lambda t: t["legs"].update(piston_mass_kg=-2.0), "legs.piston_mass_kg", "negative"),
        (
            lambda t: t["geometry"]["base_joints_mm"].__setitem__(1, [46.6, 366.8, 0.0]),
            "geometry.base_joints_mm[0]",
            "coincides",
        ),
        (lambda t: t["limits"].update(threshold_N=5000.0), "limits.threshold_N", "empty"),
        (lambda t: t["limits"].update(redundant_min_N=5000.0), "limits.redundant_min_N", "below"),
        (
            lambda t: t["limits"].update(redundant_sign="sideways"),
            "limits.redundant_sign",
            "one of",
        ),
        (lambda t: t["geometry"].update(stroke_mm=[600.0, 500.0]), "geometry.stroke_mm", "min <"),
        (
            lambda t: t["platform"].update(inertia_kgm2=[[1, 2, 0], [0, 1, 0], [0, 0, 1]]),
            "platform.inertia_kgm2",
            "symmetric",
        ),
        (lambda t: t.update(name=3), "name", "string"),
    ],
)
def test_bad_description_names_the_field(table, edit, field, reason):
    bad = copy.deepcopy(table)
    edit(bad)
    with pytest.raises(InputError) as err:
        platform_from_dict(bad)
    assert field in str(err.value) and reason in str(err.value)


def test_unknown_preset_lists_the_presets():
    with pytest.raises(InputError, match="paper-inner, paper-upper"):
        load_platform("paper-middle")


def test_malformed_toml_is_one_clear_error(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = 'x'\n[geometry\n")
    with pytest.raises(InputError, match="malformed TOML"):
        load_platform(path)


def test_massless_and_gravity_free_variants(upper):
    m = upper.with_massless_legs().without_gravity()
    assert m.leg.massless and m.redundant_leg.massless
    assert not np.any(m.gravity) and upper.gravity[2] == pytest.approx(-9.81)
