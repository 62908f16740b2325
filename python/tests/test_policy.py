"""Policy.load / predict (Stable-Baselines3's signature) / evaluate, against native runs and
real Gymnasium."""

import os

import gymnasium as gym
import numpy as np
import pytest

import imitate
from conftest import EXPERTS


def test_predict_has_sb3s_shapes_and_types(cartpole_expert):
    p = cartpole_expert
    assert (p.env_id, p.algo, p.obs_dim) == ("CartPole-v1", "ppo", 4)
    action, state = p.predict(np.zeros(4, np.float32))
    assert state is None
    assert action.shape == () and action.dtype == np.int64
    batch = np.array([[0.0, 0.0, 0.05, 0.0], [0.0, 0.0, -0.05, 0.0], [0, 0, 0, 0]])
    actions, _ = p.predict(batch, state=None, episode_start=None, deterministic=True)
    assert actions.shape == (3,) and actions.dtype == np.int64
    # A pole leaning right is pushed right, one leaning left pushed left.
    assert list(actions[:2]) == [1, 0]
    assert int(actions[2]) == int(action)
    assert p.meta["env_id"] == "CartPole-v1"


def test_continuous_actions_are_clipped_to_the_box():
    p = imitate.Policy.load(EXPERTS / "LunarLanderContinuous-v3")
    obs = np.random.default_rng(0).normal(size=(64, 8)).astype(np.float32) * 3
    actions, _ = p.predict(obs)
    assert actions.shape == (64, 2) and actions.dtype == np.float32
    assert actions.min() >= -1.0 and actions.max() <= 1.0
    one, _ = p.predict(obs[0])
    assert one.shape == (2,)
    if os.environ.get("IMITATE_KERNELS") == "reproducible":
        np.testing.assert_array_equal(one, actions[0])
    else:
        # Native kernels (gemm) pick their summation order by the product's shape, so one row
        # alone and the same row in a batch of 64 can round apart in the last bit (seen on an
        # AMD EPYC with AVX-512: -0.6116055 against -0.6116054).
        np.testing.assert_allclose(one, actions[0], rtol=1e-6, atol=1e-7)


def test_the_expert_scores_the_same_in_gymnasium_as_natively(cartpole_expert):
    """predict() in a plain Gymnasium loop gives what `evaluate` gives natively, episode for
    episode (the native CartPole-v1 matches Gymnasium's step for step)."""
    env = gym.make("CartPole-v1")
    returns = []
    for k in range(3):
        obs, _ = env.reset(seed=10_000 + k)
        done, ret = False, 0.0
        while not done:
            a, _ = cartpole_expert.predict(obs)
            obs, r, term, trunc, _ = env.step(int(a))
            ret += r
            done = term or trunc
        returns.append(ret)
    native = imitate.evaluate(cartpole_expert, "CartPole-v1", episodes=3, seed=10_000)
    assert returns == list(native["returns"])
    assert native["returns"].dtype == np.float64 and native["lengths"].dtype == np.int64


def test_the_bridge_steps_gymnasium_exactly_as_the_native_port(cartpole_expert):
    """Stochastic actions, so episodes differ in length: the same seeds through a
    gymnasium.Env and through the native port give identical episodes."""
    native = imitate.evaluate(cartpole_expert, "CartPole-v1", episodes=20, seed=3, deterministic=False)
    bridged = imitate.evaluate(
        cartpole_expert, lambda: gym.make("CartPole-v1"), episodes=20, seed=3, deterministic=False
    )
    np.testing.assert_array_equal(native["lengths"], bridged["lengths"])
    np.testing.assert_array_equal(native["returns"], bridged["returns"])
    assert bridged["env_id"] == "CartPole-v1"


def test_bad_policy_input_names_the_argument(cartpole_expert, tmp_path):
    with pytest.raises(ValueError, match="observation: expected shape \\(4,\\) or \\(n, 4\\)"):
        cartpole_expert.predict(np.zeros(5))
    with pytest.raises(ValueError, match="observation: element 2 is NaN, not finite"):
        cartpole_expert.predict(np.array([0, 0, np.nan, 0]))
    with pytest.raises(ValueError, match="observation: cannot be read"):
        cartpole_expert.predict("not an array")
    with pytest.raises(FileNotFoundError, match="policy.json"):
        imitate.Policy.load(tmp_path / "missing")
    (tmp_path / "policy.json").write_text("{not json")
    with pytest.raises(ValueError, match="policy.json"):
        imitate.Policy.load(tmp_path)
    with pytest.raises(ValueError, match="episodes"):
        imitate.evaluate(cartpole_expert, episodes=0)
    with pytest.raises(ValueError, match="env: `LunarLander-v3` has observation width 8"):
        imitate.evaluate(cartpole_expert, "LunarLander-v3", episodes=1)
    with pytest.raises(ValueError, match="policy: expected an imitate.Policy"):
        imitate.evaluate(42)
