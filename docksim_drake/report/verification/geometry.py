"""Verification case ``geometry``: the ConeCollisionDetector LeafSystem against
brute-force closest points on a densely sampled profile, at 10 000 tip positions
over every zone and random poses of both bodies (docs/physics.md §3 and §7).

The reference is deliberately independent of `docksim_drake.physics.geometry`'s
closest-point code: its distance is the nearest of `sample_surface`'s points, its
sign a polygon test (matplotlib.path), its zones the features the samples lie on."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from docksim_drake.physics import geometry
from docksim_drake.report.html_report import SERIES_COLORS, new_figure, png
from docksim_drake.model.numerical_diagram import numerical_parameters
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G_
from docksim_drake.model.scenario import X_CP, X_TD, drogue_profile
from docksim_drake.systems.cone_collision_detector import ConeCollisionDetector
from docksim_drake.physics.vectors import pose_vector
from docksim_drake.report.verification.measure import named_scenario
from docksim_drake.report.verification.rows import CaseResult, make_row

KEY, TITLE = "geometry", "Geometry"

GEOMETRY_POINTS = 10_000
GEOMETRY_SEED = 20140301  # Fixed: the report is reproducible.


# Zones of the profile features by docs/physics.md §3.3 (segments base, cylinder, cone, face; the
# convex ring edges are the lips, the concave base corner and the axis point belong
# to the base, the face's outer rim to the face).
_REF_SEGMENT_ZONES = (geometry.ZONE_BASE, geometry.ZONE_CYLINDER, geometry.ZONE_CONE, geometry.ZONE_FACE)
_REF_VERTEX_ZONES = (geometry.ZONE_BASE, geometry.ZONE_BASE, geometry.ZONE_CYLINDER_LIP, geometry.ZONE_MOUTH_LIP, geometry.ZONE_FACE)


def _geometry_points(profile: geometry.DrogueProfile, n: int, rng: np.random.Generator) -> np.ndarray:
    """n meridian points (x, ρ): deliberately near every feature, plus the axis and a
    uniform background."""
    V = profile.vertices()
    L, Rc, Lc, Rm, Rf = profile.depth, profile.cylinder_radius, profile.cylinder_length, profile.mouth_radius, profile.face_radius
    parts = []

    def box(k, x0, x1, r0, r1):
        parts.append(np.column_stack((rng.uniform(x0, x1, k), rng.uniform(r0, r1, k))))

    def disc(k, centre, radius):
        r, a = radius * np.sqrt(rng.uniform(0, 1, k)), rng.uniform(0, 2 * np.pi, k)
        parts.append(np.column_stack((centre[0] + r * np.cos(a), np.abs(centre[1] + r * np.sin(a)))))

    k = n // 10
    box(k, -0.015, 0.035, 0.0, Rc)  # Base disc.
    box(k, 0.0, Lc, Rc - 0.03, Rc + 0.01)  # Docking-cylinder wall.
    # Cylinder lip: its zone is the narrow wedge between the cylinder and cone normals.
    a = rng.uniform(np.radians(-100.0), np.radians(-55.0), k)
    r = 0.02 * np.sqrt(rng.uniform(0, 1, k))
    parts.append(np.column_stack((V[2][0] + r * np.cos(a), V[2][1] + r * np.sin(a))))
    u = rng.uniform(0, 1, 2 * k)  # Cone wall, both sides.
    tx, tr = (V[3] - V[2]) / np.linalg.norm(V[3] - V[2])
    nx, nr = tr, -tx  # Normal of the cone wall toward the axis (the free side).
    off = rng.uniform(-0.015, 0.04, 2 * k)
    parts.append(np.column_stack((V[2][0] + u * (V[3][0] - V[2][0]) + off * nx, V[2][1] + u * (V[3][1] - V[2][1]) + off * nr)))
    disc(k, V[3], 0.03)  # Mouth lip.
    box(k, L - 0.015, L + 0.04, Rm, Rf + 0.01)  # Face.
    box(n // 50, -0.01, L + 0.05, 0.0, 0.0)  # On the axis, ρ = 0 exactly.
    rest = n - sum(len(p) for p in parts)
    box(rest, -0.03, L + 0.08, 0.0, 0.2)  # Uniform background.
    return np.concatenate(parts)[:n]


def _free_reference(profile: geometry.DrogueProfile, xr: np.ndarray) -> np.ndarray:
    """The free region of docs/physics.md §3.1 (cavity or in front of the face) by a polygon test
    (matplotlib.path), independent of geometry.is_free."""
    from matplotlib.path import Path as MplPath

    L, Rc, Lc, Rm = profile.depth, profile.cylinder_radius, profile.cylinder_length, profile.mouth_radius
    cavity = MplPath([(0, -Rc), (0, Rc), (Lc, Rc), (L, Rm), (L, -Rm), (Lc, -Rc), (0, -Rc)], closed=True)
    return (xr[:, 0] >= L) | cavity.contains_points(xr)


def _brute_force(profile: geometry.DrogueProfile, samples: np.ndarray, xr: np.ndarray, spacing: float):
    """Nearest surface sample of every point, and whether its closest point is
    unambiguous at the sampling resolution (no second, separate near-closest region).
    Returns (distance, nearest-sample index, unambiguous)."""
    V = profile.vertices()
    # Which segment each sample lies on (samples are emitted segment by segment).
    on = []
    for i in range(4):
        a, b = V[i], V[i + 1]
        e = b - a
        tt = np.clip(((samples - a) @ e) / (e @ e), 0.0, 1.0)
        on.append(np.linalg.norm(samples - (a + tt[:, None] * e), axis=1) < 1e-12)
    ranges, start = [], 0
    for i in range(4):
        off = np.flatnonzero(~on[i][start:])
        stop = start + (off[0] if len(off) else len(samples) - start)
        ranges.append((start, stop))
        start = stop
    if start != len(samples):
        raise RuntimeError("sample_surface did not emit the samples segment by segment")
    n = len(xr)
    dist, best = np.empty(n), np.empty(n, dtype=np.int64)
    unambiguous = np.empty(n, dtype=bool)
    sx, sr = samples[:, 0], samples[:, 1]
    chunk = max(1, int(2e6 // len(samples)))
    for c0 in range(0, n, chunk):
        p = xr[c0 : c0 + chunk]
        d2 = (p[:, :1] - sx) ** 2 + (p[:, 1:] - sr) ** 2
        seg_best = np.stack([a + np.argmin(d2[:, a:b], axis=1) for a, b in ranges], axis=1)  # (B, 4)
        seg_d = np.sqrt(np.take_along_axis(d2, seg_best, axis=1))
        j = np.argmin(seg_d, axis=1)
        rows = np.arange(len(p))
        dist[c0 : c0 + len(p)] = seg_d[rows, j]
        kb = seg_best[rows, j]
        best[c0 : c0 + len(p)] = kb
        near = seg_d <= seg_d[rows, j][:, None] + spacing
        apart = np.linalg.norm(samples[seg_best] - samples[kb][:, None, :], axis=2) > 2.0 * spacing
        unambiguous[c0 : c0 + len(p)] = ~np.any(near & apart, axis=1)
    labels = np.empty(len(samples), dtype=np.int64)
    for i, (a, b) in enumerate(ranges):
        labels[a:b] = _REF_SEGMENT_ZONES[i]
    for i, v in enumerate(V):
        labels[np.all(np.abs(samples - v) < 1e-15, axis=1)] = _REF_VERTEX_ZONES[i]
    return dist, best, unambiguous, labels


def case_geometry(quick: bool) -> CaseResult:
    key = KEY
    spacing = 5e-5 if quick else 1e-5
    sc = named_scenario("ThesisWorstCase")
    profile = drogue_profile(sc)
    R_p, tol_dock = sc.probe.tip_radius, sc.contact.docking_tolerance
    rng = np.random.default_rng(GEOMETRY_SEED)
    xr = _geometry_points(profile, GEOMETRY_POINTS, rng)
    phi = rng.uniform(0.0, 2.0 * np.pi, len(xr))
    p_DP = np.column_stack((xr[:, 0], xr[:, 1] * np.cos(phi), xr[:, 1] * np.sin(phi)))

    # The LeafSystem, at random poses of both bodies: FixValue(body_poses) → Eval.
    X_CP_, X_TD_ = X_CP(sc), X_TD(sc)
    detector = ConeCollisionDetector(numerical_parameters(sc).contact.detector_vector())
    context = detector.CreateDefaultContext()
    probe_port, drogue_port = detector.get_probe_kinematics_input_port(), detector.get_drogue_kinematics_input_port()
    out = detector.get_contact_geometry_output_port()
    G = np.empty((len(xr), G_.size))
    frame_error = 0.0
    p_CP = X_CP_.translation()
    at_rest = np.zeros(6)
    for i, p in enumerate(p_DP):
        X_WT = RigidTransform(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)), rng.uniform(-5.0, 5.0, 3))
        R_WC = RotationMatrix(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)))
        X_WD = X_WT @ X_TD_
        X_WC = RigidTransform(R_WC, X_WD @ p - R_WC @ p_CP)
        probe_port.FixValue(context, np.concatenate((pose_vector(X_WC), at_rest)))
        drogue_port.FixValue(context, np.concatenate((pose_vector(X_WT), at_rest)))
        G[i] = out.Eval(context)
        frame_error = max(
            frame_error,
            float(np.abs(G[i, G_["p_DP_D"]] - p).max()),
            float(np.abs(G[i, G_["p_WC"]] - X_WD @ G[i, G_["p_DC_D"]]).max()),
            float(np.abs(G[i, G_["n_W"]] - X_WD.rotation() @ G[i, G_["n_D"]]).max()),
        )
    d_det = G[:, G_["distance"]]
    zone = G[:, G_["zone"]].astype(int)
    # The meridian half-plane in which to lift the brute-force point to 3D: the tip's
    # own; on the axis (ρ = 0) every azimuth is equivalent, and the round-off of the
    # random poses picks one, so there the detector's contact point sets it.
    rho = xr[:, 1]
    c_yz = G[:, G_["p_DC_D"]][:, 1:]
    c_rho = np.linalg.norm(c_yz, axis=1)
    e_r = np.where(
        rho[:, None] > 1e-9,
        p_DP[:, 1:] / np.where(rho > 1e-9, rho, 1.0)[:, None],
        np.where(c_rho[:, None] > 1e-12, c_yz / np.where(c_rho > 1e-12, c_rho, 1.0)[:, None], [1.0, 0.0]),
    )

    samples = geometry.sample_surface(profile, spacing)
    d_bf, best, unambiguous, labels = _brute_force(profile, samples, xr, spacing)
    free = _free_reference(profile, xr)
    s_bf = np.where(free, d_bf, -d_bf)
    c_bf = np.column_stack((samples[best, 0], samples[best, 1:2] * e_r))  # Nearest sample, lifted to 3D.
    point_err = np.linalg.norm(G[:, G_["p_DC_D"]] - c_bf, axis=1)
    n_det = G[:, G_["n_D"]]
    direction = p_DP - c_bf
    far = unambiguous & (np.abs(d_bf) >= 20.0 * spacing)
    cosang = np.einsum("ij,ij->i", n_det[far], direction[far] * np.where(free[far], 1.0, -1.0)[:, None]) / np.linalg.norm(direction[far], axis=1)
    angle = np.arccos(np.clip(cosang, -1.0, 1.0))
    angle_bound = np.arctan(spacing / (2.0 * np.abs(d_bf[far]))) + 1e-9
    V = profile.vertices()
    c_merid = np.column_stack((G[:, G_["p_DC_D"]][:, 0], np.linalg.norm(G[:, G_["p_DC_D"]][:, 1:], axis=1)))
    near_vertex = np.min(np.linalg.norm(c_merid[:, None, :] - V[None, :, :], axis=2), axis=1) <= spacing / 2 + 1e-12
    zone_checked = unambiguous & ~near_vertex
    zone_mismatch = int(np.sum(zone[zone_checked] != labels[best[zone_checked]]))
    captured_ref = (xr[:, 0] >= 0) & (xr[:, 0] <= profile.cylinder_length) & (rho <= profile.cylinder_radius)
    docked_ref = captured_ref & (xr[:, 0] <= R_p + tol_dock)
    flag_mismatch = int(np.sum((G[:, G_["captured"]] > 0.5) != captured_ref) + np.sum((G[:, G_["docked"]] > 0.5) != docked_ref))
    counts = {geometry.ZONE_NAMES[z]: int(np.sum(zone == z)) for z in range(1, len(geometry.ZONE_NAMES))}
    counts_none = int(np.sum(zone == geometry.ZONE_NONE))
    min_per_zone = 200
    h2 = spacing / 2.0
    N = len(xr)
    ref_bf = f"nearest of {len(samples)} samples of sample_surface(spacing {spacing:g} m)"
    rows = [
        make_row(key, f"signed distance: max |d_detector − d_brute| over {N} points", 0.0, float(np.abs(d_det - s_bf).max()),
                 h2 + 1e-12, kind="absolute", unit="m", reference=ref_bf + "; sign by a polygon test",
                 note="bound: the nearest sample is within spacing/2 of the true closest point"),
        make_row(key, "detector never farther than the brute force: max(0, |d_detector| − d_brute)", 0.0,
                 max(0.0, float(np.max(np.abs(d_det) - d_bf))), 1e-12, kind="absolute", unit="m", reference=ref_bf,
                 note="every sample is a surface point, so the true distance is ≤ d_brute"),
        make_row(key, "inside/outside: points whose distance sign disagrees with the polygon test", 0.0,
                 int(np.sum(np.sign(d_det) != np.where(free, 1.0, -1.0))), 0, kind="absolute",
                 reference="free region of docs/physics.md §3.1 (cavity polygon or x ≥ mouth plane), matplotlib.path"),
        make_row(key, f"contact point: max |p_DC − nearest sample| ({int(unambiguous.sum())} points with an unambiguous "
                 "closest point)", 0.0, float(point_err[unambiguous].max()), h2 + 1e-12, kind="absolute", unit="m",
                 reference=ref_bf, note=f"{N - int(unambiguous.sum())} points near the medial axis left out"),
        make_row(key, f"normal: points ({int(far.sum())} with |d| ≥ 20·spacing) beyond atan(spacing/2|d|) of the brute-force "
                 "direction", 0.0, int(np.sum(angle > angle_bound)), 0, kind="absolute", reference=ref_bf,
                 note=f"largest angle {angle.max():.2e} rad"),
        make_row(key, "normal: max ||n| − 1|", 0.0, float(np.abs(np.linalg.norm(n_det, axis=1) - 1.0).max()), 1e-12,
                 kind="absolute", reference="unit normal"),
        make_row(key, f"zone: mismatches against the nearest sample's feature ({int(zone_checked.sum())} points beyond "
                 "spacing/2 of a profile vertex)", 0.0, zone_mismatch, 0, kind="absolute",
                 reference="feature of the nearest sample (zones of docs/physics.md §3.3)"),
        make_row(key, f"zones covered with ≥ {min_per_zone} points each", 6.0,
                 sum(1 for v in counts.values() if v >= min_per_zone), 0, kind="absolute",
                 reference="cone, cylinder_lip, cylinder, base, mouth_lip, face",
                 note=", ".join(f"{k} {v}" for k, v in counts.items()) + f"; none {counts_none}"),
        make_row(key, "captured/docked flags: mismatches with the definitions of docs/physics.md §3.4", 0.0, flag_mismatch, 0, kind="absolute",
                 reference="captured: 0 ≤ x ≤ L_cyl and ρ ≤ R_cyl; docked: captured and x ≤ R_p + tolerance"),
        make_row(key, "frames: max error of p_DP_D, p_WC = X_WD p_DC and n_W = R_WD n_D", 0.0, frame_error, 1e-12,
                 kind="absolute", unit="m", reference="RigidTransform composition of the random poses"),
    ]

    fig, (ax1, ax2) = new_figure(11.5, 4.6, cols=2)
    cmap = {z: SERIES_COLORS[(z - 1) % len(SERIES_COLORS)] for z in range(1, len(geometry.ZONE_NAMES))}
    for z, c in cmap.items():
        sel = zone == z
        ax1.plot(xr[sel, 0] * 1e3, xr[sel, 1] * 1e3, ".", ms=1.5, color=c, label=f"{geometry.ZONE_NAMES[z]} ({counts[geometry.ZONE_NAMES[z]]})")
    ax1.plot(V[:, 0] * 1e3, V[:, 1] * 1e3, "k-", lw=1.5)
    ax1.set(xlabel="x_D [mm]", ylabel="ρ [mm]", title=f"{N} tip positions by detected zone (ρ ≤ 230 mm shown)", ylim=(-5, 230))
    ax1.legend(fontsize=7, markerscale=6, loc="upper left")
    gap = d_bf - np.abs(d_det)
    ax2.hist(gap * 1e6, bins=60, color=SERIES_COLORS[0])
    ax2.axvline(h2 * 1e6, color="r", ls="--", label=f"bound spacing/2 = {h2 * 1e6:g} µm")
    ax2.set_yscale("log")
    ax2.set(xlabel="d_brute − |d_detector| [µm]", ylabel="points", title="Distance: brute force minus detector (must lie in [0, spacing/2])")
    ax2.legend(fontsize=8)
    return CaseResult(
        key,
        TITLE,
        "The ConeCollisionDetector LeafSystem finds the true closest drogue point: its signed distance, contact point, "
        "normal, zone and captured/docked flags agree with a brute-force search over a densely sampled profile, for "
        "tip positions covering every zone, at random poses of both bodies.",
        [
            f"{N} tip positions (seed {GEOMETRY_SEED}): a tenth near each of base, cylinder wall, cylinder lip, mouth "
            "lip and face, a fifth near the cone wall, 2 % on the axis (ρ = 0), the rest uniform; both sides of the "
            "surface; random azimuth.",
            "Every point goes through the LeafSystem (CreateDefaultContext, FixValue of body_poses with random poses of "
            "target and chaser placing the tip at the point, Eval of contact_geometry).",
            f"Brute force: the nearest of the sample_surface points (spacing {spacing:g} m), the sign from a polygon "
            "test of the free region (docs/physics.md §3.1). The nearest sample is within spacing/2 of the true closest point, so "
            "0 ≤ d_brute − |d| ≤ spacing/2 and |p_DC − sample| ≤ spacing/2. Contact point and zone are compared where "
            "the closest point is unambiguous at that resolution (no second separate region within one spacing), the "
            "zone away from the vertex bands, the normal where |d| ≥ 20·spacing (bound atan(spacing/2|d|)).",
        ],
        rows,
        png(fig),
    )

