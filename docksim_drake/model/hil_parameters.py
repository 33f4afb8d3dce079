"""The HIL diagram's one scenario-to-parameters map (docs/architecture.md §6): every
number the rig's systems take from a HIL scenario, derived once per scenario by
`hil_parameters` from one set of lab frames, one drogue profile and one set of contact
coefficients.  The modular builder (hil_diagram.MakeHilDiagram) and the fused one
(hil_fused_diagram) build with it; `HilSim.reset` writes it into the Context and keeps
it for the run's results (the frames)."""

from __future__ import annotations

import math
from typing import NamedTuple, Optional

import numpy as np
from pydrake.math import RigidTransform

from docksim_drake.model.docking_contact import DockingContactParameters
from docksim_drake.model.hil_scenario import (
    BiasStep,
    HilScenario,
    LabFrames,
    LatencySpike,
    NanSample,
    SensorDropout,
    fault_window,
    interlock_parameters,
    leg_stuck_fault,
    prediction_leads_of,
    sensor_faults,
    stewart_parameters,
)
from docksim_drake.model.numerical_diagram import contact_coefficients, latch_parameters, monitor_stops_on_docking, shaft_parameters
from docksim_drake.model.scenario import X_CP, X_TD, InitialState, drogue_profile, initial_state
from docksim_drake.physics.geometry import DrogueProfile
from docksim_drake.physics.contact_law import ContactCoefficients
from docksim_drake.physics.hardware_mount import mount_parameters
from docksim_drake.physics.latch import LATCH_PARAMETERS
from docksim_drake.physics.shaft_geometry import SHAFT_PARAMETERS
from docksim_drake.physics.vectors import pose_vector
from docksim_drake.systems.contact_point_estimator import estimator_parameters
from docksim_drake.systems.docking_monitor import MonitorParameters
from docksim_drake.systems.sensor_link import BIAS_STEP, DROPOUT, LATENCY_SPIKE, NAN_SAMPLE, fault_vector
from docksim_drake.systems.stewart_platform import StewartParameters


class HilParameters(NamedTuple):
    """A HIL scenario's numbers, one record per system (SI units)."""

    frames: LabFrames  # The rig's fixed transforms.
    profile: DrogueProfile
    initial: InitialState  # The simulated bodies at t = 0 (set_spacecraft).
    contact: DockingContactParameters  # The hardware contact unit's: P on the platform, D on the sensor.
    monitor: MonitorParameters
    platform_command: np.ndarray  # PlatformCommand's: p_CP, X_TD, X_LD, X_PlP.
    prediction_leads: tuple[float, float, float]  # `prediction`'s (c₁, c₂, c₃); zeros without it.
    stewart: StewartParameters
    stuck_leg: tuple[int, int, int]  # (leg, k0, k1) of a LegStuck fault; (-1, 0, 0) without one.
    interlock: list  # RigInterlock's INTERLOCK_PARAMETERS.
    estimator: np.ndarray  # ContactPointEstimator's: the profile, X_SD, the threshold.
    passivity: np.ndarray  # PassivityController's: X_LS, the damping limit.
    link_faults: np.ndarray  # SensorLink's fault vector (empty without sensor faults).
    X_TS: np.ndarray  # The sensor frame S on the simulated target (MeasuredWrenchApplier's).
    lab_to_sensor: np.ndarray  # The 6×6 re-expression of a wrench from L axes in S axes.
    mount: Optional[np.ndarray]  # HardwareMount's MOUNT_PARAMETERS with `drogue.mount`; None with the drogue rigid on the sensor.
    shaft_detector: Optional[np.ndarray] = None  # The ShaftCollisionDetector's, the shaft on the platform (None: no shaft contact).
    shaft_coefficients: Optional[ContactCoefficients] = None  # The shaft's contact law's.
    latch: Optional[np.ndarray] = None  # The CaptureLatch's, P on the platform (None: no latches).


def hil_parameters(scenario: HilScenario) -> HilParameters:
    """Every system's numbers for `scenario`, each derived value computed once."""
    frames = LabFrames(scenario)
    profile = drogue_profile(scenario)
    r = scenario.rig
    stuck = leg_stuck_fault(scenario)
    contact = rig_contact_parameters(scenario, frames, profile)
    shaft = scenario.probe.shaft
    return HilParameters(
        frames=frames,
        profile=profile,
        initial=initial_state(scenario, profile),
        contact=contact,
        monitor=MonitorParameters(profile.depth + scenario.escape_distance, monitor_stops_on_docking(scenario)),
        platform_command=np.concatenate(
            (X_CP(scenario).translation(), pose_vector(X_TD(scenario)), pose_vector(frames.X_LD), pose_vector(frames.X_PlP))
        ),
        prediction_leads=prediction_leads_of(scenario) if r.compensation == "prediction" else (0.0, 0.0, 0.0),
        stewart=stewart_parameters(scenario),
        stuck_leg=(stuck.leg, *fault_window(stuck, r.period)) if stuck is not None else (-1, 0, 0),
        interlock=interlock_parameters(scenario),
        estimator=estimator_parameters(profile, frames.X_SD, r.contact_point_threshold_N),
        passivity=np.concatenate((pose_vector(frames.X_LS), [r.compensation_tuning.passivity_damping_limit])),
        link_faults=link_faults(scenario, r.period),
        X_TS=pose_vector(frames.X_TS),
        lab_to_sensor=lab_to_sensor_axes(frames),
        mount=None if scenario.drogue.mount is None else mount_parameters(
            scenario.drogue.mount, pose_vector(frames.X_LD), frames.X_LS.translation()
        ),
        shaft_detector=None if shaft is None else on_the_rig(shaft_parameters(scenario, profile), SHAFT_PARAMETERS, ("p_APb", "p_APs"), scenario, frames, contact),
        shaft_coefficients=None if shaft is None else contact.coefficients._replace(max_penetration=shaft.radius),
        latch=None if scenario.capture is None else on_the_rig(latch_parameters(scenario), LATCH_PARAMETERS, ("p_AP",), scenario, frames, contact),
    )


def on_the_rig(vector: np.ndarray, layout, points, scenario: HilScenario, frames: LabFrames, contact: DockingContactParameters) -> np.ndarray:
    """A numerical-model parameter vector (`layout`) of the shaft detector or the latches
    moved onto the rig (docs/physics.md §10.2–10.3, "On the rig"): each of its `points`
    fixed in the chaser C now in the platform Pl (p_PlE = X_PlP · X_CP⁻¹ · p_CE, the
    probe P carried by the platform as by the chaser), and X_BD the contact unit's (the
    drogue D on the sensor, or the mounted drogue itself)."""
    out = np.array(vector, dtype=float)
    X_PlC = frames.X_PlP @ X_CP(scenario).inverse()
    for name in points:
        out[layout[name]] = X_PlC.multiply(out[layout[name]])
    out[layout["X_BD"]] = pose_vector(contact.X_BD)
    return out


def rig_contact_parameters(scenario: HilScenario, frames: LabFrames, profile: DrogueProfile) -> DockingContactParameters:
    """The contact unit's numbers on the rig: the tip P on the platform at X_PlP, the
    drogue D on the sensor at X_SD, or, on a compliant mount, the deflected drogue D'
    itself the carrier (the HardwareMount's drogue kinematics; X_BD the identity)."""
    return DockingContactParameters(
        profile=profile,
        tip_radius=scenario.probe.tip_radius,
        docking_tolerance=scenario.contact.docking_tolerance,
        p_AP=tuple(frames.X_PlP.translation()),
        X_BD=frames.X_SD if scenario.drogue.mount is None else RigidTransform(),
        # The hardware's stiction resolved over the loop period (docs/physics.md §6.7).
        coefficients=contact_coefficients(scenario)._replace(friction_damping_limit=friction_damping_limit(scenario, profile)),
    )


def tangential_mobility_bound(scenario: HilScenario, profile: DrogueProfile) -> float:
    """w_max [1/kg]: an upper bound of the simulated pair's mobility at the contact along
    any direction, 1/m_C + 1/m_T + r_C²/I_C,min + r_T²/I_T,min, with r_C the farthest a
    contact point on the tip sphere is from the chaser's centre of mass and r_T the
    farthest a point of the drogue is from the target's (docs/physics.md §6.7): a force
    F held over a loop period T changes the pair's relative velocity at the contact by
    at most w_max·T·|F|."""
    r_C = float(np.linalg.norm(X_CP(scenario).translation())) + scenario.probe.tip_radius
    r_T = float(np.linalg.norm(X_TD(scenario).translation())) + math.hypot(profile.depth, max(profile.mouth_radius, profile.face_radius))
    w = 0.0
    for body, r in ((scenario.chaser, r_C), (scenario.target, r_T)):
        w += 1.0 / body.mass + r * r / min(body.inertia)
    return w


def friction_damping_limit(scenario: HilScenario, profile: DrogueProfile) -> float:
    """The hardware contact's friction_damping_limit (contact_law.ContactCoefficients):
    `implicit`, 1/(T·w_max), the friction per unit slip speed that at most stops the
    simulated slip within one loop period; `explicit`, none (inf) [N s/m]."""
    if scenario.rig.friction_resolution == "explicit":
        return math.inf
    return 1.0 / (scenario.rig.period * tangential_mobility_bound(scenario, profile))


def lab_to_sensor_axes(frames: LabFrames) -> np.ndarray:
    """The 6×6 matrix that re-expresses a wrench from L axes in S axes."""
    R_SL = frames.X_LS.rotation().inverse().matrix()
    M = np.zeros((6, 6))
    M[:3, :3] = M[3:, 3:] = R_SL
    return M


_LINK_KINDS = {SensorDropout: DROPOUT, NanSample: NAN_SAMPLE, BiasStep: BIAS_STEP, LatencySpike: LATENCY_SPIKE}


def link_faults(scenario: HilScenario, period: float) -> np.ndarray:
    """The SensorLink's parameter vector for the scenario's sensor faults."""
    rows = []
    for f in sensor_faults(scenario):
        k0, k1 = fault_window(f, period)
        values = f.bias if isinstance(f, BiasStep) else [float(f.samples)] if isinstance(f, LatencySpike) else []
        rows.append((_LINK_KINDS[type(f)], k0, k1, values))
    return fault_vector(rows)
