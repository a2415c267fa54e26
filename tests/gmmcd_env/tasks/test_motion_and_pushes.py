"""gmmcd_env.tasks: the excitation and test motions, and the pushes' schedule and geometry."""

import math

import numpy as np
import pytest

from gmmcd_env.core.constants import COLLISION_THRESHOLD
from gmmcd_env.core.constants import CONTROL_DT as DT
from gmmcd_env.core.signals import TARGETS
from gmmcd_env.envs.monitor import REFERENCE_CHUNK
from gmmcd_env.sim.arm import JOINT_LIMITS, MAX_VELOCITY
from gmmcd_env.sim.dynamics import ArmDynamics
from gmmcd_env.sim.workspace import margins
from gmmcd_env.tasks.pushes import PushConfig, sample_pushes, scripted_push, validate_schedule
from gmmcd_env.tasks.trajectories import (
    EXCITATION_HARMONICS,
    EXCITATION_PERIOD,
    TEST_BOX,
    excitation_trajectory,
    regressor_condition_number,
    switching_motion,
)


@pytest.mark.parametrize("seed", range(4))
def test_excitation_respects_every_constraint(seed):
    """Limits, 180 deg/s and the workspace hold on a 2 ms grid; it starts at rest and loops."""
    traj = excitation_trajectory(seed)
    assert traj.harmonics == EXCITATION_HARMONICS and traj.period == EXCITATION_PERIOD
    assert EXCITATION_HARMONICS / EXCITATION_PERIOD == pytest.approx(0.5)  # highest harmonic, Hz
    q, qd, qdd = traj.evaluate(np.arange(0, 2 * EXCITATION_PERIOD, DT))
    assert np.all(q > JOINT_LIMITS[:, 0]) and np.all(q < JOINT_LIMITS[:, 1])
    assert np.abs(qd).max() <= MAX_VELOCITY
    assert margins(q).min() >= -1e-3
    for ends in traj.evaluate([0.0, EXCITATION_PERIOD]):  # q, qd, qdd equal at both ends: it loops
        np.testing.assert_allclose(ends[0], ends[1], atol=1e-9)
    np.testing.assert_allclose(qd[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(qdd[0], 0.0, atol=1e-12)


def test_excitation_derivatives_are_consistent():
    """qd and qdd are the time derivatives of q (central differences)."""
    traj = excitation_trajectory(0)
    t = np.linspace(0.3, 19.7, 50)
    h = 1e-5
    q_plus, qd_plus, _ = traj.evaluate(t + h)
    q_minus, qd_minus, _ = traj.evaluate(t - h)
    _, qd, qdd = traj.evaluate(t)
    np.testing.assert_allclose((q_plus - q_minus) / (2 * h), qd, atol=1e-6)
    np.testing.assert_allclose((qd_plus - qd_minus) / (2 * h), qdd, atol=1e-5)


def test_excitation_excites_the_dynamics():
    """The base regressor along the trajectory is well conditioned, and a static pose is not."""
    dyn = ArmDynamics()
    cond = regressor_condition_number(excitation_trajectory(0), dyn, samples=400)
    assert 1.0 < cond < 500.0
    still = excitation_trajectory(0)
    frozen = type(still)(still.q0, 1e-6 * still.a, 1e-6 * still.b)
    assert regressor_condition_number(frozen, dyn, samples=400) > 100 * cond


def test_excitation_is_cached_and_seeded():
    """The same seed gives the same (cached) trajectory; another seed another one."""
    assert excitation_trajectory(1) is excitation_trajectory(1)
    assert not np.allclose(excitation_trajectory(1).a, excitation_trajectory(2).a)


@pytest.mark.parametrize("seed", [0, 3])
def test_excitation_is_the_same_on_any_blas_thread_count(seed):
    """The excitation's coefficients are bit for bit the same whatever BLAS threads the caller runs on (1 thread
    against 3 moved them in the last bits, which a rollout amplifies into newton-metres)."""
    from threadpoolctl import threadpool_limits

    made = []
    for threads in (1, 3):
        with threadpool_limits(threads, user_api="blas"):
            made.append(excitation_trajectory.__wrapped__(seed))  # past the cache
    one, three = made
    assert one.q0.tobytes() == three.q0.tobytes()
    assert one.a.tobytes() == three.a.tobytes() and one.b.tobytes() == three.b.tobytes()


@pytest.mark.parametrize("rows", [15_001, REFERENCE_CHUNK])
def test_a_reference_is_the_same_on_any_blas_thread_count(rows):
    """A sampled excitation reference is bit for bit the same on 1, 2 or 3 BLAS threads: the env samples 15 001
    rows for a 30 s episode and REFERENCE_CHUNK rows at a time for longer ones, where OpenBLAS's split of the
    product among its threads changed some rows' last bits (from row 3750 and 10922)."""
    from threadpoolctl import threadpool_limits

    trajectory = excitation_trajectory(0)
    references = []
    for threads in (1, 2, 3):
        with threadpool_limits(threads, user_api="blas"):
            references.append(trajectory.sample(DT, rows))
    for reference in references[1:]:
        for name in ("q", "qd", "qdd"):
            assert getattr(reference, name).tobytes() == getattr(references[0], name).tobytes(), name


def constant_speed_runs(qd, qdd, min_steps):
    """Number of runs of at least ``min_steps`` samples at a constant, non-zero speed."""
    flat = (np.abs(qdd) < 1e-12) & (np.abs(qd) > 1e-3)
    edges = np.flatnonzero(np.diff(np.r_[0, flat.astype(int), 0]))
    return int(np.sum(edges[1::2] - edges[::2] >= min_steps))


@pytest.mark.parametrize("seed", range(4))
def test_test_motion_alternates_sines_and_constant_speed(seed):
    """Each joint stays in the safe box, moves smoothly, and has both sine and constant-speed parts."""
    ref = switching_motion(np.random.default_rng(seed), DT, int(60 / DT))
    assert np.all(ref.q >= TEST_BOX[:, 0] - 1e-9) and np.all(ref.q <= TEST_BOX[:, 1] + 1e-9)
    assert margins(ref.q).min() >= 0
    assert np.abs(np.diff(ref.qd, axis=0)).max() < 2 * DT * np.abs(ref.qdd).max() + 1e-9  # velocity continuous
    trapezoid = DT * (ref.qd[:-1] + ref.qd[1:]) / 2
    assert np.abs(np.diff(ref.q, axis=0) - trapezoid).max() < 1e-4 * DT  # position integrates velocity
    np.testing.assert_allclose(ref.qd[0], 0.0)
    for j in range(4):
        assert constant_speed_runs(ref.qd[:, j], ref.qdd[:, j], int(0.3 / DT)) >= 2
        assert (np.abs(ref.qdd[:, j]) > 0.01).mean() > 0.2  # sine segments
        assert np.abs(ref.qd[:, j]).max() <= math.radians(50) + 1e-9


def test_test_motion_differs_from_the_excitation():
    """The test motion is not the excitation trajectory (no overfitting by construction)."""
    ref = switching_motion(np.random.default_rng(0), DT, int(20 / DT))
    q, _, _ = excitation_trajectory(0).evaluate(np.arange(len(ref)) * DT)
    assert np.abs(ref.q - q).mean() > 0.1


def test_push_statistics_stay_in_their_ranges():
    """Over many episodes: 2-20 N, 0.2-4 s, no overlaps, both kinds, every target, ~10 % unobservable."""
    rng = np.random.default_rng(0)
    pushes = []
    for _ in range(150):
        schedule = sample_pushes(rng, 60.0)
        assert all(a.end <= b.start for a, b in zip(schedule, schedule[1:]))
        assert all(p.start >= 1.0 and p.end <= 60.0 for p in schedule)
        assert [p.push_id for p in schedule] == list(range(len(schedule)))
        pushes += schedule
    peaks = np.array([p.peak for p in pushes])
    durations = np.array([p.duration for p in pushes])
    assert peaks.min() >= 2.0 and peaks.max() <= 20.0 and peaks.std() > 4.0
    assert durations.min() >= 0.2 and durations.max() <= 4.0
    hard = np.array([p.kind == "hard" for p in pushes])
    rises = np.array([p.rise for p in pushes])
    assert 0.45 < hard.mean() < 0.55
    assert rises[hard].max() <= 0.02 and rises[~hard].min() >= 0.2 * 0.2 - 1e-12
    unobservable = np.array([not p.observable for p in pushes])
    n = len(pushes)
    assert abs(unobservable.mean() - 0.1) < 4 * math.sqrt(0.09 / n)
    assert {p.target for p in pushes} == set(TARGETS)


def test_push_profiles():
    """Hard pushes ramp linearly within milliseconds, soft ones along a half-cosine; both hold the peak."""
    hard = scripted_push(1.0, 1.0, 10.0, kind="hard", rise=0.01)
    soft = scripted_push(1.0, 1.0, 10.0, kind="soft", rise=0.4)
    assert hard.magnitude(1.005) == pytest.approx(5.0)
    assert soft.magnitude(1.2) == pytest.approx(5.0)
    assert soft.magnitude(1.1) == pytest.approx(10.0 * (0.5 - 0.5 * math.cos(math.pi * 0.25)))
    for p in (hard, soft):
        assert p.magnitude(1.5) == 10.0 and p.magnitude(0.99) == 0.0 and p.magnitude(2.0) == 0.0
        assert p.magnitude(1.999) < COLLISION_THRESHOLD


def test_unobservable_pushes_produce_no_joint_torque():
    """Along a joint axis that runs through the link, a force has no moment about any joint."""
    dyn = ArmDynamics()
    rng = np.random.default_rng(3)
    config = PushConfig(unobservable_fraction=1.0)
    pushes = [p for _ in range(20) for p in sample_pushes(rng, 30.0, config)]
    assert pushes and not any(p.observable for p in pushes)
    for p in pushes[:40]:
        q = rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])
        rotation, _ = dyn.link_placement(q, p.link)
        _, jac = dyn.point_kinematics(q, p.link, p.point)
        np.testing.assert_allclose(jac.T @ (p.peak * rotation @ p.direction), 0.0, atol=1e-9)
    observable = sample_pushes(np.random.default_rng(4), 60.0, PushConfig(unobservable_fraction=0.0))
    q = np.radians([10.0, 100.0, 20.0, 50.0])
    torques = [np.abs(dyn.point_kinematics(q, p.link, p.point)[1].T @ (p.peak * p.direction)).max() for p in observable]
    assert np.median(torques) > 0.5


def test_scripted_schedules_are_checked():
    """Overlapping or too-late scripted pushes are refused; valid ones are sorted and numbered."""
    a, b = scripted_push(2.0, 1.0, 5.0), scripted_push(0.5, 1.0, 5.0)
    ordered = validate_schedule([a, b], 10.0)
    assert [p.start for p in ordered] == [0.5, 2.0] and [p.push_id for p in ordered] == [0, 1]
    with pytest.raises(ValueError, match="overlap"):
        validate_schedule([a, scripted_push(2.5, 1.0, 5.0)], 10.0)
    with pytest.raises(ValueError, match="after the episode"):
        validate_schedule([a], 2.5)
    with pytest.raises(ValueError, match="target"):
        scripted_push(1.0, 1.0, 5.0, target="link9")
