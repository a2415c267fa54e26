"""The as-built arm: how one physical unit differs from its CAD model, drawn from ``arm_seed``.

Spreads at ``model_error_scale = 1`` (every spread is multiplied by the scale; at 0 the arm is its
CAD model with nominal actuators and no cable):

- link masses: the arm as built weighs 3.2 kg with its cable while Table I sums to 3.43 kg, so link
  masses are scaled by (3.2 - cable) / 3.43 on average, with a further 5 % unit-to-unit spread;
- centres of mass: 1 cm per axis; principal inertias: 10 % each, principal axes tilted by up to
  about 5 deg (the CAD model omits screws, nuts and motor detail and assumes uniform density);
- cable: 0.08-0.16 kg split between the upper arm and the forearm, 3 cm outside them; joint
  stiffness 0.02-0.15 Nm/rad with neighbour coupling, drag 0.005-0.03 Nm s/rad;
- actuators: torque constant 5 % around the datasheet's 0.94 Nm/A; static and Coulomb friction 20 %,
  viscous 30 %, Stribeck velocity and frictional-memory time a factor exp(0.3 N(0,1)) each, a
  direction offset of 10 % between positive and negative rotation; gearbox backlash 0.1 deg with
  20 % spread; reflected rotor inertia 5 % around the datasheet's (an assumption: no datasheet states a
  tolerance for it; the torque constant's spread).

``model_error_scale`` is at most 2 (``MAX_MODEL_ERROR_SCALE``): wider spreads draw arms that are not
physical (friction direction offsets past 100 %, so negative friction levels) and, for the slender
links whose principal moments nearly meet the triangle inequality, inertias that cannot be drawn.

``friction_scale`` multiplies every actuator's static, Coulomb and viscous friction (1.0: levels around
the paper's bench values; worn gears have more). ``payload`` is a point mass carried at the forearm's tip
(the end-effector point): a load the arm picks up after its detectors were fitted, so it is in the plant
only, never in the controller's or observer's nominal model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.spatial.transform import Rotation

from gmmcd_env.core.constants import N_JOINTS
from gmmcd_env.core.stribeck import NOMINAL_FRICTION
from gmmcd_env.core.validation import check_int, check_number
from gmmcd_env.sim.arm import CAD_LINKS, EE_POINT, FOREARM_LENGTH, UPPER_ARM_LENGTH, LinkInertial
from gmmcd_env.sim.cable import CableParams
from gmmcd_env.sim.friction import NOMINAL_MEMORY_TIME, JointFrictionParams

DATASHEET_TORQUE_CONSTANT = 0.94  # Nm/A
NOMINAL_BACKLASH = math.radians(0.1)
AS_BUILT_TOTAL_MASS = 3.2  # kg, weighed, cable included
CAD_TOTAL_MASS = sum(link.mass for link in CAD_LINKS)
MAX_MODEL_ERROR_SCALE = 2.0  # see the module's docstring


@dataclass(frozen=True)
class AsBuiltArm:
    """Everything that makes one physical arm differ from the CAD model and the datasheets."""

    links: tuple[LinkInertial, ...]  # without the cable
    cable_masses: tuple[tuple[int, float, np.ndarray], ...]  # (link index, kg, point in link frame)
    friction: tuple[JointFrictionParams, ...]
    torque_constant: np.ndarray  # Nm/A, true
    backlash: np.ndarray  # rad, total play at the joint
    cable: CableParams
    arm_seed: int | None = None
    model_error_scale: float = 0.0
    rotor_inertia_factor: np.ndarray = field(default_factory=lambda: np.ones(N_JOINTS))  # as built / datasheet
    friction_scale: float = 1.0
    payload: float = 0.0  # kg carried at the forearm's tip (EE_POINT), which no model of the arm knows of

    def plant_links(self, model_error: bool = True, cable: bool = True) -> tuple[LinkInertial, ...]:
        """Link inertials the plant simulates: as built or CAD, with or without the cable's mass, with the payload."""
        links = list(self.links if model_error else CAD_LINKS)
        if cable:
            for index, mass, point in self.cable_masses:
                links[index] = add_point_mass(links[index], mass, point)
        links[-1] = add_point_mass(links[-1], self.payload, EE_POINT)
        return tuple(links)

    @property
    def total_mass(self) -> float:
        """Mass of the links, the cable and the payload (kg)."""
        return float(sum(link.mass for link in self.plant_links()))


def cad_arm() -> AsBuiltArm:
    """The arm exactly as designed: CAD inertials, nominal actuators, no cable."""
    return AsBuiltArm(
        links=CAD_LINKS,
        cable_masses=(),
        friction=tuple(JointFrictionParams.from_stribeck(NOMINAL_FRICTION) for _ in range(N_JOINTS)),
        torque_constant=np.full(N_JOINTS, DATASHEET_TORQUE_CONSTANT),
        backlash=np.full(N_JOINTS, NOMINAL_BACKLASH),
        cable=CableParams.none(N_JOINTS),
    )


def add_point_mass(link: LinkInertial, mass: float, point: np.ndarray) -> LinkInertial:
    """The link with a point mass attached at ``point`` (link frame), by the parallel-axis theorem."""
    if mass == 0.0:
        return link
    total = link.mass + mass
    com = (link.mass * link.com + mass * point) / total

    def shifted(m: float, c: np.ndarray) -> np.ndarray:
        d = c - com
        return m * (d @ d * np.eye(3) - np.outer(d, d))

    inertia = link.inertia + shifted(link.mass, link.com) + shifted(mass, point)
    return LinkInertial(total, com, inertia)


def _perturb_inertia(inertia: np.ndarray, mass_ratio: float, scale: float, rng: np.random.Generator) -> np.ndarray:
    """Scale principal moments and tilt principal axes, keeping a physically valid tensor."""
    if scale == 0.0:  # no spread: keep the tensor bit for bit (re-composing it would add round-off)
        return inertia * mass_ratio
    moments, axes = np.linalg.eigh(inertia)
    tilt = Rotation.from_rotvec(scale * math.radians(3.0) * rng.standard_normal(3)).as_matrix()
    for _ in range(100):
        new = moments * mass_ratio * np.exp(scale * 0.10 * rng.standard_normal(3))
        if np.all(new > 0) and all(new[i] + new[(i + 1) % 3] >= new[(i + 2) % 3] for i in range(3)):
            break
    else:  # rare below the maximum scale: 3 arms in 500 at scale 2, none at 1
        raise RuntimeError(f"no valid inertia tensor in 100 draws at model_error_scale={scale}: "
                           "use another arm_seed or a smaller model_error_scale")
    rot = tilt @ axes
    return rot @ np.diag(new) @ rot.T


def sample_as_built(arm_seed: int, model_error_scale: float = 1.0, friction_scale: float = 1.0) -> AsBuiltArm:
    """Draw the as-built arm number ``arm_seed``; ``model_error_scale`` multiplies every spread,
    ``friction_scale`` every friction level."""
    arm_seed = check_int("arm_seed", arm_seed)
    s = check_number("model_error_scale", model_error_scale, minimum=0.0)
    if s > MAX_MODEL_ERROR_SCALE:
        raise ValueError(f"model_error_scale: expected at most {MAX_MODEL_ERROR_SCALE} (twice the default spread; "
                         f"wider spreads give unphysical arms), got {model_error_scale!r}")
    friction_scale = check_number("friction_scale", friction_scale, minimum=0.0, strict=True)
    rng = np.random.default_rng([int(arm_seed), 0x6A4D])
    n = N_JOINTS

    cable_mass = s * rng.uniform(0.08, 0.16)
    mean_ratio = (AS_BUILT_TOTAL_MASS - 0.12) / CAD_TOTAL_MASS  # 0.12 kg: the mean cable mass
    links = []
    for cad in CAD_LINKS:
        ratio = 1.0 + s * (mean_ratio - 1.0 + 0.05 * rng.standard_normal())
        com = cad.com + s * 0.01 * rng.standard_normal(3)
        links.append(LinkInertial(cad.mass * ratio, com, _perturb_inertia(cad.inertia, ratio, s, rng)))
    # The cable hangs 3 cm outside the upper arm (link 3, mid-length) and the forearm (link 4, 40 %).
    cable_masses = (
        (2, 0.6 * cable_mass, np.array([0.03, 0.0, -UPPER_ARM_LENGTH / 2])),
        (3, 0.4 * cable_mass, np.array([0.0, -0.4 * FOREARM_LENGTH, 0.03])),
    )

    friction = []
    for _ in range(n):
        offset = s * 0.10 * rng.standard_normal()
        coulomb = NOMINAL_FRICTION.coulomb * max(0.2, 1 + s * 0.2 * rng.standard_normal())
        static = max(coulomb, NOMINAL_FRICTION.static * max(0.2, 1 + s * 0.2 * rng.standard_normal()))
        friction.append(JointFrictionParams(
            static_pos=static * (1 + offset), static_neg=static * (1 - offset),
            coulomb_pos=coulomb * (1 + offset), coulomb_neg=coulomb * (1 - offset),
            viscous=NOMINAL_FRICTION.viscous * max(0.0, 1 + s * 0.3 * rng.standard_normal()),
            stribeck_velocity=NOMINAL_FRICTION.stribeck_velocity * math.exp(s * 0.3 * rng.standard_normal()),
            memory_time=NOMINAL_MEMORY_TIME * math.exp(s * 0.3 * rng.standard_normal()),
        ))

    torque_constant = DATASHEET_TORQUE_CONSTANT * (1 + s * 0.05 * rng.standard_normal(n))
    backlash = NOMINAL_BACKLASH * np.clip(1 + s * 0.2 * rng.standard_normal(n), 0.2, None)

    diag = s * rng.uniform(0.02, 0.15, n)
    coupling = np.zeros((n, n))
    for i in range(1, n):  # the cable crosses joints i and i+1 together: a bending term in q_i - q_{i+1}
        c = s * rng.uniform(0.0, 0.03)
        coupling[i - 1 : i + 1, i - 1 : i + 1] += c * np.array([[1.0, -1.0], [-1.0, 1.0]])
    stiffness = np.diag(diag) + coupling
    damping = np.diag(s * rng.uniform(0.005, 0.03, n))
    rest = np.radians(rng.uniform(-30, 30, n)) + np.radians([0.0, 90.0, 0.0, 0.0])
    cable = CableParams(stiffness, damping, rest)
    rotor_inertia_factor = 1 + s * 0.05 * rng.standard_normal(n)  # drawn last: earlier draws are those of v0
    if friction_scale != 1.0:
        friction = [replace(p, static_pos=p.static_pos * friction_scale, static_neg=p.static_neg * friction_scale,
                            coulomb_pos=p.coulomb_pos * friction_scale, coulomb_neg=p.coulomb_neg * friction_scale,
                            viscous=p.viscous * friction_scale) for p in friction]

    return AsBuiltArm(tuple(links), cable_masses, tuple(friction), torque_constant, backlash, cable, int(arm_seed), s,
                      rotor_inertia_factor, float(friction_scale))
