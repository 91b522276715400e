"""The Python face of flexarm: each result against an independent computation in numpy
(RNEA columns against CRBA, inverse after forward dynamics, finite differences of the end
point, the trace's own arrays for its metrics), errors as typed exceptions, sweeps
deterministic at any number of workers."""

import os
import pathlib

import numpy as np
import pytest

import flexarm

ROOT = pathlib.Path(__file__).resolve().parents[3]
MODELS = ROOT / "models"
SCENARIOS = MODELS / "scenarios"
SHIPPED = sorted(p for p in MODELS.glob("*.ron"))
RNG = np.random.default_rng(5)


def test_every_shipped_model_loads_with_its_sizes():
    assert len(SHIPPED) >= 9
    for p in SHIPPED:
        m = flexarm.Model.from_file(p)
        assert m.nv == m.n + m.m
        assert len(m.coordinate_names) == m.nv
        assert m.stiffness.shape == (m.m,)
        assert m.total_mass > 0
        assert m.name in m.summary()
        if m.m > 0:  # the lowest mode in the summary is the first of Dynamics.modes at that pose
            hz, _ = flexarm.Dynamics(m).modes(np.zeros(m.nv))
            line = [l for l in m.summary().splitlines() if l.startswith("lowest flexible mode")][0]
            assert f"{hz[0]:.3f} Hz with the joints locked" in line, line


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_crba_equals_rnea_columns_and_forward_inverts_inverse(path):
    m = flexarm.Model.from_file(path)
    d = flexarm.Dynamics(m)
    x = RNG.uniform(-1, 1, m.nv) * np.r_[np.ones(m.n), 0.05 * np.ones(m.m)]
    v = RNG.uniform(-1, 1, m.nv)
    M = d.mass_matrix(x)
    assert np.allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0
    # RNEA (no armature) column by column: A e_i = rnea(x, 0, e_i) - rnea(x, 0, 0); armature on the q diagonal.
    zero = np.zeros(m.nv)
    g = d.rnea(x, zero, zero)
    cols = np.column_stack([d.rnea(x, zero, np.eye(m.nv)[i]) - g for i in range(m.nv)])
    diff = M - cols
    assert np.allclose(diff - np.diag(np.diag(diff)), 0, atol=1e-9 * np.abs(M).max())
    assert np.allclose(g, d.gravity(x), atol=1e-12)
    tau = RNG.uniform(-5, 5, m.n)
    a = d.forward_dynamics(x, v, tau)
    back = d.inverse_dynamics(x, v, a)
    scale = 1 + np.abs(back).max()
    assert np.allclose(back[: m.n], tau, atol=1e-9 * scale)
    assert np.allclose(back[m.n :], 0, atol=1e-9 * scale)
    # The Coriolis matrix: C(x, v) v is the velocity part of the bias.
    assert np.allclose(d.coriolis_matrix(x, v) @ v, d.bias(x, v) - d.gravity(x), atol=1e-9 * (1 + np.abs(d.bias(x, v)).max()))


def test_jacobian_and_jdot_v_against_finite_differences():
    m = flexarm.Model.from_file(MODELS / "puma560_flex.ron")
    d = flexarm.Dynamics(m)
    x = RNG.uniform(-1, 1, m.nv) * 0.5
    v = RNG.uniform(-1, 1, m.nv)
    h = 1e-6
    J = d.jacobian(x)
    fd = np.column_stack([(d.end_point(x + h * e) - d.end_point(x - h * e)) / (2 * h) for e in np.eye(m.nv)])
    assert np.allclose(J, fd, atol=1e-6)
    Jdv = (d.jacobian(x + h * v) - d.jacobian(x - h * v)) / (2 * h) @ v
    assert np.allclose(d.jdot_v(x, v), Jdv, atol=1e-5)


def test_results_into_out_arrays():
    """out=: the result written into the caller's array (C or F order), which is returned; equal
    to the new-array result; a wrong shape, dtype, dimension or a read-only array is refused."""
    m = flexarm.Model.from_file(MODELS / "puma560_flex.ron")
    d = flexarm.Dynamics(m)
    x, v, a = RNG.uniform(-1, 1, m.nv), RNG.uniform(-1, 1, m.nv), RNG.uniform(-1, 1, m.nv)
    tau = RNG.uniform(-1, 1, m.n)
    calls = {
        "mass_matrix": (x,), "bias": (x, v), "gravity": (x,), "coriolis_matrix": (x, v), "rnea": (x, v, a),
        "inverse_dynamics": (x, v, a), "forward_dynamics": (x, v, tau), "end_point": (x,), "jacobian": (x,),
        "jdot_v": (x, v),
    }
    for name, args in calls.items():
        f = getattr(d, name)
        fresh = f(*args)
        for order in "CF":
            out = np.full(fresh.shape, np.nan, order=order)
            got = f(*args, out=out)
            assert got is out and np.array_equal(out, fresh), name
        with pytest.raises(ValueError, match="out: expected shape"):
            f(*args, out=np.zeros(fresh.shape[:-1] + (fresh.shape[-1] + 1,)))
        with pytest.raises(ValueError, match="out: expected a"):
            f(*args, out=np.zeros(fresh.shape, dtype=np.float32))
        with pytest.raises(ValueError, match="out: expected a"):
            f(*args, out=np.zeros(fresh.shape + (1,)))
        ro = np.zeros(fresh.shape)
        ro.flags.writeable = False
        with pytest.raises(ValueError, match="out: the array is read-only"):
            f(*args, out=ro)
        assert np.all(ro == 0)


def test_arrays_in_any_order_and_bad_shapes_are_refused():
    m = flexarm.Model.from_file(MODELS / "bodur_sezer_2link.ron")
    d = flexarm.Dynamics(m)
    x = np.asfortranarray(np.array([[0.1, 0.2, 0.0]]))[0]
    assert np.allclose(d.mass_matrix(x), d.mass_matrix([0.1, 0.2, 0.0]))
    with pytest.raises(ValueError, match=r"x: expected shape \(3,\)"):
        d.mass_matrix([0.1, 0.2])
    with pytest.raises(ValueError, match="tau"):
        d.forward_dynamics(x, x, [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="not finite"):
        d.gravity([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"x\[2\] = inf"):
        d.end_point([0.0, 0.0, np.inf])
    with pytest.raises(TypeError, match="x: expected 3 real numbers"):
        d.mass_matrix(["a", "b", "c"])
    with pytest.raises(TypeError, match="v: expected 3 real numbers"):
        d.bias(x, np.array([1 + 2j, 0, 0]))
    with pytest.raises(ValueError, match=r"a: expected shape \(3,\)"):
        d.rnea(x, x, np.zeros((3, 1)))


def test_modes_of_the_papers_arm():
    m = flexarm.Model.from_file(MODELS / "bodur_sezer_2link.ron")
    d = flexarm.Dynamics(m)
    hz, shapes = d.modes([0.0, 0.0, 0.0])
    # One spring, hub locked: omega^2 = K_s / A_dd.
    A = d.mass_matrix([0.0, 0.0, 0.0])
    assert np.isclose(hz[0], np.sqrt(m.stiffness[0] / A[2, 2]) / (2 * np.pi), rtol=1e-12)
    assert shapes.shape == (1, 1)


def test_errors_are_typed_and_name_the_file_or_field():
    with pytest.raises(flexarm.ModelError, match="nowhere.ron"):
        flexarm.Model.from_file("/nowhere.ron")
    with pytest.raises(flexarm.ModelError):
        flexarm.Model.from_strings("<robot name='x'/>", "not ron")
    with pytest.raises(flexarm.ScenarioError, match="nowhere"):
        flexarm.Scenario.load("/nowhere/scenario.ron")
    s = flexarm.Scenario.load(SCENARIOS / "adaptive.ron")
    before = s.to_ron()
    with pytest.raises(flexarm.ScenarioError, match="forgeting"):
        s.set("controller.forgeting", 0.9)
    with pytest.raises(flexarm.ScenarioError, match="T"):
        s.set("T", -1.0)
    assert s.to_ron() == before, "a refused edit changes nothing"
    assert issubclass(flexarm.ModelError, flexarm.FlexarmError)


def test_a_run_returns_arrays_whose_metrics_it_recomputes():
    s = flexarm.Scenario.load(SCENARIOS / "adaptive.ron")
    tr = s.run()
    k = len(tr)
    assert tr.x.shape == (k, 3) and tr.p.shape == (k, 2) and tr.tau.shape == (k, 2)
    assert np.allclose(tr.t, np.arange(k) * s.T)
    on_path = tr.t <= tr.trajectory_duration + 1e-9
    err = np.linalg.norm(tr.pd - tr.p, axis=1)[on_path].max()
    assert err == pytest.approx(tr.metrics["max_pos_err_m"], rel=1e-12)
    assert tr.metrics["scenario"] == "adaptive" and tr.metrics["diverged"] is False
    assert tr.divergence is None
    assert tr.diag.shape[0] == k
    # An edit changes the run as the same edit of the file does.
    s.set("T", 0.004).set("controller.forgetting", 0.95)
    assert s.T == 0.004
    tr2 = s.run()
    assert len(tr2) != k
    assert tr2.metrics["max_pos_err_m"] != tr.metrics["max_pos_err_m"]


def test_a_sweep_is_the_same_at_any_number_of_workers():
    s = flexarm.Scenario.load(SCENARIOS / "collocated.ron")
    s.set("trajectory.duration", 1.0).set("hold_after", 0.5)
    f = {"stiffness_scale": (0.7, 1.3), "tip_payload_kg": (0.0, 0.5), "sensor_noise_std": (0.0, 1e-4)}
    one = flexarm.sweep(s, f, samples=6, seed=3, workers=1)
    two = flexarm.sweep(s, f, samples=6, seed=3, workers=2)
    assert one == two
    assert [r["index"] for r in one] == list(range(6))
    assert all(0.7 <= r["stiffness_scale"] <= 1.3 for r in one)
    assert len({r["stiffness_scale"] for r in one}) == 6
    other = flexarm.sweep(s, f, samples=6, seed=4, workers=2)
    assert other != one
    bad = flexarm.sweep(s, {"stiffness_scale": (-2.0, -1.0)}, samples=1, seed=1)
    assert "stiffness_scale" in bad[0]["error"]


def test_the_examples_run():
    """Every script in examples/python, and every code cell of its notebooks in order, runs."""
    import json

    ex = ROOT / "examples" / "python"
    scripts = sorted(ex.glob("*.py"))
    notebooks = sorted(ex.glob("*.ipynb"))
    assert scripts and notebooks, "examples/python has scripts and notebooks"
    sources = [(p, p.read_text()) for p in scripts]
    for nb in notebooks:
        cells = [c for c in json.loads(nb.read_text())["cells"] if c["cell_type"] == "code"]
        assert cells, nb
        sources.append((nb, "\n\n".join("".join(c["source"]) for c in cells)))
    for p, text in sources:
        code = compile(text, str(p), "exec")
        env = {"__name__": "__main__", "__file__": str(p)}
        cwd = os.getcwd()
        try:
            os.chdir(ROOT)
            exec(code, env)
        finally:
            os.chdir(cwd)


@pytest.mark.parametrize("name", ["adaptive", "noncollocated", "collocated_static", "puma560_3j_computed_torque"])
def test_a_controller_in_a_users_loop_gives_the_simulators_torques(name):
    """Fed the states the simulator recorded, the controller stepped from Python returns the
    torques the simulator applied, bitwise (noise-free sensors, ideal tachometers)."""
    s = flexarm.Scenario.load(SCENARIOS / f"{name}.ron")
    tr = s.run()
    ctl = s.controller()
    assert ctl.period == s.T and ctl.command == "torque"
    n = tr.n
    for k in range(len(tr)):
        tau = ctl.step(k, tr.q[k], tr.delta[k], tr.p_meas[k], qdot=tr.v[k, :n])
        assert np.array_equal(tau, tr.tau[k]), f"{name}: sample {k}: {tau} vs {tr.tau[k]}"
    assert ctl.report()["degraded"] is False
    with pytest.raises(ValueError, match="q: expected shape"):
        ctl.step(0, np.zeros(n + 1), tr.delta[0], tr.p_meas[0])
    # reset: the first step again gives the first torque.
    ctl.reset()
    assert np.array_equal(ctl.step(0, tr.q[0], tr.delta[0], tr.p_meas[0], qdot=tr.v[0, :n]), tr.tau[0])
    prev, now, nxt = ctl.reference(5)
    assert np.array_equal(now, tr.pd[5])


class Wrapped:
    """A Python controller that calls the scenario's built-in controller with the measurement it
    is given: what `Scenario.run(controller=...)` promises it can do."""

    def __init__(self, scenario):
        self.inner = scenario.controller()
        self.resets = 0

    def reset(self):
        self.resets += 1
        self.inner.reset()

    def step(self, k, m):
        return self.inner.step(k, m.q, m.delta, m.p, m.qdot, m.wrench, m.desired, m.joint_desired)


@pytest.mark.parametrize(
    "name", ["collocated", "noncollocated", "adaptive", "puma560_3j_computed_torque", "puma560_rmfc", "adaptive_robust"]
)
def test_a_python_controller_in_the_loop_gives_the_built_in_run(name):
    """The built-in law called from a Python controller in flexarm's loop gives the built-in run
    bitwise: the same sample timing, measurement (sensor noise included), reference and plant."""
    s = flexarm.Scenario.load(SCENARIOS / f"{name}.ron")
    ref = s.run()
    c = Wrapped(s)
    tr = s.run(controller=c)
    assert c.resets >= 1 and tr.controller == "Wrapped"
    assert len(tr) == len(ref)
    for a in ("x", "v", "tau", "p", "p_meas", "pd"):
        assert np.array_equal(getattr(tr, a), getattr(ref, a)), f"{name}: {a}"


@pytest.mark.parametrize(
    "name", ["collocated", "adaptive", "puma560_3j_computed_torque", "puma560_rmfc", "adaptive_robust", "noncollocated_robust"]
)
def test_a_plant_stepped_with_the_built_in_controllers_torques_gives_the_run(name):
    """Your own loop around `Scenario.plant()`: stepped with the built-in controller's torques it
    records the built-in run bitwise. The plant gives the raw sensors; a scenario's observer
    (`noncollocated_robust`: an extended Kalman filter) is part of `Scenario.controller()`."""
    s = flexarm.Scenario.load(SCENARIOS / f"{name}.ron")
    ref = s.run()
    plant, ctl = s.plant(), s.controller()
    m = plant.reset()
    while not plant.done:
        m = plant.step(ctl.step(m.k, m.q, m.delta, m.p, m.qdot, m.wrench, m.desired, m.joint_desired))
    tr = plant.trace()
    assert tr.controller == "user" and len(tr) == len(ref) and plant.divergence is None
    for a in ("x", "v", "tau", "p", "p_meas", "pd"):
        assert np.array_equal(getattr(tr, a), getattr(ref, a)), f"{name}: {a}"
    x, v = plant.state
    assert x.shape == (plant.trace().n + plant.trace().m,) and plant.t == pytest.approx(len(ref) * s.T)
    with pytest.raises(flexarm.ScenarioError, match="the run has ended"):
        plant.step(np.zeros(tr.n))
    # reset starts again (the sensor noise from its seed); a given start state is taken.
    m0 = plant.reset()
    assert plant.k == 0 and not plant.done and np.array_equal(m0.p, ref.p_meas[0])
    with pytest.raises(ValueError, match="tau: expected shape"):
        plant.step(np.zeros(tr.n + 1))


def test_a_plant_from_a_given_state_and_a_diverging_loop():
    s = flexarm.Scenario.load(SCENARIOS / "collocated.ron")
    plant = s.plant(x0=[-0.8, 1.6, 0.0])
    x, v = plant.state
    assert np.array_equal(x, [-0.8, 1.6, 0.0]) and np.array_equal(v, np.zeros(3))
    # A large constant torque throws the arm out: the plant ends the run and says why.
    while not plant.done:
        plant.step(np.array([400.0, 400.0]))
    assert plant.divergence is not None and len(plant.trace()) < 1201
    with pytest.raises(flexarm.ScenarioError, match="beyond|non-finite"):
        plant.step(np.zeros(2))
    with pytest.raises(flexarm.ScenarioError, match="initial"):
        s.plant(x0=[0.0, 0.0])


def test_a_python_controller_that_raises_stops_the_run_with_its_exception_and_the_trace():
    s = flexarm.Scenario.load(SCENARIOS / "collocated.ron")
    inner = Wrapped(s)

    class Fails:
        def reset(self):
            inner.reset()

        def step(self, k, m):
            if k == 7:
                raise RuntimeError("the user's controller fails at 7")
            return inner.step(k, m)

    with pytest.raises(RuntimeError, match="fails at 7") as e:
        s.run(controller=Fails())
    tr = e.value.trace
    assert isinstance(tr, flexarm.Trace) and len(tr) == 8
    assert np.isnan(tr.tau[7]).all() and np.isfinite(tr.tau[:7]).all()
    # The samples before it are the built-in run's.
    ref = s.run()
    assert np.array_equal(tr.x, ref.x[:8])

    class WrongSize:
        def step(self, k, m):
            return np.zeros(3)

    with pytest.raises(ValueError, match="return value: expected shape \\(2,\\)"):
        s.run(controller=WrongSize())

    class NoStep:
        pass

    with pytest.raises(AttributeError, match="step"):
        s.run(controller=NoStep())


@pytest.mark.parametrize(
    "name, spec",
    [
        (
            "collocated",
            {"kind": "Collocated", "pole": {"Continuous": -20.0}, "static_compensation": False, "ik_seed": [0.0, 1.0]},
        ),
        ("puma560_3j_computed_torque", {"ComputedTorque": {"s": -20.0, "simplified": False}}),
        ("adaptive", None),
    ],
)
def test_a_controller_from_a_dict_spec_gives_the_scenarios_torques(name, spec):
    """A controller built from a spec dict on the model alone (no scenario), fed the recorded
    states and the scenario's reference, returns the simulator's torques bitwise; the same spec
    as RON text builds the same controller."""
    s = flexarm.Scenario.load(SCENARIOS / f"{name}.ron")
    tr = s.run()
    own = s.controller()
    if spec is None:  # the adaptive law: its spec as RON text, cut from the scenario's text
        spec = _ron_field(s.to_ron(), "controller")
    ctl = flexarm.controller(spec, s.model, s.T)
    n = tr.n
    for k in range(len(tr)):
        jd = own.joint_reference(k) if ctl.wants_joint_reference else None
        tau = ctl.step(k, tr.q[k], tr.delta[k], tr.p_meas[k], qdot=tr.v[k, :n], desired=own.reference(k), joint_desired=jd)
        assert np.array_equal(tau, tr.tau[k]), f"{name}: sample {k}: {tau} vs {tr.tau[k]}"
    with pytest.raises(ValueError, match="desired: this controller was built from a spec"):
        ctl.step(0, tr.q[0], tr.delta[0], tr.p_meas[0])


def _ron_field(text: str, field: str) -> str:
    """The RON text of a top-level struct field: from after `field:` to its closing parenthesis."""
    start = text.index(f"{field}:") + len(field) + 1
    depth = 0
    for i in range(start, len(text)):
        if text[i] in "([":
            depth += 1
        elif text[i] in ")]":
            depth -= 1
            if depth == 0:
                return text[start : i + 1].strip()
    raise ValueError(f"{field}: unbalanced")


def test_a_dict_spec_is_checked_like_a_file():
    s = flexarm.Scenario.load(SCENARIOS / "collocated.ron")
    ok = {"kind": "Collocated", "pole": {"Continuous": -20.0}, "static_compensation": False}
    assert flexarm.controller(ok, s.model, s.T).name
    with pytest.raises(flexarm.ScenarioError, match="unknown field `pol`"):
        flexarm.controller({"kind": "Collocated", "pol": {"Continuous": -20.0}, "static_compensation": False}, s.model, s.T)
    with pytest.raises(flexarm.ScenarioError, match="missing field `static_compensation`"):
        flexarm.controller({"kind": "Collocated", "pole": {"Continuous": -20.0}}, s.model, s.T)
    with pytest.raises(flexarm.ScenarioError, match="Colocated"):
        flexarm.controller(dict(ok, kind="Colocated"), s.model, s.T)
    with pytest.raises(flexarm.ScenarioError, match="controller.pole"):
        flexarm.controller(dict(ok, pole={"Discrete": 1.2}), s.model, s.T)
    with pytest.raises(flexarm.ScenarioError, match="T"):
        flexarm.controller(ok, s.model, 0.0)
    with pytest.raises(ValueError, match="ik_seed: expected shape"):
        flexarm.controller(ok, s.model, s.T, ik_seed=[0.0])
    with pytest.raises(flexarm.ScenarioError, match="controller spec"):
        flexarm.controller("Collocated(pole: Continuous(-20.0)", s.model, s.T)  # RON text, unbalanced
    with pytest.raises(TypeError, match="spec"):
        flexarm.controller(42, s.model, s.T)
    ct = flexarm.controller({"kind": "ComputedTorque", "s": -20.0, "simplified": False}, s.model, s.T)
    n, m, dim = ct.n, ct.m, ct.dim
    z = np.zeros(dim)
    with pytest.raises(ValueError, match="joint_desired"):
        ct.step(0, np.zeros(n), np.zeros(m), z, desired=(z, z, z))


def test_a_scenario_takes_its_controller_as_a_dict():
    """set("controller", dict) writes the spec as RON: the same spec as the file gives the same
    run bitwise; another pole another run; a refused spec leaves the scenario unchanged."""
    s = flexarm.Scenario.load(SCENARIOS / "collocated.ron").set("trajectory.duration", 1.0).set("hold_after", 0.2)
    base = s.run()
    spec = {"kind": "Collocated", "pole": {"Continuous": -20.0}, "static_compensation": False, "ik_seed": [0.0, 1.0]}
    same = s.set("controller", spec).run()
    assert np.array_equal(same.tau, base.tau)
    faster = s.set("controller", dict(spec, pole={"Continuous": -40.0})).run()
    assert not np.array_equal(faster.tau, base.tau)
    before = s.to_ron()
    with pytest.raises(flexarm.ScenarioError):
        s.set("controller", dict(spec, pole={"Discrete": 1.5}))
    assert s.to_ron() == before
    with pytest.raises(TypeError, match="only for the field 'controller'"):
        s.set("T", {"x": 1})


def test_a_scenario_pickles_with_its_edits():
    import pickle

    s = flexarm.Scenario.load(SCENARIOS / "adaptive.ron").set("T", 0.004)
    t = pickle.loads(pickle.dumps(s))
    assert t.T == 0.004 and t.to_ron() == s.to_ron() and t.path == s.path


def test_a_shard_is_its_rows_of_the_sweep():
    s = flexarm.Scenario.load(SCENARIOS / "collocated.ron").set("trajectory.duration", 0.5).set("hold_after", 0.2)
    f = {"stiffness_scale": (0.7, 1.3), "sensor_noise_std": (0.0, 1e-4)}
    whole = flexarm.sweep(s, f, samples=7, seed=9)
    fl = flexarm._factor_list(f)
    parts = flexarm._shard(s.to_ron(), s.path, fl, 7, 9, 0, 3, 1) + flexarm._shard(s.to_ron(), s.path, fl, 7, 9, 3, 7, 2)
    assert parts == whole


def test_ray_sweep_equals_the_local_sweep():
    ray = pytest.importorskip("ray", reason="Ray is not installed (.ci/run installs it)")
    s = flexarm.Scenario.load(SCENARIOS / "collocated.ron").set("trajectory.duration", 0.5).set("hold_after", 0.2)
    f = {"stiffness_scale": (0.7, 1.3), "tip_payload_kg": (0.0, 0.5)}
    local = flexarm.sweep(s, f, samples=10, seed=11)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
    try:
        assert flexarm.ray_sweep(s, f, samples=10, seed=11, shards=3) == local
    finally:
        ray.shutdown()


def test_the_robust_adaptive_options_from_python():
    """The robust variant's scenario runs from Python under its noisy sensors, and a bad value of
    one of its `controller.robust` fields is a typed error naming the field."""
    s = flexarm.Scenario.load(SCENARIOS / "adaptive_robust.ron")
    tr = s.run()
    assert tr.divergence is None
    assert tr.metrics["diverged"] is False
    for field, value in [("controller.robust.noise_std", -1.0), ("controller.robust.dead_zone", -2.0)]:
        bad = flexarm.Scenario.load(SCENARIOS / "adaptive_robust.ron")
        with pytest.raises(flexarm.ScenarioError, match=field.replace(".", r"\.")):
            bad.set(field, value)


def test_linearize_against_central_differences():
    m = flexarm.Model.from_file(str(ROOT / "models/bodur_sezer_2link.ron"))
    dyn = flexarm.Dynamics(m)
    x, v, tau = np.array([0.3, 1.1, 0.01]), np.array([0.2, -0.1, 0.05]), np.array([1.0, 0.5])
    A, B, C, D, states, inputs, outputs = dyn.linearize(x, v, tau)
    assert states == ["q1", "q2", "delta1", "q1_dot", "q2_dot", "delta1_dot"]
    assert inputs == ["tau_q1", "tau_q2"] and outputs == ["end_point.x", "end_point.y"]
    nv = 3

    def f(s, u):
        return np.concatenate([s[nv:], dyn.forward_dynamics(s[:nv], s[nv:], u)])

    s0 = np.concatenate([x, v])
    h = 1e-6
    for j in range(2 * nv):
        e = np.zeros(2 * nv)
        e[j] = h
        col = (f(s0 + e, tau) - f(s0 - e, tau)) / (2 * h)
        assert np.allclose(A[:, j], col, rtol=1e-6, atol=1e-6), j
        if j < nv:
            cp = (dyn.end_point(x + e[:nv]) - dyn.end_point(x - e[:nv])) / (2 * h)
            assert np.allclose(C[:, j], cp, rtol=1e-7, atol=1e-9)
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        assert np.allclose(B[:, j], (f(s0, tau + e) - f(s0, tau - e)) / (2 * h), rtol=1e-6, atol=1e-6)
    assert np.all(D == 0)
    with pytest.raises(ValueError, match="unknown output `elbow`"):
        dyn.linearize(x, v, tau, outputs=["elbow"])


def test_python_control_gives_the_same_poles_zeros_and_margins():
    """The exported loop of the paper's composite law at t = 1 s, in python-control 0.10: the
    plant's poles and transmission zeros (relative 1e-8 and 1e-6), the closed loop's poles
    (1e-8), and the margins at each plant input from a dense frequency-response grid (GM within
    0.01 dB, PM within 0.01 deg, crossovers within 1e-4 relative; our sensitivity peak, read on a
    400-point grid, within 1 % below theirs on 20000 points)."""
    control = pytest.importorskip("control")
    sc = flexarm.Scenario.load(str(ROOT / "models/scenarios/noncollocated.ron"))
    d = sc.linearize(1.0)
    pe = d["plant_end_point"]
    P = flexarm.to_control(pe)

    def csort(z):
        z = np.asarray(z, dtype=complex)
        return z[np.lexsort((z.imag, np.abs(z)))]

    def ours(pairs):
        return csort([complex(a, b) for a, b in pairs])

    def same(a, b, rtol):
        a, b = csort(a), csort(b)
        assert len(a) == len(b), (a, b)
        for z in a:
            assert np.min(np.abs(b - z)) <= rtol * (1 + abs(z)), (z, b)

    same(control.poles(P), ours(pe["poles"]), 1e-8)
    assert len(pe["zeros"]) == 2
    same(control.zeros(P), ours(pe["zeros"]), 1e-6)
    cl = control.feedback(flexarm.to_control(d["plant_discrete"]), flexarm.to_control(d["controller_ss"]), sign=+1)
    same(control.poles(cl), ours(d["closed_loop_poles_z"]), 1e-8)
    T = d["T"]
    w = np.logspace(np.log10(1e-3 * np.pi / T), np.log10(0.999 * np.pi / T), 20000)
    for L, m in zip(d["loop_at_input"], d["loop_at_a_time"]):
        frd = control.FrequencyResponseData(flexarm.to_control(L), w)
        gm, pm, sm, wpc, wgc, wms = control.stability_margins(frd, returnall=True)
        gms = sorted(zip(wpc, 20 * np.log10(gm)))
        mine = sorted((c["hz"] * 2 * np.pi, c["gain_margin_db"]) for c in m["phase_crossovers"])
        assert len(gms) == len(mine), (gms, mine)
        for (w1, g1), (w2, g2) in zip(gms, mine):
            assert abs(g1 - g2) < 0.01 and abs(w1 - w2) < 1e-4 * w1
        pms = sorted(zip(wgc, pm))
        mine = sorted((c["hz"] * 2 * np.pi, c["phase_margin_deg"]) for c in m["gain_crossovers"])
        assert len(pms) == len(mine), (pms, mine)
        for (w1, p1), (w2, p2) in zip(pms, mine):
            assert abs(p1 - p2) < 0.01 and abs(w1 - w2) < 1e-4 * w1
        theirs = 1 / np.min(sm)
        assert m["sensitivity_peak"] <= theirs * (1 + 1e-9) and m["sensitivity_peak"] > 0.99 * theirs


def test_state_space_helper_names_the_signals():
    control = pytest.importorskip("control")
    m = flexarm.Model.from_file(str(ROOT / "models/bodur_sezer_2link.ron"))
    s = flexarm.Dynamics(m).state_space([0.3, 1.2, 0.0], [0, 0, 0], [0, 0], outputs=["q1", "end_point"])
    assert isinstance(s, control.StateSpace)
    assert s.input_labels == ["tau_q1", "tau_q2"] and s.output_labels == ["q1", "end_point_x", "end_point_y"]


def test_an_observer_scenario_reads_and_records_its_estimate():
    """`noncollocated_robust`: the composite law behind an extended Kalman filter. The estimate is
    in the diagnostics (`xhat.*`), within half the sensors' noise of the true coordinates; the raw
    end-point reading stays in `p_meas`."""
    s = flexarm.Scenario.load(SCENARIOS / "noncollocated_robust.ron")
    tr = s.run()
    names = list(tr.diag_names)
    i = names.index("xhat.q1")
    nv = tr.n + tr.m
    assert names[i : i + 2 * nv] == ["xhat.q1", "xhat.q2", "xhat.delta1", "xhat.q1_dot", "xhat.q2_dot", "xhat.delta1_dot"]
    est = tr.diag[20:, i : i + nv]
    err = np.sqrt(np.mean((est - tr.x[20:]) ** 2))
    raw = np.sqrt(np.mean((tr.p_meas - tr.p) ** 2))
    assert 1.5e-4 < raw < 2.5e-4, raw
    assert err < 0.5 * 2e-4, err
    with pytest.raises(flexarm.ScenarioError, match="observer.accel_std_q"):
        s.set("observer", "Some(Kalman((accel_std_q: -0.1, accel_std_delta: 1.0)))")
    with pytest.raises(flexarm.ScenarioError, match="sensors.strain_gauges"):
        s.set("sensors.strain_gauges", "Some((stations: [1.5]))")
    s.set("observer", "Some(Luenberger((pole: Discrete(0.8))))")
    assert s.run().divergence is None
