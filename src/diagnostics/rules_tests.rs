//! The classification on synthetic histories whose regime is known by
//! construction.

use super::*;
use crate::diagnostics::classify::Health;
use crate::diagnostics::series::Snapshot;
use std::f64::consts::PI;

fn ctx(horizontal: bool) -> ClassifyContext {
    ClassifyContext {
        channel_height_um: 10.0,
        h_um: 0.15625,
        contact_reach_um: 2.0 * 0.15625,
        horizontal,
        health: Health {
            status: "completed".into(),
            ..Default::default()
        },
    }
}

/// A series sampled every 0.01 ms to `end` ms from y(t), angle(t), omega(t).
fn series(
    name: &str,
    end: f64,
    y: impl Fn(f64) -> f64,
    a: impl Fn(f64) -> f64,
    w: impl Fn(f64) -> f64,
) -> BodySeries {
    let mut s = BodySeries::new(name);
    let n = (end / 0.01).round() as usize;
    for i in 0..=n {
        let t = i as f64 * 0.01;
        s.time_ms.push(t);
        s.x_um.push(5.0 + 60.0 * t);
        s.y_um.push(y(t));
        s.angle_deg.push(a(t));
        s.area_um2.push(20.0);
        s.vx_m_s.push(0.06);
        s.vy_m_s.push(0.0);
        s.omega_rad_s.push(w(t));
    }
    s
}

fn ellipse(cx: f64, cy: f64, a: f64, b: f64, tilt: f64, bulge: f64) -> Vec<[f64; 2]> {
    // `bulge` > 0 fattens the upper half: an up-down asymmetric outline.
    (0..76)
        .map(|k| {
            let s = 2.0 * PI * k as f64 / 76.0;
            let (x, mut y) = (a * s.cos(), b * s.sin());
            if y > 0.0 {
                y *= 1.0 + bulge;
            }
            [
                cx + x * tilt.cos() - y * tilt.sin(),
                cy + x * tilt.sin() + y * tilt.cos(),
            ]
        })
        .collect()
}

fn with_shapes(mut s: BodySeries, f: impl Fn(f64) -> Vec<[f64; 2]>) -> BodySeries {
    let end = s.end_ms();
    let mut t = 0.0;
    while t <= end + 1e-9 {
        s.shapes.push(Snapshot {
            time_ms: t,
            nodes_um: f(t),
        });
        t += 1.0;
    }
    s
}

#[test]
fn a_symmetric_cup_on_the_centreline_is_a_parachute() {
    let s = series(
        "cell0",
        30.0,
        |t| 5.0 + 0.3 * (-t).exp(),
        |t| 90.0 - 45.0 * (-t).exp(),
        |_| 0.0,
    );
    let s = with_shapes(s, |_| ellipse(0.0, 5.0, 2.0, 2.9, 0.0, 0.0));
    let c = classify(&s, &ctx(false));
    assert_eq!(c.outcome, Outcome::Parachute, "{c:?}");
    assert!(c.settled);
}

#[test]
fn an_asymmetric_tank_treading_cell_off_the_centreline_is_a_slipper() {
    let s = series("cell0", 30.0, |_| 5.3, |_| 38.0, |_| -60.0);
    let s = with_shapes(s, |_| ellipse(0.0, 5.3, 3.8, 1.1, 0.66, 0.4));
    let c = classify(&s, &ctx(false));
    eprintln!("{:?}", c.metrics);
    assert_eq!(c.outcome, Outcome::Slipper, "{c:?}");
    // 60 rad/s over 10 ms: 0.0955 turns, recovered exactly by construction
    // (a linear angle): measured 6.9e-17 (5 ulp). Bound 3e-15 (~200 ulp) for
    // the rounding of the window's difference; one sample off gives 1e-4.
    assert!(
        (c.metrics["turns_last_10ms"] + 0.6 / (2.0 * PI)).abs() < 3e-15,
        "{c:?}"
    );
}

#[test]
fn a_decaying_inclination_is_a_damped_oscillation_with_its_factor() {
    // Factor 0.98 per half-cycle of 2.5 ms, still 20 deg at the end.
    let lam = 0.98f64.ln() / 1.25;
    let s = series(
        "cell0",
        60.0,
        |t| 5.0 + 0.1 * (2.0 * PI * t / 2.5).sin(),
        |t| 38.0 + 60.0 * (lam * t).exp() * (2.0 * PI * t / 2.5).cos(),
        |_| 0.0,
    );
    let c = classify(&s, &ctx(false));
    eprintln!("{:?}", c.metrics);
    assert_eq!(c.outcome, Outcome::DampedOscillation, "{c:?}");
    // Recovered exactly by construction (every extremum at the same phase
    // of the sampling): measured 0 and 0. Bounds of a few hundred ulp (2e-14
    // = 180 ulp of 0.98, 1e-13 = 225 ulp of 2.5) for the rounding of the
    // fit and of other libm exp and cos; a wrong pairing gives O(1e-2).
    assert!((c.metrics["decay_factor"] - 0.98).abs() < 2e-14, "{c:?}");
    assert!((c.metrics["period_ms"] - 2.5).abs() < 1e-13, "{c:?}");
}

#[test]
fn a_body_along_the_flow_crossing_the_centreline_is_snaking() {
    let s = series(
        "cell0",
        40.0,
        |t| 5.0 + 0.4 * (2.0 * PI * t / 3.5).sin(),
        |t| 25.0 * (2.0 * PI * t / 3.5).cos(),
        |_| 0.0,
    );
    let c = classify(&s, &ctx(false));
    assert_eq!(c.outcome, Outcome::Snaking, "{c:?}");
}

#[test]
fn a_tilted_steady_oscillation_is_sustained() {
    let s = series(
        "cell0",
        80.0,
        |t| 10.0 + 0.25 * (2.0 * PI * t / 12.3).sin(),
        |t| 32.0 + 10.0 * (2.0 * PI * t / 12.3).cos(),
        |_| 0.0,
    );
    let mut c = ctx(false);
    c.channel_height_um = 20.0;
    let c = classify(&s, &c);
    assert_eq!(c.outcome, Outcome::SustainedOscillation, "{c:?}");
}

#[test]
fn a_particle_whose_oscillation_grows_breaks_away_and_tumbles() {
    // Growth 0.02 / ms from 0.05 um: |y - 5| passes 0.5 um at
    // ln(10) / 0.02 = 115 ms, but it goes on crossing the centreline until
    // its downward crossing at 132 ms, then sits at 3.6 um turning at 0.25
    // turns per ms: it broke away at 132 ms (the first sample beyond 0.5 um
    // after its last crossing).
    let y = |t: f64| {
        if t < 132.0 {
            5.0 + 0.05 * (0.02 * t).exp() * (2.0 * PI * t / 8.0).sin()
        } else {
            3.6
        }
    };
    let a = |t: f64| {
        if t < 132.0 {
            45.0
        } else {
            45.0 - 90.0 * (t - 132.0)
        }
    };
    let s = series("particle0", 300.0, y, a, |_| 0.0);
    let c = classify(&s, &ctx(false));
    eprintln!("{:?}", c.metrics);
    assert_eq!(c.outcome, Outcome::Tumbling, "{c:?}");
    let b = c.metrics["breakaway_ms"];
    assert!((b - 132.0).abs() < 0.011, "{c:?}");
    // Recovered exactly by construction: measured growth 2.7e-17 (8 ulp of
    // 0.02), tumble rate 0 and height 1.6e-13 um (the rounding of a mean over
    // the window's ~6000 samples). Bounds 1e-15 (~290 ulp), 1e-14 (~180 ulp
    // of 0.25) and 2e-12 um (~13x, a mean's rounding grows with the count);
    // a wrong window or fit gives O(1e-3) or more.
    assert!(
        (c.metrics["height_growth_rate_per_ms"] - 0.02).abs() < 1e-15,
        "{c:?}"
    );
    assert!(
        (c.metrics["tumble_rate_turns_per_ms"] - 0.25).abs() < 1e-14,
        "{c:?}"
    );
    assert!(
        (c.metrics["equilibrium_height_um"] - 3.6).abs() < 2e-12,
        "{c:?}"
    );
}

#[test]
fn a_held_particle_whose_angle_stops_is_constrained_settled() {
    let s = series(
        "particle0",
        200.0,
        |_| 5.0,
        |t| 4.0 + 41.0 * (-t / 20.0).exp(),
        |_| 0.0,
    );
    let c = classify(&s, &ctx(true));
    eprintln!("{:?}", c.metrics);
    assert_eq!(c.outcome, Outcome::ConstrainedSettled, "{c:?}");
    assert!((c.metrics["settled_angle_deg"] - 4.0).abs() < 0.01, "{c:?}");
}

#[test]
fn an_unfinished_run_is_incomplete_and_a_wall_contact_is_flagged() {
    let s = series("cell0", 10.0, |_| 5.0, |_| 90.0, |_| 0.0);
    let mut c = ctx(false);
    c.health.status = "diverged".into();
    c.health.min_wall_gap_um = Some(0.1);
    let r = classify(&s, &c);
    assert_eq!(r.outcome, Outcome::Incomplete);
    assert!(
        r.description.contains("within 0.10 um of a wall"),
        "{}",
        r.description
    );
    let empty = BodySeries::new("cell0");
    assert_eq!(classify(&empty, &ctx(false)).outcome, Outcome::Incomplete);
}

#[test]
fn a_run_too_short_to_show_a_settled_state_is_unsettled() {
    // Steady from the start, but only 5 ms long.
    let s = series("particle0", 5.0, |_| 5.0, |_| 30.0, |_| 0.0);
    let c = classify(&s, &ctx(true));
    assert_eq!(c.outcome, Outcome::Unsettled, "{c:?}");
    assert!(c.description.contains("too short"));
}

/// Breakaway is leaving the centreline for good, not a grown oscillation:
/// amplitude 0.55 um (above the 0.5 um threshold) still crossing every
/// 2.6 ms, as `particle-center-elliptic` at 185–263 ms: none; the same,
/// then from its downward crossing at 200.2 ms drifting down at 0.05 um/ms
/// to 3.6 um: that crossing and the first sample beyond 0.5 um after it
/// (210.2 ms); the same drift from 273.0 ms (beyond 0.5 um 17 ms before
/// the end of the run): too recent, none.
#[test]
fn breakaway_needs_no_later_crossing() {
    let t: Vec<f64> = (0..=30000).map(|i| i as f64 * 0.01).collect();
    let osc = |t: f64| 5.0 + 0.55 * (2.0 * PI * t / 5.2).sin();
    let y: Vec<f64> = t.iter().map(|&t| osc(t)).collect();
    assert_eq!(breakaway_time(&t, &y, 5.0), None);
    // Downward crossings at 5.2 (m + 1/2) ms: 200.2 (m = 38), 273.0 (m = 52).
    let drift = |t0: f64| {
        move |t: f64| {
            if t < t0 {
                osc(t)
            } else {
                (5.0 - (t - t0) * 0.05).max(3.6)
            }
        }
    };
    let y: Vec<f64> = t.iter().map(|&t| drift(200.2)(t)).collect();
    let (cross, b) = breakaway_time(&t, &y, 5.0).unwrap();
    assert!((cross - 200.2).abs() <= 0.011, "{cross}");
    assert!((b - 210.2).abs() <= 0.011, "{b}");
    let y: Vec<f64> = t.iter().map(|&t| drift(273.0)(t)).collect();
    assert_eq!(breakaway_time(&t, &y, 5.0), None);
}

/// A tumbling particle's height swings within each half-turn (0.34 um
/// here, as `particle-offcenter-elliptic`'s 0.33): settled is the
/// half-turn-mean height standing still, not the swing. Turning at 0.25
/// turns/ms (2 ms per half-turn) about 3.7 um: settled, at 3.7 um (the
/// sine integrates to zero over each whole half-turn). The same drifting up
/// at 0.0015 um/ms (the elliptic body's migration at 100–170 ms): not
/// settled, the drift read between the first and last thirds of the 60 ms
/// window's 30 half-turns, 20 half-turns (40 ms) apart: 0.06 um; the
/// height the time mean over 240–300 ms, 3.4 + 0.0015 x 270 um. Bounds
/// 1e-12 um (rounding; the trapezoidal means are exact for the linear
/// drift, and the sine's trapezoidal sums over 200 samples per half-turn
/// cancel). The window's plain mean, the old reading, has no drift and
/// called the first case unsettled (range 0.34 um). Clockwise the same.
#[test]
fn a_tumbling_particle_settles_when_its_half_turn_mean_height_stops() {
    for dir in [1.0, -1.0] {
        let a = move |t: f64| 30.0 + dir * 90.0 * t;
        let swing = move |t: f64| 0.17 * (2.0 * PI * (a(t) - 30.0) / 180.0).sin();
        let s = series("particle0", 300.0, |t| 3.7 + swing(t), a, |_| 0.0);
        let c = classify(&s, &ctx(false));
        assert_eq!(c.outcome, Outcome::Tumbling, "{c:?}");
        assert!(c.settled, "{c:?}");
        assert!(c.description.contains("settled"), "{}", c.description);
        eprintln!(
            "fixed: height - 3.7 = {:e}, drift {:e}",
            c.metrics["equilibrium_height_um"] - 3.7,
            c.metrics["height_drift_um"]
        );
        assert!(
            (c.metrics["equilibrium_height_um"] - 3.7).abs() < 1e-12,
            "{c:?}"
        );
        assert!(c.metrics["height_drift_um"].abs() < 1e-12, "{c:?}");
        assert!(c.metrics["height_range_um"] > 0.3, "{c:?}");

        let s = series(
            "particle0",
            300.0,
            |t| 3.4 + 0.0015 * t + swing(t),
            a,
            |_| 0.0,
        );
        let c = classify(&s, &ctx(false));
        assert_eq!(c.outcome, Outcome::Tumbling, "{c:?}");
        assert!(!c.settled, "{c:?}");
        let mean = 3.4 + 0.0015 * 270.0;
        eprintln!(
            "drifting: drift - 0.06 = {:e}, height - mean = {:e}",
            c.metrics["height_drift_um"] - 0.06,
            c.metrics["equilibrium_height_um"] - mean
        );
        assert!((c.metrics["height_drift_um"] - 0.06).abs() < 1e-12, "{c:?}");
        assert!(
            (c.metrics["equilibrium_height_um"] - mean).abs() < 1e-12,
            "{c:?}"
        );
        assert!(
            c.description.contains("drifting +0.060"),
            "{}",
            c.description
        );
    }
}

/// The pieces' time means.
fn means(t: &[f64], a: &[f64], y: &[f64], period: f64) -> Vec<f64> {
    oscillation::period_pieces(t, a, y, period)
        .iter()
        .map(|p| p.mean)
        .collect()
}

#[test]
fn period_means_take_whole_turns_one_way_only() {
    // t = 0..10, angle 10 t deg, y = t, period 30 deg: pieces [0, 3], [3, 6],
    // [6, 9] whole, [9, 10] partial and left out; y linear, so the
    // trapezoidal means are exact: 1.5, 4.5, 7.5 (to rounding).
    let close = |got: Vec<f64>, want: &[f64]| {
        assert_eq!(got.len(), want.len(), "{got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-14, "{got:?} against {want:?}");
        }
    };
    let t: Vec<f64> = (0..=10).map(|i| i as f64).collect();
    let a: Vec<f64> = t.iter().map(|x| 10.0 * x).collect();
    close(means(&t, &a, &t, 30.0), &[1.5, 4.5, 7.5]);
    let down: Vec<f64> = a.iter().map(|x| -x).collect();
    close(means(&t, &down, &t, 30.0), &[1.5, 4.5, 7.5]);
    // Boundaries between samples, several in one interval: angle 0, 70,
    // 140 at t = 0, 1, 2 crosses 30, 60, 90, 120 deg at t = 3/7, 6/7, 9/7,
    // 12/7; y = t: four whole pieces, means 3/14, 9/14, 15/14, 21/14.
    close(
        means(&t[..3], &[0.0, 70.0, 140.0], &t[..3], 30.0),
        &[3.0 / 14.0, 9.0 / 14.0, 15.0 / 14.0, 21.0 / 14.0],
    );
    // A swing back, or a non-finite sample: nothing.
    let back = [0.0, 20.0, 40.0, 20.0, 0.0];
    assert!(means(&t[..5], &back, &t[..5], 30.0).is_empty());
    let mut holed = a.clone();
    holed[5] = f64::NAN;
    assert!(means(&t, &holed, &t, 30.0).is_empty());
}

/// A tumbling rate from whole half-turns: the angle turns unevenly within
/// each half-turn (as the biconcave body's fast flips near the wall),
/// `180 (tau + 0.9 sin(2 pi tau) / (2 pi))` with `tau = t / 3.4137 ms` (not a
/// whole number of samples), so the
/// angle turned in a fixed 10 ms window is off by up to 52 deg of 529 (10 %)
/// with the window's phase; over whole half-turns the rate is 0.5 / 3.4137
/// turns/ms at the start and the end, to the linear interpolation of the
/// half-turn ends between samples 0.01 ms apart (bound 2e-5 relative).
#[test]
fn a_tumbling_rate_counts_whole_half_turns() {
    let a = |t: f64| {
        let tau = t / 3.4137;
        45.0 + 180.0 * (tau + 0.9 * (2.0 * PI * tau).sin() / (2.0 * PI))
    };
    let s = series("particle0", 123.4, |_| 3.8, a, |_| 0.0);
    let c = classify(&s, &ctx(false));
    assert_eq!(c.outcome, Outcome::Tumbling, "{c:?}");
    let want = 0.5 / 3.4137;
    for k in ["tumble_rate_turns_per_ms", "tumble_rate_early_turns_per_ms"] {
        let got = c.metrics[k];
        eprintln!(
            "{k}: {got} against {want} ({:.1e} relative)",
            got / want - 1.0
        );
        assert!((got / want - 1.0).abs() < 2e-5, "{k} {got} {c:?}");
    }
    // The fixed-window reading this replaces, at the end: angle turned in
    // the last 10 ms over 10 ms.
    let old = (a(123.4) - a(113.4)) / 360.0 / 10.0;
    eprintln!(
        "fixed window at the end: {old} ({:.1e} relative)",
        old / want - 1.0
    );
}

/// A slow orbit (`i22-offc-biconcave-h2-y3.88`: 0.051 turns/ms, a half-turn
/// every 9.8 ms) in a 40 ms run: a fixed 8 ms window sees 147 deg of
/// turning, and the run was called unsettled. The window widens to the
/// second half (20 ms, two whole half-turns): tumbling, too few half-turns
/// to read a drift (not settled), the height the two half-turns' mean,
/// 4.56 um to the interpolation of their ends between samples (1e-11;
/// bound 1e-9 um: the sine swing of 0.3 um cancels over each), where the
/// second half's plain mean weighs 0.04 half-turn of swing (0.0022 um off).
#[test]
fn a_slow_orbit_is_tumbling_with_its_half_turn_height() {
    let rate = 0.051 * 360.0;
    let a = move |t: f64| 30.0 - rate * t;
    let y = move |t: f64| 4.56 + 0.3 * (2.0 * PI * (30.0 - a(t)) / 180.0).sin();
    let s = series("particle0", 40.0, y, a, |_| 0.0);
    let c = classify(&s, &ctx(false));
    assert_eq!(c.outcome, Outcome::Tumbling, "{c:?}");
    assert!(!c.settled, "{c:?}");
    assert!(!c.metrics.contains_key("height_drift_um"), "{c:?}");
    assert!((c.metrics["window_ms"] - 20.0).abs() < 1e-9, "{c:?}");
    let h = c.metrics["equilibrium_height_um"];
    let plain = c.metrics["height_mean_um"];
    eprintln!(
        "half-turn height - 4.56 = {:e}, plain mean - 4.56 = {:e}",
        h - 4.56,
        plain - 4.56
    );
    assert!((h - 4.56).abs() < 1e-9, "{c:?}");
    assert!((plain - 4.56).abs() > 1e-3, "{c:?}");
}

/// A steady slow drift in a short window is not settled: 0.14 turns/ms
/// (a half-turn every 3.57 ms) in a 70 ms run, the height falling 5e-4
/// um/ms under a 0.3 um swing. The window (25 ms, 7 half-turns) sees a
/// drift of 0.008 um between its thirds, under the 0.01 um of the height
/// criterion alone, but a rate of 5e-4 um/ms, above the 1e-4 a settled
/// height allows: tumbling, not settled, the rate the drift's (bound 1e-9
/// um/ms: the trapezoidal means are exact for the linear part and the
/// swing cancels over each whole half-turn to the interpolated ends).
#[test]
fn a_slow_steady_drift_is_not_settled() {
    let rate = 0.14 * 360.0;
    let a = move |t: f64| 10.0 - rate * t;
    let y = move |t: f64| 3.89 - 5e-4 * t + 0.3 * (2.0 * PI * (10.0 - a(t)) / 180.0).sin();
    let s = series("particle0", 70.0, y, a, |_| 0.0);
    let c = classify(&s, &ctx(false));
    assert_eq!(c.outcome, Outcome::Tumbling, "{c:?}");
    let (d, r) = (
        c.metrics["height_drift_um"],
        c.metrics["height_drift_um_per_ms"],
    );
    eprintln!("drift {d}, rate {r} (rate + 5e-4 = {:e})", r + 5e-4);
    assert!(d.abs() < 0.01, "{c:?}");
    assert!((r + 5e-4).abs() < 1e-9, "{c:?}");
    assert!(!c.settled, "{c:?}");
}
