"""flexarm: modelling, simulation and control of flexible-link manipulators.

The Rust core (Bodur & Sezer 1993, "Adaptive control of flexible multilink manipulators";
Fu, Gonzalez & Lee, "Robotics", ch. 5) seen from Python: models from URDF + RON, the dynamics
of eq. (2.1)+(2.2) on numpy arrays, scenarios, runs (`Trace`) and seeded parameter sweeps.

Arrays: float64, any memory order, shape checked (a wrong shape raises ValueError naming the
argument). Coordinates are ordered as in eq. (2.1): x = [q; delta].
"""

from __future__ import annotations

import json
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from . import _native
from ._native import FlexarmError, ModelError, ScenarioError

__all__ = [
    "Model",
    "Dynamics",
    "Scenario",
    "Trace",
    "Controller",
    "controller",
    "sweep",
    "ray_sweep",
    "to_control",
    "FlexarmError",
    "ModelError",
    "ScenarioError",
]


def _vec(name: str, a, n: int) -> List[float]:
    raw = np.asarray(a)
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{name}: expected {n} real numbers (float64), got an array of dtype {raw.dtype}")
    arr = raw.astype(np.float64, copy=False)
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    return arr.tolist()


class Model:
    """An immutable model: bodies, `n` actual and `m` fictitious joints, end point, task space."""

    def __init__(self, native: _native.Model):
        self._m = native

    @staticmethod
    def from_file(path: str) -> "Model":
        """Loads a RON model description and the URDF it names (docs/models.md)."""
        return Model(_native.Model.from_file(str(path)))

    @staticmethod
    def from_strings(urdf: str, ron: str) -> "Model":
        """Builds a model from URDF and RON texts (the RON's `urdf` field is not read)."""
        return Model(_native.Model.from_strings(urdf, ron))

    name = property(lambda self: self._m.name)
    n = property(lambda self: self._m.n, doc="Number of actual joints q.")
    m = property(lambda self: self._m.m, doc="Number of fictitious joints delta.")
    nv = property(lambda self: self._m.nv, doc="n + m.")
    dim = property(lambda self: self._m.dim, doc="Dimension of the task coordinates p.")
    task_space = property(lambda self: self._m.task_space)
    coordinate_names = property(lambda self: list(self._m.coordinate_names))
    stiffness = property(lambda self: np.array(self._m.stiffness), doc="K_s of each fictitious joint.")
    damping = property(lambda self: np.array(self._m.damping), doc="Diagonal of B_qq: each actuator's viscous damping.")
    total_mass = property(lambda self: self._m.total_mass)

    def summary(self, x=None) -> str:
        """The model summary: bodies, joints, K_s/K_d, masses, folded links, beams, end frame, and
        the lowest flexible mode at x (default zeros) with the joints locked and free."""
        return self._m.summary(x)

    def __repr__(self) -> str:
        return f"flexarm.Model({self.name!r}, n={self.n}, m={self.m})"


class Dynamics(_native.Workspace):
    """A workspace sized once for a model: the dynamics of eq. (2.1)+(2.2) at (x, v).

    Methods (native, float64 numpy arrays read in place; any sequence of real numbers accepted):
    mass_matrix(x) (nv, nv), bias(x, v), gravity(x), coriolis_matrix(x, v) (nv, nv) with
    coriolis_matrix(x, v) @ v the velocity part of the bias, rnea(x, v, a) (no armature, springs
    or damping), inverse_dynamics(x, v, a) (the left side of (2.1)+(2.2)), forward_dynamics(x, v,
    tau) (tau: n actuator torques), end_point(x), jacobian(x) (dim, nv), jdot_v(x, v), and
    modes(x, free=False) -> (Hz, mass-normalised shapes as columns), and linearize(x, v, tau,
    outputs=None) -> (A, B, C, D, states, inputs, outputs), the exact continuous linear model
    about (x, v, tau) (forward-mode dual numbers through the dynamics; s = [x; v], outputs by
    name: a coordinate, "<name>_dot", "end_point" or "end_point.x"; default the end point)."""

    def __new__(cls, model: Model):
        return super().__new__(cls, model._m)

    def __init__(self, model: Model):
        self.model = model

    def state_space(self, x, v, tau, outputs=None):
        """The linear model of linearize() as a python-control ``StateSpace`` (continuous), with
        its state, input and output names. Needs the optional ``control`` package
        (``pip install control``)."""
        try:
            import control
        except ImportError as e:  # an optional dependency
            raise ImportError("Dynamics.state_space needs python-control: pip install control") from e
        A, B, C, D, states, inputs, outs = self.linearize(x, v, tau, outputs)
        # python-control's signal names allow no ".": end_point.x becomes end_point_x.
        return control.ss(A, B, C, D, states=states, inputs=inputs, outputs=[o.replace(".", "_") for o in outs])


class Trace:
    """A recorded run, one row per sample t_k = k T (numpy arrays)."""

    def __init__(self, native: _native.Trace):
        self._t = native
        self.t = native.t
        k = len(self.t)
        n, m, dim = native.n, native.m, native.dim
        self.n, self.m, self.dim, self.T = n, m, dim, native.T
        self.controller, self.plant = native.controller, native.plant
        self.trajectory_duration = native.trajectory_duration
        self.x = native.x.reshape(k, n + m)
        self.v = native.v.reshape(k, n + m)
        self.q, self.delta = self.x[:, :n], self.x[:, n:]
        self.p = native.p.reshape(k, dim)
        self.p_meas = native.p_meas.reshape(k, dim)
        self.pd = native.pd.reshape(k, dim)
        self.tau = native.tau.reshape(k, n)
        qd = native.qd
        self.qd = qd.reshape(k, n) if qd.size else None
        self.degraded = np.array(native.degraded, dtype=bool)
        self.estimator_reset = np.array(native.estimator_reset, dtype=bool)
        self.diag_names = list(native.diag_names)
        d = native.diag
        self.diag = d.reshape(k, len(self.diag_names)) if self.diag_names else d
        self.divergence = native.divergence
        self._metrics: Optional[Dict[str, object]] = None

    @property
    def metrics(self) -> Dict[str, object]:
        """The comparison-table metrics of report.md / summary.json `comparison` (computed once, on first use)."""
        if self._metrics is None:
            self._metrics = json.loads(self._t.metrics_json())
        return self._metrics

    def __len__(self) -> int:
        return len(self.t)

    def __repr__(self) -> str:
        return f"flexarm.Trace({self.controller} on {self.plant}, {len(self)} samples)"


class Scenario:
    """A scenario (RON, models/scenarios/): model, trajectory, controller and simulation settings."""

    def __init__(self, native: _native.Scenario):
        self._s = native

    @staticmethod
    def load(path: str) -> "Scenario":
        """Reads and validates a scenario file and the model(s) it names."""
        return Scenario(_native.Scenario.load(str(path)))

    def set(self, field: str, value) -> "Scenario":
        """Sets a field by its RON path, e.g. set("T", 0.004), set("controller.forgetting", 0.95),
        set("controller.slow", "Continuous(-30.0)"): numbers are written as RON floats, strings as
        RON text; set("controller", {"kind": "Collocated", "pole": {"Continuous": -20.0}}) replaces
        the controller by a spec given as a dict (see `controller`). Validated like a file; on
        refusal (ScenarioError) the scenario is unchanged."""
        if isinstance(value, dict):
            if field != "controller":
                raise TypeError(f"{field}: a dict is taken only for the field 'controller' (a controller spec)")
            text = _native.spec_to_ron(_spec_json(value))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            text = repr(float(value))
        else:
            text = str(value)
        self._s.set(field, text)
        return self

    name = property(lambda self: self._s.name)
    T = property(lambda self: self._s.T, doc="Sampling period (s).")
    h = property(lambda self: self._s.h, doc="RK4 step (s).")
    duration = property(lambda self: self._s.duration, doc="Duration of the path (s).")
    torque_limits = property(
        lambda self: list(self._s.torque_limits), doc="Per-joint torque limits (N m); empty: unlimited."
    )
    model = property(lambda self: Model(self._s.model))

    def to_ron(self) -> str:
        return self._s.to_ron()

    @property
    def path(self) -> str:
        """The file the scenario stands for (its model paths are relative to it)."""
        return self._s.path

    @staticmethod
    def from_ron(text: str, path: str) -> "Scenario":
        """A scenario from RON text standing for the file `path`."""
        return Scenario(_native.Scenario.from_ron(text, str(path)))

    def __reduce__(self):
        # Picklable (for Ray and multiprocessing): its text and the file it stands for.
        return (Scenario.from_ron, (self.to_ron(), self.path))

    def linearize(self, t: float = 0.0) -> Dict[str, object]:
        """The loop linearised at time ``t`` of the run: the plant exactly (dual numbers) at the
        run's state there, the controller's linear form read from its own step, the closed loop's
        poles (z) and the loop-at-a-time margins at each plant input (frequencies in Hz). The
        matrices (``plant_continuous``, ``plant_discrete``, ``controller_ss``, ``loop_at_input``)
        are numpy arrays; see ``to_control`` for python-control systems."""
        d = json.loads(self._s.linearize_json(float(t)))

        def arrays(s):
            return {k: (np.array(v, dtype=float).reshape(len(v), -1) if k in "ABCD" else v) for k, v in s.items()}

        for key in ("plant_discrete", "controller_ss"):
            d[key] = arrays(d[key])
        d["loop_at_input"] = [arrays(s) for s in d["loop_at_input"]]
        for key in ("plant_continuous", "plant_end_point"):
            pc = d[key]
            for k in "ABCD":
                pc[k] = np.array(pc[k], dtype=float).reshape(len(pc[k]), -1)
        return d

    def run(self, controller=None) -> Trace:
        """Runs the scenario (the GIL released while it runs) and returns its trace.

        With ``controller``, your own controller runs in the scenario's loop instead of the
        scenario's: any object with ``step(k, measurement) -> tau`` (n torques) and optionally
        ``reset()``, called before the run and, for a start at static equilibrium, before each
        trial step of the equilibrium solve (a controller with state needs it). ``measurement`` has the attributes ``q``, ``delta``,
        ``p``, ``qdot`` and ``wrench`` (numpy arrays; ``None`` where the scenario has no such
        sensor), ``desired`` = (p^d_(k-1), p^d_k, p^d_(k+1)) and ``joint_desired`` = (q^d_(k-1),
        q^d_k, q^d_(k+1), qdot^d_k, qddot^d_k) or ``None`` (given when the scenario's own
        controller reads it, or the path is a joint move): exactly the arguments of
        ``Controller.step``, so a built-in controller from ``controller()`` can be called inside.
        The run uses the scenario's plant, sensors, actuator stage, torque limits and divergence
        checks. An exception raised by ``step`` or ``reset`` stops the run and is raised again,
        with the trace up to that sample as its ``trace`` attribute."""
        if controller is None:
            return Trace(self._s.run())
        try:
            return Trace(self._s.run(controller))
        except Exception as e:
            t = getattr(e, "trace", None)
            if t is not None and not isinstance(t, Trace):
                e.trace = Trace(t)
            raise

    def plant(self, x0=None, v0=None) -> "Plant":
        """The scenario's plant, sensors, actuator stage, torque limits and divergence checks a
        sample at a time, for your own loop: ``m = plant.reset()``, then ``m = plant.step(tau)``
        each period (see ``Plant``). ``x0``, ``v0``: an initial state in place of the scenario's."""
        return Plant(self._s.plant(x0, v0))

    def controller(self) -> "Controller":
        """The scenario's controller (its spec on its controller model, at its T), for a user's own
        loop: hardware or another simulator."""
        return Controller(self._s.controller())


class Plant:
    """A scenario's plant stepped from your own loop. ``reset(x0=None, v0=None)`` and
    ``step(tau)`` return the measurement of the sample now due: ``q``, ``delta``, ``p``, ``qdot``,
    ``wrench`` (numpy; ``None`` without the sensor), ``desired``, ``joint_desired`` (as
    ``Scenario.run(controller=...)`` gives them) and ``k``. ``step`` applies ``tau`` over one
    period with the scenario's torque limits, actuator stage, integrator and substeps. ``state``
    is the true (x, v), ``t`` the time, ``done`` true after the last sample or a divergence
    (``divergence``); ``trace()`` the run so far, equal bitwise to ``Scenario.run()`` when stepped
    with the scenario's controller's torques."""

    def __init__(self, native):
        self._p = native

    def reset(self, x0=None, v0=None):
        return self._p.reset(x0, v0)

    def measurement(self):
        return self._p.measurement()

    def step(self, tau):
        return self._p.step(tau)

    k = property(lambda self: self._p.k)
    t = property(lambda self: self._p.t)
    state = property(lambda self: self._p.state)
    done = property(lambda self: self._p.done)
    divergence = property(lambda self: self._p.divergence)

    def trace(self) -> Trace:
        return Trace(self._p.trace())


class Controller:
    """A controller of the registry driven from Python: `step` once per sample k (period T)."""

    def __init__(self, native: _native.Controller):
        self._c = native
        self.n, self.m, self.dim = native.sizes

    name = property(lambda self: self._c.name)
    period = property(lambda self: self._c.period, doc="Sampling period T (s).")
    command = property(lambda self: self._c.command, doc='"torque" or "voltage".')
    samples = property(lambda self: self._c.samples, doc="Samples of the scenario's reference.")

    def reference(self, k: int) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The scenario's task reference (p^d_(k-1), p^d_k, p^d_(k+1))."""
        return tuple(np.array(a) for a in self._c.reference(int(k)))

    def joint_reference(self, k: int) -> Optional[Tuple[np.ndarray, ...]]:
        """The scenario's joint reference (q^d_(k-1), q^d_k, q^d_(k+1), qdot^d_k, qddot^d_k), where it
        has one; else None."""
        r = self._c.joint_reference(int(k))
        return None if r is None else tuple(np.array(a) for a in r)

    wants_joint_reference = property(
        lambda self: self._c.wants_joint_reference, doc="Whether `step` needs `joint_desired` (joint-space laws)."
    )

    def step(self, k: int, q, delta, p, qdot=None, wrench=None, desired=None, joint_desired=None) -> np.ndarray:
        """The command for sample k from the measurement q (n), delta (m), p (dim), the tachometers
        qdot (n, optional) and a wrist wrench (6, where the law reads a force sensor); `desired`
        = (prev, now, next) task points, or None for the scenario's reference (and its joint part);
        `joint_desired` = (prev, now, next, qd, qdd) joint references (n each) for the joint-space
        laws. Arrays: float64 read in place, or any sequence of real numbers; a wrong shape, dtype
        or a non-finite value raises ValueError/TypeError naming the argument."""
        return self._c.step(int(k), q, delta, p, qdot, wrench, desired, joint_desired)
    def reset(self) -> None:
        self._c.reset()

    def report(self) -> Dict[str, bool]:
        d, r, j = self._c.report()
        return {"degraded": d, "estimator_reset": r, "estimator_rejected": j}

    def diagnostics(self) -> Dict[str, float]:
        names, values = self._c.diagnostics()
        return dict(zip(names, values))


def to_control(system: Dict[str, object]):
    """A python-control ``StateSpace`` of one system of ``Scenario.linearize`` (a dict with A, B,
    C, D and, when discrete, T). Needs the optional ``control`` package."""
    try:
        import control
    except ImportError as e:  # an optional dependency
        raise ImportError("flexarm.to_control needs python-control: pip install control") from e
    T = system.get("T")
    args = (system["A"], system["B"], system["C"], system["D"])
    return control.ss(*args, T) if T else control.ss(*args)


def _spec_json(spec: Dict[str, object]) -> str:
    # {"kind": "Adaptive", ...fields} or the serde form {"Adaptive": {...fields}}.
    if "kind" in spec:
        rest = {k: v for k, v in spec.items() if k != "kind"}
        spec = {str(spec["kind"]): rest}
    return json.dumps(spec, allow_nan=True)


def controller(spec, model: Model, T: float, ik_seed=None) -> Controller:
    """A controller of the registry built from a spec on `model` at sampling period `T` (s), for a
    user's own loop (hardware, another simulator). `spec` is a dict, either
    {"kind": "Collocated", "pole": {"Continuous": -20.0}} or {"Collocated": {...}}, with the fields
    of the scenario format's `controller:` (docs/models.md; enums as {"Variant": value}, options
    as value or None), or the RON text of that field ("Collocated(pole: Continuous(-20.0))").
    `ik_seed` (n joint angles) picks the inverse-kinematics branch. Unknown fields, bad values and
    unstable poles raise ScenarioError with the field's name. The controller has no reference of
    its own: pass `desired` (and `joint_desired` for the joint-space laws) to `step`."""
    if isinstance(spec, dict):
        text, is_json = _spec_json(spec), True
    elif isinstance(spec, str):
        text, is_json = spec, False
    else:
        raise TypeError(f"spec: expected a dict or RON text, got {type(spec).__name__}")
    seed = None if ik_seed is None else _vec("ik_seed", ik_seed, model.n)
    return Controller(_native.build_controller(text, is_json, model._m, float(T), seed))


def sweep(
    scenario: Scenario,
    factors: Dict[str, Tuple[float, float]],
    samples: int,
    seed: int = 1,
    workers: Optional[int] = None,
) -> List[Dict[str, object]]:
    """Runs `scenario` at `samples` seeded random draws of `factors` (name -> (lo, hi), uniform):
    stiffness_scale, tip_payload_kg, inertia_error, sensor_noise_std, or any numeric scenario field
    by its RON path (e.g. "controller.forgetting"). In parallel on `workers` Rust threads (None:
    all cores), the GIL released; one dict of metrics per sample, in sample order, the same at any
    number of workers."""
    rows = scenario._s.sweep(_factor_list(factors), int(samples), int(seed), workers)
    return [json.loads(r) for r in rows]


def _factor_list(factors):
    return [(k, float(lo), float(hi)) for k, (lo, hi) in factors.items()]


def _shard(text: str, path: str, factors, samples: int, seed: int, start: int, end: int, workers):
    sc = _native.Scenario.from_ron(text, path)
    return [json.loads(r) for r in sc.sweep(factors, samples, seed, workers, (start, end))]


def ray_sweep(
    scenario: Scenario,
    factors: Dict[str, Tuple[float, float]],
    samples: int,
    seed: int = 1,
    shards: Optional[int] = None,
    workers_per_shard: Optional[int] = 1,
) -> List[Dict[str, object]]:
    """`sweep` split into `shards` Ray tasks (default: one per CPU Ray reports), gathered in sample
    order: the rows equal `sweep`'s for the same seed. Needs `ray` (pip install ray); starts a
    local Ray if none is initialised. Each task rebuilds the scenario from its RON text and file
    path, so every Ray node must see the model files at that path."""
    try:
        import ray
    except ImportError as e:
        raise ImportError("flexarm.ray_sweep needs Ray: pip install ray") from e
    if not ray.is_initialized():
        ray.init()
    if shards is None:
        shards = max(1, int(ray.cluster_resources().get("CPU", 1)))
    shards = max(1, min(int(shards), int(samples))) if samples > 0 else 1
    task = ray.remote(_shard)
    bounds = [(i * samples // shards, (i + 1) * samples // shards) for i in range(shards)]
    refs = [
        task.remote(scenario.to_ron(), scenario.path, _factor_list(factors), int(samples), int(seed), a, b, workers_per_shard)
        for a, b in bounds
    ]
    rows: List[Dict[str, object]] = []
    for part in ray.get(refs):
        rows.extend(part)
    return rows
