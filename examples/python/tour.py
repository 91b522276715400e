"""A tour of flexarm from Python: the paper's arm, its dynamics, the adaptive run of Fig. 7,
and a small robustness sweep. Run from the repository root: python examples/python/tour.py
(after `maturin develop` in crates/flexarm-py, see docs/python.md)."""

import numpy as np

import flexarm

# The paper's two-link arm (Bodur & Sezer 1993, §5.1): n = 2 actual joints, m = 1 fictitious joint.
arm = flexarm.Model.from_file("models/bodur_sezer_2link.ron")
print(arm, arm.coordinate_names)
dyn = flexarm.Dynamics(arm)
x = np.array([-0.8, 1.6, 0.0])  # x = [q1, q2, delta1]
print("A(x) =\n", dyn.mass_matrix(x))
print("end point p(x) =", dyn.end_point(x), " J(x) =\n", dyn.jacobian(x))
hz, _ = dyn.modes(x)
print(f"lowest flexible mode, joints locked: {hz[0]:.3f} Hz")

# Fig. 7: the adaptive self-tuning law on the circle.
sc = flexarm.Scenario.load("models/scenarios/adaptive.ron")
tr = sc.run()
err = np.linalg.norm(tr.pd - tr.p, axis=1)
print(f"{tr}: max end-point error {err.max() * 1e3:.2f} mm, diverged: {tr.divergence is not None}")
print({k: tr.metrics[k] for k in ("max_pos_err_pct_of_path", "residual_vibration_rad", "rms_tau_nm")})

# A small sweep: the same law on plants with other springs and a tip payload.
rows = flexarm.sweep(sc, {"stiffness_scale": (0.7, 1.3), "tip_payload_kg": (0.0, 0.5)}, samples=8, seed=1)
worst = max(rows, key=lambda r: r["max_pos_err_pct_of_path"])
print(f"8 plants: worst max error {worst['max_pos_err_pct_of_path']:.2f} % of the radius at K_s x {worst['stiffness_scale']:.2f}")

try:
    import matplotlib  # optional: the figures of the tour

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(tr.t, (tr.pd - tr.p) / 0.2 * 100)
    ax[0].set_ylabel("error (% of radius)")
    ax[1].plot(tr.t, tr.delta)
    ax[1].set_ylabel("delta (rad)")
    ax[1].set_xlabel("t (s)")
    fig.savefig("target/python_tour.png")
except ImportError:
    print("matplotlib not installed: no figure")
