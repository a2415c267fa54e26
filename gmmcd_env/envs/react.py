"""The ``react`` task: once a detector flags a contact, yield to it and then resume the motion.

``gym.make("gmmcd_env/LowCostArmReact-v1", reaction="hand")`` makes a ``ReactionEnv``. Each
episode draws a contact (``gmmcd_env.tasks.contacts``) that responds to the arm, runs the arm on its
tracking controller until the trigger fires, and then hands over: for the reaction window the agent
moves the reference the controller holds the arm to (``action="impedance"``, the default) or adds
joint-torque offsets to its command (``action="torque"``), at ``agent_hz``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from gymnasium import spaces

from gmmcd_env.core.constants import COLLISION_THRESHOLD, CONTROL_DT, CONTROL_HZ, N_JOINTS
from gmmcd_env.core.validation import check_number
from gmmcd_env.envs.monitor import REFERENCE_CHUNK, LowCostArmEnv
from gmmcd_env.envs.registration import ENV_IDS
from gmmcd_env.envs.rendering import CONTACT_COLOUR
from gmmcd_env.envs.trigger import ARM_ARGUMENTS, TRUTH, is_fitted_detector, resolve_trigger
from gmmcd_env.sim.arm import MAX_TORQUE, MAX_VELOCITY
from gmmcd_env.sim.dynamics import ArmDynamics
from gmmcd_env.tasks.contacts import SCENARIOS, Contact, ContactSpec, ScenarioConfig, draw_contact

ACTIONS = ("impedance", "torque")
# action="impedance": the action is the velocity of the reaction's reference q_des, which the controller's own
# law (computed torque on the nominal model, the tracking gains) holds the arm to at 500 Hz, starting from the
# pose where the trigger fired; a zero action holds that pose. Full scale is the arm's velocity limit (the
# excitation's 180 deg/s, gmmcd_env.sim.arm.MAX_VELOCITY): a reaction can move as fast as the arm is ever driven,
# enough to catch up with the test motion (at most 50 deg/s) after holding still, and no faster. The tracking
# gains keep the hold as stiff as tracking was (they are tuned for this arm: benchmarks/controller_gains.py).
VELOCITY_SCALE = MAX_VELOCITY  # rad/s of q_des per unit of action
DEFLECTION_BOUND = np.pi  # rad, observation bound of q_des - q
# action="torque": Nm; the offset is added to the tracking command limited to the actuators' range (+-21 Nm),
# so an offset of up to twice that range reaches every torque the actuators can give from any command.
ACTION_SCALE = 2.0 * MAX_TORQUE
FORCE_SCALE = 10.0  # N: the force and impulse terms are in units of 10 N and 10 N s (ours)
RECOVERY_SECONDS = 0.25  # the end of the window over which the recovery error is measured


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward's terms; the reward of a step is minus their weighted sum.

    ``force``: the rise of the window's peak contact force in the step (in 10 N: the terms sum to the
    peak); ``impulse``: the contact force's integral over the step (in 10 N s); ``effort``: the
    integral of the mean squared action; ``tracking``: the integral of the tracking error (rad s,
    Euclidean over joints) once the person has withdrawn (after release).
    """

    force: float = 1.0
    impulse: float = 1.0
    effort: float = 0.1
    tracking: float = 5.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"RewardWeights.{f.name}: expected a finite weight >= 0, got {value!r}")


class ReactionEnv(LowCostArmEnv):
    """
    ## Description

    The ``monitor`` task's arm, now touched by a person (``reaction``: "obstacle", "hand" or "clamp";
    ``gmmcd_env.tasks.contacts``). The episode starts when the trigger (``trigger``: a detector's name,
    "GMM" by default, fitted on this arm's collision-free excitation data and cached; a fitted detector;
    or "truth"; see ``gmmcd_env.envs.trigger``) fires after the contact begins, or ``trigger_timeout``
    after it if it never does, and lasts ``reaction_seconds``.
    Until then the arm tracks its reference untouched by the agent.

    ## Action Space

    ``Box(-1, 1, (4,))``, held for ``500 / agent_hz`` control steps; actions outside the box are clipped.

    - ``action="impedance"`` (default): the velocity of the reaction's reference ``q_des``, 180 deg/s (the arm's
      velocity limit) per unit (``VELOCITY_SCALE``). ``q_des`` starts at the measured pose where the trigger fired and
      integrates the action at 500 Hz; the controller's own law, computed torque on the nominal model
      with the tracking gains, holds the arm to (``q_des``, its velocity). A zero action holds the pose
      the trigger found.
    - ``action="torque"``: joint-torque offsets in units of 42 Nm, twice an actuator's maximum torque,
      added to the tracking controller's command limited to the actuators' +-21 Nm (so any torque they
      can give is reachable).

    ## Observation Space

    ``Box(18,)`` (torque) or ``Box(22,)`` (impedance), float32: the ``monitor`` observation (measured q,
    estimated qd, torque command, residual), with impedance the reference's deflection ``q_des - q``
    (rad), then the trigger's alarm at the last control step (0 or 1) and the time since the episode's
    trigger (s).

    ## Rewards

    Minus the weighted terms of ``RewardWeights`` (``reward_weights``): peak force, impulse, effort and
    tracking error after release. ``info["reward_terms"]`` holds each unweighted term of the step.

    ## Episode End

    Truncated after ``reaction_seconds``; never terminated. At the end, ``info["is_success"]``: the
    contact force stayed below ``relief_force`` over the window's second half, and, if the person had
    withdrawn by then, the arm was back within ``recovery_tolerance`` rad of its reference (worst joint,
    mean over the last 0.25 s). ``info["reaction"]`` holds the episode's figures (peak force, impulse,
    contact time, recovery error).

    ## Info

    The ``monitor`` task's keys, with ``f_ext``, ``tau_ext`` and ``in_collision`` from the contact, and
    ``contact_force`` (N), ``contact_point`` (world, m), ``contact_normal`` (the force's world
    direction on the link), ``in_contact`` (the force is positive), ``contact_present`` (the person
    has not withdrawn), ``alarm``, ``time_since_trigger``, ``triggered`` (the trigger fired rather than
    timed out), ``trigger_time`` (s, arm time) and ``reward_terms``.

    ## Arguments

    ``reaction`` (default "hand"), ``trigger``, ``action`` ("impedance" or "torque"), ``agent_hz``
    (default 100; must divide 500),
    ``reaction_seconds`` (2.0), ``trigger_timeout`` (1.0 s), ``reward_weights``, ``scenario_config`` (a
    ``gmmcd_env.tasks.contacts.ScenarioConfig``), ``relief_force`` (5 N), ``recovery_tolerance`` (0.05 rad),
    and the arm's arguments of ``LowCostArmEnv`` (``arm_seed``, ``fidelity``, ...) except ``pushes`` and
    ``episode_seconds``, which the task sets.

    ## Version History

    - v1: the task under its own id, ``gmmcd_env/LowCostArmReact-v1`` (before: ``task="react"`` on
      ``gmmcd_env/LowCostArm-v1``, which still works with a ``DeprecationWarning``); ``action="impedance"``
      the default (before: torque offsets, kept as ``action="torque"``).
    """

    def __init__(self, reaction: str = "hand", trigger: Any = "GMM", action: str = "impedance", agent_hz: int = 100,
                 reaction_seconds: float = 2.0, trigger_timeout: float = 1.0,
                 reward_weights: RewardWeights = RewardWeights(), scenario_config: ScenarioConfig = ScenarioConfig(),
                 relief_force: float = 5.0, recovery_tolerance: float = 0.05, **arm: Any):
        if reaction not in SCENARIOS:
            raise ValueError(f"reaction: expected one of {SCENARIOS}, got {reaction!r}")
        if action not in ACTIONS:
            raise ValueError(f"action: expected one of {ACTIONS}, got {action!r}")
        for name in ("pushes", "episode_seconds"):
            if name in arm:
                raise ValueError(f"{name}: the react task sets it; drop it")
        if isinstance(agent_hz, bool) or not isinstance(agent_hz, (int, np.integer)) or agent_hz <= 0 \
                or CONTROL_HZ % int(agent_hz):
            raise ValueError(f"agent_hz: expected a divisor of {CONTROL_HZ} (the control rate), got {agent_hz!r}")
        check_number("reaction_seconds", reaction_seconds, minimum=1.0 / agent_hz)
        check_number("trigger_timeout", trigger_timeout, minimum=0.0)
        check_number("relief_force", relief_force, minimum=0.0)
        check_number("recovery_tolerance", recovery_tolerance, minimum=0.0, strict=True)
        for name, value, kind in (("reward_weights", reward_weights, RewardWeights),
                                  ("scenario_config", scenario_config, ScenarioConfig)):
            if not isinstance(value, kind):
                raise ValueError(f"{name}: expected a {kind.__module__}.{kind.__name__}, got {value!r}")
        if not (isinstance(trigger, str) or is_fitted_detector(trigger)):
            raise ValueError(f"trigger: expected {TRUTH!r}, a detector's name or a fitted detector (with reset, update "
                             f"and threshold_), got {trigger!r}")
        horizon = scenario_config.onset[1] + trigger_timeout + reaction_seconds + 4 * CONTROL_DT
        if horizon >= (REFERENCE_CHUNK - 1) * CONTROL_DT:  # the task and its baselines index one stretch of reference
            raise ValueError(f"reaction_seconds, trigger_timeout, scenario_config.onset: the latest onset plus the "
                             f"timeout and the window must stay below {(REFERENCE_CHUNK - 1) * CONTROL_DT:.1f} s, got "
                             f"{horizon:.1f} s")
        super().__init__(task="monitor", pushes=False, episode_seconds=horizon, **arm)
        self.task = "react"
        self.reaction, self.action_mode, self.agent_hz = reaction, action, int(agent_hz)
        self.trigger_name = trigger if isinstance(trigger, str) else type(trigger).__name__
        self.reaction_seconds, self.trigger_timeout = float(reaction_seconds), float(trigger_timeout)
        self.reward_weights, self.scenario_config = reward_weights, scenario_config
        self.relief_force, self.recovery_tolerance = float(relief_force), float(recovery_tolerance)
        self.steps_per_action = CONTROL_HZ // self.agent_hz
        self.window_steps = int(round(self.reaction_seconds / CONTROL_DT))
        arm_arguments = {name: arm[name] for name in ARM_ARGUMENTS if name in arm}
        self._detector = resolve_trigger(trigger, ENV_IDS[self.version], arm_arguments)
        self._link_model = ArmDynamics()  # link-side inertia for the contact's integration (no rotors)
        self.action_space = spaces.Box(-1.0, 1.0, (N_JOINTS,), dtype=np.float32)
        deflection = np.full(N_JOINTS if action == "impedance" else 0, DEFLECTION_BOUND)
        low = np.concatenate([-self._high, -deflection, [0.0, 0.0]]).astype(np.float32)
        high = np.concatenate([self._high, deflection, [1.0, self.reaction_seconds]]).astype(np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._offset = np.zeros(N_JOINTS)
        self._q_des = self._qd_des = None  # the reaction's reference (impedance), from the trigger on
        self.contact: Contact | None = None

    # --- what a reaction policy may read -------------------------------------------------------
    @property
    def step_index(self) -> int:
        """The reference sample the next control step tracks."""
        return self._k

    def measured_state(self) -> tuple[np.ndarray, np.ndarray]:
        """The measured joint angles and estimated velocities, as the controller sees them."""
        return self._q, self._qd

    def model_terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The nominal model's M, C, g at the measured state."""
        return self._terms

    def tracking_command(self, k: int | None = None) -> np.ndarray:
        """The tracking controller's command for reference sample ``k`` (default: the next control step's)
        at the measured state, limited to the actuators' range: what the agent's offset is added to."""
        return np.clip(LowCostArmEnv._command(self, self._k if k is None else k), -MAX_TORQUE, MAX_TORQUE)

    def impedance_command(self, q_des: np.ndarray, qd_des: np.ndarray, qdd_des: np.ndarray | None = None) -> np.ndarray:
        """The controller's law, computed torque on the nominal model with the tracking gains, holding the
        measured state to the desired motion (``q_des``, ``qd_des``, ``qdd_des``, default 0), limited to the
        actuators' range: what ``action="impedance"`` runs at 500 Hz, and what baselines turn into torques."""
        q, qd = self._q, self._qd
        mass, coriolis, gravity = self._terms
        gains = self.controller.gains
        qdd = np.zeros(N_JOINTS) if qdd_des is None else qdd_des
        tau = mass @ (qdd + gains.kd * (qd_des - qd) + gains.kp * (q_des - q)) + coriolis @ qd + gravity
        return np.clip(tau, -MAX_TORQUE, MAX_TORQUE)

    @property
    def reaction_reference(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The reaction's reference (``q_des``, its velocity) of ``action="impedance"``; None before the trigger
        and with ``action="torque"``."""
        return None if self._q_des is None else (self._q_des, self._qd_des)

    @property
    def residual(self) -> np.ndarray:
        return self._residual

    # --- episode -------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options:
            raise ValueError(f"options: the react task takes none, got {sorted(options)}")
        self.contact, self._offset = None, np.zeros(N_JOINTS)  # the warm-up: no contact, no agent
        self._q_des = self._qd_des = None
        super().reset(seed=seed)
        spec = draw_contact(self.np_random, self.reaction, self.scenario_config, self._reference_motion)
        self.contact = Contact(spec, CONTROL_DT)
        self._contact_force = np.zeros(3)
        self._contact_geometry = (np.zeros(3), np.zeros((3, N_JOINTS)))
        if self._detector is not None:
            self._detector.reset()
        self._alarm = False
        deadline = spec.onset + self.trigger_timeout
        info = self._info(0.0)
        while True:
            t = self._k * CONTROL_DT
            if self.contact.touched and (self._alarm or t >= deadline):
                break
            info = self._advance()
        self.triggered = self._alarm
        self.trigger_time = self._k * CONTROL_DT
        self._window_k = 0
        self._peak = 0.0
        self._impulse = self._contact_time = 0.0
        self._recovery: list[float] = []
        self._late_force = 0.0
        self._force_at_trigger = self.contact.force
        if self.action_mode == "impedance":  # the reaction's reference starts at rest at the pose the trigger found
            self._q_des, self._qd_des = self._q.copy(), np.zeros(N_JOINTS)
        return self._observation_react(), self._react_info(info, {})

    def _reference_motion(self, t: float, link: int, point: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World position and velocity of ``point`` on ``link`` and the link's rotation, on the reference at ``t``."""
        k = min(int(round(t / CONTROL_DT)), len(self.reference) - 1)
        position, jac, rotation = self.dynamics.point_frame(self.reference.q[k], link, point)
        return position, jac @ self.reference.qd[k], rotation

    def step(self, action):
        self._check_can_step()
        a = np.asarray(action, dtype=float)
        if a.shape != (N_JOINTS,) or not np.isfinite(a).all():
            unit = "reference velocities" if self.action_mode == "impedance" else "torque offsets"
            raise ValueError(f"action: expected {N_JOINTS} finite {unit} in [-1, 1], got {action!r}")
        a = np.clip(a, -1.0, 1.0)
        if self.action_mode == "torque":
            self._offset = ACTION_SCALE * a
        else:
            self._qd_des = VELOCITY_SCALE * a
        weights, terms = self.reward_weights, {"force": 0.0, "impulse": 0.0, "effort": 0.0, "tracking": 0.0}
        effort = float(a @ a) / N_JOINTS
        info: dict[str, Any] = {}
        for _ in range(self.steps_per_action):
            k = self._k
            if self._q_des is not None:  # the reference moves at the action's velocity, one control step at a time
                self._q_des = self._q_des + CONTROL_DT * self._qd_des
            info = self._advance()
            force = self.contact.force
            rise = max(0.0, force - self._peak)
            self._peak += rise
            terms["force"] += rise / FORCE_SCALE
            terms["impulse"] += force * CONTROL_DT / FORCE_SCALE
            terms["effort"] += effort * CONTROL_DT
            error = self.reference.q[k + 1] - self.hardware.q
            if not self.contact.present:  # released: the person has withdrawn
                terms["tracking"] += float(np.linalg.norm(error)) * CONTROL_DT
            if force > COLLISION_THRESHOLD:
                self._contact_time += CONTROL_DT
            self._impulse += force * CONTROL_DT
            self._window_k += 1
            if self._window_k > self.window_steps // 2:
                self._late_force = max(self._late_force, force)
            if self._window_k > self.window_steps - int(round(RECOVERY_SECONDS / CONTROL_DT)):
                self._recovery.append(float(np.abs(error).max()))
            if self._window_k >= self.window_steps:
                break
        reward = -sum(getattr(weights, name) * value for name, value in terms.items())
        truncated = self._truncated = self._window_k >= self.window_steps
        info = self._react_info(info, terms)
        if truncated:
            info["reaction"] = self.episode_figures()
            info["is_success"] = self._success(info["reaction"])
        return self._observation_react(), float(reward), False, truncated, info

    def _advance(self) -> dict[str, Any]:
        """One 2 ms control step with the present offset; the trigger's alarm follows it."""
        k = self._k
        self._control_step(k, k * CONTROL_DT)
        self._k = k + 1
        t = self._k * CONTROL_DT
        self._ground_truth(t)
        info = self._info(t)
        if self._detector is None:
            self._alarm = info["in_collision"]
        else:
            self._alarm = bool(self._detector.update(None, info) > self._detector.threshold_)
        return info

    # --- the arm's hooks ---------------------------------------------------------------------------
    def _command(self, k: int) -> np.ndarray:
        if self._q_des is not None:
            return self.impedance_command(self._q_des, self._qd_des)
        return self.tracking_command(k) + self._offset

    def _external_force(self, t: float):
        spec: ContactSpec = self.contact.spec
        q, qd = self.hardware.q, self.hardware.qd
        point, jac, _ = self.dynamics.point_frame(q, spec.link, spec.point)
        n = spec.normal
        jn = jac.T @ n
        link_mass = 1.0 / float(jn @ np.linalg.solve(self._link_model.mass_matrix(q), jn))
        force = self.contact.step(t, float(n @ point), float(n @ (jac @ qd)), link_mass)
        self._contact_force = force * n
        self._contact_geometry = (point, jac)
        if force == 0.0:
            return None, None, -1, None
        return self._contact_force.tolist(), point.tolist(), spec.link, jac

    def _ground_truth(self, t: float) -> None:
        if self.contact is None:  # the warm-up of reset, before a contact is drawn
            super()._ground_truth(t)
            return
        force = self.contact.force
        self._f_ext = force
        self._tau_ext = self._contact_geometry[1].T @ self._contact_force
        self._push_id = 0 if force > 0.0 else -1

    def _force_arrow(self) -> tuple[np.ndarray, np.ndarray, float, tuple[int, int, int]] | None:
        """The contact force, drawn onto the link (before the contact is drawn: the arm's own pushes, none)."""
        if self.contact is None:
            return super()._force_arrow()
        if self.contact.force <= 0.0:
            return None
        return self._contact_geometry[0], self.contact.spec.normal, self.contact.force, CONTACT_COLOUR

    # --- what the agent sees -----------------------------------------------------------------------
    def _observation_react(self) -> np.ndarray:
        since = min(self._k * CONTROL_DT - self.trigger_time, self.reaction_seconds)
        deflection = (np.clip(self._q_des - self._q, -DEFLECTION_BOUND, DEFLECTION_BOUND) if self.action_mode == "impedance"
                      else np.zeros(0))
        return np.concatenate([self._observation(), deflection.astype(np.float32),
                               np.array([float(self._alarm), since], np.float32)])

    def _react_info(self, info: dict[str, Any], terms: dict[str, float]) -> dict[str, Any]:
        contact = self.contact
        return {**info, "contact_force": contact.force, "contact_point": self._contact_geometry[0],
                "contact_normal": contact.spec.normal.copy(), "in_contact": contact.force > 0.0,
                "contact_present": contact.present, "alarm": self._alarm,
                "time_since_trigger": self._k * CONTROL_DT - self.trigger_time, "triggered": self.triggered,
                "trigger_time": self.trigger_time, "reward_terms": dict(terms)}

    def episode_figures(self) -> dict[str, float]:
        """The reaction window's figures so far: what ``gmmcd evaluate-reaction`` tabulates."""
        spec = self.contact.spec
        return {"peak_force_n": self._peak, "impulse_ns": self._impulse, "contact_s": self._contact_time,
                "recovery_error_rad": float(np.mean(self._recovery)) if self._recovery else math.nan,
                "late_peak_force_n": self._late_force, "force_at_trigger_n": self._force_at_trigger,
                "trigger_delay_s": self.trigger_time - spec.onset, "triggered": self.triggered,
                "withdrawn": not self.contact.present, "link": spec.link + 1}

    def _success(self, figures: dict[str, float]) -> bool:
        relieved = figures["late_peak_force_n"] <= self.relief_force
        recovered = not figures["withdrawn"] or figures["recovery_error_rad"] <= self.recovery_tolerance
        return bool(relieved and recovered)
