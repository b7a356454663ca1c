"""The arm matches the paper (§2.2, tables 1 and 4) and the authors' published model."""

import mujoco
import numpy as np
import pytest

from synergy_core import arm, constants
from synergy_core.params import ArmParams


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(arm.ASSET_PATH))


def test_committed_asset_is_the_generated_one():
    assert arm.ASSET_PATH.read_text() == arm.arm_mjcf(arm.ArmSpec())


def test_hand_at_zero_pose(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    site = arm.hand_site_id(model)
    assert "hand" in model.site(site).name
    np.testing.assert_allclose(data.site_xpos[site], [0.21, 0.0, 0.24], atol=1e-9)


def test_joints_gears_and_physics(model):
    assert model.nq == model.nv == model.nu == 7
    np.testing.assert_allclose(model.jnt_range, constants.JOINT_RANGES)
    np.testing.assert_allclose(model.jnt_axis, constants.JOINT_AXES)
    np.testing.assert_allclose(model.actuator_gear[:, 0], [100, 100, 100, 70, 70, 30, 30])
    np.testing.assert_allclose(model.actuator_ctrlrange, [[-1, 1]] * 7)
    np.testing.assert_allclose(model.dof_armature, 0.1)
    np.testing.assert_allclose(model.dof_damping, [5, 5, 5, 5, 5, 1, 1])
    assert model.opt.timestep == pytest.approx(0.01)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert model.opt.gravity[2] == pytest.approx(-9.8)
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def test_masses_near_the_authors(model):
    masses = {model.body(i).name: model.body_mass[i] for i in range(1, model.nbody)}
    for name, expected in {"upper_arm": 3.2, "forearm": 1.05, "palm": 0.14, "fingers": 0.08}.items():
        assert masses[name] == pytest.approx(expected, rel=0.05), name


def test_shoulder_and_link_geometry(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.xpos[model.body("upper_arm").id], [-0.15, 0, 0.6])
    np.testing.assert_allclose(data.xpos[model.body("forearm").id], [-0.15, 0, 0.24])
    np.testing.assert_allclose(data.xpos[model.body("palm").id], [0.12, 0, 0.24])


@pytest.mark.parametrize("name", ["shorter", "longer"])
def test_other_arms_are_the_same_description(name):
    spec = arm.ArmSpec.from_params(ArmParams(name=name))
    upper, fore = constants.ARM_LENGTHS[name]
    model = arm.build_model(spec)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.site_xpos[arm.hand_site_id(model)], [-0.15 + fore + 0.09, 0, 0.6 - upper], atol=1e-9)
    np.testing.assert_allclose(spec.hand_home, data.site_xpos[arm.hand_site_id(model)])


def test_custom_lengths_validated():
    spec = arm.ArmSpec.from_params(ArmParams(upper_arm_length=0.3, forearm_length=0.25))
    assert (spec.upper, spec.fore) == (0.3, 0.25)
    with pytest.raises(ValueError):
        ArmParams(upper_arm_length=5.0)


# --- the authors' geometry (their published model), checked against formulas written out here ------

RHO = 1000.0
AUTHORS_MASSES = {  # the authors' published model (kg)
    "original": {"upper_arm": 3.23322, "forearm": 1.04550, "total": 4.52937},
    "shorter": {"upper_arm": 2.84052, "forearm": 0.85307, "total": 3.94424},
    "longer": {"upper_arm": 3.62592, "forearm": 1.23792, "total": 5.11449},
}
HAND_MASSES = {"palm": 0.14400, "fingers": 0.07834, "thumb": 0.02831}


def capsule_mass_com_inertia(a, b, r):
    """Mass, centre and inertia tensor about the centre of a capsule from a to b, radius r:
    a cylinder plus two hemispheres, each hemisphere's own centre 3r/8 beyond its cap."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    axis = b - a
    h = np.linalg.norm(axis)
    u = axis / h
    m_cyl = RHO * np.pi * r**2 * h
    m_sph = RHO * 4.0 / 3.0 * np.pi * r**3
    i_axial = m_cyl * r**2 / 2 + m_sph * 2 * r**2 / 5
    i_perp = m_cyl * (3 * r**2 + h**2) / 12 + m_sph * (2 * r**2 / 5 + h**2 / 4 + 3 * h * r / 8)
    inertia = i_perp * np.eye(3) + (i_axial - i_perp) * np.outer(u, u)
    return m_cyl + m_sph, (a + b) / 2, inertia


def box_mass_com_inertia(centre, half):
    x, y, z = 2 * np.asarray(half, float)
    m = RHO * x * y * z
    return m, np.asarray(centre, float), m / 12 * np.diag([y**2 + z**2, x**2 + z**2, x**2 + y**2])


def combine(parts):
    """Total mass, centre and inertia about that centre (parallel axes)."""
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = sum(i + m * ((c - com) @ (c - com) * np.eye(3) - np.outer(c - com, c - com)) for m, c, i in parts)
    return mass, com, inertia


def spec_bodies(upper, fore):
    """Each body's geoms as the authors' model has them, in the body's own frame."""
    y_fingers = (0.024, -0.008, 0.008, -0.024)
    phalanges = (((0, 0), (0.03, 0), 0.008), ((0.03, 0), (0.06, -0.01), 0.0075), ((0.06, -0.01), (0.075, -0.018), 0.007))
    return {
        "upper_arm": [capsule_mass_com_inertia((0, 0, 0), (0, 0, -(upper - 0.015)), 0.05)],
        "forearm": [capsule_mass_com_inertia((0, 0, 0), (fore - 0.045, 0, 0), 0.035)],
        "palm": [box_mass_com_inertia((0.045, 0, 0), (0.045, 0.04, 0.01))],
        "fingers": [
            capsule_mass_com_inertia((a[0], y, a[1]), (b[0], y, b[1]), r) for y in y_fingers for a, b, r in phalanges
        ],
        "thumb": [
            capsule_mass_com_inertia((0, 0, 0), (0.02, 0.025, -0.01), 0.009),
            capsule_mass_com_inertia((0.02, 0.025, -0.01), (0.045, 0.035, -0.018), 0.009),
            capsule_mass_com_inertia((0.045, 0.035, -0.018), (0.058, 0.035, -0.022), 0.009),
        ],
    }


def body_inertia_tensor(model, b):
    """MuJoCo's principal inertia rotated back into the body frame."""
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[b])
    rot = rot.reshape(3, 3)
    return rot @ np.diag(model.body_inertia[b]) @ rot.T


@pytest.mark.parametrize("name", ["original", "shorter", "longer"])
def test_authors_geometry_masses(name):
    model = arm.build_model(arm.ArmSpec.from_params(ArmParams(name=name, geometry="authors")))
    masses = {model.body(i).name: model.body_mass[i] for i in range(1, model.nbody)}
    expected = {**HAND_MASSES, **AUTHORS_MASSES[name]}
    total = expected.pop("total")
    assert set(masses) == set(expected)
    for body, mass in expected.items():
        assert masses[body] == pytest.approx(mass, abs=1e-4), body
    assert sum(masses.values()) == pytest.approx(total, abs=1e-4)


@pytest.mark.parametrize("name", ["original", "shorter", "longer"])
def test_authors_geometry_inertias_and_centres(name):
    """Every geom of the authors' model, summed here from the capsule and box formulas: a geom
    missing, moved or resized changes some body's mass, centre or inertia."""
    upper, fore = constants.ARM_LENGTHS[name]
    model = arm.build_model(arm.ArmSpec.from_params(ArmParams(name=name, geometry="authors")))
    for body, parts in spec_bodies(upper, fore).items():
        b = model.body(body).id
        mass, com, inertia = combine(parts)
        assert model.body_mass[b] == pytest.approx(mass, rel=1e-9), body
        np.testing.assert_allclose(model.body_ipos[b], com, atol=1e-9, err_msg=body)
        np.testing.assert_allclose(body_inertia_tensor(model, b), inertia, atol=1e-10, err_msg=body)


def test_authors_geometry_frames_and_geom_count():
    model = arm.build_model(arm.ArmSpec(geometry="authors"))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    np.testing.assert_allclose(data.site_xpos[arm.hand_site_id(model)], [0.21, 0.0, 0.24], atol=1e-9)
    np.testing.assert_allclose(data.xpos[model.body("thumb").id], [0.12 + 0.03, 0.04, 0.24], atol=1e-12)
    n_geoms = {model.body(i).name: int(model.body_geomnum[i]) for i in range(1, model.nbody)}
    assert n_geoms == {"upper_arm": 1, "forearm": 1, "palm": 1, "fingers": 12, "thumb": 3}
    assert not np.any(model.geom_contype) and not np.any(model.geom_conaffinity)
    np.testing.assert_allclose(model.jnt_stiffness, 0.0)


def test_simplified_geometry_is_the_earlier_arm():
    """The runs made on the simplified hand replay on the same model."""
    model = arm.build_model(arm.ArmSpec(geometry="simplified"))
    assert sum(model.body_mass[1:]) == pytest.approx(4.463, abs=1e-3)
    assert model.nbody - 1 == 4
