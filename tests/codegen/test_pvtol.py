"""The PVTOL case study (issue 7 acceptance): CasADi, SymPy and JAX consume
the generated code of test-fixtures/codegen/PVTOL.mo."""

import numpy as np
import pytest

M_, J_, G_ = 2.496, 0.0344, 9.80665


def textbook_ab(m=M_, J=J_, g=G_):
    """Hover linearisation: x = (x, z, theta, vx, vz, omega), u = (T, M)."""
    A = np.zeros((6, 6))
    A[0, 3] = A[1, 4] = A[2, 5] = 1.0
    A[3, 2] = -g  # d(-T/m sin(theta))/dtheta at T = m g
    B = np.zeros((6, 2))
    B[4, 0] = 1.0 / m
    B[5, 1] = 1.0 / J
    return A, B


def test_shared_surface(pvtol):
    for target, mod in pvtol.items():
        assert mod.STATES == ["x", "z", "theta", "vx", "vz", "omega"], target
        assert mod.INPUTS == ["T", "M"], target
        assert mod.PARAMETERS == ["m", "J", "g"], target
        assert mod.PARAMETER_VALUES == {"m": M_, "J": J_, "g": G_}, target
        assert mod.START == dict.fromkeys(mod.STATES, 0.0), target


@pytest.mark.parametrize("target", ["casadi-mx", "casadi-sx"])
def test_casadi_jacobian_at_hover_is_textbook(pvtol, target):
    import casadi as ca

    mod = pvtol[target]
    x = ca.MX.sym("x", 6)
    u = ca.MX.sym("u", 2)
    p = ca.DM([M_, J_, G_])
    xdot = mod.f(x, u, p)
    jac = ca.Function("jacobians", [x, u], [ca.jacobian(xdot, x), ca.jacobian(xdot, u)])
    A, B = (np.array(v) for v in jac(np.zeros(6), [M_ * G_, 0.0]))
    At, Bt = textbook_ab()
    np.testing.assert_allclose(A, At, rtol=0, atol=1e-14)
    np.testing.assert_allclose(B, Bt, rtol=0, atol=1e-14)
    # Hover is an equilibrium.
    np.testing.assert_allclose(np.array(mod.f(np.zeros(6), [M_ * G_, 0.0], p)).ravel(), 0, atol=1e-14)
    # The residual F agrees with f.
    xs = np.random.default_rng(1).normal(size=6)
    us = [30.0, 0.1]
    xd = np.array(mod.f(xs, us, p)).ravel()
    np.testing.assert_allclose(np.array(mod.F(xd, xs, [], us, p)).ravel(), 0, atol=1e-13)


def test_casadi_linear_mpc_tracks_a_step_in_x_and_z(pvtol):
    """Linear MPC (forward Euler at 20 Hz, 1 s horizon, bounded T and M, a
    QP through Opti with qpOASES) on the nonlinear emitted plant."""
    import casadi as ca

    mod = pvtol["casadi-mx"]
    p = [M_, J_, G_]
    dt, N = 0.05, 20
    T_max, M_max = 2.0 * M_ * G_, 0.5
    A, B = textbook_ab()
    Ad, Bd = np.eye(6) + dt * A, dt * B
    u_trim = np.array([M_ * G_, 0.0])
    target = np.array([1.0, 1.0, 0, 0, 0, 0])
    Q = np.diag([10.0, 10.0, 1.0, 1.0, 1.0, 0.1])
    R = np.diag([0.01, 1.0])

    opti = ca.Opti("conic")
    X = opti.variable(6, N + 1)
    U = opti.variable(2, N)
    x0 = opti.parameter(6)
    cost = 0
    for k in range(N):
        opti.subject_to(X[:, k + 1] == Ad @ X[:, k] + Bd @ (U[:, k] - u_trim))
        e = X[:, k + 1] - target
        cost += ca.bilin(Q, e, e) + ca.bilin(R, U[:, k] - u_trim, U[:, k] - u_trim)
    opti.subject_to(X[:, 0] == x0)
    opti.subject_to(opti.bounded(0.0, U[0, :], T_max))
    opti.subject_to(opti.bounded(-M_max, U[1, :], M_max))
    opti.minimize(cost)
    opti.solver("qpoases", {"printLevel": "none"})

    # The nonlinear plant: f integrated with RK4 at 20 Hz substeps.
    def plant(x, u):
        h = dt / 10
        for _ in range(10):
            k1 = np.array(mod.f(x, u, p)).ravel()
            k2 = np.array(mod.f(x + h / 2 * k1, u, p)).ravel()
            k3 = np.array(mod.f(x + h / 2 * k2, u, p)).ravel()
            k4 = np.array(mod.f(x + h * k3, u, p)).ravel()
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return x

    x = np.zeros(6)
    us = []
    for _ in range(200):  # 10 s closed loop
        opti.set_value(x0, x)
        sol = opti.solve()
        u = np.array(sol.value(U[:, 0])).ravel()
        assert 0.0 - 1e-7 <= u[0] <= T_max + 1e-7 and abs(u[1]) <= M_max + 1e-7
        us.append(u)
        x = plant(x, u)
    print(f"MPC after 10 s: x = {x[0]:.5f}, z = {x[1]:.5f}, theta = {x[2]:.2e}")
    assert abs(x[0] - 1.0) < 1e-2 and abs(x[1] - 1.0) < 1e-2
    assert np.max(np.abs(x[2:])) < 1e-2


def test_sympy_closed_form_and_controllability(pvtol):
    import sympy as sp

    model = pvtol["sympy"].Model()
    m, J, g = model.p
    T, M = model.u
    theta = model.x[2]
    A, B = model.linearize({"theta": 0, "x": 0, "z": 0, "vx": 0, "vz": 0, "omega": 0}, {"T": m * g, "M": 0})
    A_t = sp.zeros(6, 6)
    A_t[0, 3] = A_t[1, 4] = A_t[2, 5] = 1
    A_t[3, 2] = -g
    B_t = sp.zeros(6, 2)
    B_t[4, 0] = 1 / m
    B_t[5, 1] = 1 / J
    assert sp.simplify(A - A_t) == sp.zeros(6, 6)
    assert sp.simplify(B - B_t) == sp.zeros(6, 2)
    ctrb = sp.Matrix.hstack(*[A**k * B for k in range(6)])
    assert ctrb.rank(simplify=True) == 6
    # And the closed form of f itself.
    assert sp.simplify(model.f[3] + T / m * sp.sin(theta)) == 0


def test_casadi_and_sympy_jacobians_agree(pvtol):
    import casadi as ca
    import sympy as sp

    model = pvtol["sympy"].Model()
    mod = pvtol["casadi-sx"]
    jx, ju = model.jacobian_x(), model.jacobian_u()
    args = list(model.x) + list(model.u) + list(model.p)
    jx_n = sp.lambdify(args, jx, "numpy")
    ju_n = sp.lambdify(args, ju, "numpy")
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 2)
    p = ca.SX.sym("p", 3)
    xd = mod.f(x, u, p)
    jac = ca.Function("jacobians", [x, u, p], [ca.jacobian(xd, x), ca.jacobian(xd, u)])
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(5):
        xs = rng.uniform(-2, 2, 6)
        us = rng.uniform(0, 50, 2)
        ps = np.array([M_, J_, G_]) * rng.uniform(0.5, 1.5, 3)
        A_c, B_c = (np.array(v) for v in jac(xs, us, ps))
        vals = [*xs, *us, *ps]
        A_s = np.array(jx_n(*vals), dtype=float)
        B_s = np.array(ju_n(*vals), dtype=float)
        worst = max(worst, np.max(np.abs(A_c - A_s)), np.max(np.abs(B_c - B_s)))
    print(f"max |J_casadi - J_sympy| over 5 points: {worst:.3e}")
    assert worst <= 1e-12


def test_jax_recovers_mass_and_inertia(pvtol):
    """Adam on (log m, log J) through a differentiable RK4 rollout of
    ode_fn, from (0.5 m, 0.6 J), at most 100 iterations, to within 1 %."""
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", True)
    mod = pvtol["jax"]
    dt, steps = 0.02, 100
    ts = jnp.arange(steps) * dt
    # An exciting input: thrust around hover and a moment doublet.
    u_seq = jnp.stack([M_ * G_ * (1.0 + 0.3 * jnp.sin(3.0 * ts)), 0.02 * jnp.sin(5.0 * ts)], axis=1)

    def rollout(p):
        def step(y, tu):
            t, u = tu
            args = (p, u)
            k1 = mod.ode_fn(t, y, args)
            k2 = mod.ode_fn(t + dt / 2, y + dt / 2 * k1, args)
            k3 = mod.ode_fn(t + dt / 2, y + dt / 2 * k2, args)
            k4 = mod.ode_fn(t + dt, y + dt * k3, args)
            y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            return y, y
        _, ys = jax.lax.scan(step, jnp.zeros(6), (ts, u_seq))
        return ys

    data = rollout(jnp.array([M_, J_, G_]))
    scale = jnp.std(data, axis=0) + 1e-9

    def loss(theta):
        p = jnp.array([jnp.exp(theta[0]), jnp.exp(theta[1]), G_])
        return jnp.mean(((rollout(p) - data) / scale) ** 2)

    grad = jax.jit(jax.value_and_grad(loss))
    theta = jnp.log(jnp.array([0.5 * M_, 0.6 * J_]))
    m1, v1 = jnp.zeros(2), jnp.zeros(2)
    lr, b1, b2 = 0.1, 0.9, 0.999
    iters = 0
    for k in range(1, 101):
        val, gr = grad(theta)
        m1 = b1 * m1 + (1 - b1) * gr
        v1 = b2 * v1 + (1 - b2) * gr**2
        theta = theta - lr * (m1 / (1 - b1**k)) / (jnp.sqrt(v1 / (1 - b2**k)) + 1e-12)
        iters = k
        m_est, J_est = float(jnp.exp(theta[0])), float(jnp.exp(theta[1]))
        if abs(m_est / M_ - 1) < 1e-3 and abs(J_est / J_ - 1) < 1e-3:
            break
    m_est, J_est = float(jnp.exp(theta[0])), float(jnp.exp(theta[1]))
    print(f"JAX after {iters} Adam iterations: m = {m_est:.5f} ({m_est / M_ - 1:+.2e}), J = {J_est:.6f} ({J_est / J_ - 1:+.2e})")
    assert abs(m_est / M_ - 1) < 0.01 and abs(J_est / J_ - 1) < 0.01
    # ode_fn composes with vmap and jit.
    ys = jnp.zeros((4, 6))
    out = jax.vmap(lambda y: mod.ode_fn(0.0, y, mod.default_args()))(ys)
    assert out.shape == (4, 6)
