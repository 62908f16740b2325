#!/usr/bin/env python3
"""Record a parity fixture of Gymnasium's LunarLander-v3 (discrete and continuous) for the Rust port.

Regenerate (from the repository root):

    python3 -m venv .venv-gym2
    .venv-gym2/bin/pip install "gymnasium[box2d]==1.4.0"
    .venv-gym2/bin/python scripts/record_lunar_fixture.py

(If the box2d wheel does not build, `pip install swig` first, or pin `box2d==2.3.10`. The fixture
in the repository was produced with gymnasium 1.4.0, box2d 2.3.10 (pybox2d), numpy and CPython
versions as stored in the JSON, on x86_64 Linux.)

Output: crates/imitate-envs/tests/fixtures/lunar_lander_v3.json

Gymnasium draws from numpy's PCG64 (`env.unwrapped.np_random`), which the Rust port does not
reimplement; instead the port can take its draws from a recorded stream. This script replaces
`gymnasium.utils.seeding.np_random` so that every generator `Env.reset(seed=...)` creates is
wrapped in a proxy that logs each value `uniform` returns (flattened, in call order) and raises
on any other attribute, which proves every draw of LunarLander-v3 (wind off, the default) goes
through `uniform`: 12 terrain heights, 2 initial-force components, then 2 engine-dispersion
values on *every* step, whether or not an engine fires, including the step that `reset` itself
takes with the no-op action. Particles are only created when rendering (render_mode is None
here), and take no draws.

Contents, per episode: "id" ("LunarLander-v3" or "LunarLanderContinuous-v3", i.e.
`gym.make("LunarLander-v3", continuous=True)`), "seed", "policy", "draws" (every uniform value,
float64 repr), "initial_obs", and "steps": action (int, or two float32 values), "obs" (the float32
observation written as numpy's shortest float32 repr), "reward" (float64 repr), "terminated",
"truncated". Each episode also stores "end": "crash" (the lander body touched the ground),
"out_of_bounds" (|x| >= 1), "rest" (the lander fell asleep: +100) or "time_limit".

Policies (episode k, in EPISODES order): discrete episodes 0-2 take uniform random actions from
numpy.random.default_rng(7+k) and crash; episode 3 hovers (`hover()`, a variant of Gymnasium's
`heuristic()`) until the TimeLimit truncates it at step 1000; episode 4 lands at rest with
Gymnasium's own `heuristic()` from lunar_lander.py. Continuous episode 5 takes random float32
actions (it flies out of bounds), episode 6 lands at rest with `heuristic()` (its float64 action
cast to float32, as the Rust port takes float32 actions).

Physics note: the Rust port uses Box2D 2.3.1 (wrapped2d 0.4.2); pybox2d 2.3.10 ships an older 2.3
revision whose only numerically relevant difference here is b2Sweep::Advance (used by
continuous collision when the lander hits the ground fast). Replays are bit-exact until such an
impact and then differ by float32 rounding (~1e-6); see tests/lunar_lander_parity.rs.
"""

import json
import os
import sys

import numpy as np

import gymnasium as gym
import gymnasium.utils.seeding as seeding
from gymnasium.envs.box2d import lunar_lander

MAX_BYTES = 600 * 1024
HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(
    HERE, "..", "crates", "imitate-envs", "tests", "fixtures", "lunar_lander_v3.json"
)

LOG = []  # draws of the current generator


class LoggingGenerator:
    """Forwards `uniform` to a numpy Generator, logging its values; refuses everything else."""

    def __init__(self, gen):
        self._gen = gen

    def uniform(self, low=0.0, high=1.0, size=None):
        v = self._gen.uniform(low, high, size)
        if size is None:
            LOG.append(float(v))
        else:
            LOG.extend(float(x) for x in np.ravel(v))
        return v

    def __getattr__(self, name):
        raise RuntimeError(f"LunarLander used np_random.{name}: only uniform is recorded")


_orig_np_random = seeding.np_random


def logging_np_random(seed=None):
    gen, s = _orig_np_random(seed)
    return LoggingGenerator(gen), s


seeding.np_random = logging_np_random


def f32(v):
    """numpy's shortest repr of a float32 as a JSON number token."""
    s = str(np.float32(v))
    if s in ("nan", "inf", "-inf"):
        raise ValueError(s)
    return s


class Raw(str):
    """A JSON number token written verbatim."""


def dump(obj):
    if isinstance(obj, Raw):
        return str(obj)
    if isinstance(obj, list):
        return "[" + ",".join(dump(x) for x in obj) + "]"
    if isinstance(obj, dict):
        return "{" + ",".join(json.dumps(k) + ":" + dump(v) for k, v in obj.items()) + "}"
    return json.dumps(obj, allow_nan=False)


EPISODES = [
    # (id, seed, policy)
    ("LunarLander-v3", 1, "random"),
    ("LunarLander-v3", 2, "random"),
    ("LunarLander-v3", 3, "random"),
    ("LunarLander-v3", 4, "hover"),
    ("LunarLander-v3", 5, "heuristic"),
    ("LunarLanderContinuous-v3", 6, "random"),
    ("LunarLanderContinuous-v3", 7, "heuristic"),
]


def hover(s):
    """Gymnasium's heuristic() with a fixed altitude target and no landing: hovers until the
    TimeLimit truncates the episode at step 1000."""
    angle_targ = min(max(s[0] * 0.5 + s[2] * 1.0, -0.4), 0.4)
    angle_todo = (angle_targ - s[4]) * 0.5 - (s[5]) * 1.0
    hover_todo = (0.5 - s[1]) * 0.5 - (s[3]) * 0.5
    if hover_todo > np.abs(angle_todo) and hover_todo > 0.05:
        return 2
    if angle_todo < -0.05:
        return 3
    if angle_todo > +0.05:
        return 1
    return 0


def make(env_id):
    if env_id == "LunarLanderContinuous-v3":
        return gym.make("LunarLander-v3", continuous=True)
    return gym.make("LunarLander-v3")


def main():
    episodes = []
    for k, (env_id, seed, policy) in enumerate(EPISODES):
        env = make(env_id)
        u = env.unwrapped
        assert env.spec.max_episode_steps == 1000
        assert not u.enable_wind and u.render_mode is None
        continuous = u.continuous
        rng = np.random.default_rng(7 + k)
        LOG.clear()
        obs, _ = env.reset(seed=seed)
        assert isinstance(u.np_random, LoggingGenerator)
        ep = {
            "id": env_id,
            "seed": seed,
            "policy": policy,
            "initial_obs": [Raw(f32(v)) for v in obs],
            "steps": [],
        }
        end = None
        t = 0
        while True:
            if policy == "heuristic":
                a = lunar_lander.heuristic(env, obs)
                if continuous:
                    a = np.asarray(a, dtype=np.float32)
            elif policy == "hover":
                a = hover(obs)
            elif continuous:
                a = rng.uniform(-1.0, 1.0, size=2).astype(np.float32)
            else:
                a = int(rng.integers(0, 4))
            obs, reward, terminated, truncated, _ = env.step(a)
            t += 1
            ep["steps"].append(
                {
                    "action": [Raw(f32(x)) for x in a] if continuous else int(a),
                    "obs": [Raw(f32(v)) for v in obs],
                    "reward": float(reward),
                    "terminated": bool(terminated),
                    "truncated": bool(truncated),
                }
            )
            if terminated or truncated:
                if terminated and not u.lander.awake:
                    end = "rest"
                elif terminated and u.game_over:
                    end = "crash"
                elif terminated:
                    end = "out_of_bounds"
                else:
                    end = "time_limit"
                break
        ep["end"] = end
        ep["draws"] = list(LOG)
        # 12 heights + 2 force + 2 per step (the reset step included)
        assert len(LOG) == 12 + 2 + 2 * (len(ep["steps"]) + 1), len(LOG)
        episodes.append(ep)
        env.close()

    ends = {(e["id"], e["end"]) for e in episodes}
    for need in [
        ("LunarLander-v3", "crash"),
        ("LunarLander-v3", "rest"),
        ("LunarLanderContinuous-v3", "rest"),
        ("LunarLander-v3", "time_limit"),
    ]:
        if need not in ends:
            sys.exit(f"no episode ends as {need}: {sorted(ends)}")

    import Box2D

    head = {
        "gymnasium_version": gym.__version__,
        "box2d_version": Box2D.__version__,
        "numpy_version": np.__version__,
        "python_version": sys.version.split()[0],
        "description": "see scripts/record_lunar_fixture.py",
    }
    lines = ["{"]
    for key, val in head.items():
        lines.append(f" {json.dumps(key)}:{dump(val)},")
    lines.append(' "episodes":[')
    for i, ep in enumerate(episodes):
        h = {key: val for key, val in ep.items() if key != "steps"}
        lines.append("  " + dump(h)[:-1] + ',"steps":[')
        for j, s in enumerate(ep["steps"]):
            lines.append("   " + dump(s) + ("," if j + 1 < len(ep["steps"]) else ""))
        lines.append("  ]}" + ("," if i + 1 < len(episodes) else ""))
    lines.append(" ]")
    lines.append("}")
    text = "\n".join(lines) + "\n"
    json.loads(text)
    if len(text.encode()) > MAX_BYTES:
        sys.exit(f"fixture too large: {len(text.encode())} bytes")
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, "w") as f:
        f.write(text)
    print(f"wrote {os.path.normpath(OUT)} ({len(text.encode())} bytes)")
    for ep in episodes:
        ret = sum(s["reward"] for s in ep["steps"])
        print(
            f"{ep['id']} seed={ep['seed']} policy={ep['policy']} len={len(ep['steps'])} "
            f"end={ep['end']} return={ret:.2f}"
        )


if __name__ == "__main__":
    main()
