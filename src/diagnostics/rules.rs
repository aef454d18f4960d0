//! The classification rules: from a body's series to an [`Outcome`] with its
//! numbers. Every threshold is a named constant here, with the reason.

use super::classify::{Classification, ClassifyContext, Outcome};
use super::oscillation::{self, integrate, mean_min_max};
use super::outline;
use super::series::{BodyKind, BodySeries};
use std::collections::BTreeMap;

/// The window for "the end state": the last 5 ms (the section-3.1 tables'
/// window), or 1.2 periods where the oscillation is slower, at most half
/// the run.
const END_WINDOW_MS: f64 = 5.0;
/// A run shorter than this cannot show a settled state (ms): the end
/// window must be a full one, after as long again.
const MIN_SETTLED_RUN_MS: f64 = 2.0 * END_WINDOW_MS;
/// Settled: the height moves less than this over the end window (um); the
/// section-3.1 tables' criterion (output noise is 1e-6 um).
const SETTLED_HEIGHT_UM: f64 = 0.01;
/// Settled: the inclination moves less than this (deg).
const SETTLED_ANGLE_DEG: f64 = 0.5;
/// Quasi-steady (a slow drift or a wobble well below a cell's size): the
/// shape is classified, `settled` stays false.
const QUASI_HEIGHT_UM: f64 = 0.05;
/// Quasi-steady inclination range (deg).
const QUASI_ANGLE_DEG: f64 = 2.0;
/// Long / short axis below this: the outline is round and its inclination
/// is not defined (s* = 0.9 parachutes are 5.43 x 5.36 um).
const ROUND_ASPECT: f64 = 1.05;
/// A symmetric cup: up-down asymmetry below this (parachutes measure
/// 0.000–0.017, slippers 0.06–0.25).
const SYMMETRIC_ASYMMETRY: f64 = 0.03;
/// On the centreline: |height - H/2| below this (um); the 10 k_b slipper
/// sits 0.012 um off it, so the shape, not the height, decides.
const CENTRED_UM: f64 = 0.05;
/// Tank-treading: the membrane turns more than this over the last 10 ms
/// (turns = int(omega dt) / 2 pi; parachutes 0.00, slippers 0.06–1.4).
const TANK_TREADING_TURNS: f64 = 0.03;
/// An oscillation: the last half-amplitude of the inclination above this
/// (deg; the output noise gives 0.01-deg wiggles).
const OSCILLATION_DEG: f64 = 0.25;
/// Sustained: the decay factor per half-cycle over the second half of the
/// run at least this (a factor 0.999 halves the amplitude in ~700
/// half-cycles, longer than any run).
const SUSTAINED_FACTOR: f64 = 0.999;
/// Snaking: the height's half-range over the end window above this (um),
/// across the centreline, with the body lying along the flow.
const SNAKING_HALF_RANGE_UM: f64 = 0.05;
/// Lying along the flow: |mean inclination| below this (deg).
const ALONG_FLOW_DEG: f64 = 20.0;
/// Vacillating-breathing: the long/short axis ratio varies by more than
/// this fraction over the end window's outlines.
const BREATHING_ASPECT_VARIATION: f64 = 0.1;
/// The second half's decay factor needs this many extrema (else the whole
/// run's is used: a 20 um channel's 13-ms period gives 2–3 in 15 ms).
const MIN_LATE_EXTREMA: usize = 5;
/// Tumbling rates are measured over this long at the start of the
/// tumbling and at the end (ms; 0.2–0.5 turns per ms: 2–5 turns).
const TUMBLE_RATE_WINDOW_MS: f64 = 10.0;
/// A particle broke away from the centreline: |height - H/2| above this (um)
/// after its last crossing of the centreline ...
const BREAKAWAY_UM: f64 = 0.5;
/// ... with at least this long (ms) of the run after it without crossing
/// back: more than two periods of the slowest centreline oscillation seen
/// (13 ms in the 20 um channel), so that a grown oscillation of amplitude
/// above `BREAKAWAY_UM` (`particle-center-elliptic`: 0.5–0.59 um at
/// 185–263 ms, crossing every 2.6–3.4 ms) is not taken for a breakaway.
const BREAKAWAY_CONFIRM_MS: f64 = 30.0;
/// A particle tumbles: it turns by more than this over the end window (deg).
const TUMBLING_DEG: f64 = 180.0;
/// A tumbling body's height repeats every half-turn (the particles are
/// point-symmetric), with a swing of 0.3–1 um within it (`particle-offcenter-*`):
/// its settled height is the mean over whole half-turns (deg).
const HALF_TURN_DEG: f64 = 180.0;
/// A tumbling body has settled only where its half-turn-mean height also
/// drifts slower than this (um/ms; 0.1 um in 1000 ms): in a short window a
/// steady drift stays under [`SETTLED_HEIGHT_UM`] (the 12.8 cells/um
/// off-centre biconcave body, `i22-offc-biconcave-h2-cycle`: 7e-4 um/ms,
/// 0.0097 um across a 24 ms window), while the settled runs drift 1e-5 to
/// 4e-5 (`particle-offcenter-elliptic` over its last 300 ms).
const SETTLED_DRIFT_UM_PER_MS: f64 = 1e-4;
/// The drift of a tumbling body's half-turn-mean height is read from this
/// many half-turns at least (thirds of the end window, 2 or more each).
const MIN_HALF_TURNS: usize = 6;

#[cfg(test)]
#[path = "rules_tests.rs"]
mod tests;

/// When a particle left the centreline `centre` (um) for good: the last
/// sample before its last crossing of it (where its oscillation ends) and
/// the first time after that at which `|y - centre|`
/// exceeds [`BREAKAWAY_UM`], if the run goes on [`BREAKAWAY_CONFIRM_MS`]
/// past it (times `t` in ms, heights `y` in um); `None` while it still
/// crosses or the excursion is too recent to tell.
pub fn breakaway_time(t: &[f64], y: &[f64], centre: f64) -> Option<(f64, f64)> {
    let end = *t.last()?;
    let side = |v: f64| (v - centre).signum();
    let last_crossing = (1..y.len())
        .rev()
        .find(|&i| side(y[i]) != side(y[i - 1]))
        .unwrap_or(0);
    let i = (last_crossing..y.len()).find(|&i| (y[i] - centre).abs() > BREAKAWAY_UM)?;
    (end - t[i] >= BREAKAWAY_CONFIRM_MS).then_some((t[last_crossing.saturating_sub(1)], t[i]))
}

/// Fold an axis angle into (-90, 90].
pub fn fold_axis_deg(a: f64) -> f64 {
    let mut a = a % 180.0;
    if a > 90.0 {
        a -= 180.0;
    }
    if a <= -90.0 {
        a += 180.0;
    }
    a
}

struct Metrics(BTreeMap<String, f64>);

impl Metrics {
    fn set(&mut self, k: &str, v: f64) {
        if v.is_finite() {
            self.0.insert(k.to_string(), v);
        }
    }
    fn opt(&mut self, k: &str, v: Option<f64>) {
        if let Some(v) = v {
            self.set(k, v);
        }
    }
}

/// Classify one body's series.
pub fn classify(s: &BodySeries, ctx: &ClassifyContext) -> Classification {
    let mut m = Metrics(BTreeMap::new());
    let (outcome, settled, description) = if s.len() < 3 {
        (
            Outcome::Incomplete,
            false,
            "fewer than 3 output rows".to_string(),
        )
    } else {
        let r = match s.kind {
            BodyKind::Cell => cell(s, ctx, &mut m),
            BodyKind::Particle => particle(s, ctx, &mut m),
        };
        let span = s.end_ms() - s.time_ms[0];
        if span < MIN_SETTLED_RUN_MS {
            // The numbers stay; no regime can be told from so short a run.
            (
                Outcome::Unsettled,
                false,
                format!("run too short to judge ({span:.1} ms < {MIN_SETTLED_RUN_MS} ms)"),
            )
        } else {
            r
        }
    };
    let incomplete = !matches!(ctx.health.status.as_str(), "completed" | "unknown");
    let (outcome, description) = if incomplete && outcome != Outcome::Incomplete {
        (
            Outcome::Incomplete,
            format!(
                "run {} at {:.1} ms; so far: {description}",
                ctx.health.status,
                s.end_ms()
            ),
        )
    } else {
        (outcome, description)
    };
    let mut description = description;
    let mut health = ctx.health.clone();
    if let Some(g) = ctx.health.min_wall_gap_um
        && g < ctx.contact_reach_um
    {
        health.wall_contact = true;
        description.push_str(&format!(
            "; came within {g:.2} um of a wall (< the contact reach {:.2} um = {:.2}h: wall forces decide there)",
            ctx.contact_reach_um,
            ctx.contact_reach_um / ctx.h_um
        ));
    }
    Classification {
        body: s.name.clone(),
        outcome,
        settled,
        metrics: m.0,
        health,
        description,
    }
}

/// The end window [t0, end] and its rows.
fn end_window(s: &BodySeries, period: Option<f64>) -> (f64, std::ops::Range<usize>) {
    let end = s.end_ms();
    let start = s.time_ms[0];
    let mut w = END_WINDOW_MS;
    if let Some(p) = period {
        w = w.max(1.2 * p);
    }
    let w = w.min(0.5 * (end - start)).max(0.0);
    (w, s.window(end - w, end))
}

fn cell(s: &BodySeries, ctx: &ClassifyContext, m: &mut Metrics) -> (Outcome, bool, String) {
    let t = &s.time_ms;
    let (t0, end) = (t[0], s.end_ms());
    let centre = 0.5 * ctx.channel_height_um;
    let whole = oscillation::fit(t, &s.angle_deg, t0 + 1.0, end);
    let late = Some(oscillation::fit(t, &s.angle_deg, 0.5 * (t0 + end), end))
        .filter(|f| f.extrema >= MIN_LATE_EXTREMA)
        .unwrap_or(whole);
    let oscillating = whole.extrema >= 3
        && late.last_half_amplitude.max(whole.last_half_amplitude) > OSCILLATION_DEG;
    let period = if oscillating { whole.period } else { None };
    let (w, win) = end_window(s, period);
    let (ym, ylo, yhi) = mean_min_max(&s.y_um[win.clone()]);
    let (am, alo, ahi) = mean_min_max(&s.angle_deg[win.clone()]);
    m.set("window_ms", w);
    m.set("height_mean_um", ym);
    m.set("height_range_um", yhi - ylo);
    m.set("offset_um", ym - centre);
    m.set("angle_mean_deg", fold_axis_deg(am));
    m.set("angle_range_deg", ahi - alo);
    m.set("final_height_um", *s.y_um.last().unwrap_or(&f64::NAN));
    m.set(
        "final_angle_deg",
        fold_axis_deg(*s.angle_deg.last().unwrap_or(&f64::NAN)),
    );
    if oscillating {
        m.opt("decay_factor", whole.factor);
        m.opt("period_ms", whole.period);
        m.opt("decay_factor_late", late.factor);
        m.set("first_half_amplitude_deg", whole.first_half_amplitude);
        m.set("last_half_amplitude_deg", whole.last_half_amplitude);
    }
    // Tank-treading: the membrane's turns over the last 10 ms.
    let tt = s.window(end - 10.0_f64.min(end - t0), end);
    let turns = integrate(&t[tt.clone()], &s.omega_rad_s[tt]) * 1e-3 / (2.0 * std::f64::consts::PI);
    m.set("turns_last_10ms", turns);
    // The last outline and the shape's breathing over the end window.
    let (mut round, mut asym, mut breathing) = (false, f64::NAN, 0.0);
    if let Some(last) = s.shapes.last() {
        let (l, sh) = outline::axes(&last.nodes_um);
        round = sh > 0.0 && l / sh < ROUND_ASPECT;
        asym = outline::updown_asymmetry(&last.nodes_um);
        m.set("long_axis_um", l);
        m.set("short_axis_um", sh);
        m.set("asymmetry", asym);
        let ratios: Vec<f64> = s
            .shapes
            .iter()
            .filter(|sn| sn.time_ms >= end - w - 1e-9)
            .map(|sn| {
                let (l, s) = outline::axes(&sn.nodes_um);
                l / s.max(1e-12)
            })
            .collect();
        let (rm, rlo, rhi) = mean_min_max(&ratios);
        if ratios.len() >= 2 && rm > 0.0 {
            breathing = (rhi - rlo) / rm;
            m.set("aspect_variation", breathing);
        }
    }
    let angle_ok = |tol: f64| round || ahi - alo < tol;
    let settled = yhi - ylo < SETTLED_HEIGHT_UM && angle_ok(SETTLED_ANGLE_DEG);
    let quasi = yhi - ylo < QUASI_HEIGHT_UM && angle_ok(QUASI_ANGLE_DEG);
    let treading = turns.abs() > TANK_TREADING_TURNS;
    if settled
        || (quasi && !oscillating)
        || (quasi
            && late.factor.is_some_and(|f| f < SUSTAINED_FACTOR)
            && late.last_half_amplitude < QUASI_ANGLE_DEG)
    {
        // No outline (NaN): the shape cannot say otherwise.
        let symmetric = asym.is_nan() || asym < SYMMETRIC_ASYMMETRY;
        let state = if settled {
            "settled"
        } else {
            "quasi-steady (not settled)"
        };
        return if symmetric && (ym - centre).abs() < CENTRED_UM && !treading {
            (
                Outcome::Parachute,
                settled,
                format!(
                    "{state} symmetric cup on the centreline (asymmetry {asym:.3}), no tank-treading"
                ),
            )
        } else {
            (
                Outcome::Slipper,
                settled,
                format!(
                    "{state} slipper: {:.3} um from the centreline at {:.1} deg, asymmetry {asym:.3}, {}",
                    ym - centre,
                    fold_axis_deg(am),
                    if treading {
                        format!("tank-treading ({turns:.2} turns per 10 ms)")
                    } else {
                        "no tank-treading".to_string()
                    }
                ),
            )
        };
    }
    if oscillating {
        let sustained = late.factor.is_none_or(|f| f >= SUSTAINED_FACTOR);
        let f = late.factor.or(whole.factor).unwrap_or(f64::NAN);
        let p = whole.period.unwrap_or(f64::NAN);
        let across = ylo < centre && yhi > centre && (ym - centre).abs() < 0.25;
        let snaking = across
            && 0.5 * (yhi - ylo) > SNAKING_HALF_RANGE_UM
            && fold_axis_deg(am).abs() < ALONG_FLOW_DEG;
        let what = if sustained { "sustained" } else { "damped" };
        let numbers = format!(
            "decay factor per half-cycle {f:.4} (second half), period {p:.2} ms, half-amplitude {:.1} -> {:.1} deg, height range {:.3} um at the end",
            whole.first_half_amplitude,
            whole.last_half_amplitude,
            yhi - ylo
        );
        if snaking {
            return (
                Outcome::Snaking,
                false,
                format!("snaking across the centreline ({what}): {numbers}"),
            );
        }
        if sustained {
            let o = if breathing > BREATHING_ASPECT_VARIATION {
                Outcome::VacillatingBreathing
            } else {
                Outcome::SustainedOscillation
            };
            return (o, false, format!("sustained oscillation: {numbers}"));
        }
        return (
            Outcome::DampedOscillation,
            false,
            format!("damped oscillation, not settled: {numbers}"),
        );
    }
    (
        Outcome::Unsettled,
        false,
        format!(
            "not settled: height range {:.3} um, inclination range {:.2} deg over the last {w:.1} ms",
            yhi - ylo,
            ahi - alo
        ),
    )
}

/// A particle's end window (ms): a fifth of the run, at least
/// [`END_WINDOW_MS`] (at most the run); where the body tumbles (turns more
/// than a half-turn over the run's second half), widened to hold
/// `MIN_HALF_TURNS + 1` half-turns at the second half's rate, at most that
/// second half. A slow orbit (0.051 turns/ms: a half-turn every 9.8 ms)
/// otherwise turns less than a half-turn in an 8 ms window and is not seen
/// to tumble at all.
fn particle_window(s: &BodySeries) -> f64 {
    let (t0, end) = (s.time_ms[0], s.end_ms());
    let w = (0.2 * (end - t0)).max(END_WINDOW_MS).min(end - t0);
    let mid = 0.5 * (t0 + end);
    let late = &s.angle_deg[s.window(mid, end)];
    let turned = match (late.first(), late.last()) {
        (Some(a), Some(b)) => (b - a).abs(),
        _ => 0.0,
    };
    if turned.is_nan() || turned <= HALF_TURN_DEG {
        return w;
    }
    let half_turn_ms = HALF_TURN_DEG * (end - mid) / turned;
    w.max(((MIN_HALF_TURNS + 1) as f64 * half_turn_ms).min(end - mid))
}

fn particle(s: &BodySeries, ctx: &ClassifyContext, m: &mut Metrics) -> (Outcome, bool, String) {
    let t = &s.time_ms;
    let (t0, end) = (t[0], s.end_ms());
    let centre = 0.5 * ctx.channel_height_um;
    let w = particle_window(s);
    let win = s.window(end - w, end);
    let (ym, ylo, yhi) = mean_min_max(&s.y_um[win.clone()]);
    let a = &s.angle_deg[win.clone()];
    let turned = a.last().copied().unwrap_or(f64::NAN) - a.first().copied().unwrap_or(f64::NAN);
    let (am, alo, ahi) = mean_min_max(a);
    m.set("window_ms", w);
    m.set("height_mean_um", ym);
    m.set("height_range_um", yhi - ylo);
    m.set("offset_um", ym - centre);
    m.set("final_height_um", *s.y_um.last().unwrap_or(&f64::NAN));
    m.set("final_angle_deg", *s.angle_deg.last().unwrap_or(&f64::NAN));
    m.set("turned_in_window_deg", turned);
    let tumbling = turned.abs() > TUMBLING_DEG;
    if ctx.horizontal {
        m.set("angle_mean_deg", fold_axis_deg(am));
        m.set("angle_range_deg", ahi - alo);
        if ahi - alo < SETTLED_ANGLE_DEG {
            m.set("settled_angle_deg", fold_axis_deg(am));
            return (
                Outcome::ConstrainedSettled,
                true,
                format!(
                    "held at {ym:.3} um: the angle settled at {:.2} deg",
                    fold_axis_deg(am)
                ),
            );
        }
        if tumbling {
            return (
                Outcome::ConstrainedTumbling,
                false,
                format!(
                    "held at {ym:.3} um, still turning ({turned:.0} deg over the last {w:.0} ms)"
                ),
            );
        }
        return (
            Outcome::Unsettled,
            false,
            format!(
                "held at {ym:.3} um, the angle moving ({:.2} deg over the last {w:.0} ms, now {:.2} deg)",
                ahi - alo,
                fold_axis_deg(*a.last().unwrap_or(&f64::NAN))
            ),
        );
    }
    // Breakaway from the centreline (for a start within BREAKAWAY_UM of it).
    let started_central = (s.y_um[0] - centre).abs() < BREAKAWAY_UM;
    let breakaway = started_central
        .then(|| breakaway_time(t, &s.y_um, centre))
        .flatten();
    let (last_crossing, breakaway) = breakaway.unzip();
    m.opt("breakaway_ms", breakaway);
    if started_central {
        // The oscillation: up to its last crossing of the centreline.
        let until = last_crossing.unwrap_or(end);
        let d: Vec<f64> = s.y_um.iter().map(|y| y - centre).collect();
        let f = oscillation::fit(t, &d, t0, until);
        m.opt("height_growth_rate_per_ms", f.growth_rate);
        m.opt("height_period_ms", f.period);
        m.set("height_first_half_amplitude_um", f.first_half_amplitude);
        m.set("height_last_half_amplitude_um", f.last_half_amplitude);
    }
    if tumbling {
        // Over the window's whole half-turns (the angle turned in the
        // window itself where it holds none).
        let rate = |lo: f64, hi: f64| {
            let r = s.window(lo, hi);
            let a = &s.angle_deg[r.clone()];
            let pieces = oscillation::period_pieces(&t[r.clone()], a, &s.y_um[r], HALF_TURN_DEG);
            oscillation::period_rate(&pieces, HALF_TURN_DEG).unwrap_or_else(|| {
                (a.last().unwrap_or(&0.0) - a.first().unwrap_or(&0.0)).abs()
                    / 360.0
                    / (hi - lo).max(1e-12)
            })
        };
        let tw = TUMBLE_RATE_WINDOW_MS.min(end - t0);
        let late = rate(end - tw, end);
        m.set("tumble_rate_turns_per_ms", late);
        let tumble_start = s
            .angle_deg
            .iter()
            .position(|&x| (x - s.angle_deg[0]).abs() > TUMBLING_DEG)
            .map(|i| t[i])
            .unwrap_or(t0);
        let early = rate(tumble_start, (tumble_start + tw).min(end));
        m.set("tumble_rate_early_turns_per_ms", early);
        m.set("tumbling_from_ms", tumble_start);
        m.set(
            "turns_total",
            (s.angle_deg.last().unwrap_or(&0.0) - s.angle_deg[0]).abs() / 360.0,
        );
        // Settled: the half-turn-mean height stops drifting (last third of
        // the window's half-turns against the first). The swing within a
        // half-turn is the tumbling, not a drift.
        let pieces =
            oscillation::period_pieces(&t[win.clone()], a, &s.y_um[win.clone()], HALF_TURN_DEG);
        let means = pieces.iter().map(|p| p.mean).collect::<Vec<f64>>();
        let avg = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let centre_ms = |p: &[oscillation::Piece]| {
            p.iter().map(|p| 0.5 * (p.t0 + p.t1)).sum::<f64>() / p.len() as f64
        };
        // The drift between the first and last thirds, and its rate over
        // the time between their centres.
        let (height, drift, drift_rate) = if means.len() >= MIN_HALF_TURNS {
            let (n, k) = (means.len(), means.len() / 3);
            let d = avg(&means[n - k..]) - avg(&means[..k]);
            let span = centre_ms(&pieces[n - k..]) - centre_ms(&pieces[..k]);
            (avg(&means), Some(d), (span > 0.0).then(|| d / span))
        } else if !means.is_empty() {
            // Too few half-turns to read a drift; their mean is still the
            // height (the window's plain mean weighs a part of the swing).
            (avg(&means), None, None)
        } else {
            (ym, None, None)
        };
        m.set("equilibrium_height_um", height);
        m.opt("height_drift_um", drift);
        m.opt("height_drift_um_per_ms", drift_rate);
        let settled = drift.is_some_and(|d| d.abs() < SETTLED_HEIGHT_UM)
            && drift_rate.is_some_and(|r| r.abs() < SETTLED_DRIFT_UM_PER_MS);
        let drift_note = match drift {
            Some(d) if settled => format!(
                "; settled: half-turn-mean height within {:.3} um across the last {w:.0} ms",
                d.abs()
            ),
            Some(d) => format!(
                "; half-turn-mean height drifting {d:+.3} um across the last {w:.0} ms ({:+.1e} um/ms)",
                drift_rate.unwrap_or(f64::NAN)
            ),
            None => String::new(),
        };
        return (
            Outcome::Tumbling,
            settled,
            format!(
                "tumbling from {tumble_start:.1} ms at {:.3} um ({:+.3} um from the centreline, range {:.3}); {late:.3} turns/ms at the end vs {early:.3} at first{drift_note}{}",
                height,
                height - centre,
                yhi - ylo,
                breakaway
                    .map(|b| format!("; broke away from the centreline at {b:.1} ms"))
                    .unwrap_or_default()
            ),
        );
    }
    if let Some(b) = breakaway {
        return (
            Outcome::Breakaway,
            false,
            format!("broke away from the centreline at {b:.1} ms; now at {ym:.3} um, not tumbling"),
        );
    }
    let settled = yhi - ylo < SETTLED_HEIGHT_UM && ahi - alo < SETTLED_ANGLE_DEG;
    if settled {
        m.set("equilibrium_height_um", ym);
        m.set("settled_angle_deg", fold_axis_deg(am));
        return (
            Outcome::Equilibrium,
            true,
            format!(
                "settled at {ym:.3} um ({:+.3} um from the centreline) at {:.2} deg",
                ym - centre,
                fold_axis_deg(am)
            ),
        );
    }
    if started_central {
        let g =
            m.0.get("height_growth_rate_per_ms")
                .copied()
                .unwrap_or(f64::NAN);
        return (
            Outcome::CentrelineOscillation,
            false,
            format!(
                "oscillating about the centreline: envelope growth rate {g:+.4} per ms, height range {:.3} um at the end",
                yhi - ylo
            ),
        );
    }
    (
        Outcome::Unsettled,
        false,
        format!(
            "not settled: height range {:.3} um, angle range {:.1} deg over the last {w:.0} ms",
            yhi - ylo,
            ahi - alo
        ),
    )
}
