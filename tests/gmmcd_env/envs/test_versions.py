"""LowCostArm-v0 and -v1: registered side by side, each with its presets, and v0 reproducing its old rollouts."""

import warnings
from pathlib import Path

import gymnasium as gym
import pandas as pd
import pytest
from gymnasium.utils.env_checker import check_env

import gmmcd_env
from gmmcd_env import ENV_ID, ENV_ID_V0, Fidelity, LowCostArmEnv, PushConfig, PushConfigV0

DATA = Path(__file__).parents[2] / "data"  # tests/data



def make(env_id=ENV_ID, **kwargs):
    return gym.make(env_id, episode_seconds=1.0, **kwargs)



def test_v0_reproduces_its_old_rollouts():
    """LowCostArm-v0 gives, to the bit, the rollouts of the simulator before v1.

    tests/data/v0_reference.parquet was written from commit 7079afcd69465eed25c8567d0ae8fdd4274af882 (the last
    change to gmmcd_env/ before v1, where gmmcd_env/LowCostArm-v0 was the only id), in that checkout, by::

        test = gmmcd_env.collect(episodes=1, seed=60, episode_seconds=4.0, arm_seed=1)
        fit = gmmcd_env.collect(episodes=1, seed=0, trajectory="excitation", pushes=False, episode_seconds=2.0,
                                arm_seed=2)
        pd.concat([test, fit.assign(episode=1)], ignore_index=True).to_parquet(path, index=False)

    Seed 60's episode has a press on the end effector (a world-frame direction) and an unobservable hit on
    link 1 (a link-frame direction), so both of v0's push paths are in it.

    A rollout's last bits depend on the CPU (numpy's SIMD and OpenBLAS kernels are picked at run time, and the
    encoders and the excitation's optimiser amplify them), so the file is of the machine type CI runs on: it was
    last written on 2026-12-18 on an AMD EPYC (AVX2), where that checkout and this one agree to the bit. On
    another CPU type, rerun the lines above in that checkout first.
    """
    reference = pd.read_parquet(DATA / "v0_reference.parquet")
    test = gmmcd_env.collect(episodes=1, seed=60, episode_seconds=4.0, arm_seed=1, env_id=ENV_ID_V0)
    fit = gmmcd_env.collect(episodes=1, seed=0, trajectory="excitation", pushes=False, episode_seconds=2.0, arm_seed=2,
                            env_id=ENV_ID_V0)
    assert set(reference.push_kind) == {"", "hard", "soft"}
    assert frame_equals(pd.concat([test, fit.assign(episode=1)], ignore_index=True), reference)



def frame_equals(a: pd.DataFrame, b: pd.DataFrame) -> bool:
    """DataFrame.equals, which also compares the dtypes (categories included) and the column order."""
    return a.equals(b) and list(a.columns) == list(b.columns) and (a.dtypes == b.dtypes).all()



def test_both_ids_are_registered_and_v1_is_the_default():
    """Both ids are registered; the unversioned id, ENV_ID and the class's own default are all v1."""
    assert (ENV_ID, ENV_ID_V0) == ("gmmcd_env/LowCostArm-v1", "gmmcd_env/LowCostArm-v0")
    assert ENV_ID in gym.registry and ENV_ID_V0 in gym.registry
    with pytest.warns(UserWarning, match="latest versioned"):
        latest = gym.make("gmmcd_env/LowCostArm", episode_seconds=1.0)
    direct = LowCostArmEnv(episode_seconds=1.0)
    for env in (latest, make(), direct):
        assert env.unwrapped.version == 1
        env.close()
    assert latest.spec.id == ENV_ID



@pytest.mark.parametrize(("env_id", "fidelity", "pushes"), [
    (ENV_ID, Fidelity(), PushConfig()),
    (ENV_ID_V0, Fidelity().with_(drive_train=False), PushConfigV0()),
])
def test_version_presets(env_id, fidelity, pushes):
    """low_cost is every effect, less the drive train in v0; pushes=True is the version's protocol."""
    env = make(env_id)
    arm = env.unwrapped
    assert arm.fidelity == fidelity and type(arm.push_config) is type(pushes) and arm.push_config == pushes
    assert (arm.hardware.drive is not None) == fidelity.drive_train
    env.close()



@pytest.mark.parametrize("fidelity", [Fidelity(), Fidelity.ideal().with_(drive_train=True)])
def test_v0_refuses_a_drive_train(fidelity):
    """A Fidelity with drive_train=True passed to v0 is a ValueError that says v0 has none."""
    with pytest.raises(ValueError, match="LowCostArm-v0 has no drive-train model.*drive_train=False"):
        make(ENV_ID_V0, fidelity=fidelity)



def test_check_env_passes_for_v0():
    """Gymnasium's env checker accepts v0 too, without a warning (v1: tests/gmmcd_env/envs/test_monitor_api.py)."""
    env = make(ENV_ID_V0, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()
