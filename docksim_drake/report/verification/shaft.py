"""Verification case ``shaft``: the ShaftCollisionDetector LeafSystem against a
brute-force closest point on densely sampled shafts, at 10 000 shaft poses near the
drogue's mouth and random poses of both carriers (docs/physics.md §7 and §10.2).

The reference is independent of `docksim_drake.physics.shaft_geometry`: each shaft axis is
sampled at `SHAFT_SAMPLES_REF` + 1 points, and each sample's distance to the mouth
annulus is computed here in closed form (vectorised); the reference distance is the
smallest.  Sampling overestimates the true distance by at most half a sample spacing
(the distance is 1-Lipschitz along the axis), so the detector must lie in
[reference − spacing/2, reference]."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from docksim_drake.report.html_report import SERIES_COLORS, new_figure, png
from docksim_drake.model.numerical_diagram import numerical_parameters
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G_
from docksim_drake.model.scenario import X_TD, drogue_profile
from docksim_drake.physics.shaft_geometry import SHAFT_PARAMETERS, ZONE_SHAFT_FACE, ZONE_SHAFT_MOUTH_LIP
from docksim_drake.systems.shaft_collision_detector import ShaftCollisionDetector
from docksim_drake.physics.vectors import pose_vector
from docksim_drake.report.verification.measure import named_scenario
from docksim_drake.report.verification.rows import CaseResult, make_row

KEY, TITLE = "shaft", "Shaft detector"

SHAFT_POSES = 10_000
SHAFT_SAMPLES_REF = 4000  # Reference samples along each shaft axis.
SHAFT_SEED = 20140302  # Fixed: the report is reproducible.
ROUND_OFF = 1e-10  # [m]: what the detector may exceed the sampled minimum by.


def reference_distances(R_mouth: float, R_face: float, x0: float, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest distance from `SHAFT_SAMPLES_REF` + 1 samples of each axis a → b
    ((K, 3) arrays in D) to the annulus {x = x0, R_mouth ≤ ρ ≤ R_face}."""
    s = np.linspace(0.0, 1.0, SHAFT_SAMPLES_REF + 1)
    out = np.empty(len(a))
    for k in range(0, len(a), 250):
        p = a[k : k + 250, None, :] + s[None, :, None] * (b[k : k + 250, None, :] - a[k : k + 250, None, :])
        rho = np.hypot(p[..., 1], p[..., 2])
        d2 = (p[..., 0] - x0) ** 2 + (rho - np.clip(rho, R_mouth, R_face)) ** 2
        out[k : k + 250] = np.sqrt(d2.min(axis=1))
    return out


def _shaft_poses(profile, length: float, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """n shaft axes (a = base end, b = tip end) in D: tip ends in and around the mouth,
    axes pointing out of the drogue within 75° of +x_D; a quarter aimed at the lip."""
    x0, Rm = profile.depth, profile.mouth_radius
    tips = np.column_stack((rng.uniform(x0 - 0.15, x0 + 0.1, n), rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n)))
    theta = np.radians(75.0) * np.sqrt(rng.uniform(0, 1, n))
    phi = rng.uniform(0, 2 * np.pi, n)
    u = np.column_stack((np.cos(theta), np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi)))
    bases = tips + length * u
    # A quarter: the axis passes within 30 mm of a random lip point.
    k = n // 4
    ang = rng.uniform(0, 2 * np.pi, k)
    lip = np.column_stack((np.full(k, x0), Rm * np.cos(ang), Rm * np.sin(ang)))
    through = lip + rng.uniform(-0.03, 0.03, (k, 3))
    s = rng.uniform(0.05, 0.95, k)
    tips[:k] = through - s[:, None] * length * u[:k]
    bases[:k] = tips[:k] + length * u[:k]
    return bases, tips


def case_shaft(quick: bool) -> CaseResult:
    key = KEY
    scenario = named_scenario("ShaftStrike")
    profile = drogue_profile(scenario)
    length = scenario.probe.length - scenario.probe.tip_radius
    rng = np.random.default_rng(SHAFT_SEED)
    n = SHAFT_POSES
    a_D, b_D = _shaft_poses(profile, length, n, rng)
    reference = reference_distances(profile.mouth_radius, profile.face_radius, profile.depth, a_D, b_D)

    base = numerical_parameters(scenario).shaft_detector
    detector = ShaftCollisionDetector(base)
    context = detector.CreateDefaultContext()
    X_BD = X_TD(scenario)
    distance = np.empty(n)
    zone = np.empty(n, dtype=int)
    on_annulus = np.empty(n)
    consistency = np.empty(n)
    zone_ok = np.empty(n, dtype=bool)
    for k in range(n):
        # Random poses of both carriers; the shaft's ends written into A so that they
        # sit at a_D, b_D in D.
        X_WA = RigidTransform(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)), rng.uniform(-2, 2, 3))
        X_WB = RigidTransform(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)), rng.uniform(-2, 2, 3))
        X_AD = X_WA.inverse() @ X_WB @ X_BD
        p = base.copy()
        p[SHAFT_PARAMETERS["p_APb"]] = X_AD @ a_D[k]
        p[SHAFT_PARAMETERS["p_APs"]] = X_AD @ b_D[k]
        detector.SetParams(context, p)
        detector.get_probe_kinematics_input_port().FixValue(context, np.concatenate((pose_vector(X_WA), np.zeros(6))))
        detector.get_drogue_kinematics_input_port().FixValue(context, np.concatenate((pose_vector(X_WB), np.zeros(6))))
        g = detector.get_contact_geometry_output_port().Eval(context)
        distance[k] = g[G_["distance"]]
        zone[k] = int(g[G_["zone"]])
        c, s = g[G_["p_DC_D"]], g[G_["p_DP_D"]]
        rho_c = np.hypot(c[1], c[2])
        on_annulus[k] = max(abs(c[0] - profile.depth), max(profile.mouth_radius - rho_c, rho_c - profile.face_radius, 0.0))
        # S on the axis a → b, and |S − C| the distance.
        ab = b_D[k] - a_D[k]
        t = np.clip(np.dot(s - a_D[k], ab) / np.dot(ab, ab), 0.0, 1.0)
        consistency[k] = max(np.linalg.norm(a_D[k] + t * ab - s), abs(np.linalg.norm(s - c) - distance[k]))
        rho_s = np.hypot(s[1], s[2])
        zone_ok[k] = (zone[k] == ZONE_SHAFT_MOUTH_LIP) == (rho_s < profile.mouth_radius) and zone[k] in (
            ZONE_SHAFT_MOUTH_LIP, ZONE_SHAFT_FACE)
    spacing = length / SHAFT_SAMPLES_REF
    below = float(np.max(reference - distance))  # How far under the sampled minimum (≤ spacing/2).
    above = float(np.max(distance - reference))  # How far over it (round-off only).
    rows = [
        make_row(key, f"distance below the sampled minimum, max over {n} poses", 0.0, below, spacing / 2, kind="absolute",
                 unit="m", reference=f"{SHAFT_SAMPLES_REF + 1} samples per shaft: the sampling bound, half a spacing"),
        make_row(key, f"distance above the sampled minimum, max over {n} poses", 0.0, max(above, 0.0), ROUND_OFF,
                 kind="absolute", unit="m", reference="the detector's point is never farther than a sample"),
        make_row(key, "closest point on the annulus, max distance off it", 0.0, float(on_annulus.max()), ROUND_OFF,
                 kind="absolute", unit="m", reference="the annulus x = x_mouth, R_mouth ≤ ρ ≤ R_face"),
        make_row(key, "shaft point on the axis and |S − C| = distance, max error", 0.0, float(consistency.max()), ROUND_OFF,
                 kind="absolute", unit="m", reference="the segment a → b"),
        make_row(key, "zone: lip exactly when the shaft point is inside the mouth radius", float(n), float(zone_ok.sum()),
                 0.0, kind="absolute", reference="ρ(S) < R_mouth"),
        make_row(key, "poses in contact (penetration > 0)", 0.0, float(np.sum(distance < scenario.probe.shaft.radius)), None,
                 kind="absolute", gated=False, note="reported: how many of the poses touch"),
    ]
    fig, (ax1, ax2) = new_figure(11.0, 4.2, cols=2)
    lip = zone == ZONE_SHAFT_MOUTH_LIP
    ax1.plot(reference[lip] * 1e3, distance[lip] * 1e3, ".", ms=2, color=SERIES_COLORS[0], label="mouth lip")
    ax1.plot(reference[~lip] * 1e3, distance[~lip] * 1e3, ".", ms=2, color=SERIES_COLORS[1], label="face")
    ax1.set(xlabel="brute-force distance [mm]", ylabel="detector distance [mm]", title="Shaft to mouth annulus")
    ax1.legend(fontsize=7)
    ax2.hist((reference - distance) * 1e6, bins=60, color=SERIES_COLORS[2])
    ax2.axvline(spacing / 2 * 1e6, color="k", lw=0.8, ls="--", label="sampling bound")
    ax2.set(xlabel="sampled − detector [µm]", ylabel="poses", title="Within the sampling bound")
    ax2.legend(fontsize=7)
    return CaseResult(
        key,
        TITLE,
        "The shaft detector finds the closest point of the drogue's mouth annulus (lip and face) to the probe shaft's "
        "axis, through the LeafSystem and random poses of both carriers, as closely as a brute-force search over "
        "densely sampled shafts can tell.",
        [
            f"{n} shaft axes of {length * 1e3:.0f} mm in and around the mouth (a quarter aimed within 30 mm of the lip), "
            "random poses of both carriers; ShaftStrike's drogue and shaft.",
            f"Reference: {SHAFT_SAMPLES_REF + 1} samples per axis, each sample's distance to the annulus in closed form; "
            f"the detector must lie within half a spacing ({spacing / 2 * 1e6:.1f} µm) below it and never above it "
            "beyond round-off; its point must be on the annulus and its zone the lip exactly inside the mouth radius.",
        ],
        rows,
        png(fig),
    )
