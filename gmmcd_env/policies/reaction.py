"""Reaction baselines of the collision-handling literature, as policies of the ``react`` task.

Each baseline is a reference motion for the arm while it reacts, (``q_des``, ``qd_des``), which it
turns into the env's action: with ``action="impedance"`` the reference velocity that brings the env's
own reaction reference onto it by the end of the agent step; with ``action="torque"`` the offset that
makes the command the controller's law on it. So every baseline acts through either action, at the
agent's rate, reading what the arm's own controller has (its model, gains, reference and residual): the
comparison with a trained agent is like for like. The strategies (De Luca, Albu-Schaeffer, Haddadin and
Hirzinger, "Collision detection and safe reaction with the DLR-III lightweight manipulator arm", IROS
2006; Haddadin, Albu-Schaeffer, De Luca and Hirzinger, "Collision detection and reaction: a contribution
to safe physical human-robot interaction", IROS 2008; Haddadin, De Luca and Albu-Schaeffer, "Robot
collisions: a survey on detection, isolation, and identification", IEEE T-RO 33, 2017):

- ``ignore``: keep tracking (strategy 0);
- ``stop``: hold the pose the trigger found (a stop of category 1/2, by control rather than brakes);
  through ``action="impedance"`` it is the zero action;
- ``float``: gravity compensation only, so the arm gives way to the contact ("torque control with gravity
  compensation"), damped and tied to the trigger's pose by a soft spring so that it does not drift away
  on its momentum and its inaccurate gravity model (damping injection; ours: 5 % of the hold's
  stiffness, 30 % of its damping);
- ``reflex``: tau = g(q) + K_R r, driving the arm along the residual, which estimates the external
  torque, away from the contact ("reflex torque reaction");
- ``admittance``: the reference yields along the estimated external torque, qd_des = r / D through a
  dead band, with the controller's gravity compensation holding the rest (admittance control: the
  virtual damping D of Hogan, "Impedance control: an approach to manipulation", J. Dyn. Syst. Meas.
  Control 107, 1985; the admittance-mode reaction of the survey above);
- ``retract``: move back along the path it came by, at the speed it came ("retraction").

Each reacts from the trigger until the contact is over, that is until the residual (the external-torque
estimate) has stayed below ``CONTACT_OVER_LEVEL`` on every joint for ``CONTACT_OVER_SECONDS``, then returns
to the moving reference along a minimum-jerk blend (Flash and Hogan, "The coordination of arm movements",
J. Neurosci. 5, 1985). Returning or tracking, it reacts again when the trigger alarms while the estimate is
above the level: the trigger alone alarms now and then on an arm out of contact, the level keeps those from
starting a reaction.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gmmcd_env.core.constants import CONTROL_DT, N_JOINTS
from gmmcd_env.envs.react import ACTION_SCALE, VELOCITY_SCALE, ReactionEnv

REFLEX_GAIN = 1.0  # K_R: the reflex's torque per unit residual (De Luca et al. 2006 leave it a design choice)
# The contact is over when no joint's external-torque estimate has exceeded CONTACT_OVER_LEVEL for
# CONTACT_OVER_SECONDS. Out of contact the estimate stays below 0.3-0.7 Nm by joint, tracking or held still
# (its maximum over 57 s tracking and 24 s held, benchmarks/reaction_noise.py): 0.8 Nm is above every joint's.
# 0.2 s: a simple reaction time (Welford, "Reaction Times", 1980), how long a person takes to let go or pull away.
CONTACT_OVER_LEVEL = 0.8  # Nm
CONTACT_OVER_SECONDS = 0.2  # s
# The external-torque estimate the rules read: the residual low-passed at the -lp detectors' 50 ms, so that the
# encoder's quantisation noise in the residual (spikes of 1-2 Nm on joints 1 and 2) neither ends nor drives a
# reaction.
ESTIMATE_TIME_CONSTANT = 0.05  # s
# The return to the moving reference: a minimum-jerk blend whose peak speed relative to the reference is
# RETURN_SPEED, no faster than the test motion's own joint speeds (at most 50 deg/s = 0.87 rad/s; a return into a
# person still there should hit no harder than the motion would), and that takes at least RETURN_MIN_SECONDS (ours).
RETURN_SPEED = 1.0  # rad/s
RETURN_MIN_SECONDS = 0.2  # s
# Nm s/rad (ours: on the hand scenario's tuning seeds 2000-2047, 0.3-2 give the same success, 1 the lowest peak force)
ADMITTANCE_DAMPING = 1.0
FLOAT_STIFFNESS, FLOAT_DAMPING = 0.05, 0.3  # float's spring and damping, as shares of the hold's (ours)


class ReactionPolicy:
    """A baseline bound to one react env; ``predict`` follows stable-baselines3's signature.

    Its phases: ``react`` (from the trigger until the contact is over), ``return`` (a minimum-jerk blend
    from where the reaction left the arm to the moving reference, at a peak speed of ``return_speed``), ``track`` (the
    tracking controller's reference). ``reactions`` counts how often it reacted in the episode.
    """

    name = "ignore"

    def __init__(self, env, level: float = CONTACT_OVER_LEVEL, over_seconds: float = CONTACT_OVER_SECONDS,
                 return_speed: float = RETURN_SPEED, time_constant: float = ESTIMATE_TIME_CONSTANT):
        self.env: ReactionEnv = env.unwrapped
        if not isinstance(self.env, ReactionEnv):
            raise ValueError(f"{type(self).__name__}: expected a react-task env, got {type(self.env).__name__}")
        self.level, self.over_seconds, self.return_speed = float(level), float(over_seconds), float(return_speed)
        self.time_constant = float(time_constant)
        self._phase = "track"  # until predict sees its first episode
        self.reactions = 0
        self.estimate = np.zeros(N_JOINTS)  # the external-torque estimate: the residual, low-passed
        self.requested_reference: tuple[np.ndarray, np.ndarray] | None = None  # (q_des, qd_des) of the last action

    @property
    def phase(self) -> str:
        """``react``, ``return`` or ``track``: what the last action did."""
        return self._phase

    # --- the phases -----------------------------------------------------------------------------
    def _start_reaction(self) -> None:
        env = self.env
        self._phase, self.reactions = "react", self.reactions + 1
        self._anchor_step = env.step_index
        self._anchor_q = env.measured_state()[0].copy()
        self._quiet_since = None

    def _contact_over(self) -> bool:
        """Whether every joint's external-torque estimate has stayed below the level for ``over_seconds``."""
        env = self.env
        if np.abs(self.estimate).max() >= self.level:
            self._quiet_since = None
            return False
        if self._quiet_since is None:
            self._quiet_since = env.step_index
        return (env.step_index - self._quiet_since) * CONTROL_DT >= self.over_seconds

    def _update_estimate(self, new_episode: bool) -> None:
        """Low-pass the residual once per agent step (from its present value at an episode's start)."""
        residual = self.env.residual
        if new_episode:
            self.estimate = residual.copy()
        else:
            a = np.exp(-self.env.steps_per_action * CONTROL_DT / self.time_constant)
            self.estimate = a * self.estimate + (1.0 - a) * residual

    def _update_phase(self, observation: np.ndarray) -> None:
        env = self.env
        if float(observation[-1]) <= 0.0:  # the time since the trigger: a new episode
            self.reactions = 0
            self._start_reaction()
        elif self._phase == "react":
            if self._contact_over():
                self._phase, self._return_start = "return", env.step_index
                self._return_q = self._present_q()
                gap = float(np.abs(env.reference.q[env.step_index] - self._return_q).max())
                # a minimum-jerk blend over T peaks at 1.875 gap / T
                self._return_seconds = max(RETURN_MIN_SECONDS, 1.875 * gap / self.return_speed)
        elif float(observation[-2]) > 0.5 and np.abs(self.estimate).max() >= self.level:
            self._start_reaction()  # returning or tracking, alarmed again, and the estimate says it is no false alarm
        elif self._phase == "return" and (env.step_index - self._return_start) * CONTROL_DT >= self._return_seconds:
            self._phase = "track"

    def _present_q(self) -> np.ndarray:
        """Where the reference stands now: the env's reaction reference (impedance), else the measured pose."""
        reference = self.env.reaction_reference
        return (reference[0] if reference is not None else self.env.measured_state()[0]).copy()

    # --- what it commands -----------------------------------------------------------------------
    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        self._update_estimate(float(observation[-1]) <= 0.0)
        self._update_phase(observation)
        if self._phase == "react":
            q_des, qd_des = self.reaction_reference(self.env)
        elif self._phase == "return":
            q_des, qd_des = self._return_reference()
        else:
            q_des, qd_des = self._tracking_reference()
        self.requested_reference = (q_des, qd_des)
        return self._action(q_des, qd_des), state

    def reaction_reference(self, env: ReactionEnv) -> tuple[np.ndarray, np.ndarray]:
        """The reference (``q_des``, ``qd_des``) the strategy follows while it reacts."""
        return self._tracking_reference()

    def _tracking_reference(self) -> tuple[np.ndarray, np.ndarray]:
        k, reference = self.env.step_index, self.env.reference
        return reference.q[k], reference.qd[k]

    def _return_reference(self) -> tuple[np.ndarray, np.ndarray]:
        """A minimum-jerk blend from where the reaction left the reference to the moving reference."""
        k, reference = self.env.step_index, self.env.reference
        x = min((k - self._return_start) * CONTROL_DT / self._return_seconds, 1.0)
        s = x**3 * (10 - 15 * x + 6 * x**2)
        s_rate = 30 * x**2 * (1 - x) ** 2 / self._return_seconds
        return (self._return_q + s * (reference.q[k] - self._return_q),
                s_rate * (reference.q[k] - self._return_q) + s * reference.qd[k])

    def _action(self, q_des: np.ndarray, qd_des: np.ndarray) -> np.ndarray:
        """The env's action that follows (``q_des``, ``qd_des``): the reference velocity bringing the env's
        reaction reference onto ``q_des`` within this agent step (impedance), or the torque offset making the
        command the controller's law on it (torque)."""
        env = self.env
        if env.action_mode == "impedance":
            held = env.steps_per_action * CONTROL_DT
            velocity = qd_des + (q_des - env.reaction_reference[0]) / held
            return np.clip(velocity / VELOCITY_SCALE, -1.0, 1.0).astype(np.float32)
        offset = env.impedance_command(q_des, qd_des) - env.tracking_command()
        return np.clip(offset / ACTION_SCALE, -1.0, 1.0).astype(np.float32)


class Ignore(ReactionPolicy):
    name = "ignore"

    def _update_phase(self, observation: np.ndarray) -> None:
        self._phase = "track"  # never reacts


class Stop(ReactionPolicy):
    name = "stop"

    def reaction_reference(self, env: ReactionEnv) -> tuple[np.ndarray, np.ndarray]:
        return self._anchor_q, np.zeros(N_JOINTS)


class Float(ReactionPolicy):
    """Gravity compensation, damped and tied softly to the trigger's pose: with the controller's law
    tau = M (Kp (q_des - q) + Kd (qd_des - qd)) + C qd + g, q_des = q + s (anchor - q) and qd_des = (1 - d) qd
    leave g, a spring of s Kp M towards the anchor and a damping of d Kd M."""

    name = "float"

    def __init__(self, env, stiffness: float = FLOAT_STIFFNESS, damping: float = FLOAT_DAMPING, **phases: float):
        super().__init__(env, **phases)
        self.stiffness, self.damping = float(stiffness), float(damping)

    def reaction_reference(self, env: ReactionEnv) -> tuple[np.ndarray, np.ndarray]:
        q, qd = env.measured_state()
        return q + self.stiffness * (self._anchor_q - q), (1.0 - self.damping) * qd


class Reflex(ReactionPolicy):
    """tau = g + K_R r: with the controller's law, qd_des = qd and q_des = q + (Kp M)^-1 (K_R r - C qd)."""

    name = "reflex"

    def __init__(self, env, gain: float = REFLEX_GAIN, **phases: float):
        super().__init__(env, **phases)
        self.gain = float(gain)

    def reaction_reference(self, env: ReactionEnv) -> tuple[np.ndarray, np.ndarray]:
        q, qd = env.measured_state()
        mass, coriolis, _ = env.model_terms()
        push = np.linalg.solve(mass, self.gain * env.residual - coriolis @ qd) / env.controller.gains.kp
        return q + push, qd


class Admittance(ReactionPolicy):
    """The arm keeps to its moving reference but yields along the external-torque estimate (the low-passed residual)
    beyond a dead band of ``dead_band`` Nm: q_des = q_ref + delta, with delta' = (r_f - band) / D per joint (the
    band's sign with r_f), held by the controller's law, which compensates gravity. Once the contact is over, the
    return removes delta."""

    name = "admittance"

    def __init__(self, env, damping: float = ADMITTANCE_DAMPING, dead_band: float = CONTACT_OVER_LEVEL, **phases: float):
        super().__init__(env, **phases)
        self.damping, self.dead_band = float(damping), float(dead_band)

    def _start_reaction(self) -> None:
        super()._start_reaction()
        # the yield starts from where the reaction's reference stands (the trigger's pose, or a return under way)
        self._yield = self._present_q() - self.env.reference.q[self.env.step_index]

    def reaction_reference(self, env: ReactionEnv) -> tuple[np.ndarray, np.ndarray]:
        held = env.steps_per_action * CONTROL_DT
        r = self.estimate
        velocity = np.sign(r) * np.maximum(np.abs(r) - self.dead_band, 0.0) / self.damping
        k, reference = env.step_index, env.reference
        now = reference.q[k] + self._yield  # the reference now, its yield growing at the velocity through the step
        self._yield = self._yield + velocity * held
        return now, reference.qd[k] + velocity


class Retract(ReactionPolicy):
    name = "retract"

    def reaction_reference(self, env: ReactionEnv) -> tuple[np.ndarray, np.ndarray]:
        reference = env.reference
        back = max(2 * self._anchor_step - env.step_index, 0)  # as far back along the path as time has passed
        return reference.q[back], -reference.qd[back]


BASELINES: dict[str, type[ReactionPolicy]] = {
    cls.name: cls for cls in (Ignore, Stop, Float, Reflex, Admittance, Retract)}
