//! Table files: the MSL text format (a `#1` line, then matrices declared as
//! `double name(rows, cols)` followed by their values, `#` starting a
//! comment) and CSV files (a delimiter and a number of header lines), as
//! the documentation of `Modelica.Blocks.Sources.CombiTimeTable`
//! describes them. MAT-files are not read.

/// A matrix read from a file, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<f64>,
}

fn strip_comment(line: &str) -> &str {
    match line.find('#') {
        Some(i) => &line[..i],
        None => line,
    }
}

/// Parses a `double name(rows, cols)` header.
fn header(line: &str) -> Option<(String, usize, usize)> {
    let rest = line
        .strip_prefix("double")
        .or_else(|| line.strip_prefix("float"))?;
    if !rest.starts_with(|c: char| c.is_whitespace()) {
        return None;
    }
    let rest = rest.trim_start();
    let open = rest.find('(')?;
    let close = rest.find(')')?;
    let name = rest[..open].trim();
    if name.is_empty() || close < open {
        return None;
    }
    let mut dims = rest[open + 1..close].split(',');
    let rows = dims.next()?.trim().parse().ok()?;
    let cols = dims.next()?.trim().parse().ok()?;
    if dims.next().is_some() {
        return None;
    }
    Some((name.to_owned(), rows, cols))
}

/// The matrix `name` of an MSL text-format file.
pub fn read_text_matrix(text: &str, name: &str) -> Result<Matrix, String> {
    let mut lines = text.lines().enumerate().peekable();
    // The first line that is not blank must be `#1`.
    while let Some((_, l)) = lines.peek() {
        if l.trim().is_empty() {
            lines.next();
        } else {
            break;
        }
    }
    match lines.next() {
        Some((_, l)) if l.trim_start().starts_with("#1") => {}
        _ => return Err("the table file does not start with `#1` (the MSL text format)".into()),
    }
    let mut found = Vec::new();
    while let Some((n, line)) = lines.next() {
        let line = strip_comment(line).trim();
        if line.is_empty() {
            continue;
        }
        let Some((mname, rows, cols)) = header(line) else {
            continue;
        };
        found.push(mname.clone());
        if mname != name {
            continue;
        }
        let mut data = Vec::with_capacity(rows * cols);
        while data.len() < rows * cols {
            let Some((m, l)) = lines.next() else {
                return Err(format!(
                    "the table `{name}` (line {}) ends after {} of its {} values",
                    n + 1,
                    data.len(),
                    rows * cols
                ));
            };
            for tok in strip_comment(l)
                .split(|c: char| c.is_whitespace() || c == ',' || c == ';')
                .filter(|s| !s.is_empty())
            {
                let v: f64 = tok.parse().map_err(|_| {
                    format!(
                        "`{tok}` on line {} of the table file is not a number",
                        m + 1
                    )
                })?;
                data.push(v);
            }
        }
        if data.len() > rows * cols {
            return Err(format!(
                "the table `{name}` has more values than its {rows}×{cols}"
            ));
        }
        return Ok(Matrix { rows, cols, data });
    }
    Err(if found.is_empty() {
        format!("the table file holds no matrix (looking for `{name}`)")
    } else {
        format!(
            "the table file holds no matrix `{name}` (it holds {})",
            found.join(", ")
        )
    })
}

/// A CSV file: `header_lines` lines skipped, then rows of numbers.
pub fn read_csv_matrix(text: &str, delimiter: &str, header_lines: usize) -> Result<Matrix, String> {
    let delim = delimiter.chars().next().unwrap_or(',');
    let mut data = Vec::new();
    let mut cols = 0;
    let mut rows = 0;
    for (n, line) in text.lines().enumerate().skip(header_lines) {
        if line.trim().is_empty() {
            continue;
        }
        let mut row = Vec::new();
        for tok in line.split(delim) {
            let tok = tok.trim();
            let v: f64 = tok.parse().map_err(|_| {
                format!("`{tok}` on line {} of the CSV file is not a number", n + 1)
            })?;
            row.push(v);
        }
        if rows == 0 {
            cols = row.len();
        } else if row.len() != cols {
            return Err(format!(
                "line {} of the CSV file has {} columns, the first row {cols}",
                n + 1,
                row.len()
            ));
        }
        rows += 1;
        data.extend(row);
    }
    Ok(Matrix { rows, cols, data })
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "#1\n\
        double tab1(3,2)   # comment line\n\
          0   0\n\
          1   1   # one\n\
          2   4\n\
        \n\
        double tab2(2,2)\n\
          0 1, 2 3\n";

    #[test]
    fn reads_the_named_matrix() {
        let m = read_text_matrix(FILE, "tab1").unwrap();
        assert_eq!((m.rows, m.cols), (3, 2));
        assert_eq!(m.data, vec![0.0, 0.0, 1.0, 1.0, 2.0, 4.0]);
        let m = read_text_matrix(FILE, "tab2").unwrap();
        assert_eq!(m.data, vec![0.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn reports_missing_and_short_matrices() {
        let e = read_text_matrix(FILE, "tab3").unwrap_err();
        assert!(e.contains("tab1, tab2"), "{e}");
        let e = read_text_matrix("#1\ndouble a(2,2)\n1 2 3\n", "a").unwrap_err();
        assert!(e.contains("3 of its 4"), "{e}");
        assert!(read_text_matrix("double a(1,1)\n1\n", "a").is_err());
        let e = read_text_matrix("#1\ndouble a(1,1)\nx\n", "a").unwrap_err();
        assert!(e.contains("not a number"), "{e}");
    }

    #[test]
    fn reads_csv() {
        let m = read_csv_matrix("t,y\n0,1\n1,2\n", ",", 1).unwrap();
        assert_eq!((m.rows, m.cols), (2, 2));
        assert_eq!(m.data, vec![0.0, 1.0, 1.0, 2.0]);
        assert!(read_csv_matrix("0,1\n1\n", ",", 0).is_err());
    }
}
