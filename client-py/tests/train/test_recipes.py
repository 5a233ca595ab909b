"""Recipes ship in the package, list with a description, load into valid SB3 arguments, and
refuse an unknown name or a malformed file by name; ``--hyper`` overrides any key."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from wmr_gym import train
from wmr_gym.train import recipes
from wmr_gym.train.algos import algo_class, make_model, model_kwargs

torch.set_num_threads(1)


def test_the_issue_recipes_ship_and_list_with_a_description(capsys: pytest.CaptureFixture[str]) -> None:
    assert {"sac", "sac-jax", "crossq", "ppo", "sac-her", "residual-stc"} <= set(recipes.names())
    assert train.main(["--list-recipes"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == recipes.names()
    assert all(len(line.split()) > 2 for line in lines)  # each has its one-line description


def test_recipes_load_with_their_settings() -> None:
    sac, ppo, her, res = (recipes.load(n) for n in ("sac", "ppo", "sac-her", "residual-stc"))
    assert sac.algo == "sac" and sac.num_envs == 4 and sac.hyper["gamma"] == 0.99
    assert sac.hyper["batch_size"] == 256 and sac.hyper["learning_starts"] == 2000 and sac.hyper["ent_coef"] == "auto"
    assert sac.hyper["policy_kwargs"] == {"net_arch": [128, 128]} and sac.config["control_period"] == 0.1
    assert ppo.num_envs == 64 and ppo.hyper["n_steps"] == 128 and ppo.hyper["gae_lambda"] == 0.95
    assert ppo.hyper["learning_rate"] == "lin_0.0003"
    assert sac.config["include_body_goal"] and ppo.config["include_body_goal"] and ppo.config["control_period"] == 0.1
    assert her.env == "WMR/PoseRegulationGoal-v0" and her.hyper["policy"] == "MultiInputPolicy"
    assert her.hyper["gamma"] == 0.95 and her.hyper["learning_rate"] == 1e-3 and her.hyper["policy_kwargs"] == {"net_arch": [256, 256, 256]}
    assert her.hyper["replay_buffer_kwargs"] == {"n_sampled_goal": 4, "goal_selection_strategy": "future"}
    assert res.config["residual"] == "stc" and res.config["residual_scale"] == 0.3 and res.eval["suite"] == "sinusoids"
    from stable_baselines3 import HerReplayBuffer

    _, kw = model_kwargs(her.hyper)
    assert kw["replay_buffer_class"] is HerReplayBuffer


def test_an_unknown_recipe_lists_the_known_ones(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(recipes.RecipeError, match="unknown recipe 'nope'.*sac-her"):
        recipes.load("nope")
    assert train.main(["--recipe", "nope"]) == 2
    err = capsys.readouterr().err
    assert "unknown recipe 'nope'" in err and "residual-stc" in err


def test_bad_yaml_names_the_file_and_the_parser_message(tmp_path: Path) -> None:
    bad = tmp_path / "broken.yml"
    bad.write_text("description: x\nalgo: sac\nhyper: {gamma: [0.99\n")
    with pytest.raises(recipes.RecipeError, match=r"(?s)broken\.yml: not valid YAML: .*broken\.yml\", line 3"):
        recipes.parse(bad)
    odd = tmp_path / "odd.yml"
    odd.write_text("description: x\nalgo: sac\nenv: WMR/PoseRegulation-v0\nhyperr: {}\n")
    with pytest.raises(recipes.RecipeError, match="odd.yml: unknown keys hyperr"):
        recipes.parse(odd)


def test_a_broken_shipped_recipe_is_refused_by_the_cli(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "mine.yml").write_text("algo: [sac\n")
    monkeypatch.setattr(recipes, "RECIPE_DIR", tmp_path)
    assert train.main(["--recipe", "mine", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "mine.yml: not valid YAML" in err


def test_hyper_overrides_any_key_verbose_and_device_included(backend: str) -> None:
    from wmr_gym.sb3 import SB3VecEnv

    hyper = {**recipes.load("sac").hyper, **train.algos.parse_hyper(["verbose=1", "device=cpu", "buffer_size=1000"])}
    env = SB3VecEnv(1, backend=backend, tau=2.0, control_period=0.1)
    try:
        model = make_model("sac", env, seed=0, hyper=hyper)
    finally:
        env.close()
    assert model.verbose == 1 and model.device.type == "cpu" and model.buffer_size == 1000
    assert hyper["policy_kwargs"] == {"net_arch": [128, 128]}  # SB3 did not write into the recipe's dict


@pytest.mark.parametrize("name", recipes.names())
def test_every_recipe_builds_its_model(name: str, backend: str) -> None:
    from wmr_gym.train.envs import make_vec_env

    r = recipes.load(name)  # on its own number of envs: PPO's minibatch must fit its rollout
    task = {"tau": 2.0, "control_period": 0.1}
    env = make_vec_env(r.env, r.num_envs, task, seed=0, backend=backend, server_name=None)
    try:  # the task config is the server's to check (residual-stc needs the residual mode)
        model = make_model(r.algo, env, seed=0, hyper={**r.hyper, **({"buffer_size": 100} if "buffer_size" in r.hyper else {})})
    finally:
        env.close()
    assert type(model) is algo_class(r.algo) and model.gamma == r.hyper["gamma"]


def test_lin_values_are_linear_schedules_to_zero_and_a_bad_one_is_named() -> None:
    _, kw = model_kwargs({"learning_rate": "lin_0.001", "clip_range": "lin_0.2", "gamma": 0.99})
    lr, clip = kw["learning_rate"], kw["clip_range"]
    assert lr(1.0) == pytest.approx(1e-3) and lr(0.25) == pytest.approx(2.5e-4) and lr(0.0) == 0.0
    assert clip(0.5) == pytest.approx(0.1) and kw["gamma"] == 0.99
    assert model_kwargs({"learning_rate": 3e-4})[1]["learning_rate"] == 3e-4
    with pytest.raises(ValueError, match="learning_rate 'lin_fast'.*lin_<number>"):
        model_kwargs({"learning_rate": "lin_fast"})
