"""The react task's reward: every step's terms against their definitions, from what the step's info shows."""

import gymnasium as gym
import numpy as np
import pytest

from gmmcd_env import REACT_ENV_ID
from gmmcd_env.core.constants import COLLISION_THRESHOLD, CONTROL_DT
from gmmcd_env.envs.react import FORCE_SCALE, RECOVERY_SECONDS, RewardWeights

WEIGHTS = RewardWeights(force=1.5, impulse=2.0, effort=0.3, tracking=7.0)  # all different: a mixed-up weight shows
ACTION = np.array([0.02, -0.03, 0.04, -0.01], dtype=np.float32)  # a fixed torque offset, small enough to keep the contact
WINDOW = 1000  # reaction_seconds = 2 s of 2 ms steps: at agent_hz = 500 each agent step is one control step


def reaction_episode(reaction, seed):
    """The infos and rewards of one episode (trigger: the ground truth) under ACTION, and the env's reference."""
    env = gym.make(REACT_ENV_ID, trigger="truth", agent_hz=500, reaction=reaction, reward_weights=WEIGHTS, action="torque")
    env.reset(seed=seed)
    infos, rewards, truncated = [], [], False
    while not truncated:
        _, reward, terminated, truncated, info = env.step(ACTION)
        assert not terminated
        infos.append(info)
        rewards.append(reward)
    u = env.unwrapped
    reference, start = u.reference, u.reference_start
    env.close()
    return infos, np.array(rewards), reference, start


@pytest.fixture(scope="module", params=[("clamp", 0), ("hand", 0)], ids=["clamp", "hand"])
def episode(request):
    return reaction_episode(*request.param)


def expected_terms(infos, reference, start):
    """Each step's terms from its info: force = rise of the window's running peak of contact_force (from 0) / 10 N;
    impulse = contact_force dt / 10 N; effort = mean squared action dt; tracking = ||q_ref - q_true|| dt once the person
    has withdrawn (contact_present False), 0 before, with q_ref the reference at the step's end (sample t / dt)."""
    peak, rows = 0.0, []
    for info in infos:
        force = info["contact_force"]
        rise = max(0.0, force - peak)
        peak = max(peak, force)
        k = round(info["t"] / CONTROL_DT) - start
        error = reference.q[k] - info["q_true"]
        rows.append({"force": rise / FORCE_SCALE, "impulse": force * CONTROL_DT / FORCE_SCALE,
                     "effort": float(np.mean(ACTION.astype(float) ** 2)) * CONTROL_DT,
                     "tracking": 0.0 if info["contact_present"] else float(np.linalg.norm(error)) * CONTROL_DT})
    return rows


def test_scripted_contact_exercises_every_term(episode):
    """The scenario is a real test: 1000 steps, force on most of them, rises after the first, and the person withdraws
    within the window (so tracking counts on some steps, and not on others)."""
    infos, _, _, _ = episode
    forces = np.array([i["contact_force"] for i in infos])
    present = np.array([i["contact_present"] for i in infos])
    assert len(infos) == WINDOW
    assert (forces > COLLISION_THRESHOLD).mean() > 0.4 and forces.max() > 30.0
    assert np.sum(np.diff(np.maximum.accumulate(forces)) > 0) > 10  # the running peak rises over many steps
    assert present[0] and not present[-1] and np.all(np.diff(present.astype(int)) <= 0)  # withdrawn once, for good


def test_every_step_s_reward_terms_are_their_definitions(episode):
    """Every step's info["reward_terms"] equals the terms computed from its info, and its reward is minus their
    weighted sum with the weights passed."""
    # Arithmetic on the same floats: 1e-12 relative (observed: exact). A flipped impulse sign, tracking against
    # the measured angle or the step's first reference sample, or tracking while the person is still there fail.
    infos, rewards, reference, start = episode
    for n, (info, expected, reward) in enumerate(zip(infos, expected_terms(infos, reference, start), rewards)):
        terms = info["reward_terms"]
        assert terms.keys() == expected.keys()
        for name, value in expected.items():
            assert terms[name] == pytest.approx(value, rel=1e-12, abs=1e-15), (n, name)
        weighted = sum(getattr(WEIGHTS, name) * value for name, value in expected.items())
        assert reward == pytest.approx(-weighted, rel=1e-12, abs=1e-15), n
    tracking = np.array([i["reward_terms"]["tracking"] for i in infos])
    assert tracking[~np.array([i["contact_present"] for i in infos])].min() > 0  # withdrawn: the arm is off its path


def test_force_terms_sum_to_the_window_s_peak(episode):
    """The force terms add up to the peak contact force of the window, in units of 10 N."""
    infos, _, _, _ = episode
    total = sum(i["reward_terms"]["force"] for i in infos)
    assert total * FORCE_SCALE == pytest.approx(max(i["contact_force"] for i in infos), rel=1e-12)


def test_episode_figures_are_sums_of_the_per_step_values(episode):
    """info["reaction"] at the end: peak = the largest contact_force, impulse = sum of contact_force dt, contact time =
    dt per step above 1.5 N, late peak = the largest force of the window's second half, recovery error = the mean over
    its last 0.25 s of the worst joint's |q_ref - q_true|."""
    infos, _, reference, start = episode
    end = infos[-1]
    assert "reaction" in end and all("reaction" not in i for i in infos[:-1])
    figures = end["reaction"]
    forces = np.array([i["contact_force"] for i in infos])
    errors = np.array([np.abs(reference.q[round(i["t"] / CONTROL_DT) - start] - i["q_true"]).max() for i in infos])
    last = int(round(RECOVERY_SECONDS / CONTROL_DT))
    assert figures["peak_force_n"] == forces.max()
    assert figures["impulse_ns"] == pytest.approx(forces.sum() * CONTROL_DT, rel=1e-12)
    assert figures["contact_s"] == pytest.approx(np.sum(forces > COLLISION_THRESHOLD) * CONTROL_DT, rel=1e-9)
    assert figures["late_peak_force_n"] == forces[WINDOW // 2:].max()
    assert figures["recovery_error_rad"] == pytest.approx(errors[-last:].mean(), rel=1e-12)
    assert figures["withdrawn"] is True
