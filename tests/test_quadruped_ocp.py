"""The whole-body quadruped model of the solvers: pinocchio dynamics and derivatives, the
contact model of eq. 3.34, the symplectic Euler sensitivities, free fall and standing."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from nocgym.assets import quadrupeds as assets
from nocgym.controllers import _nmpc
from nocgym.controllers.models.quadruped import NQ, NX, quadruped_model, state_of
from nocgym.envs.quadruped import ANYmalEnv, HyQEnv

ROBOTS = {"hyq": HyQEnv, "anymal": ANYmalEnv}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    env = ROBOTS[request.param](action_mode="pd_ff")
    spec = env.nominal_model()
    weight = spec.total_mass * spec.gravity
    contact = _nmpc.ContactModel(weight / 4, 100.0, 0.1 * weight, 100.0)
    model = quadruped_model(spec, contact)
    yield spec, model, env.standing_height
    env.close()


def standing_state(spec, height: float, rng=None, spread: float = 0.0) -> np.ndarray:
    x = np.zeros(NX)
    x[2] = height
    x[6:NQ] = spec.standing_pose
    if rng is not None:
        x[:NQ] += spread * rng.uniform(-1, 1, NQ)
        x[NQ:] = 2 * spread * rng.uniform(-1, 1, NQ)
    return x


def central_difference(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.array(cols).T


def test_model_matches_the_urdf(robot):
    spec, model, _ = robot
    assert (model.nx, model.nu, model.nq) == (36, 12, 18)
    assert model.mass == pytest.approx(spec.total_mass, rel=1e-9)
    assert model.feet == 4


def test_configuration_and_feet_agree_with_pinocchio(robot):
    spec, model, height = robot
    rng = np.random.default_rng(0)
    x = standing_state(spec, height, rng, 0.3)
    q, v = model.configuration(x)
    ref = pin.buildModelFromUrdf(spec.urdf, pin.JointModelFreeFlyer())
    data = ref.createData()
    pin.framesForwardKinematics(ref, data, q)
    for foot, p in zip(spec.foot_frames, model.foot_positions(x), strict=True):
        frame = data.oMf[ref.getFrameId(foot)]
        np.testing.assert_allclose(p, frame.act(assets.foot_centre(spec.robot, foot)), atol=1e-12)
    # The Z-Y-X angles and the quaternion are the same rotation.
    quat = pin.Quaternion(q[6], q[3], q[4], q[5])
    back = state_of(x[:3], np.r_[quat.w, quat.x, quat.y, quat.z], x[6:18], *np.split(v, [3, 6]))
    np.testing.assert_allclose(back, x, atol=1e-12)


def test_flow_is_pinocchio_aba_with_the_contact_forces(robot):
    spec, model, height = robot
    rng = np.random.default_rng(1)
    x = standing_state(spec, height, rng, 0.1)
    u = rng.uniform(-20, 20, 12)
    q, v = model.configuration(x)
    ref = pin.buildModelFromUrdf(spec.urdf, pin.JointModelFreeFlyer())
    data = ref.createData()
    pin.computeJointJacobians(ref, data, q)
    pin.framesForwardKinematics(ref, data, q)
    forces = model.contact_forces(x)
    tau = np.r_[np.zeros(6), u]
    for foot, F in zip(spec.foot_frames, forces, strict=True):
        fid = ref.getFrameId(foot)
        frame = ref.frames[fid]
        centre = frame.placement.act(assets.foot_centre(spec.robot, foot))
        J = pin.getJointJacobian(ref, data, frame.parentJoint, pin.ReferenceFrame.LOCAL)
        R = data.oMi[frame.parentJoint].rotation
        Jp = R @ (J[:3] - pin.skew(centre) @ J[3:])
        tau += Jp.T @ F
    a = pin.aba(ref, data, q, v, tau)
    np.testing.assert_allclose(model.flow(x, u)[NQ:], a, rtol=1e-9, atol=1e-8)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_jacobians_match_finite_differences(robot, seed):
    spec, model, height = robot
    rng = np.random.default_rng(10 + seed)
    # Feet near the ground, so that the stiff contact terms are active.
    x = standing_state(spec, height - 0.005, rng, 0.05)
    u = rng.uniform(-30, 30, 12)
    A, B = model.jacobian(x, u)
    A_fd = central_difference(lambda y: model.flow(y, u), x)
    B_fd = central_difference(lambda w: model.flow(x, w), u, h=1e-3)  # linear in u
    scale = np.abs(A_fd).max()
    assert np.abs(A - A_fd).max() < 1e-6 * scale
    assert np.abs(B - B_fd).max() < 1e-6 * max(1.0, np.abs(B_fd).max())


def test_contact_forces_and_derivatives(robot):
    spec, model, height = robot
    rng = np.random.default_rng(3)
    x = standing_state(spec, height - 0.003, rng, 0.05)
    F, dF = model.contact_forces(x, derivatives=True)
    assert F.shape == (4, 3) and dF.shape == (12, NX)
    dF_fd = central_difference(lambda y: model.contact_forces(y).ravel(), x)
    assert np.abs(dF - dF_fd).max() < 1e-6 * np.abs(dF_fd).max()
    # eq. 3.34: the spring pushes along the normal; the damper opposes the foot velocity.
    c = model.contact
    still = standing_state(spec, height)
    p = model.foot_positions(still)
    h = p[:, 2] - spec.foot_radius
    expected = c.stiffness * np.exp(-c.stiffness_sharpness * h)
    np.testing.assert_allclose(model.contact_forces(still)[:, 2], expected, rtol=1e-9)
    np.testing.assert_allclose(model.contact_forces(still)[:, :2], 0.0, atol=1e-9)


def test_ground_offsets_move_the_contact(robot):
    spec, model, height = robot
    x = standing_state(spec, height)
    base = model.contact_forces(x)[:, 2]
    try:
        model.set_ground([0, 0, 1], [0.0, 0.02, 0.0, 0.0])  # a 2 cm step under LH
        F = model.contact_forces(x)[:, 2]
        assert F[1] == pytest.approx(base[1] * np.exp(0.02 * model.contact.stiffness_sharpness))
        np.testing.assert_allclose(F[[0, 2, 3]], base[[0, 2, 3]])
        with pytest.raises(ValueError, match="one per foot"):
            model.set_ground([0, 0, 1], [0.0, 0.1])
        with pytest.raises(ValueError, match="non-zero"):
            model.set_ground([0, 0, 0], 0.0)
    finally:
        model.set_ground([0, 0, 1], 0.0)


def test_free_fall(robot):
    spec, model, height = robot
    x = standing_state(spec, height + 2.0)
    xd = model.flow(x, np.zeros(12))
    np.testing.assert_allclose(xd[NQ : NQ + 3], [0, 0, -spec.gravity], atol=1e-6)
    np.testing.assert_allclose(xd[NQ + 3 :], 0.0, atol=1e-6)


def test_standing_equilibrium(robot):
    """The model stands: Newton on base height, roll, pitch and the torques finds a state
    with zero accelerations near the standing pose, and a second of symplectic Euler from
    it (with the joint PD) stays there."""
    spec, model, height = robot
    x = standing_state(spec, height)
    q, v = model.configuration(x)
    ref = pin.buildModelFromUrdf(spec.urdf, pin.JointModelFreeFlyer())
    u = pin.rnea(ref, ref.createData(), q, v, np.zeros(NQ))[6:]
    free = [2, 3, 4]  # z, roll, pitch
    for _ in range(30):
        xd = model.flow(x, u)[NQ:]
        if np.abs(xd).max() < 1e-9:
            break
        A, B = model.jacobian(x, u)
        J = np.hstack([A[NQ:, free], B[NQ:]])
        step = np.linalg.lstsq(J, -xd, rcond=None)[0]
        x[free] += step[:3]
        u += step[3:]
    assert np.abs(model.flow(x, u)[NQ:]).max() < 1e-9
    assert abs(x[2] - height) < 0.02 and np.abs(x[3:5]).max() < np.radians(3)
    # The weight rests on the springs.
    assert model.contact_forces(x)[:, 2].sum() == pytest.approx(spec.total_mass * spec.gravity)
    solver = _nmpc.Solver(model, 1, 0.004, "symplectic_euler", 4)
    y = x.copy()
    for _ in range(250):  # 1 s
        uu = u + spec.kp * (x[6:NQ] - y[6:NQ]) - spec.kd * y[NQ + 6 :]
        y = solver.step(y, uu)[0]
    np.testing.assert_allclose(y, x, atol=1e-6)


def test_step_sensitivities_match_finite_differences(robot):
    spec, model, height = robot
    solver = _nmpc.Solver(model, 1, 0.004, "symplectic_euler", 4)
    rng = np.random.default_rng(4)
    x = standing_state(spec, height - 0.004, rng, 0.05)
    u = rng.uniform(-30, 30, 12)
    _, A, B = solver.step(x, u)
    A_fd = central_difference(lambda y: solver.step(y, u)[0], x)
    B_fd = central_difference(lambda w: solver.step(x, w)[0], u, h=1e-4)
    assert np.abs(A - A_fd).max() < 1e-6 * np.abs(A_fd).max()
    assert np.abs(B - B_fd).max() < 1e-6 * max(1e-3, np.abs(B_fd).max())


def test_node_linearization_keeps_the_step_and_approximates_its_sensitivities(robot):
    """One linearization per node, at its middle substep: the step is the exact one, its
    sensitivities within 10 % of the exact chain near standing, shrinking with the node
    time step, and identical to it for one substep."""
    spec, model, height = robot
    rng = np.random.default_rng(5)
    x = standing_state(spec, height, rng, 0.02)
    u = rng.uniform(-30, 30, 12)
    errors = []
    for dt in (0.004, 0.002):
        exact = _nmpc.Solver(model, 1, dt, "symplectic_euler", 4)
        node = _nmpc.Solver(model, 1, dt, "symplectic_euler", 4)
        node.set_node_linearization(True)
        xn, A, B = exact.step(x, u)
        yn, A_node, B_node = node.step(x, u)
        np.testing.assert_allclose(yn, xn, rtol=1e-12, atol=1e-12)  # ABA vs its derivatives
        errors.append(max(np.abs(A_node - A).max() / np.abs(A - np.eye(NX)).max(),
                          np.abs(B_node - B).max() / np.abs(B).max()))
    assert errors[0] < 0.1  # of the largest entry
    assert 0 < errors[1] < errors[0] / 1.6  # shrinks with the node time step
    one, one_node = (_nmpc.Solver(model, 1, 0.001, "symplectic_euler", 1) for _ in range(2))
    one_node.set_node_linearization(True)
    for a, b in zip(one.step(x, u), one_node.step(x, u), strict=True):
        np.testing.assert_array_equal(a, b)


def test_threads_give_the_same_solution(robot):
    spec, model, height = robot
    x = standing_state(spec, height - 0.004)
    results = []
    for threads in (1, 2):
        s = _nmpc.Solver(model, 20, 0.004, "symplectic_euler", 4)
        s.set_threads(threads)
        Q = np.eye(NX)
        s.set_weights(Q, 1e-3 * np.eye(12), Q)
        ref = np.tile(x, (21, 1))
        s.set_reference(ref, np.zeros((20, 12)))
        s.set_trajectory(ref, np.zeros((20, 12)), np.zeros((20, 12, NX)))
        s.set_options(1, 0.0, 10, 2.0)
        s.solve_ilqr(x)
        results.append(s.inputs)
    np.testing.assert_array_equal(results[0], results[1])
    with pytest.raises(ValueError, match="threads"):
        s.set_threads(0)


def test_bad_model_input_is_refused(robot):
    _spec, model, _ = robot
    with pytest.raises(ValueError, match="36"):
        model.flow(np.zeros(35), np.zeros(12))
    with pytest.raises(ValueError, match="sharpness"):
        model.contact = _nmpc.ContactModel(1.0, 0.0, 1.0, 1.0)
