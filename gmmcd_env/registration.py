"""Registration of the Gymnasium id (imported by ``import gmmcd_env``)."""

from gymnasium.envs.registration import register, registry

ENV_ID = "gmmcd_env/LowCostArm-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="gmmcd_env.env:LowCostArmEnv")
