"""The Gymnasium environment: the low-cost arm, its controller and momentum observer, pushed at random."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from gmmcd_env.control.controller import ComputedTorqueController, ControllerGains
from gmmcd_env.control.observer import DEFAULT_GAIN, MomentumObserver
from gmmcd_env.core.constants import COLLISION_THRESHOLD, CONTROL_DT, N_JOINTS
from gmmcd_env.core.validation import check_int, check_number
from gmmcd_env.envs.rendering import PUSH_COLOUR, draw_force
from gmmcd_env.sim.arm import MAX_TORQUE
from gmmcd_env.sim.as_built import sample_as_built
from gmmcd_env.sim.drive import DriveConfig
from gmmcd_env.sim.dynamics import ArmDynamics
from gmmcd_env.sim.fidelity import Fidelity, resolve_fidelity
from gmmcd_env.sim.hardware import Hardware
from gmmcd_env.sim.sensing import SensingConfig
from gmmcd_env.sim.tiers import HardwareTier, resolve_hardware
from gmmcd_env.tasks.pushes import Push, PushConfig, PushConfigV0, sample_pushes, validate_schedule
from gmmcd_env.tasks.trajectories import Reference, SwitchingMotion, SwitchingMotionConfig, excitation_trajectory

DEFAULT_SUBSTEPS = 4  # 0.5 ms physics step: see benchmarks/substep_convergence.py
WARM_UP_SECONDS = 0.5  # the arm holds its start pose this long before t = 0, so filters and observer settle
TRAJECTORIES = ("excitation", "test")
VELOCITY_BOUND = 20.0  # rad/s, observation bound
TORQUE_BOUND = 4.0 * MAX_TORQUE  # Nm, observation bound for commands and residuals
_ALARM_TYPES = (int, bool, np.int64, np.int32, np.bool_)
# An episode's reference is sampled (and the controller's feed-forward computed) this many samples at a
# time: 65.5 s, so that the reference of an episode of up to 65 s is a single stretch.
REFERENCE_CHUNK = 2**15
# The test motion's segments and the random pushes are drawn this many seconds of episode at a time,
# from the env's np_random: the first stretch when the episode is reset, the next ones as it gets there.
# An episode no longer than this draws exactly what it drew before episodes were drawn in stretches.
DRAW_SECONDS = 300.0


VERSIONS = (0, 1)


def resolve_pushes(pushes: bool | PushConfig | PushConfigV0, version: int) -> PushConfig | PushConfigV0 | None:
    """The push protocol ``pushes`` names for env ``version`` (True: that version's default)."""
    if isinstance(pushes, (bool, np.bool_)):
        return (PushConfig() if version >= 1 else PushConfigV0()) if pushes else None
    if isinstance(pushes, (PushConfig, PushConfigV0)):
        return pushes
    raise ValueError(f"pushes: expected True, False, a gmmcd_env.PushConfig or a gmmcd_env.PushConfigV0, got {pushes!r}")


def stack_infos(infos: Iterator[dict[str, Any]], steps: int) -> dict[str, np.ndarray]:
    """The first ``steps`` info dicts of ``infos`` stacked under their keys (steps x ...), each step written into
    arrays shaped by the first (stacking a list of dicts instead cost a fifth of ``collect``)."""
    first = next(infos)
    run = {key: np.empty((steps, *np.shape(v)), dtype=np.asarray(v).dtype) for key, v in first.items()}
    rows = [(run[key], key) for key in first]
    for column, key in rows:
        column[0] = first[key]
    for i, info in zip(range(1, steps), infos):
        for column, key in rows:
            column[i] = info[key]
    return run


class LowCostArmEnv(gym.Env):
    """
    ## Description

    A simulated low-cost 4-DoF arm (Shao et al., Table I) tracks a reference motion with an
    inverse-dynamics controller built on its CAD model, at 500 Hz. A generalized momentum observer
    (K_O = 50) runs in the same loop. The simulated arm is not its CAD model: link masses, centres
    of mass and inertias differ, a cable pulls on it, each actuator has its own friction (Stribeck
    with frictional memory) and torque constant behind a 25 Hz current loop, each joint's drive train
    is a rotor behind a stiff 10:1 gear with 0.1 deg of play, the encoders read the motor in 0.1 deg
    counts, and the velocity is differentiated and filtered at 40 Hz. Pushes as a hand gives them
    (2-20 N, 0.2-4 s, hits and presses, on the links' surfaces) act on it. Detecting them from
    proprioception is the job of the agent on the ``monitor`` task.

    ## Action Space

    ``Discrete(2)``, the alarm: 1 = "a collision is happening now", 0 = not. The arm's motion does not
    depend on it. (The reaction task, ``gmmcd_env/LowCostArmReact-v1``, is ``gmmcd_env.ReactionEnv``.)

    ## Observation Space

    ``Box(16,)``, float32, proprioception only, clipped to its bounds:

    | index  | observation                                | unit | bound |
    |--------|--------------------------------------------|------|-------|
    | 0-3    | measured joint angles q1..q4 (motor side)  | rad  | +-pi  |
    | 4-7    | estimated joint velocities qd1..qd4        | rad/s| +-20  |
    | 8-11   | torque commands tau_cmd1..4                | Nm   | +-84  |
    | 12-15  | momentum-observer residuals r1..r4         | Nm   | +-84  |

    ## Rewards

    +1 per step when the alarm equals the ground truth (external force > 1.5 N), -1 otherwise. For the
    paper's duration-based TP/FP rates use the ``eval`` package.

    ## Reset options

    ``reset(options={"pushes": [...]})`` replaces the random pushes of the episode by scripted ones
    (``gmmcd_env.tasks.pushes.scripted_push``), for reproducible collision scenarios.

    ## Starting State

    At rest at the reference's start pose; the arm has held that pose for 0.5 s before t = 0, so the
    velocity filter and the observer have settled.

    ## Episode End

    Truncated after ``episode_seconds`` (never if it is None: continuous monitoring); never terminated.
    ``step`` after the truncation raises ``gymnasium.error.ResetNeeded``; ``step`` or ``reset`` after
    ``close`` raises ``gymnasium.error.ClosedEnvironmentError``.

    Episodes of any length cost the same to reset and the same memory: the reference is sampled 65.5 s
    at a time (``reference`` holds the present stretch, from control step ``reference_start``; for an
    episode of up to 65 s, the whole reference), and the test motion and the pushes are drawn 300 s at
    a time (``pushes``: those drawn so far; in an unbounded episode, from the present one on).

    ## Copies

    An env owns a PyBullet client and cannot be copied or pickled (``TypeError``): make another with
    ``gymnasium.make(env.spec)`` (the same id and arguments) and reset it with the same seed. An env
    dropped without ``close`` frees its client when it is garbage-collected.

    ## Info

    Every step: ``t`` (s), ``q``, ``qd`` (measured/estimated), ``tau_cmd``, ``residual``,
    ``tau_ext`` (true external joint torque J^T F, Nm), ``f_ext`` (true force magnitude, N),
    ``in_collision`` (f_ext > 1.5 N), ``push_id`` (the push acting now, or -1), ``q_true``,
    ``qd_true`` (the links' true state) and ``q_motor`` (the motor angle over the gear ratio, rad at
    the joint, before quantisation).

    ## Arguments

    - ``task``: "monitor" (the only one of this class). Through ``gymnasium.make`` of a monitor id,
      ``task="react"`` still makes the reaction task, with a ``DeprecationWarning``: its own id is
      ``gmmcd_env/LowCostArmReact-v1``.
    - ``trajectory``: "test" (default; each joint alternates a sine and constant speed) or
      "excitation" (the looping Fourier excitation of Eq. (10), for collision-free fitting data).
    - ``pushes``: True (default: the version's protocol, ``PushConfig()`` in v1, ``PushConfigV0()`` in
      v0), False, or a ``PushConfig`` / ``PushConfigV0``.
    - ``arm_seed``: which as-built arm (default 0).
    - ``tier``: the hardware tier, "paper" (default: Table I and Section IV-A), "fine", "worn" or "hobby"
      (``gmmcd_env.sim.tiers``, each value with its source): the encoder, the velocity filter, the gear's
      play, the friction scale, the current loop and the model error. Each of the arguments below that
      is given (not None) replaces its tier's value.
    - ``model_error_scale``: spread of the arm's deviations from CAD (the tier's, 1.0; 0 = the arm is its
      CAD model). ``friction_scale``: multiplies every actuator's friction levels (the tier's: 1.0 =
      around the paper's bench values; wear raises it). ``current_loop_hz``: the current loop's bandwidth
      (the tier's; the paper's 25 Hz).
    - ``payload``: kg carried at the forearm's tip (default 0), in the plant only: the controller's and the
      observer's model stay the arm without it, as when the arm picks up a load its detectors were not
      fitted with (the react task's trigger too is fitted on the arm without it). 0.5 kg is the rated
      payload of a low-cost 4-DoF arm (ROBOTIS OpenMANIPULATOR-X, e-Manual specification); this arm's own
      rating is not published.
    - ``fidelity``: "low_cost" (default), "ideal" (no friction, model error, cable, drive-train,
      sensing or actuator effects: the residual then equals the true external joint torque up to the
      observer lag), or a ``Fidelity`` with any effects switched.
    - ``sensing``: a ``SensingConfig`` (encoder resolution, velocity filter cut-off and order; the tier's).
      ``drive``: a ``DriveConfig`` (gear ratio, rotor and gear inertia, gear stiffness, damping ratio,
      play) of the drive trains (the tier's: the datasheet drive with the tier's play; in v0 only its
      play counts, which moves the encoder between flanks).
    - ``model_armature``: True (default) puts the datasheet rotor inertia (``drive``'s, without the
      unit-to-unit spread) into the controller's and the observer's model, as a careful integrator
      would; False leaves the bare CAD model, whose residual then carries the rotors' inertial torque.
    - ``episode_seconds``: 60.0 by default; None: never truncated. ``physics_substeps``: physics steps
      per 2 ms control step (default 4). ``excitation_seed``: which optimised excitation trajectory
      (default 0).
    - ``test_motion``: a ``SwitchingMotionConfig``. ``controller_gains``: ``ControllerGains``.
      ``observer_gain``: K_O (default 50). ``render_mode``: None or "rgb_array".
    - ``version``: set by the registration (``LowCostArm-v0`` passes 0); prefer the env id.

    ## Version History

    - Both versions take ``payload`` (default 0: the arm as before, bit for bit), ``tier`` and ``current_loop_hz``
      (and None for the tier's value of
      ``sensing``, ``drive``, ``friction_scale``, ``model_error_scale``); the default tier "paper" is each
      version's arm as before, bit for bit.
    - v1: the physical drive train (``gmmcd_env.sim.drive``): each joint's rotor (reflected inertia
      2.5e-3 kg m^2) crosses the gear's play in a time its inertia sets and rings against the gear's
      stiffness, friction acts on the rotor, the encoder reads the rotor, and the controller's and
      observer's model carry the datasheet rotor inertia. Pushes as a hand gives them
      (``PushConfig``). ``sensing``, ``drive``, ``friction_scale`` and ``model_armature`` arguments;
      ``info["q_motor"]``.
    - v0: initial release: a rigid massless gear whose play moves the encoder between flanks within a
      control step, friction at the joint, pushes on the links' axes in uniform directions.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, task: str = "monitor", trajectory: str = "test", pushes: bool | PushConfig | PushConfigV0 = True,
                 arm_seed: int = 0, model_error_scale: float | None = None, fidelity: str | Fidelity = "low_cost",
                 episode_seconds: float | None = 60.0, physics_substeps: int = DEFAULT_SUBSTEPS, excitation_seed: int = 0,
                 test_motion: SwitchingMotionConfig = SwitchingMotionConfig(),
                 controller_gains: ControllerGains = ControllerGains(),
                 observer_gain: float = DEFAULT_GAIN, render_mode: str | None = None,
                 sensing: SensingConfig | None = None, drive: DriveConfig | None = None,
                 friction_scale: float | None = None, model_armature: bool = True, tier: str | HardwareTier = "paper",
                 current_loop_hz: float | None = None, payload: float = 0.0, version: int = 1):
        if version not in VERSIONS:
            raise ValueError(f"version: expected one of {VERSIONS}, got {version!r}")
        if task != "monitor":
            raise ValueError(f"task: LowCostArmEnv is the 'monitor' task, got {task!r}; the reaction task is "
                             "gymnasium.make('gmmcd_env/LowCostArmReact-v1') (gmmcd_env.ReactionEnv)")
        if trajectory not in TRAJECTORIES:
            raise ValueError(f"trajectory: expected one of {TRAJECTORIES}, got {trajectory!r}")
        self.version = version
        self.push_config = resolve_pushes(pushes, version)
        if episode_seconds is not None:
            check_number("episode_seconds", episode_seconds, minimum=CONTROL_DT)  # at least one control step
        check_number("observer_gain", observer_gain, minimum=0.0, strict=True)
        check_number("payload", payload, minimum=0.0)
        check_int("excitation_seed", excitation_seed)
        if not isinstance(controller_gains, ControllerGains):
            raise ValueError(f"controller_gains: expected a gmmcd_env.ControllerGains, got {controller_gains!r}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode: expected None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        hardware = resolve_hardware(tier, sensing, drive, friction_scale, current_loop_hz, model_error_scale)
        if not isinstance(model_armature, (bool, np.bool_)):
            raise ValueError(f"model_armature: expected True or False, got {model_armature!r}")
        if version < 1 and (replace(hardware.drive, play=DriveConfig().play) != DriveConfig() or not model_armature):
            raise ValueError("drive, model_armature: LowCostArm-v0 has no drive-train model (only its play, which "
                             "moves the encoder between flanks); they apply to v1")
        self.task, self.trajectory, self.render_mode = task, trajectory, render_mode
        self.fidelity = resolve_fidelity(fidelity, version)
        self.hardware_config = hardware
        self.arm = replace(sample_as_built(arm_seed, hardware.model_error_scale, hardware.friction_scale),
                           payload=float(payload))
        self.episode_seconds = None if episode_seconds is None else float(episode_seconds)
        self.episode_steps = None if episode_seconds is None else int(round(self.episode_seconds / CONTROL_DT))
        self.test_motion_config = test_motion
        self.controller = ComputedTorqueController(controller_gains)
        # The nominal model: the CAD arm, with the datasheet rotor inertia if there is a rotor to model.
        armature = hardware.drive.reflected_inertia if self.fidelity.drive_train and model_armature else None
        self.dynamics = ArmDynamics(armature=armature)
        self.excitation = excitation_trajectory(int(excitation_seed)) if trajectory == "excitation" else None
        self.hardware = Hardware(self.arm, self.fidelity, CONTROL_DT, physics_substeps, hardware.sensing, hardware.drive,
                                 hardware.current_loop_hz)
        self.observer = MomentumObserver(N_JOINTS, CONTROL_DT, observer_gain)

        self.action_space = spaces.Discrete(2)
        high = np.concatenate([np.full(N_JOINTS, np.pi), np.full(N_JOINTS, VELOCITY_BOUND),
                               np.full(2 * N_JOINTS, TORQUE_BOUND)]).astype(np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self._high = high
        self.pushes: list[Push] = []
        self.reference: Reference | None = None
        self.reference_start = 0
        self._closed = self._truncated = False

    def __reduce_ex__(self, protocol):
        """Refuse copy.copy, copy.deepcopy and pickle: a copy would share (and could close) this env's client."""
        cls = type(self)
        made = f" (id {self.spec.id})" if self.spec is not None else ""
        raise TypeError(f"{cls.__name__} cannot be copied or pickled: it owns a PyBullet physics client. Make a fresh "
                        f"env with the same arguments instead, gymnasium.make(env.spec){made} or "
                        f"{cls.__module__}.{cls.__qualname__}(...), and reset it with the same seed")

    # --- episode -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if self._closed:
            raise gym.error.ClosedEnvironmentError("reset() on a closed env: make a new one (gymnasium.make(env.spec))")
        super().reset(seed=seed)
        options = dict(options or {})
        scripted = list(options.pop("pushes")) if "pushes" in options else None
        if options:
            raise ValueError(f"options: unknown key(s) {sorted(options)}; known: ['pushes']")
        end = math.inf if self.episode_seconds is None else self.episode_seconds
        self._end_samples = math.inf if self.episode_steps is None else self.episode_steps + 1
        self._motion, self.pushes, self._drawn_until, self._next_push = None, [], 0.0, 0
        self._draw_pushes = scripted is None and self.push_config is not None
        self._draw_stretch()
        if scripted is not None:
            self.pushes = validate_schedule(scripted, end)
        self._push, self._push_world_direction = None, None
        self._geometry_key, self._geometry = None, None
        self._truncated = False

        first = self._sample_reference(0, min(REFERENCE_CHUNK, self._end_samples))
        q0 = first.q[0]
        self.hardware.reset(q0, self.dynamics.gravity(q0))
        self._q, self._qd = self.hardware.measure()
        self._terms = self.dynamics.terms(self._q, self._qd)
        self.observer.reset(*self._terms, self._q, self._qd)
        self._tau = self._residual = np.zeros(N_JOINTS)
        zero = np.zeros((1, N_JOINTS))
        self.controller.prepare(zero + q0, zero, zero)  # the warm-up holds the start pose
        self._reference_stop = 1
        for _ in range(int(round(WARM_UP_SECONDS / CONTROL_DT))):
            self._control_step(0, None)
        self._use_stretch(first, 0)
        self._k = 0
        self._ground_truth(0.0)
        return self._observation(), self._info(0.0)

    def _draw_stretch(self) -> None:
        """Draw the test motion's segments and the random pushes of the next ``DRAW_SECONDS`` of the
        episode (the first: exactly what the episode drew whole when it was no longer)."""
        t0, rng = self._drawn_until, self.np_random
        end = math.inf if self.episode_seconds is None else self.episode_seconds
        t1 = min(t0 + DRAW_SECONDS, end)
        # the motion covers the episode's last sample, at episode_steps dt
        until = (self._end_samples - 1) * CONTROL_DT + CONTROL_DT if t1 == end else t1
        if self.excitation is None:
            if self._motion is None:
                self._motion = SwitchingMotion(rng, CONTROL_DT, until, self.test_motion_config)
            else:
                self._motion.extend(rng, until)
        if self._draw_pushes:
            if self.episode_seconds is None:  # unbounded: keep the pushes from the present one on
                del self.pushes[: self._next_push]
                self._next_push = 0
            first = self.pushes[-1].push_id + 1 if self.pushes else 0
            self.pushes += [replace(p, push_id=first + i, start=t0 + p.start)
                            for i, p in enumerate(sample_pushes(rng, t1 - t0, self.push_config))]
        self._drawn_until = until

    def _sample_reference(self, start: int, stop: int) -> Reference:
        """Reference samples ``start`` to ``stop - 1``, drawing the motion and pushes on as far as they reach."""
        while (stop - 1) * CONTROL_DT >= self._drawn_until:
            self._draw_stretch()
        if self.excitation is not None:
            return self.excitation.sample(CONTROL_DT, stop - start, start)
        return self._motion.sample(start, stop)

    def _use_stretch(self, ref: Reference, start: int) -> None:
        """Make ``ref``, the reference from sample ``start`` on, the present stretch, and hand it to the controller."""
        self.reference, self.reference_start, self._reference_stop = ref, start, start + len(ref)
        self.controller.prepare(ref.q, ref.qd, ref.qdd, start)

    def _check_can_step(self) -> None:
        """Gymnasium's errors for a step on a closed env, before the first reset, or after the truncation."""
        if self._closed:
            raise gym.error.ClosedEnvironmentError("step() on a closed env: make a new one (gymnasium.make(env.spec))")
        if self.reference is None:
            raise RuntimeError("step() called before reset()")
        if self._truncated:
            raise gym.error.ResetNeeded("step() after the episode was truncated: call reset() first")

    def step(self, action):
        self._check_can_step()
        alarm = self._check_action(action)
        t = self._tick()
        obs = self._observation()
        info = self._info(t)
        reward = 1.0 if alarm == info["in_collision"] else -1.0
        return obs, reward, False, self._truncated, info

    def _tick(self) -> float:
        """One control step of the episode and its ground truth; returns the time reached."""
        k = self._k
        self._control_step(k, k * CONTROL_DT)
        self._k = k + 1
        t = self._k * CONTROL_DT
        self._ground_truth(t)
        self._truncated = self.episode_steps is not None and self._k >= self.episode_steps
        return t

    def record_steps(self, steps: int) -> dict[str, np.ndarray]:
        """Advance ``steps`` control steps (the alarm does not move the arm) and return each step's info
        stacked under the info's keys (steps x ...): what ``step`` would give, bit for bit, without building
        an observation, a reward and a dict per step (``gmmcd_env.collect``'s loop, a third faster)."""
        self._check_can_step()
        steps = check_int("steps", steps, minimum=1)
        if self.episode_steps is not None and self._k + steps > self.episode_steps:
            raise ValueError(f"steps: {steps} would pass the episode's end ({self.episode_steps - self._k} left)")
        run = stack_infos((self._info(self._tick()) for _ in range(steps)), steps)
        if not all(np.isfinite(run[key]).all() for key in ("q", "qd", "tau_cmd", "residual")):
            self._observation()  # raises the divergence error of the last, non-finite state
        return run

    def _check_action(self, action) -> bool:
        if type(action) in _ALARM_TYPES and (action == 0 or action == 1):  # the common case, cheaply
            return bool(action)
        a = np.asarray(action)
        if a.shape != () or not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.bool_)
                                 or (np.issubdtype(a.dtype, np.floating) and np.isfinite(a) and a == np.round(a))):
            raise ValueError(f"action: expected a scalar 0 or 1 (the alarm), got {action!r}")
        if int(a) not in (0, 1):
            raise ValueError(f"action: expected 0 or 1 (the alarm), got {action!r}")
        return bool(a)

    # --- one 2 ms control step ---------------------------------------------------------------
    def _control_step(self, k: int, t: float | None) -> None:
        """Command (reference sample ``k``), simulate, measure, observe; ``t`` is None during the
        warm-up (no pushes)."""
        if k >= self._reference_stop:  # into the next stretch of the reference
            self._use_stretch(self._sample_reference(k, min(k + REFERENCE_CHUNK, self._end_samples)), k)
        tau = self._command(k)
        force, point, link, jac = (None, None, -1, None) if t is None else self._external_force(t)
        self.hardware.step(tau, force, point, link, jac)
        self._q, self._qd = self.hardware.measure()
        self._terms = mass, coriolis, gravity = self.dynamics.terms(self._q, self._qd)
        self._residual = self.observer.update(tau, mass, coriolis, gravity, self._q, self._qd)
        self._tau = tau

    def _command(self, k: int) -> np.ndarray:
        """The torque command for reference sample ``k`` (the react task adds the agent's offset)."""
        return self.controller.torque(k, self._q, self._qd, *self._terms)

    def _external_force(self, t: float) -> tuple[list[float] | None, list[float] | None, int, np.ndarray | None]:
        """What acts on the arm from outside during the step from ``t``: the pushes (the react task's contacts)."""
        return self._push_force(t)

    def _push_during(self, t0: float, t1: float) -> Push | None:
        """The push acting at some time in (t0, t1), or at t0 if t0 == t1 (pushes never overlap)."""
        while self._next_push < len(self.pushes) and self.pushes[self._next_push].end <= t0:
            self._next_push += 1
        if self._next_push == len(self.pushes) or self.pushes[self._next_push].start >= t1:
            return None
        push = self.pushes[self._next_push]
        if push is not self._push:  # onset: the force's world direction is fixed from now on (or turns with the link)
            self._push = push
            if push.in_link_frame:
                rotation, _ = self.dynamics.link_placement(self.hardware.q, push.link)
                self._push_world_direction = rotation @ push.direction
            else:
                self._push_world_direction = push.direction
        return push

    def _push_geometry(self, push: Push) -> tuple[np.ndarray, np.ndarray]:
        """World point and its Jacobian for ``push`` at the arm's present true state (cached per step,
        since the ground truth after one step and the force of the next need the same); a force that
        follows the link gets its world direction there too."""
        key = (self._k, push.push_id)
        if self._geometry_key != key:
            self._geometry_key = key
            point, jac, rotation = self.dynamics.point_frame(self.hardware.q, push.link, push.point)
            self._geometry = point, jac
            if push.follows_link:
                self._push_world_direction = rotation @ push.direction
        return self._geometry

    def _push_force(self, t: float) -> tuple[list[float] | None, list[float] | None, int, np.ndarray | None]:
        """World force, world point, link and the point's Jacobian of the push during the control step
        starting at ``t``.

        The force is held over the step at its mid-step value (2 ms against rises of 4 ms or more).
        """
        push = self._push_during(t, t + CONTROL_DT)
        if push is None:
            return None, None, -1, None
        point, jac = self._push_geometry(push)
        force = push.magnitude(t + 0.5 * CONTROL_DT) * self._push_world_direction
        return force.tolist(), point.tolist(), push.link, jac

    def _ground_truth(self, t: float) -> None:
        push = self._push_during(t, t)
        magnitude = push.magnitude(t) if push is not None else 0.0
        if magnitude > 0.0:
            _, jac = self._push_geometry(push)
            self._tau_ext = jac.T @ (magnitude * self._push_world_direction)
        else:
            self._tau_ext = np.zeros(N_JOINTS)
        self._f_ext = magnitude
        self._push_id = push.push_id if push is not None else -1

    def _observation(self) -> np.ndarray:
        obs = np.concatenate((self._q, self._qd, self._tau, self._residual)).astype(np.float32)
        if (np.abs(obs) <= self._high).all():  # false for NaN too
            return obs
        if not np.isfinite(obs).all():
            raise RuntimeError(f"simulation diverged at t = {self._k * CONTROL_DT:.3f} s (non-finite state); "
                               "please report this")
        return np.clip(obs, -self._high, self._high)

    def _info(self, t: float) -> dict[str, Any]:
        return {
            "t": t,
            # Every array here is made afresh each step and never written in place: no copies needed.
            "q": self._q,
            "qd": self._qd,
            "tau_cmd": self._tau,
            "residual": self._residual,
            "tau_ext": self._tau_ext,
            "f_ext": self._f_ext,
            "in_collision": bool(self._f_ext > COLLISION_THRESHOLD),
            "push_id": self._push_id,
            "q_true": self.hardware.q,
            "qd_true": self.hardware.qd,
            "q_motor": self.hardware.q_motor,
        }

    # --- rendering and cleanup ---------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._closed:
            raise gym.error.ClosedEnvironmentError("render() on a closed env: make a new one (gymnasium.make(env.spec))")
        frame = self.hardware.plant.render()
        arrow = self._force_arrow()
        if arrow is not None:
            draw_force(frame, self.hardware.plant, *arrow)
        return frame

    def _force_arrow(self) -> tuple[np.ndarray, np.ndarray, float, tuple[int, int, int]] | None:
        """(world point, world direction, magnitude in N, colour) of the external force to draw, or None."""
        if self._push is None or self._f_ext <= 0:
            return None
        point, _ = self.dynamics.point_kinematics(self.hardware.q, self._push.link, self._push.point)
        return point, self._push_world_direction, self._f_ext, PUSH_COLOUR

    def close(self):
        if not self._closed:
            self.hardware.close()
            self._closed = True
        super().close()

