//! Oscillations in a sampled series: extrema, half-amplitudes, decay factor
//! per half-cycle, period and envelope growth rate (the logic of
//! `scripts/decay_factor.py`, which the section-3.1 tables were made with).

/// One extremum: +1 maximum, -1 minimum, at time `t` with value `v`
/// (refined by the parabola through the sample and its two neighbours).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremum {
    /// +1 maximum, -1 minimum.
    pub kind: i8,
    /// Time (series units).
    pub t: f64,
    /// Value (series units).
    pub v: f64,
}

/// Alternating extrema of `v(t)` for `t0 <= t <= t1`: interior samples
/// strictly above (below) the previous and not below (above) the next,
/// refined by a parabola; of two successive maxima the larger is kept, of
/// two minima the smaller. Non-finite samples are skipped.
pub fn extrema(t: &[f64], v: &[f64], t0: f64, t1: f64) -> Vec<Extremum> {
    let mut out: Vec<Extremum> = Vec::new();
    let n = t.len().min(v.len());
    for i in 1..n.saturating_sub(1) {
        if !(t0..=t1).contains(&t[i]) {
            continue;
        }
        let (a, b, c) = (v[i - 1], v[i], v[i + 1]);
        if !(a.is_finite() && b.is_finite() && c.is_finite()) {
            continue;
        }
        let kind = if b > a && b >= c {
            1
        } else if b < a && b <= c {
            -1
        } else {
            continue;
        };
        let den = a - 2.0 * b + c;
        let (tv, vv) = if den != 0.0 {
            let s = (0.5 * (a - c) / den).clamp(-1.0, 1.0);
            (t[i] + s * (t[i + 1] - t[i]), b - 0.25 * (a - c) * s)
        } else {
            (t[i], b)
        };
        push_alternating(&mut out, Extremum { kind, t: tv, v: vv });
    }
    out
}

fn push_alternating(out: &mut Vec<Extremum>, e: Extremum) {
    if let Some(last) = out.last_mut()
        && last.kind == e.kind
    {
        if (e.kind == 1 && e.v > last.v) || (e.kind == -1 && e.v < last.v) {
            *last = e;
        }
        return;
    }
    out.push(e);
}

/// Drop wiggles: while the smallest swing between successive extrema is
/// below `frac` of the median swing, remove that pair (a ripple on a slope,
/// not a turn) and re-merge non-alternating neighbours.
pub fn drop_wiggles(mut ex: Vec<Extremum>, frac: f64) -> Vec<Extremum> {
    while ex.len() > 2 {
        let swings: Vec<f64> = ex.windows(2).map(|w| (w[1].v - w[0].v).abs()).collect();
        let mut sorted = swings.clone();
        sorted.sort_by(f64::total_cmp);
        let med = sorted[sorted.len() / 2];
        let (k, &smallest) = swings
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .expect("at least two extrema");
        if smallest >= frac * med {
            break;
        }
        ex.drain(k..k + 2);
        let mut merged = Vec::with_capacity(ex.len());
        for e in ex {
            push_alternating(&mut merged, e);
        }
        ex = merged;
    }
    ex
}

/// What an oscillation over a window did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OscillationFit {
    /// Extrema found (after dropping wiggles).
    pub extrema: usize,
    /// Geometric mean of successive half-amplitude ratios per half-cycle,
    /// `(A_last / A_first)^(1/(K-1))` (`None` with fewer than 3 extrema).
    pub factor: Option<f64>,
    /// Period: twice the mean spacing of the extrema (`None` with < 2).
    pub period: Option<f64>,
    /// First half-amplitude `|v_1 - v_0| / 2`.
    pub first_half_amplitude: f64,
    /// Last half-amplitude.
    pub last_half_amplitude: f64,
    /// Envelope growth rate: least-squares slope of ln(half-amplitude)
    /// against the midpoint time of each pair (per unit of t; `None` with
    /// fewer than 3 half-amplitudes).
    pub growth_rate: Option<f64>,
}

/// Fit the oscillation of `v(t)` over `[t0, t1]` (wiggles below 10 % of
/// the median swing dropped).
pub fn fit(t: &[f64], v: &[f64], t0: f64, t1: f64) -> OscillationFit {
    let ex = drop_wiggles(extrema(t, v, t0, t1), 0.1);
    let amps: Vec<(f64, f64)> = ex
        .windows(2)
        .map(|w| (0.5 * (w[0].t + w[1].t), 0.5 * (w[1].v - w[0].v).abs()))
        .collect();
    let mut f = OscillationFit {
        extrema: ex.len(),
        ..Default::default()
    };
    if ex.len() >= 2 {
        f.period = Some(2.0 * (ex[ex.len() - 1].t - ex[0].t) / (ex.len() - 1) as f64);
    }
    if let (Some(a0), Some(a1)) = (amps.first(), amps.last()) {
        f.first_half_amplitude = a0.1;
        f.last_half_amplitude = a1.1;
        if amps.len() >= 2 && a0.1 > 0.0 && a1.1 > 0.0 {
            f.factor = Some((a1.1 / a0.1).powf(1.0 / (amps.len() - 1) as f64));
        }
    }
    let pts: Vec<(f64, f64)> = amps
        .iter()
        .filter(|a| a.1 > 0.0)
        .map(|&(tm, a)| (tm, a.ln()))
        .collect();
    if pts.len() >= 3 {
        let n = pts.len() as f64;
        let mt = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let ml = pts.iter().map(|p| p.1).sum::<f64>() / n;
        let sxx: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
        let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - ml)).sum();
        if sxx > 0.0 {
            f.growth_rate = Some(sxy / sxx);
        }
    }
    f
}

/// Mean, min and max of the finite values (NaN triple when there are none).
pub fn mean_min_max(v: &[f64]) -> (f64, f64, f64) {
    let (mut s, mut n, mut lo, mut hi) = (0.0, 0usize, f64::INFINITY, f64::NEG_INFINITY);
    for &x in v.iter().filter(|x| x.is_finite()) {
        s += x;
        n += 1;
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if n == 0 {
        (f64::NAN, f64::NAN, f64::NAN)
    } else {
        (s / n as f64, lo, hi)
    }
}

/// One whole period of a turning angle: its start and end times (ms) and
/// the time mean of a series over it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    /// Start (ms).
    pub t0: f64,
    /// End (ms): the angle has turned one period since `t0`.
    pub t1: f64,
    /// Time mean of the series over `[t0, t1]`.
    pub mean: f64,
}

/// Turning rate from whole periods: `periods x period_deg / 360` turns over
/// the time they span (turns/ms), exact for a periodic rotation however
/// uneven within a period (a biconcave body flips fast near the wall and
/// turns slowly between, so the angle turned in a fixed window is off by up
/// to a sixth at 3 half-turns per window). None without a whole period.
pub fn period_rate(pieces: &[Piece], period_deg: f64) -> Option<f64> {
    let (first, last) = (pieces.first()?, pieces.last()?);
    let span = last.t1 - first.t0;
    (span > 0.0).then(|| pieces.len() as f64 * period_deg / 360.0 / span)
}

/// Time means of `y(t)` over each complete period of a turning angle:
/// the pieces run between the times where `|angle - angle[0]|` reaches
/// `k period_deg` (k = 0, 1, ...; found by linear interpolation between the
/// samples), and each mean is the trapezoidal integral of `y` over its piece
/// (with `y` interpolated at the ends) over its length, so a piece's ends
/// are not rounded to the samples (which moved a half-turn mean of
/// `particle-offcenter-biconcave` by 0.01 um, its fast flips spanning few
/// samples). The last, partial piece is left out. Empty if
/// `|angle - angle[0]|` ever falls back (a body that does not keep turning
/// one way), or on a non-finite sample.
pub fn period_pieces(t: &[f64], angle_deg: &[f64], y: &[f64], period_deg: f64) -> Vec<Piece> {
    let n = t.len().min(angle_deg.len()).min(y.len());
    if n < 2 || period_deg.is_nan() || period_deg <= 0.0 {
        return vec![];
    }
    let a0 = angle_deg[0];
    let mut means = Vec::new();
    // The running piece: its start time and the integral so far.
    let (mut start, mut acc, mut next) = (t[0], 0.0, period_deg);
    for i in 0..n - 1 {
        let (p, q) = ((angle_deg[i] - a0).abs(), (angle_deg[i + 1] - a0).abs());
        if ![p, q, t[i], t[i + 1], y[i], y[i + 1]]
            .iter()
            .all(|x| x.is_finite())
            || q < p
        {
            return vec![];
        }
        // Boundaries crossed in (t_i, t_{i+1}]: close the piece at each.
        let (mut tl, mut yl) = (t[i], y[i]);
        while q >= next {
            let f = (next - p) / (q - p);
            let (tc, yc) = (t[i] + f * (t[i + 1] - t[i]), y[i] + f * (y[i + 1] - y[i]));
            acc += 0.5 * (yl + yc) * (tc - tl);
            if tc > start {
                means.push(Piece {
                    t0: start,
                    t1: tc,
                    mean: acc / (tc - start),
                });
            }
            (start, acc, next) = (tc, 0.0, next + period_deg);
            (tl, yl) = (tc, yc);
        }
        acc += 0.5 * (yl + y[i + 1]) * (t[i + 1] - tl);
    }
    means
}

/// Trapezoidal integral of `v(t)` over the samples given.
pub fn integrate(t: &[f64], v: &[f64]) -> f64 {
    t.windows(2)
        .zip(v.windows(2))
        .map(|(tw, vw)| 0.5 * (vw[0] + vw[1]) * (tw[1] - tw[0]))
        .filter(|x| x.is_finite())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn damped(factor_per_half: f64, period: f64, n: usize, dt: f64) -> (Vec<f64>, Vec<f64>) {
        // A cos(2 pi t / P) with A decaying by `factor` per half-period.
        let lambda = factor_per_half.ln() / (0.5 * period);
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let v = t
            .iter()
            .map(|&t| {
                5.0 + 3.0 * (lambda * t).exp() * (2.0 * std::f64::consts::PI * t / period).cos()
            })
            .collect();
        (t, v)
    }

    #[test]
    fn decay_factor_and_period_of_a_damped_cosine() {
        let (t, v) = damped(0.95, 2.5, 4000, 0.01);
        let f = fit(&t, &v, 1.0, 39.0);
        // Recovered exactly by construction (the half-period is 125 samples,
        // so every extremum sits at the same phase of the sampling and the
        // parabola refinement errs alike at each): measured |factor - 0.95|
        // = 0, |period - 2.5| = 4.4e-16 (1 ulp), rate exact. Bounds of a few
        // hundred ulp (3e-14 = 270 ulp of 0.95, 1e-13 = 225 ulp of 2.5, rate
        // 1e-13 relative) for the rounding of the fit and of other libm exp
        // and cos; a wrong pairing of extrema gives O(1e-2).
        eprintln!("{f:?}");
        assert!((f.factor.unwrap() - 0.95).abs() < 3e-14, "{f:?}");
        assert!((f.period.unwrap() - 2.5).abs() < 1e-13, "{f:?}");
        let rate = 0.95f64.ln() / 1.25;
        assert!(
            (f.growth_rate.unwrap() - rate).abs() < 1e-13 * rate.abs(),
            "{f:?}"
        );
    }

    #[test]
    fn growing_oscillation_has_a_positive_rate() {
        let (t, v) = damped(1.03, 4.0, 3000, 0.02);
        let f = fit(&t, &v, 0.0, 60.0);
        eprintln!("{f:?}");
        assert!(
            f.factor.unwrap() > 1.02 && f.growth_rate.unwrap() > 0.0,
            "{f:?}"
        );
    }

    #[test]
    fn wiggles_on_a_slope_are_not_turns() {
        // A ramp with a tiny ripple: no oscillation, at most two extrema left.
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 0.01).collect();
        let v: Vec<f64> = t
            .iter()
            .map(|&t| t + 1e-3 * (40.0 * t).sin() + if t > 10.0 { 20.0 - 2.0 * t } else { 0.0 })
            .collect();
        let f = fit(&t, &v, 0.0, 20.0);
        eprintln!("{f:?}");
        assert!(f.extrema <= 3, "{f:?}");
    }

    #[test]
    fn odd_input_gives_no_fit_and_no_panic() {
        let f = fit(&[], &[], 0.0, 1.0);
        assert_eq!(f.extrema, 0);
        let f = fit(&[0.0, 1.0, 2.0], &[f64::NAN, 1.0, f64::NAN], 0.0, 2.0);
        assert!(f.factor.is_none());
        let (m, lo, hi) = mean_min_max(&[f64::NAN]);
        assert!(m.is_nan() && lo.is_nan() && hi.is_nan());
    }
}
