"""Gymnasium environments from flexarm scenarios (optional dependency: ``pip install gymnasium``).

``make_env(scenario)`` wraps any scenario's plant (``Scenario.plant()``: its sensors, actuator
stage, torque limits, integrator and divergence checks) as a Gymnasium 1.x ``Env``:

- **observation**: the scenario's sensor channels of the measurement due now, ``q`` (n),
  ``delta`` (m), ``p`` (dim), ``qdot`` (n: the tachometers, ideal unless the scenario's
  ``sensors.qdot`` says otherwise), then ``wrench`` (6) where the scenario has a wrist sensor,
  then the task reference ``p^d_k`` and ``p^d_(k+1)`` (dim each): a float64 vector in an
  unbounded ``Box``;
- **action**: the command of one sample period T (torques, or armature voltages for a scenario
  with dc motors), a finite ``Box``: the scenario's ``torque_limits`` where it has them, else
  ``action_bound`` (one value or one per joint), else twice the largest command per joint of the
  scenario's own controller over its run (computed once, when the environment is made);
- **reward**: ``-(error_weight * |p - p^d_k|^2 + effort_weight * |u|^2)`` with the measured end
  point ``p`` (m) and the applied command ``u``; defaults ``error_weight = 1e4`` (per m^2: a 1-cm
  error costs 1 per sample) and ``effort_weight = 1e-6`` (per (N m)^2);
- **terminated** when the plant diverges (the scenario's divergence bounds), **truncated** after
  the scenario's last sample (its duration plus hold);
- ``reset(seed=s)`` reseeds the sensor noise (``sensors.seed = s``), so that an episode is
  reproducible; ``reset()`` without a seed repeats the scenario's own noise.

The registered id ``flexarm/BodurSezer-v0`` is the paper's composite-control scenario
(``models/scenarios/noncollocated.ron``: the two-link arm, the circle of §5.1) found in the
directory ``FLEXARM_MODELS``, else in the models the package ships (``flexarm/models``: the
repository's ``models/``, copied into the wheel; a link to it in the source tree).
"""

from __future__ import annotations

import os
from typing import Optional, Sequence, Union

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as e:  # pragma: no cover - exercised only without the optional dependency
    raise ImportError("flexarm.gym needs gymnasium >= 1.0: pip install gymnasium") from e

from . import Scenario

__all__ = ["FlexarmEnv", "BuiltInController", "make_env", "models_dir"]

ENV_ID = "flexarm/BodurSezer-v0"


def models_dir() -> str:
    """The directory of flexarm's shipped models: ``FLEXARM_MODELS``, or the package's own."""
    env = os.environ.get("FLEXARM_MODELS")
    if env:
        return env
    shipped = os.path.join(os.path.dirname(os.path.abspath(__file__)), "models")
    if os.path.isdir(os.path.join(shipped, "scenarios")):
        return shipped
    raise FileNotFoundError(
        f"flexarm's models directory was not found (not in {shipped}): set FLEXARM_MODELS to the repository's models/ directory"
    )


class FlexarmEnv(gym.Env):
    """A scenario's closed loop with the controller left to the agent (see the module docs)."""

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: Union[Scenario, str],
        error_weight: float = 1e4,
        effort_weight: float = 1e-6,
        action_bound: Optional[Union[float, Sequence[float]]] = None,
    ):
        super().__init__()
        base = scenario if isinstance(scenario, Scenario) else Scenario.load(str(scenario))
        for name, w in (("error_weight", error_weight), ("effort_weight", effort_weight)):
            if not (np.isfinite(w) and w >= 0.0):
                raise ValueError(f"{name}: {w} must be finite and >= 0")
        self._base = base
        self._scenario = base
        self.error_weight = float(error_weight)
        self.effort_weight = float(effort_weight)
        ctl = base.controller()
        self.n, self.m, self.dim = ctl.n, ctl.m, ctl.dim
        self.command = ctl.command
        self.T = ctl.period
        limits = list(base.torque_limits)
        if limits and self.command == "torque":
            bound = np.array(limits, dtype=np.float64)
        elif action_bound is not None:
            bound = np.broadcast_to(np.asarray(action_bound, dtype=np.float64), (self.n,)).copy()
        else:
            u = base.run().tau
            bound = 2.0 * np.max(np.abs(u), axis=0)
        if not (bound.shape == (self.n,) and np.all(np.isfinite(bound)) and np.all(bound > 0.0)):
            raise ValueError(f"action_bound: {bound} must be {self.n} finite positive values")
        self.action_space = spaces.Box(low=-bound, high=bound, dtype=np.float64)
        self._plant = None
        m0 = base.plant().reset()
        self._channels = [c for c in ("q", "delta", "p", "qdot", "wrench") if getattr(m0, c) is not None]
        size = sum(len(getattr(m0, c)) for c in self._channels) + 2 * self.dim
        self.observation_space = spaces.Box(low=-np.inf, high=np.inf, shape=(size,), dtype=np.float64)

    def _observation(self, meas) -> np.ndarray:
        parts = [np.asarray(getattr(meas, c), dtype=np.float64) for c in self._channels]
        _, now, nxt = meas.desired
        parts += [np.asarray(now, dtype=np.float64), np.asarray(nxt, dtype=np.float64)]
        return np.concatenate(parts)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        if seed is not None:
            sc = Scenario.from_ron(self._base.to_ron(), self._base.path)
            self._scenario = sc.set("sensors.seed", str(int(seed) % (2**63)))
        self._plant = self._scenario.plant()
        self._meas = self._plant.reset()
        return self._observation(self._meas), {"k": self._plant.k, "t": self._plant.t}

    def step(self, action):
        if self._plant is None:
            raise RuntimeError("call reset() before step()")
        u = np.clip(np.asarray(action, dtype=np.float64).reshape(self.n), self.action_space.low, self.action_space.high)
        _, now, _ = self._meas.desired
        meas = self._plant.step(u)
        self._meas = meas
        err = np.asarray(meas.p, dtype=np.float64) - np.asarray(now, dtype=np.float64)
        reward = -(self.error_weight * float(err @ err) + self.effort_weight * float(u @ u))
        diverged = self._plant.divergence is not None
        terminated = bool(diverged)
        truncated = bool(self._plant.done and not diverged)
        info = {"k": self._plant.k, "t": self._plant.t}
        if diverged:
            info["divergence"] = self._plant.divergence
        return self._observation(meas), reward, terminated, truncated, info

    def trace(self):
        """The episode so far as a ``Trace`` (metrics included)."""
        if self._plant is None:
            raise RuntimeError("call reset() first")
        return self._plant.trace()


class BuiltInController(gym.Wrapper):
    """The scenario's own controller in the loop, the agent's action added to its command: a
    residual policy (action 0 is the built-in law's run, bit for bit). The action space is the
    wrapped environment's; the sum is clipped to it as any action is."""

    def __init__(self, env: FlexarmEnv):
        super().__init__(env)
        self._ctl = env.unwrapped._scenario.controller()

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        out = self.env.reset(seed=seed, options=options)
        self._ctl = self.env.unwrapped._scenario.controller()
        self._ctl.reset()
        return out

    def step(self, action):
        m = self.env.unwrapped._meas
        tau = self._ctl.step(m.k, m.q, m.delta, m.p, m.qdot, m.wrench, m.desired, m.joint_desired)
        return self.env.step(np.asarray(tau, dtype=np.float64) + np.asarray(action, dtype=np.float64))


def make_env(scenario: Union[Scenario, str], **kwargs) -> FlexarmEnv:
    """A ``FlexarmEnv`` for a scenario (a ``Scenario`` or the path of a scenario file)."""
    return FlexarmEnv(scenario, **kwargs)


def _paper_env(**kwargs) -> FlexarmEnv:
    return FlexarmEnv(os.path.join(models_dir(), "scenarios", "noncollocated.ron"), **kwargs)


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point=_paper_env, max_episode_steps=None)
