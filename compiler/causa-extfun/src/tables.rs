//! The table objects of `ModelicaStandardTables` (the external objects
//! `Modelica.Blocks.Types.ExternalCombiTimeTable`, `ExternalCombiTable1D`
//! and `ExternalCombiTable2D`) and their lookups, written from the
//! documentation of `Modelica.Blocks.Sources.CombiTimeTable` and
//! `Modelica.Blocks.Tables`.
//!
//! Time events (CombiTimeTable): a table that interpolates by linear or
//! constant segments reports its interval boundaries (or only its
//! discontinuities, the repeated time points) as time events through
//! `next_event`; the model keeps the next one in a discrete variable and
//! passes it back to `value`. While the event at `next` is pending
//! (`t >= next`, before the event iteration has asked for the following
//! one) the lookup keeps the segment that ends at `next`, so the solver
//! sees one smooth function until the event is handled, and the value at
//! the event instant is the left limit before and the right limit after.

use crate::interp::{self, Curve, Extrapolation, Jet, Smoothness};

/// `Modelica.Blocks.Types.TimeEvents`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeEvents {
    Always,
    AtDiscontinuities,
    NoTimeEvents,
}

impl TimeEvents {
    pub fn from_literal(k: i64) -> Result<TimeEvents, String> {
        Ok(match k {
            1 => TimeEvents::Always,
            2 => TimeEvents::AtDiscontinuities,
            3 => TimeEvents::NoTimeEvents,
            _ => return Err(format!("unknown timeEvents {k}")),
        })
    }
}

/// The columns `columns` (1-based) of a row-major `rows × cols` matrix
/// whose first column is the abscissa.
fn columns_of(
    rows: usize,
    cols: usize,
    data: &[f64],
    columns: &[i64],
    smoothness: Smoothness,
) -> Result<(Vec<f64>, Vec<Curve>), String> {
    if rows == 0 || cols == 0 {
        return Err("the table is empty".into());
    }
    let x: Vec<f64> = (0..rows).map(|r| data[r * cols]).collect();
    interp::check_grid(&x, smoothness, "abscissa")?;
    let mut curves = Vec::with_capacity(columns.len());
    for &c in columns {
        if c < 2 || c as usize > cols {
            return Err(format!(
                "the column {c} is not in the table, whose data columns are 2 to {cols}"
            ));
        }
        let y: Vec<f64> = (0..rows).map(|r| data[r * cols + c as usize - 1]).collect();
        if y.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "column {c} of the table holds a value that is not finite"
            ));
        }
        curves.push(interp::curve(&x, y, smoothness));
    }
    Ok((x, curves))
}

fn curve_at(curves: &[Curve], icol: f64) -> Result<&Curve, String> {
    let k = icol as i64;
    if icol.fract() != 0.0 || k < 1 || k as usize > curves.len() {
        return Err(format!(
            "the output column {icol} is not one of the table's {} columns",
            curves.len()
        ));
    }
    Ok(&curves[k as usize - 1])
}

/// A table whose first column is time (CombiTimeTable).
#[derive(Clone, Debug, PartialEq)]
pub struct TimeTable {
    pub x: Vec<f64>,
    pub curves: Vec<Curve>,
    pub smoothness: Smoothness,
    pub extrapolation: Extrapolation,
    pub start_time: f64,
    pub shift_time: f64,
    /// Event abscissae in table time, sorted and distinct.
    pub events: Vec<f64>,
}

/// Two times closer than this (relative) are the same event.
const EVENT_TOL: f64 = 1e-12;

impl TimeTable {
    #[allow(clippy::too_many_arguments)] // reason: the constructor's inputs, as the MSL declares them
    pub fn new(
        rows: usize,
        cols: usize,
        data: &[f64],
        columns: &[i64],
        smoothness: Smoothness,
        extrapolation: Extrapolation,
        start_time: f64,
        shift_time: f64,
        time_events: TimeEvents,
    ) -> Result<TimeTable, String> {
        let (x, curves) = columns_of(rows, cols, data, columns, smoothness)?;
        let mut events = Vec::new();
        if x.len() > 1 {
            match time_events {
                TimeEvents::Always => events = x.clone(),
                TimeEvents::AtDiscontinuities => {
                    events = x
                        .windows(2)
                        .filter(|w| w[0] == w[1])
                        .map(|w| w[0])
                        .collect()
                }
                TimeEvents::NoTimeEvents => {}
            }
        }
        events.dedup();
        Ok(TimeTable {
            x,
            curves,
            smoothness,
            extrapolation,
            start_time,
            shift_time,
            events,
        })
    }

    pub fn t_min(&self) -> f64 {
        self.x[0]
    }

    pub fn t_max(&self) -> f64 {
        self.x[self.x.len() - 1]
    }

    /// The first time event after `t` (`f64::MAX` when there is none).
    pub fn next_event(&self, t: f64) -> f64 {
        let tol = EVENT_TOL * t.abs().max(1.0);
        let mut best = f64::MAX;
        if self.start_time > t + tol {
            best = self.start_time;
        }
        let mut consider = |c: f64| {
            if c > t + tol && c >= self.start_time && c < best {
                best = c;
            }
        };
        if self.extrapolation == Extrapolation::Periodic {
            let (lo, period) = (self.t_min(), self.t_max() - self.t_min());
            if period > 0.0 && !self.events.is_empty() {
                let m0 = ((t - self.shift_time - lo) / period).floor();
                for m in [m0 - 1.0, m0, m0 + 1.0, m0 + 2.0] {
                    for &e in &self.events {
                        consider(e + self.shift_time + m * period);
                    }
                }
            }
        } else {
            for &e in &self.events {
                consider(e + self.shift_time);
            }
        }
        best
    }

    /// The interpolated column `icol` (1-based) at time `t`, with the
    /// pending event `next` (see the module documentation); derivatives
    /// are with respect to `t`.
    pub fn value(&self, icol: f64, t: f64, next: f64) -> Result<Jet, String> {
        let c = curve_at(&self.curves, icol)?;
        let pending = next <= t;
        if t < self.start_time || (pending && next <= self.start_time) {
            return Ok(Jet::default());
        }
        let tt = t - self.shift_time;
        let (x, s, e) = (&self.x, self.smoothness, self.extrapolation);
        if x.len() == 1 {
            return Ok(Jet {
                v: c.y[0],
                ..Jet::default()
            });
        }
        if pending {
            let ev = next - self.shift_time;
            if e == Extrapolation::Periodic {
                let (lo, hi) = (self.t_min(), self.t_max());
                let mut el = interp::periodic(lo, hi, ev);
                if el == lo {
                    el = hi;
                }
                let k = interp::segment_ending_at(x, el);
                return Ok(interp::on_segment(x, c, s, k, el + (tt - ev)));
            }
            if ev <= self.t_min() {
                return interp::extrapolate(x, c, s, e, false, tt);
            }
            if ev <= self.t_max() {
                let k = interp::segment_ending_at(x, ev);
                return Ok(interp::on_segment(x, c, s, k, tt));
            }
        }
        interp::eval(x, c, s, e, tt)
    }
}

/// A table with an abscissa column (CombiTable1Ds, CombiTable1Dv).
#[derive(Clone, Debug, PartialEq)]
pub struct Table1D {
    pub x: Vec<f64>,
    pub curves: Vec<Curve>,
    pub smoothness: Smoothness,
    pub extrapolation: Extrapolation,
}

impl Table1D {
    pub fn new(
        rows: usize,
        cols: usize,
        data: &[f64],
        columns: &[i64],
        smoothness: Smoothness,
        extrapolation: Extrapolation,
    ) -> Result<Table1D, String> {
        let (x, curves) = columns_of(rows, cols, data, columns, smoothness)?;
        Ok(Table1D {
            x,
            curves,
            smoothness,
            extrapolation,
        })
    }

    pub fn u_min(&self) -> f64 {
        self.x[0]
    }

    pub fn u_max(&self) -> f64 {
        self.x[self.x.len() - 1]
    }

    pub fn value(&self, icol: f64, u: f64) -> Result<Jet, String> {
        let c = curve_at(&self.curves, icol)?;
        interp::eval(&self.x, c, self.smoothness, self.extrapolation, u)
    }
}

/// A two-dimensional table (CombiTable2Ds, CombiTable2Dv): `table[1, 2:]`
/// is the grid of `u2`, `table[2:, 1]` the grid of `u1`, the rest the
/// values. Interpolation is bilinear or by constant segments.
#[derive(Clone, Debug, PartialEq)]
pub struct Table2D {
    pub u1: Vec<f64>,
    pub u2: Vec<f64>,
    /// Row-major `u1.len() × u2.len()`.
    pub z: Vec<f64>,
    pub smoothness: Smoothness,
    pub extrapolation: Extrapolation,
}

/// A value of a function of two variables with its gradient and Hessian.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Jet2 {
    pub v: f64,
    pub d1: f64,
    pub d2: f64,
    pub d11: f64,
    pub d12: f64,
    pub d22: f64,
}

/// Where `u` falls on one axis: the cell `k` and the local coordinate `s`
/// (0 at `grid[k]`, 1 at `grid[k + 1]`, outside for linear
/// extrapolation), with `ds/du`.
fn axis(grid: &[f64], u: f64, e: Extrapolation, what: &str) -> Result<(usize, f64, f64), String> {
    let n = grid.len();
    if n == 1 {
        return Ok((0, 0.0, 0.0));
    }
    let (lo, hi) = (grid[0], grid[n - 1]);
    let mut u = u;
    let mut hold = false;
    if u < lo || u > hi {
        match e {
            Extrapolation::HoldLastPoint => {
                u = u.clamp(lo, hi);
                hold = true;
            }
            Extrapolation::LastTwoPoints => {}
            Extrapolation::Periodic => u = interp::periodic(lo, hi, u),
            Extrapolation::NoExtrapolation => {
                return Err(format!(
                    "extrapolation is switched off and {what} = {u} is outside the table's range [{lo}, {hi}]"
                ));
            }
        }
    }
    let k = interp::segment(grid, u);
    let h = grid[k + 1] - grid[k];
    let s = (u - grid[k]) / h;
    Ok((k, s, if hold { 0.0 } else { 1.0 / h }))
}

impl Table2D {
    pub fn new(
        rows: usize,
        cols: usize,
        data: &[f64],
        smoothness: Smoothness,
        extrapolation: Extrapolation,
    ) -> Result<Table2D, String> {
        if rows < 2 || cols < 2 {
            return Err(format!(
                "a 2-dimensional table needs at least 2 rows and 2 columns, this one is {rows}×{cols}"
            ));
        }
        if !matches!(
            smoothness,
            Smoothness::LinearSegments | Smoothness::ConstantSegments
        ) {
            return Err(format!(
                "2-dimensional tables with smoothness {smoothness:?} (bivariate cubic splines) are not supported yet"
            ));
        }
        let u2: Vec<f64> = data[1..cols].to_vec();
        let u1: Vec<f64> = (1..rows).map(|r| data[r * cols]).collect();
        let mut z = Vec::with_capacity((rows - 1) * (cols - 1));
        for r in 1..rows {
            z.extend_from_slice(&data[r * cols + 1..(r + 1) * cols]);
        }
        for g in [&u1, &u2] {
            interp::check_grid(g, smoothness, "abscissa")?;
            if g.windows(2).any(|w| w[0] == w[1]) {
                return Err(
                    "the abscissa values of a 2-dimensional table must be strictly increasing"
                        .into(),
                );
            }
        }
        Ok(Table2D {
            u1,
            u2,
            z,
            smoothness,
            extrapolation,
        })
    }

    pub fn u_min(&self) -> [f64; 2] {
        [self.u1[0], self.u2[0]]
    }

    pub fn u_max(&self) -> [f64; 2] {
        [self.u1[self.u1.len() - 1], self.u2[self.u2.len() - 1]]
    }

    fn z(&self, i: usize, j: usize) -> f64 {
        self.z[i * self.u2.len() + j]
    }

    pub fn value(&self, u1: f64, u2: f64) -> Result<Jet2, String> {
        let (n1, n2) = (self.u1.len(), self.u2.len());
        if self.smoothness == Smoothness::ConstantSegments {
            let idx = |g: &[f64], u: f64| -> Result<usize, String> {
                let (k, s, _) = axis(g, u, self.extrapolation, "u")?;
                Ok(if g.len() > 1 && s >= 1.0 { k + 1 } else { k })
            };
            let i = idx(&self.u1, u1)?;
            let j = idx(&self.u2, u2)?;
            return Ok(Jet2 {
                v: self.z(i.min(n1 - 1), j.min(n2 - 1)),
                ..Jet2::default()
            });
        }
        let (i, s, ds) = axis(&self.u1, u1, self.extrapolation, "u1")?;
        let (j, r, dr) = axis(&self.u2, u2, self.extrapolation, "u2")?;
        let i1 = (i + 1).min(n1 - 1);
        let j1 = (j + 1).min(n2 - 1);
        let (z00, z10, z01, z11) = (self.z(i, j), self.z(i1, j), self.z(i, j1), self.z(i1, j1));
        let v =
            (1.0 - s) * (1.0 - r) * z00 + s * (1.0 - r) * z10 + (1.0 - s) * r * z01 + s * r * z11;
        let dvds = (1.0 - r) * (z10 - z00) + r * (z11 - z01);
        let dvdr = (1.0 - s) * (z01 - z00) + s * (z11 - z10);
        let cross = z11 - z10 - z01 + z00;
        Ok(Jet2 {
            v,
            d1: dvds * ds,
            d2: dvdr * dr,
            d11: 0.0,
            d12: cross * ds * dr,
            d22: 0.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CombiTimeTable documentation's example.
    fn doc_table(events: TimeEvents) -> TimeTable {
        let data = [0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 2.0, 4.0, 3.0, 9.0, 4.0, 16.0];
        TimeTable::new(
            6,
            2,
            &data,
            &[2],
            Smoothness::LinearSegments,
            Extrapolation::LastTwoPoints,
            0.0,
            0.0,
            events,
        )
        .unwrap()
    }

    #[test]
    fn time_table_left_and_right_of_the_jump() {
        let t = doc_table(TimeEvents::AtDiscontinuities);
        assert_eq!(t.events, vec![1.0]);
        assert_eq!(t.next_event(0.0), 1.0);
        assert_eq!(t.next_event(1.0), f64::MAX);
        // At time 1 before the event (next = 1 is pending): 0; after: 1.
        assert_eq!(t.value(1.0, 1.0, 1.0).unwrap().v, 0.0);
        assert_eq!(t.value(1.0, 1.0, f64::MAX).unwrap().v, 1.0);
        // A step past the pending event keeps the segment [0, 1].
        assert_eq!(t.value(1.0, 1.2, 1.0).unwrap().v, 0.0);
        assert_eq!(t.value(1.0, 1.5, f64::MAX).unwrap().v, 2.5);
        assert_eq!(t.value(1.0, 5.0, f64::MAX).unwrap().v, 23.0);
        assert_eq!(t.value(1.0, 1.5, f64::MAX).unwrap().d1, 3.0);
    }

    #[test]
    fn time_table_events_at_every_point() {
        let t = doc_table(TimeEvents::Always);
        assert_eq!(t.events, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(t.next_event(0.0), 1.0);
        assert_eq!(t.next_event(1.0), 2.0);
        assert_eq!(t.next_event(3.5), 4.0);
        assert_eq!(t.next_event(4.0), f64::MAX);
        // Pending at 3 with t beyond: the segment [2, 3] extended.
        assert_eq!(t.value(1.0, 3.5, 3.0).unwrap().v, 11.5);
    }

    #[test]
    fn time_table_start_shift_and_period() {
        let data = [0.0, 1.0, 1.0, 2.0, 2.0, 1.0];
        let t = TimeTable::new(
            3,
            2,
            &data,
            &[2],
            Smoothness::LinearSegments,
            Extrapolation::Periodic,
            0.5,
            0.5,
            TimeEvents::Always,
        )
        .unwrap();
        // Before the start time: zero; the start time is an event.
        assert_eq!(t.value(1.0, 0.2, 0.5).unwrap().v, 0.0);
        assert_eq!(t.next_event(0.0), 0.5);
        // Table time = t - 0.5, period 2.
        assert_eq!(t.value(1.0, 1.0, 1.5).unwrap().v, 1.5);
        assert_eq!(t.next_event(1.0), 1.5);
        assert_eq!(t.next_event(2.5), 3.5);
        assert_eq!(t.next_event(3.5), 4.5);
        assert_eq!(t.value(1.0, 4.0, 4.5).unwrap().v, 1.5);
        // Pending at 4.5 (table time 4 ≡ the period's end): the falling
        // segment [1, 2] continues past it, 2 - 1.1 at table time 2.1.
        assert!((t.value(1.0, 4.6, 4.5).unwrap().v - 0.9).abs() < 1e-12);
        let end = t.value(1.0, 2.6, 2.5).unwrap().v;
        assert!((end - 0.9).abs() < 1e-12, "{end}");
    }

    #[test]
    fn constant_segments_switch_at_the_event() {
        let data = [0.0, 1.0, 1.0, 3.0, 2.0, 5.0];
        let t = TimeTable::new(
            3,
            2,
            &data,
            &[2],
            Smoothness::ConstantSegments,
            Extrapolation::HoldLastPoint,
            0.0,
            0.0,
            TimeEvents::Always,
        )
        .unwrap();
        assert_eq!(t.value(1.0, 1.0, 1.0).unwrap().v, 1.0);
        assert_eq!(t.value(1.0, 1.0, 2.0).unwrap().v, 3.0);
        assert_eq!(t.value(1.0, 2.0, f64::MAX).unwrap().v, 5.0);
        assert_eq!(t.value(1.0, 7.0, f64::MAX).unwrap().v, 5.0);
    }

    #[test]
    fn bad_columns_and_grids_are_errors() {
        let data = [0.0, 1.0, 1.0, 3.0];
        let bad = TimeTable::new(
            2,
            2,
            &data,
            &[3],
            Smoothness::LinearSegments,
            Extrapolation::HoldLastPoint,
            0.0,
            0.0,
            TimeEvents::Always,
        );
        assert!(bad.unwrap_err().contains("column 3"));
        let t = Table1D::new(
            2,
            2,
            &data,
            &[2],
            Smoothness::LinearSegments,
            Extrapolation::HoldLastPoint,
        )
        .unwrap();
        assert!(t.value(2.0, 0.5).is_err());
        assert_eq!(t.value(1.0, 0.5).unwrap().v, 2.0);
        assert_eq!(t.value(1.0, 7.0).unwrap().v, 3.0);
    }

    #[test]
    fn bilinear_by_hand() {
        // u1 in {0, 1}, u2 in {0, 2}; z = 1 + u1 + 2 u2 + u1 u2 at the grid.
        let data = [0.0, 0.0, 2.0, 0.0, 1.0, 5.0, 1.0, 2.0, 8.0];
        let t = Table2D::new(
            3,
            3,
            &data,
            Smoothness::LinearSegments,
            Extrapolation::LastTwoPoints,
        )
        .unwrap();
        let j = t.value(0.5, 1.0).unwrap();
        assert_eq!(j.v, 1.0 + 0.5 + 2.0 + 0.5);
        assert_eq!(j.d1, 1.0 + 1.0);
        assert_eq!(j.d2, 2.0 + 0.5);
        assert_eq!(j.d12, 1.0);
        // Linear extrapolation continues the bilinear form.
        assert_eq!(t.value(2.0, 4.0).unwrap().v, 1.0 + 2.0 + 8.0 + 8.0);
        let h = Table2D::new(
            3,
            3,
            &data,
            Smoothness::LinearSegments,
            Extrapolation::HoldLastPoint,
        )
        .unwrap();
        let j = h.value(2.0, 1.0).unwrap();
        assert_eq!(j.v, 2.0 + 2.0 + 1.0);
        assert_eq!(j.d1, 0.0);
        assert!(
            Table2D::new(
                3,
                3,
                &data,
                Smoothness::ContinuousDerivative,
                Extrapolation::HoldLastPoint
            )
            .is_err()
        );
    }
}
