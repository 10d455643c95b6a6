//! Comparison of a simulation result with a reference result (MAP-LIB
//! `ReferenceResults`: per example a CSV and `comparisonSignals.txt`).
//!
//! The metric is the simulation issue's: per channel, the time-averaged
//! absolute deviation (trapezoidal over the reference times, the result
//! interpolated linearly; at an event, where a series has two rows at one
//! time, the right limit) divided by the reference's 5–95 % span (by its
//! peak magnitude when that span is zero up to the single-precision
//! rounding of many references, below 1e-6 of the peak: a constant
//! channel), `e`, mapped to `ê = e / (1 + e)`. A channel
//! is *high* at `ê ≤ 0.05`, *near* at `ê ≤ 0.20`, otherwise *deviating*;
//! a channel missing from the result is deviating. A model agrees with
//! ≥ 80 % high and ≤ 1 % deviating channels, or ≥ 90 % high-or-near and
//! ≤ 10 % deviating.

use crate::simulate::SimResult;

/// A CSV result as columns.
#[derive(Clone, Debug, Default)]
pub struct Table {
    pub names: Vec<String>,
    pub columns: Vec<Vec<f64>>,
}

impl Table {
    /// The time column (`time`, or `Time` as some references write it).
    pub fn time(&self) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n.eq_ignore_ascii_case("time"))
            .map(|i| self.columns[i].as_slice())
    }

    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }
}

/// Parses a CSV with a header row of (optionally quoted) names and numeric
/// rows. Rows with a field that is not a number are an error.
pub fn parse_csv(text: &str) -> Result<Table, String> {
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header = lines.next().ok_or("the CSV is empty")?;
    let names: Vec<String> = header
        .split(',')
        .map(|h| h.trim().trim_matches('"').to_owned())
        .collect();
    let mut columns = vec![Vec::new(); names.len()];
    for (k, line) in lines.enumerate() {
        for (i, field) in line.split(',').enumerate().take(names.len()) {
            let v: f64 = field
                .trim()
                .parse()
                .map_err(|_| format!("row {}: `{}` is not a number", k + 2, field.trim()))?;
            columns[i].push(v);
        }
    }
    Ok(Table { names, columns })
}

/// The signal names of a `comparisonSignals.txt` (without `time`).
pub fn parse_signals(text: &str) -> Vec<String> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("//") && !l.eq_ignore_ascii_case("time"))
        .map(str::to_owned)
        .collect()
}

/// One channel's figures.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Channel {
    pub name: String,
    /// `None` when the result lacks the signal.
    pub e_hat: Option<f64>,
    /// max over the reference times of `|sim - ref| / max(|ref|, floor)`.
    pub max_rel: Option<f64>,
}

/// A model's comparison.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Comparison {
    pub channels: Vec<Channel>,
    pub high: usize,
    pub near: usize,
    pub deviating: usize,
    pub agrees: bool,
}

/// Linear interpolation in `(ts, vs)` at `t`; at a repeated time, the last
/// row (the right limit).
fn interp(ts: &[f64], vs: &[f64], t: f64) -> f64 {
    if ts.is_empty() {
        return f64::NAN;
    }
    if t <= ts[0] {
        return vs[0];
    }
    if t >= ts[ts.len() - 1] {
        return vs[vs.len() - 1];
    }
    let i = ts.partition_point(|&x| x <= t); // ts[i-1] <= t < ts[i]
    let (t0, t1) = (ts[i - 1], ts[i]);
    if t1 == t0 {
        return vs[i];
    }
    let w = (t - t0) / (t1 - t0);
    vs[i - 1] * (1.0 - w) + vs[i] * w
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = (sorted.len() - 1) as f64 * q;
    let lo = k.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (k - lo as f64)
}

/// `ê` and the max relative error of one channel.
pub fn channel_error(st: &[f64], sv: &[f64], rt: &[f64], rv: &[f64]) -> (f64, f64) {
    let sim: Vec<f64> = rt.iter().map(|&t| interp(st, sv, t)).collect();
    let peak = rv.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let floor = 1e-3 * peak + 1e-12;
    let mut max_rel = 0.0f64;
    for (a, b) in sim.iter().zip(rv) {
        let rel = (a - b).abs() / b.abs().max(floor);
        max_rel = if rel.is_nan() {
            f64::INFINITY
        } else {
            max_rel.max(rel)
        };
    }
    let dur = rt.last().copied().unwrap_or(0.0) - rt.first().copied().unwrap_or(0.0);
    let mean_dev = if dur > 0.0 {
        let mut acc = 0.0;
        for k in 1..rt.len() {
            acc += 0.5
                * ((sim[k] - rv[k]).abs() + (sim[k - 1] - rv[k - 1]).abs())
                * (rt[k] - rt[k - 1]);
        }
        acc / dur
    } else {
        (sim[0] - rv[0]).abs()
    };
    let mut sorted: Vec<f64> = rv.to_vec();
    sorted.sort_by(f64::total_cmp);
    let span = percentile(&sorted, 0.95) - percentile(&sorted, 0.05);
    // A deviation at the level of rounding (a reference channel that is
    // zero up to noise such as 1e-38, and a result that is exactly zero)
    // is none, whatever the span of that noise.
    // A channel whose 5-95 % span is at the level of rounding (a mean
    // that stays at one value after its first sample, varying in its
    // last printed digits) has no span to normalise by: like a constant
    // channel, its deviation is relative to its magnitude. MAP-LIB writes
    // many references in single precision (`19.999996`, `9.9999997e-05`),
    // so rounding is up to about 1e-6 of the peak (16 float32 ulps).
    let e = if mean_dev <= 1e-12 * (1.0 + peak) {
        0.0
    } else if span > 1e-6 * peak {
        mean_dev / span
    } else {
        mean_dev / (peak + 1e-12)
    };
    let e_hat = if e.is_nan() { 1.0 } else { e / (1.0 + e) };
    (e_hat, max_rel)
}

/// Compares `result` with `reference` on `signals`.
pub fn compare(result: &SimResult, reference: &Table, signals: &[String]) -> Comparison {
    let rt = reference.time().unwrap_or(&[]);
    let mut channels = Vec::new();
    for name in signals {
        let sim = result.names.iter().position(|n| n == name);
        let refc = reference.column(name);
        let (e_hat, max_rel) = match (sim, refc) {
            (Some(i), Some(rv)) if !rt.is_empty() => {
                let sv: Vec<f64> = (0..result.len()).map(|k| result.value(k, i)).collect();
                let (e, m) = channel_error(&result.time, &sv, rt, rv);
                (Some(e), Some(m))
            }
            _ => (None, None),
        };
        channels.push(Channel {
            name: name.clone(),
            e_hat,
            max_rel,
        });
    }
    let n = channels.len();
    let high = channels
        .iter()
        .filter(|c| c.e_hat.is_some_and(|e| e <= 0.05))
        .count();
    let near = channels
        .iter()
        .filter(|c| c.e_hat.is_some_and(|e| e <= 0.20))
        .count();
    let deviating = n - near;
    let nf = n as f64;
    let agrees = n > 0
        && ((high as f64 >= 0.8 * nf && deviating as f64 <= 0.01 * nf)
            || (near as f64 >= 0.9 * nf && deviating as f64 <= 0.1 * nf));
    Comparison {
        channels,
        high,
        near,
        deviating,
        agrees,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_signals_agree_and_shifted_ones_do_not() {
        let t: Vec<f64> = (0..=100).map(|k| k as f64 * 0.01).collect();
        let v: Vec<f64> = t.iter().map(|x| x.sin()).collect();
        let (e, m) = channel_error(&t, &v, &t, &v);
        assert_eq!(e, 0.0);
        assert_eq!(m, 0.0);
        // A constant offset of a quarter of the 5-95 % span: e = 0.25.
        let lo = percentile(&v, 0.05);
        let hi = percentile(&v, 0.95);
        let shifted: Vec<f64> = v.iter().map(|x| x + 0.25 * (hi - lo)).collect();
        let (e, _) = channel_error(&t, &shifted, &t, &v);
        assert!((e - 0.25 / 1.25).abs() < 1e-9, "{e}");
    }

    #[test]
    fn rounding_noise_in_a_zero_channel_is_no_deviation() {
        let t: Vec<f64> = (0..=100).map(|k| k as f64 * 0.01).collect();
        let noise: Vec<f64> = t.iter().map(|x| 1e-38 * (37.0 * x).sin()).collect();
        let zero = vec![0.0; t.len()];
        assert_eq!(channel_error(&t, &zero, &t, &noise).0, 0.0);
        // A small channel that is not noise still counts its deviation.
        let small: Vec<f64> = t.iter().map(|x| 1e-6 * x).collect();
        assert!(channel_error(&t, &zero, &t, &small).0 > 0.2);
    }

    #[test]
    fn a_span_at_rounding_level_is_no_span() {
        // Zero until the first sample, then one value up to the rounding
        // of a single-precision reference (19.999996 … 19.999998).
        let t: Vec<f64> = (0..=100).map(|k| k as f64 * 0.01).collect();
        let r: Vec<f64> = t
            .iter()
            .map(|&x| {
                if x < 0.03 {
                    0.0
                } else {
                    20.0 - 2e-6 * (37.0 * x).sin().abs()
                }
            })
            .collect();
        // A result 1e-7 off relatively is high agreement ...
        let close: Vec<f64> = r.iter().map(|v| v * (1.0 - 1e-7)).collect();
        assert!(channel_error(&t, &close, &t, &r).0 < 1e-6);
        // ... one 10 % off deviates.
        let far: Vec<f64> = r.iter().map(|v| v * 0.9).collect();
        let e = channel_error(&t, &far, &t, &r).0;
        assert!(e > 0.05 && e < 0.2, "{e}");
        // A span well above rounding still normalises.
        let ramp: Vec<f64> = t.iter().map(|&x| 20.0 + 1e-3 * x).collect();
        let shifted: Vec<f64> = ramp.iter().map(|v| v + 1e-3).collect();
        assert!(channel_error(&t, &shifted, &t, &ramp).0 > 0.5);
    }

    #[test]
    fn right_limit_at_events_and_csv() {
        let table = parse_csv("\"time\",\"x\"\n0,1\n1,1\n1,2\n2,2\n").expect("a table");
        let t = table.column("time").expect("time");
        let x = table.column("x").expect("x");
        assert_eq!(interp(t, x, 1.0), 2.0);
        assert_eq!(interp(t, x, 0.5), 1.0);
        assert!(parse_csv("time,x\n0,a\n").is_err());
        assert_eq!(parse_signals("time\na.b\n\nc\n"), vec!["a.b", "c"]);
    }
}
