"""Verification case ``hertz``: a head-on impact on the base disc, no damping or
friction, against the closed-form Hertz impact (docs/physics.md §7): maximum
penetration δ_max, peak force F_max, contact duration, restitution 1, and the
stiffness K_c the contact applies (docs/physics.md §4.2)."""

from __future__ import annotations

import math

import numpy as np

from docksim_drake.physics.events import contact_intervals
from docksim_drake.report.html_report import SERIES_COLORS, new_figure, png
from docksim_drake.model.scenario import BODIES
from docksim_drake.physics.relative_kinematics import CONTACT_GEOMETRY as G_
from docksim_drake.model.scenario import NumericalScenario
from docksim_drake.systems.hunt_crossley_contact import CONTACT_FORCE as F_
from docksim_drake.report.verification.measure import (
    head_on_impact,
    named_scenario,
    normal_relative_velocity,
    parabolic_peak,
    run_scenario,
    step_series,
    zero_crossing,
)
from docksim_drake.report.verification.rows import CaseResult, make_row

KEY, TITLE = "hertz", "Hertz impact"

# The gates (docs/physics.md §7).
HERTZ_TOLERANCE = 5e-3  # δ_max, F_max, contact duration: 0.5 %.
HERTZ_RESTITUTION_TOLERANCE = 1e-3  # e = 1 within 0.1 %.
STIFFNESS_TOLERANCE = 1e-9  # f_n / δ^1.5 against the Hertz stiffness of docs/physics.md §4.2.


# ---------------------------------------------------------------------------
# Independent references (from the formulas of docs/physics.md, not from docksim_drake).


def reference_stiffness(scenario: NumericalScenario) -> float:
    """K_c = (4/3) E* sqrt(R_p), 1/E* = (1−ν_p²)/E_p + (1−ν_d²)/E_d (docs/physics.md §4.2) [N/m^1.5]."""
    if scenario.contact.stiffness is not None:
        return float(scenario.contact.stiffness)
    p, d = scenario.probe.material, scenario.drogue.material
    inv = (1.0 - p.poisson_ratio**2) / p.youngs_modulus + (1.0 - d.poisson_ratio**2) / d.youngs_modulus
    return 4.0 / 3.0 / inv * math.sqrt(scenario.probe.tip_radius)


# Contact duration of an undamped Hertz impact: T = c δ_max / v0 with
# c = 2 ∫₀¹ (1 − x^{5/2})^{−1/2} dx = (4/5) B(2/5, 1/2) = 2.94325… (docs/physics.md §7's 2.9433).
HERTZ_DURATION_FACTOR = 0.8 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)


def hertz_reference(K: float, m: float, v0: float) -> tuple[float, float, float]:
    """(δ_max [m], F_max [N], duration [s]) of an undamped Hertz impact (docs/physics.md §7)."""
    delta_max = (5.0 * m * v0**2 / (4.0 * K)) ** 0.4
    return delta_max, K * delta_max**1.5, HERTZ_DURATION_FACTOR * delta_max / v0


def hertz_pulse(n: int = 3001) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The universal undamped Hertz pulse: x = δ/δ_max against τ = t v0/δ_max, from
    x'' = −(5/4) x^{3/2}, x(0) = 0, x'(0) = 1 (fixed-step RK4, for the plots only).
    Returns (τ, x, F/F_max = x^{3/2})."""
    tau_end = HERTZ_DURATION_FACTOR
    h = tau_end / (n - 1)
    f = lambda x: -1.25 * max(x, 0.0) ** 1.5  # noqa: E731
    tau, xs = np.linspace(0.0, tau_end, n), np.zeros(n)
    x, u = 0.0, 1.0
    for i in range(1, n):
        k1x, k1u = u, f(x)
        k2x, k2u = u + 0.5 * h * k1u, f(x + 0.5 * h * k1x)
        k3x, k3u = u + 0.5 * h * k2u, f(x + 0.5 * h * k2x)
        k4x, k4u = u + h * k3u, f(x + h * k3x)
        x += h / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x)
        u += h / 6.0 * (k1u + 2 * k2u + 2 * k3u + k4u)
        xs[i] = x
    xs = np.clip(xs, 0.0, None)
    return tau, xs, xs**1.5


# ---------------------------------------------------------------------------
# The case.


def case_hertz(quick: bool) -> CaseResult:
    key = KEY
    speeds = (0.05, 0.2) if quick else (0.05, 0.1, 0.2)
    rows, curves = [], []
    base = named_scenario("HeadOn")
    m_c, m_t = base.chaser.mass, base.target.mass
    m = m_c * m_t / (m_c + m_t)
    K = reference_stiffness(base)
    offsets = []
    for v0 in speeds:
        run = run_scenario(head_on_impact(v0, **{"contact.damping": "none"}), f"HeadOn v0={v0}")
        t, g, info = run.t_step, run.geometry_step, run.force_step
        pen = g[:, G_["penetration"]]
        intervals = contact_intervals(pen)
        if len(intervals) != 1:
            raise RuntimeError(f"v0 = {v0}: expected one impact, got {len(intervals)}")
        k0, k1 = intervals[0]
        if k0 == 0 or k1 == len(t) - 1:
            raise RuntimeError(f"v0 = {v0}: the run does not cover the whole impact")
        kp = k0 + int(np.argmax(pen[k0 : k1 + 1]))
        n_W = g[kp, G_["n_W"]]
        # Effective mass m_c m_t/(m_c + m_t) needs the line of action through both CoMs.
        p_WC = g[kp, G_["p_WC"]]
        series = step_series(run)
        for body in BODIES:
            r = series[f"{body}_position_W"][kp] - p_WC
            offsets.append(float(np.linalg.norm(np.cross(r, n_W))))
        w_max = max(float(np.abs(series[f"{b}_angular_velocity_W"]).max()) for b in BODIES)
        if max(offsets) > 1e-9 or w_max > 1e-9:
            raise RuntimeError(f"v0 = {v0}: the contact force does not pass through both CoMs (offset {max(offsets):.3g} m)")
        delta_ref, force_ref, duration_ref = hertz_reference(K, m, v0)
        delta_max, _ = parabolic_peak(t[k0 - 1 : k1 + 2], pen[k0 - 1 : k1 + 2])
        fn = info[:, F_["normal_force"]]
        force_max, _ = parabolic_peak(t[k0 - 1 : k1 + 2], fn[k0 - 1 : k1 + 2])
        t_on, t_off = zero_crossing(t, pen, k0 - 1), zero_crossing(t, pen, k1)
        v_in = normal_relative_velocity(run, k0 - 1, n_W)
        v_out = normal_relative_velocity(run, k1 + 1, n_W)
        e = -v_out / v_in
        label = f"v0 = {v0:g} m/s"
        ref = "Hertz formula of docs/physics.md §7, m = m_c m_t/(m_c + m_t)"
        rows += [
            make_row(key, f"max penetration δ_max, {label}", delta_ref, delta_max, HERTZ_TOLERANCE, unit="m", reference=ref,
                     note="parabola through the three step samples around the maximum"),
            make_row(key, f"peak normal force F_max, {label}", force_ref, force_max, HERTZ_TOLERANCE, unit="N", reference=ref,
                     note="parabola through the three step samples around the maximum"),
            make_row(key, f"contact duration, {label}", duration_ref, t_off - t_on, HERTZ_TOLERANCE, unit="s",
                     reference=f"{HERTZ_DURATION_FACTOR:.5f} δ_max/v0 (exact Beta-function constant)",
                     note="zero crossings of δ interpolated between steps"),
            make_row(key, f"restitution −v_out/v_in, {label}", 1.0, e, HERTZ_RESTITUTION_TOLERANCE,
                     reference="1 (no damping)", note="normal relative velocity at the last step before and first after contact"),
        ]
        if v0 == speeds[0]:
            rows.append(
                make_row(key, "stiffness f_n/δ^1.5 at the deepest step", K, fn[kp] / pen[kp] ** 1.5, STIFFNESS_TOLERANCE,
                         unit="N/m^1.5", reference="docs/physics.md §4.2: (4/3) E* sqrt(R_p) from the two materials")
            )
        curves.append((v0, t[k0 - 1 : k1 + 2] - t_on, pen[k0 - 1 : k1 + 2], fn[k0 - 1 : k1 + 2], delta_ref, force_ref))

    fig, (ax1, ax2) = new_figure(11.0, 4.2, cols=2)
    tau, x, f = hertz_pulse()
    for i, (v0, tt, dd, ff, dref, fref) in enumerate(curves):
        c = SERIES_COLORS[i]
        d_line = np.linspace(0.0, dref, 200)
        ax1.plot(np.clip(dd, 0, None) * 1e3, ff, "o", ms=3.5, color=c, label=f"simulated, v0 = {v0:g} m/s")
        ax1.plot(d_line * 1e3, K * d_line**1.5, color="k", lw=0.9)
        ax2.plot(tt * v0 / dref, ff / fref, "o", ms=3, color=c, label=f"v0 = {v0:g} m/s")
    ax1.plot([], [], color="k", lw=0.9, label="analytic K_c δ^1.5")
    ax1.set(xlabel="penetration δ [mm]", ylabel="normal force f_n [N]", title="Force–penetration (loading and unloading)")
    ax1.legend(fontsize=8)
    ax2.plot(tau, f, "k-", lw=1.2, label="Hertz solution")
    ax2.set(xlabel="t v0 / δ_max", ylabel="f_n / F_max", title="Normalised pulse: every speed on the Hertz solution")
    ax2.legend(fontsize=8)
    return CaseResult(
        key,
        TITLE,
        "The numerical diagram reproduces the closed-form Hertz impact of a sphere on a plane (docs/physics.md §7) "
        "for the effective mass of the two free spacecraft: the stiffness it applies is the Hertz stiffness of "
        "docs/physics.md §4.2, and "
        "maximum penetration, peak force, contact duration and the restitution of 1 follow.",
        [
            f"Scenario HeadOn (both CoMs and the tip on the drogue axis; checked: the line of action passes within "
            f"{max(offsets):.1e} m of both CoMs and neither body rotates), stop_on_docking false, damping and friction "
            f"none, approach speeds {', '.join(f'{v:g}' for v in speeds)} m/s, default integrator (runge_kutta3, "
            "accuracy 1e-6, max step 0.02 s).",
            f"m = m_c m_t/(m_c + m_t) = {m:.4f} kg, K_c = {K:.6g} N/m^1.5 from the materials (docs/physics.md §4.2).",
            "δ_max and F_max: vertex of the parabola through the largest per-step sample and its two neighbours "
            "(the raw step maximum is within ~2e-5 of it at these settings). Contact duration: the two zero "
            "crossings of δ, interpolated linearly between steps (δ is linear in time at both ends of the pulse). "
            "Restitution: normal relative velocity at the last free-flight step before and the first after contact.",
            f"Tolerances: 0.5 % on δ_max, F_max and duration, 0.1 % on e (docs/physics.md §7); {STIFFNESS_TOLERANCE:g} on K_c.",
        ],
        rows,
        png(fig),
    )

