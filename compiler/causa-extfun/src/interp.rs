//! One-dimensional interpolation on a grid `x` (non-decreasing; strictly
//! increasing for the cubic Hermite splines) with values `y`: the
//! smoothness options of `Modelica.Blocks.Types.Smoothness` and the
//! extrapolation options of `Modelica.Blocks.Types.Extrapolation`, as the
//! documentation of `Modelica.Blocks.Sources.CombiTimeTable` and
//! `Modelica.Blocks.Tables.CombiTable1Ds` describes them.
//!
//! A curve is evaluated on one segment `k` (between `x[k]` and `x[k + 1]`):
//! its polynomial is also used outside the segment, which is how a table
//! keeps the segment of a time event that has not been handled yet.

/// `Modelica.Blocks.Types.Smoothness`, by its literal's position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Smoothness {
    LinearSegments,
    /// Akima's slopes (1970).
    ContinuousDerivative,
    ConstantSegments,
    /// Fritsch–Butland slopes (monotone).
    MonotoneContinuousDerivative1,
    /// Steffen's slopes (monotone).
    MonotoneContinuousDerivative2,
    /// Akima's slopes with the modified weights that avoid overshoots.
    ModifiedContinuousDerivative,
}

impl Smoothness {
    pub fn from_literal(k: i64) -> Result<Smoothness, String> {
        Ok(match k {
            1 => Smoothness::LinearSegments,
            2 => Smoothness::ContinuousDerivative,
            3 => Smoothness::ConstantSegments,
            4 => Smoothness::MonotoneContinuousDerivative1,
            5 => Smoothness::MonotoneContinuousDerivative2,
            6 => Smoothness::ModifiedContinuousDerivative,
            _ => return Err(format!("unknown smoothness {k}")),
        })
    }

    pub fn is_cubic(self) -> bool {
        !matches!(
            self,
            Smoothness::LinearSegments | Smoothness::ConstantSegments
        )
    }
}

/// `Modelica.Blocks.Types.Extrapolation`, by its literal's position.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Extrapolation {
    HoldLastPoint,
    LastTwoPoints,
    Periodic,
    NoExtrapolation,
}

impl Extrapolation {
    pub fn from_literal(k: i64) -> Result<Extrapolation, String> {
        Ok(match k {
            1 => Extrapolation::HoldLastPoint,
            2 => Extrapolation::LastTwoPoints,
            3 => Extrapolation::Periodic,
            4 => Extrapolation::NoExtrapolation,
            _ => return Err(format!("unknown extrapolation {k}")),
        })
    }
}

/// A value and its first three derivatives with respect to the abscissa.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Jet {
    pub v: f64,
    pub d1: f64,
    pub d2: f64,
    pub d3: f64,
}

impl Jet {
    fn constant(v: f64) -> Jet {
        Jet {
            v,
            ..Jet::default()
        }
    }

    fn line(v: f64, slope: f64, dx: f64) -> Jet {
        Jet {
            v: v + slope * dx,
            d1: slope,
            ..Jet::default()
        }
    }
}

/// One column of a table over a shared grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    pub y: Vec<f64>,
    /// Slopes at the grid points (cubic Hermite splines only).
    pub slopes: Vec<f64>,
}

/// Checks a grid: finite, non-decreasing, strictly increasing for cubic
/// splines, and at most two equal points in a row.
pub fn check_grid(x: &[f64], smoothness: Smoothness, what: &str) -> Result<(), String> {
    if x.is_empty() {
        return Err(format!("the table has no {what} values"));
    }
    for (k, w) in x.windows(2).enumerate() {
        if !(w[0].is_finite() && w[1].is_finite()) {
            return Err(format!("the {what} values of the table are not finite"));
        }
        if w[1] < w[0] {
            return Err(format!(
                "the {what} values of the table are not monotonically increasing ({} after {} at row {})",
                w[1],
                w[0],
                k + 2
            ));
        }
        if w[1] == w[0] {
            if smoothness.is_cubic() {
                return Err(format!(
                    "the {what} values of the table are not strictly increasing ({} twice at row {}), which smooth interpolation needs",
                    w[0],
                    k + 2
                ));
            }
            if k + 2 < x.len() && x[k + 2] == w[0] {
                return Err(format!(
                    "the {what} value {} occurs more than twice in the table",
                    w[0]
                ));
            }
        }
    }
    Ok(())
}

/// Builds a curve: for the cubic options, the slopes at the grid points.
pub fn curve(x: &[f64], y: Vec<f64>, smoothness: Smoothness) -> Curve {
    let slopes = if smoothness.is_cubic() && x.len() >= 2 {
        slopes(x, &y, smoothness)
    } else {
        Vec::new()
    };
    Curve { y, slopes }
}

fn slopes(x: &[f64], y: &[f64], smoothness: Smoothness) -> Vec<f64> {
    let n = x.len();
    let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
    let m: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
    if n == 2 {
        return vec![m[0], m[0]];
    }
    match smoothness {
        Smoothness::ContinuousDerivative | Smoothness::ModifiedContinuousDerivative => {
            akima(&m, smoothness == Smoothness::ModifiedContinuousDerivative)
        }
        Smoothness::MonotoneContinuousDerivative1 => fritsch_butland(&h, &m),
        _ => steffen(&h, &m),
    }
}

/// Akima's slopes (H. Akima, J. ACM 17 (1970) 589–602): the secants are
/// extended by two on each side as Akima's parabola does; `modified`
/// adds `|m₊ + m₋| / 2` to each weight (the "makima" weights).
fn akima(m: &[f64], modified: bool) -> Vec<f64> {
    let s = m.len();
    // e[k + 2] is secant k; e[0], e[1] and e[s + 2], e[s + 3] are extended.
    let mut e = vec![0.0; s + 4];
    e[2..s + 2].copy_from_slice(m);
    e[1] = 2.0 * e[2] - e[3];
    e[0] = 2.0 * e[1] - e[2];
    e[s + 2] = 2.0 * e[s + 1] - e[s];
    e[s + 3] = 2.0 * e[s + 2] - e[s + 1];
    (0..=s)
        .map(|i| {
            // Point i lies between secants i-1 and i, that is e[i+1], e[i+2].
            let (m0, m1, m2, m3) = (e[i], e[i + 1], e[i + 2], e[i + 3]);
            let mut w1 = (m3 - m2).abs();
            let mut w2 = (m1 - m0).abs();
            if modified {
                w1 += (m3 + m2).abs() / 2.0;
                w2 += (m1 + m0).abs() / 2.0;
            }
            if w1 + w2 == 0.0 {
                if modified { 0.0 } else { (m1 + m2) / 2.0 }
            } else {
                (w1 * m1 + w2 * m2) / (w1 + w2)
            }
        })
        .collect()
}

/// Fritsch–Butland slopes (SIAM J. Sci. Stat. Comput. 5 (1984) 300–304):
/// a weighted harmonic mean of the neighbouring secants, zero at an
/// extremum; the end slopes by the shape-preserving three-point formula.
fn fritsch_butland(h: &[f64], m: &[f64]) -> Vec<f64> {
    let n = m.len() + 1;
    let mut d = vec![0.0; n];
    for k in 1..n - 1 {
        let (a, b) = (m[k - 1], m[k]);
        if a * b > 0.0 {
            let (h0, h1) = (h[k - 1], h[k]);
            d[k] = 3.0 * (h0 + h1) / ((2.0 * h1 + h0) / a + (h1 + 2.0 * h0) / b);
        }
    }
    d[0] = end_slope(h[0], h[1], m[0], m[1]);
    d[n - 1] = end_slope(h[n - 2], h[n - 3], m[n - 2], m[n - 3]);
    d
}

/// The non-centred three-point end slope, limited to keep the shape.
fn end_slope(h0: f64, h1: f64, m0: f64, m1: f64) -> f64 {
    let d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if d * m0 <= 0.0 {
        0.0
    } else if m0 * m1 <= 0.0 && d.abs() > 3.0 * m0.abs() {
        3.0 * m0
    } else {
        d
    }
}

/// Steffen's slopes (M. Steffen, Astron. Astrophys. 239 (1990) 443–450),
/// equations 11 and 26–27 for the ends.
fn steffen(h: &[f64], m: &[f64]) -> Vec<f64> {
    let n = m.len() + 1;
    let mut d = vec![0.0; n];
    for k in 1..n - 1 {
        let (a, b) = (m[k - 1], m[k]);
        let p = (a * h[k] + b * h[k - 1]) / (h[k - 1] + h[k]);
        d[k] = (a.signum() + b.signum()) * a.abs().min(b.abs()).min(0.5 * p.abs());
        if a == 0.0 || b == 0.0 {
            d[k] = 0.0;
        }
    }
    let end = |h0: f64, h1: f64, m0: f64, m1: f64| {
        let p = m0 * (1.0 + h0 / (h0 + h1)) - m1 * h0 / (h0 + h1);
        if p * m0 <= 0.0 {
            0.0
        } else if p.abs() > 2.0 * m0.abs() {
            2.0 * m0
        } else {
            p
        }
    };
    d[0] = end(h[0], h[1], m[0], m[1]);
    d[n - 1] = end(h[n - 2], h[n - 3], m[n - 2], m[n - 3]);
    d
}

/// The segment of `t`: the largest `k` with `x[k] <= t`, at most `n - 2`
/// (so after a repeated point, the segment that starts there).
pub fn segment(x: &[f64], t: f64) -> usize {
    let n = x.len();
    let k = x.partition_point(|&v| v <= t);
    k.saturating_sub(1).min(n.saturating_sub(2))
}

/// The segment that ends at `e`: the smallest `k` with `x[k + 1] >= e`
/// (so before a repeated point, the segment that ends there).
pub fn segment_ending_at(x: &[f64], e: f64) -> usize {
    let n = x.len();
    let k = x[1..].partition_point(|&v| v < e);
    k.min(n.saturating_sub(2))
}

/// The curve's polynomial on segment `k`, at `t` (also outside it).
pub fn on_segment(x: &[f64], c: &Curve, smoothness: Smoothness, k: usize, t: f64) -> Jet {
    let n = x.len();
    if n == 1 {
        return Jet::constant(c.y[0]);
    }
    let (x0, x1, y0, y1) = (x[k], x[k + 1], c.y[k], c.y[k + 1]);
    let h = x1 - x0;
    match smoothness {
        Smoothness::ConstantSegments => {
            // The last point holds its own value.
            if k == n - 2 && t >= x1 {
                Jet::constant(y1)
            } else {
                Jet::constant(y0)
            }
        }
        Smoothness::LinearSegments => {
            if h == 0.0 {
                Jet::constant(y1)
            } else {
                Jet::line(y0, (y1 - y0) / h, t - x0)
            }
        }
        _ => {
            // Cubic Hermite: y0 + d0 s + c2 s² + c3 s³, s = t - x0.
            let (d0, d1) = (c.slopes[k], c.slopes[k + 1]);
            let m = (y1 - y0) / h;
            let c2 = (3.0 * m - 2.0 * d0 - d1) / h;
            let c3 = (d0 + d1 - 2.0 * m) / (h * h);
            let s = t - x0;
            Jet {
                v: y0 + s * (d0 + s * (c2 + s * c3)),
                d1: d0 + s * (2.0 * c2 + 3.0 * c3 * s),
                d2: 2.0 * c2 + 6.0 * c3 * s,
                d3: 6.0 * c3,
            }
        }
    }
}

/// The extrapolation left of `x[0]` (`right == false`) or right of the last
/// point, at `t`. Periodic extrapolation is handled by the caller.
pub fn extrapolate(
    x: &[f64],
    c: &Curve,
    smoothness: Smoothness,
    extrapolation: Extrapolation,
    right: bool,
    t: f64,
) -> Result<Jet, String> {
    let n = x.len();
    let (xe, ye) = if right {
        (x[n - 1], c.y[n - 1])
    } else {
        (x[0], c.y[0])
    };
    match extrapolation {
        Extrapolation::HoldLastPoint => Ok(Jet::constant(ye)),
        Extrapolation::LastTwoPoints => {
            if n == 1 {
                return Ok(Jet::constant(ye));
            }
            let slope = if smoothness.is_cubic() {
                if right { c.slopes[n - 1] } else { c.slopes[0] }
            } else {
                let (a, b) = if right { (n - 2, n - 1) } else { (0, 1) };
                let h = x[b] - x[a];
                if h == 0.0 { 0.0 } else { (c.y[b] - c.y[a]) / h }
            };
            Ok(Jet::line(ye, slope, t - xe))
        }
        Extrapolation::Periodic => Err("periodic extrapolation reached the edge".into()),
        Extrapolation::NoExtrapolation => Err(format!(
            "extrapolation is switched off and the abscissa {t} is outside the table's range [{}, {}]",
            x[0],
            x[n - 1]
        )),
    }
}

/// The value at `t` with right-continuous segments.
pub fn eval(
    x: &[f64],
    c: &Curve,
    smoothness: Smoothness,
    extrapolation: Extrapolation,
    t: f64,
) -> Result<Jet, String> {
    let n = x.len();
    if n == 1 {
        return Ok(Jet::constant(c.y[0]));
    }
    let (lo, hi) = (x[0], x[n - 1]);
    if extrapolation == Extrapolation::Periodic {
        let t = periodic(lo, hi, t);
        return Ok(on_segment(x, c, smoothness, segment(x, t), t));
    }
    if t < lo {
        return extrapolate(x, c, smoothness, extrapolation, false, t);
    }
    if t > hi {
        return extrapolate(x, c, smoothness, extrapolation, true, t);
    }
    Ok(on_segment(x, c, smoothness, segment(x, t), t))
}

/// `t` mapped into `[lo, hi)`.
pub fn periodic(lo: f64, hi: f64, t: f64) -> f64 {
    let period = hi - lo;
    if period <= 0.0 {
        return lo;
    }
    let r = lo + (t - lo).rem_euclid(period);
    if r >= hi { lo } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    const X: [f64; 6] = [0.0, 1.0, 1.0, 2.0, 3.0, 4.0];
    const Y: [f64; 6] = [0.0, 0.0, 1.0, 4.0, 9.0, 16.0];

    fn lin(t: f64, e: Extrapolation) -> f64 {
        let c = curve(&X, Y.to_vec(), Smoothness::LinearSegments);
        eval(&X, &c, Smoothness::LinearSegments, e, t).unwrap().v
    }

    #[test]
    fn linear_segments_follow_the_msl_documentation_example() {
        // The CombiTimeTable documentation: y(1.5) = 2.5, y(2) = 4,
        // y(5) = 23 by the last two points; after the jump at 1, 1.
        assert_eq!(lin(1.5, Extrapolation::LastTwoPoints), 2.5);
        assert_eq!(lin(2.0, Extrapolation::LastTwoPoints), 4.0);
        assert_eq!(lin(5.0, Extrapolation::LastTwoPoints), 23.0);
        assert_eq!(lin(1.0, Extrapolation::LastTwoPoints), 1.0);
        assert_eq!(lin(5.0, Extrapolation::HoldLastPoint), 16.0);
        assert_eq!(lin(-1.0, Extrapolation::LastTwoPoints), 0.0);
        // Periodic over [0, 4): 5 is 1 (after the jump), 6.5 is 2.5.
        assert_eq!(lin(5.0, Extrapolation::Periodic), 1.0);
        assert_eq!(lin(6.5, Extrapolation::Periodic), 6.5);
        let c = curve(&X, Y.to_vec(), Smoothness::LinearSegments);
        assert!(
            eval(
                &X,
                &c,
                Smoothness::LinearSegments,
                Extrapolation::NoExtrapolation,
                4.5
            )
            .is_err()
        );
    }

    #[test]
    fn the_segment_before_a_repeated_point_ends_there() {
        assert_eq!(segment(&X, 1.0), 2);
        assert_eq!(segment_ending_at(&X, 1.0), 0);
        assert_eq!(segment(&X, 4.0), 4);
        assert_eq!(segment_ending_at(&X, 4.0), 4);
        assert_eq!(segment(&X, 0.5), 0);
        let c = curve(&X, Y.to_vec(), Smoothness::LinearSegments);
        // The left limit at 1 is 0 (before the jump).
        assert_eq!(
            on_segment(&X, &c, Smoothness::LinearSegments, 0, 1.0).v,
            0.0
        );
    }

    #[test]
    fn constant_segments_hold_the_left_value() {
        let x = [0.0, 1.0, 2.0];
        let c = curve(&x, vec![3.0, 5.0, 7.0], Smoothness::ConstantSegments);
        let s = Smoothness::ConstantSegments;
        let e = Extrapolation::HoldLastPoint;
        assert_eq!(eval(&x, &c, s, e, 0.5).unwrap().v, 3.0);
        assert_eq!(eval(&x, &c, s, e, 1.0).unwrap().v, 5.0);
        assert_eq!(eval(&x, &c, s, e, 2.0).unwrap().v, 7.0);
        assert_eq!(eval(&x, &c, s, e, 1.999).unwrap(), Jet::constant(5.0));
    }

    #[test]
    fn akima_reproduces_a_line_and_interpolates_points() {
        let x = [0.0, 1.0, 2.5, 3.0, 4.0];
        let y: Vec<f64> = x.iter().map(|v| 2.0 * v + 1.0).collect();
        for s in [
            Smoothness::ContinuousDerivative,
            Smoothness::ModifiedContinuousDerivative,
            Smoothness::MonotoneContinuousDerivative1,
            Smoothness::MonotoneContinuousDerivative2,
        ] {
            let c = curve(&x, y.clone(), s);
            for t in [0.3, 1.7, 2.9, 3.5] {
                let j = eval(&x, &c, s, Extrapolation::LastTwoPoints, t).unwrap();
                assert!((j.v - (2.0 * t + 1.0)).abs() < 1e-12, "{s:?} {t}");
                assert!((j.d1 - 2.0).abs() < 1e-12);
            }
            // Extrapolation by the end slope.
            let j = eval(&x, &c, s, Extrapolation::LastTwoPoints, 6.0).unwrap();
            assert!((j.v - 13.0).abs() < 1e-12);
        }
    }

    #[test]
    fn akima_slopes_by_hand() {
        // Secants 1, 0, 0, 1 on a unit grid. Point 2 (between the two zero
        // secants): w1 = |1 - 0| = 1, w2 = |0 - 1| = 1, slope 0. Point 1:
        // secants e = [., 1, 0, 0]: m0 = 2 (extended), m1 = 1, m2 = 0,
        // m3 = 0: w1 = 0, w2 = 1 → slope m2 = 0.
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = vec![0.0, 1.0, 1.0, 1.0, 2.0];
        let c = curve(&x, y, Smoothness::ContinuousDerivative);
        assert_eq!(c.slopes[2], 0.0);
        assert_eq!(c.slopes[1], 0.0);
        // Point 0: extended secants 3, 2 then 1, 0: w1 = |0 - 1| = 1,
        // w2 = |2 - 3| = 1 → (2 + 1) / 2.
        assert_eq!(c.slopes[0], 1.5);
    }

    #[test]
    fn monotone_splines_do_not_overshoot() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = vec![0.0, 0.0, 0.0, 1.0, 1.0];
        for s in [
            Smoothness::MonotoneContinuousDerivative1,
            Smoothness::MonotoneContinuousDerivative2,
        ] {
            let c = curve(&x, y.clone(), s);
            for i in 0..=400 {
                let t = i as f64 / 100.0;
                let v = eval(&x, &c, s, Extrapolation::HoldLastPoint, t).unwrap().v;
                assert!((-1e-15..=1.0 + 1e-15).contains(&v), "{s:?} {t} {v}");
            }
        }
        // Fritsch–Butland at point 3 between secants 1 and 0: zero.
        let c = curve(&x, y, Smoothness::MonotoneContinuousDerivative1);
        assert_eq!(c.slopes[3], 0.0);
        assert_eq!(c.slopes[2], 0.0);
    }

    #[test]
    fn steffen_slopes_by_hand() {
        // Secants 1 and 3 on unit steps: p = 2, min(1, 3, 1) = 1, times 2.
        let x = [0.0, 1.0, 2.0];
        let c = curve(
            &x,
            vec![0.0, 1.0, 4.0],
            Smoothness::MonotoneContinuousDerivative2,
        );
        assert_eq!(c.slopes[1], 2.0);
        // Ends: p0 = 1 * 1.5 - 3 * 0.5 = 0 → 0; p2 = 3 * 1.5 - 0.5 = 4 → 4.
        assert_eq!(c.slopes[0], 0.0);
        assert_eq!(c.slopes[2], 4.0);
    }

    #[test]
    fn grids_are_checked() {
        assert!(check_grid(&[0.0, 1.0, 1.0, 2.0], Smoothness::LinearSegments, "x").is_ok());
        assert!(check_grid(&[0.0, 1.0, 1.0, 2.0], Smoothness::ContinuousDerivative, "x").is_err());
        assert!(check_grid(&[0.0, 1.0, 1.0, 1.0], Smoothness::LinearSegments, "x").is_err());
        assert!(check_grid(&[1.0, 0.0], Smoothness::LinearSegments, "x").is_err());
    }
}
