"""gmmcd_env.tasks.pushes: v1's pushes as a hand gives them."""

import json
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import asdict
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats
from scipy.spatial.transform import Rotation

import gmmcd_env
from gmmcd_env import PushConfig, PushConfigV0
from gmmcd_env.core.signals import TARGETS
from gmmcd_env.sim.arm import JOINT_LIMITS, LINK_NAMES, LINK_RADII, LINK_SEGMENTS, forward_kinematics
from gmmcd_env.tasks.pushes import HAND, UPPER_ARM, sample_pushes

DATA = Path(__file__).parents[2] / "data"  # tests/data



EPISODES = 300  # 60 s schedules per sample: about 3700 pushes



CONE = math.atan(0.5)  # rad: the friction cone of skin, mu = 0.5 (Derler and Gerhardt 2012)



P_MIN = 1e-3  # smallest p-value a distribution test accepts (fixed seeds: each passes or fails for good)



def draw(config: PushConfig, episodes: int = EPISODES) -> list:
    return [p for seed in range(episodes) for p in sample_pushes(np.random.default_rng(seed), 60.0, config)]



@pytest.fixture(scope="module")
def pushes():
    """The default v1 protocol's pushes."""
    return draw(PushConfig())



@pytest.fixture(scope="module")
def even():
    """Observable pushes with every target equally likely, to have many of each (the ee cap is 1 % of the area)."""
    return [p for p in draw(PushConfig(target_weights=(1.0,) * len(TARGETS))) if p.observable]



def link_of(target: str) -> int:
    return min(TARGETS.index(target), len(LINK_SEGMENTS) - 1)  # "ee" is the forearm's end



def cylinder(link: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Start, unit axis and length of the link's cylinder."""
    start, end = LINK_SEGMENTS[link]
    length = float(np.linalg.norm(end - start))
    return start, (end - start) / length, length



def coordinates(push) -> tuple[float, np.ndarray]:
    """The push point's distance along its link's axis from the segment's start, and its radial offset."""
    start, axis, _ = cylinder(push.link)
    along = float((push.point - start) @ axis)
    return along, push.point - start - along * axis



def outward_normal(push) -> np.ndarray:
    """The surface's outward unit normal at the push point (link frame): radial on a mantle, the axis on the cap."""
    _, axis, _ = cylinder(push.link)
    if push.target == "ee":
        return axis
    _, radial = coordinates(push)
    return radial / np.linalg.norm(radial)



def azimuth(vector: np.ndarray, axis: np.ndarray) -> float:
    """Angle of ``vector`` about ``axis`` in [0, 2 pi), from a basis of the plane normal to it (SVD null space)."""
    first, second = np.linalg.svd(axis[None, :])[2][1:]
    return math.atan2(vector @ second, vector @ first) % (2 * math.pi)



def uniform_p(values, low: float, high: float) -> float:
    return stats.kstest(values, "uniform", args=(low, high - low)).pvalue



def joint_torque(q: np.ndarray, link: int, point: np.ndarray, force: np.ndarray) -> np.ndarray:
    """J^T F by hand: the moment of world ``force`` at link-frame ``point`` about each joint axis up to the link."""
    frames = forward_kinematics(q)
    world = frames[link][:3, :3] @ point + frames[link][:3, 3]
    return np.array([frames[i][:3, 2] @ np.cross(world - frames[i][:3, 3], force) if i <= link else 0.0
                     for i in range(len(frames))])



def surface_areas() -> np.ndarray:
    """2 pi r L per link mantle, pi r^2 for the forearm's end cap ("ee")."""
    mantles = [2 * math.pi * r * cylinder(link)[2] for link, r in enumerate(LINK_RADII)]
    return np.array([*mantles, math.pi * LINK_RADII[-1] ** 2])



def test_urdf_collision_shapes_are_the_link_cylinders():
    """Each link of the URDF on disk has one <collision> cylinder: the segment of LINK_SEGMENTS with LINK_RADII."""
    links = {link.get("name"): link for link in ET.parse(gmmcd_env.URDF_PATH).getroot().iter("link")}
    for i, name in enumerate(LINK_NAMES):
        (collision,) = links[name].findall("collision")
        origin, shape = collision.find("origin"), collision.find("geometry/cylinder")
        centre = np.array(origin.get("xyz").split(), dtype=float)
        axis = Rotation.from_euler("xyz", np.array(origin.get("rpy").split(), dtype=float)).apply([0.0, 0.0, 1.0])
        half = 0.5 * float(shape.get("length")) * axis
        start, end = LINK_SEGMENTS[i]
        ends = sorted([centre - half, centre + half], key=lambda p: np.linalg.norm(p - start))
        np.testing.assert_allclose(ends, [start, end], rtol=0, atol=5e-12)  # observed 8.6e-13 m: the file's 12 digits
        assert float(shape.get("radius")) == pytest.approx(LINK_RADII[i], rel=1e-12)



def test_points_lie_on_the_collision_surfaces(pushes):
    """An observable push's point is on its link's mantle (distance from the axis = radius, within the
    segment), or on the forearm's end cap for "ee"; the link is the target's."""
    observable = [p for p in pushes if p.observable]
    errors = []
    for p in observable:
        assert p.link == link_of(p.target)
        along, radial = coordinates(p)
        length, radius = cylinder(p.link)[2], LINK_RADII[p.link]
        if p.target == "ee":
            errors += [abs(along - length), max(0.0, np.linalg.norm(radial) - radius)]
        else:
            errors += [abs(np.linalg.norm(radial) - radius), max(0.0, -along, along - length)]
    assert len(observable) > 3000
    assert max(errors) < 1e-15  # observed 1.4e-17 m



def test_targets_in_proportion_to_the_surface_areas(pushes):
    """Observable pushes pick their target with probability area / total area (chi-square), not v0's weights."""
    counts = np.array([sum(p.target == t for p in pushes if p.observable) for t in TARGETS])
    areas = surface_areas()
    assert stats.chisquare(counts, counts.sum() * areas / areas.sum()).pvalue > P_MIN  # observed 0.44
    v0 = np.asarray(PushConfigV0().target_weights)
    assert stats.chisquare(counts, counts.sum() * v0 / v0.sum()).pvalue < 1e-100  # the test can tell



def test_target_weights_override_the_areas(even):
    """target_weights=(1, ...) draws every target alike; a zero weight never draws its target."""
    counts = np.array([sum(p.target == t for p in even) for t in TARGETS])
    assert stats.chisquare(counts).pvalue > P_MIN  # observed 0.46
    only_ee = draw(PushConfig(target_weights=(0.0, 0.0, 0.0, 0.0, 1.0)), episodes=10)
    assert {p.target for p in only_ee if p.observable} == {"ee"}



@pytest.mark.parametrize("target", TARGETS)
def test_points_are_uniform_over_each_surface(even, target):
    """Mantle: position along the axis uniform on [0, L] and azimuth uniform; end cap: (rho / r)^2 and
    azimuth uniform (uniform over the disc). Kolmogorov-Smirnov."""
    chosen = [p for p in even if p.target == target]
    assert len(chosen) > 500
    link = link_of(target)
    _, axis, length = cylinder(link)
    along, radial = zip(*map(coordinates, chosen))
    angles = [azimuth(r, axis) for r in radial]
    if target == "ee":
        spread = uniform_p([np.linalg.norm(r) ** 2 / LINK_RADII[link] ** 2 for r in radial], 0.0, 1.0)
    else:
        spread = uniform_p(along, 0.0, length)
    assert min(spread, uniform_p(angles, 0.0, 2 * math.pi)) > P_MIN  # observed >= 0.19 over the targets



def test_force_presses_into_the_surface_within_the_friction_cone(even):
    """The force's angle to the inward normal is at most atan(0.5); cos(angle) is uniform on
    [cos(atan 0.5), 1] and the tilt's azimuth uniform (uniform over the spherical cap); none points out."""
    assert PushConfig().cone_half_angle == pytest.approx(math.degrees(CONE), rel=1e-12)
    cosines, angles = [], []
    for p in even:
        inward = -outward_normal(p)
        cos = float(p.direction @ inward)
        cosines.append(cos)
        angles.append(azimuth(p.direction - cos * inward, inward))
        assert abs(np.linalg.norm(p.direction) - 1.0) < 1e-15  # observed 2.2e-16
    assert min(cosines) >= math.cos(CONE) - 1e-12  # observed largest angle 26.5637 deg (cone 26.5651)
    assert uniform_p(cosines, math.cos(CONE), 1.0) > P_MIN  # observed 0.98
    assert uniform_p(angles, 0.0, 2 * math.pi) > P_MIN  # observed 0.19



def test_cone_half_angle_sets_the_cone():
    """A narrower cone_half_angle keeps every force within it, filling it up to its edge."""
    narrow = [p for p in draw(PushConfig(cone_half_angle=10.0), episodes=30) if p.observable]
    angles = np.degrees([math.acos(np.clip(-p.direction @ outward_normal(p), -1, 1)) for p in narrow])
    assert angles.max() <= 10.0 + 1e-9 and angles.max() > 9.5  # observed 9.987 deg



@pytest.fixture(scope="module")
def rollout():
    """8 s of v1 with short, frequent pushes on every target alike, about a third unobservable: the pushes
    and every step's info, with the world force direction the env used for it."""
    config = PushConfig(duration=(0.2, 0.5), gap=(0.1, 0.3), unobservable_fraction=0.3, target_weights=(1.0,) * 5)
    env = gym.make(gmmcd_env.ENV_ID, episode_seconds=8.0, pushes=config)
    env.reset(seed=4)  # 13 pushes, 4 unobservable, the observable ones on all five targets
    arm = env.unwrapped
    steps = []
    for _ in range(arm.episode_steps):
        info = env.step(0)[4]
        steps.append((info, arm._push_world_direction if info["push_id"] >= 0 else None))
    env.close()
    return arm.pushes, steps



def test_world_force_turns_with_the_link_and_presses_into_the_surface(rollout):
    """At every step of a push the link-frame direction is turned into world coordinates with the link's
    rotation at the true pose (DH chain): the hand's force turns with the link, and stays within the cone
    around the surface's inward normal."""
    pushes, steps = rollout
    observable = {p.push_id for p in pushes if p.observable}
    assert {p.target for p in pushes if p.observable} == set(TARGETS) and len(observable) < len(pushes)
    checked = 0
    for info, direction in steps:
        if info["push_id"] in observable:
            p = pushes[info["push_id"]]
            rotation = forward_kinematics(info["q_true"])[p.link][:3, :3]
            np.testing.assert_allclose(direction, rotation @ p.direction, rtol=0, atol=2e-11)  # observed 5.6e-12 (URDF digits)
            assert direction @ (-rotation @ outward_normal(p)) >= math.cos(CONE) - 2e-11
            checked += 1
    assert checked > 1000



def test_joint_torque_is_the_world_force_s_moment(rollout):
    """info tau_ext is J^T F of the step's world force; in_collision iff f_ext > 1.5 N. An unobservable
    push's force lies along its joint axis at every step, as the link turns: no moment at all."""
    pushes, steps = rollout
    errors, unobservable = [], []
    for info, direction in steps:
        assert info["in_collision"] == (info["f_ext"] > 1.5)  # the paper's threshold
        if info["push_id"] >= 0:
            p = pushes[info["push_id"]]
            torque = joint_torque(info["q_true"], p.link, p.point, info["f_ext"] * direction)
            errors.append(np.abs(info["tau_ext"] - torque).max())
            if not p.observable:
                unobservable.append(np.abs(torque).max())
    assert len(errors) > 1000 and len(unobservable) > 100
    assert max(errors) < 1e-10  # observed 3.5e-11 Nm: the URDF's 12-digit joint angles
    assert max(unobservable) < 1e-10  # observed 1.4e-11 Nm



def quarter_period(mass: float, stiffness: float) -> float:
    """Time to peak force of a mass hitting a spring: (pi / 2) sqrt(m / k)."""
    return 0.5 * math.pi * math.sqrt(mass / stiffness)



def test_hit_rise_times_span_hand_to_upper_arm(pushes):
    """Hits rise in [hand, upper arm] quarter periods of ISO/TS 15066 Annex A: hand 0.6 kg on 75 N/mm
    (4.4 ms), upper arm 3 kg on 30 N/mm (15.7 ms); uniformly across (Kolmogorov-Smirnov)."""
    hand, upper_arm = quarter_period(0.6, 75e3), quarter_period(3.0, 30e3)
    assert (HAND.rise_time, UPPER_ARM.rise_time) == pytest.approx((hand, upper_arm), rel=1e-12)
    assert PushConfig().hard_rise == pytest.approx((hand, upper_arm), rel=1e-12)
    rises = [p.rise for p in pushes if p.kind == "hard"]
    assert hand <= min(rises) and max(rises) <= upper_arm
    assert uniform_p(rises, hand, upper_arm) > P_MIN  # observed 0.73



def test_press_rise_times(pushes):
    """Presses rise in [0.3, 1.0] s, cut to half the duration where that is shorter (and then exactly half)."""
    soft = [p for p in pushes if p.kind == "soft"]
    for p in soft:
        assert p.rise <= 0.5 * p.duration
        assert 0.3 <= p.rise <= 1.0 or p.rise == 0.5 * p.duration
    long = [p.rise for p in soft if p.duration >= 2.0]  # never cut
    assert uniform_p(long, 0.3, 1.0) > P_MIN  # observed 0.70



def test_paper_ranges_and_shares(pushes):
    """Peaks uniform on 2-20 N, durations on 0.2-4 s; half hits and a tenth unobservable (4-sigma binomial
    bounds); no overlap, none in the first second."""
    n = len(pushes)
    assert uniform_p([p.peak for p in pushes], 2.0, 20.0) > P_MIN  # observed 0.45
    assert uniform_p([p.duration for p in pushes], 0.2, 4.0) > P_MIN  # observed 0.88
    hard = np.mean([p.kind == "hard" for p in pushes])
    unobservable = np.mean([not p.observable for p in pushes])
    assert abs(hard - 0.5) < 4 * math.sqrt(0.5 * 0.5 / n)  # observed 0.505, bound +-0.032
    assert abs(unobservable - 0.1) < 4 * math.sqrt(0.1 * 0.9 / n)  # observed 0.088, bound +-0.019
    assert all(p.start >= 1.0 for p in pushes)



def test_unobservable_pushes_have_no_moment_about_any_joint(pushes):
    """The unobservable pushes' forces (along a joint axis through the link) have no moment about any joint
    axis up to the link, at random poses (DH chain, not Pinocchio); an observable force has."""
    rng = np.random.default_rng(0)
    torques = {True: [], False: []}
    for p in pushes[:400]:
        q = rng.uniform(JOINT_LIMITS[:, 0], JOINT_LIMITS[:, 1])
        rotation = forward_kinematics(q)[p.link][:3, :3]
        torques[p.observable].append(np.abs(joint_torque(q, p.link, p.point, p.peak * rotation @ p.direction)).max())
    assert len(torques[False]) > 20
    assert max(torques[False]) < 1e-13  # observed 2.2e-16 Nm
    assert np.median(torques[True]) > 0.1  # observed 1.0 Nm



@pytest.mark.parametrize(("config", "kwargs", "field"), [
    (PushConfig, {"force": (3.0, 2.0)}, "force"),
    (PushConfig, {"force": (0.0, 2.0)}, "force"),
    (PushConfig, {"duration": (1.0, math.inf)}, "duration"),
    (PushConfig, {"gap": (-1.0, 1.0)}, "gap"),
    (PushConfig, {"first_after": -1.0}, "first_after"),
    (PushConfig, {"hard_fraction": 1.5}, "hard_fraction"),
    (PushConfig, {"unobservable_fraction": -0.1}, "unobservable_fraction"),
    (PushConfig, {"hard_rise": (0.02, 0.01)}, "hard_rise"),
    (PushConfig, {"hard_rise": (0.01, 0.15)}, "hard_rise"),  # rise and fall longer than the shortest push
    (PushConfig, {"soft_rise": (0.5, 0.3)}, "soft_rise"),
    (PushConfig, {"soft_rise": (0.0, 1.0)}, "soft_rise"),
    (PushConfig, {"soft_rise": (0.3, math.inf)}, "soft_rise"),
    (PushConfig, {"cone_half_angle": 90.0}, "cone_half_angle"),
    (PushConfig, {"cone_half_angle": -1.0}, "cone_half_angle"),
    (PushConfig, {"cone_half_angle": math.nan}, "cone_half_angle"),
    (PushConfig, {"target_weights": (1.0, 1.0)}, "target_weights"),
    (PushConfig, {"target_weights": (0.0,) * 5}, "target_weights"),
    (PushConfig, {"target_weights": (1.0, 1.0, 1.0, 1.0, -1.0)}, "target_weights"),
    (PushConfig, {"target_weights": (1.0, 1.0, 1.0, 1.0, math.nan)}, "target_weights"),
    (PushConfigV0, {"soft_rise_fraction": (0.2, 0.6)}, "soft_rise_fraction"),
    (PushConfigV0, {"target_weights": (1.0, 1.0)}, "target_weights"),
])
def test_invalid_push_config_field(config, kwargs, field):
    """An invalid PushConfig / PushConfigV0 field is refused with a ValueError naming the class and the field."""
    with pytest.raises(ValueError, match=re.escape(f"{config.__name__}.{field}:")):
        config(**kwargs)



def test_push_config_v0_draws_what_v0_drew():
    """sample_pushes with PushConfigV0 gives, field for field, the schedules the pre-v1 simulator drew (the
    vectors to rounding: their normalisation's last bits depend on the CPU's BLAS kernel).

    tests/data/v0_pushes.json was written from commit 7079afcd69465eed25c8567d0ae8fdd4274af882 (the last
    change to gmmcd_env/ before v1) by, in that checkout:
    ``[[asdict(p) (arrays as lists) for p in sample_pushes(np.random.default_rng(seed), 60.0)] for seed in range(10)]``
    (json.dump, 128 pushes, 11 unobservable).
    """
    reference = json.loads((DATA / "v0_pushes.json").read_text())
    for seed, expected in enumerate(reference):
        drawn = sample_pushes(np.random.default_rng(seed), 60.0, PushConfigV0())
        assert len(drawn) == len(expected)
        for push, old in zip(drawn, expected):
            fields = asdict(push)
            assert fields.pop("in_link_frame") == (not old["observable"])  # v0: world directions when observable
            assert not fields.pop("follows_link")  # v0: directions fixed in the world at onset
            vectors = {k for k, v in fields.items() if isinstance(v, np.ndarray)}
            assert {k: v for k, v in fields.items() if k not in vectors} == {k: v for k, v in old.items()
                                                                             if k not in vectors}
            for k in vectors:  # unit vectors to the last bits (np.linalg.norm's BLAS kernel depends on the CPU)
                np.testing.assert_allclose(fields[k], old[k], rtol=1e-13, atol=1e-15)
