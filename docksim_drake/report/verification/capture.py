"""Verification case ``capture``: the soft-capture latches' pass-through force
through the CaptureLatch LeafSystem against its closed form, and the capture threshold
of a head-on approach against the work the latches take (docs/physics.md §7 and §10.3).

References, written here: the massless latch on a chamfer at α with friction μ needs
the axial force F_s tan(α + φ) moving in and F_s tan(α − φ) moving out, φ = atan μ,
F_s = F₀ + k d; at full deflection Δ = R_l − R_r that is the pass-through force.  The
work to push them over the chamfer (length Δ/tan α) is
W = tan(α + φ) (F₀ + k Δ/2) Δ/tan α; a head-on approach with relative kinetic energy
½ m v² (m the pair's reduced mass) is captured when it exceeds W, so the threshold
speed is v* = √(2W/m), and the tip docks (reaching R_p + tolerance from the base)
without capture between √(2 W_d/m) and v*, W_d the work down to the docking threshold."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform

from docksim_drake.report.html_report import SERIES_COLORS, new_figure, png
from docksim_drake.physics.latch import LATCH_OUTPUT
from docksim_drake.model.numerical_diagram import latch_parameters
from docksim_drake.run.numerical_run import summarize
from docksim_drake.model.scenario import X_TD, drogue_profile
from docksim_drake.systems.capture_latch import CaptureLatch
from docksim_drake.physics.vectors import pose_vector
from docksim_drake.report.verification.measure import named_scenario, run_scenario
from docksim_drake.report.verification.rows import CaseResult, make_row

KEY, TITLE = "capture", "Capture latches"

FORCE_TOLERANCE = 1e-12  # The pass-through force is a closed form: exact to round-off.
SPEED_MARGIN = 0.02  # The runs at (1 ∓ 2 %) of the threshold speeds.
WORK_TOLERANCE = 1e-3  # Energy dissipated by a captured approach against W.


def latch_references(c, x_dock: float) -> dict:
    """The closed forms of the module docstring for the scenario's `capture` section;
    `x_dock` is where the tip docks (R_p + tolerance) [m]."""
    a, phi = math.radians(c.ramp_angle_deg), math.atan(c.friction)
    reach = c.latch_radius - c.ring_radius
    full = c.preload + c.stiffness * reach
    ramp = reach / math.tan(a)
    work = math.tan(a + phi) * (c.preload + 0.5 * c.stiffness * reach) * ramp
    # Down to the docking threshold only: d there is Δ − (x_dock − x_r) tan α.
    d_dock = reach - (x_dock - c.ring_depth) * math.tan(a)
    work_dock = math.tan(a + phi) * (c.preload * (d_dock / math.tan(a)) + 0.5 * c.stiffness * d_dock * d_dock / math.tan(a))
    return {
        "pass_in": full * math.tan(a + phi),
        "pass_out": full * math.tan(a - phi),
        "work": work,
        "work_dock": work_dock,
    }


def _latch_force(scenario, x: float, x_dot: float) -> float:
    """The CaptureLatch's axial force with the tip centre at x_D = x moving at ẋ, the
    probe's carrier at P itself (its origin on the drogue axis), the drogue frame D
    at W."""
    latch = CaptureLatch(latch_parameters(scenario))
    context = latch.CreateDefaultContext()
    p = latch_parameters(scenario)
    p[10:13] = 0.0  # The tip centre P at A's origin.
    latch.SetParams(context, p)
    X_WB = X_TD(scenario).inverse()  # D = W: x_D is x itself, with no round-off.
    X_WD = X_WB @ X_TD(scenario)
    X_WA = RigidTransform(X_WD.rotation(), X_WD @ np.array([x, 0.0, 0.0]))
    v_WA = X_WD.rotation() @ np.array([x_dot, 0.0, 0.0])
    latch.get_probe_kinematics_input_port().FixValue(context, np.concatenate((pose_vector(X_WA), np.zeros(3), v_WA)))
    latch.get_drogue_kinematics_input_port().FixValue(context, np.concatenate((pose_vector(X_WB), np.zeros(6))))
    return float(latch.get_latch_output_port().Eval(context)[LATCH_OUTPUT["axial_force"]])


def case_capture(quick: bool) -> CaseResult:
    key = KEY
    base = named_scenario("HeadOn", capture={})
    c = base.capture
    x_dock = base.probe.tip_radius + base.contact.docking_tolerance
    ref = latch_references(c, x_dock)
    m = base.chaser.mass * base.target.mass / (base.chaser.mass + base.target.mass)
    rows = [
        make_row(key, "pass-through force, moving in", ref["pass_in"], _latch_force(base, c.ring_depth, -0.1), FORCE_TOLERANCE,
                 unit="N", reference="(F₀ + k Δ) tan(α + atan μ)"),
        make_row(key, "pass-through force, moving out", ref["pass_out"], _latch_force(base, c.ring_depth, 0.1), FORCE_TOLERANCE,
                 unit="N", reference="(F₀ + k Δ) tan(α − atan μ)"),
    ]
    mid = c.ring_depth + 0.5 * (c.latch_radius - c.ring_radius) / math.tan(math.radians(c.ramp_angle_deg))
    a, phi = math.radians(c.ramp_angle_deg), math.atan(c.friction)
    rows.append(make_row(key, "latch force half-way down the chamfer, moving in",
                         (c.preload + 0.5 * c.stiffness * (c.latch_radius - c.ring_radius)) * math.tan(a + phi),
                         _latch_force(base, mid, -0.1), FORCE_TOLERANCE, unit="N", reference="(F₀ + k Δ/2) tan(α + atan μ)"))
    v_star, v_dock = math.sqrt(2 * ref["work"] / m), math.sqrt(2 * ref["work_dock"] / m)
    runs = []
    gap = drogue_profile(base).depth + base.initial.axial_gap - c.ring_depth
    for label, v, captured, docked in (
        ("below the docking speed", v_dock * (1 - SPEED_MARGIN), False, False),
        ("between the docking and capture speeds", math.sqrt(v_dock * v_star), False, True),
        ("above the capture speed", v_star * (1 + SPEED_MARGIN), True, True),
    ):
        sc = named_scenario("HeadOn", capture={}, **{"initial.closing_speed": v, "duration": 2.0 * gap / v + 1.0,
                                                     "contact.friction": "none"})
        run = run_scenario(sc, f"HeadOn capture v0={v:.5g}")
        s = summarize(run)
        runs.append((label, v, run, s))
        rows.append(make_row(key, f"captured at v0 = {v * 1e3:.3f} mm/s ({label})", float(captured),
                             float(s["capture"]["captured"]), 0.0, kind="absolute",
                             reference=f"v* = √(2W/m) = {v_star * 1e3:.3f} mm/s"))
        rows.append(make_row(key, f"docked at v0 = {v * 1e3:.3f} mm/s ({label})", float(docked), float(s["docked"]), 0.0,
                             kind="absolute", reference=f"√(2 W_d/m) = {v_dock * 1e3:.3f} mm/s"))
        if captured:
            rows.append(make_row(key, "energy dissipated by a capture", ref["work"], s["energy_J"]["dissipated"],
                                 WORK_TOLERANCE, unit="J", reference="W = tan(α + φ)(F₀ + kΔ/2) Δ/tan α",
                                 note="no contact: the latches take all of it"))
    fig, (ax,) = new_figure(6.4, 4.2)
    for i, (label, v, run, s) in enumerate(runs):
        L = run.latch_step
        ax.plot(L[:, LATCH_OUTPUT["x_DP"]] * 1e3, L[:, LATCH_OUTPUT["axial_force"]], ".-", ms=2, lw=0.8,
                color=SERIES_COLORS[i], label=f"v0 = {v * 1e3:.2f} mm/s: {s['status']}")
    ax.axvline(c.ring_depth * 1e3, color="k", lw=0.8, ls="--", label="ring's back face x_r")
    ax.axhline(ref["pass_in"], color="0.5", lw=0.8, ls=":", label="pass-through force")
    ax.set(xlabel="tip centre x_D [mm]", ylabel="latch force on the probe, +x_D [N]", title="Latches over the capture ring")
    ax.set_xlim(c.ring_depth * 1e3 - 1.0, mid * 1e3 + 4.0)
    ax.legend(fontsize=7)
    return CaseResult(
        key,
        TITLE,
        "The capture latches hold the probe back with exactly the force of a spring-loaded latch on a chamfer with "
        "friction, and a head-on approach is captured exactly when its kinetic energy exceeds the latches' work.",
        [
            "The CaptureLatch LeafSystem alone, the tip centre on the drogue axis at the ring's back face and half-way "
            "down the chamfer, moving in and out at 0.1 m/s: against the closed forms, to round-off.",
            f"HeadOn with the default capture section, friction none, at 2 % below the docking speed √(2 W_d/m), "
            f"between it and the capture speed v* = √(2W/m), and 2 % above v* (m = {m:.2f} kg, the reduced mass): "
            "not docked, docked but not captured, captured; the captured run's dissipated energy is W (0.1 %).",
        ],
        rows,
        png(fig),
    )
