"""Reference motions: the Fourier excitation of Eq. (10) and the sine / constant-speed test motion.

Both are sampled once per episode at the control rate (``Reference``), so the 500 Hz loop only
indexes arrays.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import qr
from scipy.optimize import minimize

from gmmcd_env.core.constants import N_JOINTS
from gmmcd_env.sim.arm import JOINT_LIMITS, MAX_VELOCITY
from gmmcd_env.sim.workspace import margins
from gmmcd_env.utils.blas import fixed_blas_threads

EXCITATION_PERIOD = 20.0  # s
EXCITATION_HARMONICS = 10  # highest harmonic 10 / 20 s = 0.5 Hz
LIMIT_MARGIN = math.radians(10.0)  # excitation keeps this far from the joint limits (pushes deflect the arm)
EXCITATION_HOME = np.radians([20.0, 100.0, 0.0, 40.0])  # centre of the random initial guesses


@dataclass(frozen=True)
class Reference:
    """A reference motion sampled every ``dt``: angles, velocities, accelerations (steps x n)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    dt: float

    def __len__(self) -> int:
        return len(self.q)


@dataclass(frozen=True)
class FourierTrajectory:
    """Eq. (10): per joint q0 + sum_k a_k/(k w) sin(k w t) - b_k/(k w) cos(k w t); loops every period."""

    q0: np.ndarray  # (n,)
    a: np.ndarray  # (n, N) rad/s
    b: np.ndarray  # (n, N) rad/s
    period: float = EXCITATION_PERIOD

    @property
    def harmonics(self) -> int:
        return self.a.shape[1]

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Angles, velocities and accelerations (len(t) x n) at times ``t`` (on a fixed number of BLAS threads, so
        the same on any number of cores: ``gmmcd_env.utils.blas``)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        kw = 2 * math.pi / self.period * np.arange(1, self.harmonics + 1)
        s, c = np.sin(np.outer(t, kw)), np.cos(np.outer(t, kw))
        with fixed_blas_threads():
            q = self.q0 + s @ (self.a / kw).T - c @ (self.b / kw).T
            qd = c @ self.a.T + s @ self.b.T
            qdd = -s @ (self.a * kw).T + c @ (self.b * kw).T
        return q, qd, qdd

    def sample(self, dt: float, steps: int, start: int = 0) -> Reference:
        """The trajectory at t = start dt, ..., (start + steps - 1) dt (looping)."""
        return Reference(*self.evaluate(np.arange(start, start + steps) * dt), dt=dt)


def _basis(t: np.ndarray, harmonics: int, period: float) -> tuple[np.ndarray, np.ndarray]:
    """Maps from one joint's parameters [q0, a_1..a_N, b_1..b_N] to its angle and velocity at t."""
    kw = 2 * math.pi / period * np.arange(1, harmonics + 1)
    s, c = np.sin(np.outer(t, kw)), np.cos(np.outer(t, kw))
    pos = np.hstack([np.ones((len(t), 1)), s / kw, -c / kw])
    vel = np.hstack([np.zeros((len(t), 1)), c, s])
    return pos, vel


def _unpack(x: np.ndarray, n: int, harmonics: int) -> FourierTrajectory:
    p = x.reshape(n, 2 * harmonics + 1)
    return FourierTrajectory(p[:, 0].copy(), p[:, 1 : harmonics + 1].copy(), p[:, harmonics + 1 :].copy())


# How the excitation trajectory is found (Section III-B: the constraints are optimised, not the excitation).
# The constraints hold at CONSTRAINT_SAMPLES instants of the period (every 0.13 s: 15 per period of the
# highest harmonic, 0.5 Hz); check_trajectory then checks every 2 ms sample, with the margins below.
CONSTRAINT_SAMPLES = 150
VELOCITY_HEADROOM = 0.95  # of the 180 deg/s limit, kept at the samples: 5 % for the motion between them
# The random initial guess: offsets uniform within +-OFFSET_SPREAD rad of EXCITATION_HOME, coefficients
# normal with standard deviation COEFFICIENT_SCALE / sqrt(k) rad/s for harmonic k (a falling spectrum, so
# that the higher harmonics do not dominate the velocity), then projected onto rest at t = 0.
OFFSET_SPREAD = 0.3  # rad
COEFFICIENT_SCALE = 0.5  # rad/s
ATTEMPTS = 50  # random guesses tried before giving up
# The guess is shrunk towards its offsets by SHRINK per step, at most SHRINK_STEPS times (to 0.09 of it),
# until it satisfies every constraint: a feasible start for SLSQP.
SHRINK = 0.85
SHRINK_STEPS = 15
SLSQP_OPTIONS = {"maxiter": 100, "ftol": 1e-9}  # scipy's SLSQP: iterations and the objective's tolerance
WORKSPACE_STEP = 1e-6  # rad: the finite-difference step of the workspace margins' Jacobian
WORKSPACE_TOLERANCE = 1e-3  # m: how far check_trajectory lets a 2 ms sample dip below a workspace margin


def _limit_constraints(pos: np.ndarray, vel: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                       vmax: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A, b)`` with ``A x >= b`` for joint limits ``lo``, ``hi`` and speed ``vmax`` at the sampled instants,
    block-diagonal over the joints of the stacked parameters ``x``."""
    n, m = len(lo), pos.shape[1]
    samples = len(pos)
    rows, bounds = [], []
    for j in range(n):
        block = np.zeros((samples, n * m))
        block[:, j * m : (j + 1) * m] = pos
        rows += [block, -block]
        bounds += [np.full(samples, lo[j]), np.full(samples, -hi[j])]
        block = np.zeros((samples, n * m))
        block[:, j * m : (j + 1) * m] = vel
        rows += [block, -block]
        bounds += [np.full(samples, -vmax), np.full(samples, -vmax)]
    return np.vstack(rows), np.concatenate(bounds)


def _rest_constraints(n: int, harmonics: int) -> np.ndarray:
    """``E`` with ``E x = 0`` for rest at t = 0: qd(0) = sum a_k = 0 and qdd(0) ~ sum k b_k = 0 per joint."""
    m, k = 2 * harmonics + 1, np.arange(1, harmonics + 1)
    eq = np.zeros((2 * n, n * m))
    for j in range(n):
        eq[2 * j, j * m + 1 : j * m + 1 + harmonics] = 1.0
        eq[2 * j + 1, j * m + 1 + harmonics : (j + 1) * m] = k
    return eq


def _workspace_constraint(pos: np.ndarray, n: int) -> dict:
    """SLSQP's inequality on the workspace margins at the sampled instants, with its finite-difference Jacobian."""
    m = pos.shape[1]

    def angles(x: np.ndarray) -> np.ndarray:
        return pos @ x.reshape(n, m).T

    def workspace(x: np.ndarray) -> np.ndarray:
        return margins(angles(x)).ravel()

    def workspace_jac(x: np.ndarray) -> np.ndarray:
        q = angles(x)
        base = margins(q)
        jac = np.zeros((base.size, n * m))
        for j in range(n):
            dq = q.copy()
            dq[:, j] += WORKSPACE_STEP
            dm = (margins(dq) - base) / WORKSPACE_STEP  # (samples, 4): d margin / d q_j
            jac[:, j * m : (j + 1) * m] = (dm[:, :, None] * pos[:, None, :]).reshape(base.size, m)
        return jac

    return {"type": "ineq", "fun": workspace, "jac": workspace_jac}


def _random_guess(rng: np.random.Generator, n: int, harmonics: int) -> np.ndarray:
    """Random parameters (n x (2 harmonics + 1)) around ``EXCITATION_HOME``, at rest at t = 0."""
    k = np.arange(1, harmonics + 1)
    raw = np.zeros((n, 2 * harmonics + 1))
    raw[:, 0] = EXCITATION_HOME + rng.uniform(-OFFSET_SPREAD, OFFSET_SPREAD, n)
    raw[:, 1:] = rng.normal(0.0, COEFFICIENT_SCALE, (n, 2 * harmonics)) / np.sqrt(np.r_[k, k])
    raw[:, 1 : harmonics + 1] -= raw[:, 1 : harmonics + 1].mean(axis=1, keepdims=True)  # sum a_k = 0
    raw[:, harmonics + 1 :] -= np.outer(raw[:, harmonics + 1 :] @ k / (k @ k), k)  # sum k b_k = 0
    return raw


@functools.lru_cache(maxsize=32)
def excitation_trajectory(seed: int = 0, harmonics: int = EXCITATION_HARMONICS, period: float = EXCITATION_PERIOD,
                          samples: int = CONSTRAINT_SAMPLES) -> FourierTrajectory:
    """An excitation trajectory: random Fourier coefficients moved to the nearest point that satisfies
    the constraints (joint limits with a margin, 180 deg/s, the workspace, at rest with zero
    acceleration at t = 0), as in Section III-B: the constraints are optimised, not the excitation.
    It is computed on a fixed number of BLAS threads on any number of cores (``gmmcd_env.utils.blas``).
    """
    with fixed_blas_threads():
        return _optimised_excitation(seed, harmonics, period, samples)


def _optimised_excitation(seed: int, harmonics: int, period: float, samples: int) -> FourierTrajectory:
    n = N_JOINTS
    t = np.linspace(0.0, period, samples, endpoint=False)
    pos, vel = _basis(t, harmonics, period)
    lo, hi = JOINT_LIMITS[:, 0] + LIMIT_MARGIN, JOINT_LIMITS[:, 1] - LIMIT_MARGIN
    vmax = VELOCITY_HEADROOM * MAX_VELOCITY
    lin_a, lin_b = _limit_constraints(pos, vel, lo, hi, vmax)
    eq = _rest_constraints(n, harmonics)
    constraints = [
        {"type": "ineq", "fun": lambda x: lin_a @ x - lin_b, "jac": lambda x: lin_a},
        {"type": "eq", "fun": lambda x: eq @ x, "jac": lambda x: eq},
        _workspace_constraint(pos, n),
    ]
    rng = np.random.default_rng([int(seed), 0xE1C])
    for _attempt in range(ATTEMPTS):
        raw = _random_guess(rng, n, harmonics)
        start = _feasible_start(raw, pos, vel, lo, hi, vmax)
        if start is None:
            continue
        x0 = raw.ravel()
        res = minimize(lambda x, x0=x0: 0.5 * np.sum((x - x0) ** 2), start.ravel(), jac=lambda x, x0=x0: x - x0,
                       constraints=constraints, method="SLSQP", options=SLSQP_OPTIONS)
        for x in (res.x, start.ravel()):  # the optimum, or else the feasible start it came from
            traj = _unpack(x, n, harmonics)
            if check_trajectory(traj):
                return traj
    raise RuntimeError(f"excitation_trajectory: no feasible trajectory found for seed {seed}")


def _feasible_start(raw: np.ndarray, pos: np.ndarray, vel: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                    vmax: float) -> np.ndarray | None:
    """The random guess shrunk (and its offsets shifted) until every constraint holds, or None."""
    for shrink in SHRINK ** np.arange(SHRINK_STEPS):
        x = raw.copy()
        x[:, 1:] *= shrink
        swing = pos[:, 1:] @ x[:, 1:].T  # angle minus offset, samples x n
        if np.abs(vel[:, 1:] @ x[:, 1:].T).max() > vmax:
            continue
        low, high = lo - swing.min(axis=0), hi - swing.max(axis=0)
        if np.any(low > high):
            continue
        x[:, 0] = np.clip(x[:, 0], low, high)
        if margins(pos @ x.T).min() >= 0:
            return x
    return None


def check_trajectory(traj: FourierTrajectory, dt: float = 0.002, limit_margin: float = LIMIT_MARGIN / 2) -> bool:
    """True if the trajectory, sampled finely over a period, respects limits, 180 deg/s and the workspace."""
    q, qd, _ = traj.evaluate(np.arange(0.0, traj.period, dt))
    return bool(np.all(q >= JOINT_LIMITS[:, 0] + limit_margin) and np.all(q <= JOINT_LIMITS[:, 1] - limit_margin)
                and np.all(np.abs(qd) <= MAX_VELOCITY) and np.all(margins(q) >= -WORKSPACE_TOLERANCE))


def regressor_condition_number(traj: FourierTrajectory, dynamics, samples: int = 1000) -> float:
    """Condition number of the stacked joint-torque regressor along the trajectory, restricted to the
    identifiable (base) parameters, chosen by QR with column pivoting: the usual measure of how
    well a trajectory excites the dynamics (smaller is better)."""
    q, qd, qdd = traj.evaluate(np.linspace(0.0, traj.period, samples, endpoint=False))
    y = np.vstack([dynamics.regressor(*s) for s in zip(q, qd, qdd)])
    _, r, piv = qr(y, mode="economic", pivoting=True)
    diag = np.abs(np.diag(r))
    rank = int(np.sum(diag > 1e-8 * diag[0]))
    return float(np.linalg.cond(y[:, piv[:rank]]))


# Test motion: each joint alternates a fixed-frequency sine and constant-speed segments, inside a box
# of joint ranges that keeps the arm clear of the table and its base in any combination.
TEST_BOX = np.radians([[-80.0, 130.0], [65.0, 150.0], [-80.0, 80.0], [-70.0, 70.0]])


@dataclass(frozen=True)
class SwitchingMotionConfig:
    """Ranges the test motion is drawn from, per joint and episode."""

    frequency_hz: tuple[float, float] = (0.15, 0.4)
    speed: tuple[float, float] = (math.radians(15.0), math.radians(50.0))  # rad/s
    constant_seconds: tuple[float, float] = (0.5, 3.0)
    max_half_periods: int = 4
    ramp_seconds: float = 0.5

    def __post_init__(self) -> None:
        for name in ("frequency_hz", "speed", "constant_seconds"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise ValueError(f"SwitchingMotionConfig.{name}: expected 0 < low <= high, got {(lo, hi)}")


def switching_motion(rng: np.random.Generator, dt: float, steps: int, config: SwitchingMotionConfig = SwitchingMotionConfig(),
                box: np.ndarray = TEST_BOX) -> Reference:
    """Draw a test motion of ``steps`` samples at once (``SwitchingMotion`` draws one as it is needed,
    draw for draw the same)."""
    return SwitchingMotion(rng, dt, (steps - 1) * dt + dt, config, box).sample(0, steps)


class SwitchingMotion:
    """The test motion: each joint ramps up from rest, then alternates a sine of fixed frequency
    (an integer number of half periods, so it ends where it began at the same speed) and a
    constant-speed run, turning back before it would leave ``box``. Velocity and acceleration are
    continuous (every segment joins at zero acceleration).

    Segments are drawn from ``rng`` up to time ``until`` (joint by joint) and later on by ``extend``,
    and sampled a stretch at a time by ``sample``, so an episode of any length costs memory and time
    per stretch, not for the whole: segments behind the last stretch sampled are forgotten.
    """

    def __init__(self, rng: np.random.Generator, dt: float, until: float,
                 config: SwitchingMotionConfig = SwitchingMotionConfig(), box: np.ndarray = TEST_BOX):
        self.dt, self.config = float(dt), config
        self.joints: list[_JointSegments] = []
        for lo, hi in box:
            w = 2 * math.pi * rng.uniform(*config.frequency_hz)
            # A slow sine at high speed would swing wider than the joint's range: cap the speed so that a
            # full swing plus the ramp fits in 80 % of it.
            v = min(rng.uniform(*config.speed), 0.8 * (hi - lo) / (2 / w + config.ramp_seconds))
            amp = v / w
            joint = _JointSegments(rng, config, lo + amp, hi - amp, v, w)
            joint.extend(rng, until)
            self.joints.append(joint)
        self.until = float(until)

    def extend(self, rng: np.random.Generator, until: float) -> None:
        """Draw every joint's segments on until time ``until`` (s), joint by joint."""
        for joint in self.joints:
            joint.extend(rng, until)
        self.until = max(self.until, float(until))

    def sample(self, start: int, stop: int) -> Reference:
        """Samples ``start`` to ``stop - 1`` (at t = k dt); they must lie before ``until``, and
        ``start`` at or after that of the previous call."""
        if (stop - 1) * self.dt >= self.until:
            raise ValueError(f"SwitchingMotion.sample: sample {stop - 1} lies past the drawn {self.until} s; extend first")
        t = np.arange(start, stop) * self.dt
        q, qd, qdd = (np.zeros((len(t), len(self.joints))) for _ in range(3))
        for j, joint in enumerate(self.joints):
            joint.forget_before(t[0])
            for seg_start, kind, length, q0, v0, extra in joint.segments:
                if seg_start > t[-1]:
                    break
                lo, hi = np.searchsorted(t, seg_start), np.searchsorted(t, seg_start + length)  # seg_start <= t < end
                tau = t[lo:hi] - seg_start
                if kind == "ramp":  # half-cosine from rest to v0
                    q[lo:hi, j] = q0 + v0 / 2 * (tau - length / math.pi * np.sin(math.pi * tau / length))
                    qd[lo:hi, j] = v0 / 2 * (1 - np.cos(math.pi * tau / length))
                    qdd[lo:hi, j] = v0 / 2 * math.pi / length * np.sin(math.pi * tau / length)
                elif kind == "constant":
                    q[lo:hi, j], qd[lo:hi, j] = q0 + v0 * tau, v0
                else:  # sine entered at speed v0
                    q[lo:hi, j] = q0 + v0 / extra * np.sin(extra * tau)
                    qd[lo:hi, j] = v0 * np.cos(extra * tau)
                    qdd[lo:hi, j] = -v0 * extra * np.sin(extra * tau)
        return Reference(q, qd, qdd, self.dt)


class _JointSegments:
    """One joint's segments (start, kind, length, q_start, v_start, omega), sine centres kept in [lo, hi],
    drawn on demand; ``t``, ``qpos`` and ``direction`` are where the next segment starts."""

    def __init__(self, rng: np.random.Generator, config: SwitchingMotionConfig, lo: float, hi: float, v: float,
                 w: float):
        self.config, self.lo, self.hi, self.v, self.w = config, lo, hi, v, w
        ramp = config.ramp_seconds
        self.direction = rng.choice([-1.0, 1.0])
        ramp_travel = v * ramp / 2
        q0 = rng.uniform(lo + ramp_travel, hi - ramp_travel)
        self.segments = [(0.0, "ramp", ramp, q0, self.direction * v, 0.0)]
        self.t, self.qpos = ramp, q0 + self.direction * ramp_travel

    def extend(self, rng: np.random.Generator, until: float) -> None:
        """Append segments until one ends at or after ``until`` (s)."""
        config, lo, hi, v, w = self.config, self.lo, self.hi, self.v, self.w
        t, qpos, direction = self.t, self.qpos, self.direction
        while t < until:
            # Sine: pick the number of half periods so that it leaves heading towards the larger room.
            room_up, room_down = hi - qpos, qpos - lo
            heading = 1.0 if room_up >= room_down else -1.0
            half = int(rng.integers(1, config.max_half_periods + 1))
            if (direction * (-1) ** half) != heading:
                half = half + 1 if half < config.max_half_periods else half - 1
            length = half * math.pi / w
            self.segments.append((t, "sine", length, qpos, direction * v, w))
            t += length
            direction *= (-1) ** half
            # Constant speed, as long as the room ahead allows.
            room = (hi - qpos) if direction > 0 else (qpos - lo)
            length = min(rng.uniform(*config.constant_seconds), max(room, 0.0) / v)
            if length > 0:
                self.segments.append((t, "constant", length, qpos, direction * v, 0.0))
                t += length
                qpos += direction * v * length
        self.t, self.qpos, self.direction = t, qpos, direction

    def forget_before(self, t: float) -> None:
        """Drop the segments that end at or before time ``t``."""
        keep = next((i for i, s in enumerate(self.segments) if s[0] + s[2] > t), len(self.segments))
        del self.segments[:keep]
