"""An independent scipy model of the spacecraft (Eqs. 1-4, 9) and its voltage-driven wheels, for checking
both the FMU and the firmware. Written from the equations, sharing no code with either."""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

PAPER_I0 = np.array([[87.212, -0.2237, -0.2237], [-0.2237, 86.067, -0.2237], [-0.2237, -0.2237, 114.562]])
PAPER_BETA = np.array([0.64278761, 0.44227597, 0.44227597, 0.44227597])
PAPER_OMEGA = np.array([0.01, 0.005, 0.001])
IA = 0.05
K_M, R_W, I_MAX, V_BUS = 0.04, 2.0, 5.0, 28.0
OMEGA_MAX = 6000 * np.pi / 30


def wheel_torque(voltage, W, friction=(0.0, 0.0, 0.5), current_limit=I_MAX):
    coulomb, viscous, speed = friction
    v = np.clip(voltage, -V_BUS, V_BUS)
    current = np.clip((v - K_M * W) / R_W, -current_limit, current_limit)
    return K_M * current - coulomb * np.tanh(W / speed) - viscous * W


def rhs(I0, torque_of, external=None):
    """d/dt (beta, omega, Omega) with wheel torque torque_of(Omega)."""
    J = I0 - IA * np.eye(3)
    external = np.zeros(3) if external is None else external

    def f(_t, y):
        beta, w, W = y[:4], y[4:7], y[7:10]
        tau = torque_of(W)
        h = I0 @ w + IA * W
        w_dot = np.linalg.solve(J, np.cross(h, w) - tau + external)
        beta_dot = np.concatenate([[-0.5 * w @ beta[1:]], 0.5 * (beta[0] * w + np.cross(beta[1:], w))])
        return np.concatenate([beta_dot, w_dot, tau / IA - w_dot])

    return f


def hold_step(y, t0, dt, torque_of, I0=PAPER_I0, external=None):
    """Integrate one zero-order-hold interval with tight DOP853 tolerances."""
    sol = solve_ivp(rhs(I0, torque_of, external), (t0, t0 + dt), y, method="DOP853", rtol=1e-12, atol=1e-14)
    y = sol.y[:, -1]
    y[:4] /= np.linalg.norm(y[:4])
    return y


def paper_state() -> np.ndarray:
    return np.concatenate([PAPER_BETA, PAPER_OMEGA, np.zeros(3)])
