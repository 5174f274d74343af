"""Motion planning (``loadersim.planning.planner``, ``metrics``, ``sweep``), by property.

Expected values come from analytic trajectories (a platform motion chosen first,
its log derived exactly), the trapezoidal rule's known error order, the
Butterworth filter's defined gain at its cut-off, and the library's own dynamics
applied to the plan's columns.
"""

from __future__ import annotations

import numpy as np
import pytest

from loadersim import InputError, WorkspaceError, inverse_dynamics, jacobian_omega
from loadersim._core._csv import read_columns
from loadersim.motion.cablog import CabLog
from loadersim.planning.metrics import delay, pearson_matrix
from loadersim.planning.planner import PlanOptions, lowpass, plan, plan_from_rates, washout
from loadersim.planning.sweep import parse_cutoffs, sweep

F0 = 0.5  # Hz, the trajectory of the acceptance item
A_ROLL, A_PITCH = np.deg2rad(5.0), np.deg2rad(4.0)


def _trajectory(fs: float, duration: float = 4.0):
    """q(t) = (A sin(w t), A' sin(w t) + A'/2 sin(2 w t)) from q(0) = 0, and the log it gives.

    The log's rates are the platform's, exactly: omega_x = roll_dot,
    omega_y = pitch_dot cos(roll) (R = Rx(roll) Ry(pitch), docs/conventions.md).
    """
    t = np.arange(round(duration * fs) + 1) / fs
    w = 2 * np.pi * F0
    roll = A_ROLL * np.sin(w * t)
    pitch = A_PITCH * (np.sin(w * t) + 0.5 * np.sin(2 * w * t))
    rd = A_ROLL * w * np.cos(w * t)
    pd = A_PITCH * w * (np.cos(w * t) + np.cos(2 * w * t))
    omega = np.stack([rd, pd * np.cos(roll), pd * np.sin(roll)], axis=-1)
    log = CabLog(t=t, omega=omega, acc=np.zeros_like(omega), source="analytic")
    return log, np.stack([roll, pitch], axis=-1)


EXACT = {"f_gr": None, "washout": False}


def test_recovers_a_known_trajectory_at_the_order_of_the_scheme(mech):
    """Filter and washout off: the planner integrates the rates by the trapezoidal rule.

    Its error is O(h^2): halving the step divides it by about 4. At 1 kHz on a 0.5 Hz
    trajectory it must be below 1e-6 rad (issue 5); the trapezoidal error bound
    h^2 T max|q'''| / 12 ~ 1e-6 * 4 * 0.3 / 12 ~ 1e-7 rad says it is.
    """
    err = {}
    for fs in (500.0, 1000.0):
        log, q = _trajectory(fs)
        p = plan(mech, log, **EXACT)
        err[fs] = np.abs(p.q - q).max()
        s_err = np.abs(p.s - mech.inverse(q)).max()
        assert s_err <= 1e-6 * 1.0  # lengths move by less than ~1 m per rad
    assert err[1000.0] < 1e-6
    assert 3.5 < err[500.0] / err[1000.0] < 4.5  # second order: ratio 4


def test_plan_columns_are_consistent(mech, tmp_path):
    """plan.csv read back: F = inverse_dynamics(s, sd, sdd); sd, sdd are the derivatives of
    s; omega = J_omega(s) sd.

    The columns are written at full precision (round trip), so the forces agree to
    rounding (1e-9 relative). sd and sdd are exact derivatives of the plan's s only up
    to the trapezoidal rule and the second-order central differences it uses: at
    200 Hz and motion up to ~8 Hz that is ~(2 pi 8 / 200)^2 / 6 ~ 1 % of the
    signal; checked at 2 %, against the RMS of each signal.
    """
    log, _ = _trajectory(200.0, duration=10.0)
    p = plan(mech, log, f_gr=7.0)
    p.to_csv(tmp_path / "plan.csv")
    c = read_columns(tmp_path / "plan.csv")
    for name, col in p.columns().items():
        np.testing.assert_array_equal(c[name], col)  # bit for bit
    s = np.stack([c["s1"], c["s4"]], -1)
    sd = np.stack([c["sd1"], c["sd4"]], -1)
    sdd = np.stack([c["sdd1"], c["sdd4"]], -1)
    F = np.stack([c["F1"], c["F4"]], -1)
    np.testing.assert_allclose(inverse_dynamics(mech, s, sd, sdd), F, rtol=1e-9, atol=1e-6)
    h = 1.0 / p.fs
    for x, dx in ((s, sd), (sd, sdd)):
        fd = (x[2:] - x[:-2]) / (2 * h)
        rms = np.sqrt((dx[1:-1] ** 2).mean(axis=0))
        assert np.all(np.abs(fd - dx[1:-1]).max(axis=0) <= 0.02 * rms)
    w = np.einsum("nij,nj->ni", jacobian_omega(mech, s), sd)
    om = np.stack([c["omega_x"], c["omega_y"], c["omega_z"]], -1)
    np.testing.assert_allclose(om, w, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.stack([c["N1"], c["N4"]], -1), F * sd, rtol=1e-15)


def test_lowpass_gain_at_the_cutoff_and_phase():
    """Butterworth: |H(f_gr)| = 1/sqrt(2) by definition; forward-backward squares it (1/2)
    and has zero phase; the causal filter delays."""
    fs, fg = 200.0, 5.0
    t = np.arange(20000) / fs
    x = np.sin(2 * np.pi * fg * t)[:, None]
    mid = slice(4000, 16000)  # away from the start-up and end transients
    y0 = lowpass(x, fs, fg, zero_phase=True)[:, 0]
    y1 = lowpass(x, fs, fg, zero_phase=False)[:, 0]
    # Amplitude from the RMS of whole periods: 2e-3 covers the end effects left.
    assert np.sqrt(2) * np.sqrt((y0[mid] ** 2).mean()) == pytest.approx(0.5, abs=2e-3)
    assert np.sqrt(2) * np.sqrt((y1[mid] ** 2).mean()) == pytest.approx(2**-0.5, abs=2e-3)
    assert abs(delay(x[mid, 0], y0[mid], fs)) < 1e-3
    assert delay(x[mid, 0], y1[mid], fs) > 0.01


def test_washout_is_trapezoidal_and_returns_to_the_middle():
    fs = 100.0
    rng = np.random.default_rng(5)
    u = rng.normal(size=3000) + 0.3  # with a constant rate bias
    for corner in (None, 0.2):
        ang, rate = washout(u, fs, corner)
        # The trapezoidal rule links the two outputs exactly (rounding ~1e-15).
        np.testing.assert_allclose(np.diff(ang), (rate[1:] + rate[:-1]) / (2 * fs), atol=1e-12)
    # A constant rate: with the washout the angle returns to 0 (second-order high-pass
    # on the rate); without it, it grows as the integral.
    step = np.ones(6000)
    ang, _ = washout(step, fs, 0.2)
    assert abs(ang[-1]) < 1e-6 and ang.max() > 0.1
    assert washout(step, fs, None)[0][-1] == pytest.approx(5999 / fs)


def test_pearson_matrix_is_the_correlation_of_the_pairs(rng):
    w = rng.normal(size=(500, 2))
    v = rng.normal(size=(500, 2)) + w[:, ::-1]
    P = pearson_matrix(w, v)
    np.testing.assert_allclose(P, np.corrcoef(w.T, v.T)[:2, 2:], atol=1e-14)


def test_the_dominant_pairs_are_roll_with_s4_and_pitch_with_s1(mech):
    """Eq. 3.2: h1 = y_p / r1y, actuator 1 drives the pitch and actuator 4 the roll.

    Roll and pitch rates at 1.3 and 2.1 Hz over 10 s (whole periods of both, so the
    demands are uncorrelated): the cross pairs, the paper's p1 and p4, stay small.
    """
    t = np.arange(2000) / 200.0
    om = np.zeros((t.size, 3))
    om[:, 0] = 0.6 * np.sin(2 * np.pi * 1.3 * t)
    om[:, 1] = 0.4 * np.sin(2 * np.pi * 2.1 * t)
    log = CabLog(t=t, omega=om, acc=np.zeros_like(om))
    m = plan(mech, log, f_gr=7.0).metrics()
    assert m["pearson"]["p_roll_sd4"] > 0.99 and m["pearson"]["p_pitch_sd1"] > 0.99
    assert abs(m["pearson"]["p1_paper"]) < 0.2 and abs(m["pearson"]["p4_paper"]) < 0.2


def _log_at(fs, amp, duration=6.0, f=2.0):
    t = np.arange(int(duration * fs)) / fs
    w = 2 * np.pi * f
    om = np.zeros((t.size, 3))
    om[:, 0] = amp * np.sin(w * t)
    om[:, 1] = 0.5 * amp * np.cos(w * t)
    return CabLog(t=t, omega=om, acc=np.zeros_like(om), source="sine")


def test_violations_are_reported_scaled_or_clipped(mech):
    """A 2 Hz roll rate of 3.5 rad/s needs about 3.5 / 1.99 = 1.8 m/s of actuator 4
    (Eq. 3.3 at the middle: omega_x = 1.99 rad/m sd4), beyond its 1 m/s; its angle
    amplitude 3.5 / (2 pi 2) = 0.28 rad = 16 deg is beyond the roll range too."""
    lg = _log_at(200.0, 0.9)  # 0.9 rad/s: 0.46 m/s and 4.1 deg, inside every limit
    assert not plan(mech, lg).violations
    big = _log_at(200.0, 3.5)
    with pytest.raises(WorkspaceError, match="leaves the workspace at t ="):
        plan(mech, big)
    p = plan(mech, big, on_limit="scale")
    assert 0.2 < p.scale < 1.0 and not p.violations
    # The scale found is the largest within 2^-16: a bit more violates a limit (leaving
    # the strokes raises; a speed or force limit is reported).
    try:
        over = plan_from_rates(mech, big.t, big.omega[:, :2] * (p.scale + 2e-3), PlanOptions())
    except WorkspaceError:
        pass
    else:
        assert over.violations
    c = plan(mech, big, on_limit="clip")
    assert c.clipped.any()
    st = mech.stroke
    assert np.all((c.s >= st[:, 0] - 1e-12) & (c.s <= st[:, 1] + 1e-12))
    assert np.abs(c.sd).max() <= mech.speed_max.max() * (1 + 1e-9)


def test_speed_violations_have_spans(mech):
    """A fast, small motion: 8 Hz, 3 rad/s of roll rate: 1.5 m/s, but only 3.4 deg."""
    lg = _log_at(400.0, 3.0, f=8.0)
    lg.omega[:, 1] = 0.0  # roll only: actuator 4 alone moves
    p = plan(mech, lg, f_gr=None)
    speed = [v for v in p.violations if v.kind == "speed"]
    assert speed and all(v.actuator == 4 for v in speed)
    assert all(v.peak > v.limit and v.t_end >= v.t_start for v in speed)
    # About 2 spans a period (each half wave), 8 periods a second, 6 s.
    assert 60 < len(speed) < 120
    assert "actuator 4 speed" in str(speed[0])


@pytest.mark.parametrize(
    ("kw", "needle"),
    [
        ({"f_gr": 150.0}, "Nyquist"),
        ({"f_gr": 0.0}, "Nyquist"),
        ({"f_gr": -2.0}, "Nyquist"),
        ({"on_limit": "ignore"}, "on_limit"),
        ({"order": 0}, "order"),
        ({"washout_hz": -0.1}, "washout"),
        ({"bogus": 1}, "unknown planning option"),
    ],
)
def test_bad_options_raise_input_errors(mech, kw, needle):
    lg = _log_at(200.0, 0.5)
    with pytest.raises(InputError, match=needle):
        plan(mech, lg, **kw)


def test_non_uniform_time_base_is_refused(mech):
    lg = _log_at(200.0, 0.5)
    t = lg.t.copy()
    t[100:] += 0.002
    with pytest.raises(InputError, match="uniform"):
        plan_from_rates(mech, t, lg.omega[:, :2])


def test_sweep_eta_tends_to_one_and_recommends_within_limits(mech):
    """eta = median|N(f_gr)| / median|N(no filter)| -> 1 as f_gr approaches the content's
    top: a 2 Hz motion is untouched by a 40 Hz filter to ~1e-6 (Butterworth order 4:
    1 - |H(2 Hz)| = (2/40)^8 / 2), hence 1e-3 for the noisy median."""
    lg = _log_at(200.0, 0.9)
    sw = sweep(mech, lg, [1.5, 2.5, 40.0, 80.0], workers=1)
    assert sw.eta[-1] == pytest.approx([1.0, 1.0], abs=1e-3)
    # Below the content the power falls: at 1.5 Hz the zero-phase order-4 filter passes
    # |H(2 Hz)|^2 = 1 / (1 + (2/1.5)^8) = 9 % of the 2 Hz amplitude, at 2.5 Hz 86 %.
    assert np.all(sw.eta[0] < sw.eta[1]) and np.all(sw.eta[1] < sw.eta[2])
    assert np.all(sw.eta[0] < 0.2)
    assert sw.recommended_f_gr == 80.0
    assert sw.as_dict()["f_gr_hz"] == [1.5, 2.5, 40.0, 80.0]


def test_sweep_results_do_not_depend_on_the_workers(mech):
    lg = _log_at(200.0, 0.9)
    a = sweep(mech, lg, [1.0, 3.0, 5.0, 7.0], workers=1)
    b = sweep(mech, lg, [1.0, 3.0, 5.0, 7.0], workers=2)
    np.testing.assert_array_equal(a.eta, b.eta)
    np.testing.assert_array_equal(a.pearson, b.pearson)


def _multisine_log(rng, fs: float = 200.0, n: int = 4000) -> CabLog:
    """Roll and pitch rates of five sines each (0.7 ... 17 Hz, seeded random phases,
    amplitude falling as 1/sqrt(f)): 10 and 6 deg of range, inside every limit."""
    t = np.arange(n) / fs
    om = np.zeros((n, 3))
    for j, amp in enumerate((0.25, 0.15)):
        for f in (0.7, 1.9, 4.3, 9.1, 17.0):
            om[:, j] += amp / np.sqrt(f) * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    return CabLog(t=t, omega=om, acc=np.zeros_like(om), source="multisine")


def _fidelity_from_columns(p) -> tuple[np.ndarray, np.ndarray]:
    """(correlation, RMS error) per axis recomputed from the plan's CSV columns with
    numpy.corrcoef and a direct RMS: the independent recomputation."""
    c = p.columns()
    corr, rms = [], []
    for w in ("omega_x", "omega_y"):
        corr.append(np.corrcoef(c[f"{w}_raw"], c[w])[0, 1])
        rms.append(np.sqrt(np.mean((c[w] - c[f"{w}_raw"]) ** 2)))
    return np.array(corr), np.array(rms)


def test_fidelity_is_the_platform_rates_against_the_raw_log(mech, rng):
    """Issue 12, point 12: the fidelity of a plan (its summary's RMS error of omega) and of
    the sweep's row at the same cut-off are one computation, and both equal numpy's
    corrcoef and a direct RMS of (omega_i - omega_i_raw) on the plan's columns. rtol
    1e-12: the sums run in another order over 4000 samples (rounding ~1e-15)."""
    log = _multisine_log(rng)
    fgs = [1.0, 3.0, 7.0]
    sw = sweep(mech, log, fgs, workers=1)
    for k, fg in enumerate(fgs):
        p = plan(mech, log, f_gr=fg)
        fid = p.metrics()["fidelity"]
        corr, rms = _fidelity_from_columns(p)
        np.testing.assert_allclose(fid["correlation"], corr, rtol=1e-12)
        np.testing.assert_allclose(fid["rms_error"], rms, rtol=1e-12)
        # The sweep's row is the plan's own figure, bit for bit (same plan, same function).
        np.testing.assert_array_equal(sw.fidelity_correlation[k], fid["correlation"])
        np.testing.assert_array_equal(sw.rms_error[k], fid["rms_error"])
    d = sw.as_dict()
    assert d["fidelity_correlation"] == sw.fidelity_correlation.tolist()
    assert d["rms_error_rad_s"] == sw.rms_error.tolist()
    # Fig. 6 draws the fidelity beside the Pearson coefficients: its second panel holds
    # the correlations, its third the RMS errors, per axis.
    fig = sw.plot("fig6")
    assert len(fig.axes) == 3
    np.testing.assert_array_equal(fig.axes[1].lines[1].get_ydata(), sw.fidelity_correlation[:, 1])
    np.testing.assert_array_equal(fig.axes[2].lines[0].get_ydata(), sw.rms_error[:, 0])


def test_fidelity_of_sines_is_the_washout_and_filter_response(mech):
    """The fidelity of a plan of sines, against the analytic steady state.

    The platform's rate is T(f) = H_w(f) G(f) times the log's, per sine: the washout on
    the rate H_w(s) = s^2 / (s^2 + 2 zeta w s + w^2) (w = 2 pi 0.1 Hz, zeta = 1) and the
    zero-phase Butterworth G(f) = 1 / (1 + (f / f_gr)^8) (order 4, doubled). So
    RMS error^2 = sum a_k^2 |T_k - 1|^2 / 2 and corr = sum a_k^2 Re T_k /
    sqrt(sum a_k^2 sum a_k^2 |T_k|^2). The washout starts at rest: its start-up
    transient (time constant 1 / w = 1.6 s) weighs as 1 / duration and adds, measured,
    0.4 % to the RMS error and 1.1 % to 1 - corr over 120 s (2.4 % and 6 % over 20 s):
    hence rtol 1 % and 2 %. (omega_y is planned through pitch_dot = omega_y / cos roll;
    with 4 deg of roll that is linear to 0.3 %, and inside those tolerances.)
    """
    fs, duration = 200.0, 120.0
    t = np.arange(round(duration * fs)) / fs
    sines = (((1.3, 0.6), (11.0, 0.05)), ((2.1, 0.4), (13.0, 0.05)))  # (f [Hz], a [rad/s])
    om = np.zeros((t.size, 3))
    for j, axis in enumerate(sines):
        for f, a in axis:
            om[:, j] += a * np.sin(2 * np.pi * f * t)
    log = CabLog(t=t, omega=om, acc=np.zeros_like(om), source="sines")
    w = 2 * np.pi * 0.1
    for f_gr in (3.0, 7.0, 20.0):
        fid = plan(mech, log, f_gr=f_gr).metrics()["fidelity"]
        for j, axis in enumerate(sines):
            f, a = np.array(axis).T
            s = 2j * np.pi * f
            T = s * s / (s * s + 2 * w * s + w * w) / (1 + (f / f_gr) ** 8)
            rms = np.sqrt(np.sum(a**2 * np.abs(T - 1) ** 2) / 2)
            corr = np.sum(a**2 * T.real) / np.sqrt(np.sum(a**2) * np.sum(a**2 * np.abs(T) ** 2))
            assert fid["rms_error"][j] == pytest.approx(rms, rel=0.01)
            assert 1 - fid["correlation"][j] == pytest.approx(1 - corr, rel=0.02)


def test_fidelity_is_exact_without_filter_and_washout(mech, rng):
    """With no filter and no washout, inside the limits, the platform performs the log's
    rates: omega_x = roll_dot = the raw omega_x, omega_y = (omega_y / cos roll) cos roll,
    so the correlation is 1 and the RMS error 0 to rounding (1e-12 of the log's RMS)."""
    log = _multisine_log(rng)
    p = plan(mech, log, f_gr=None, washout=False)
    assert not p.violations
    fid = p.metrics()["fidelity"]
    np.testing.assert_allclose(fid["correlation"], 1.0, atol=1e-12)
    assert np.all(np.array(fid["rms_error"]) <= 1e-12 * np.array(fid["rms_demand"]))
    # As the cut-off rises toward the Nyquist frequency (100 Hz) the fidelity rises to
    # that limit, monotonically. What 90 Hz leaves is the zero-phase filter's start and
    # end transients (up to 5e-4 rad/s in the first and last samples, measured; 5e-13
    # away from them): below 1e-4 of the log's RMS over the 4000 samples.
    fgs = [1.0, 3.0, 10.0, 30.0, 90.0]
    sw = sweep(mech, log, fgs, workers=1, washout=False)
    assert not any(sw.errors)
    assert np.all(np.diff(sw.fidelity_correlation, axis=0) > 0)
    assert np.all(np.diff(sw.rms_error, axis=0) < 0)
    np.testing.assert_allclose(sw.fidelity_correlation[-1], 1.0, atol=1e-6)
    assert np.all(sw.rms_error[-1] < 1e-4 * np.array(fid["rms_demand"]))


def test_lower_cutoffs_give_lower_fidelity_on_the_ride(mech):
    """On the default ride (20 s of it), with the default options (washout 0.1 Hz), a
    lower cut-off removes more of the log's own motion: the correlation falls and the
    RMS error rises per axis, while the Pearson coefficients (rates linked through the
    Jacobian) stay above 0.99 at every cut-off (the paper's flat Fig. 6)."""
    from loadersim.motion.ride import default_scenario, generate

    sc = default_scenario()
    ride = generate(20.0, sc.fs, sc.terrain_class, sc.speed, sc.seed, sc.params)
    sw = sweep(mech, ride, [0.5, 1.0, 2.0, 4.0, 7.0, 15.0], workers=1)
    assert not any(sw.errors)
    assert np.all(np.diff(sw.fidelity_correlation, axis=0) > 0)
    assert np.all(np.diff(sw.rms_error, axis=0) < 0)
    # Measured: 0.07, 0.09 at 0.5 Hz; 0.992, 0.991 at 15 Hz (the washout keeps the rest).
    assert np.all(sw.fidelity_correlation[0] < 0.2) and np.all(sw.fidelity_correlation[-1] > 0.98)
    assert np.all(np.abs(sw.pearson[:, [0, 1], [1, 0]]) > 0.99)


def test_parse_cutoffs():
    assert parse_cutoffs("0.5:2:0.5") == [0.5, 1.0, 1.5, 2.0]
    assert parse_cutoffs("0.5:20:0.5")[-1] == 20.0 and len(parse_cutoffs("0.5:20:0.5")) == 40
    assert parse_cutoffs("7, 3,10") == [7.0, 3.0, 10.0]
    for bad in ("a:b:c", "1:2", "5:1:1", "1:5:0", "-1,2", "", "nan"):
        with pytest.raises(InputError):
            parse_cutoffs(bad)
