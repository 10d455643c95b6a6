//! The history behind `delay(expr, delayTime, delayMax)` (MLS 3.7.4.1).
//!
//! The simulator records each delayed expression (the model's
//! [`causa_ir::solve::Delays::inputs`]) at every accepted step and on both
//! sides of every event; the programs call [`DELAY_FUNCTION`] with
//! `(k, time, delayTime, delayMax, expr)`, which reads the history of
//! expression `k` at `time - delayTime`:
//!
//! - at or before the first recorded instant (the start), the first value:
//!   `expr(time.start)`; with no history yet (the initialization), the
//!   current value `expr`, which is `expr(time.start)` then;
//! - between two recorded instants, the cubic through four neighbouring
//!   points on the same side of any event instant; at an event instant
//!   the history holds both sides (twice even where the value is
//!   continuous: its derivative may jump), so a delayed discontinuity is
//!   as sharp as the original one (the right limit from the instant on);
//!   the simulator records each step's ends and three points inside it
//!   (its stepper's interpolation);
//! - after the last recorded instant (a step longer than the delay),
//!   linear extrapolation from the last two instants (the last value
//!   across a discontinuity);
//! - `delayTime = 0` is `expr` itself; `delayTime < 0` or
//!   `delayTime > delayMax` is an error (NaN with its message for the
//!   non-finite report).
//!
//! The values are constants for the current state (the history is fixed),
//! so their partial derivative is 0 in `expr` except where `expr` itself is
//! returned, and `∓slope` in `time` and `delayTime`.

use crate::functions::{NativeFn, NativeScalarFn};
use causa_ir::solve::DELAY_FUNCTION;
use std::sync::{Arc, Mutex};

/// One delayed expression's history: instants (non-decreasing, an event
/// instant twice) and values. `first` is the value at the start, kept when
/// older points are dropped.
#[derive(Default)]
struct Buffer {
    t: Vec<f64>,
    v: Vec<f64>,
    first: Option<(f64, f64)>,
}

/// The histories of a model's delayed expressions.
pub struct DelayHistory {
    buffers: Mutex<Vec<Buffer>>,
    /// Per expression, the largest delay any call asks for, when known:
    /// older points are not needed.
    max: Vec<Option<f64>>,
}

/// What a lookup gives: the value, its slope in time, and whether it is
/// the current value of `expr` (no history used).
struct Lookup {
    value: f64,
    slope: f64,
    current: bool,
}

impl DelayHistory {
    pub fn new(max: Vec<Option<f64>>) -> DelayHistory {
        DelayHistory {
            buffers: Mutex::new((0..max.len()).map(|_| Buffer::default()).collect()),
            max,
        }
    }

    /// Records the delayed expressions' `values` at `t`. A time before the
    /// last recorded one (a restart) drops the later points first; the same
    /// instant with the same value is recorded once.
    pub fn record(&self, t: f64, values: &[f64]) {
        self.record_side(t, values, false);
    }

    /// [`record`](Self::record); with `right` (an event's right side) the
    /// instant is recorded a second time even where a value did not
    /// change, so that no interpolation crosses it: an expression's
    /// derivative may jump at an event where its value does not (a fast
    /// lag of a step rising at 1e6/s from the step's instant on: the cubic
    /// through the quiet points before it and the first rising point
    /// swung to -8.4e3 before the delayed instant).
    pub fn record_side(&self, t: f64, values: &[f64], right: bool) {
        let mut buffers = self.buffers.lock().unwrap_or_else(|e| e.into_inner());
        for (k, (b, &v)) in buffers.iter_mut().zip(values).enumerate() {
            while b.t.last().is_some_and(|&last| last > t) {
                b.t.pop();
                b.v.pop();
            }
            if b.t.last() == Some(&t) && b.v.last() == Some(&v) && !right {
                continue;
            }
            if b.first.is_none() {
                b.first = Some((t, v));
            }
            b.t.push(t);
            b.v.push(v);
            // Drop what no call can reach any more, keeping two points
            // before the reach for the interpolation.
            if let Some(max) = self.max[k]
                && b.t.len() > 4096
            {
                let reach = t - max;
                let keep = b.t.partition_point(|&s| s < reach).saturating_sub(2);
                if keep > b.t.len() / 2 {
                    b.t.drain(..keep);
                    b.v.drain(..keep);
                }
            }
        }
    }

    fn lookup(&self, k: usize, tau: f64, current: f64) -> Lookup {
        let buffers = self.buffers.lock().unwrap_or_else(|e| e.into_inner());
        let constant = |value: f64, current: bool| Lookup {
            value,
            slope: 0.0,
            current,
        };
        let Some(b) = buffers.get(k) else {
            return constant(f64::NAN, false);
        };
        let Some((t0, v0)) = b.first else {
            return constant(current, true);
        };
        if tau <= t0 || b.t.is_empty() {
            return constant(v0, false);
        }
        let n = b.t.len();
        // The first point after `tau`: at an event instant both sides lie
        // at or before it, so the right limit is read from the instant on.
        // An instant computed as `(te + delayTime) - delayTime` may round
        // below `te`: within rounding of an instant counts as at it.
        let i =
            b.t.partition_point(|&s| s <= tau + 1e-12 * tau.abs().max(1.0));
        let (a, c) = match i {
            0 => return constant(v0, false),
            _ if i == n => (n.saturating_sub(2), n - 1),
            _ => (i - 1, i),
        };
        let dt = b.t[c] - b.t[a];
        if a == c || dt <= 0.0 {
            return constant(b.v[n - 1], false);
        }
        let slope = (b.v[c] - b.v[a]) / dt;
        if i < n {
            // Inside the history: the cubic through four points around
            // [a, c], none across an event instant (recorded twice): one
            // more on each side, or two on one side where the other is
            // such an instant or the history's end (fewer near both).
            let mut points = vec![a, c];
            let (mut lo, mut hi) = (a, c);
            for _ in 0..2 {
                if points.len() < 4 && lo > 0 && b.t[lo - 1] < b.t[lo] {
                    lo -= 1;
                    points.push(lo);
                }
                if points.len() < 4 && hi + 1 < n && b.t[hi + 1] > b.t[hi] {
                    hi += 1;
                    points.push(hi);
                }
            }
            let t: Vec<f64> = points.iter().map(|&j| b.t[j]).collect();
            let v: Vec<f64> = points.iter().map(|&j| b.v[j]).collect();
            return Lookup {
                value: newton_form(&t, &v, tau),
                slope,
                current: false,
            };
        }
        Lookup {
            value: b.v[a] + slope * (tau - b.t[a]),
            slope,
            current: false,
        }
    }

    /// `delay` at the arguments `(k, time, delayTime, delayMax, expr)`.
    fn eval(&self, a: &[f64]) -> Lookup {
        let [k, t, dt, max, x] = [a[0], a[1], a[2], a[3], a[4]];
        if dt.is_nan() || dt < 0.0 {
            crate::fninterp::set_error(format!("`delay` with the negative delayTime {dt:e}"));
            return Lookup {
                value: f64::NAN,
                slope: 0.0,
                current: false,
            };
        }
        if dt > max * (1.0 + 1e-12) {
            crate::fninterp::set_error(format!(
                "`delay` with delayTime {dt:e} greater than delayMax {max:e}"
            ));
            return Lookup {
                value: f64::NAN,
                slope: 0.0,
                current: false,
            };
        }
        if dt == 0.0 {
            return Lookup {
                value: x,
                slope: 0.0,
                current: true,
            };
        }
        self.lookup(k as usize, t - dt, x)
    }

    /// The native function the programs call for `delay`, with its
    /// partials.
    pub fn native(self: &Arc<Self>) -> NativeFn {
        let h = Arc::clone(self);
        let f: NativeScalarFn = Arc::new(move |a: &[f64]| h.eval(a).value);
        let partial = |which: usize| -> NativeScalarFn {
            let h = Arc::clone(self);
            Arc::new(move |a: &[f64]| {
                let l = h.eval(a);
                match which {
                    1 => l.slope,
                    2 => -l.slope,
                    4 if l.current => 1.0,
                    _ => 0.0,
                }
            })
        };
        NativeFn {
            name: DELAY_FUNCTION.to_owned(),
            arity: 5,
            f,
            partials: (0..5).map(partial).collect(),
        }
    }
}

/// The polynomial through the points `(t, v)` (distinct instants) at `x`,
/// in Newton's form from the first point: where the values are equal the
/// divided differences vanish and the result is that value exactly (a
/// delayed Integer or enumeration stays an exact integer).
fn newton_form(t: &[f64], v: &[f64], x: f64) -> f64 {
    let mut diff = v.to_vec();
    for k in 1..t.len() {
        for j in (k..t.len()).rev() {
            diff[j] = (diff[j] - diff[j - 1]) / (t[j] - t[j - k]);
        }
    }
    let mut value = diff[t.len() - 1];
    for j in (0..t.len() - 1).rev() {
        value = value * (x - t[j]) + diff[j];
    }
    value
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(h: &DelayHistory, t: f64, dt: f64, x: f64) -> f64 {
        h.eval(&[0.0, t, dt, f64::INFINITY, x]).value
    }

    #[test]
    fn interpolates_holds_the_start_and_keeps_both_sides_of_an_event() {
        let h = DelayHistory::new(vec![Some(1.0)]);
        // No history yet: the current value.
        assert_eq!(at(&h, 0.0, 1.0, 7.0), 7.0);
        h.record(0.0, &[0.0]);
        h.record(1.0, &[2.0]);
        // An event at t = 2: the left limit 4, the right limit 10.
        h.record(2.0, &[4.0]);
        h.record(2.0, &[10.0]);
        h.record(3.0, &[12.0]);
        assert_eq!(at(&h, 0.5, 1.0, 99.0), 0.0, "before the start + delay");
        assert_eq!(at(&h, 1.5, 1.0, 99.0), 1.0);
        assert!((at(&h, 2.9, 1.0, 99.0) - 3.8).abs() < 1e-12);
        assert_eq!(
            at(&h, 3.0, 1.0, 99.0),
            10.0,
            "the right limit at the instant"
        );
        assert!((at(&h, 3.5, 1.0, 99.0) - 11.0).abs() < 1e-12);
        // Beyond the history: extrapolated along the last segment.
        assert!((at(&h, 3.5, 0.25, 99.0) - 12.5).abs() < 1e-12);
        assert_eq!(at(&h, 3.5, 0.0, 99.0), 99.0, "delayTime 0 is expr");
        assert!(h.eval(&[0.0, 3.0, 2.0, 1.0, 0.0]).value.is_nan());
        assert!(crate::fninterp::take_error().is_some_and(|m| m.contains("delayMax")));
        // Equal values interpolate exactly (a delayed Integer stays one).
        let e = DelayHistory::new(vec![None]);
        for k in 0..6 {
            e.record(0.37 * k as f64, &[1.0]);
        }
        for k in 0..50 {
            assert_eq!(at(&e, 1.0 + 0.0173 * k as f64, 0.41, 0.0), 1.0);
        }
        // A restart at an earlier time drops the later points.
        h.record(2.5, &[0.0]);
        assert!((at(&h, 3.5, 1.0, 99.0) - 0.0).abs() < 1e-12);
    }

    #[test]
    fn no_interpolation_crosses_an_event_instant_of_a_continuous_value() {
        // 0 up to an event at t = 1, then a ramp of slope 1e6: the value is
        // continuous at the instant, its derivative jumps.
        let h = DelayHistory::new(vec![None]);
        for t in [0.0, 0.25, 0.5, 0.75, 1.0] {
            h.record(t, &[0.0]);
        }
        h.record_side(1.0, &[0.0], true);
        h.record(1.0 + 1e-7, &[0.1]);
        h.record(1.0 + 2e-7, &[0.2]);
        // Inside the quiet stretch next to the instant: exactly 0 (the
        // cubic through 0.5, 0.75, 1 and the point before), not a swing.
        for k in 1..10 {
            let tau = 0.75 + 0.025 * k as f64;
            assert_eq!(at(&h, tau + 1.0, 1.0, 9.0), 0.0, "at {tau}");
        }
        // After the instant: the ramp, from the points on its side.
        assert!((at(&h, 1.0 + 1.5e-7 + 1.0, 1.0, 9.0) - 0.15).abs() < 1e-9);
        // Recorded once (no right side), the cubic crossed the instant.
        let once = DelayHistory::new(vec![None]);
        for t in [0.0, 0.25, 0.5, 0.75, 1.0] {
            once.record(t, &[0.0]);
        }
        once.record(1.0, &[0.0]);
        once.record(1.0 + 1e-7, &[0.1]);
        assert!(at(&once, 1.875, 1.0, 9.0).abs() > 1.0);
    }
}
