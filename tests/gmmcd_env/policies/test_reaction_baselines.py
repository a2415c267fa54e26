"""The reaction baselines do what their names say, through either action, and return once the contact is over."""

import numpy as np
import pytest

from gmmcd_env.core.constants import CONTROL_DT
from gmmcd_env.envs.react import ACTION_SCALE
from gmmcd_env.policies.reaction import BASELINES, CONTACT_OVER_LEVEL, CONTACT_OVER_SECONDS
from gmmcd_env.tasks.contacts import ScenarioConfig
from tests.support.react import episode, make_react

# A scripted press: 15 N, risen in 0.3 s, held past the window (so the person is there all along).
HELD_PRESS = ScenarioConfig(press_force=(15.0, 15.0), press_rise=(0.3, 0.3), duration=(4.0, 4.0))
# The same press let go 0.8 s after it began.
SHORT_PRESS = ScenarioConfig(press_force=(15.0, 15.0), press_rise=(0.3, 0.3), duration=(0.8, 0.8))
# No contact worth the name: 0.1 N never reaches the ground truth's 1.5 N, so the window opens on the timeout.
NO_PRESS = ScenarioConfig(press_force=(0.1, 0.1))


def test_a_zero_action_holds_the_pose_the_trigger_found():
    """action="impedance": zero reference velocity holds the arm where the window began. Without a contact, the hold
    is off by what stiction leaves: 0.52 Nm against M Kp of 33-70 Nm/rad on this arm is at most about 0.016 rad; while
    the tracking arm moves on."""
    env = make_react(reaction="hand", scenario_config=NO_PRESS)
    zero = np.zeros(4, np.float32)
    for seed in (0, 1):
        env.reset(seed=seed)
        start = env.unwrapped.hardware.q.copy()
        drift = 0.0
        for _ in range(200):
            env.step(zero)
            drift = max(drift, float(np.abs(env.unwrapped.hardware.q - start).max()))
        assert drift < 0.03
        _, tracked = episode(env, BASELINES["ignore"](env), seed)
        assert np.abs(tracked - tracked[0]).max() > 10 * drift


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_every_baseline_acts_through_the_impedance_action(name):
    """Each baseline's action brings the env's reaction reference to where the baseline's own reference will be at the
    end of the agent step (q_des + held qd_des), unless the action's bound clips it: the env then holds the arm to what
    the strategy means."""
    env = make_react(reaction="hand")
    policy = BASELINES[name](env)
    obs, _ = env.reset(seed=4)
    u = env.unwrapped
    held = u.steps_per_action * CONTROL_DT
    checked = 0
    for _ in range(120):
        action, _ = policy.predict(obs)
        q_des, qd_des = policy.requested_reference
        obs, *_ = env.step(action)
        if np.abs(action).max() < 0.999:
            assert u.reaction_reference[0] == pytest.approx(q_des + held * qd_des, abs=1e-9)
            checked += 1
    assert checked >= 20


def test_stop_holds_position_under_a_hand_push():
    """While it reacts, ``stop`` keeps the arm where the trigger found it; ``ignore`` follows the reference."""
    env = make_react(reaction="hand")
    for seed in (0, 1):
        _, stop = episode(env, BASELINES["stop"](env), seed)
        _, ignore = episode(env, BASELINES["ignore"](env), seed)
        reacting = slice(1, 100)  # the first second after the trigger
        held, moved = np.abs(stop[reacting] - stop[0]).max(), np.abs(ignore[reacting] - ignore[0]).max()
        # the hold is as stiff as the tracking gains: a 2-20 N press gives way by up to ~0.1 rad on the light joints
        assert held < 0.15 and held < 0.3 * moved


@pytest.mark.parametrize("action", ["impedance", "torque"])
def test_admittance_and_float_lower_a_held_press_below_stop(action):
    """Under the same scripted 15 N press, held all window long, yielding lowers the force over the window's second
    half below what holding position meets (about the press itself: the hand follows a held link)."""
    env = make_react(reaction="hand", scenario_config=HELD_PRESS, action=action)
    late = {}
    for name in ("stop", "admittance", "float"):
        forces = []
        for seed in (0, 1, 2):
            infos, _ = episode(env, BASELINES[name](env), seed)
            forces += [i["contact_force"] for i in infos[101:]]
        late[name] = float(np.mean(forces))
    assert late["stop"] > 10.0
    assert late["admittance"] < 0.6 * late["stop"]
    assert late["float"] < 0.6 * late["stop"]


def test_retract_moves_back_along_the_path_and_reflex_along_the_residual():
    env = make_react(reaction="clamp")
    u = env.unwrapped
    infos, angles = episode(env, BASELINES["retract"](env), 2)
    start = round(u.trigger_time / CONTROL_DT)
    back = u.reference.q[start - 250]  # 0.5 s after the trigger: the reference 0.5 s before it
    ahead = u.reference.q[start + 250]  # where tracking would be
    assert np.linalg.norm(angles[50] - back) < 0.3 * np.linalg.norm(ahead - back)
    env = make_react(reaction="clamp", action="torque")
    obs, info = env.reset(seed=2)
    reflex = BASELINES["reflex"](env)
    action, _ = reflex.predict(obs)
    expected = (env.unwrapped.model_terms()[2] + env.unwrapped.residual - env.unwrapped.tracking_command()) / ACTION_SCALE
    assert action == pytest.approx(np.clip(expected, -1, 1), abs=1e-6)


def test_stop_does_not_return_while_a_press_is_held():
    """Under a 15 N press held all window long, the estimate never falls below the level: ``stop`` keeps holding."""
    env = make_react(reaction="hand", scenario_config=HELD_PRESS)
    policy = BASELINES["stop"](env)
    for seed in (0, 1):
        obs, _ = env.reset(seed=seed)
        done, phases = False, []
        while not done:
            action, _ = policy.predict(obs)
            phases.append(policy.phase)
            obs, _, _, done, _ = env.step(action)
        assert set(phases) == {"react"}


@pytest.mark.parametrize("name", ["stop", "admittance"])
def test_the_return_waits_until_the_contact_is_over(name):
    """Every return starts only once every joint's estimate has stayed below the level for the hold time; after a
    short press it starts that long after the person let go (plus the estimate's decay), not before."""
    env = make_react(reaction="hand", scenario_config=SHORT_PRESS)
    policy = BASELINES[name](env)
    per_step = env.unwrapped.steps_per_action * CONTROL_DT
    for seed in (0, 1):
        obs, info = env.reset(seed=seed)
        done, step, withdrawn, first_return, quiet, previous = False, 0, None, None, 0.0, None
        while not done:
            action, _ = policy.predict(obs)
            quiet = quiet + per_step if np.abs(policy.estimate).max() < CONTACT_OVER_LEVEL else 0.0
            if policy.phase == "return" and previous == "react":
                assert quiet >= CONTACT_OVER_SECONDS - 1e-9
                first_return = step if first_return is None else first_return
            previous = policy.phase
            obs, _, _, done, info = env.step(action)
            step += 1
            if not info["contact_present"] and withdrawn is None:
                withdrawn = step
        assert withdrawn is not None and first_return is not None
        if name == "stop":  # a held arm's estimate stays up until the person lets go
            waited = (first_return - withdrawn) * per_step
            assert CONTACT_OVER_SECONDS - 0.01 <= waited < CONTACT_OVER_SECONDS + 0.3


def test_no_reaction_restarts_on_false_alarms_once_the_person_has_gone():
    """After the person lets go the trigger still alarms now and then on the moving arm, but the estimate stays below
    the level (the collision-free estimate's maximum is 0.3-0.7 Nm by joint), so no reaction starts again."""
    env = make_react(reaction="hand", scenario_config=SHORT_PRESS, trigger="GMM")
    policy = BASELINES["admittance"](env)
    alarms_after, restarts = 0, 0
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        done = False
        while not done:
            before = policy.reactions
            action, _ = policy.predict(obs)
            if not info["contact_present"]:
                alarms_after += int(info["alarm"])
                restarts += policy.reactions - before
            obs, _, _, done, info = env.step(action)
    assert alarms_after > 0  # the rule is what keeps the arm from reacting to them
    assert restarts == 0


@pytest.mark.parametrize("tied", [True, False])
def test_float_stays_near_the_trigger_pose_once_the_press_is_gone(tied):
    """Floating without returning (a contact-over hold longer than the window), after a short press: the damped float
    comes to rest where the press left it, within 1 rad of the pose the trigger found; undamped and untied (gravity
    compensation alone, the float of the literature on this arm's inaccurate model) it drifts away."""
    env = make_react(reaction="hand", scenario_config=SHORT_PRESS)
    gains = {} if tied else {"stiffness": 0.0, "damping": 0.0}
    policy = BASELINES["float"](env, over_seconds=10.0, **gains)
    obs, _ = env.reset(seed=4)
    start = env.unwrapped.hardware.q.copy()
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        done = terminated or truncated
    offset = float(np.abs(env.unwrapped.hardware.q - start).max())
    speed = float(np.abs(env.unwrapped.hardware.qd).max())
    assert not info["contact_present"]
    if tied:  # measured: at rest (below 0.01 rad/s) 0.48-0.66 rad from it, where the press left it (seeds 4-6)
        assert offset < 1.0 and speed < 0.05
    else:  # measured: 1.8-2.0 rad away at the end, two of three seeds still moving at 3 rad/s
        assert offset > 1.0
