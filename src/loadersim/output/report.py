"""Self-contained HTML reports of result directories (plan, sweep, simulation).

A result directory holds ``summary.json`` (with ``kind`` and ``title``, and
optionally ``figures``: a list of ``[file, caption]``) and PNG figures. The report
is one HTML file with the figures embedded (base64), the key figures as tables and
the whole summary below them: it can be mailed or archived on its own.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

from ..errors import InputError
from ._files import write_atomic

__all__ = ["render_report", "write_report"]

_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
td, th { border: 1px solid #ddd; padding: 3px 8px; text-align: left; vertical-align: top; }
th { background: #f4f4f4; } .num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1em 0; } figcaption { font-size: 0.9em; color: #555; }
img { max-width: 100%; } .bad { color: #b00; font-weight: bold; } .ok { color: #070; }
pre { background: #f8f8f8; padding: 1em; overflow-x: auto; font-size: 0.8em; }
"""


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, list) and all(isinstance(x, int | float) for x in v) and len(v) <= 8:
        return ", ".join(_fmt(x) for x in v)
    if v is None:
        return "-"
    return html.escape(str(v))


def _table(rows) -> str:
    body = "".join(
        f"<tr><th>{html.escape(str(k))}</th><td class='num'>{_fmt(v)}</td></tr>" for k, v in rows
    )
    return f"<table>{body}</table>"


def _flatten(d: dict, prefix: str = "") -> list[tuple[str, object]]:
    out = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.extend(_flatten(v, key + "."))
        elif isinstance(v, list) and v and isinstance(v[0], dict | list) and len(v) > 8:
            out.append((key, f"({len(v)} entries, see summary.json)"))
        else:
            out.append((key, v))
    return out


def _key_rows(summary: dict) -> list[tuple[str, object]]:
    """The figures a reader looks for first, by kind of result."""
    kind = summary.get("kind")
    rows = []
    if kind == "plan":
        m = summary["metrics"]
        p = m["pearson"]
        rows += [
            ("cut-off f_gr [Hz]", m["options"]["f_gr_hz"]),
            ("filter", m["options"]["filter"]),
            ("washout [Hz]", m["options"]["washout_hz"]),
            ("scale factor", m["scale"]),
            ("corr(omega_x, sd4): roll rate, lateral actuator", p["p_roll_sd4"]),
            ("corr(omega_y, sd1): pitch rate, rear actuator", p["p_pitch_sd1"]),
            ("the paper's p1 = corr(omega_x, sd1)", p["p1_paper"]),
            ("the paper's p4 = corr(omega_y, sd4)", p["p4_paper"]),
        ]
        if "power_coefficients" in m:
            rows.append(
                (
                    "power coefficient eta (median |N|), actuators 1, 4",
                    m["power_coefficients"]["eta"],
                )
            )
        rows += [
            ("median |N| [W]", m["power_W"]["median_abs"]),
            ("peak |rate| [m/s]", m["peaks"]["speed_m_s"]),
            ("peak |force| [N]", m["peaks"]["force_N"]),
            ("peak |power| [W]", m["peaks"]["power_W"]),
            (
                "roll, pitch range [deg]",
                [m["peaks"]["roll_range_deg"], m["peaks"]["pitch_range_deg"]],
            ),
            ("RMS error of (omega_x, omega_y) [rad/s]", m["fidelity"]["rms_error"]),
            ("delay of (omega_x, omega_y) [s]", m["fidelity"]["delay_s"]),
            ("within the design's limits", m["within_limits"]),
        ]
    elif kind == "simulation":
        m = summary["metrics"]
        st = summary.get("settings", {})
        rows += [
            ("feed-forward", st.get("feedforward")),
            ("RMS tracking error of s1, s4 [m]", m["rms_error_m"]),
            ("max tracking error of s1, s4 [m]", m["max_error_m"]),
            ("RMS error of roll, pitch [deg]", m["rms_error_q_deg"]),
            ("peak |force| [N]", m["peak_force_N"]),
            ("peak |power| [W]", m["peak_power_W"]),
            ("time in force saturation [s]", m["saturation_time_s"]),
            ("time at the end stops [s]", m["end_stop_time_s"]),
        ]
        if "feedforward_rms_error_ratio" in summary:
            rows.append(
                ("RMS error without / with feed-forward", summary["feedforward_rms_error_ratio"])
            )
    elif kind == "sweep":
        s = summary["sweep"]
        rows += [
            (
                "cut-offs [Hz]",
                f"{len(s['f_gr_hz'])} from {s['f_gr_hz'][0]:g} to {s['f_gr_hz'][-1]:g}",
            ),
            ("highest cut-off within every limit [Hz]", s["recommended_f_gr_hz"]),
            ("washout [Hz]", s["options"]["washout_hz"]),
            ("filter", s["options"]["filter"]),
        ]
    return rows


def _resampled_line(r: dict) -> str:
    """One sentence on how the input log was resampled (its ``resampled`` record)."""
    return (
        f"Resampled onto {r['fs_hz']:.6g} Hz by {r['method']} ({r['reason']}; "
        f"max |dt - 1/fs| = {r['max_abs_dt_error_s']:.3g} s)"
    )


def render_report(directory) -> str:
    """The HTML report of one result directory, as a string."""
    d = Path(directory)
    path = d / "summary.json"
    if not path.is_file():
        raise InputError(
            f"{d}: no summary.json; give a directory written by loadersim plan, sweep or simulate"
        )
    try:
        summary = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from None
    title = summary.get("title") or f"loadersim {summary.get('kind', 'result')}"
    figures = summary.get("figures") or [[p.name, p.stem] for p in sorted(d.glob("*.png"))]
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if summary.get("source"):
        parts.append(f"<p>Input: {html.escape(str(summary['source']))}</p>")
    if summary.get("resampled"):
        parts.append(f"<p>{html.escape(_resampled_line(summary['resampled']))}</p>")
    key = _key_rows(summary)
    if key:
        parts += ["<h2>Key figures</h2>", _table(key)]
    viol = summary.get("metrics", {}).get("violations") if summary.get("kind") == "plan" else None
    if viol:
        parts.append(f"<p class='bad'>{len(viol)} violation(s) of the design's limits:</p><ul>")
        parts += [
            f"<li>actuator {v['actuator']} {v['kind']}: {v['peak']:.4g} beyond {v['limit']:.4g}, "
            f"t = {v['t_start']:.3f} ... {v['t_end']:.3f} s</li>"
            for v in viol[:50]
        ]
        parts.append("</ul>")
    if summary.get("comparison"):
        parts.append("<h2>Beside the paper</h2>")
        parts.append(_table([(r[0], r[1]) for r in summary["comparison"]]))
    parts.append("<h2>Figures</h2>")
    for name, caption in figures:
        png = d / name
        if not png.is_file():
            continue
        data = base64.b64encode(png.read_bytes()).decode("ascii")
        parts.append(
            f"<figure><img alt='{html.escape(caption)}' src='data:image/png;base64,{data}'>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
    parts += ["<h2>All figures of the summary</h2>", _table(_flatten(summary))]
    parts.append("<p>Written by loadersim.</p></body></html>")
    return "\n".join(parts)


def write_report(directories, out) -> Path:
    """Write one HTML page for one or more result directories (atomically)."""
    dirs = [directories] if isinstance(directories, str | Path) else list(directories)
    bodies = [render_report(d) for d in dirs]
    if len(bodies) == 1:
        page = bodies[0]
    else:
        inner = [b.split("<body>", 1)[1].rsplit("</body>", 1)[0] for b in bodies]
        head = bodies[0].split("<body>", 1)[0]
        page = head + "<body>" + "<hr>".join(inner) + "</body></html>"
    return write_atomic(out, lambda p: p.write_text(page, encoding="utf-8"))
