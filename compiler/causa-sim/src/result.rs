//! Simulation results and their writers (DESIGN.md "The command line"):
//! CSV with `time` first and one row per output point and per side of each
//! event; MAT v4 in the Dymola/OpenModelica trajectory layout.

use std::io::{self, Write};

/// Values per chunk of rows: 2^20 (8 MiB). A chunk is allocated once at its
/// full size and never grows, so a long run's result is never copied (a
/// 1,400-signal result on a 100,001-point grid is 1.1 GB: growing one
/// vector past such a size copied it in one piece, seconds the wall-time
/// limit did not cover).
const CHUNK_VALUES: usize = 1 << 20;

/// Names, the time vector and one row of values per time point.
#[derive(Clone, Debug, Default)]
pub struct SimResult {
    pub names: Vec<String>,
    pub time: Vec<f64>,
    /// Row-major in chunks of `rows_per_chunk` rows: row `k` is
    /// `chunks[k / rows_per_chunk]` at `(k % rows_per_chunk) * names.len()`.
    chunks: Vec<Vec<f64>>,
    rows_per_chunk: usize,
}

impl PartialEq for SimResult {
    fn eq(&self, other: &SimResult) -> bool {
        self.names == other.names
            && self.time == other.time
            && (0..self.len()).all(|k| self.row(k) == other.row(k))
    }
}

impl SimResult {
    pub fn new(names: Vec<String>) -> SimResult {
        let rows_per_chunk = (CHUNK_VALUES / names.len().max(1)).max(1);
        SimResult {
            names,
            time: Vec::new(),
            chunks: Vec::new(),
            rows_per_chunk,
        }
    }

    /// Room for `rows` time points up front (the values grow by chunks
    /// whatever the estimate: none is ever copied).
    pub fn with_capacity(names: Vec<String>, rows: usize) -> SimResult {
        let mut result = SimResult::new(names);
        result.time.reserve(rows);
        result
    }

    pub fn push(&mut self, t: f64, row: &[f64]) {
        assert_eq!(
            row.len(),
            self.names.len(),
            "a result row has one value per signal"
        );
        let n = self.names.len();
        let full = self
            .chunks
            .last()
            .is_none_or(|c| c.len() + n > self.rows_per_chunk * n);
        if full {
            self.chunks
                .push(Vec::with_capacity(self.rows_per_chunk * n));
        }
        self.time.push(t);
        self.chunks
            .last_mut()
            .expect("a chunk was just made")
            .extend_from_slice(row);
    }

    pub fn len(&self) -> usize {
        self.time.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// The values of every signal at `time[k]`, in `names` order.
    pub fn row(&self, k: usize) -> &[f64] {
        assert!(k < self.len(), "row {k} of a {}-row result", self.len());
        let n = self.names.len();
        let at = (k % self.rows_per_chunk) * n;
        match self.chunks.get(k / self.rows_per_chunk) {
            Some(chunk) => &chunk[at..at + n],
            // No signals: every row is empty and no chunk holds it.
            None => &[],
        }
    }

    /// Signal `j` at `time[k]`.
    pub fn value(&self, k: usize, j: usize) -> f64 {
        self.row(k)[j]
    }

    /// The rows in time order.
    pub fn rows(&self) -> impl Iterator<Item = &[f64]> + '_ {
        (0..self.len()).map(|k| self.row(k))
    }

    pub fn try_column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.names.iter().position(|n| n == name)?;
        Some((0..self.len()).map(|k| self.row(k)[j]).collect())
    }

    /// CSV: header `time,<names>`; floats in their shortest round-trip form
    /// (`1e-7`, `0.00001`, `1e+16`; `NaN`, `inf`).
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
        // Shortest round-trip digits (zmij: 5x faster than `{:?}`, which
        // dominated writing a million-value result).
        let mut buf = zmij::Buffer::new();
        for k in 0..self.len() {
            w.write_all(buf.format(self.time[k]).as_bytes())?;
            for &v in self.row(k) {
                w.write_all(b",")?;
                w.write_all(buf.format(v).as_bytes())?;
            }
            w.write_all(b"\n")?;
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows across chunk boundaries read back as pushed, and equality
    /// compares rows, not how they are chunked.
    #[test]
    fn rows_span_chunks() {
        for n in [0, 1, 3, CHUNK_VALUES / 2 + 1] {
            let names: Vec<String> = (0..n).map(|j| format!("s{j}")).collect();
            let mut r = SimResult::with_capacity(names.clone(), 2);
            let rows = (2 * r.rows_per_chunk + 1).min(5000);
            for k in 0..rows {
                let row: Vec<f64> = (0..n).map(|j| (k * 7 + j) as f64).collect();
                r.push(k as f64, &row);
            }
            assert_eq!(r.len(), rows);
            for k in [0, rows / 2, rows - 1] {
                assert_eq!(r.row(k).len(), n);
                if n > 0 {
                    assert_eq!(r.value(k, n - 1), (k * 7 + n - 1) as f64);
                }
            }
            assert_eq!(r.rows().count(), rows);
            if n == CHUNK_VALUES / 2 + 1 {
                assert_eq!(r.rows_per_chunk, 1);
                assert_eq!(r.chunks.len(), rows);
                assert!(r.chunks.iter().all(|c| c.capacity() == n));
            }
            let mut copy = SimResult::new(names);
            copy.rows_per_chunk = 2;
            for k in 0..rows {
                copy.push(r.time[k], r.row(k));
            }
            assert_eq!(copy, r);
        }
    }
}
