#!/usr/bin/env python3
"""Record a bit-exact parity fixture of Gymnasium's CartPole-v1 for the Rust port.

Regenerate (from the repository root):

    python3 -m venv .venv-gym
    .venv-gym/bin/pip install gymnasium==1.4.0 numpy
    .venv-gym/bin/python scripts/record_cartpole_fixture.py

(The fixture in the repository was produced with gymnasium 1.4.0 and numpy 2.4.6
on CPython 3.11.7, x86_64 Linux; both versions are stored in the JSON.)

Output: crates/imitate-envs/tests/fixtures/cartpole_v1.json

Contents:
  * top-level "constants": the physical constants read off `env.unwrapped`
    (floats as Python repr plus a "<name>_hex" float.hex() twin);
  * "episodes": for episode k, `env.reset(seed=100+k)`; the exact float64 internal
    state `env.unwrapped.state` right after reset ("initial_state", repr and hex) and
    the float32 observation ("initial_obs"). Episodes 0..2 step with actions from
    `numpy.random.default_rng(7+k).integers(0, 2)`; episode 3 uses the controller
    `action = 1 if theta + 0.5*theta_dot > 0 else 0` on the float64 internal state
    and reaches the TimeLimit truncation at step 500.
  * each step: action, "obs" (float32 values written as repr(float(np.float32(v))),
    i.e. the exact f32 value widened to f64, shortest round-trip decimal), "state"
    (float64 internal state after the step, repr) and "state_hex" (same, float.hex()),
    reward, terminated, truncated.
  * "reference_check": the script re-simulates every episode in pure Python using
    math.sin / math.cos (the platform libm, what Rust's f64::sin/cos call on
    linux-gnu) with the same operation order as gymnasium, and records whether every
    float64 state matches gymnasium's (which uses np.sin / np.cos) bit for bit.

All floats are written with Python's repr (shortest round-trip), so Rust's
`str::parse::<f64>()` recovers them exactly.
"""

import json
import math
import os
import sys

import gymnasium as gym
import numpy as np

N_EPISODES = 4
CONTROLLER_EPISODE = 3  # this one uses the controller and must reach step 500
MAX_BYTES = 400 * 1024

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(
    HERE, "..", "crates", "imitate-envs", "tests", "fixtures", "cartpole_v1.json"
)


def f_repr(v):
    return float(v)  # json uses float.__repr__ (shortest round-trip)


def state_repr(state):
    assert state.dtype == np.float64 and state.shape == (4,)
    return [float(v) for v in state]


def state_hex(state):
    return [float(v).hex() for v in state]


def obs_list(obs):
    assert obs.dtype == np.float32 and obs.shape == (4,)
    return [float(np.float32(v)) for v in obs]


def controller(state):
    _, _, theta, theta_dot = (float(v) for v in state)
    return 1 if (theta + 0.5 * theta_dot) > 0 else 0


def reference_step(c, state, action):
    """Pure-Python (math.sin/cos) replica of CartPoleEnv.step, same op order."""
    x, x_dot, theta, theta_dot = state
    force = c["force_mag"] if action == 1 else -c["force_mag"]
    costheta = math.cos(theta)
    sintheta = math.sin(theta)
    temp = (force + c["polemass_length"] * (theta_dot * theta_dot) * sintheta) / c[
        "total_mass"
    ]
    thetaacc = (c["gravity"] * sintheta - costheta * temp) / (
        c["length"] * (4.0 / 3.0 - c["masspole"] * (costheta * costheta) / c["total_mass"])
    )
    xacc = temp - c["polemass_length"] * thetaacc * costheta / c["total_mass"]
    tau = c["tau"]
    assert c["kinematics_integrator"] == "euler"
    x = x + tau * x_dot
    x_dot = x_dot + tau * xacc
    theta = theta + tau * theta_dot
    theta_dot = theta_dot + tau * thetaacc
    return [x, x_dot, theta, theta_dot]


def main():
    env = gym.make("CartPole-v1")
    u = env.unwrapped
    assert env.spec.max_episode_steps == 500

    cnames = [
        "gravity",
        "masscart",
        "masspole",
        "total_mass",
        "length",
        "polemass_length",
        "force_mag",
        "tau",
        "theta_threshold_radians",
        "x_threshold",
    ]
    constants = {}
    for n in cnames:
        v = float(getattr(u, n))
        constants[n] = v
        constants[n + "_hex"] = v.hex()
    constants["kinematics_integrator"] = u.kinematics_integrator
    constants["sutton_barto_reward"] = bool(u._sutton_barto_reward)
    constants["max_episode_steps"] = int(env.spec.max_episode_steps)
    constants["reset_low"] = -0.05
    constants["reset_high"] = 0.05

    episodes = []
    ref_report = []
    for k in range(N_EPISODES):
        seed = 100 + k
        rng = np.random.default_rng(7 + k)
        use_controller = k == CONTROLLER_EPISODE
        obs, _ = env.reset(seed=seed)
        st = np.array(u.state, dtype=np.float64)
        assert u.state.dtype == np.float64
        assert np.array_equal(obs, st.astype(np.float32))
        ep = {
            "seed": seed,
            "policy": "controller: action = 1 if theta + 0.5*theta_dot > 0 else 0"
            if use_controller
            else f"numpy.random.default_rng({7 + k}).integers(0, 2)",
            "initial_state": state_repr(st),
            "initial_state_hex": state_hex(st),
            "initial_obs": obs_list(obs),
            "steps": [],
        }
        ref_state = [float(v) for v in st]
        ref_ok = True
        first_mismatch = None
        while True:
            if use_controller:
                action = controller(u.state)
            else:
                action = int(rng.integers(0, 2))
            obs, reward, terminated, truncated, _ = env.step(action)
            st = np.array(u.state, dtype=np.float64)
            ep["steps"].append(
                {
                    "action": action,
                    "obs": obs_list(obs),
                    "state": state_repr(st),
                    "state_hex": state_hex(st),
                    "reward": float(reward),
                    "terminated": bool(terminated),
                    "truncated": bool(truncated),
                }
            )
            ref_state = reference_step(constants, ref_state, action)
            if ref_ok and [v.hex() for v in ref_state] != state_hex(st):
                ref_ok = False
                first_mismatch = len(ep["steps"])
            if terminated or truncated:
                break
        episodes.append(ep)
        ref_report.append(
            {
                "seed": seed,
                "libm_reference_bit_exact": ref_ok,
                "first_mismatch_step": first_mismatch,
            }
        )
    env.close()

    ctrl = episodes[CONTROLLER_EPISODE]["steps"]
    if not (len(ctrl) == 500 and ctrl[-1]["truncated"] and not ctrl[-1]["terminated"]):
        sys.exit(
            f"controller episode did not reach truncation at 500 (len={len(ctrl)}); tune it"
        )

    data = {
        "gymnasium_version": gym.__version__,
        "numpy_version": np.__version__,
        "python_version": sys.version.split()[0],
        "env_id": "CartPole-v1",
        "constants": constants,
        "reference_check": {
            "description": "pure-Python re-simulation with math.sin/math.cos (platform "
            "libm) in gymnasium's operation order, compared bit-for-bit with "
            "env.unwrapped.state (np.sin/np.cos)",
            "episodes": ref_report,
        },
        "episodes": episodes,
    }

    # Compact, one step per line (diff-friendly, small).
    def dump(obj):
        return json.dumps(obj, separators=(",", ":"), allow_nan=False)

    lines = ["{"]
    top = [(key, val) for key, val in data.items() if key != "episodes"]
    for key, val in top:
        lines.append(f" {dump(key)}:{dump(val)},")
    lines.append(' "episodes":[')
    for i, ep in enumerate(episodes):
        head = {key: val for key, val in ep.items() if key != "steps"}
        h = dump(head)[:-1]  # drop closing brace
        lines.append("  " + h + ',"steps":[')
        for j, s in enumerate(ep["steps"]):
            lines.append("   " + dump(s) + ("," if j + 1 < len(ep["steps"]) else ""))
        lines.append("  ]}" + ("," if i + 1 < len(episodes) else ""))
    lines.append(" ]")
    lines.append("}")
    text = "\n".join(lines) + "\n"
    assert json.loads(text) == json.loads(dump(data))
    if len(text.encode()) > MAX_BYTES:
        sys.exit(f"fixture too large: {len(text.encode())} bytes")

    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, "w") as f:
        f.write(text)

    print(f"wrote {os.path.normpath(OUT)} ({len(text.encode())} bytes)")
    for ep, r in zip(episodes, ref_report):
        last = ep["steps"][-1]
        print(
            f"seed={ep['seed']} len={len(ep['steps'])} terminated={last['terminated']} "
            f"truncated={last['truncated']} libm_bit_exact={r['libm_reference_bit_exact']}"
            f" first_mismatch={r['first_mismatch_step']}"
        )


if __name__ == "__main__":
    main()
