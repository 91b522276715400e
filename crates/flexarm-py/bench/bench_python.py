"""flexarm from Python, measured: per-call times of the mass matrix, RNEA and forward dynamics
against Pinocchio's Python bindings on the same URDFs, a 6-s adaptive run from Python against the
same run timed in Rust, sweep throughput at 1 and 2 threads and through Ray (local), and what
the Python-controller path adds per sample (`--controller-only`: that alone, without Pinocchio).

Run by `cargo xtask bench-python` (an interpreter with both flexarm and Pinocchio: the
bench-compare venv under target/pinvenv, flexarm's sources on the path); prints one JSON object.
"""

import json
import pathlib
import statistics
import sys
import time
import timeit

import numpy as np

import flexarm

ROOT = pathlib.Path(__file__).resolve().parents[3]
REPS = 7


def per_call(fn, number):
    """Median over REPS repeats of the per-call time (s) of `number` calls."""
    return statistics.median(t / number for t in timeit.repeat(fn, number=number, repeat=REPS))


def kernels():
    import pinocchio as pin

    out = []
    for name in ["bodur_sezer_2link", "puma560"]:
        m = flexarm.Model.from_file(ROOT / "models" / f"{name}.ron")
        d = flexarm.Dynamics(m)
        rng = np.random.default_rng(1)
        x = rng.uniform(-1, 1, m.nv)
        v = rng.uniform(-1, 1, m.nv)
        a = rng.uniform(-1, 1, m.nv)
        tau = rng.uniform(-1, 1, m.n)
        pm = pin.buildModelFromUrdf(str(ROOT / "target" / "bench_compare" / f"{name}.urdf"))
        pm.gravity.linear = np.array([0.0, -9.81, 0.0]) if name == "bodur_sezer_2link" else np.array([0.0, 0.0, -9.81])
        pd = pm.createData()
        q, qv, qa = x.copy(), v.copy(), a.copy()
        qt = np.zeros(pm.nv)
        qt[: m.n] = tau
        number = 20000
        M_out, r_out, a_out = np.empty((m.nv, m.nv)), np.empty(m.nv), np.empty(m.nv)
        into = {
            "mass_matrix": per_call(lambda: d.mass_matrix(x, out=M_out), number),
            "rnea": per_call(lambda: d.rnea(x, v, a, out=r_out), number),
            "forward_dynamics": per_call(lambda: d.forward_dynamics(x, v, tau, out=a_out), number),
        }
        rows = {
            "mass_matrix": (per_call(lambda: d.mass_matrix(x), number), per_call(lambda: pin.crba(pm, pd, q), number)),
            "rnea": (per_call(lambda: d.rnea(x, v, a), number), per_call(lambda: pin.rnea(pm, pd, q, qv, qa), number)),
            "forward_dynamics": (
                per_call(lambda: d.forward_dynamics(x, v, tau), number),
                per_call(lambda: pin.aba(pm, pd, q, qv, qt), number),
            ),
        }
        for k, (f, p) in rows.items():
            out.append(
                {
                    "model": name,
                    "kernel": k,
                    "flexarm_us": f * 1e6,
                    "pinocchio_us": p * 1e6,
                    "ratio": f / p,
                    "flexarm_out_us": into[k] * 1e6,
                    "ratio_out": into[k] / p,
                }
            )
    return out


def adaptive_run():
    path = ROOT / "models" / "scenarios" / "adaptive.ron"
    sc = flexarm.Scenario.load(path)
    sc.run()  # warm
    py = []
    for _ in range(REPS):
        t0 = time.perf_counter()
        sc.run()
        py.append(time.perf_counter() - t0)
    rust = flexarm._native.time_run_in_rust(str(path), REPS)
    return {"python_s": statistics.median(py), "rust_s": statistics.median(rust), "ratio": statistics.median(py) / statistics.median(rust)}


class _Pd:
    """A joint PD with gravity held at the start: the Python controller of the overhead measurement."""

    def __init__(self, tau0, q0):
        self.tau0, self.q0 = np.asarray(tau0, dtype=float), np.asarray(q0, dtype=float)

    def step(self, k, y):
        return self.tau0 + 400.0 * (self.q0 - y.q) - 40.0 * y.qdot


def python_controller():
    """What the Python-controller path (`Scenario.run(controller=obj)`) adds per sample beyond the
    Python function itself: (the run's time - the plant's share - the function's own time) / N.
    The plant's share is the built-in run's time minus its controller steps' (timed in Rust: the
    trace's `us_per_step`); the function's own time is `obj.step(k, y)` called from Python on one
    measurement. The paper's arm (`collocated.ron`'s plant and path, started from the state its
    static-equilibrium start finds, so that no run solves for it), median of REPS runs."""
    path = ROOT / "models" / "scenarios" / "collocated.ron"
    tr0 = flexarm.Scenario.load(path).run()
    sc = flexarm.Scenario.load(path)
    x0 = ", ".join(repr(float(v)) for v in tr0.x[0])
    v0 = ", ".join("0.0" for _ in tr0.x[0])
    sc.set("initial", f"Given(x: [{x0}], v: [{v0}])")
    ctl = _Pd(tr0.tau[0], tr0.q[0])
    builtin, ours = [], []
    for _ in range(REPS):
        t0 = time.perf_counter()
        tr = sc.run()
        builtin.append((time.perf_counter() - t0, tr.metrics["us_per_step"] * 1e-6 * len(tr)))
        t0 = time.perf_counter()
        mine = sc.run(controller=ctl)
        ours.append(time.perf_counter() - t0)
    N = len(mine)
    assert mine.divergence is None and N == len(tr0)
    plant = statistics.median(w - c for w, c in builtin) / N
    y = sc.plant().reset()
    fn = per_call(lambda: ctl.step(0, y), 20000)
    run = statistics.median(ours) / N
    return {
        "samples": N,
        "run_us_per_sample": run * 1e6,
        "plant_us_per_sample": plant * 1e6,
        "function_us": fn * 1e6,
        "overhead_us_per_sample": (run - plant - fn) * 1e6,
    }


def sweeps():
    sc = flexarm.Scenario.load(ROOT / "models" / "scenarios" / "adaptive.ron")
    f = {"stiffness_scale": (0.7, 1.3), "tip_payload_kg": (0.0, 0.5)}
    n = 80
    out = {"samples": n}
    for w in (1, 2):
        ts = []
        for _ in range(3):  # median of 3 sweeps
            t0 = time.perf_counter()
            flexarm.sweep(sc, f, samples=n, seed=1, workers=w)
            ts.append(time.perf_counter() - t0)
        out[f"runs_per_s_{w}_threads"] = n / statistics.median(ts)
    out["speedup_2_vs_1"] = out["runs_per_s_2_threads"] / out["runs_per_s_1_threads"]
    try:
        import ray

        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        flexarm.ray_sweep(sc, f, samples=4, seed=2, shards=2)  # warm the workers
        t0 = time.perf_counter()
        flexarm.ray_sweep(sc, f, samples=n, seed=1, shards=2)
        out["runs_per_s_ray_local_2_cpus"] = n / (time.perf_counter() - t0)
        ray.shutdown()
    except ImportError:
        out["runs_per_s_ray_local_2_cpus"] = None
    return out


if __name__ == "__main__":
    if "--controller-only" in sys.argv:
        print(json.dumps({"python_controller": python_controller(), "python": sys.version.split()[0]}))
    else:
        print(
            json.dumps(
                {
                    "kernels": kernels(),
                    "adaptive_run": adaptive_run(),
                    "sweep": sweeps(),
                    "python_controller": python_controller(),
                    "python": sys.version.split()[0],
                }
            )
        )
