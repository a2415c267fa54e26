"""The react task's env: checkers, determinism, the contact's ground truth, arguments, vector envs, rendering."""

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from gmmcd_env import REACT_ENV_ID
from gmmcd_env.envs.react import ReactionEnv
from gmmcd_env.policies.reaction import BASELINES
from tests.support.react import episode, make_react


def test_default_react_env_passes_both_checkers():
    """``gym.make("gmmcd_env/LowCostArmReact-v1")`` (the GMM trigger, fitted and cached) passes Gymnasium's and
    stable-baselines3's env checkers without a warning."""
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(REACT_ENV_ID)
    assert isinstance(env.unwrapped, ReactionEnv)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)
        sb3_checker.check_env(env.unwrapped, warn=True)
    assert env.action_space.shape == (4,) and env.observation_space.shape == (22,)
    assert gym.make(REACT_ENV_ID, action="torque").observation_space.shape == (18,)


def test_react_is_deterministic_per_seed_and_episodes_end_with_their_figures():
    env = make_react(reaction="clamp")
    ignore = BASELINES["ignore"](env)
    a, _ = episode(env, ignore, 3)
    b, _ = episode(env, ignore, 3)
    assert [i["contact_force"] for i in a] == [i["contact_force"] for i in b]
    assert len(a) - 1 == 200  # 2 s at 100 Hz
    end = a[-1]
    assert {"peak_force_n", "impulse_ns", "contact_s", "recovery_error_rad"} <= set(end["reaction"])
    assert isinstance(end["is_success"], bool)
    forces = np.array([i["contact_force"] for i in a[1:]])
    assert forces.max() <= end["reaction"]["peak_force_n"] <= 1.05 * forces.max()  # the peak of every 2 ms step
    assert end["reaction"]["impulse_ns"] == pytest.approx(forces.sum() * 0.01, rel=0.2)  # agent steps of 10 ms


def test_contact_ground_truth_is_the_force_through_the_jacobian_and_ideal_residual_matches_it():
    """tau_ext = J^T F at the contact; with fidelity "ideal" the observer residual follows it (first-order
    lag of K_O = 50/s)."""
    env = make_react(reaction="clamp", fidelity="ideal")
    ignore = BASELINES["ignore"](env)
    infos, _ = episode(env, ignore, 1)
    u = env.unwrapped
    tau = np.array([i["tau_ext"] for i in infos])
    residual = np.array([i["residual"] for i in infos])
    forces = np.array([i["contact_force"] for i in infos])
    assert forces.max() > 20
    assert np.allclose(np.linalg.norm(tau, axis=1) > 0, forces > 0)
    # the residual lags: compare with tau_ext filtered by the observer's own first-order dynamics
    lagged = np.zeros_like(tau)
    alpha = 1 - np.exp(-u.observer.gain * 0.01)
    for k in range(1, len(tau)):
        lagged[k] = lagged[k - 1] + alpha * (tau[k] - lagged[k - 1])
    scale = np.abs(tau).max()
    assert np.abs(residual[20:] - lagged[20:]).max() < 0.2 * scale


def test_react_validates_its_arguments_and_actions():
    with pytest.raises(ValueError, match="reaction"):
        make_react(reaction="tickle")
    with pytest.raises(ValueError, match="agent_hz"):
        make_react(agent_hz=7)
    with pytest.raises(ValueError, match="pushes"):
        make_react(pushes=True)
    with pytest.raises(ValueError, match="reaction_seconds.*65.5 s"):  # the task indexes one 65.5 s reference stretch
        make_react(reaction_seconds=65.0, agent_hz=1)
    env = make_react()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.unwrapped.step(np.zeros(3))
    with pytest.raises(ValueError, match="action"):
        env.unwrapped.step(np.array([np.nan, 0, 0, 0]))


def test_react_works_under_make_vec():
    envs = gym.make_vec(REACT_ENV_ID, num_envs=2, vectorization_mode="sync", trigger="truth", reaction="obstacle")
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (2, 22)
    obs, reward, *_ = envs.step(np.zeros((2, 4), np.float32))
    assert reward.shape == (2,) and np.all(np.isfinite(reward))
    envs.close()


def test_import_and_react_work_without_torch():
    """The rl extra stays optional: the env and the baselines need no torch."""
    code = ("import sys\n"
            "class Block:\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name.split('.')[0] in ('torch', 'stable_baselines3'):\n"
            "            raise ImportError(name + ' is blocked')\n"
            "sys.meta_path.insert(0, Block())\n"
            "import gymnasium as gym, gmmcd_env\n"
            "from gmmcd_env.policies.reaction import BASELINES\n"
            "env = gym.make(gmmcd_env.REACT_ENV_ID, trigger='truth')\n"
            "obs, _ = env.reset(seed=0); env.step(BASELINES['stop'](env).predict(obs)[0])\n"
            "assert 'torch' not in sys.modules; print('ok')")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().endswith("ok")


def test_render_draws_the_contact_force():
    env = make_react(reaction="clamp", render_mode="rgb_array", action="torque")  # zero offsets: it keeps squeezing
    env.reset(seed=0)
    for _ in range(20):
        *_, info = env.step(np.zeros(4))
    frame = env.render()
    assert info["contact_force"] > 0 and frame.ndim == 3
    arrow = (frame[..., 2] > 180) & (frame[..., 0] < 80) & (frame[..., 1] < 140)  # the blue arrow
    assert arrow.sum() > 20


def test_react_refuses_steps_after_its_window_and_after_close():
    env = make_react(reaction="clamp").unwrapped
    obs, _ = env.reset(seed=0)
    truncated = False
    while not truncated:
        *_, truncated, _ = env.step(np.zeros(4))
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(4))
    env.reset(seed=1)
    env.step(np.zeros(4))
    env.close()
    with pytest.raises(gym.error.ClosedEnvironmentError):
        env.step(np.zeros(4))
