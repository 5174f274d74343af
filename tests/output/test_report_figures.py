"""Issue 12, points 13-14: readable time figures (a zoomed window beside each long trace,
the feed-forward error on its own scale, a visible plan path, the plan's own ranges) and
an HTML report that says what it holds (title, contents, units, the terminal's labels)."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from matplotlib.colors import to_rgba

from loadersim.motion.cablog import CabLog
from loadersim.output.figures import ZOOM_S, close
from loadersim.output.report import render_page, render_report
from loadersim.output.report_tables import unit_of


def _log(duration_s: float = 12.0):
    """Roll and pitch rates well inside the workspace, one burst at t = 9 s (the largest
    demand by construction: a 0.6 rad/s Gaussian pulse over a 0.2 rad/s sine)."""
    t = np.arange(int(duration_s * 100)) / 100.0
    om = np.zeros((t.size, 3))
    om[:, 0] = 0.2 * np.sin(2 * np.pi * 0.7 * t) + 0.6 * np.exp(-(((t - 9.0) / 0.15) ** 2))
    om[:, 1] = 0.15 * np.sin(2 * np.pi * 1.1 * t)
    return CabLog(t=t, omega=om, acc=np.zeros_like(om))


@pytest.fixture(scope="module")
def plan7(mech):
    from loadersim.planning.planner import plan

    return plan(mech, _log(), f_gr=7.0)


@pytest.fixture(scope="module")
def runs(mech, plan7):
    from loadersim.control.controller import Controller
    from loadersim.control.servo import compare_feedforward

    ctl = Controller.from_bandwidth(mech, 5.0, 1.0, fs=500.0)
    return compare_feedforward(mech, plan7, ctl)


def _check_zoom(fig, t, key):
    """Two columns; every zoom axis spans ZOOM_S centred on the sample of largest |key|
    (the stated rule), recomputed here from the arrays."""
    axes = np.array(fig.axes).reshape(-1, 2)
    i = int(np.argmax(np.abs(key).reshape(len(t), -1).max(axis=1)))
    for ax in axes[:, 1]:
        lo, hi = ax.get_xlim()
        assert hi - lo == pytest.approx(ZOOM_S, abs=1e-9)
        assert lo <= t[i] <= hi
        assert (lo + hi) / 2 == pytest.approx(np.clip(t[i], t[0] + 2, t[-1] - 2), abs=1e-9)
    assert f"t = {t[i]:.2f} s" in axes[0, 1].get_title()
    return axes


def test_plan_inputs_zoom_on_the_largest_demand(plan7):
    fig = plan7.plot("inputs")
    axes = _check_zoom(fig, plan7.t, plan7.omega_demand)
    assert axes.shape == (2, 2)
    # The burst at 9 s of _log is the largest demand (by construction).
    assert abs(axes[0, 1].get_xlim()[0] + ZOOM_S / 2 - 9.0) < 0.1
    close(fig)


@pytest.mark.slow
@pytest.mark.parametrize("kind,rows", [("tracking", 4), ("forces", 2), ("error", 4)])
def test_simulation_figures_zoom(runs, kind, rows):
    ff, pd = runs
    fig = ff.plot(kind, compare=pd) if kind == "error" else ff.plot(kind)
    axes = _check_zoom(fig, ff.t, ff.sd_des)
    assert axes.shape == (rows, 2)
    close(fig)


@pytest.mark.slow
def test_feedforward_error_on_its_own_axis(runs):
    ff, pd = runs
    fig = ff.plot("error", compare=pd)
    axes = np.array(fig.axes).reshape(-1, 2)
    labels = [ax.get_ylabel() for ax in axes[:, 0]]
    assert labels == [
        "e1 (FF+PD) [mm]",
        "e1 (PD) [mm]",
        "e4 (FF+PD) [mm]",
        "e4 (PD) [mm]",
    ]
    # Each panel holds one run's line, so each has its own scale: the PD error is
    # larger than the FF+PD one (the feed-forward's purpose), and so is its axis.
    for j in (0, 2):
        assert len(axes[j, 0].lines) == 1
        span_ff = np.ptp(axes[j, 0].get_ylim())
        span_pd = np.ptp(axes[j + 1, 0].get_ylim())
        assert span_pd > 2 * span_ff
    close(fig)


def test_path_legend_and_the_plans_ranges(plan7):
    fig = plan7.plot("path")
    ax = fig.axes[0]
    leg = ax.get_legend()
    texts = [t.get_text() for t in leg.get_texts()]
    handles = dict(zip(texts, leg.legend_handles, strict=True))
    assert to_rgba(handles["plan"].get_color())[:3] != (1.0, 1.0, 1.0)
    rng = np.rad2deg(np.ptp(plan7.q, axis=0))  # the plan's own peak to peak [deg]
    mine = [t for t in texts if t.startswith("this plan's ranges")]
    assert mine == [
        f"this plan's ranges: roll {rng[0]:.2f} deg, pitch {rng[1]:.2f} deg peak to peak"
    ]
    # The paper's 12.6 and 10.6 deg (shared/reference-design.md), labelled as the paper's.
    assert any(
        t.startswith("the paper's measured ranges: roll 12.60 deg, pitch 10.60") for t in texts
    )
    close(fig)


# ------------------------------------------------------------------ the report


@pytest.fixture(scope="module")
def saved(tmp_path_factory, mech, plan7, runs):
    from loadersim.planning.sweep import sweep

    d = tmp_path_factory.mktemp("results")
    (d / "plan").mkdir()
    plan7.save(d / "plan", series=False)
    ff, pd = runs
    ff.save(d / "sim", pd, title="Servo simulation of plan", series=False)
    (d / "sweep").mkdir()
    sweep(mech, _log(), [3.0, 7.0], workers=1).save(d / "sweep")
    return d


def _title(page: str) -> str:
    return re.search(r"<h1>(.*?)</h1>", page).group(1)


@pytest.mark.slow
def test_title_says_what_the_report_holds(saved):
    assert (
        _title(render_report(saved / "plan")) == "loadersim report: plan"
    )  # a log without a source
    assert _title(render_report(saved / "sweep")).startswith("loadersim report: cut-off sweep")
    assert _title(render_report(saved / "sim")) == "loadersim report: Servo simulation of plan"
    both = render_page([saved / "sweep", saved / "plan"])
    assert _title(both) == "loadersim report: cut-off sweep; plan"
    assert _title(render_page([saved / "plan"], title="mine")) == "mine"


@pytest.mark.slow
def test_contents_anchors_resolve(saved):
    page = render_page([saved / "sweep", saved / "plan", saved / "sim"])
    links = re.findall(r"href='#([^']+)'", page)
    ids = set(re.findall(r"id='([^']+)'", page))
    assert len(links) >= 12 and set(links) <= ids
    assert len(set(links)) == len(links)


@pytest.mark.slow
def test_sweep_filter_is_named(saved):
    page = render_report(saved / "sweep")
    assert "<th>filter</th><td class='num'>Butterworth order 4, zero-phase" in page
    assert "<th>filter</th><td class='num'>none" not in page


@pytest.mark.slow
def test_appendix_collapsible_with_units(saved):
    page = render_report(saved / "plan")
    assert "<details id='r1-plan-appendix'>" in page
    appendix = page.split("<details", 1)[1]
    assert "metrics.peaks.speed [m/s]" in appendix and "metrics.peaks.force [N]" in appendix
    keys = re.findall(r"<th>([^<]*)</th>", appendix.split("</details>")[0])
    # Every unit suffix rendered as [unit]: no key is left ending in one.
    assert keys and not [k for k in keys if k.endswith(("_m_s", "_N", "_W", "_hz", "_deg"))]


@pytest.mark.parametrize(
    "key,want",
    [
        ("metrics.peaks.speed_m_s", ("metrics.peaks.speed", "m/s")),
        ("metrics.power_W.median_abs", ("metrics.power.median_abs", "W")),
        ("settings.control_rate_hz", ("settings.control_rate", "Hz")),
        ("rms_error_rad_s", ("rms_error", "rad/s")),
        ("kind", ("kind", "")),
    ],
)
def test_unit_of(key, want):
    assert unit_of(key) == want


@pytest.mark.slow
def test_simulation_section_as_the_terminal(saved, capsys):
    from loadersim.cli.servo import print_simulation

    summary = json.loads((saved / "sim" / "summary.json").read_text())
    print_simulation(summary)
    printed = capsys.readouterr().out
    page = render_report(saved / "sim")
    m = summary["metrics"]
    # The terminal's label and number, in mm (1e3 x the metres of summary.json).
    for label, value in (
        ("RMS error [mm]", m["rms_error_m"][0]),
        ("max |error| [mm]", m["max_error_m"][1]),
    ):
        assert label in printed
        assert f"{1e3 * value:.4f}" in printed
        assert re.search(
            rf"<th>{re.escape(label.replace('|', '|'))}</th>.*?{1e3 * value:.4f}", page
        )
    assert "RMS error without feed-forward [mm]" in page
    assert "RMS error without / with feed-forward [-]" in page
    assert "[m]</th>" not in page.split("<details")[0]
