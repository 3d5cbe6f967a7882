"""The scripted expert solves the scenes: success rates over 50 seeded episodes each."""

import numpy as np
import pytest

from mjteleop.devices.scripted import ScriptedExpert
from mjteleop.env import TeleopEnv
from mjteleop.session import Session


@pytest.mark.parametrize(("task", "required"), [("lift", 0.95), ("stack", 0.80)])
def test_expert_success_rate(task, required, capsys):
    env = TeleopEnv(task)
    results = Session(env, ScriptedExpert(task, seed=100), max_fr=0).run(50, seed=1000)
    rate = np.mean([r.success for r in results])
    lengths = [r.steps for r in results]
    with capsys.disabled():
        print(f"\n{task}: scripted expert success {rate:.0%} of {len(results)} episodes, "
              f"length {np.mean(lengths):.0f} mean / {max(lengths)} max steps")
    assert len(results) == 50
    assert rate >= required
    assert max(lengths) < env.task.horizon


def test_expert_varies_with_seed():
    env = TeleopEnv("lift")
    runs = []
    for seed in (1, 2):
        expert = ScriptedExpert("lift", seed=seed)
        obs = env.reset(0)
        expert.reset()
        twists = []
        for _ in range(15):
            command = expert.read(obs)
            twists.append(command.twist.copy())
            obs = env.step(np.r_[command.twist, command.gripper])
        runs.append(np.array(twists))
    assert np.abs(runs[0] - runs[1]).max() > 0.05
    assert np.all(np.abs(runs[0]) <= 1.0)


def test_expert_ends_an_episode_early_on_nothing_but_success():
    env = TeleopEnv("lift")
    result = Session(env, ScriptedExpert("lift", seed=3), max_fr=0).run_episode(0, 9)
    assert result.success and result.ended_by == "success"
