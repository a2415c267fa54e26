"""Collision isolation: the most distal joint above its level names the link; on the simulator, single-link pushes."""

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

from eval.scoring.isolation import accuracy_per_link, distal_joint, isolate_pushes, true_link
from gmmcd_env import ENV_ID
from gmmcd_env.tasks.pushes import scripted_push


def test_the_most_distal_joint_above_its_level():
    scores = np.array([[0, 0, 0, 0], [5, 0, 0, 0], [5, 5, 0, 0], [5, 0, 5, 0], [0, 0, 0, 5], [5, 5, 5, 5.0]])
    np.testing.assert_array_equal(distal_joint(scores, np.ones(4)), [0, 1, 2, 3, 4, 4])


def test_true_link_of_targets():
    test = pd.DataFrame({"push_target": ["link1", "link3", "ee", "link4", ""], "push_id": [0, 1, 2, 3, -1]})
    np.testing.assert_array_equal(true_link(test), [1, 3, 4, 4, 0])


def test_majority_over_a_push():
    """Each push takes its samples' most frequent non-zero answer; a push no sample names is isolated to 0."""
    test = pd.DataFrame({"episode": 0, "push_id": [0, 0, 0, 0, -1, 1, 1], "push_target": ["link2"] * 7})
    answers = np.array([2, 2, 1, 0, 3, 0, 0])
    pushes = isolate_pushes(answers, test)
    assert pushes[["push_id", "link", "isolated"]].values.tolist() == [[0, 2, 2], [1, 2, 0]]
    assert accuracy_per_link(pushes).to_dict() == {2: 0.5}


@pytest.mark.parametrize(("target", "direction", "expected"), [("link4", (1.0, 0.0, 0.0), 4), ("link4", (0.0, 0.0, 1.0), 4),
                                                            ("link3", (0.0, 1.0, 0.0), 2), ("link2", (0.0, 1.0, 0.0), 1)])
def test_single_link_pushes_on_the_ideal_arm(target, direction, expected):
    """On the ideal arm (the residual is the external torque, up to the observer's lag), a 15 N push on one link,
    60 % of the way along its axis segment, is isolated by the residual's pattern (levels 0.3 Nm) to the joint the
    true torques name: the forearm's (link 4) to link 4; on links 2 and 3 the segment runs along the link's own
    joint axis, which then feels no torque, so the rule names the joint before it, as it does on the truth."""
    push = scripted_push(start=0.5, duration=0.6, peak=15.0, direction=direction, target=target, fraction=0.6)
    env = gym.make(ENV_ID, fidelity="ideal", episode_seconds=1.5)
    env.reset(seed=0, options={"pushes": [push]})
    infos = [env.step(0)[4] for _ in range(env.unwrapped.episode_steps)]
    env.close()
    frame = pd.DataFrame({"episode": 0, "push_id": [info["push_id"] for info in infos], "push_target": target})
    during = frame["push_id"].to_numpy() >= 0
    levels = np.full(4, 0.3)
    for signal in ("residual", "tau_ext"):
        scores = np.abs(np.array([info[signal] for info in infos]))
        pushes = isolate_pushes(distal_joint(scores, levels), frame, rows=during)
        assert pushes["isolated"].tolist() == [expected], signal
