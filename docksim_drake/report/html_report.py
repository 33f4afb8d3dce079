"""Self-contained HTML reports with embedded figures: what the run report
(`docksim_drake/report/run_report.py`, report.html) and the verification report
(`docksim_drake/report/verification/render.py`, verification.html) share.

Figures: the plot style (`PLOT_RC`, applied by `plot_style()`), the figure factory
(`new_figure`, matplotlib's Agg canvas directly: no pyplot, no global backend switch),
PNG encoding (`png`) and the colours.  Pages: the stylesheet, escaping, number
formatting, embedded images (data: URIs, so a page loads nothing from elsewhere) and
the page skeleton (`page`).  Each report adds only its own markup and CSS.
"""

from __future__ import annotations

import base64
import html
import io
from typing import Iterable, Optional, Sequence

import numpy as np

DPI = 110  # Resolution of every PNG [dots per inch].

# The matplotlib rc both reports draw in (see plot_style()).
PLOT_RC = {
    "font.size": 9.5,
    "axes.titlesize": 10.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.fontsize": 8.5,
    "legend.framealpha": 0.85,
    "savefig.dpi": DPI,
    "path.simplify": True,
}

AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")  # x, y, z, as Drake's triads.
# Distinct series (speeds, laws, contacts), in the order they are used.
SERIES_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#e377c2")


def plot_style():
    """Context manager: draw figures in the reports' style (`PLOT_RC`)."""
    import matplotlib

    return matplotlib.rc_context(PLOT_RC)


def new_figure(
    width: float,
    height: float,
    rows: int = 1,
    cols: int = 1,
    *,
    margins: Optional[tuple[float, float, float, float]] = None,
    sharex: bool = False,
):
    """A Figure of `width` × `height` inches on an Agg canvas and its axes, a flat array
    in row order.  `margins` = (left, right, bottom, top) in inches fix the layout
    (constrained layout costs more time than drawing a simple figure); None lets
    matplotlib's constrained layout place the axes.  `sharex` shares x down a column."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout=None if margins else "constrained")
    FigureCanvasAgg(fig)
    if margins:
        left, right, bottom, top = margins
        fig.subplots_adjust(
            left=left / width, right=1.0 - right / width, bottom=bottom / height, top=1.0 - top / height,
            hspace=0.35 if rows > 1 else 0.2, wspace=0.3,
        )
    axes = fig.subplots(rows, cols, sharex=sharex and cols == 1, squeeze=False)
    return fig, axes.ravel()


def png(fig) -> bytes:
    """The figure as PNG bytes at `DPI`."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


# ---------------------------------------------------------------------------
# HTML.

# The stylesheet every report starts from; a report appends the CSS of its own markup.
BASE_CSS = """
body { font-family: -apple-system, 'Segoe UI', Roboto, Helvetica, Arial, sans-serif; color: #1d232a; margin: 0;
       line-height: 1.45; background: #ffffff; }
main { max-width: 1220px; margin: 0 auto; padding: 24px 32px 64px; }
h1 { font-size: 1.6em; margin: 0 0 0.2em; }
h2 { margin: 1.8em 0 0.4em; font-size: 1.3em; border-bottom: 1px solid #d0d7de; padding-bottom: 0.2em; }
table { border-collapse: collapse; margin: 0.6em 0 1em; font-size: 0.92em; }
th, td { border: 1px solid #d0d7de; padding: 0.3em 0.6em; vertical-align: top; text-align: left; }
th { background: #f3f5f7; font-weight: 600; }
td.num { text-align: right; white-space: nowrap; font-variant-numeric: tabular-nums; }
.meta { color: #57606a; font-size: 0.92em; }
.small { color: #57606a; font-size: 0.88em; }
pre { background: #f6f8fa; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
img { max-width: 100%; }
"""


def esc(x) -> str:
    """`x` as HTML text (quotes escaped too, so it may stand in an attribute)."""
    return html.escape(str(x))


def num(v, digits: int = 4, zero: float = 1e-9) -> str:
    """A number for an HTML table: `digits` significant digits, thin-space thousands
    from 10⁴ to 10⁹, ×10<sup>n</sup> for very small or large values, 0 below `zero` in
    magnitude (float noise such as a 1e-13 mm range of a planar run), — for None."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    v = float(v)
    if abs(v) < zero:
        return "0"
    if 1e4 <= abs(v) < 1e9:
        return f"{v:,.0f}".replace(",", "\u2009")
    text = f"{v:.{digits}g}"
    if "e" in text:
        m, e = text.split("e")
        return f"{m}×10<sup>{int(e)}</sup>"
    return text


def sig(v, digits: int = 6) -> str:
    """A number as plain text with `digits` significant digits (whole numbers below
    10⁶ as integers, exponent notation where %g uses it), — for None; for the
    terminal and for tables whose digits must show where two values differ."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    v = float(v)
    if v == 0.0:
        return "0"
    if v.is_integer() and abs(v) < 1e6:
        return str(int(v))
    return f"{v:.{digits}g}"


def sci(v) -> str:
    """An error or other small magnitude as plain text, 3 digits in exponent form, — for None."""
    return "—" if v is None else ("0" if v == 0 else f"{v:.2e}")


def png_data_uri(data: bytes) -> str:
    """A PNG as a data: URI, so a page embeds it."""
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def img(data: bytes, alt: str, css_class: Optional[str] = None) -> str:
    """An <img> element showing the PNG `data`, embedded."""
    cls = f' class="{esc(css_class)}"' if css_class else ""
    return f'<img alt="{esc(alt)}" src="{png_data_uri(data)}"{cls}>'


def table(header: Sequence[str], rows: Iterable[str], *, numeric: Iterable[int] = (), css_class: Optional[str] = None) -> list[str]:
    """A table's lines: the header cells (text), of which the columns `numeric` are
    right-aligned numbers, and the rows, already rendered as <tr> elements."""
    numeric = set(numeric)
    cells = "".join(f"<th class='num'>{esc(h)}</th>" if i in numeric else f"<th>{esc(h)}</th>" for i, h in enumerate(header))
    cls = f" class='{esc(css_class)}'" if css_class else ""
    return [f"<table{cls}><tr>{cells}</tr>", *rows, "</table>"]


def page(title: str, body: Iterable[str], css: str = "") -> str:
    """A whole self-contained HTML document: `title` (text), the `body` lines (HTML)
    inside <main>, and `css` after `BASE_CSS`."""
    return "\n".join(
        [
            "<!DOCTYPE html>",
            "<html lang='en'><head><meta charset='utf-8'>",
            f"<title>{esc(title)}</title>",
            f"<style>{BASE_CSS}{css}</style></head><body><main>",
            *body,
            "</main></body></html>",
        ]
    ) + "\n"


# ---------------------------------------------------------------------------
# The lateral coordinate of the meridian plots (run report, HIL section).


def lateral_coordinate(p_D: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """Signed lateral coordinate ±ρ of points in D, the unit direction u in the
    (y_D, z_D) plane whose side gives the sign, and whether the points lie in the
    x_D–u plane (a planar run).  For a run in the x–y plane, u = +y_D and the
    coordinate equals y_D."""
    yz = p_D[:, 1:3]
    rho = np.hypot(yz[:, 0], yz[:, 1])
    if not np.any(rho > 0.0):
        return rho, np.array([1.0, 0.0]), True
    _, _, Vt = np.linalg.svd(yz, full_matrices=False)
    u = Vt[0]
    if u[np.argmax(np.abs(u))] < 0.0:
        u = -u
    along = yz @ u
    across = yz @ np.array([-u[1], u[0]])
    side = np.where(along < 0.0, -1.0, 1.0)
    planar = bool(np.max(np.abs(across)) <= 1e-6)
    return side * rho, u, planar


def lateral_label(u: np.ndarray, planar: bool) -> str:
    if planar and abs(u[0]) > 1.0 - 1e-9:
        return "y_D, lateral (= ±ρ; z_D = 0) [mm]"
    return f"±ρ = ±√(y_D² + z_D²), sign of u·(y_D, z_D), u = ({u[0]:.2f}, {u[1]:.2f}) [mm]"
