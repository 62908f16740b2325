#!/usr/bin/env python3
"""Times stable-baselines3's SAC: env steps per second of its training phase.

SAC("MlpPolicy", env, learning_starts=1000, batch_size=256,
policy_kwargs=dict(net_arch=[256, 256])): 1000 warm-up steps (random actions, no gradient
step, not timed), then --steps steps of one gradient step per env step (timed). Torch is
pinned to --threads threads: OMP/MKL/OPENBLAS_NUM_THREADS are set before torch is imported,
then torch.set_num_threads. Prints one line of JSON.

    .venv-reference/bin/python scripts/python_reference/sac_speed.py --env HalfCheetah-v4 --steps 2000 --threads 1
"""
import argparse
import json
import os
import time

LEARNING_STARTS = 1000


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--env", default="HalfCheetah-v4", help="HalfCheetah-v4 or Humanoid-v4")
    p.add_argument("--steps", type=int, default=2000, help="timed steps after the warm-up")
    p.add_argument("--threads", type=int, default=1, help="torch intra-op threads")
    p.add_argument("--seed", type=int, default=0)
    return p.parse_args()


def main():
    args = parse_args()
    if args.steps <= 0 or args.threads <= 0:
        raise SystemExit("--steps and --threads must be positive")
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(args.threads)
    import gymnasium as gym
    import stable_baselines3
    import torch
    from stable_baselines3 import SAC

    torch.set_num_threads(args.threads)
    env = gym.make(args.env)
    model = SAC(
        "MlpPolicy",
        env,
        learning_starts=LEARNING_STARTS,
        batch_size=256,
        policy_kwargs=dict(net_arch=[256, 256]),
        seed=args.seed,
        device="cpu",
    )
    model.learn(total_timesteps=LEARNING_STARTS)
    t = time.perf_counter()
    model.learn(total_timesteps=args.steps, reset_num_timesteps=False)
    secs = time.perf_counter() - t
    print(json.dumps({
        "env": args.env,
        "env_steps_per_s": args.steps / secs,
        "threads": args.threads,
        "torch_threads": torch.get_num_threads(),
        "sb3": stable_baselines3.__version__,
        "torch": torch.__version__,
        "steps": args.steps,
        "secs": secs,
    }))


if __name__ == "__main__":
    main()
