"""The maths of the optimal control solvers (nocgym.controllers.ocp on the compiled core).

Linear-quadratic problems have closed-form answers (dense KKT solve, scipy's DARE) that
iLQR, GNMS and the LQR must reproduce to rounding; nonlinear ones are checked by what the
thesis claims of them: iLQR and GNMS reach the same optimum (Paper IV), soft constraints
end feasible with a growing gain (Paper III), waypoints pull the trajectory in time
(Paper I, eq. 3.5). Cost convention (ocp.py): J = e_N'He_N/2 + sum_k dt (e'Qe/2 + v'Rv/2).
"""

import itertools

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg

import nocgym  # noqa: F401  (registers the envs)
from nocgym.controllers import _nmpc
from nocgym.controllers.ocp import OptimalControlProblem, Waypoint

METHODS = ("ilqr", "gnms")


def spd(rng, n, floor=0.1):
    M = rng.standard_normal((n, n))
    return M @ M.T + floor * np.eye(n)


def hexrotor():
    env = gym.make("nocgym/Hexrotor-Hover-v0")
    spec = env.unwrapped.nominal_model()
    env.close()
    model = _nmpc.HexrotorModel(
        spec.mass, np.diag(spec.inertia), np.array(spec.allocation), spec.gravity
    )
    return model, np.full(6, spec.mass * spec.gravity / 6)


def zero_policy(ocp):
    ocp.set_policy(np.zeros(ocp.nx), np.zeros(ocp.nu), np.zeros((ocp.nu, ocp.nx)))


# -- linear-quadratic problems ------------------------------------------------------------
class LQ:
    """A random discrete LQ problem and its dense solution: the stacked states are
    x = Sx x0 + Su u, so J(u) is a quadratic whose minimizer solves one linear system."""

    def __init__(self, seed, nx=4, nu=2, N=10, dt=0.1):
        rng = np.random.default_rng(seed)
        self.nx, self.nu, self.N, self.dt = nx, nu, N, dt
        self.A = np.eye(nx) + 0.3 * rng.standard_normal((nx, nx))  # often unstable
        self.B = rng.standard_normal((nx, nu))
        self.Q, self.R, self.H = spd(rng, nx), spd(rng, nu), spd(rng, nx)
        self.x_ref = rng.standard_normal((N + 1, nx))
        self.u_ref = rng.standard_normal((N, nu))
        self.x0 = rng.standard_normal(nx)
        Sx = np.zeros(((N + 1) * nx, nx))
        Su = np.zeros(((N + 1) * nx, N * nu))
        for k in range(N + 1):
            Sx[k * nx : (k + 1) * nx] = np.linalg.matrix_power(self.A, k)
            for j in range(k):
                Su[k * nx : (k + 1) * nx, j * nu : (j + 1) * nu] = (
                    np.linalg.matrix_power(self.A, k - 1 - j) @ self.B
                )
        W = scipy.linalg.block_diag(*([dt * self.Q] * N), self.H)
        Rb = np.kron(np.eye(N), dt * self.R)
        hess = Su.T @ W @ Su + Rb
        grad = Su.T @ W @ (Sx @ self.x0 - self.x_ref.ravel()) - Rb @ self.u_ref.ravel()
        u = np.linalg.solve(hess, -grad)
        self.u = u.reshape(N, nu)
        self.xs = (Sx @ self.x0 + Su @ u).reshape(N + 1, nx)
        # d u_0* / d x0: the optimal feedback at the first node.
        self.K0 = -np.linalg.solve(hess, Su.T @ W @ Sx)[:nu]
        self.J = self.cost(self.xs, self.u)

    def cost(self, xs, us):
        e, v = xs - self.x_ref, us - self.u_ref
        stage = np.einsum("ki,ij,kj->", e[:-1], self.Q, e[:-1])
        stage += np.einsum("ki,ij,kj->", v, self.R, v)
        return 0.5 * self.dt * stage + 0.5 * e[-1] @ self.H @ e[-1]

    def ocp(self, method, fixed_size=True):
        model = _nmpc.LinearModel(self.A, self.B, np.zeros(self.nx), True)
        ocp = OptimalControlProblem(
            model, self.N, self.dt, "discrete", method=method, fixed_size=fixed_size
        )
        ocp.set_cost(self.Q, self.R, self.H, self.x_ref, self.u_ref)
        zero_policy(ocp)
        return ocp


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cost_follows_the_documented_convention(seed):
    lq = LQ(seed)
    rng = np.random.default_rng(seed + 10)
    xs, us = rng.standard_normal((lq.N + 1, lq.nx)), rng.standard_normal((lq.N, lq.nu))
    assert lq.ocp("ilqr").cost(xs, us) == pytest.approx(lq.cost(xs, us), rel=1e-13)


@pytest.mark.parametrize("fixed_size", [True, False])
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_one_solve_from_zero_equals_the_dense_lq_solution(seed, method, fixed_size):
    """One Riccati sweep (iLQR, or a full GNMS step) solves an LQ problem exactly; the
    dense solve is well conditioned here, so both agree to ~1e-13 (asserted 1e-9)."""
    lq = LQ(seed)
    ocp = lq.ocp(method, fixed_size)
    ocp.set_options(max_iterations=1, tolerance=0.0)
    sol = ocp.solve(lq.x0)
    assert sol.ok, sol.info["status"]
    scale = 1 + np.abs(lq.u).max()
    np.testing.assert_allclose(sol.inputs, lq.u, atol=1e-9 * scale, rtol=0)
    np.testing.assert_allclose(sol.states, lq.xs, atol=1e-9 * (1 + np.abs(lq.xs).max()), rtol=0)
    assert sol.info["cost"] == pytest.approx(lq.J, rel=1e-10)
    np.testing.assert_allclose(sol.gains[0], lq.K0, atol=1e-9 * (1 + np.abs(lq.K0).max()))
    # From zero the problem is far from solved: the dense optimum is a real target.
    assert np.abs(lq.u).max() > 0.3
    if method == "ilqr":  # (GNMS starts from an infeasible, possibly cheaper, guess)
        assert sol.info["initial_cost"] > 1.5 * lq.J


@pytest.mark.parametrize("seed", [0, 1])
def test_a_real_time_iteration_from_zero_solves_the_lq_problem(seed):
    lq = LQ(seed)
    ocp = lq.ocp("gnms")
    ocp.prepare()
    sol = ocp.rti(lq.x0)
    assert sol.ok, sol.info["status"]
    np.testing.assert_allclose(sol.inputs, lq.u, atol=1e-9 * (1 + np.abs(lq.u).max()))
    assert sol.info["cost"] == pytest.approx(lq.J, rel=1e-10)


@pytest.mark.parametrize("method", METHODS)
def test_a_linear_problem_converges_in_one_iteration(method):
    """The second iteration's LQ step is ~0 and leaves the cost unchanged. Continuous
    double integrator on RK4 (still linear after discretization), non-zero references."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    model = _nmpc.LinearModel(A, B, np.zeros(2), False, 1)
    x_ref = np.column_stack([np.linspace(0, 1, 21), np.full(21, 0.5)])

    def solve(iterations):
        ocp = OptimalControlProblem(model, 20, 0.05, "rk4", method=method)
        ocp.set_cost([10.0, 1.0], [0.1], [100.0, 10.0], x_ref, [0.0])
        zero_policy(ocp)
        ocp.set_options(max_iterations=iterations, tolerance=1e-9)
        return ocp.solve(np.array([0.3, -0.2]))

    first, full = solve(1).info, solve(10).info
    assert first["feedforward_increment"] > 1.0
    assert full["converged"] and full["iterations"] == 2
    assert full["feedforward_increment"] < 1e-10 * first["feedforward_increment"]
    assert full["cost"] == pytest.approx(first["cost"], rel=1e-12)
    assert full["cost_history"][-1] == pytest.approx(full["cost_history"][-2], rel=1e-12)


# -- LQR / DARE ---------------------------------------------------------------------------
def systems():
    rng = np.random.default_rng(7)
    out = []
    for n, m in [(3, 1), (4, 2), (6, 3)]:
        A = rng.standard_normal((n, n)) * 0.8  # spectral radius ~1.5: unstable modes
        out.append((A, rng.standard_normal((n, m))))
    # Marginally stable: a chain of integrators (the hexrotor's positions), all eigenvalues 1.
    dt = 0.05
    out.append((np.array([[1, dt, dt**2 / 2], [0, 1, dt], [0, 0, 1]]), np.array([[0], [0], [dt]])))
    return out


@pytest.mark.parametrize("system", range(4))
def test_dare_matches_scipy(system):
    A, B = systems()[system]
    rng = np.random.default_rng(system)
    Q, R = spd(rng, A.shape[0]), spd(rng, B.shape[1])
    P = _nmpc.dare(A, B, Q, R)
    P_ref = scipy.linalg.solve_discrete_are(A, B, Q, R)
    np.testing.assert_allclose(P, P_ref, rtol=1e-8, atol=1e-10 * np.abs(P_ref).max())
    np.testing.assert_allclose(P, P.T, atol=0)


@pytest.mark.parametrize("system", range(4))
def test_ocp_lqr_is_the_dare_of_the_node_step_with_dt_weights(system):
    A, B = systems()[system]
    n, m = B.shape
    dt = 0.05
    rng = np.random.default_rng(20 + system)
    Q, R = spd(rng, n), spd(rng, m)
    ocp = OptimalControlProblem(_nmpc.LinearModel(A, B, np.zeros(n), True), 10, dt, "discrete")
    ocp.set_cost(Q, R, np.zeros((n, n)), np.zeros(n), np.zeros(m))
    K, P = ocp.lqr(np.zeros(n), np.zeros(m))
    P_ref = scipy.linalg.solve_discrete_are(A, B, dt * Q, dt * R)
    K_ref = -np.linalg.solve(dt * R + B.T @ P_ref @ B, B.T @ P_ref @ A)
    np.testing.assert_allclose(P, P_ref, rtol=1e-8, atol=1e-10 * np.abs(P_ref).max())
    np.testing.assert_allclose(K, K_ref, rtol=1e-7, atol=1e-9 * np.abs(K_ref).max())
    assert np.abs(np.linalg.eigvals(A + B @ K)).max() < 1


def test_lqr_of_the_hovering_hexrotor_matches_scipy_on_the_rk4_step():
    """Continuous model: the LQR is designed on the exact RK4 node step's Jacobians."""
    model, u0 = hexrotor()
    dt = 0.02
    ocp = OptimalControlProblem(model, 10, dt, "rk4", substeps=2)
    Q = np.array([20, 20, 40, 2, 2, 2, 4, 4, 4, 0.1, 0.1, 0.1])
    ocp.set_cost(Q, np.ones(6), np.zeros(12), np.zeros(12), u0)
    K, P = ocp.lqr(np.zeros(12), u0)
    _, Ad, Bd = ocp.solver.step(np.zeros(12), u0)
    P_ref = scipy.linalg.solve_discrete_are(Ad, Bd, dt * np.diag(Q), dt * np.eye(6))
    np.testing.assert_allclose(P, P_ref, rtol=1e-7, atol=1e-9 * np.abs(P_ref).max())
    assert np.abs(np.linalg.eigvals(Ad + Bd @ K)).max() < 1


def test_dare_refuses_bad_problems():
    A, B = np.array([[1.2]]), np.array([[1.0]])
    with pytest.raises(ValueError, match="positive definite"):
        _nmpc.dare(A, B, np.eye(1), -np.eye(1))
    with pytest.raises(ValueError):
        _nmpc.dare(A, np.ones((2, 1)), np.eye(1), np.eye(1))
    with pytest.raises(RuntimeError, match="stabiliz"):  # unstable, no input authority
        _nmpc.dare(A, np.zeros((1, 1)), np.eye(1), np.eye(1))


# -- nonlinear problems ---------------------------------------------------------------------
def test_gnms_and_ilqr_reach_the_same_optimum_flying_the_hexrotor_one_metre():
    """Paper IV: single and multiple shooting converge to the same local optimum. Hover to
    a goal 1 m away (up and sideways, so the attitude must tilt), 2 s, RK4, both from the
    LQR about hover; solved to a 1e-7 step, the costs agree to ~1e-15 (asserted 1e-6)."""
    model, u0 = hexrotor()
    N, dt = 40, 0.05
    goal = np.zeros(12)
    goal[:3] = [0.6, 0.0, 0.8]
    Q = [1, 1, 1, 1, 1, 1, 0.5, 0.5, 0.5, 0.1, 0.1, 0.1]
    H = [200, 200, 200, 20, 20, 20, 20, 20, 20, 1, 1, 1]
    sol = {}
    for method in METHODS:
        ocp = OptimalControlProblem(model, N, dt, "rk4", method=method)
        ocp.set_cost(Q, np.ones(6), H, goal, u0)
        ocp.initialize_lqr(np.zeros(12), u0)
        ocp.set_options(max_iterations=50, tolerance=1e-7)
        sol[method] = ocp.solve(np.zeros(12))
        info = sol[method].info
        assert sol[method].ok and info["converged"], info
        assert info["cost"] < 0.05 * info["initial_cost"]  # a real optimization
    a, b = sol["ilqr"], sol["gnms"]
    assert b.info["defect"] < 1e-6
    assert a.info["cost"] == pytest.approx(b.info["cost"], rel=1e-6)
    np.testing.assert_allclose(a.states, b.states, atol=1e-4)
    np.testing.assert_allclose(a.inputs, b.inputs, atol=1e-4)
    assert np.linalg.norm(a.states[-1, :3] - goal[:3]) < 0.05
    assert abs(a.states[:, 4]).max() > 0.05  # it pitched to move sideways


def test_real_time_iterations_converge_to_the_gnms_optimum():
    """Algorithm 5 from a fixed x0: feedback phase (rti) then preparation, repeated, is
    Gauss-Newton itself, so it converges (superlinearly here) to what solve_gnms finds."""
    model, u0 = hexrotor()
    goal = np.zeros(12)
    goal[:3] = [0.6, 0.0, 0.8]

    def ocp():
        o = OptimalControlProblem(model, 40, 0.05, "rk4", method="gnms")
        o.set_cost(np.ones(12), np.ones(6), np.full(12, 100.0), goal, u0)
        o.initialize_lqr(np.zeros(12), u0)
        return o

    full = ocp()
    full.set_options(max_iterations=50, tolerance=1e-8)
    ref = full.solve(np.zeros(12))
    assert ref.ok and ref.info["converged"]
    rti = ocp()
    errors = []
    for _ in range(6):
        sol = rti.rti(np.zeros(12))
        assert sol.ok
        errors.append(np.abs(sol.inputs - ref.inputs).max())
        assert rti.prepare() >= 0.0
    assert errors[0] > 1e-3  # the first iteration is far from the optimum
    assert errors[-1] < 1e-6 * (1 + np.abs(ref.inputs).max())
    assert sol.info["cost"] == pytest.approx(ref.info["cost"], rel=1e-9)


def threaded_hexrotor(case):
    """The hexrotor, alone or in a wrapper (whose data hold the inner model's), with the
    integrator its state allows."""
    model, u0 = hexrotor()
    if case == "bias":
        model = _nmpc.BiasedModelHexrotor(model)
        model.bias = np.r_[np.zeros(6), 0.1, -0.2, 0.3, 0.0, 0.0, 0.0]
        return model, u0, "symplectic_euler", 2
    if case == "lag":
        model = _nmpc.ActuatorLagModelHexrotor(model, np.full(6, 0.03), np.full(6, 0.05))
        return model, u0, "rk4", 1
    return model, u0, "rk4", 2


@pytest.mark.parametrize("case", ["plain", "bias", "lag"])
@pytest.mark.parametrize("method", METHODS)
def test_threads_give_the_same_solution_as_one(method, case):
    """The threads take nodes to linearize, each with its own model data, while one sweeps
    each node as it comes in: any number of threads (3 share 40 nodes unevenly) gives one
    thread's solution bit for bit."""
    model, u0, integrator, substeps = threaded_hexrotor(case)
    x0 = np.zeros(model.nx)
    if model.nx > 12:
        x0[12:] = 0.9 * u0  # the lag model's actuators, off the rise/fall switch at u = a
    goal = x0.copy()
    goal[:3] = [0.6, 0.0, 0.8]
    runs = []
    for threads in (1, 2, 3):
        ocp = OptimalControlProblem(model, 40, 0.05, integrator, substeps, method=method)
        ocp.set_cost(np.ones(model.nx), np.ones(6), np.full(model.nx, 100.0), goal, u0)
        ocp.set_input_bounds(0.0, 1.1 * u0, 1.0)  # active on the climb: the gain grows
        ocp.set_threads(threads)
        ocp.initialize_lqr(x0, u0)
        ocp.set_options(max_iterations=6, tolerance=1e-9)
        sol = ocp.solve(x0)
        assert sol.ok and sol.info["soft_gain"] > 1.0, sol.info
        runs.append(sol)
    for sol in runs[1:]:
        np.testing.assert_array_equal(sol.states, runs[0].states)
        np.testing.assert_array_equal(sol.inputs, runs[0].inputs)
        np.testing.assert_array_equal(sol.gains, runs[0].gains)
        assert sol.info["cost"] == runs[0].info["cost"]


def joint_to_one_metre(method, bounds):
    """The joint moved 1 m in 1 s: the unconstrained optimum peaks at ~1.47 m/s."""
    ocp = OptimalControlProblem(_nmpc.JointModel(1.0, 0.0), 20, 0.05, "rk4", method=method)
    ocp.set_cost([0.0, 0.0], [1.0], [1e3, 1e2], [1.0, 0.0], [0.0])
    if bounds:
        ocp.set_state_bounds([-np.inf, -1.2], [np.inf, 1.2], [0.0, 1.0])
        ocp.set_soft_gain(1.0, 3.0, 1e8)
    zero_policy(ocp)
    ocp.set_options(max_iterations=30, tolerance=1e-3)
    return ocp.solve(np.zeros(2))


@pytest.mark.parametrize("method", METHODS)
def test_soft_state_bound_ends_satisfied_with_a_growing_gain(method):
    free = joint_to_one_metre(method, bounds=False)
    assert free.states[:, 1].max() - 1.2 > 0.1  # the bound is active
    sol = joint_to_one_metre(method, bounds=True)
    info = sol.info
    assert sol.ok and info["converged"], info
    assert info["soft_gain"] > 1e4  # grew gamma_i = 3^i, not stuck at the first gain
    assert info["constraint_violation"] < 1e-3
    assert sol.states[:, 1].max() - 1.2 == pytest.approx(info["constraint_violation"], abs=1e-12)
    assert sol.states[-1, 0] > 0.9  # and still got there


@pytest.mark.parametrize("method", METHODS)
def test_soft_input_bound_ends_satisfied(method):
    ocp = OptimalControlProblem(_nmpc.JointModel(1.0, 0.0), 20, 0.05, "rk4", method=method)
    ocp.set_cost([0.0, 0.0], [1.0], [1e3, 1e2], [1.0, 0.0], [0.0])
    ocp.set_input_bounds([-3.0], [3.0], [1.0])
    zero_policy(ocp)
    ocp.set_options(max_iterations=30, tolerance=1e-3)
    sol = ocp.solve(np.zeros(2))
    assert sol.ok and sol.info["converged"], sol.info
    assert sol.info["constraint_violation"] < 1e-3
    assert np.abs(sol.inputs).max() > 2.99  # the bound is active


def test_waypoint_weight_is_a_unit_gaussian_in_time():
    """Probed through the cost: a trajectory off the waypoint at one node only costs
    dt * w(t_k) * |e|^2 / 2 there, w(t) = sqrt(rho / 2 pi) exp(-rho (t - t_p)^2 / 2)."""
    N, dt, rho, tp = 100, 0.01, 400.0, 0.42
    ocp = OptimalControlProblem(_nmpc.JointModel(1.0), N, dt, "rk4")
    ocp.set_cost([0.0, 0.0], [1.0], [0.0, 0.0], [0.0, 0.0], [0.0])
    xp = np.array([0.3, -0.1])
    ocp.set_waypoints([Waypoint(xp, np.eye(2), tp, rho)])
    on = np.tile(xp, (N + 1, 1))
    us = np.zeros((N, 1))
    assert ocp.cost(on, us) == 0.0
    weights = []
    for k in range(N + 1):
        xs = on.copy()
        xs[k] += [1.0, 1.0]  # |e|^2 = 2
        weights.append(ocp.cost(xs, us) / dt)
    t = dt * np.arange(N + 1)
    expected = np.sqrt(rho / (2 * np.pi)) * np.exp(-0.5 * rho * (t - tp) ** 2)
    np.testing.assert_allclose(weights, expected, rtol=1e-12, atol=1e-300)
    # Integrates to 1 (sigma = 0.05 s, well inside the horizon; the Riemann sum of a
    # smooth Gaussian is exact to far below 1e-6).
    assert sum(weights) * dt == pytest.approx(1.0, abs=1e-6)
    # Off the whole trajectory by e: the waypoint costs |e|^2 / 2, whatever dt.
    assert ocp.cost(on + np.array([1.0, 0.0]), us) == pytest.approx(0.5, abs=1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_a_waypoint_pulls_the_trajectory_to_its_state_near_its_time(method):
    N, dt, tp = 50, 0.02, 0.6
    xp = np.array([0.5, 0.0])
    errors = []
    for w in (1.0, 10.0, 100.0, 1000.0):
        ocp = OptimalControlProblem(_nmpc.JointModel(1.0, 0.5), N, dt, "rk4", method=method)
        ocp.set_cost([1.0, 0.1], [0.1], [10.0, 1.0], [0.0, 0.0], [0.0])  # pulls back to 0
        ocp.set_waypoints([Waypoint(xp, [w, w], tp, 400.0)])
        zero_policy(ocp)
        ocp.set_options(max_iterations=10, tolerance=1e-8)
        sol = ocp.solve(np.zeros(2))
        assert sol.ok and sol.info["converged"], sol.info
        dist = np.linalg.norm(sol.states - xp, axis=1)
        assert abs(np.argmin(dist) * dt - tp) <= 0.04  # closest within 2 sigma of t_p
        errors.append(dist[round(tp / dt)])
        assert sol.states[-1, 0] < sol.states[round(tp / dt), 0]  # then back to x_ref
    assert all(b < 0.7 * a for a, b in itertools.pairwise(errors))
    assert errors[0] > 0.3 and errors[-1] < 0.02


def test_angle_errors_are_wrapped():
    """An angle state 2 pi from its reference costs nothing, and the solve turns the short
    way: from 2 pi - 0.3 to the reference 0 it ends at 2 pi, not back at 0."""
    ocp = OptimalControlProblem(_nmpc.JointModel(1.0, 1.0), 20, 0.05, "rk4")
    ocp.set_cost([10.0, 1.0], [0.1], [100.0, 10.0], [0.0, 0.0], [0.0], angles=[0])
    N = ocp.horizon
    us = np.zeros((N, 1))
    on = np.zeros((N + 1, 2))

    def off(a):
        return ocp.cost(on + np.array([a, 0.0]), us)

    assert off(2 * np.pi) == pytest.approx(0.0, abs=1e-20)
    for a, wrapped in [(-np.pi - 0.1, np.pi - 0.1), (1.5 * np.pi, -0.5 * np.pi)]:
        assert off(a) == pytest.approx(off(wrapped), rel=1e-12)
    assert off(1.5 * np.pi) < off(np.pi - 0.1)
    zero_policy(ocp)
    ocp.set_options(max_iterations=10, tolerance=1e-8)
    sol = ocp.solve([2 * np.pi - 0.3, 0.0])
    assert sol.ok and sol.info["converged"]
    assert abs(sol.states[-1, 0] - 2 * np.pi) < 0.05
    assert sol.states[:, 0].min() > 2 * np.pi - 0.31


# -- robustness -----------------------------------------------------------------------------
def joint_ocp(**kw):
    ocp = OptimalControlProblem(_nmpc.JointModel(1.0), 10, 0.05, **kw)
    ocp.set_cost([1.0, 0.1], [0.1], [10.0, 1.0], [1.0, 0.0], [0.0])
    return ocp


BAD_INPUTS = {
    "unknown integrator": lambda: joint_ocp(integrator="midpoint"),
    "unknown integrator (core)": lambda: _nmpc.Solver(_nmpc.JointModel(1.0), 10, 0.1, "heun"),
    "unknown method": lambda: joint_ocp(method="sqp"),
    "discrete integrator on a flow": lambda: joint_ocp(integrator="discrete"),
    "zero horizon": lambda: OptimalControlProblem(_nmpc.JointModel(1.0), 0, 0.05),
    "negative dt": lambda: OptimalControlProblem(_nmpc.JointModel(1.0), 10, -0.05),
    "zero substeps": lambda: OptimalControlProblem(_nmpc.JointModel(1.0), 10, 0.05, substeps=0),
    "Q of the wrong shape": lambda: joint_ocp().set_cost(np.eye(3), [1.0], [1, 1], [0, 0], [0]),
    "Q with NaN": lambda: joint_ocp().set_cost([np.nan, 1], [1.0], [1, 1], [0, 0], [0]),
    "R not positive definite": lambda: joint_ocp().set_cost([1, 1], [0.0], [1, 1], [0, 0], [0]),
    "R negative": lambda: joint_ocp().set_cost([1, 1], [-1.0], [1, 1], [0, 0], [0]),
    "reference of the wrong length": lambda: joint_ocp().set_cost(
        [1, 1], [1.0], [1, 1], np.zeros((5, 2)), [0]
    ),
    "x0 of the wrong size": lambda: joint_ocp().solve(np.zeros(3)),
    "NaN initial state": lambda: joint_ocp().solve([np.nan, 0.0]),
    "inf initial state": lambda: joint_ocp(method="gnms").solve([np.inf, 0.0]),
    "NaN initial state (rti)": lambda: joint_ocp(method="gnms").rti([0.0, np.nan]),
    "state bounds lower > upper": lambda: joint_ocp().set_state_bounds([1, 1], [0, 2], [1, 1]),
    "input bounds lower > upper": lambda: joint_ocp().set_input_bounds([1], [-1], [1]),
    "negative bound weight": lambda: joint_ocp().set_state_bounds([0, 0], [1, 1], [-1, 1]),
    "input limits lower > upper": lambda: joint_ocp().set_input_limits([2.0], [1.0]),
    "soft gain growth < 1": lambda: joint_ocp().set_soft_gain(1.0, 0.5, 10.0),
    "waypoint spread 0": lambda: joint_ocp().set_waypoints([Waypoint([0, 0], [1, 1], 0.1, 0.0)]),
    "waypoint of the wrong size": lambda: joint_ocp().set_waypoints(
        [Waypoint([0, 0, 0], [1, 1], 0.1, 1.0)]
    ),
    "policy of the wrong shape": lambda: joint_ocp().set_policy(
        np.zeros((4, 2)), [0.0], np.zeros((1, 2))
    ),
    "zero iterations": lambda: joint_ocp().set_options(max_iterations=0),
    "negative prediction": lambda: joint_ocp().predict([0.0, 0.0], -1.0),
    "symplectic Euler without positions": lambda: OptimalControlProblem(
        _nmpc.LinearModel(np.eye(2), np.ones((2, 1)), np.zeros(2), False, 0),
        10,
        0.1,
        "symplectic_euler",
    ),
    "linear model of mismatched sizes": lambda: _nmpc.LinearModel(
        np.eye(2), np.ones((3, 1)), np.zeros(2), True, 0
    ),
    "jacobian at the wrong size": lambda: _nmpc.JointModel(1.0).jacobian(np.zeros(3), [0.0]),
    "massless joint": lambda: _nmpc.JointModel(0.0),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_raises_a_value_error(case):
    with pytest.raises(ValueError):
        BAD_INPUTS[case]()


def unstable_scalar(method):
    """xdot = 10 x with dt = 1 s on Euler: every node multiplies x by 11, 400 nodes
    overflow from any x0 != 0 (x0 = 0 stays put)."""
    model = _nmpc.LinearModel(np.array([[10.0]]), np.array([[1.0]]), np.zeros(1), False)
    ocp = OptimalControlProblem(model, 400, 1.0, "euler", method=method)
    ocp.set_cost([1.0], [1.0], [1.0], [0.0], [0.0])
    return ocp


def test_a_diverging_rollout_is_reported_and_does_not_poison_the_warm_start():
    ocp = unstable_scalar("ilqr")
    bad = ocp.solve([1.0])
    assert not bad.ok
    assert "diverged" in bad.info["status"]
    assert not np.isfinite(bad.info["cost"])  # no finite cost claimed for a failure
    assert np.isfinite(bad.states).all() and np.isfinite(bad.inputs).all()
    # The next solve from a state the system can hold must succeed like a fresh one.
    good = ocp.solve([0.0])
    assert good.ok, good.info["status"]
    assert good.info["cost"] == 0.0


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize("method", METHODS)
def test_solutions_claimed_ok_are_finite(method, integrator):
    """Huge steps on the hexrotor (tumbling, overflowing): whatever the solver makes of
    it, an ok status comes with finite trajectories, gains and cost."""
    model, u0 = hexrotor()
    for dt in (0.5, 5.0, 50.0):
        ocp = OptimalControlProblem(model, 30, dt, integrator, method=method)
        ocp.set_cost(np.ones(12), np.ones(6), np.ones(12), np.ones(12), u0)
        ocp.set_policy(np.zeros(12), u0 + 5.0, np.zeros((6, 12)))
        ocp.set_options(max_iterations=5)
        x0 = np.r_[np.zeros(3), 1.0, -1.0, 0.5, np.zeros(3), 20.0, -20.0, 10.0]
        sol = ocp.solve(x0)
        if sol.ok:
            assert np.isfinite(sol.states).all() and np.isfinite(sol.info["cost"])
        else:
            assert not sol.info["status"].startswith("ok")


@pytest.mark.parametrize("method", METHODS)
def test_predict_runs_the_policy(method):
    """From the solve's x0, the policy reproduces the solution's own states (iLQR: its
    last rollout; GNMS: converged, defects ~0), for whole and partial nodes."""
    ocp = joint_ocp(method=method, integrator="rk4", substeps=2)
    zero_policy(ocp)
    ocp.set_options(max_iterations=20, tolerance=1e-9)
    x0 = np.array([0.2, -0.5])
    sol = ocp.solve(x0)
    assert sol.ok and sol.info["converged"]
    np.testing.assert_array_equal(ocp.predict(x0, 0.0), x0)
    for k in (1, 4, 10):
        np.testing.assert_allclose(ocp.predict(x0, k * ocp.dt), sol.states[k], atol=1e-9)
    # Half a node: between the neighbours, and what one half-length step gives.
    half = ocp.predict(x0, 0.5 * ocp.dt)
    model = _nmpc.JointModel(1.0)
    half_step = OptimalControlProblem(model, 1, 0.5 * ocp.dt, "rk4", substeps=1)
    np.testing.assert_allclose(half, half_step.solver.step(x0, sol.inputs[0])[0], atol=1e-12)
    # Off the trajectory the feedback acts: a disturbed start ends closer to the plan than
    # the same inputs open loop.
    dx = np.array([0.05, 0.0])
    closed = ocp.predict(x0 + dx, 10 * ocp.dt)
    ol = OptimalControlProblem(model, 1, ocp.dt, "rk4", substeps=2)
    x = x0 + dx
    for u in sol.inputs:
        x = ol.solver.step(x, u)[0]
    assert np.linalg.norm(closed - sol.states[-1]) < np.linalg.norm(x - sol.states[-1])


def test_shift_moves_the_solution_n_nodes():
    ocp = joint_ocp(integrator="rk4")
    zero_policy(ocp)
    ocp.set_options(max_iterations=10, tolerance=1e-9)
    sol = ocp.solve([0.2, -0.5])
    N = ocp.horizon
    for n in (1, 3):
        ocp.set_policy(sol.states, sol.inputs, sol.gains)
        ocp.shift(n)
        s = ocp.solution({})
        np.testing.assert_array_equal(s.states[: N + 1 - n], sol.states[n:])
        np.testing.assert_array_equal(s.inputs[: N - n], sol.inputs[n:])
        np.testing.assert_array_equal(s.gains[: N - n], sol.gains[n:])
        # The tail holds the last node.
        np.testing.assert_array_equal(s.states[N + 1 - n :], np.tile(sol.states[-1], (n, 1)))
        np.testing.assert_array_equal(s.inputs[N - n :], np.tile(sol.inputs[-1], (n, 1)))
        np.testing.assert_array_equal(s.gains[N - n :], np.tile(sol.gains[-1], (n, 1, 1)))
    for n in (N, N + 5):  # a whole horizon or more: everything holds the last node
        ocp.set_policy(sol.states, sol.inputs, sol.gains)
        ocp.shift(n)
        s = ocp.solution({})
        np.testing.assert_array_equal(s.states, np.tile(sol.states[-1], (N + 1, 1)))
        np.testing.assert_array_equal(s.inputs, np.tile(sol.inputs[-1], (N, 1)))
        np.testing.assert_array_equal(s.gains, np.tile(sol.gains[-1], (N, 1, 1)))
    ocp.set_policy(sol.states, sol.inputs, sol.gains)
    ocp.shift(0)
    np.testing.assert_array_equal(ocp.solution({}).inputs, sol.inputs)


# -- hard input limits ----------------------------------------------------------------------
@pytest.mark.parametrize("method", METHODS)
def test_rollouts_never_exceed_the_input_limits(method):
    """The hexrotor asked to climb 3 m in 1 s with rotors limited to [1, 4] N (hover
    2.5 N): the optimum saturates, and no rollout, policy or prediction leaves the box."""
    model, u0 = hexrotor()
    lo, hi = 1.0, 4.0
    ocp = OptimalControlProblem(model, 20, 0.05, "rk4", method=method)
    goal = np.zeros(12)
    goal[:3] = [0.5, 0.0, 3.0]
    ocp.set_cost(np.ones(12), np.full(6, 0.01), np.full(12, 100.0), goal, u0)
    ocp.set_input_limits(lo, hi)
    ocp.initialize_lqr(np.zeros(12), u0)
    ocp.set_options(max_iterations=10)
    x0 = np.zeros(12)
    sol = ocp.solve(x0)
    assert sol.ok, sol.info["status"]
    assert sol.inputs.min() >= lo and sol.inputs.max() <= hi
    assert np.isclose(sol.inputs, hi).any()  # the limit was needed
    # The states are the clamped inputs' trajectory: iLQR's exactly, GNMS's up to the
    # defects it reports (the clamp breaks its LQ model, so it may stop short of 0).
    defect = max(
        np.abs(ocp.solver.step(x, u)[0] - xn).max()
        for x, u, xn in zip(sol.states[:-1], sol.inputs, sol.states[1:], strict=True)
    )
    np.testing.assert_array_equal(sol.states[0], x0)
    if method == "ilqr":
        assert defect < 1e-12
    else:
        assert defect == pytest.approx(sol.info["defect"], rel=1e-9, abs=1e-15)
    rng = np.random.default_rng(0)
    for _ in range(20):
        xr = rng.normal(0, 1.0, 12)
        u = ocp.solver.policy(int(rng.integers(0, 20)), xr)
        assert u.min() >= lo and u.max() <= hi
    # Rerolled from far away, the policy is clamped in the rollout too.
    cost = ocp.solver.rollout(np.r_[np.zeros(3), 0.3, -0.3, 0, 2.0, -2.0, -3.0, 0, 0, 0])
    assert np.isfinite(cost)
    assert ocp.solver.inputs.min() >= lo and ocp.solver.inputs.max() <= hi
