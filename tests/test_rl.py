"""SB3 baselines: hyperparameter files, training runs end to end, resumption, sweeps."""

import json

import gymnasium as gym
import numpy as np
import pytest

import nocgym  # noqa: F401
from nocgym.bench import parse_suite, read_records, run_suite
from nocgym.cli import main
from nocgym.rl import load_artifact, load_hyperparams
from nocgym.rl.sweep import run_sweep, sweep_runs
from nocgym.rl.train import Run, read_state, status, train
from nocgym.rl.wrappers import Observed

ENV = "nocgym/Hexrotor-Hover-v0"  # short episodes while untrained: cheap evaluations
PPO_TINY = {"timesteps": 512, "n_envs": 4, "n_steps": 64, "batch_size": 128,
            "eval_freq": 100_000, "eval_episodes": 2, "checkpoint_freq": 256}


def test_hyperparameter_files_merge_defaults_env_tables_and_overrides():
    joint = load_hyperparams("ppo", "nocgym/Joint-v0")
    assert joint.algo_kwargs["gamma"] == 0.995 and joint.n_envs == 128
    assert load_hyperparams("ppo", "nocgym/Ballbot-Joystick-v0").algo_kwargs["gamma"] == 0.99
    assert load_hyperparams("sac", ENV).max_minutes is None
    assert load_hyperparams("sac", ENV, {"max_minutes": 2}).max_minutes == 2.0
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['n_step'\]"):
        load_hyperparams("ppo", ENV, {"n_step": 8})
    with pytest.raises(ValueError, match="net_arch must be list"):
        load_hyperparams("sac", ENV, {"net_arch": 64})
    with pytest.raises(ValueError, match="unknown algorithm 'dqn'"):
        load_hyperparams("dqn", ENV)
    with pytest.raises(ValueError, match="max_minutes must be > 0"):
        load_hyperparams("ppo", ENV, {"max_minutes": float("nan")})
    known = r"\['autopilot', 'heading', 'mocap'\]"
    with pytest.raises(ValueError, match=rf"observer must be one of {known}, got"):
        load_hyperparams("ppo", ENV, {"observer": "ekf"})
    with pytest.raises(ValueError, match="checkpoint_freq must be >= 1"):
        load_hyperparams("ppo", ENV, {"checkpoint_freq": 0})
    hover = load_hyperparams("ppo", ENV, {"reward_weights": {"position_weight": 3}})
    assert hover.reward_weights == {"position_weight": 3.0}
    with pytest.raises(ValueError, match="'duration' is not a reward weight"):
        load_hyperparams("ppo", ENV, {"reward_weights": {"duration": 5.0}})
    with pytest.raises(ValueError, match="does not take them"):
        load_hyperparams("ppo", ENV, {"reward_weights": {"tilt_weight": 1.0}})
    with pytest.raises(ValueError, match="position_weight must be a number >= 0"):
        load_hyperparams("ppo", ENV, {"reward_weights": {"position_weight": -1}})
    assert load_hyperparams("ppo", ENV, {"learning_rate": "lin_1e-3"}).algo_kwargs[
        "learning_rate"
    ] == "lin_1e-3"
    with pytest.raises(ValueError, match="learning_rate must be a number > 0 or 'lin_<number>'"):
        load_hyperparams("ppo", ENV, {"learning_rate": "cos_1e-3"})
    # the budget is not part of a run's identity; the algorithm's settings are
    a, b = load_hyperparams("ppo", ENV), load_hyperparams("ppo", ENV, {"timesteps": 9})
    assert a.identity() == b.identity()
    assert a.identity() != load_hyperparams("ppo", ENV, {"gamma": 0.9}).identity()


def test_the_training_env_pays_the_reward_weights_it_is_given():
    from nocgym.rl.train import make_env

    paid = {}
    for weight in (0.0, 1.0):
        env = make_env(ENV, "nominal", reward_weights={"position_weight": weight})
        env.reset(seed=0)
        paid[weight] = env.step(np.zeros(env.action_space.shape, np.float32))[4]["reward_position"]
        env.close()
    assert paid[0.0] == 0.0 and paid[1.0] > 0.0


def test_a_training_env_that_holds_actions_steps_the_env_that_many_times_per_action():
    from nocgym.rl.train import make_env

    for bad in (0, True):
        with pytest.raises(ValueError, match="action_repeat must be"):
            load_hyperparams("ppo", ENV, {"action_repeat": bad})
    assert load_hyperparams("ppo", ENV, {"action_repeat": 4}).identity()["action_repeat"] == 4
    held, single = make_env(ENV, "nominal", action_repeat=4), make_env(ENV, "nominal")
    held.reset(seed=0)
    single.reset(seed=0)
    action = np.zeros(held.action_space.shape, np.float32)
    _, reward, *_, info = held.step(action)
    rewards = [single.step(action)[1] for _ in range(4)]
    assert info["time"] == pytest.approx(4 * held.unwrapped.dt)
    assert reward == pytest.approx(sum(rewards))


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny PPO run on two worker processes, the train -> file -> bench path."""
    out = tmp_path_factory.mktemp("rl")
    meta = train("ppo", ENV, overrides=PPO_TINY, out=out, workers=2, progress=False)
    return out, meta


def test_a_short_run_spends_its_budget_evaluates_and_records_the_machine(trained):
    out, meta = trained
    b = meta["budget"]
    assert b["timesteps_done"] >= 512 and b["complete"] and b["stopped_by"] == "timesteps"
    assert b["workers"] == 2 and b["cores"] >= 1 and len(b["loadavg"]) == 3
    assert b["wall_seconds"] > 0 and len(b["sittings"]) == 1
    # eval_freq above the budget: still evaluated, at the end
    curve = json.loads((out / "training/ppo/nominal/seed0/Hexrotor-Hover-v0.json").read_text())
    assert curve["timesteps"] == [b["timesteps_done"]] and len(curve["return_mean"]) == 1
    assert meta["final_eval"]["return_mean"] == curve["return_mean"][0]
    assert meta["final_eval"]["success_rate"] in (0.0, 0.5, 1.0)
    policy = out / "policies/ppo/nominal/seed0/Hexrotor-Hover-v0.zip"
    assert policy.stat().st_size < 1_000_000
    assert policy.with_suffix(".vecnormalize.pkl").is_file()
    # Hover trains on the autopilot: four commands, in the units its action_map gives
    assert meta["observer"] == "autopilot" and meta["action_shape"] == [4]
    assert meta["action_map"]["kind"] == "normalized" and len(meta["action_map"]["low"]) == 4
    # each command held 4 control steps (25 Hz): the budget counts commands, and steps
    assert meta["sb3_env_wrapper"] == (
        "nocgym.rl.wrappers.Observed(observer='autopilot'), then "
        "nocgym.rl.wrappers.ActionRepeat(n=4)"
    )
    assert meta["action_repeat"] == 4 and b["control_steps"] == 4 * b["timesteps_done"]
    # the estimate (15), the last rotor command (6) and the target in the heading frame (8)
    assert meta["obs_shape"] == [gym.make(ENV).observation_space.shape[0] + 29]


def test_the_policy_runs_in_a_bench_suite_with_its_hash_and_budget(trained, tmp_path):
    out, meta = trained
    path = out / "policies/ppo/nominal/seed0/{env}.zip"
    suite = parse_suite({
        "name": "rl", "envs": [ENV], "profiles": ["nominal"], "seeds": [0],
        "policies": [{"name": "ppo", "kind": "sb3", "path": str(path)}],
    })
    run_suite(suite, tmp_path / "r.jsonl", workers=1, progress=False)
    (r,) = read_records(tmp_path / "r.jsonl")
    assert r["error"] is None and r["steps"] > 0
    assert len(r["policy"]["sha256"]) == 64 and r["policy"]["algo"] == "ppo"
    assert r["policy"]["trained_steps"] == meta["budget"]["control_steps"]


def test_plain_sb3_with_the_vecnormalize_file_acts_as_the_artifact(trained):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    out, _ = trained
    zip_ = out / "policies/ppo/nominal/seed0/Hexrotor-Hover-v0.zip"
    meta = json.loads(zip_.with_suffix(".json").read_text())
    observer, repeat = meta["observer"], meta["action_repeat"]
    assert (observer, repeat) == ("autopilot", 4)  # the sidecar's sb3_env_wrapper chain
    # SB3's env is the chain without ActionRepeat: the loop below holds each command
    # for `repeat` steps as that wrapper does, so that both envs can take the same rotor
    # speeds at every control step.
    venv = DummyVecEnv([lambda: Observed(gym.make(ENV), observer)])
    venv = VecNormalize.load(str(zip_.with_suffix(".vecnormalize.pkl")), venv)
    venv.training, venv.norm_reward = False, False
    model = PPO.load(zip_, device="cpu")
    env = gym.make(ENV)
    artifact = load_artifact(zip_, env)
    # In SB3 the wrapper's autopilot turns the network's commands into rotor speeds; it
    # is called here, so that both envs can be stepped with the same rotor speeds.
    wrapper = venv.envs[0]
    autopilot, wrapper._command = wrapper._command, None
    venv.seed(3)
    obs = venv.reset()
    raw, _ = env.reset(seed=3)
    for step in range(20):
        np.testing.assert_allclose(venv.get_original_obs()[0][: raw.size], raw, rtol=1e-6)
        if step % repeat == 0:  # a decision; the command is held in between
            held, _ = model.predict(obs, deterministic=True)
        ours = artifact.predict(raw)  # rotor speeds: the autopilot runs in the artifact
        np.testing.assert_allclose(autopilot(held[0]), ours, rtol=1e-5, atol=1e-6)
        # Both envs take the same command, so that their states stay equal and each step
        # compares the two loaders on one observation.
        obs, *_ = venv.step(ours[None])
        raw, *_ = env.step(ours)


def test_an_interrupted_run_resumes_from_its_checkpoint_and_a_finished_one_is_skipped(
    tmp_path, monkeypatch
):
    from stable_baselines3.common.vec_env import VecNormalize

    over = {**PPO_TINY, "timesteps": 768}
    calls = {"n": 0}
    step_wait = VecNormalize.step_wait

    def dies_after_a_checkpoint(self):  # Ctrl-C in the middle of the second rollout
        calls["n"] += 1
        if calls["n"] == 100:
            raise KeyboardInterrupt
        return step_wait(self)

    monkeypatch.setattr(VecNormalize, "step_wait", dies_after_a_checkpoint)
    with pytest.raises(KeyboardInterrupt):
        train("ppo", ENV, overrides=over, out=tmp_path, workers=1, progress=False)
    monkeypatch.undo()
    run = Run("ppo", ENV, overrides=over)
    state = read_state(run.paths(tmp_path)["run"])
    assert status(run, tmp_path) == "partial" and 256 <= state["timesteps_done"] < 768
    assert state["sittings"][0]["to_timesteps"] == state["timesteps_done"]
    meta = train("ppo", ENV, overrides=over, out=tmp_path, workers=1, progress=False)
    b = meta["budget"]
    assert not meta["skipped"] and b["complete"] and len(b["sittings"]) == 2
    assert b["sittings"][1]["from_timesteps"] == state["timesteps_done"]
    assert status(run, tmp_path) == "done"
    assert train("ppo", ENV, overrides=over, out=tmp_path, workers=1, progress=False)["skipped"]
    # a larger budget continues the finished run; other settings are refused
    more = train("ppo", ENV, overrides={**over, "timesteps": 1024}, out=tmp_path, workers=1,
                 progress=False)
    assert more["budget"]["timesteps_done"] >= 1024 and len(more["budget"]["sittings"]) == 3
    with pytest.raises(ValueError, match=r"other settings \(gamma differ\).*another --out"):
        train("ppo", ENV, overrides={**over, "gamma": 0.9}, out=tmp_path, workers=1)


def test_a_linear_learning_rate_falls_to_zero_over_the_budget(tmp_path):
    from stable_baselines3 import PPO

    over = {**PPO_TINY, "learning_rate": "lin_1e-3"}  # two rollouts of 256 steps
    train("ppo", ENV, overrides=over, out=tmp_path, workers=1, progress=False)
    path = Run("ppo", ENV, overrides=over).paths(tmp_path)["run"] / "checkpoint/model.zip"
    model = PPO.load(path, device="cpu")
    assert model.lr_schedule(1.0) == pytest.approx(1e-3) and model.lr_schedule(0.5) == 5e-4
    # the last update ran at the end of the budget: at a rate of 0
    assert model.policy.optimizer.param_groups[0]["lr"] == 0.0


def test_sac_checkpoints_its_replay_buffer_and_the_wall_clock_cap_stops_a_sitting(tmp_path):
    over = {"timesteps": 400, "n_envs": 1, "learning_starts": 50, "eval_episodes": 1,
            "checkpoint_freq": 200, "net_arch": [32, 32], "max_minutes": 1e-4}
    meta = train("sac", ENV, overrides=over, out=tmp_path, workers=1, progress=False)
    b = meta["budget"]
    assert b["stopped_by"] == "max_minutes" and not b["complete"]
    assert b["timesteps_done"] < 400 and meta["final_eval"]["timesteps"] == b["timesteps_done"]
    folder = Run("sac", ENV, overrides=over).paths(tmp_path)["run"] / "checkpoint"
    assert (folder / "replay_buffer.pkl").is_file()
    meta = train("sac", ENV, overrides={**over, "max_minutes": 5}, out=tmp_path, workers=1,
                 progress=False)
    assert meta["budget"]["complete"] and meta["budget"]["timesteps_done"] == 400


def test_the_train_command_sweeps_seeds_and_profiles_and_publishes_only_when_asked(
    tmp_path, capsys
):
    args = ["train", "ppo", ENV, "--seeds", "0", "1", "2", "--profiles", "ideal",
            "--timesteps", "128", "--set", "n_envs=2", "--set", "n_steps=64",
            "--set", "batch_size=64", "--set", "eval_episodes=1", "--workers", "1", "--quiet",
            "--out", str(tmp_path / "out"), "--leaderboards", str(tmp_path / "lb")]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "ppo nocgym/Hexrotor-Hover-v0 ideal seed 2: 128 steps" in text
    assert "3 runs: 0 already finished, 3 trained now" in text
    assert not (tmp_path / "lb").exists()
    assert main([*args, "--publish"]) == 0
    assert "3 runs: 3 already finished, 0 trained now" in capsys.readouterr().out
    for seed in (0, 1, 2):
        folder = tmp_path / f"lb/policies/ppo/ideal/seed{seed}"
        assert {p.name for p in folder.iterdir()} == {
            "Hexrotor-Hover-v0.zip", "Hexrotor-Hover-v0.json",
            "Hexrotor-Hover-v0.vecnormalize.pkl",
        }
        assert (tmp_path / f"lb/training/ppo/ideal/seed{seed}/Hexrotor-Hover-v0.json").is_file()
        load_artifact(folder / "Hexrotor-Hover-v0.zip", gym.make(ENV, profile="ideal"))
    assert main([*args[:3], "--seeds", "0", *args[7:], "--publish"]) == 2
    assert "publishing needs >= 3 training seeds" in capsys.readouterr().err
    assert main(["train", "sac", "nocgym/Nope-v0"]) == 2
    assert "unknown env id or tag" in capsys.readouterr().err
    assert main(["train", "ppo,dqn", ENV]) == 2
    assert "unknown algorithm 'dqn'" in capsys.readouterr().err


def test_a_ray_sweep_trains_on_two_workers_and_skips_finished_runs(tmp_path):
    over = {"timesteps": 128, "n_envs": 2, "n_steps": 64, "batch_size": 64, "eval_episodes": 1}
    runs = sweep_runs(["ppo"], [ENV], ["nominal"], [0, 1], over)
    summary = run_sweep(runs, tmp_path, backend="ray", workers=2, progress=False)
    assert (summary.total, summary.skipped, summary.trained) == (2, 0, 2)
    for run in runs:
        assert status(run, tmp_path) == "done"
        policy = run.paths(tmp_path)["policy"]
        assert load_artifact(policy, gym.make(ENV)).meta["seed"] == run.seed
    again = run_sweep(runs, tmp_path, backend="ray", workers=2, progress=False)
    assert (again.skipped, again.trained) == (2, 0)
    with pytest.raises(ValueError, match="seeds repeat"):
        sweep_runs(["ppo"], [ENV], ["nominal"], [0, 0])
    with pytest.raises(ValueError, match="unknown backend 'spark'"):
        run_sweep(runs, tmp_path, backend="spark")
