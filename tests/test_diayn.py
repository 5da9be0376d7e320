"""DIAYN and its SAC learners: the reward and the soft value against hand-computed numbers,
SAC on one-step problems whose best action is known, skills that separate in an empty Pinball
box, skills as options that stop by chance, determinism, files and bad input."""

import math

import numpy as np
import pytest
import torch

from covering.agent import run_option
from covering.cli import main
from covering.config import ConfigError, DIAYNConfig, PinballRunConfig, SACConfig, settled, to_dict
from covering.diayn import (
    Skills,
    gym_env_parts,
    pretrain,
    skill_reward,
    with_skill,
)
from covering.io import CheckpointError
from covering.learners.sac import DiscreteSAC, GaussianSAC, soft_value, tanh_gaussian_log_prob
from covering.options import Option

EMPTY = "covering/PinballEmpty-v0"


def test_skill_reward_is_log_q_minus_log_p():
    # q(z | s') = 0.5 with 3 skills: log 0.5 - log(1/3) = log 1.5; at chance, 0
    reward = skill_reward(torch.log(torch.tensor([0.5, 1 / 3])), 3)
    assert reward.numpy() == pytest.approx([math.log(1.5), 0.0], abs=1e-6)


def test_with_skill_appends_a_one_hot_skill():
    inputs = with_skill(np.array([[0.5, -1.0], [2.0, 3.0]]), np.array([2, 0]), 3)
    assert inputs.tolist() == [[0.5, -1.0, 0, 0, 1], [2.0, 3.0, 1, 0, 0]]


def test_soft_value_by_hand():
    # pi = (0.25, 0.75), Q = (1, 2), alpha 0.5:
    # V = 0.25 (1 - 0.5 log 0.25) + 0.75 (2 - 0.5 log 0.75)
    probs = torch.tensor([[0.25, 0.75]])
    value = soft_value(probs, probs.log(), torch.tensor([[1.0, 2.0]]), 0.5)
    expected = 0.25 * (1 - 0.5 * math.log(0.25)) + 0.75 * (2 - 0.5 * math.log(0.75))
    assert float(value[0]) == pytest.approx(expected, rel=1e-6)


def test_tanh_gaussian_log_prob_matches_torch_distributions():
    mean, log_std = torch.tensor([[0.3, -0.2]]), torch.tensor([[-0.5, 0.1]])
    pre_tanh = torch.tensor([[1.2, -0.7]])
    base = torch.distributions.Normal(mean, log_std.exp())
    squashed = torch.distributions.TransformedDistribution(
        base, [torch.distributions.transforms.TanhTransform()])
    expected = squashed.log_prob(torch.tanh(pre_tanh)).sum(-1)
    assert float(tanh_gaussian_log_prob(pre_tanh, mean, log_std)[0]) == pytest.approx(
        float(expected), abs=1e-4)


TINY_SAC = SACConfig(hidden=(32, 32), lr=3e-3, batch_size=64, gamma=0.9, tau=0.05)


def test_discrete_sac_picks_the_best_arm_of_a_bandit():
    """One step from random states, arm 1 pays 1, the others 0: pi(1 | s) -> 1 as alpha
    shrinks (the target entropy 0 keeps alpha fixed at 0.1: pi ~ exp(Q / 0.1))."""
    rng = np.random.default_rng(0)
    sac = DiscreteSAC(-np.ones(2), np.ones(2), 3,
                      SACConfig(**{**TINY_SAC.__dict__, "target_entropy": 0.0}),
                      generator=torch.Generator().manual_seed(0))
    for _ in range(400):
        obs = torch.as_tensor(rng.uniform(-1, 1, (64, 2)), dtype=torch.float32)
        action = torch.as_tensor(rng.integers(3, size=64))
        reward = (action == 1).float()
        sac.update(obs, action, reward, torch.zeros(64), obs)
    probs = sac.probabilities(rng.uniform(-1, 1, (50, 2)))
    assert probs[:, 1].min() > 0.9


def test_discrete_sac_moves_alpha_towards_its_target_entropy():
    """Alpha rises while the policy's entropy is below target (a large reward gap pulls it
    greedy) and falls while it is above (no reward: the policy stays near uniform)."""
    obs = torch.zeros(64, 1)
    alphas = {}
    for gap, target in ((10.0, 0.98), (0.0, 0.5)):
        sac = DiscreteSAC(-np.ones(1), np.ones(1), 4,
                          SACConfig(**{**TINY_SAC.__dict__, "target_entropy": target}),
                          generator=torch.Generator().manual_seed(0))
        for _ in range(200):
            action = torch.randint(4, (64,), generator=torch.Generator().manual_seed(sac.updates))
            info = sac.update(obs, action, gap * (action == 0).float(), torch.zeros(64), obs)
        alphas[gap] = info["alpha"], info["entropy"]
    assert alphas[10.0][0] > 0.15 and alphas[10.0][1] < 0.98 * math.log(4)
    assert alphas[0.0][0] < 0.07 and alphas[0.0][1] > 0.5 * math.log(4)


def test_gaussian_sac_finds_the_best_action_of_a_one_step_problem():
    """Reward -(a - 0.5)^2 in every state: the policy's actions gather around 0.5."""
    rng = np.random.default_rng(0)
    sac = GaussianSAC(-np.ones(1), np.ones(1), -np.ones(1), np.ones(1),
                      SACConfig(**{**TINY_SAC.__dict__, "alpha": 0.01}),
                      generator=torch.Generator().manual_seed(0))
    generator = torch.Generator().manual_seed(1)
    for _ in range(600):
        obs = torch.as_tensor(rng.uniform(-1, 1, (64, 1)), dtype=torch.float32)
        action = torch.as_tensor(rng.uniform(-1, 1, (64, 1)), dtype=torch.float32)
        sac.update(obs, action, -((action[:, 0] - 0.5) ** 2), torch.zeros(64), obs, generator)
    actions = sac.sample(rng.uniform(-1, 1, (200, 1)), rng)
    assert abs(actions.mean() - 0.5) < 0.1 and actions.std() < 0.25


# A budget that separates 3 skills in the empty box in seconds, with DIAYN's own entropy
# target (0.5 log |A|); the full budget is benchmarks/diayn_separation.py's.
FAST = DIAYNConfig(episodes=60, steps=300, learning_starts=500, updates_per_step=2,
                   discriminator_hidden=(64, 64), held_out_episodes=3,
                   sac=SACConfig(hidden=(64, 64), target_entropy=0.5))


@pytest.fixture(scope="module")
def empty_box_skills():
    make_env, low, high = gym_env_parts(EMPTY, FAST.steps)
    return pretrain(make_env, low, high, FAST, 0, env_name=EMPTY)


def test_three_skills_separate_in_an_empty_pinball_box(empty_box_skills):
    training = empty_box_skills.training
    assert training["discriminator_accuracy"] >= 0.9          # chance is 1/3
    assert min(training["skill_accuracy"]) >= 0.7
    assert training["updates"] > 0


def test_pretraining_is_deterministic_per_seed():
    config = DIAYNConfig(episodes=4, steps=50, parallel=2, learning_starts=100,
                         discriminator_hidden=(16,), held_out_episodes=1,
                         sac=SACConfig(hidden=(16,)))
    make_env, low, high = gym_env_parts(EMPTY, config.steps)
    first, second = (pretrain(make_env, low, high, config, 3, env_name=EMPTY) for _ in range(2))
    for a, b in zip(first.learner.policy.parameters(), second.learner.policy.parameters(),
                    strict=True):
        assert torch.equal(a, b)
    assert first.training["discriminator_accuracy"] == second.training["discriminator_accuracy"]


def test_skills_as_options_initiate_everywhere_and_stop_by_chance(empty_box_skills):
    import gymnasium as gym

    options = empty_box_skills.options(3, seed=0, termination=0.25)
    obs = np.array([[0.2, 0.9, 0.0, 0.0], [0.5, 0.5, 1.0, -1.0]])
    assert all(o.initiation(obs).all() and not o.termination(obs).any() for o in options)
    env = gym.make(EMPTY)
    rng = np.random.default_rng(0)
    durations = []
    for _ in range(400):
        start, _ = env.reset()
        durations.append(run_option(env, options[0], start, 0.99, rng)[3])
    assert np.mean(durations) == pytest.approx(4.0, rel=0.15)   # geometric, mean 1 / 0.25
    always = empty_box_skills.options(1, seed=0, termination=1.0)[0]
    assert run_option(env, always, env.reset()[0], 0.99, rng)[3] == 1
    with pytest.raises(ValueError, match="pass rng"):
        run_option(env, always, env.reset()[0], 0.99)


def test_saved_skills_act_the_same_and_are_refused_elsewhere(empty_box_skills, tmp_path):
    empty_box_skills.save(tmp_path / "skills")
    loaded = Skills.load(tmp_path / "skills", env=EMPTY)
    obs = np.random.default_rng(0).uniform(0, 1, (20, 4))
    assert (loaded.classify(obs) == empty_box_skills.classify(obs)).all()
    ours, theirs = (s.options(3, seed=5)[2].policy for s in (empty_box_skills, loaded))
    assert (ours(obs) == theirs(obs)).all()
    assert loaded.training == empty_box_skills.training
    with pytest.raises(CheckpointError, match="learned in 'covering/PinballEmpty-v0'"):
        Skills.load(tmp_path / "skills", env="covering/Pinball-v0")
    (tmp_path / "skills" / "diayn.safetensors").write_bytes(b"not a tensor file")
    with pytest.raises(CheckpointError, match="corrupted"):
        Skills.load(tmp_path / "skills", env=EMPTY)


def test_bad_input_gets_one_line_errors(empty_box_skills, capsys):
    with pytest.raises(ConfigError, match="skills must be at least 1"):
        DIAYNConfig(skills=0)
    with pytest.raises(ConfigError, match=r"termination must be a probability in \[0, 1\]"):
        DIAYNConfig(termination=1.5)
    with pytest.raises(ConfigError, match="stop_probability must be a probability"):
        Option(lambda o: o, lambda o: o, lambda o: o, stop_probability=-0.1)
    with pytest.raises(ConfigError, match="3 skills were learned"):
        empty_box_skills.options(4, seed=0)
    with pytest.raises(ConfigError, match="needs at least that many skills"):
        PinballRunConfig(method="diayn", options=3, diayn=DIAYNConfig(skills=2))
    assert main(["diayn", "--skills", "0"]) == 2
    assert main(["diayn", "--env", "NoSuchEnv-v0"]) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert errors == ["covering: error: skills must be at least 1, got 0",
                      "covering: error: environment 'NoSuchEnv-v0' is not registered: give a "
                      "Gymnasium id such as covering/PinballEmpty-v0 or covering/PointMaze-v0"]


def test_the_diayn_table_leaves_other_methods_ids_alone():
    flat = to_dict(PinballRunConfig(method="flat", options=0))
    diayn = to_dict(PinballRunConfig(method="diayn", options=1))
    assert "diayn" in flat and "diayn" not in settled(flat)
    assert settled(diayn)["diayn"]["termination"] == 0.1


def test_cli_pretrains_and_ends_with_one_json_line(tmp_path, capsys):
    import json

    assert main(["diayn", "--env", EMPTY, "--skills", "2", "--episodes", "2", "--steps", "40",
                 "--parallel", "2", "--learning-starts", "40", "--hidden", "16",
                 "--discriminator-hidden", "16", "--held-out-episodes", "1", "--json",
                 "--out", str(tmp_path / "skills")]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert 0 <= result["discriminator_accuracy"] <= 1 and result["seconds"] > 0
    assert Skills.load(tmp_path / "skills", env=EMPTY).config.skills == 2
