"""eval.reaction.policy_search: a baseline's constants learnt from fixed training episodes."""

import numpy as np
import pytest

from eval.reaction import policy_search
from gmmcd_env.policies.reaction import Admittance
from tests.support.react import make_react


def test_constants_are_log_factors_of_the_defaults_within_bounds():
    """Zero is the defaults; each log-factor scales its own constant; beyond MAX_FACTOR a constant stops."""
    defaults = policy_search.defaults("admittance")
    assert list(defaults)[:2] == ["damping", "dead_band"] and "level" in defaults
    assert policy_search.constants("admittance", np.zeros(len(defaults))) == defaults
    x = np.zeros(len(defaults))
    x[0], x[1] = np.log(2.0), 100.0
    values = policy_search.constants("admittance", x)
    assert values["damping"] == pytest.approx(2 * defaults["damping"])
    assert values["dead_band"] == pytest.approx(policy_search.MAX_FACTOR * defaults["dead_band"])
    assert {k: v for k, v in values.items() if k not in ("damping", "dead_band")} == \
        {k: v for k, v in defaults.items() if k not in ("damping", "dead_band")}


@pytest.mark.parametrize("call, match", [
    (lambda: policy_search.defaults("reflex"), "family"),
    (lambda: policy_search.constants("admittance", np.zeros(2)), "log_factors"),
])
def test_bad_input(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_the_constants_reach_the_baseline():
    """``build`` makes the family's baseline with the learnt constants in its attributes."""
    env = make_react(reaction="hand")
    values = policy_search.constants("admittance", np.full(len(policy_search.defaults("admittance")), 0.3))
    policy = policy_search.build(env, "admittance", values)
    assert isinstance(policy, Admittance)
    assert (policy.damping, policy.dead_band, policy.level, policy.over_seconds, policy.return_speed,
            policy.time_constant) == tuple(values.values())
    env.close()


def test_a_short_search_never_trains_below_the_defaults_and_its_return_is_reproduced():
    """The search's first point is the defaults, its result the best point: its training return is at least the
    defaults' and equals the mean return of its constants run again on the same episodes (common random numbers
    make the objective deterministic)."""
    env = make_react(reaction="hand")
    seeds = [7_000_000, 7_000_001]  # a training seed's range: no evaluation or curve seed
    found = policy_search.search(env, "admittance", seeds, evaluations=4)
    assert len(found.returns) == 4
    assert found.default_return == policy_search.mean_return(env, "admittance", None, seeds) == found.returns[0]
    assert found.learnt_return == max(found.returns) >= found.default_return
    assert policy_search.mean_return(env, "admittance", found.constants, seeds) == found.learnt_return
    env.close()
