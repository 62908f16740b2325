#!/usr/bin/env python3
"""Times imitation's GAIL on CartPole-v1 with the settings of its GAIL tutorial.

The tutorial ("Train an Agent using Generative Adversarial Imitation Learning", imitation
1.0.1): 8 environments (make_vec_env, seed 42), a PPO learner (MlpPolicy, batch_size=64,
ent_coef=0.0, learning_rate=0.0004, gamma=0.95, n_epochs=5, seed 42; SB3 defaults otherwise:
n_steps=2048, so one round is 16,384 env steps), BasicRewardNet with RunningNorm, and
GAIL(demo_batch_size=1024, gen_replay_buffer_capacity=512, n_disc_updates_per_round=8).
Two differences: the environment is CartPole-v1 rather than seals/CartPole-v0, so episodes
end early and allow_variable_horizon=True is needed; and the demonstrations are read from
an imitate `.npz` file (see crates/imitate/src/imitation/demos.rs) instead of rolled out.

Training runs gail.train(--steps), which takes --steps // 16384 whole rounds (196,608 env
steps for 200,000). Reported: wall time since the script started (imports included),
training time alone, peak RSS (getrusage). With --to-score S, 10 greedy episodes are played
after each round and training stops at the first round whose normalized score
(R - random) / (expert - random) reaches S; the time to it excludes those evaluations.
The training logs go to stderr; stdout gets one line of JSON.

    .venv-reference/bin/python scripts/python_reference/gail_speed.py --demos demos.npz
"""
import time

T_START = time.perf_counter()

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import resource  # noqa: E402
import sys  # noqa: E402

ENV_ID = "CartPole-v1"


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--demos", required=True, help="imitate .npz demonstrations of CartPole-v1")
    p.add_argument("--steps", type=int, default=200_000, help="env steps passed to gail.train")
    p.add_argument("--seed", type=int, default=42, help="the tutorial's SEED")
    p.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    p.add_argument("--to-score", type=float, default=None,
                   help="stop at this normalized score, checked after each round")
    p.add_argument("--random-return", type=float, default=None,
                   help="random policy's return (default: 100 uniform episodes, seed 1)")
    return p.parse_args()


def load_trajectories(path):
    """The episodes of an imitate .npz file as imitation Trajectory objects, and its metadata."""
    import numpy as np
    from imitation.data.types import TrajectoryWithRew

    d = np.load(path)
    meta = json.loads(d["metadata"].tobytes())
    if meta["env_id"] != ENV_ID:
        raise SystemExit(f"{path}: demonstrations of {meta['env_id']}, not {ENV_ID}")
    obs, next_obs = d["obs"], d["next_obs"]
    acts, rews = d["actions"], d["rewards"]
    done = d["terminated"] | d["truncated"]
    trajs, start = [], 0
    for length in d["episode_lengths"]:
        end = start + int(length)
        trajs.append(TrajectoryWithRew(
            obs=np.concatenate([obs[start:end], next_obs[end - 1:end]]).astype(np.float32),
            acts=acts[start:end].astype(np.int64),
            infos=None,
            terminal=bool(done[end - 1]),
            rews=rews[start:end].astype(np.float32),
        ))
        start = end
    return trajs, meta


def episode_return(env, act, seed):
    """Return of one episode of `env` reset with `seed`, acting with `act(obs)`."""
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, r, terminated, truncated, _ = env.step(act(obs))
        total += float(r)
        done = terminated or truncated
    return total


def random_return(episodes=100, seed=1):
    """Mean return of the uniform random policy over `episodes` episodes."""
    import gymnasium as gym

    env = gym.make(ENV_ID)
    env.action_space.seed(seed)
    rets = [episode_return(env, lambda _: env.action_space.sample(), seed + k)
            for k in range(episodes)]
    return sum(rets) / len(rets)


class Reached(Exception):
    """Raised from the round callback to stop training at the target score."""


def build(trajs, seed):
    """The tutorial's learner, reward net and GAIL trainer, on 8 CartPole-v1 envs."""
    import numpy as np
    from imitation.algorithms.adversarial.gail import GAIL
    from imitation.data.wrappers import RolloutInfoWrapper
    from imitation.rewards.reward_nets import BasicRewardNet
    from imitation.util.networks import RunningNorm
    from imitation.util.util import make_vec_env
    from stable_baselines3 import PPO
    from stable_baselines3.ppo import MlpPolicy

    env = make_vec_env(
        ENV_ID,
        rng=np.random.default_rng(seed),
        n_envs=8,
        post_wrappers=[lambda env, _: RolloutInfoWrapper(env)],
    )
    learner = PPO(env=env, policy=MlpPolicy, batch_size=64, ent_coef=0.0,
                  learning_rate=0.0004, gamma=0.95, n_epochs=5, seed=seed, device="cpu")
    reward_net = BasicRewardNet(observation_space=env.observation_space,
                                action_space=env.action_space,
                                normalize_input_layer=RunningNorm)
    gail = GAIL(demonstrations=trajs, demo_batch_size=1024, gen_replay_buffer_capacity=512,
                n_disc_updates_per_round=8, venv=env, gen_algo=learner,
                reward_net=reward_net, allow_variable_horizon=True)
    env.seed(seed)
    return gail, learner


def train(gail, learner, steps, check):
    """Runs gail.train(steps), calling `check(round)` after each round; returns the seconds
    spent training (the checks' own time excluded) and the round it stopped at, if it did."""
    spent = {"eval": 0.0, "stopped": None}

    def callback(round_num):
        if check is None:
            return
        t = time.perf_counter()
        hit = check(round_num)
        spent["eval"] += time.perf_counter() - t
        if hit:
            spent["stopped"] = round_num
            raise Reached

    t = time.perf_counter()
    with contextlib.suppress(Reached):
        gail.train(steps, callback=callback)
    return time.perf_counter() - t - spent["eval"], spent


def main():
    args = parse_args()
    if args.steps <= 0 or args.threads <= 0:
        raise SystemExit("--steps and --threads must be positive")
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(args.threads)
    out = sys.stdout
    with contextlib.redirect_stdout(sys.stderr):
        result = run(args)
    result["wall_secs"] = time.perf_counter() - T_START
    peak_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    result["peak_rss_mib"] = peak_kib / 1024.0
    print(json.dumps(result), file=out)


def run(args):
    """Everything but the final report: build, train, and evaluate if --to-score is given."""
    import gymnasium as gym
    import torch
    from importlib.metadata import version

    torch.set_num_threads(args.threads)
    trajs, meta = load_trajectories(args.demos)
    expert = float(meta["expert_return"])
    gail, learner = build(trajs, args.seed)
    check, scores = None, []
    if args.to_score is not None:
        rand = args.random_return if args.random_return is not None else random_return()
        eval_env = gym.make(ENV_ID)

        def act(obs):
            return int(learner.predict(obs, deterministic=True)[0])

        def check(round_num):
            rets = [episode_return(eval_env, act, 10_000 + k) for k in range(10)]
            score = (sum(rets) / len(rets) - rand) / (expert - rand)
            scores.append((learner.num_timesteps, score, time.perf_counter() - T_START))
            return score >= args.to_score

    train_secs, spent = train(gail, learner, args.steps, check)
    result = {
        "env": ENV_ID, "steps": int(learner.num_timesteps), "train_secs": train_secs,
        "env_steps_per_s": learner.num_timesteps / train_secs, "threads": args.threads,
        "demo_episodes": len(trajs), "expert_return": expert,
        "imitation": version("imitation"), "sb3": version("stable_baselines3"),
        "torch": torch.__version__, "gymnasium": gym.__version__,
    }
    if args.to_score is not None:
        reached = spent["stopped"] is not None
        result.update({
            "to_score": args.to_score, "random_return": rand, "reached": reached,
            "eval_secs": spent["eval"], "checks": scores,
            "score": scores[-1][1] if scores else None,
            "steps_to_score": int(learner.num_timesteps) if reached else None,
            "train_secs_to_score": train_secs if reached else None,
            "wall_secs_to_score": scores[-1][2] if reached else None,
        })
    return result


if __name__ == "__main__":
    main()
