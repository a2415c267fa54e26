"""Each low-cost effect alone, on top of the ideal arm, checked against an independent prediction.

The observer's residual follows any unmodelled joint torque d with the discrete first-order dynamics
r_k = r_{k-1} + K_O dt (d_{k-1} - r_{k-1}). So for each effect we compute the torque it should
inject from recorded truth (not from the simulator's internals) and predict the residual with that
recursion; the simulator must agree. The comparison is against the residual minus that of the ideal
arm on the same motion, which removes the ideal arm's own discretisation error (~0.01 Nm).
"""

import math

import gymnasium as gym
import numpy as np
import pytest

import gmmcd_env
from gmmcd_env import Fidelity
from gmmcd_env.actuator import ActuatorConfig, Actuators
from gmmcd_env.arm import URDF_PATH, urdf_xml
from gmmcd_env.as_built import DATASHEET_TORQUE_CONSTANT
from gmmcd_env.dataset import record
from gmmcd_env.dynamics import ArmDynamics
from gmmcd_env.observer import DEFAULT_GAIN
from gmmcd_env.sensing import ENCODER_RESOLUTION, VelocityEstimator

DT = 0.002
SECONDS = 4.0


def rollout(fidelity, seconds=SECONDS, arm_seed=0, trajectory="excitation"):
    env = gym.make(gmmcd_env.ENV_ID, episode_seconds=seconds, pushes=False, fidelity=fidelity, arm_seed=arm_seed,
                   trajectory=trajectory)
    run = record(env, 0)
    env.close()
    return env.unwrapped.arm, run


def predicted_residual(disturbance):
    """Residual the observer should show for unmodelled torques d_k (k = sample index)."""
    r = np.zeros_like(disturbance)
    for k in range(1, len(r)):
        r[k] = r[k - 1] + DEFAULT_GAIN * DT * (disturbance[k - 1] - r[k - 1])
    return r


IDEAL = rollout(Fidelity.ideal())[1]


def assert_residual_follows(run, disturbance, tolerance):
    """The residual's departure from the ideal arm's matches the prediction (after the first 0.1 s,
    which inherit the warm-up), and the effect is well above the tolerance."""
    expected = predicted_residual(disturbance)
    keep = run["t"] > 0.1
    assert np.abs(expected[keep]).max() > 4 * tolerance
    np.testing.assert_allclose(run["residual"][keep] - IDEAL["residual"][keep], expected[keep], atol=tolerance)


def test_quantization_alone():
    """Measured angles are whole 0.1 deg counts within half a count of the truth."""
    _, run = rollout(Fidelity.ideal().with_(quantization=True), seconds=1.0)
    counts = run["q"] / ENCODER_RESOLUTION
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert np.abs(run["q"] - run["q_true"]).max() <= ENCODER_RESOLUTION / 2 + 1e-12


def test_backlash_alone():
    """The motor-side encoder reads the link angle plus or minus half this arm's play, never more."""
    arm, run = rollout(Fidelity.ideal().with_(backlash=True), seconds=2.0)
    offset = np.abs(run["q"] - run["q_true"])
    np.testing.assert_allclose(offset, np.broadcast_to(arm.backlash / 2, offset.shape), rtol=1e-9)
    flips = np.diff(np.sign(run["q"] - run["q_true"]), axis=0) != 0
    assert flips.any(axis=0).sum() >= 2  # torque reversals move the motor across the gap on several joints
    assert flips.mean() < 0.05  # but not back and forth every sample


def test_velocity_estimation_alone():
    """The velocity is the 40 Hz-filtered finite difference of the measured angle, nothing else."""
    _, run = rollout(Fidelity.ideal().with_(velocity_estimation=True), seconds=2.0)
    est = VelocityEstimator(4, DT)
    est.reset(list(run["q"][0]), list(run["qd"][0]))
    # rebuilding the filter from sample 0 differs only by its start-up: compare after 0.2 s
    replay = np.array([est.update(list(q)) for q in run["q"][1:]])
    np.testing.assert_allclose(replay[100:], run["qd"][101:], atol=1e-3)
    assert np.abs(run["qd"] - run["qd_true"]).max() > 0.01


def test_current_loop_alone():
    """The residual shows delivered-minus-commanded torque of a 25 Hz first-order loop."""
    _, run = rollout(Fidelity.ideal().with_(current_loop=True))
    actuators = Actuators([DATASHEET_TORQUE_CONSTANT] * 4, DT, ActuatorConfig(saturation=False))
    cmd = run["tau_cmd"]
    actuators.reset(list(cmd[0]))
    delivered = np.array([actuators.step(list(tau)) for tau in cmd])
    assert_residual_follows(run, delivered - cmd, tolerance=0.0015)


def test_torque_constant_error_alone():
    """The residual shows (true / datasheet constant - 1) times the command."""
    arm, run = rollout(Fidelity.ideal().with_(torque_constant_error=True))
    factor = arm.torque_constant / DATASHEET_TORQUE_CONSTANT - 1
    assert_residual_follows(run, factor * run["tau_cmd"], tolerance=0.005)


def inverse_dynamics_error(run, links):
    """Nominal (CAD) minus true inverse dynamics along the recorded true motion of an arm with ``links``."""
    true, cad = ArmDynamics(urdf_xml(links)), ArmDynamics(URDF_PATH)
    q, qd = run["q_true"], run["qd_true"]
    qdd = np.gradient(qd, DT, axis=0)
    return np.array([cad.inverse_dynamics(*s) - true.inverse_dynamics(*s) for s in zip(q, qd, qdd)])


def test_cable_alone():
    """The residual shows the cable's elastic pull and drag at the true state, and its mass."""
    arm, run = rollout(Fidelity.ideal().with_(cable=True))
    pull = np.array([arm.cable.torque(a, b) for a, b in zip(run["q_true"], run["qd_true"])])
    mass_error = inverse_dynamics_error(run, arm.plant_links(model_error=False, cable=True))
    assert np.abs(pull).max() > 0.05
    assert_residual_follows(run, pull + mass_error, tolerance=0.01)


def test_model_error_alone():
    """The residual shows nominal minus true inverse dynamics along the true motion."""
    arm, run = rollout(Fidelity.ideal().with_(model_error=True))
    assert_residual_follows(run, inverse_dynamics_error(run, arm.plant_links(model_error=True, cable=False)),
                            tolerance=0.01)


def test_friction_alone():
    """The residual shows minus the joint's friction: at speed, minus its Eq. (13) curve."""
    arm, run = rollout(Fidelity.ideal().with_(friction=True), seconds=6.0)
    qd = run["qd_true"]
    curve = np.column_stack([-arm.friction[j].steady_state(qd[:, j]) for j in range(4)])
    steady = np.abs(qd) > 0.2  # far above the Stribeck velocity
    steady &= np.abs(np.gradient(qd, DT, axis=0)) < 1.0  # and not changing quickly
    r = run["residual"]
    for j in range(4):
        if steady[:, j].sum() > 100:
            assert np.median(np.abs(r[steady[:, j], j] - curve[steady[:, j], j])) < 0.05
    sticking = (np.abs(qd) < 1e-6).any(axis=0)
    assert sticking.any()  # some joint stuck for a while: stiction in action
    assert np.abs(r).max() <= max(max(p.static_pos, p.static_neg) for p in arm.friction) + 0.2


def test_saturation_limits_delivered_torque():
    """The actuators never deliver more than 21 Nm times their constant ratio."""
    actuators = Actuators([1.1], DT, ActuatorConfig())
    actuators.reset([0.0])
    delivered = [actuators.step([100.0])[0] for _ in range(200)]
    assert max(delivered) == pytest.approx(21.0 * 1.1 / DATASHEET_TORQUE_CONSTANT, rel=1e-6)
    assert math.isclose(delivered[-1], max(delivered), rel_tol=1e-6)
