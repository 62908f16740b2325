#!/usr/bin/env python3
"""Record parity fixtures of Gymnasium's HalfCheetah-v5 and Humanoid-v5 for the Rust ports
(crates/imitate-envs/src/mujoco/, cargo feature `mujoco`).

Regenerate (from the repository root):

    scripts/setup_mujoco.sh                      # .venv-mujoco with gymnasium 1.4.0, mujoco 3.17.0
    .venv-mujoco/bin/python scripts/record_mujoco_fixture.py

Output: crates/imitate-envs/tests/fixtures/mujoco_v5.json, with one entry per episode:
  * "id", "seed" (env.reset(seed=seed)), "action_seed" (env.action_space.seed(action_seed));
  * "qpos0", "qvel0": env.unwrapped.data.qpos / qvel right after the reset (float64, repr);
  * "obs0": the reset observation (float64, repr);
  * "steps": for each step, "action" (the float32 sample widened to float64, exact),
    "obs" (float64), "reward", "terms" (the reward terms of Gymnasium's info dict),
    "terminated", "truncated", and "qpos"/"qvel" after the step.
Episodes: HalfCheetah-v5 for 100 steps; Humanoid-v5 until it falls (terminated), with the
first seed whose random-action episode falls within 200 steps.

JSON floats are written by Python's repr, the shortest string that round-trips exactly.
"""

import json
import os
import sys

import gymnasium as gym
import mujoco
import numpy as np

OUT = os.path.join(
    os.path.dirname(os.path.abspath(__file__)),
    "..",
    "crates",
    "imitate-envs",
    "tests",
    "fixtures",
    "mujoco_v5.json",
)

TERMS = {
    "HalfCheetah-v5": ["reward_forward", "reward_ctrl"],
    "Humanoid-v5": ["reward_survive", "reward_forward", "reward_ctrl", "reward_contact"],
}


def floats(a):
    return [float(x) for x in np.asarray(a, dtype=np.float64).ravel()]


def episode(env_id, seed, action_seed, max_steps, until_terminated):
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(action_seed)
    data = env.unwrapped.data
    ep = {
        "id": env_id,
        "seed": seed,
        "action_seed": action_seed,
        "qpos0": floats(data.qpos),
        "qvel0": floats(data.qvel),
        "obs0": floats(obs),
        "steps": [],
    }
    for _ in range(max_steps):
        action = env.action_space.sample()
        assert action.dtype == np.float32
        obs, reward, terminated, truncated, info = env.step(action)
        ep["steps"].append(
            {
                "action": floats(action),
                "obs": floats(obs),
                "reward": float(reward),
                "terms": {k: float(info[k]) for k in TERMS[env_id]},
                "terminated": bool(terminated),
                "truncated": bool(truncated),
                "qpos": floats(data.qpos),
                "qvel": floats(data.qvel),
            }
        )
        if terminated or truncated:
            break
    env.close()
    if until_terminated and not ep["steps"][-1]["terminated"]:
        return None
    return ep


def main():
    assert gym.__version__ == "1.4.0", gym.__version__
    assert mujoco.__version__ == "3.17.0", mujoco.__version__
    episodes = [episode("HalfCheetah-v5", 0, 1, 100, False)]
    for seed in range(10):
        ep = episode("Humanoid-v5", seed, 100 + seed, 200, True)
        if ep is not None:
            episodes.append(ep)
            break
    else:
        sys.exit("no Humanoid-v5 episode fell within 200 steps")
    fixture = {
        "gymnasium": gym.__version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "episodes": episodes,
    }
    with open(OUT, "w") as f:
        json.dump(fixture, f)
        f.write("\n")
    for ep in episodes:
        print(ep["id"], "seed", ep["seed"], "steps", len(ep["steps"]),
              "terminated", ep["steps"][-1]["terminated"])
    print("wrote", os.path.normpath(OUT), os.path.getsize(OUT), "bytes")


if __name__ == "__main__":
    main()
