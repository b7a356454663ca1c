"""The arm matches the spec's facts (§1, §9)."""

import mujoco
import numpy as np
import pytest

from synergy_core import arm, choices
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
    np.testing.assert_allclose(model.jnt_range, choices.JOINT_RANGES)
    np.testing.assert_allclose(model.jnt_axis, choices.JOINT_AXES)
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
    upper, fore = choices.ARM_LENGTHS[name]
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
