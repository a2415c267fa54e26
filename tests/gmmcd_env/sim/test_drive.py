"""gmmcd_env.sim.drive: the two-mass drive train against physics, each check with the mutation that breaks it."""

import math

import gymnasium as gym
import numpy as np
import pinocchio as pin
import pytest

import gmmcd_env
import gmmcd_env.sim.drive
from gmmcd_env import DriveConfig, Fidelity
from gmmcd_env.core.constants import CONTROL_DT as DT
from gmmcd_env.data.dataset import record
from gmmcd_env.sim.arm import urdf_xml
from gmmcd_env.sim.as_built import sample_as_built
from gmmcd_env.sim.hardware import Hardware

DRIVE_ONLY = Fidelity.ideal().with_(drive_train=True, backlash=True)  # no friction, exact actuators and sensors


HANGING = np.zeros(4)  # the arm hangs down: no gravity torque on any joint


POSE = np.radians([0.0, 90.0, 0.0, 45.0])  # upper arm horizontal: joints 2 and 4 carry gravity


ORIGINAL = gmmcd_env.sim.drive._integrate


def make_hardware(fidelity=DRIVE_ONLY, substeps=4):
    """Hardware of arm 0 and its true rigid-body model (Pinocchio)."""
    hw = Hardware(sample_as_built(0), fidelity, DT, substeps)
    links = hw.arm.plant_links(model_error=fidelity.model_error, cable=fidelity.cable)
    model = pin.buildModelFromXML(urdf_xml(links))
    return hw, model, model.createData()


def patch_integrate(monkeypatch, **changes):
    """Run the drive's integrator with some of its arguments transformed (a mutation)."""
    names = ("phi", "phid", "qd", "a_free", "w", "tau_motor", "memory", "friction", "inertia", "half_play",
             "stiffness", "damping", "duration")

    def mutated(*args):
        values = dict(zip(names, args))
        for name, change in changes.items():
            values[name] = change(values[name])
        return ORIGINAL(*(values[n] for n in names))

    monkeypatch.setattr(gmmcd_env.sim.drive, "_integrate", mutated)


TORQUE = 0.02  # Nm: about the torque of joint 1 in slow free motion


def crossing_error() -> tuple[float, float]:
    """From rest on one flank, joint 1's rotor under a constant torque: the largest departure of its
    deflection from the free-flight parabola b - (tau / 2J) t^2 (as a fraction of the play), and the
    contact time's error against sqrt(2 play J / tau) (as a fraction of it)."""
    hw, model, data = make_hardware()
    gravity = pin.computeGeneralizedGravity(model, data, POSE)
    hw.reset(POSE, np.r_[0.0, gravity[1:]])  # joint 1 transmits nothing: its rotor rests on the + flank
    drive = hw.drive
    b, inertia = drive.half_play[0], drive.inertia[0]
    expected_contact = math.sqrt(2 * (2 * b) * inertia / TORQUE)
    command = np.r_[-TORQUE, gravity[1:]]
    errors, t, previous = [], 0.0, (0.0, b)
    while True:
        hw.step(command)
        t += DT
        phi = drive.phi[0]
        if phi <= -b:  # contact: interpolate the parabola's crossing within this step
            t0, phi0 = previous
            contact = t0 + (phi0 + b) / (phi0 - phi) * DT
            break
        errors.append(abs(phi - (b - 0.5 * TORQUE / inertia * t**2)) / (2 * b))
        previous = (t, phi)
        assert t < 5 * expected_contact, "the rotor never reached the other flank"
    assert abs(hw.q[0] - POSE[0]) < 0.01 * 2 * b  # the link stayed where it was while the rotor crossed
    return max(errors), abs(contact - expected_contact) / expected_contact


def test_rotor_crosses_the_play_in_the_time_its_inertia_dictates():
    """t = sqrt(2 play J / tau): about 19 ms at 0.02 Nm, ten control steps."""
    shape, timing = crossing_error()
    assert shape < 0.015  # observed 0.0076: the inner integrator's first-order error, 1e-5 rad
    assert timing < 0.02  # observed 0.0093


def test_crossing_mutation_is_caught(monkeypatch):
    """A rotor with half its inertia crosses sqrt(2) times faster: both measures fail."""
    patch_integrate(monkeypatch, inertia=lambda j: 0.5 * j)
    shape, timing = crossing_error()
    assert shape > 0.1 and timing > 0.2


def deflection_error() -> float:
    """Released from zero deflection under gravity, joints 2 and 4 settle with the gear deflected by
    g(q) / k beyond the flank: the largest relative error of that deflection (g from the true model at
    the settled pose)."""
    hw, model, data = make_hardware()
    gravity = pin.computeGeneralizedGravity(model, data, POSE)
    hw.reset(POSE, np.zeros(4))  # every gear on its + flank, undeflected
    for _ in range(500):  # 1 s: the gear's ringing decays within tens of ms, the link's sag settles
        hw.step(gravity)
    drive = hw.drive
    settled = pin.computeGeneralizedGravity(model, data, hw.q)
    deflection = drive.phi - drive.half_play
    k = DriveConfig().gear_stiffness
    return max(abs(deflection[j] * k / settled[j] - 1) for j in (1, 3))


def test_engaged_link_follows_the_motor_within_torque_over_stiffness():
    assert deflection_error() < 1e-3  # observed 2e-5


def test_deflection_mutation_is_caught(monkeypatch):
    """A gear twice as stiff as its datasheet deflects half as much."""
    patch_integrate(monkeypatch, stiffness=lambda k: 2 * k)
    assert deflection_error() > 0.4


def swing_energy(seconds: float = 5.0) -> np.ndarray:
    """Total energy (J) of the links, the rotors and the gears' springs above the hanging arm at rest,
    every control step of a swing about it with the motors off (no friction: only the gears' damping
    dissipates)."""
    hw, model, data = make_hardware()
    rest = pin.computePotentialEnergy(model, data, HANGING)
    hw.reset(HANGING + np.radians([10.0, 15.0, 20.0, 25.0]), np.zeros(4))
    drive = hw.drive
    energy = []
    for _ in range(int(round(seconds / DT))):
        hw.step(np.zeros(4))
        q, qd = hw.q, hw.qd
        rotor = qd + drive.phid
        play = drive.half_play
        spring = np.where(drive.phi > play, drive.phi - play, np.where(drive.phi < -play, drive.phi + play, 0.0))
        energy.append(0.5 * qd @ pin.crba(model, data, q) @ qd + pin.computePotentialEnergy(model, data, q)
                      + 0.5 * np.sum(drive.inertia * rotor**2) + 0.5 * np.sum(drive.stiffness * spring**2) - rest)
    return np.array(energy)


def test_free_swing_does_not_gain_energy():
    """The energy never rises above its start, and the gears' light damping takes only a few percent."""
    energy = swing_energy()
    assert np.max(energy - energy[0]) < 1e-6  # observed 0 (J)
    assert 0 < energy[0] - energy[-1] < 0.05 * energy[0]  # observed 1.7 % in 5 s


def test_energy_mutation_is_caught(monkeypatch):
    """A gear whose damping feeds energy in instead of taking it out makes the swing gain energy."""
    patch_integrate(monkeypatch, damping=lambda c: -c)
    with np.errstate(over="ignore", invalid="ignore"):  # it grows without bound
        energy = swing_energy(seconds=0.5)
    assert not np.max(energy - energy[0]) < 1e-3


def spin_up_acceleration() -> tuple[float, float, float]:
    """Joint 1 of the hanging arm spun up from rest by a constant motor torque: its measured link
    acceleration, and the closed forms of the arm's first joint with every rotor engaged,
    [(M + diag J)^-1 tau]_1, and without rotors, [M^-1 tau]_1 (the other joints swing along freely)."""
    torque = np.array([0.2, 0.0, 0.0, 0.0])
    hw, model, data = make_hardware()
    hw.reset(HANGING, np.r_[1e-9, 0.0, 0.0, 0.0])  # joint 1's gear on its + flank, engaged
    t, q = [], []
    for k in range(100):
        hw.step(torque)
        t.append((k + 1) * DT)
        q.append(hw.q[0])
    t, q = np.array(t), np.array(q)
    keep = t > 0.05  # after the gears have taken up their play and stopped ringing
    accel = 2 * np.polyfit(t[keep], q[keep], 2)[0]
    mass = pin.crba(model, data, HANGING)
    with_rotors = np.linalg.solve(mass + np.diag(hw.drive.inertia), torque)[0]
    return accel, with_rotors, np.linalg.solve(mass, torque)[0]


def test_rotor_inertia_loads_the_arm():
    """The arm accelerates with the rotors' inertia added to M's diagonal (17 % slower here)."""
    accel, with_rotors, without = spin_up_acceleration()
    assert accel == pytest.approx(with_rotors, rel=0.01)  # observed 0.15 %
    assert abs(without / with_rotors - 1) > 0.1


def test_rotor_loading_mutation_is_caught(monkeypatch):
    """A rotor of a tenth of its inertia lets the link accelerate nearly as the bare link would."""
    patch_integrate(monkeypatch, inertia=lambda j: 0.1 * j)
    accel, with_rotor, _ = spin_up_acceleration()
    assert abs(accel / with_rotor - 1) > 0.05


def stiction_motion(fraction: float) -> float:
    """Joint 1's largest link excursion (rad) in 0.5 s under a motor torque of ``fraction`` times its
    breakaway level, everything else held (friction on, no other effect)."""
    hw, model, data = make_hardware(DRIVE_ONLY.with_(friction=True))
    p = hw.arm.friction[0]
    torque = fraction * min(p.static_pos, p.static_neg)
    gravity = pin.computeGeneralizedGravity(model, data, POSE)
    hw.reset(POSE, np.r_[1e-9, gravity[1:]])
    q = []
    for _ in range(250):
        hw.step(np.r_[torque, gravity[1:]])
        q.append(hw.q[0])
    return float(np.max(np.abs(np.array(q) - POSE[0])))


def test_stiction_on_the_rotor_holds_the_joint():
    """Below breakaway the joint stays put (to the gear's deflection, torque / k); above it, it turns."""
    k = DriveConfig().gear_stiffness
    held = stiction_motion(0.6)
    assert held < 0.6 * 0.7 / k  # deflection of at most 0.7 Nm (observed 5e-5 rad)
    assert stiction_motion(2.0) > 0.05


def test_stiction_mutation_is_caught(monkeypatch):
    """Without the rotor's static and Coulomb levels the joint turns under the same small torque."""
    patch_integrate(monkeypatch, friction=lambda c: np.c_[np.zeros((len(c), 4)), c[:, 4:]])
    assert stiction_motion(0.6) > 0.05


@pytest.fixture(scope="module")
def excitation_runs():
    """12 s of the excitation on the low-cost arm of v1 and of v0: (info arrays, env). The excitation's coefficients
    come from an optimiser whose last bits depend on the CPU, and joint 4 crosses its play only 7 times in the
    first 6 s on some machines: 12 s give every joint more than 10 crossings."""
    runs = {}
    for env_id in (gmmcd_env.ENV_ID, gmmcd_env.ENV_ID_V0):
        env = gym.make(env_id, trajectory="excitation", pushes=False, episode_seconds=12.0)
        runs[env_id] = (record(env, 0), env.unwrapped)
        env.close()
    return runs


def flank_crossings(phi: np.ndarray, half_play: float) -> np.ndarray:
    """Control steps each crossing from one flank of the play to the other took."""
    side = np.where(phi >= half_play - 1e-12, 1, np.where(phi <= -half_play + 1e-12, -1, 0))
    steps, last_side, last_step = [], 0, 0
    for k, s in enumerate(side):
        if s != 0:
            if last_side != 0 and s != last_side:
                steps.append(k - last_step)
            last_side, last_step = s, k
    return np.array(steps)


def test_flank_crossings_span_several_control_steps(excitation_runs):
    """In collision-free motion (torques of about 0.3 Nm on joints 1, 3, 4) the rotors take at least two
    control steps to cross the play; v0's encoder jumped across it within one."""
    run, env = excitation_runs[gmmcd_env.ENV_ID]
    phi = run["q_motor"] - run["q_true"]
    for j in (0, 2, 3):
        steps = flank_crossings(phi[:, j], env.hardware.drive.half_play[j])
        assert len(steps) > 10 and steps.min() >= 2 and np.median(steps) >= 3
    run0, env0 = excitation_runs[gmmcd_env.ENV_ID_V0]
    offset = run0["q_motor"] - run0["q_true"]
    jumps = flank_crossings(offset[:, 0], env0.hardware.encoder.half_play[0])
    assert len(jumps) > 10 and jumps.max() == 1


def test_encoder_reads_the_motor(excitation_runs):
    """info['q_motor'] is the rotor's angle, and the measured angle is it in whole encoder counts."""
    run, env = excitation_runs[gmmcd_env.ENV_ID]
    resolution = gmmcd_env.SensingConfig().resolution
    np.testing.assert_allclose(run["q"], np.round(run["q_motor"] / resolution) * resolution, atol=1e-12)
    play = env.hardware.drive.half_play
    assert np.all(np.abs(run["q_motor"] - run["q_true"]) <= play + 21.0 / DriveConfig().gear_stiffness)
