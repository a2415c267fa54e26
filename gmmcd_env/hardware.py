"""The as-built arm between the controller's torque command and the sensors' readings.

One control step (2 ms) holds the torque command: the current loop turns it into joint torque, the
cable pulls and drags, the friction model sets each joint's friction level, the plant integrates
``substeps`` physics steps, and the encoders and velocity filter take their sample.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from gmmcd_env.actuator import ActuatorConfig, Actuators
from gmmcd_env.arm import urdf_xml
from gmmcd_env.as_built import DATASHEET_TORQUE_CONSTANT, AsBuiltArm
from gmmcd_env.fidelity import Fidelity
from gmmcd_env.friction import JointFriction
from gmmcd_env.plant import Plant
from gmmcd_env.sensing import Encoder, SensingConfig, VelocityEstimator
from gmmcd_env.validation import check_int


class Hardware:
    """Simulated physical arm: actuators, friction, cable, rigid bodies and sensors of one unit."""

    def __init__(self, arm: AsBuiltArm, fidelity: Fidelity, control_dt: float = 0.002, substeps: int = 4,
                 sensing: SensingConfig = SensingConfig()):
        self.arm, self.fidelity = arm, fidelity
        self.control_dt, self.substeps = float(control_dt), check_int("physics_substeps", substeps, minimum=1)
        links = arm.plant_links(model_error=fidelity.model_error, cable=fidelity.cable)
        with tempfile.TemporaryDirectory(prefix="gmmcd_") as tmp:
            path = Path(tmp) / "as_built.urdf"
            path.write_text(urdf_xml(links, name="lowcost_arm_as_built"))
            self.plant = Plant(path, self.control_dt, self.substeps)
        self.n = n = self.plant.n
        self.physics_dt = self.plant.physics_dt
        kt = arm.torque_constant if fidelity.torque_constant_error else np.full(n, DATASHEET_TORQUE_CONSTANT)
        self.actuators = Actuators(kt, self.control_dt,
                                   ActuatorConfig(saturation=fidelity.saturation, current_loop=fidelity.current_loop))
        self.friction = JointFriction(arm.friction, self.control_dt) if fidelity.friction else None
        self.cable = arm.cable if fidelity.cable else None
        self.encoder = Encoder(list(arm.backlash) if fidelity.backlash else None,
                               sensing.resolution if fidelity.quantization else 0.0, sensing.backlash_switch_torque)
        self.velocity = (VelocityEstimator(n, self.control_dt, sensing.filter_cutoff_hz, sensing.filter_order)
                         if fidelity.velocity_estimation else None)
        self.q = self.qd = np.zeros(n)  # true link-side state, as arrays (never written in place)
        self._q, self._qd = [0.0] * n, [0.0] * n
        self.drive_torque = [0.0] * n  # what the actuators delivered over the last step

    def reset(self, q: np.ndarray, tau_hold: np.ndarray) -> None:
        """At rest at ``q``, actuators already delivering ``tau_hold``, friction memory at rest."""
        self.plant.reset(q)
        self._q, self._qd = [float(x) for x in q], [0.0] * self.n
        self.q, self.qd = np.array(self._q), np.zeros(self.n)
        self.actuators.reset([float(t) for t in tau_hold])
        self.drive_torque = self.actuators.torque()
        if self.friction is not None:
            self.friction.reset()
        self.encoder.reset(self.drive_torque)
        if self.velocity is not None:
            self.velocity.reset(self.encoder.read(self._q, self.drive_torque))

    def step(self, tau_cmd: np.ndarray, force: list[float] | None = None, point: list[float] | None = None,
             link: int = -1) -> None:
        """Hold ``tau_cmd`` for one control step, with an optional world ``force`` at world ``point``."""
        self.drive_torque = torque = self.actuators.step(tau_cmd.tolist())
        levels = None
        if self.friction is not None:
            levels, viscous = self.friction.step(self._qd)
            if self.cable is not None:
                torque = [a + b + c for a, b, c in zip(torque, viscous, self.cable.torque(self.q, self.qd).tolist())]
            else:
                torque = [a + b for a, b in zip(torque, viscous)]
        elif self.cable is not None:
            torque = [a + b for a, b in zip(torque, self.cable.torque(self.q, self.qd).tolist())]
        self._q, self._qd = self.plant.step(torque, levels, force, point, link)
        self.q, self.qd = np.array(self._q), np.array(self._qd)

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured joint angles and estimated velocities after the last step."""
        q = self.encoder.read(self._q, self.drive_torque)
        qd = self.velocity.update(q) if self.velocity is not None else self._qd
        return np.array(q), np.array(qd)

    def close(self) -> None:
        self.plant.close()
