"""The Gymnasium environment: the low-cost arm, its controller and momentum observer, pushed at random."""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from gmmcd_env.arm import MAX_TORQUE, N_JOINTS
from gmmcd_env.as_built import sample_as_built
from gmmcd_env.controller import ComputedTorqueController, ControllerGains
from gmmcd_env.drive import DriveConfig
from gmmcd_env.dynamics import ArmDynamics
from gmmcd_env.fidelity import Fidelity, resolve_fidelity
from gmmcd_env.hardware import Hardware
from gmmcd_env.observer import DEFAULT_GAIN, MomentumObserver
from gmmcd_env.pushes import COLLISION_THRESHOLD, Push, PushConfig, PushConfigV0, sample_pushes, validate_schedule
from gmmcd_env.render import draw_arrow
from gmmcd_env.sensing import SensingConfig
from gmmcd_env.trajectories import Reference, SwitchingMotionConfig, excitation_trajectory, switching_motion
from gmmcd_env.validation import check_int, check_number

CONTROL_DT = 0.002  # s, 500 Hz
DEFAULT_SUBSTEPS = 4  # 0.5 ms physics step: see benchmarks/substep_convergence.py
WARM_UP_SECONDS = 0.5  # the arm holds its start pose this long before t = 0, so filters and observer settle
TASKS = ("monitor", "react")
TRAJECTORIES = ("excitation", "test")
VELOCITY_BOUND = 20.0  # rad/s, observation bound
TORQUE_BOUND = 4.0 * MAX_TORQUE  # Nm, observation bound for commands and residuals
_ALARM_TYPES = (int, bool, np.int64, np.int32, np.bool_)


VERSIONS = (0, 1)


def resolve_pushes(pushes: bool | PushConfig | PushConfigV0, version: int) -> PushConfig | PushConfigV0 | None:
    """The push protocol ``pushes`` names for env ``version`` (True: that version's default)."""
    if isinstance(pushes, (bool, np.bool_)):
        return (PushConfig() if version >= 1 else PushConfigV0()) if pushes else None
    if isinstance(pushes, (PushConfig, PushConfigV0)):
        return pushes
    raise ValueError(f"pushes: expected True, False, a gmmcd_env.PushConfig or a gmmcd_env.PushConfigV0, got {pushes!r}")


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

    ``monitor``: ``Discrete(2)``, the alarm: 1 = "a collision is happening now", 0 = not. The arm's
    motion does not depend on it. (``react``: see ``gmmcd_env.react.ReactionEnv``.)

    ## Observation Space

    ``Box(16,)``, float32, proprioception only, clipped to its bounds:

    | index  | observation                                | unit | bound |
    |--------|--------------------------------------------|------|-------|
    | 0-3    | measured joint angles q1..q4 (motor side)  | rad  | +-pi  |
    | 4-7    | estimated joint velocities qd1..qd4        | rad/s| +-20  |
    | 8-11   | torque commands tau_cmd1..4                | Nm   | +-84  |
    | 12-15  | momentum-observer residuals r1..r4         | Nm   | +-84  |

    ## Rewards

    ``monitor``: +1 per step when the alarm equals the ground truth (external force > 1.5 N), -1
    otherwise. For the paper's duration-based TP/FP rates use the ``eval`` package.

    ## Reset options

    ``reset(options={"pushes": [...]})`` replaces the random pushes of the episode by scripted ones
    (``gmmcd_env.pushes.scripted_push``), for reproducible collision scenarios.

    ## Starting State

    At rest at the reference's start pose; the arm has held that pose for 0.5 s before t = 0, so the
    velocity filter and the observer have settled.

    ## Episode End

    Truncated after ``episode_seconds``; never terminated.

    ## Info

    Every step: ``t`` (s), ``q``, ``qd`` (measured/estimated), ``tau_cmd``, ``residual``,
    ``tau_ext`` (true external joint torque J^T F, Nm), ``f_ext`` (true force magnitude, N),
    ``in_collision`` (f_ext > 1.5 N), ``push_id`` (the push acting now, or -1), ``q_true``,
    ``qd_true`` (the links' true state) and ``q_motor`` (the motor angle over the gear ratio, rad at
    the joint, before quantisation).

    ## Arguments

    - ``task``: "monitor" (default) or "react": ``gym.make(..., task="react")`` makes the collision-
      reaction task (``gmmcd_env.react.ReactionEnv``, its own arguments and spaces).
    - ``trajectory``: "test" (default; each joint alternates a sine and constant speed) or
      "excitation" (the looping Fourier excitation of Eq. (10), for collision-free fitting data).
    - ``pushes``: True (default: the version's protocol, ``PushConfig()`` in v1, ``PushConfigV0()`` in
      v0), False, or a ``PushConfig`` / ``PushConfigV0``.
    - ``arm_seed``: which as-built arm (default 0). ``model_error_scale``: spread of its deviations
      from CAD (1.0 default, 0 = the arm is its CAD model). ``friction_scale``: multiplies every
      actuator's friction levels (1.0 default: around the paper's bench values; wear raises it).
    - ``fidelity``: "low_cost" (default), "ideal" (no friction, model error, cable, drive-train,
      sensing or actuator effects: the residual then equals the true external joint torque up to the
      observer lag), or a ``Fidelity`` with any effects switched.
    - ``sensing``: a ``SensingConfig`` (encoder resolution, velocity filter cut-off and order), for
      other hardware tiers. ``drive``: a ``DriveConfig`` (gear ratio, rotor and gear inertia, gear
      stiffness, damping ratio, play) of the drive trains.
    - ``model_armature``: True (default) puts the datasheet rotor inertia (``drive``'s, without the
      unit-to-unit spread) into the controller's and the observer's model, as a careful integrator
      would; False leaves the bare CAD model, whose residual then carries the rotors' inertial torque.
    - ``episode_seconds``: 60.0 by default. ``physics_substeps``: physics steps per 2 ms control step
      (default 4). ``excitation_seed``: which optimised excitation trajectory (default 0).
    - ``test_motion``: a ``SwitchingMotionConfig``. ``controller_gains``: ``ControllerGains``.
      ``observer_gain``: K_O (default 50). ``render_mode``: None or "rgb_array".
    - ``version``: set by the registration (``LowCostArm-v0`` passes 0); prefer the env id.

    ## Version History

    - v1: the physical drive train (``gmmcd_env.drive``): each joint's rotor (reflected inertia
      2.5e-3 kg m^2) crosses the gear's play in a time its inertia sets and rings against the gear's
      stiffness, friction acts on the rotor, the encoder reads the rotor, and the controller's and
      observer's model carry the datasheet rotor inertia. Pushes as a hand gives them
      (``PushConfig``). ``sensing``, ``drive``, ``friction_scale`` and ``model_armature`` arguments;
      ``info["q_motor"]``.
    - v0: initial release: a rigid massless gear whose play moves the encoder between flanks within a
      control step, friction at the joint, pushes on the links' axes in uniform directions.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __new__(cls, *args: Any, **kwargs: Any):
        """``task="react"`` makes the reaction task, a subclass (``gmmcd_env.react.ReactionEnv``)."""
        if cls is LowCostArmEnv and kwargs.get("task", args[0] if args else "monitor") == "react":
            from gmmcd_env.react import ReactionEnv

            return super().__new__(ReactionEnv)
        return super().__new__(cls)

    def __init__(self, task: str = "monitor", trajectory: str = "test", pushes: bool | PushConfig | PushConfigV0 = True,
                 arm_seed: int = 0, model_error_scale: float = 1.0, fidelity: str | Fidelity = "low_cost",
                 episode_seconds: float = 60.0, physics_substeps: int = DEFAULT_SUBSTEPS, excitation_seed: int = 0,
                 test_motion: SwitchingMotionConfig = SwitchingMotionConfig(),
                 controller_gains: ControllerGains = ControllerGains(),
                 observer_gain: float = DEFAULT_GAIN, render_mode: str | None = None,
                 sensing: SensingConfig = SensingConfig(), drive: DriveConfig = DriveConfig(),
                 friction_scale: float = 1.0, model_armature: bool = True, version: int = 1):
        if version not in VERSIONS:
            raise ValueError(f"version: expected one of {VERSIONS}, got {version!r}")
        if task not in TASKS:
            raise ValueError(f"task: expected one of {TASKS}, got {task!r}")
        if trajectory not in TRAJECTORIES:
            raise ValueError(f"trajectory: expected one of {TRAJECTORIES}, got {trajectory!r}")
        self.version = version
        self.push_config = resolve_pushes(pushes, version)
        check_number("episode_seconds", episode_seconds, minimum=CONTROL_DT)  # at least one control step
        check_number("observer_gain", observer_gain, minimum=0.0, strict=True)
        check_int("excitation_seed", excitation_seed)
        if np.broadcast_shapes(np.shape(controller_gains.kp), (N_JOINTS,)) != (N_JOINTS,):
            raise ValueError(f"controller_gains: natural_frequency needs 1 or {N_JOINTS} values, "
                             f"got {controller_gains.natural_frequency!r}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode: expected None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        for name, value, kind in (("sensing", sensing, SensingConfig), ("drive", drive, DriveConfig)):
            if not isinstance(value, kind):
                raise ValueError(f"{name}: expected a gmmcd_env.{kind.__name__}, got {value!r}")
        if not isinstance(model_armature, (bool, np.bool_)):
            raise ValueError(f"model_armature: expected True or False, got {model_armature!r}")
        if version < 1 and (drive != DriveConfig() or not model_armature):
            raise ValueError("drive, model_armature: LowCostArm-v0 has no drive-train model; they apply to v1")
        self.task, self.trajectory, self.render_mode = task, trajectory, render_mode
        self.fidelity = resolve_fidelity(fidelity, version)
        self.arm = sample_as_built(arm_seed, model_error_scale, friction_scale)
        self.episode_seconds = float(episode_seconds)
        self.episode_steps = int(round(self.episode_seconds / CONTROL_DT))
        self.test_motion_config = test_motion
        self.controller = ComputedTorqueController(controller_gains)
        # The nominal model: the CAD arm, with the datasheet rotor inertia if there is a rotor to model.
        armature = drive.reflected_inertia if self.fidelity.drive_train and model_armature else None
        self.dynamics = ArmDynamics(armature=armature)
        self.excitation = excitation_trajectory(int(excitation_seed)) if trajectory == "excitation" else None
        self.hardware = Hardware(self.arm, self.fidelity, CONTROL_DT, physics_substeps, sensing, drive)
        self.observer = MomentumObserver(N_JOINTS, CONTROL_DT, observer_gain)

        self.action_space = spaces.Discrete(2)
        high = np.concatenate([np.full(N_JOINTS, np.pi), np.full(N_JOINTS, VELOCITY_BOUND),
                               np.full(2 * N_JOINTS, TORQUE_BOUND)]).astype(np.float32)
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        self._high = high
        self.pushes: list[Push] = []
        self.reference: Reference | None = None
        self._closed = False

    # --- episode -----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        steps = self.episode_steps + 1
        if self.excitation is not None:
            self.reference = self.excitation.sample(CONTROL_DT, steps)
        else:
            self.reference = switching_motion(rng, CONTROL_DT, steps, self.test_motion_config)
        options = dict(options or {})
        if "pushes" in options:
            self.pushes = validate_schedule(list(options.pop("pushes")), self.episode_seconds)
        else:
            self.pushes = sample_pushes(rng, self.episode_seconds, self.push_config) if self.push_config else []
        if options:
            raise ValueError(f"options: unknown key(s) {sorted(options)}; known: ['pushes']")
        self._next_push, self._push, self._push_world_direction = 0, None, None
        self._geometry_key, self._geometry = None, None

        q0 = self.reference.q[0]
        self.hardware.reset(q0, self.dynamics.gravity(q0))
        self._q, self._qd = self.hardware.measure()
        self._terms = self.dynamics.terms(self._q, self._qd)
        self.observer.reset(*self._terms, self._q, self._qd)
        self._tau = self._residual = np.zeros(N_JOINTS)
        zero = np.zeros((1, N_JOINTS))
        self.controller.prepare(zero + q0, zero, zero)  # the warm-up holds the start pose
        for _ in range(int(round(WARM_UP_SECONDS / CONTROL_DT))):
            self._control_step(0, None)
        self.controller.prepare(self.reference.q, self.reference.qd, self.reference.qdd)
        self._k = 0
        self._ground_truth(0.0)
        return self._observation(), self._info(0.0)

    def step(self, action):
        if self.reference is None:
            raise RuntimeError("step() called before reset()")
        alarm = self._check_action(action)
        k = self._k
        self._control_step(k, k * CONTROL_DT)
        self._k = k + 1
        t = self._k * CONTROL_DT
        self._ground_truth(t)
        obs = self._observation()
        info = self._info(t)
        reward = 1.0 if alarm == info["in_collision"] else -1.0
        return obs, reward, False, self._k >= self.episode_steps, info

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
        frame = self.hardware.plant.render()
        push = self._push if self._f_ext > 0 else None
        if push is not None:
            point, _ = self.dynamics.point_kinematics(self.hardware.q, push.link, push.point)
            tail = point - 0.25 * self._push_world_direction * (0.4 + 0.6 * self._f_ext / 20.0)
            pixels = self.hardware.plant.project(np.stack([tail, point]), frame.shape[1], frame.shape[0])
            draw_arrow(frame, pixels[0], pixels[1], (220, 30, 30))
        return frame

    def close(self):
        if not self._closed:
            self.hardware.close()
            self._closed = True
        super().close()


def resolved_arguments(env_id: str, **kwargs: Any) -> dict[str, Any]:
    """Every argument ``gymnasium.make(env_id, **kwargs)`` builds the env with: defaults filled in and the
    version's presets (``pushes=True``, ``fidelity="low_cost"``) resolved to their configurations. Two
    makes with the same resolved arguments (and the same simulator code) give the same rollouts."""
    spec = gym.spec(env_id)
    bound = inspect.signature(LowCostArmEnv.__init__).bind(None, **{**spec.kwargs, **kwargs})
    bound.apply_defaults()
    arguments = dict(bound.arguments)
    del arguments["self"]
    version = arguments["version"]
    arguments["pushes"] = resolve_pushes(arguments["pushes"], version)
    arguments["fidelity"] = resolve_fidelity(arguments["fidelity"], version)
    return {"entry_point": str(spec.entry_point), **arguments}
