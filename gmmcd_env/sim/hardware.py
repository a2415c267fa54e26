"""The as-built arm between the controller's torque command and the sensors' readings.

One control step (2 ms) holds the torque command: the current loop turns it into motor torque, the
drive trains pass it through their gears (v1; without the drive train the motor torque reaches the
joint directly and friction acts there), the cable pulls and drags, the plant integrates
``substeps`` physics steps, and the encoders and velocity filter take their sample.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from gmmcd_env.core.validation import check_int
from gmmcd_env.sim.actuator import CURRENT_LOOP_HZ, ActuatorConfig, Actuators
from gmmcd_env.sim.arm import urdf_xml
from gmmcd_env.sim.as_built import DATASHEET_TORQUE_CONSTANT, NOMINAL_BACKLASH, AsBuiltArm
from gmmcd_env.sim.drive import DriveConfig, TwoMassDrive
from gmmcd_env.sim.dynamics import ArmDynamics
from gmmcd_env.sim.fidelity import Fidelity
from gmmcd_env.sim.friction import JointFriction
from gmmcd_env.sim.plant import Plant
from gmmcd_env.sim.sensing import Encoder, SensingConfig, VelocityEstimator


class Hardware:
    """Simulated physical arm: actuators, drive trains, friction, cable, rigid bodies and sensors of one unit."""

    def __init__(self, arm: AsBuiltArm, fidelity: Fidelity, control_dt: float = 0.002, substeps: int = 4,
                 sensing: SensingConfig = SensingConfig(), drive: DriveConfig = DriveConfig(),
                 current_loop_hz: float = CURRENT_LOOP_HZ):
        self.arm, self.fidelity = arm, fidelity
        self.control_dt, self.substeps = float(control_dt), check_int("physics_substeps", substeps, minimum=1)
        urdf = urdf_xml(arm.plant_links(model_error=fidelity.model_error, cable=fidelity.cable),
                        name="lowcost_arm_as_built")
        with tempfile.TemporaryDirectory(prefix="gmmcd_") as tmp:
            path = Path(tmp) / "as_built.urdf"
            path.write_text(urdf)
            self.plant = Plant(path, self.control_dt, self.substeps)
        self.n = n = self.plant.n
        self.physics_dt = self.plant.physics_dt
        kt = arm.torque_constant if fidelity.torque_constant_error else np.full(n, DATASHEET_TORQUE_CONSTANT)
        self.actuators = Actuators(kt, self.control_dt,
                                   ActuatorConfig(bandwidth_hz=current_loop_hz, saturation=fidelity.saturation,
                                                  current_loop=fidelity.current_loop))
        friction = JointFriction(arm.friction, self.control_dt) if fidelity.friction else None
        self.cable = arm.cable if fidelity.cable else None
        resolution = sensing.resolution if fidelity.quantization else 0.0
        if fidelity.drive_train:
            play = drive.play * arm.backlash / NOMINAL_BACKLASH if fidelity.backlash else np.zeros(n)
            inertia = drive.reflected_inertia * (arm.rotor_inertia_factor if fidelity.model_error else np.ones(n))
            self.drive = TwoMassDrive(drive, inertia, play, ArmDynamics(urdf).model, friction,
                                      self.control_dt)
            self.friction = None  # the drive carries it, on the rotor
            self.encoder = Encoder(None, resolution)  # on the rotor, whose angle the drive simulates
        else:
            self.drive = None
            self.friction = friction
            # v0: the play only moves the encoder between flanks (drive.play / nominal is exactly 1 by default)
            play = arm.backlash * (drive.play / NOMINAL_BACKLASH)
            self.encoder = Encoder(list(play) if fidelity.backlash else None, resolution, sensing.backlash_switch_torque)
        self.velocity = (VelocityEstimator(n, self.control_dt, sensing.filter_cutoff_hz, sensing.filter_order)
                         if fidelity.velocity_estimation else None)
        self.q = self.qd = np.zeros(n)  # true link-side state, as arrays (never written in place)
        self._q, self._qd = [0.0] * n, [0.0] * n
        self.drive_torque = np.zeros(n)  # what the actuators delivered over the last step
        self.q_motor = np.zeros(n)  # motor angle over the ratio (rad at the joint), as the encoder sees it

    def reset(self, q: np.ndarray, tau_hold: np.ndarray) -> None:
        """At rest at ``q``, actuators already delivering ``tau_hold``, friction memory at rest."""
        self.plant.reset(q)
        self._q, self._qd = [float(x) for x in q], [0.0] * self.n
        self.q, self.qd = np.array(self._q), np.zeros(self.n)
        self.actuators.reset(tau_hold)
        self.drive_torque = self.actuators.torque()
        if self.friction is not None:
            self.friction.reset()
        if self.drive is not None:
            self.drive.reset(self.drive_torque)
        self.encoder.reset(self.drive_torque)
        if self.velocity is not None:
            self.velocity.reset(self.encoder.read(self._motor_angle(), self.drive_torque))

    def step(self, tau_cmd: np.ndarray, force: list[float] | None = None, point: list[float] | None = None,
             link: int = -1, jacobian: np.ndarray | None = None) -> None:
        """Hold ``tau_cmd`` for one control step, with an optional world ``force`` at world ``point`` on
        ``link``, whose translation Jacobian is ``jacobian`` (the drive's model of the links needs J^T F)."""
        self.drive_torque = torque = self.actuators.step(tau_cmd)
        levels = None
        if self.drive is not None:
            other = self.cable.torque(self.q, self.qd) if self.cable is not None else np.zeros(self.n)
            links = other if force is None else other + jacobian.T @ np.asarray(force)
            torque = (self.drive.step(torque, self.q, self.qd, links) + other).tolist()
        elif self.friction is not None:
            levels, viscous = self.friction.step(self._qd)
            if self.cable is not None:
                torque = [a + b + c for a, b, c in zip(torque, viscous, self.cable.torque(self.q, self.qd).tolist())]
            else:
                torque = [a + b for a, b in zip(torque, viscous)]
        elif self.cable is not None:
            torque = [a + b for a, b in zip(torque, self.cable.torque(self.q, self.qd).tolist())]
        self._q, self._qd = self.plant.step(torque, levels, force, point, link)
        self.q, self.qd = np.array(self._q), np.array(self._qd)

    def _motor_angle(self) -> np.ndarray:
        """The rotors' angles over the ratio (rad at the joint): simulated by the drive, else the link angle."""
        if self.drive is None:
            return self.q
        return self.q + self.drive.phi

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured joint angles and estimated velocities after the last step."""
        q = self.encoder.read(self._motor_angle(), self.drive_torque)  # fresh arrays, never written in place
        self.q_motor = self.encoder.motor_angle
        if self.velocity is not None:
            qd = self.velocity.update(q)
        else:  # an exact velocity sensor on the motor
            qd = self.qd.copy() if self.drive is None else self.qd + self.drive.phid
        return q, qd

    def close(self) -> None:
        self.plant.close()
