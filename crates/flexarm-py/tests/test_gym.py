"""flexarm.gym: any scenario as a Gymnasium 1.x environment, checked by Gymnasium's own
`check_env`; the environment's loop is the scenario's (stepped with the built-in controller's
commands it records the built-in run), its spaces, reward, termination and seeding as documented."""

import pathlib

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import flexarm  # noqa: E402
import flexarm.gym as fgym  # noqa: E402

SCENARIOS = pathlib.Path(__file__).resolve().parents[3] / "models" / "scenarios"


def test_gymnasiums_check_env_passes_on_the_paper_arm_and_a_noisy_one():
    from gymnasium.utils.env_checker import check_env

    for name in ["noncollocated", "adaptive_robust", "puma560_3j_computed_torque"]:
        env = fgym.make_env(SCENARIOS / f"{name}.ron")
        check_env(env, skip_render_check=True)


def test_the_registered_paper_arm_and_its_spaces():
    env = gym.make("flexarm/BodurSezer-v0")
    obs, info = env.reset(seed=3)
    base = env.unwrapped
    assert (base.n, base.m, base.dim) == (2, 1, 2)
    # q (2), delta (1), p (2), qdot (2: the tachometers, ideal unless the scenario says otherwise),
    # p^d_k and p^d_(k+1) (2 each); no wrist sensor.
    assert obs.shape == (11,) and env.observation_space.contains(obs)
    assert info["k"] == 0
    b = env.action_space.high
    assert np.all(np.isfinite(b)) and np.all(b > 0) and np.all(env.action_space.low == -b)
    env.close()


def test_stepped_with_the_built_in_controllers_torques_it_records_the_built_in_run():
    path = SCENARIOS / "noncollocated.ron"
    s = flexarm.Scenario.load(path)
    builtin = s.run()
    env = fgym.make_env(s, action_bound=1e6)
    obs, _ = env.reset()
    ctl = flexarm.Scenario.load(path).controller()
    ctl.reset()
    total, steps = 0.0, 0
    meas = env.unwrapped._meas
    while True:
        tau = ctl.step(meas.k, meas.q, meas.delta, meas.p, meas.qdot, meas.wrench, meas.desired, meas.joint_desired)
        _, now, _ = meas.desired
        obs, r, terminated, truncated, info = env.step(tau)
        meas = env.unwrapped._meas
        e = np.asarray(meas.p) - np.asarray(now)
        assert r == pytest.approx(-(1e4 * e @ e + 1e-6 * np.asarray(tau) @ np.asarray(tau)), rel=1e-12)
        total += r
        steps += 1
        assert not terminated
        if truncated:
            break
    tr = env.unwrapped.trace()
    assert steps == len(builtin) and np.array_equal(tr.x, builtin.x) and np.array_equal(tr.tau, builtin.tau)
    assert total < 0


def test_reset_with_a_seed_reseeds_the_sensor_noise_and_divergence_terminates():
    env = fgym.make_env(SCENARIOS / "adaptive_robust.ron")
    a, _ = env.reset(seed=11)
    b, _ = env.reset(seed=11)
    c, _ = env.reset(seed=12)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    # The same actions after the same seed: the same episode.
    runs = []
    for _ in range(2):
        env.reset(seed=5)
        runs.append([env.step(np.array([50.0, 0.0]))[0] for _ in range(20)])
    assert all(np.array_equal(x, y) for x, y in zip(*runs))
    # Full torque one way drives the arm out of the divergence bounds: terminated, not truncated.
    env = fgym.make_env(SCENARIOS / "noncollocated.ron")
    env.reset(seed=0)
    for _ in range(2000):
        _, _, terminated, truncated, info = env.step(env.action_space.high)
        if terminated or truncated:
            break
    assert terminated and not truncated and "divergence" in info


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="error_weight"):
        fgym.make_env(SCENARIOS / "noncollocated.ron", error_weight=-1.0)
    with pytest.raises(ValueError, match="action_bound"):
        fgym.make_env(SCENARIOS / "noncollocated.ron", action_bound=[1.0, 0.0])
    env = fgym.make_env(SCENARIOS / "noncollocated.ron")
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_a_random_episode_and_the_built_in_controller_wrapper():
    # A random-action episode runs to its end (truncated) or a divergence (terminated).
    env = fgym.make_env(SCENARIOS / "noncollocated.ron")
    env.action_space.seed(7)
    env.reset(seed=7)
    steps = 0
    while True:
        _, r, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        assert np.isfinite(r)
        if terminated or truncated:
            break
    assert steps <= 1201
    # The built-in law through the wrapper with action 0 records the built-in run bitwise; a
    # residual action changes it.
    s = flexarm.Scenario.load(SCENARIOS / "adaptive.ron")
    builtin = s.run()
    w = fgym.BuiltInController(fgym.make_env(s, action_bound=1e6))
    w.reset()
    zero = np.zeros(2)
    while True:
        _, _, terminated, truncated, _ = w.step(zero)
        assert not terminated
        if truncated:
            break
    tr = w.unwrapped.trace()
    assert np.array_equal(tr.x, builtin.x) and np.array_equal(tr.tau, builtin.tau)
    w.reset()
    w.step(np.array([5.0, 0.0]))
    w.step(zero)
    assert not np.array_equal(w.unwrapped.trace().tau[:2], builtin.tau[:2])
