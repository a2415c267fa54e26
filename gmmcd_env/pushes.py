"""External pushes: random collision events on the links and the end effector.

A push presses on one point fixed to a link with a force of fixed world direction. Its magnitude
follows a trapezoid: hard pushes rise within milliseconds (an impact), soft pushes ramp up and down
over a good part of their duration along half-cosines (a hand leaning in). Some pushes are
unobservable by any proprioceptive detector: their force lies along a joint axis that runs through
the pushed link (joint 1's vertical axis for link 1, the link's own axis for links 2 and 3), so its
line of action crosses every preceding joint axis and it produces no joint torque at all.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from gmmcd_env.arm import LINK_SEGMENTS, N_JOINTS

COLLISION_THRESHOLD = 1.5  # N: ground truth "in collision" while the force exceeds it
TARGETS = ("link1", "link2", "link3", "link4", "ee")
UNOBSERVABLE_LINKS = (0, 1, 2)  # links with a joint axis through them, along which a force does nothing


@dataclass(frozen=True)
class PushConfig:
    """Distribution of the pushes of one episode (seconds, newtons)."""

    force: tuple[float, float] = (2.0, 20.0)  # peak magnitude, uniform
    duration: tuple[float, float] = (0.2, 4.0)  # uniform
    gap: tuple[float, float] = (1.0, 4.0)  # collision-free time between pushes, uniform
    first_after: float = 1.0  # no push in the first second
    hard_fraction: float = 0.5
    hard_rise: tuple[float, float] = (0.005, 0.02)  # s
    soft_rise_fraction: tuple[float, float] = (0.2, 0.5)  # of the duration
    unobservable_fraction: float = 0.1
    target_weights: tuple[float, ...] = (0.1, 0.1, 0.3, 0.3, 0.2)  # over TARGETS

    def __post_init__(self) -> None:
        for name in ("force", "duration", "gap", "hard_rise", "soft_rise_fraction"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
                raise ValueError(f"PushConfig.{name}: expected 0 < low <= high, got {(lo, hi)}")
        if self.soft_rise_fraction[1] > 0.5:
            raise ValueError("PushConfig.soft_rise_fraction: at most 0.5 (rise and fall share the duration)")
        if 2 * self.hard_rise[1] > self.duration[0]:
            raise ValueError("PushConfig.hard_rise: rise and fall must fit in the shortest duration")
        for name in ("hard_fraction", "unobservable_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"PushConfig.{name}: expected a fraction in [0, 1], got {getattr(self, name)}")
        if self.first_after < 0:
            raise ValueError("PushConfig.first_after: expected >= 0")
        w = np.asarray(self.target_weights, dtype=float)
        if w.shape != (len(TARGETS),) or np.any(w < 0) or w.sum() <= 0:
            raise ValueError(f"PushConfig.target_weights: expected {len(TARGETS)} non-negative weights over {TARGETS}")


@dataclass(frozen=True)
class Push:
    """One push. ``direction`` is a world unit vector, or for unobservable pushes a unit vector in the
    link frame (the link's joint axis), turned into world coordinates when the push begins."""

    push_id: int
    start: float
    duration: float
    rise: float
    peak: float
    kind: str  # "hard" or "soft"
    target: str  # one of TARGETS
    link: int  # 0-based link the force acts on
    point: np.ndarray  # in the link frame
    direction: np.ndarray
    observable: bool

    @property
    def end(self) -> float:
        return self.start + self.duration

    def magnitude(self, t: float) -> float:
        """Force magnitude (N) at time ``t``."""
        tau = t - self.start
        if tau <= 0.0 or tau >= self.duration:
            return 0.0
        edge = min(tau, self.duration - tau)
        if edge >= self.rise:
            return self.peak
        x = edge / self.rise
        return self.peak * (x if self.kind == "hard" else 0.5 - 0.5 * math.cos(math.pi * x))


def _point_on(target: str, fraction: float) -> tuple[int, np.ndarray]:
    """Link index and link-frame point ``fraction`` of the way along the target's segment."""
    if target == "ee":
        return N_JOINTS - 1, LINK_SEGMENTS[-1][1].copy()
    link = TARGETS.index(target)
    start, end = LINK_SEGMENTS[link]
    return link, start + fraction * (end - start)


def scripted_push(start: float, duration: float, peak: float, direction=(1.0, 0.0, 0.0), target: str = "ee",
                  fraction: float = 0.5, kind: str = "hard", rise: float = 0.005) -> Push:
    """A push placed by hand (for ``env.reset(options={"pushes": [...]})``): ``peak`` newtons along the
    world ``direction``, ``fraction`` of the way along ``target``'s link (ignored for "ee")."""
    if target not in TARGETS:
        raise ValueError(f"target: expected one of {TARGETS}, got {target!r}")
    if kind not in ("hard", "soft"):
        raise ValueError(f"kind: expected 'hard' or 'soft', got {kind!r}")
    d = np.asarray(direction, dtype=float)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) == 0:
        raise ValueError(f"direction: expected a non-zero 3-vector, got {direction!r}")
    if not (0 <= fraction <= 1 and start >= 0 and duration > 0 and peak >= 0 and 0 < rise <= duration / 2):
        raise ValueError("scripted_push: need 0 <= fraction <= 1, start >= 0, duration > 0, peak >= 0, "
                         "0 < rise <= duration / 2")
    link, point = _point_on(target, fraction)
    return Push(0, float(start), float(duration), float(rise), float(peak), kind, target, link, point,
                d / np.linalg.norm(d), True)


def validate_schedule(pushes: list[Push], duration: float) -> list[Push]:
    """The pushes sorted by start and numbered 0.., after checking they do not overlap and fit the episode."""
    if not all(isinstance(p, Push) for p in pushes):
        raise ValueError("pushes: expected a list of gmmcd_env.pushes.Push (see scripted_push)")
    ordered = sorted(pushes, key=lambda p: p.start)
    for a, b in zip(ordered, ordered[1:]):
        if b.start < a.end:
            raise ValueError(f"pushes: pushes starting at {a.start} s and {b.start} s overlap")
    if ordered and ordered[-1].end > duration:
        raise ValueError(f"pushes: a push ends at {ordered[-1].end} s, after the episode's {duration} s")
    return [replace(p, push_id=i) for i, p in enumerate(ordered)]


def sample_pushes(rng: np.random.Generator, duration: float, config: PushConfig = PushConfig()) -> list[Push]:
    """Draw the pushes of an episode lasting ``duration`` seconds; none overlap."""
    pushes: list[Push] = []
    weights = np.asarray(config.target_weights, dtype=float)
    t = config.first_after
    while True:
        length = rng.uniform(*config.duration)
        if t + length > duration:
            break
        hard = rng.random() < config.hard_fraction
        rise = rng.uniform(*config.hard_rise) if hard else length * rng.uniform(*config.soft_rise_fraction)
        observable = rng.random() >= config.unobservable_fraction
        if observable:
            target = str(rng.choice(TARGETS, p=weights / weights.sum()))
            direction = rng.normal(size=3)
            direction /= np.linalg.norm(direction)
        else:
            link = int(rng.choice(UNOBSERVABLE_LINKS))
            target = TARGETS[link]
            direction = np.array([0.0, 0.0, rng.choice([-1.0, 1.0])])  # along the link's joint axis
        link, point = _point_on(target, rng.uniform(0.15, 0.95))
        pushes.append(Push(len(pushes), t, length, rise, rng.uniform(*config.force), "hard" if hard else "soft",
                           target, link, point, direction, observable))
        t += length + rng.uniform(*config.gap)
    return pushes
