"""Your own controller in flexarm's loop: the collocated law (5.1)-(5.4) written here in numpy,
on the model functions of `flexarm.Dynamics` only, run through `Scenario.run(controller=...)`,
gives the built-in law's trace: proof that the loop, the sample timing and the measurement a
Python controller gets are the built-in law's."""

import pathlib

import numpy as np

import flexarm

SCENARIOS = pathlib.Path(__file__).resolve().parents[3] / "models" / "scenarios"


class Collocated:
    """Bodur & Sezer (5.1)-(5.4) without static compensation: parameters at the measured q with
    delta = 0, q^d from p^d by inverse kinematics with delta = 0 (each solve warm-started from the
    last, the first from the seed), the double pole z of (5.5) for every joint."""

    def __init__(self, model, T, z, seed):
        self.d = flexarm.Dynamics(model)
        self.n, self.m, self.T = model.n, model.m, T
        self.Z1, self.Z2 = -2.0 * z, z * z
        self.B = np.diag(model.damping)
        self.seed = np.array(seed, dtype=float)
        self.reset()

    def reset(self):
        self.started = False
        self.q_prev = None
        self.ref = None  # [q^d_(k-1), q^d_k] once started

    def ik(self, p, q0):
        """Newton on f(q, 0) = p: steps clipped to 0.5 rad, stopped at |r| <= 1e-12 (or 64 ulps
        of the target), as the IK the built-in law uses (the same iterates, the same stop)."""
        x = np.zeros(self.n + self.m)
        x[: self.n] = q0
        tol = max(1e-12, 64 * np.finfo(float).eps * (1 + np.max(np.abs(p))))
        for _ in range(51):
            r = p - self.d.end_point(x)
            if np.linalg.norm(r) <= tol:
                return x[: self.n].copy()
            J = self.d.jacobian(x)[:, : self.n]
            s = np.linalg.solve(J, r)
            ns = np.linalg.norm(s)
            if ns > 0.5:
                s *= 0.5 / ns
            x[: self.n] += s
        raise RuntimeError(f"IK did not converge for {p}")

    def step(self, k, y):
        n, T = self.n, self.T
        q = np.asarray(y.q)
        pd_prev, pd_now, pd_next = (np.asarray(a) for a in y.desired)
        if not self.started:
            self.q_prev = q.copy()
        x = np.r_[q, np.zeros(self.m)]
        v = np.r_[(q - self.q_prev) / T, np.zeros(self.m)]
        A = self.d.mass_matrix(x)[:n, :n]
        c = self.d.bias(x, v)[:n]
        self.started = True
        if self.ref is None:
            now = self.ik(pd_now, self.seed)
            self.ref = [now, now]
            self.e_prev = now - q
        prev, now = self.ref
        nxt = self.ik(pd_next, now)
        # Gains (5.4).
        apb = A + T * self.B
        K1 = (A + apb * (self.Z1 + 1.0)) / T**2
        K2 = self.B / T + apb * (self.Z2 - 1.0) / T**2
        e = now - q
        tau = c + A @ ((nxt - 2 * now + prev) / T**2) + self.B @ ((nxt - now) / T) + K1 @ e + K2 @ self.e_prev
        self.ref = [now, nxt]
        self.e_prev = e
        self.q_prev = q.copy()
        return tau


def test_the_collocated_law_written_in_python_gives_the_built_in_trace():
    path = SCENARIOS / "collocated.ron"
    assert "controller: Collocated(pole: Continuous(-20.0), static_compensation: false" in path.read_text()
    s = flexarm.Scenario.load(path)
    T = s.T
    z = 1.0 / (1.0 + 20.0 * T)  # s = -20 by z = 1/(1 - sT)
    ours = s.run(controller=Collocated(s.model, T, z, seed=[0.0, 1.0]))
    builtin = flexarm.Scenario.load(path).run()
    assert ours.divergence is None and len(ours) == len(builtin) == 1201
    dx = np.max(np.abs(ours.x - builtin.x))
    dtau = np.max(np.abs(ours.tau - builtin.tau))
    dp = np.max(np.abs(ours.p - builtin.p))
    print(f"max differences: x {dx:.1e} rad, p {dp:.1e} m, tau {dtau:.1e} N m (of {np.max(np.abs(builtin.tau)):.0f})")
    assert dx < 1e-12 and dp < 1e-12
    # Torques to 1e-11 relative: the gains (5.4), about T^-2 A, amplify the round-off of q^d.
    assert dtau < 1e-11 * np.max(np.abs(builtin.tau))
    # Not a vacuous match: a gain off by 1 % moves the trace far beyond these bounds.
    off = s.run(controller=Collocated(s.model, T, z * 1.01, seed=[0.0, 1.0]))
    assert np.max(np.abs(off.x - builtin.x)) > 1e-6
