"""The monitor task's Gymnasium contract: checkers, seeding, info keys, truncation, actions and arguments."""

import os
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import gmmcd_env
from gmmcd_env import ENV_ID, Fidelity, LowCostArmEnv, PushConfig
from gmmcd_env.core.constants import CONTROL_DT as DT

REQUIRED_INFO = ("t", "q", "qd", "tau_cmd", "residual", "tau_ext", "f_ext", "in_collision", "push_id", "q_true", "qd_true",
                 "q_motor")


PUSHED_SEEDS = (0, 2, 7, 9)  # with 3 s episodes each has a push (seed 7 has an unobservable one)


def make(**kwargs):
    return gym.make(ENV_ID, **kwargs)


def rollout(seed, steps=None, actions=None, **kwargs):
    """(reset info, observations, rewards, terminated, truncated, infos) of one episode."""
    env = make(**kwargs)
    obs0, info0 = env.reset(seed=seed)
    steps = env.unwrapped.episode_steps if steps is None else steps
    obs, rewards, terms, truncs, infos = [obs0], [], [], [], []
    for k in range(steps):
        o, r, te, tr, info = env.step(0 if actions is None else actions[k])
        obs.append(o)
        rewards.append(r)
        terms.append(te)
        truncs.append(tr)
        infos.append(info)
    pushes = env.unwrapped.pushes
    env.close()
    return info0, np.array(obs), np.array(rewards), terms, truncs, infos, pushes


def assert_infos_equal(a, b):
    assert len(a) == len(b)
    for ia, ib in zip(a, b):
        assert ia.keys() == ib.keys()
        for key in ia:
            assert np.array_equal(ia[key], ib[key]), key


def infos_differ(a, b):
    return any(not np.array_equal(ia[key], ib[key]) for ia, ib in zip(a, b) for key in ia)


def test_check_env_passes_without_warnings():
    """Gymnasium's env checker accepts the env and emits no warning."""
    env = make(episode_seconds=2, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_render_rgb_array_is_a_nonconstant_image():
    """render() in rgb_array mode gives an (H, W, 3) uint8 picture with content, also mid-push."""
    env = make(episode_seconds=3, render_mode="rgb_array")
    env.reset(seed=2)
    push = env.unwrapped.pushes[0]
    frames = [env.render()]
    for _ in range(int((push.start + 0.5 * push.duration) / DT)):
        env.step(0)
    frames.append(env.render())
    env.close()
    for frame in frames:
        assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
        assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[0] > 10 and frame.shape[1] > 10
        assert frame.min() < frame.max()
    assert not np.array_equal(frames[0], frames[1])  # the arm moved and the push arrow is drawn


def test_render_without_mode_returns_none():
    """render() with render_mode None returns None."""
    env = make(episode_seconds=1)
    env.reset(seed=0)
    assert env.render() is None
    env.close()


def test_close_twice():
    """close() is idempotent."""
    env = make(episode_seconds=1, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(0)
    env.close()
    env.close()


def test_async_vector_env():
    """make_vec in async mode resets, steps through a truncation with autoreset, and closes."""
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="async", episode_seconds=1)
    try:
        obs, infos = envs.reset(seed=[1, 2])
        assert obs.shape == (2, 16) and obs.dtype == np.float32
        assert not np.array_equal(obs[0], obs[1])
        truncated_at = []
        for k in range(501):
            obs, rewards, terminated, truncated, infos = envs.step(np.zeros(2, dtype=np.int64))
            assert obs.shape == (2, 16) and rewards.shape == (2,)
            assert not terminated.any()
            assert envs.single_observation_space.contains(obs[0]) and envs.single_observation_space.contains(obs[1])
            if truncated.any():
                assert truncated.all()
                truncated_at.append(k + 1)
        assert truncated_at == [500]
        assert np.asarray(infos["residual"]).shape == (2, 4)
    finally:
        envs.close()


@pytest.mark.parametrize("seed", [5, 2])
def test_seeded_rollouts_are_reproducible(seed):
    """Two fresh envs reset with the same seed give identical observations and infos."""
    a = rollout(seed, episode_seconds=3)
    b = rollout(seed, episode_seconds=3)
    assert np.array_equal(a[1], b[1])
    assert_infos_equal([a[0], *a[5]], [b[0], *b[5]])


def test_different_seed_gives_different_rollout():
    """A different reset seed gives a different motion (observations and infos)."""
    a = rollout(5, steps=500, episode_seconds=2)
    b = rollout(6, steps=500, episode_seconds=2)
    assert not np.array_equal(a[1], b[1])
    assert infos_differ(a[5], b[5])


def test_reset_forgets_previous_episode():
    """reset(seed) on a used env gives the same episode as on a fresh env (no state leaks across resets)."""
    env = make(episode_seconds=3)
    env.reset(seed=9)
    for _ in range(1200):  # stop mid-push
        env.step(1)
    env.reset(seed=2)
    used = [env.step(0)[4] for _ in range(env.unwrapped.episode_steps)]
    env.close()
    fresh = rollout(2, episode_seconds=3)[5]
    assert_infos_equal(used, fresh)


def test_info_contract_every_step():
    """Every step's info has fixed keys, shapes and dtypes, finite values, and consistent ground truth."""
    n_colliding = 0
    for seed in PUSHED_SEEDS:
        env = make(episode_seconds=3)
        obs, info0 = env.reset(seed=seed)
        assert set(REQUIRED_INFO) <= set(info0)
        layout = {k: (np.asarray(v).shape, np.asarray(v).dtype) for k, v in info0.items()}
        assert all(layout[k] == ((4,), np.float64) for k in ("q", "qd", "tau_cmd", "residual", "tau_ext", "q_motor"))
        pushes = env.unwrapped.pushes
        assert len(pushes) >= 1
        zero_inside = 0
        for k in range(env.unwrapped.episode_steps):
            obs, _, _, _, info = env.step(0)
            assert info.keys() == info0.keys()
            assert {key: (np.asarray(v).shape, np.asarray(v).dtype) for key, v in info.items()} == layout
            assert all(np.isfinite(np.asarray(v, dtype=float)).all() for v in info.values())
            assert env.observation_space.contains(obs)
            assert info["t"] == pytest.approx((k + 1) * DT, abs=1e-12)
            assert info["in_collision"] == (info["f_ext"] > 1.5)
            pid, f = info["push_id"], info["f_ext"]
            if pid == -1:
                assert f == 0.0
                assert not info["tau_ext"].any()
                assert not any(p.start < info["t"] < p.end for p in pushes)
            else:
                push = pushes[pid]
                assert push.push_id == pid and push.start < info["t"] < push.end
                assert f == push.magnitude(info["t"])
                zero_inside += f == 0.0
            if f == 0.0:
                assert not info["tau_ext"].any()
            n_colliding += info["in_collision"]
        assert zero_inside <= 2  # f_ext can only vanish at the very edges of a push
        env.close()
    assert n_colliding > 500  # the test saw real collisions


def test_truncation_and_reward():
    """Truncation comes after exactly episode_seconds / 0.002 steps, never termination; reward is +-1 for the alarm."""
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 2, size=1500)
    info0, obs, rewards, terms, truncs, infos, _ = rollout(2, actions=actions, episode_seconds=3)
    assert len(infos) == 1500
    assert truncs == [False] * 1499 + [True]
    assert not any(terms)
    truth = np.array([info["in_collision"] for info in infos])
    assert truth.any() and not truth.all()
    assert np.array_equal(rewards, np.where(actions == truth, 1.0, -1.0))


@pytest.mark.parametrize("seconds", [1.0, 0.5, 0.25])
def test_truncation_step_count(seconds):
    """An episode of episode_seconds lasts episode_seconds / 0.002 control steps."""
    env = make(episode_seconds=seconds)
    env.reset(seed=0)
    expected = round(seconds / DT)
    truncs = [env.step(0)[3] for _ in range(expected)]
    env.close()
    assert truncs == [False] * (expected - 1) + [True]


@pytest.mark.parametrize("seconds", [0.002, 0.003, 0.0041])
def test_episode_steps_matches_truncation_for_tiny_episodes(seconds):
    """The env's episode_steps (which collect relies on) equals the number of steps until truncation."""
    env = make(episode_seconds=seconds)
    env.reset(seed=0)
    steps = 1
    while not env.step(0)[3]:
        steps += 1
    assert env.unwrapped.episode_steps == steps
    env.close()


def test_action_does_not_move_the_arm():
    """The alarm has no effect on the arm: action 0 and random actions give identical infos."""
    actions = np.random.default_rng(1).integers(0, 2, size=1500)
    zero = rollout(2, episode_seconds=3)
    rand = rollout(2, actions=actions, episode_seconds=3)
    assert np.array_equal(zero[1], rand[1])
    assert_infos_equal(zero[5], rand[5])


@pytest.mark.parametrize("action", [1, True, np.int64(1), np.array(1), 1.0])
def test_valid_alarm_forms_accepted(action):
    """Scalar 0/1 alarms of the common numeric types are accepted and scored as an alarm."""
    env = make(episode_seconds=1)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(action)
    assert not info["in_collision"] and reward == -1.0
    env.close()


@pytest.mark.parametrize("action", [np.array([0, 1]), 2, -1, np.nan, np.inf, "1", 0.5, None])
def test_bad_action_raises(action):
    """An action other than a scalar 0 or 1 is refused with a message naming the action."""
    env = make(episode_seconds=1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(action)
    env.close()


@pytest.mark.parametrize(("kwargs", "error", "match"), [
    ({"bogus_option": 1}, TypeError, "bogus_option"),
    ({"task": "bogus"}, ValueError, "task"),
    ({"trajectory": "bogus"}, ValueError, "trajectory"),
    ({"pushes": "yes"}, ValueError, "pushes"),
    ({"arm_seed": -1}, ValueError, "arm_seed"),
    ({"arm_seed": 1.5}, ValueError, "arm_seed"),
    ({"model_error_scale": -1}, ValueError, "model_error_scale"),
    ({"model_error_scale": float("nan")}, ValueError, "model_error_scale"),
    ({"fidelity": "bogus"}, ValueError, "fidelity"),
    ({"episode_seconds": 0}, ValueError, "episode_seconds"),
    ({"episode_seconds": -1}, ValueError, "episode_seconds"),
    ({"episode_seconds": float("nan")}, ValueError, "episode_seconds"),
    ({"physics_substeps": 0}, ValueError, "physics_substeps"),
    ({"physics_substeps": 1.5}, ValueError, "physics_substeps"),
    ({"observer_gain": 0}, ValueError, "observer_gain"),
    ({"render_mode": "bogus"}, ValueError, "render_mode"),
    ({"episode_seconds": 0.001}, ValueError, "episode_seconds"),
    ({"episode_seconds": True}, ValueError, "episode_seconds"),
    ({"observer_gain": True}, ValueError, "observer_gain"),
    ({"model_error_scale": True}, ValueError, "model_error_scale"),
    ({"trajectory": "excitation", "excitation_seed": -1}, ValueError, "excitation_seed"),
    ({"sensing": "fine"}, ValueError, "sensing"),
    ({"drive": {"play": 0.0}}, ValueError, "drive"),
    ({"friction_scale": 0.0}, ValueError, "friction_scale"),
    ({"friction_scale": -1.0}, ValueError, "friction_scale"),
    ({"friction_scale": float("nan")}, ValueError, "friction_scale"),
    ({"model_armature": "yes"}, ValueError, "model_armature"),
    ({"model_armature": 1}, ValueError, "model_armature"),
    ({"version": 2}, ValueError, "version"),
])
def test_bad_constructor_argument_raises(kwargs, error, match):
    """gymnasium.make refuses a bad or unknown argument with an error naming it."""
    with pytest.raises(error, match=match):
        make(**kwargs)


def test_direct_constructor_refuses_human_render_mode():
    """The env class itself refuses render_mode="human", naming render_mode (gymnasium.make instead
    wraps an rgb_array env in its HumanRendering window, which is Gymnasium's own convention)."""
    with pytest.raises(ValueError, match="render_mode"):
        LowCostArmEnv(render_mode="human")


def test_step_before_reset_raises():
    """step() before reset() is refused: RuntimeError from the env, an error through gymnasium.make too."""
    with pytest.raises(RuntimeError, match="reset"):
        LowCostArmEnv(episode_seconds=1).step(0)
    env = make(episode_seconds=1)
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.step(0)
    with pytest.raises((RuntimeError, gym.error.ResetNeeded), match="reset"):
        env.step(0)
    env.close()


def test_fidelity_instance_accepted():
    """A Fidelity instance selects exactly its effects, and switching friction on changes the motion."""
    mixed = Fidelity.ideal().with_(friction=True)
    env = make(episode_seconds=1, fidelity=mixed)
    assert env.unwrapped.fidelity == mixed
    assert env.unwrapped.fidelity.friction and not env.unwrapped.fidelity.model_error
    env.close()
    with_friction = rollout(5, episode_seconds=1, fidelity=mixed)
    ideal = rollout(5, episode_seconds=1, fidelity="ideal")
    assert infos_differ(with_friction[5], ideal[5])


def test_fidelity_unknown_effect_raises():
    """Fidelity.with_ refuses an unknown effect, naming it."""
    with pytest.raises(ValueError, match="bogus"):
        Fidelity.ideal().with_(bogus=True)


def test_pushes_off_means_no_force():
    """pushes=False: no push is drawn, f_ext is 0, push_id is -1 and tau_ext is 0 throughout."""
    info0, _, _, _, _, infos, pushes = rollout(2, episode_seconds=3, pushes=False)
    assert pushes == []
    for info in [info0, *infos]:
        assert info["f_ext"] == 0.0 and info["push_id"] == -1 and not info["in_collision"]
        assert not info["tau_ext"].any()


def test_push_config_force_range():
    """PushConfig(force=(5, 6)) draws push peaks within [5, 6] N, and the applied force stays below the peak."""
    config = PushConfig(force=(5.0, 6.0))
    env = make(episode_seconds=3, pushes=config)
    peaks = []
    for seed in range(12):
        env.reset(seed=seed)
        peaks += [p.peak for p in env.unwrapped.pushes]
    assert len(peaks) >= 3
    assert all(5.0 <= p <= 6.0 for p in peaks)
    env.reset(seed=2)
    peak = env.unwrapped.pushes[0].peak
    f = np.array([env.step(0)[4]["f_ext"] for _ in range(env.unwrapped.episode_steps)])
    env.close()
    assert 5.0 <= f.max() <= peak <= 6.0


def test_public_names():
    """The package exposes the registered id and the CAD URDF."""
    assert gmmcd_env.ENV_ID == ENV_ID and ENV_ID in gym.registry
    assert os.path.isfile(gmmcd_env.URDF_PATH) and "<robot" in open(gmmcd_env.URDF_PATH).read()


def test_record_steps_is_the_step_api():
    """record_steps gives every info key of the steps it runs exactly as step would, then refuses to run past
    the episode's end; the env goes on from where it stopped."""
    steps = gym.make(ENV_ID, episode_seconds=1.2).unwrapped
    loop = gym.make(ENV_ID, episode_seconds=1.2).unwrapped
    steps.reset(seed=2)
    loop.reset(seed=2)
    infos = [loop.step(0)[4] for _ in range(500)]
    run = steps.record_steps(400)
    run_rest = steps.record_steps(100)
    assert set(run) == set(infos[0])
    for key in run:
        assert np.array_equal(np.concatenate([run[key], run_rest[key]]), np.array([i[key] for i in infos])), key
    assert np.array_equal(steps.step(0)[0], loop.step(0)[0])
    with pytest.raises(ValueError, match="pass the episode's end"):
        steps.record_steps(100)
    steps.close()
    loop.close()
