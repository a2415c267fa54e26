"""The payload option: a point mass at the forearm's tip that the plant carries and no model of the arm knows of."""

import gymnasium as gym
import numpy as np
import pytest

import gmmcd_env  # noqa: F401 (registers the envs)
from gmmcd_env.control.observer import DEFAULT_GAIN
from gmmcd_env.data.dataset import collect
from gmmcd_env.sim.arm import EE_POINT
from gmmcd_env.sim.dynamics import ArmDynamics

ENV_ID = "gmmcd_env/LowCostArm-v1"
DT = 0.002
GRAVITY = np.array([0.0, 0.0, -9.81])


def test_no_payload_is_the_arm_as_before():
    """payload=0 gives the rollout of an env made without the argument, to the last bit."""
    plain = collect(episodes=1, seed=3, episode_seconds=1.0, env_id=ENV_ID)
    unloaded = collect(episodes=1, seed=3, episode_seconds=1.0, env_id=ENV_ID, payload=0.0)
    assert plain.equals(unloaded)


@pytest.mark.parametrize("payload", [-0.1, float("nan"), float("inf"), True, "0.5"])
def test_bad_payload_is_refused(payload):
    with pytest.raises(ValueError, match="payload"):
        gym.make(ENV_ID, payload=payload)


def test_ideal_residual_is_the_payloads_force_through_the_observer_lag():
    """On the ideal arm the only unmodelled dynamics is the payload, so the residual must be the torque of the force
    the payload exerts on the tip, m (g - a_tip) through J^T, lagged as the observer lags (first order, K_O)."""
    mass = 0.5
    env = gym.make(ENV_ID, fidelity="ideal", pushes=False, payload=mass, episode_seconds=None).unwrapped
    env.reset(seed=1)
    kinematics = ArmDynamics()
    q, r = [], []
    for _ in range(1500):
        _, _, _, _, info = env.step(0)
        q.append(info["q"].copy())
        r.append(info["residual"].copy())
    env.close()
    q, r = np.array(q), np.array(r)
    points, jacobians = zip(*(kinematics.point_kinematics(qk, 3, EE_POINT) for qk in q))
    points, jacobians = np.array(points), np.array(jacobians)
    acceleration = np.gradient(np.gradient(points, DT, axis=0), DT, axis=0)
    torque = np.einsum("kij,ki->kj", jacobians, mass * (GRAVITY - acceleration))
    lagged = np.empty_like(torque)  # the observer's step: r_k = r_{k-1} + K_O dt (tau_{k-1} - r_{k-1})
    lagged[0] = r[0]
    for k in range(1, len(torque)):
        lagged[k] = lagged[k - 1] + DEFAULT_GAIN * DT * (torque[k - 1] - lagged[k - 1])
    settled = slice(100, -5)  # the observer has forgotten its start; the last samples lack central differences
    error = np.sqrt(np.mean((r[settled] - lagged[settled]) ** 2, axis=0))
    size = np.sqrt(np.mean(torque[settled] ** 2, axis=0))
    assert size[1] > 1.0  # the shoulder holds the load's weight: about 0.5 kg x 9.81 x its lever
    assert np.all(error < 0.01 * size + 1e-3), (error, size)  # measured: 0.03-0.3 % of each joint's size
