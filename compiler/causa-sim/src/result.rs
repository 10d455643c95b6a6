//! Simulation results and their writers (DESIGN.md "The command line"):
//! CSV with `time` first and one row per output point and per side of each
//! event; MAT v4 in the Dymola/OpenModelica trajectory layout.

use std::io::{self, Write};

/// Names, the time vector and one row of values per time point.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimResult {
    pub names: Vec<String>,
    pub time: Vec<f64>,
    /// Row-major: `values[k * names.len() + j]` is signal `j` at `time[k]`.
    pub values: Vec<f64>,
}

impl SimResult {
    pub fn new(names: Vec<String>) -> SimResult {
        SimResult {
            names,
            time: Vec::new(),
            values: Vec::new(),
        }
    }

    /// Room for `rows` rows up front: a long run's result then grows in
    /// place instead of being copied at every doubling (a 3,000-signal
    /// result on a 20,000-point grid is 0.5 GB).
    pub fn with_capacity(names: Vec<String>, rows: usize) -> SimResult {
        // At most 2^27 values (1 GiB) reserved; a larger result grows.
        let n = names.len().max(1);
        let rows = rows.min((1 << 27) / n);
        SimResult {
            time: Vec::with_capacity(rows),
            values: Vec::with_capacity(rows * names.len()),
            names,
        }
    }

    pub fn push(&mut self, t: f64, row: &[f64]) {
        debug_assert_eq!(row.len(), self.names.len());
        self.time.push(t);
        self.values.extend_from_slice(row);
    }

    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    pub fn row(&self, k: usize) -> &[f64] {
        let n = self.names.len();
        &self.values[k * n..(k + 1) * n]
    }

    pub fn try_column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.names.iter().position(|n| n == name)?;
        Some((0..self.len()).map(|k| self.row(k)[j]).collect())
    }

    /// CSV: header `time,<names>`; floats in Rust's shortest round-trip form.
    pub fn write_csv<W: Write>(&self, w: &mut W) -> io::Result<()> {
        write!(w, "time")?;
        for name in &self.names {
            if name.contains([',', '"']) {
                write!(w, ",\"{}\"", name.replace('"', "\"\""))?;
            } else {
                write!(w, ",{name}")?;
            }
        }
        writeln!(w)?;
        for k in 0..self.len() {
            write!(w, "{:?}", self.time[k])?;
            for v in self.row(k) {
                write!(w, ",{v:?}")?;
            }
            writeln!(w)?;
        }
        Ok(())
    }

    /// MAT v4, the Dymola/OpenModelica layout: `Aclass`, `name`,
    /// `description`, `dataInfo`, `data_1` (parameters: values at start and
    /// stop), `data_2` (time and the signals, one column per time point).
    pub fn write_mat<W: Write>(&self, parameters: &[(String, f64)], w: &mut W) -> io::Result<()> {
        let aclass = ["Atrajectory", "1.1", "", "binTrans"];
        write_text(w, "Aclass", &aclass.map(str::to_owned), false)?;
        let mut names = vec!["time".to_owned()];
        names.extend(parameters.iter().map(|(n, _)| n.clone()));
        names.extend(self.names.iter().cloned());
        write_text(w, "name", &names, true)?;
        let descriptions = vec![String::new(); names.len()];
        write_text(w, "description", &descriptions, true)?;
        // dataInfo: 4 x n int32, one column per variable.
        let np = parameters.len();
        let mut info: Vec<i32> = vec![0, 1, 0, -1];
        for k in 0..np {
            info.extend([1, (k + 2) as i32, 0, 0]);
        }
        for k in 0..self.names.len() {
            info.extend([2, (k + 2) as i32, 0, -1]);
        }
        write_header(w, 20, 4, names.len() as u32, "dataInfo")?;
        for v in info {
            w.write_all(&v.to_le_bytes())?;
        }
        let t0 = self.time.first().copied().unwrap_or(0.0);
        let t1 = self.time.last().copied().unwrap_or(0.0);
        // data_1: (1 + np) x 2, columns = start and stop.
        write_header(w, 0, (1 + np) as u32, 2, "data_1")?;
        for t in [t0, t1] {
            w.write_all(&t.to_le_bytes())?;
            for (_, v) in parameters {
                w.write_all(&v.to_le_bytes())?;
            }
        }
        let n = self.names.len();
        write_header(w, 0, (1 + n) as u32, self.len() as u32, "data_2")?;
        for k in 0..self.len() {
            w.write_all(&self.time[k].to_le_bytes())?;
            for v in self.row(k) {
                w.write_all(&v.to_le_bytes())?;
            }
        }
        Ok(())
    }
}

fn write_header<W: Write>(w: &mut W, ty: i32, rows: u32, cols: u32, name: &str) -> io::Result<()> {
    for v in [ty, rows as i32, cols as i32, 0, (name.len() + 1) as i32] {
        w.write_all(&v.to_le_bytes())?;
    }
    w.write_all(name.as_bytes())?;
    w.write_all(&[0])
}

/// A text matrix (type 51: uint8 text). `transposed`: one string per
/// column (`binTrans`), else one per row.
fn write_text<W: Write>(
    w: &mut W,
    name: &str,
    strings: &[String],
    transposed: bool,
) -> io::Result<()> {
    let len = strings.iter().map(|s| s.len()).max().unwrap_or(0).max(1);
    let padded: Vec<Vec<u8>> = strings
        .iter()
        .map(|s| {
            let mut b = s.as_bytes().to_vec();
            b.resize(len, b' ');
            b
        })
        .collect();
    if transposed {
        write_header(w, 51, len as u32, strings.len() as u32, name)?;
        for s in &padded {
            w.write_all(s)?;
        }
    } else {
        write_header(w, 51, strings.len() as u32, len as u32, name)?;
        for c in 0..len {
            for s in &padded {
                w.write_all(&[s[c]])?;
            }
        }
    }
    Ok(())
}
