"""train(): every kind of algorithm from Python, its configuration overrides, progress, the
GIL released, Ctrl-C with the checkpoint kept, resume, and bad input."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import imitate
from conftest import EXPERTS


def checkpoint_iteration(run):
    """The iteration a run's checkpoint holds (safetensors metadata `state`, JSON)."""
    with open(run / "checkpoint.safetensors", "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        header = json.loads(f.read(n))
    return json.loads(header["__metadata__"]["state"])["iteration"]


def test_bc_imitates_the_cartpole_expert(cartpole_demos, tmp_path):
    policy = imitate.train("bc", "CartPole-v1", cartpole_demos, out=tmp_path / "bc", progress=False)
    assert policy.algo == "bc" and policy.path == tmp_path / "bc"
    assert (tmp_path / "bc" / "demos.npz").exists(), "a Demonstrations object is saved with the run"
    score = imitate.evaluate(policy, "CartPole-v1", episodes=10, seed=100)
    assert score["mean_return"] >= 475, score


def test_gail_reports_progress_and_takes_config_overrides(cartpole_demos, tmp_path):
    seen = []
    policy = imitate.train(
        "gail", "CartPole-v1", cartpole_demos, steps=4096, seed=1, out=tmp_path / "g",
        config={"gail": {"disc_lr": 1e-4, "reward": "logit", "grad_penalty": 10.0,
                         "absorbing": True}, "eval_episodes": 3},
        progress=lambda done, total, latest: seen.append((done, total)),
    )
    # Called once per iteration of 8 envs x 32 steps.
    assert seen == [(256 * (i + 1), 4096) for i in range(16)], seen
    config = json.loads((tmp_path / "g" / "config.json").read_text())
    assert config["gail"]["disc_lr"] == 1e-4 and config["eval_episodes"] == 3
    assert config["gail"]["reward"] == "logit"
    assert config["gail"]["grad_penalty"] == 10.0 and config["gail"]["absorbing"] is True
    header = (tmp_path / "g" / "metrics.csv").read_text().splitlines()[0].split(",")
    assert {"disc_grad_penalty", "disc_input_grad_norm", "absorbing_reward"} <= set(header)
    assert config["method"] == "gail" and config["seed"] == 1
    assert policy.meta["env_steps"] == 4096


def test_airl_saves_its_reward_and_ppo_learns_from_it(cartpole_demos, tmp_path):
    imitate.train("airl", "CartPole-v1", cartpole_demos, steps=4096, out=tmp_path / "airl",
                  config={"gail": {"absorbing": True}}, eval_episodes=2, progress=False)
    meta = json.loads((tmp_path / "airl" / "reward.json").read_text())
    assert meta["env_id"] == "CartPole-v1" and meta["absorbing"] is True
    assert meta["airl"]["state_only"] is True
    reward = {"run": str(tmp_path / "airl"), "terms": "shaped"}
    policy = imitate.train("ppo", "CartPole-v1", steps=2048, out=tmp_path / "ppo", eval_episodes=2,
                           config={"reward": reward}, progress=False)
    assert policy.algo == "ppo"
    config = json.loads((tmp_path / "ppo" / "config.json").read_text())
    assert config["reward"] == reward
    header = (tmp_path / "ppo" / "metrics.csv").read_text().splitlines()[0].split(",")
    assert "learned_reward_mean" in header


def test_the_tuned_discriminator_preset_is_applied_before_config(cartpole_demos, tmp_path):
    lunar = imitate.record_demos(EXPERTS / "LunarLander-v3", episodes=1, out=tmp_path / "lunar.npz")
    imitate.train("gail", "LunarLander-v3", lunar, steps=256, out=tmp_path / "t", eval_episodes=1,
                  disc_preset="tuned", config={"gail": {"disc_lr": 3e-4}}, progress=False)
    gail = json.loads((tmp_path / "t" / "config.json").read_text())["gail"]
    # The sweep's choice for LunarLander-v3, and the config dict over it.
    assert (gail["disc_updates"], gail["reward"], gail["disc_lr"]) == (64, "log-one-minus-d", 3e-4)
    with pytest.raises(ValueError, match="disc_preset: is for adversarial methods, not bc"):
        imitate.train("bc", "CartPole-v1", cartpole_demos, out=tmp_path / "a", disc_preset="tuned")
    with pytest.raises(ValueError, match="disc_preset: unknown `best`"):
        imitate.train("gail", "CartPole-v1", cartpole_demos, out=tmp_path / "b", disc_preset="best")
    with pytest.raises(ValueError, match="no tuned discriminator preset for Acrobot-v1"):
        imitate.train("gail", "Acrobot-v1", cartpole_demos, out=tmp_path / "c", disc_preset="tuned")


def test_an_expert_trains_through_a_gymnasium_env_object(tmp_path):
    import gymnasium as gym

    policy = imitate.train("ppo", gym.make("CartPole-v1"), steps=2048, out=tmp_path / "e",
                           eval_episodes=2, progress=False)
    assert policy.algo == "ppo" and policy.env_id == "CartPole-v1"
    assert policy.meta["env_steps"] == 2048


def test_the_gil_is_released_while_training(cartpole_demos, tmp_path):
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    start = time.perf_counter()
    imitate.train("gail", "CartPole-v1", cartpole_demos, steps=16384, out=tmp_path / "g",
                  eval_episodes=2, progress=False)
    elapsed = time.perf_counter() - start
    stop.set()
    t.join()
    during = [x for x in ticks if start <= x <= start + elapsed]
    # The other thread ran throughout (it sleeps 1 ms a tick): at least a third of the ticks
    # a free GIL would give it.
    assert elapsed > 0.2 and len(during) > elapsed * 1000 / 3 / 1.2, (elapsed, len(during))


def test_an_interrupt_keeps_the_checkpoint_and_resume_finishes_exactly(cartpole_demos, tmp_path):
    whole = imitate.train("gail", "CartPole-v1", cartpole_demos, steps=8192, out=tmp_path / "whole",
                          eval_episodes=5, progress=False)

    def interrupt(done, total, latest):
        if done >= 4096:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        imitate.train("gail", "CartPole-v1", cartpole_demos, steps=8192, out=tmp_path / "cut",
                      eval_episodes=5, progress=interrupt)
    # Stopped after the iteration that reached 4,096 steps (the 16th of 8 envs x 32 steps),
    # and saved there.
    assert checkpoint_iteration(tmp_path / "cut") == 16
    assert not (tmp_path / "cut" / "policy.json").exists()
    resumed = imitate.train("gail", "CartPole-v1", out=tmp_path / "cut", resume=True, progress=False)
    assert resumed.meta["env_steps"] == 8192
    assert resumed.eval_return == whole.eval_return
    a = (tmp_path / "whole" / "policy.safetensors").read_bytes()
    b = (tmp_path / "cut" / "policy.safetensors").read_bytes()
    assert a == b, "the resumed run ends with the same weights as the uninterrupted one"


def test_resume_trains_on_to_a_new_budget_and_refuses_what_would_change_the_run(
        cartpole_demos, tmp_path):
    sac = {"learning_starts": 200, "hidden": [16], "batch_size": 16, "steps_per_iteration": 100}
    args = dict(eval_episodes=2, config={"sqil": {"sac": sac}}, progress=False)
    straight = imitate.train("sqil", "CartPole-v1", cartpole_demos, steps=500,
                             out=tmp_path / "straight", **args)
    run = tmp_path / "longer"
    imitate.train("sqil", "CartPole-v1", cartpole_demos, steps=300, out=run, **args)
    longer = imitate.train("sqil", "CartPole-v1", out=run, resume=True, steps=500, progress=False)
    # SAC's training does not depend on the budget: 300 steps taken on to 500 are 500 steps.
    assert longer.meta["env_steps"] == 500
    assert json.loads((run / "config.json").read_text())["total_steps"] == 500
    assert longer.eval_return == straight.eval_return
    assert (run / "policy.safetensors").read_bytes() == \
        (tmp_path / "straight" / "policy.safetensors").read_bytes()
    for kwargs, match in [
        ({"demos": cartpole_demos}, "demos: resume=True continues the run in .* with its saved demos"),
        ({"seed": 1}, "seed: resume=True continues"),
        ({"force": True}, "force: resume=True continues"),
        ({"disc_preset": "paper"}, "disc_preset: resume=True continues"),
        ({"config": {"sqil": {"sac": {"batch_size": 8}}}},
         r"config: resume=True continues the saved configuration; the one change it takes is DAgger's rounds"),
        ({"config": {"dagger": {"rounds": 3}}}, "config: resume=True continues the saved configuration"),
    ]:
        with pytest.raises(ValueError, match=match):
            imitate.train("sqil", "CartPole-v1", out=run, resume=True, progress=False, **kwargs)
    with pytest.raises(ValueError, match=r"algo: the run in .* is `sqil`, not `dac`"):
        imitate.train("dac", "CartPole-v1", out=run, resume=True, progress=False)
    with pytest.raises(ValueError, match=r"env: the run in .* is on `CartPole-v1`, not `LunarLander-v3`"):
        imitate.train("sqil", "LunarLander-v3", out=run, resume=True, progress=False)
    bc = tmp_path / "bc"
    imitate.train("bc", "CartPole-v1", cartpole_demos, out=bc, eval_episodes=1, progress=False)
    with pytest.raises(ValueError, match="steps: BC takes no environment steps"):
        imitate.train("bc", "CartPole-v1", out=bc, resume=True, steps=1000, progress=False)


def test_a_resumed_expert_keeps_its_own_budget_unless_given_one(tmp_path):
    run = tmp_path / "ppo"
    imitate.train("ppo", "CartPole-v1", steps=2048, out=run, eval_episodes=1, progress=False)
    # A resumed expert once took the default budget (150,000 steps) for its own.
    again = imitate.train("ppo", "CartPole-v1", out=run, resume=True, eval_episodes=2,
                          progress=False)
    config = json.loads((run / "config.json").read_text())
    assert again.meta["env_steps"] == 2048 and config["total_steps"] == 2048
    assert config["eval_episodes"] == 2
    more = imitate.train("ppo", "CartPole-v1", out=run, resume=True, steps=4096, progress=False)
    assert more.meta["env_steps"] == 4096
    with pytest.raises(ValueError, match=r"algo: the run in .* is `ppo`, not `sac`"):
        imitate.train("sac", "CartPole-v1", out=run, resume=True, progress=False)


def test_ctrl_c_stops_a_run_with_its_checkpoint(cartpole_demos, tmp_path):
    demos = tmp_path / "demos.npz"
    cartpole_demos.save(demos)
    out = tmp_path / "run"
    # Python installs its Ctrl-C handler only where SIGINT is not ignored at start, and a shell
    # without job control starts its background jobs (a CI run under `nohup ... &`) ignoring
    # it: the child sets the handler itself, as an interactive Python has it.
    script = (
        "import signal\n"
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "import imitate\n"
        f"imitate.train('gail', 'CartPole-v1', {str(demos)!r}, steps=10_000_000, out={str(out)!r}, progress=False)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.time() + 60
        while not (out / "metrics.csv").exists() or len((out / "metrics.csv").read_text().splitlines()) < 3:
            assert proc.poll() is None and time.time() < deadline, proc.stderr.read() if proc.poll() is not None else "timeout"
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        # A failed wait must not leave a 10M-step run behind.
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode != 0
    assert "KeyboardInterrupt" in err and "interrupted at iteration" in err, err
    rows = (out / "metrics.csv").read_text().splitlines()
    # The checkpoint holds the last iteration written (a header line, then one per iteration).
    assert checkpoint_iteration(out) == len(rows) - 1 >= 2


def test_bad_arguments_raise_python_exceptions_naming_them(cartpole_demos, tmp_path):
    with pytest.raises(ValueError, match="algo: unknown `gial`; expected ppo, sac, bc, gail"):
        imitate.train("gial", "CartPole-v1", cartpole_demos)
    with pytest.raises(ValueError, match="demos: an imitation method needs demonstrations"):
        imitate.train("gail", "CartPole-v1", out=tmp_path / "a")
    with pytest.raises(ValueError, match="config: unknown field `gail.disc_lrr`"):
        imitate.train("gail", "CartPole-v1", cartpole_demos, out=tmp_path / "b", config={"gail": {"disc_lrr": 1}})
    with pytest.raises(ValueError, match="disc_lr"):
        imitate.train("gail", "CartPole-v1", cartpole_demos, out=tmp_path / "c", config={"gail": {"disc_lr": -1.0}})
    with pytest.raises(ValueError, match="config: unknown variant `-log D`.*minus-log-d"):
        imitate.train("gail", "CartPole-v1", cartpole_demos, out=tmp_path / "e", config={"gail": {"reward": "-log D"}})
    with pytest.raises(ValueError, match="config: invalid type"):
        imitate.train("gail", "CartPole-v1", cartpole_demos, out=tmp_path / "d", config={"seed": "zero"})
    with pytest.raises(ValueError, match="steps"):
        imitate.train("gail", "CartPole-v1", cartpole_demos, out=tmp_path / "e", steps=0)
    with pytest.raises(ValueError, match="expert: dagger needs the expert"):
        imitate.train("dagger", "CartPole-v1", cartpole_demos, out=tmp_path / "f")
    with pytest.raises(ValueError, match="expert: is for dagger"):
        imitate.train("bc", "CartPole-v1", cartpole_demos, out=tmp_path / "g", expert=EXPERTS / "CartPole-v1")
    with pytest.raises(ValueError, match="demos: an expert"):
        imitate.train("ppo", "CartPole-v1", cartpole_demos)
    with pytest.raises(ValueError, match="demonstrations are for `CartPole-v1`, not `LunarLander-v3`"):
        imitate.train("bc", "LunarLander-v3", cartpole_demos, out=tmp_path / "h")
    with pytest.raises(OverflowError):
        imitate.train("bc", "CartPole-v1", cartpole_demos, seed=-1)
    with pytest.raises(ValueError, match="out: resume=True needs the run directory"):
        imitate.train("gail", "CartPole-v1", resume=True)
    with pytest.raises(ValueError, match="holds no run"):
        imitate.train("gail", "CartPole-v1", out=tmp_path / "none", resume=True)
    done = tmp_path / "done"
    imitate.train("bc", "CartPole-v1", cartpole_demos, out=done, progress=False, eval_episodes=1)
    with pytest.raises(FileExistsError, match="already holds a run"):
        imitate.train("bc", "CartPole-v1", cartpole_demos, out=done, progress=False)
    imitate.train("bc", "CartPole-v1", cartpole_demos, out=done, progress=False, eval_episodes=1, force=True)


def test_dagger_labels_with_an_expert(cartpole_demos, tmp_path):
    policy = imitate.train(
        "dagger", "CartPole-v1", cartpole_demos, expert=imitate.Policy.load(EXPERTS / "CartPole-v1"),
        out=tmp_path / "d", config={"dagger": {"rounds": 2, "round_steps": 500}}, eval_episodes=5,
        progress=False,
    )
    assert policy.algo == "dagger" and policy.eval_return >= 475
    config = json.loads((tmp_path / "d" / "config.json").read_text())
    assert config["total_steps"] == 1000
    # Resumed, a finished run takes one more round: its budget is rounds, not steps.
    with pytest.raises(ValueError, match=r"steps: DAgger's budget is its rounds"):
        imitate.train("dagger", "CartPole-v1", out=tmp_path / "d", resume=True, steps=2000)
    imitate.train("dagger", "CartPole-v1", out=tmp_path / "d", resume=True,
                  config={"dagger": {"rounds": 3}}, progress=False)
    config = json.loads((tmp_path / "d" / "config.json").read_text())
    assert config["dagger"]["rounds"] == 3 and config["total_steps"] == 1500


def test_dac_and_sqil_train_on_sac(cartpole_demos, tmp_path):
    demos = imitate.record_demos(EXPERTS / "LunarLanderContinuous-v3", episodes=1,
                                 out=tmp_path / "lunar.npz")
    sac = {"learning_starts": 200, "hidden": [16], "batch_size": 16, "steps_per_iteration": 100}
    for algo, extra in [("dac", {"disc_hidden": [8], "disc_batch_size": 16}), ("sqil", {})]:
        out = tmp_path / algo
        policy = imitate.train(algo, "LunarLanderContinuous-v3", demos, steps=300, out=out,
                               eval_episodes=1, config={algo: {"sac": sac, **extra}},
                               progress=False)
        assert policy.algo == algo
        config = json.loads((out / "config.json").read_text())
        assert config[algo]["sac"]["hidden"] == [16] and config.get("gail") is None
        header = (out / "metrics.csv").read_text().splitlines()[0].split(",")
        assert "q_loss" in header and ("disc_acc_policy" in header) == (algo == "dac")
    with pytest.raises(ValueError, match="unknown field `dac.disc_size`"):
        imitate.train("dac", "LunarLanderContinuous-v3", demos, out=tmp_path / "x",
                      config={"dac": {"disc_size": 3}}, progress=False)
    # On a discrete task the learner is discrete SAC; its policy acts with indices.
    policy = imitate.train("sqil", "CartPole-v1", cartpole_demos, steps=300, out=tmp_path / "y",
                           eval_episodes=1, config={"sqil": {"sac": sac}}, progress=False)
    assert policy.algo == "sqil" and int(policy.predict([0.0, 0.0, 0.0, 0.0])[0]) in (0, 1)
    with pytest.raises(ValueError, match="not `CartPole-v1`"):
        imitate.train("sqil", "CartPole-v1", demos, out=tmp_path / "z", progress=False)
