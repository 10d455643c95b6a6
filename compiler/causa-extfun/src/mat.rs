//! MATLAB MAT files, natively: the `ModelicaIO` functions that read and
//! write one 2-D Real matrix by name (`readMatrixSize`, `readRealMatrix`,
//! `writeRealMatrix` of `Modelica.Utilities.Streams`), and MAT-file tables.
//!
//! Formats: level 4 (MSL's "4"), level 5 (MSL's "6") and level 5 with
//! zlib-compressed elements (MSL's "7"). Level 7.3 is HDF5 and is refused
//! with a message. Reading accepts either byte order and any numeric
//! storage type of a numeric class (MATLAB stores a double matrix of
//! small integers as int8, say); writing is little-endian doubles.
//!
//! Matrices are row-major here ([`Matrix::data`]), as Modelica arrays
//! are; MAT files store them column-major.
//!
//! Invariants: no IO (bytes in, bytes out); malformed input is an `Err`
//! naming the matrix, never a panic.

/// A 2-D Real matrix, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix {
    pub rows: usize,
    pub cols: usize,
    pub data: Vec<f64>,
}

/// The MAT-file version to write (MSL's `format` argument).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Version {
    V4,
    V6,
    V7,
}

impl Version {
    /// MSL's format strings: "4", "6", "7" ("7.3" is HDF5: refused).
    pub fn from_format(s: &str) -> Result<Version, String> {
        match s.trim() {
            "4" => Ok(Version::V4),
            "6" => Ok(Version::V6),
            "7" => Ok(Version::V7),
            "7.3" => Err("MAT v7.3 (HDF5) files are not supported".into()),
            other => Err(format!(
                "`{other}` is not a MAT-file format (\"4\", \"6\" or \"7\")"
            )),
        }
    }
}

/// One variable of a file, as far as reading it needs.
struct Var {
    name: String,
    dims: Vec<usize>,
    /// Column-major values, or why the variable is not a Real matrix.
    data: Result<Vec<f64>, String>,
    /// Where the variable's bytes are in the (uncompressed-level) file,
    /// for replacing it when appending.
    span: (usize, usize),
}

/// The file's level and its variables.
enum Parsed {
    V4(Vec<Var>),
    V5(Vec<Var>),
}

fn is_v5(bytes: &[u8]) -> bool {
    bytes.len() >= 128 && (&bytes[126..128] == b"IM" || &bytes[126..128] == b"MI")
}

fn parse(bytes: &[u8]) -> Result<Parsed, String> {
    if bytes.len() >= 128 && bytes.starts_with(b"MATLAB 7.3") {
        return Err("MAT v7.3 (HDF5) files are not supported".into());
    }
    if is_v5(bytes) {
        Ok(Parsed::V5(parse_v5(bytes)?))
    } else {
        Ok(Parsed::V4(parse_v4(bytes)?))
    }
}

fn find<'v>(vars: &'v [Var], name: &str) -> Result<&'v Var, String> {
    vars.iter().find(|v| v.name == name).ok_or_else(|| {
        let names: Vec<&str> = vars.iter().map(|v| v.name.as_str()).collect();
        format!(
            "there is no matrix `{name}` in the file (it has: {})",
            if names.is_empty() {
                "none".to_owned()
            } else {
                names.join(", ")
            }
        )
    })
}

fn vars(p: &Parsed) -> &[Var] {
    match p {
        Parsed::V4(v) | Parsed::V5(v) => v,
    }
}

fn dims2(v: &Var) -> Result<(usize, usize), String> {
    match v.dims.as_slice() {
        [r, c] => Ok((*r, *c)),
        d => Err(format!(
            "the array `{}` has {} dimensions, not 2",
            v.name,
            d.len()
        )),
    }
}

/// The rows and columns of the matrix `name` (`ModelicaIO_readMatrixSizes`).
pub fn matrix_size(bytes: &[u8], name: &str) -> Result<(usize, usize), String> {
    let p = parse(bytes)?;
    dims2(find(vars(&p), name)?)
}

/// The matrix `name` (`ModelicaIO_readRealMatrix`).
pub fn read_matrix(bytes: &[u8], name: &str) -> Result<Matrix, String> {
    let p = parse(bytes)?;
    let v = find(vars(&p), name)?;
    let (rows, cols) = dims2(v)?;
    let col_major = v.data.clone().map_err(|e| format!("`{name}`: {e}"))?;
    let mut data = vec![0.0; rows * cols];
    for c in 0..cols {
        for r in 0..rows {
            data[r * cols + c] = col_major[c * rows + r];
        }
    }
    Ok(Matrix { rows, cols, data })
}

/// Writes `m` as `name`: a new file of `version`, or, with `existing`
/// bytes (MSL's append mode), that file with `m` added in its own level
/// (replacing a matrix of the same name; `version` is then ignored, as
/// in MSL).
pub fn write_matrix(
    existing: Option<&[u8]>,
    name: &str,
    m: &Matrix,
    version: Version,
) -> Result<Vec<u8>, String> {
    if m.data.len() != m.rows * m.cols {
        return Err(format!(
            "the matrix `{name}` has {} elements, not {}×{}",
            m.data.len(),
            m.rows,
            m.cols
        ));
    }
    if name.is_empty() || name.len() > 63 {
        return Err(format!("`{name}` is not a MAT-file variable name"));
    }
    let col_major: Vec<f64> = (0..m.cols)
        .flat_map(|c| (0..m.rows).map(move |r| m.data[r * m.cols + c]))
        .collect();
    let Some(old) = existing.filter(|b| !b.is_empty()) else {
        return Ok(match version {
            Version::V4 => v4_element(name, m.rows, m.cols, &col_major),
            Version::V6 | Version::V7 => {
                let mut out = v5_header();
                out.extend(v5_element(
                    name,
                    m.rows,
                    m.cols,
                    &col_major,
                    version == Version::V7,
                )?);
                out
            }
        });
    };
    let parsed = parse(old)?;
    // Keep the other variables' bytes as they are.
    let mut out = Vec::with_capacity(old.len() + 16 + 8 * col_major.len());
    let mut at = 0;
    let compressed = match &parsed {
        Parsed::V4(_) => false,
        Parsed::V5(vs) => {
            if &old[126..128] != b"IM" {
                return Err("appending to a big-endian MAT file is not supported".into());
            }
            out.extend_from_slice(&old[..128]);
            at = 128;
            // Compress when the file already does (a v7 file).
            vs.iter()
                .any(|v| old.get(v.span.0) == Some(&(MI_COMPRESSED as u8)))
        }
    };
    for v in vars(&parsed) {
        if v.name == name {
            out.extend_from_slice(&old[at..v.span.0]);
            at = v.span.1;
        }
    }
    out.extend_from_slice(&old[at..]);
    match parsed {
        Parsed::V4(_) => out.extend(v4_element(name, m.rows, m.cols, &col_major)),
        Parsed::V5(_) => out.extend(v5_element(name, m.rows, m.cols, &col_major, compressed)?),
    }
    Ok(out)
}

// ---- level 4 ----

fn v4_element(name: &str, rows: usize, cols: usize, col_major: &[f64]) -> Vec<u8> {
    let mut out = Vec::with_capacity(20 + name.len() + 1 + 8 * col_major.len());
    // MOPT 0000: little-endian IEEE, double, full numeric matrix.
    for x in [0u32, rows as u32, cols as u32, 0, name.len() as u32 + 1] {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out.extend_from_slice(name.as_bytes());
    out.push(0);
    for x in col_major {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}

#[derive(Clone, Copy)]
enum Endian {
    Little,
    Big,
}

fn u32_at(b: &[u8], at: usize, e: Endian) -> Option<u32> {
    let s: [u8; 4] = b.get(at..at + 4)?.try_into().ok()?;
    Some(match e {
        Endian::Little => u32::from_le_bytes(s),
        Endian::Big => u32::from_be_bytes(s),
    })
}

fn parse_v4(b: &[u8]) -> Result<Vec<Var>, String> {
    let mut out = Vec::new();
    let mut at = 0;
    let short = || "the MAT file ends inside a matrix header".to_owned();
    while at < b.len() {
        let start = at;
        // The byte order is the one that makes the type a valid MOPT.
        let le = u32_at(b, at, Endian::Little).ok_or_else(short)?;
        let e = if le < 1000 {
            Endian::Little
        } else {
            Endian::Big
        };
        let h = |k: usize| u32_at(b, at + 4 * k, e).ok_or_else(short);
        let mopt = h(0)?;
        let (rows, cols, imagf, namlen) = (h(1)? as usize, h(2)? as usize, h(3)?, h(4)? as usize);
        if mopt >= 5000 || (mopt / 100) % 10 != 0 {
            return Err(format!(
                "this is not a MAT file (a level-4 matrix type of {mopt} at byte {at})"
            ));
        }
        let m = mopt / 1000;
        let p = (mopt / 10) % 10;
        let t = mopt % 10;
        let elem_endian = if m == 0 { Endian::Little } else { Endian::Big };
        if m > 1 {
            return Err("MAT files in VAX or Cray number formats are not supported".into());
        }
        at += 20;
        let name_bytes = b.get(at..at + namlen).ok_or_else(short)?;
        let name = String::from_utf8_lossy(name_bytes)
            .trim_end_matches('\0')
            .to_owned();
        at += namlen;
        let width = match p {
            0 => 8,
            1 | 2 => 4,
            3 | 4 => 2,
            5 => 1,
            _ => return Err(format!("`{name}`: the level-4 precision {p} is unknown")),
        };
        let n = rows
            .checked_mul(cols)
            .and_then(|n| n.checked_mul(width))
            .ok_or_else(|| format!("`{name}`: the size {rows}×{cols} is too large"))?;
        let parts = if imagf != 0 { 2 } else { 1 };
        let real = b
            .get(at..at + n)
            .ok_or_else(|| format!("the MAT file ends inside the matrix `{name}`"))?;
        let data = if t != 0 {
            Err("it is not a full numeric matrix (text or sparse)".to_owned())
        } else if imagf != 0 {
            Err("it is complex".to_owned())
        } else {
            Ok(real
                .chunks_exact(width)
                .map(|c| v4_number(c, p, elem_endian))
                .collect())
        };
        at += n * parts;
        if at > b.len() {
            return Err(format!("the MAT file ends inside the matrix `{name}`"));
        }
        out.push(Var {
            name,
            dims: vec![rows, cols],
            data,
            span: (start, at),
        });
    }
    Ok(out)
}

fn v4_number(c: &[u8], p: u32, e: Endian) -> f64 {
    let mut a = [0u8; 8];
    a[..c.len()].copy_from_slice(c);
    if matches!(e, Endian::Big) {
        a[..c.len()].reverse();
    }
    match p {
        0 => f64::from_le_bytes(a),
        1 => f64::from(f32::from_le_bytes([a[0], a[1], a[2], a[3]])),
        2 => f64::from(i32::from_le_bytes([a[0], a[1], a[2], a[3]])),
        3 => f64::from(i16::from_le_bytes([a[0], a[1]])),
        4 => f64::from(u16::from_le_bytes([a[0], a[1]])),
        _ => f64::from(a[0]),
    }
}

// ---- level 5 ----

const MI_INT8: u32 = 1;
const MI_UINT32: u32 = 6;
const MI_INT32: u32 = 5;
const MI_DOUBLE: u32 = 9;
const MI_MATRIX: u32 = 14;
const MI_COMPRESSED: u32 = 15;
const MX_DOUBLE_CLASS: u32 = 6;

fn v5_header() -> Vec<u8> {
    let mut h = b"MATLAB 5.0 MAT-file, Platform: causa, Created by: Causa".to_vec();
    h.resize(116, b' ');
    h.extend_from_slice(&[0; 8]);
    h.extend_from_slice(&0x0100u16.to_le_bytes());
    h.extend_from_slice(b"IM");
    h
}

fn pad8(v: &mut Vec<u8>) {
    while !v.len().is_multiple_of(8) {
        v.push(0);
    }
}

fn sub_element(out: &mut Vec<u8>, ty: u32, data: &[u8]) {
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
    pad8(out);
}

fn v5_element(
    name: &str,
    rows: usize,
    cols: usize,
    col_major: &[f64],
    compress: bool,
) -> Result<Vec<u8>, String> {
    let (r, c) = (
        i32::try_from(rows).map_err(|_| format!("`{name}` has too many rows"))?,
        i32::try_from(cols).map_err(|_| format!("`{name}` has too many columns"))?,
    );
    let mut body = Vec::new();
    let mut flags = MX_DOUBLE_CLASS.to_le_bytes().to_vec();
    flags.extend_from_slice(&[0; 4]);
    sub_element(&mut body, MI_UINT32, &flags);
    let mut dims = r.to_le_bytes().to_vec();
    dims.extend_from_slice(&c.to_le_bytes());
    sub_element(&mut body, MI_INT32, &dims);
    sub_element(&mut body, MI_INT8, name.as_bytes());
    let data: Vec<u8> = col_major.iter().flat_map(|x| x.to_le_bytes()).collect();
    sub_element(&mut body, MI_DOUBLE, &data);
    let mut matrix = Vec::with_capacity(8 + body.len());
    matrix.extend_from_slice(&MI_MATRIX.to_le_bytes());
    matrix.extend_from_slice(&(body.len() as u32).to_le_bytes());
    matrix.extend(body);
    if !compress {
        return Ok(matrix);
    }
    let z = miniz_oxide::deflate::compress_to_vec_zlib(&matrix, 6);
    let mut out = Vec::with_capacity(8 + z.len());
    out.extend_from_slice(&MI_COMPRESSED.to_le_bytes());
    out.extend_from_slice(
        &u32::try_from(z.len())
            .map_err(|_| format!("`{name}` is too large"))?
            .to_le_bytes(),
    );
    out.extend(z);
    Ok(out)
}

/// A data element's tag: type, byte count, header length (4 for the
/// small format, 8 else).
fn tag(b: &[u8], at: usize, e: Endian) -> Option<(u32, usize, usize)> {
    let first = u32_at(b, at, e)?;
    if first >> 16 != 0 {
        Some((first & 0xffff, (first >> 16) as usize, 4))
    } else {
        Some((first, u32_at(b, at + 4, e)? as usize, 8))
    }
}

fn parse_v5(b: &[u8]) -> Result<Vec<Var>, String> {
    let e = if &b[126..128] == b"IM" {
        Endian::Little
    } else {
        Endian::Big
    };
    let mut out = Vec::new();
    let mut at = 128;
    while at + 8 <= b.len() {
        let start = at;
        let (ty, n, head) = tag(b, at, e).ok_or("the MAT file ends inside a tag")?;
        let body = b
            .get(at + head..at + head + n)
            .ok_or("the MAT file ends inside a data element")?;
        at += head + n;
        match ty {
            MI_MATRIX => {
                pad_to(&mut at, head);
                if let Some(mut v) = v5_matrix(body, e)? {
                    v.span = (start, at.min(b.len()));
                    out.push(v);
                }
            }
            MI_COMPRESSED => {
                let raw = miniz_oxide::inflate::decompress_to_vec_zlib(body)
                    .map_err(|err| format!("a compressed element cannot be inflated: {err:?}"))?;
                let (ity, inn, ihead) = tag(&raw, 0, e).ok_or("a compressed element is empty")?;
                if ity == MI_MATRIX {
                    let ibody = raw
                        .get(ihead..ihead + inn)
                        .ok_or("a compressed element ends inside its matrix")?;
                    if let Some(mut v) = v5_matrix(ibody, e)? {
                        v.span = (start, at);
                        out.push(v);
                    }
                }
            }
            _ => pad_to(&mut at, head),
        }
    }
    Ok(out)
}

fn pad_to(at: &mut usize, head: usize) {
    if head == 8 {
        *at = (*at).div_ceil(8) * 8;
    }
}

/// The sub-elements of a matrix element: (type, bytes).
fn sub_elements(b: &[u8], e: Endian) -> Result<Vec<(u32, &[u8])>, String> {
    let mut out = Vec::new();
    let mut at = 0;
    while at + 4 <= b.len() {
        let (ty, n, head) = tag(b, at, e).ok_or("a matrix ends inside a tag")?;
        let data = b
            .get(at + head..at + head + n)
            .ok_or("a matrix ends inside a sub-element")?;
        out.push((ty, data));
        at += head + n;
        at = at.div_ceil(8) * 8;
    }
    Ok(out)
}

fn numbers(ty: u32, d: &[u8], e: Endian) -> Result<Vec<f64>, String> {
    let width = match ty {
        1 | 2 => 1,
        3 | 4 => 2,
        5..=7 => 4,
        9 | 12 | 13 => 8,
        _ => return Err(format!("the storage type {ty} is not numeric")),
    };
    Ok(d.chunks_exact(width)
        .map(|c| {
            let mut a = [0u8; 8];
            a[..width].copy_from_slice(c);
            if matches!(e, Endian::Big) {
                a[..width].reverse();
            }
            match ty {
                1 => f64::from(a[0] as i8),
                2 => f64::from(a[0]),
                3 => f64::from(i16::from_le_bytes([a[0], a[1]])),
                4 => f64::from(u16::from_le_bytes([a[0], a[1]])),
                5 => f64::from(i32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                6 => f64::from(u32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                7 => f64::from(f32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                9 => f64::from_le_bytes(a),
                12 => i64::from_le_bytes(a) as f64,
                _ => u64::from_le_bytes(a) as f64,
            }
        })
        .collect())
}

fn v5_matrix(b: &[u8], e: Endian) -> Result<Option<Var>, String> {
    let subs = sub_elements(b, e)?;
    let [(_, flags), (_, dims), (_, name), rest @ ..] = subs.as_slice() else {
        // An empty matrix element (MATLAB writes one for `[]`).
        return Ok(None);
    };
    let f = u32_at(flags, 0, e).ok_or("a matrix's flags are short")?;
    let class = f & 0xff;
    let complex = f & 0x0800 != 0;
    let dims: Vec<usize> = numbers(MI_INT32, dims, e)?
        .into_iter()
        .map(|d| d as usize)
        .collect();
    let name = String::from_utf8_lossy(name).into_owned();
    let data = if !(6..=15).contains(&class) {
        Err(format!(
            "it is not a numeric matrix (MAT class {})",
            match class {
                1 => "cell",
                2 => "struct",
                3 => "object",
                4 => "char",
                5 => "sparse",
                _ => "unknown",
            }
        ))
    } else if complex {
        Err("it is complex".to_owned())
    } else {
        match rest.first() {
            Some((ty, d)) => {
                let v = numbers(*ty, d, e)?;
                if v.len() == dims.iter().product::<usize>() {
                    Ok(v)
                } else {
                    Err(format!(
                        "it has {} values for the dimensions {dims:?}",
                        v.len()
                    ))
                }
            }
            None => Err("it has no values".to_owned()),
        }
    };
    Ok(Some(Var {
        name,
        dims,
        data,
        span: (0, 0),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn a32() -> Matrix {
        Matrix {
            rows: 3,
            cols: 2,
            data: vec![11.0, 12.0, 21.0, 22.0, 31.0, 32.0],
        }
    }

    #[test]
    fn every_version_reads_back_what_it_wrote() {
        for v in [Version::V4, Version::V6, Version::V7] {
            let bytes = write_matrix(None, "Matrix_A", &a32(), v).unwrap();
            assert_eq!(matrix_size(&bytes, "Matrix_A").unwrap(), (3, 2), "{v:?}");
            assert_eq!(read_matrix(&bytes, "Matrix_A").unwrap(), a32(), "{v:?}");
        }
    }

    #[test]
    fn a_level_4_file_has_the_documented_layout() {
        let m = Matrix {
            rows: 1,
            cols: 2,
            data: vec![1.0, 2.0],
        };
        let b = write_matrix(None, "x", &m, Version::V4).unwrap();
        // type, mrows, ncols, imagf, namlen; "x\0"; two doubles.
        assert_eq!(b.len(), 20 + 2 + 16);
        assert_eq!(&b[4..8], &1u32.to_le_bytes());
        assert_eq!(&b[8..12], &2u32.to_le_bytes());
        assert_eq!(&b[20..22], b"x\0");
        assert_eq!(&b[22..30], &1.0f64.to_le_bytes());
    }

    #[test]
    fn appending_keeps_the_others_and_replaces_the_same_name() {
        let b = write_matrix(None, "Matrix_A", &a32(), Version::V4).unwrap();
        let one = Matrix {
            rows: 1,
            cols: 1,
            data: vec![5.0],
        };
        // The format is ignored when appending (the file's own is kept).
        let b = write_matrix(Some(&b), "Matrix_B", &one, Version::V6).unwrap();
        assert_eq!(read_matrix(&b, "Matrix_A").unwrap(), a32());
        assert_eq!(read_matrix(&b, "Matrix_B").unwrap(), one);
        let b = write_matrix(Some(&b), "Matrix_A", &one, Version::V4).unwrap();
        assert_eq!(read_matrix(&b, "Matrix_A").unwrap(), one);
        assert_eq!(read_matrix(&b, "Matrix_B").unwrap(), one);
        for v in [Version::V6, Version::V7] {
            let b = write_matrix(None, "Matrix_A", &a32(), v).unwrap();
            let b = write_matrix(Some(&b), "Matrix_B", &one, Version::V4).unwrap();
            assert!(is_v5(&b));
            assert_eq!(read_matrix(&b, "Matrix_A").unwrap(), a32());
            assert_eq!(read_matrix(&b, "Matrix_B").unwrap(), one);
        }
    }

    /// A level-5 matrix of class double stored as int8 (as MATLAB saves
    /// small integers), built by hand, big-endian and compressed.
    #[test]
    fn a_hand_built_compressed_big_endian_int8_matrix_reads() {
        let be = |x: u32| x.to_be_bytes();
        let mut body = Vec::new();
        // flags: double class; dims 2×2 (int32); name "M" (small element);
        // values 1 2 3 4 column-major as int8.
        body.extend(be(MI_UINT32));
        body.extend(be(8));
        body.extend(be(MX_DOUBLE_CLASS));
        body.extend([0; 4]);
        body.extend(be(MI_INT32));
        body.extend(be(8));
        body.extend(2i32.to_be_bytes());
        body.extend(2i32.to_be_bytes());
        body.extend(be((1 << 16) | MI_INT8));
        body.extend(b"M\0\0\0");
        body.extend(be(MI_INT8));
        body.extend(be(4));
        body.extend([1, 2, 3, 4, 0, 0, 0, 0]);
        let mut el = be(MI_MATRIX).to_vec();
        el.extend(be(body.len() as u32));
        el.extend(body);
        let z = miniz_oxide::deflate::compress_to_vec_zlib(&el, 6);
        let mut file = vec![b' '; 124];
        file.extend(0x0100u16.to_be_bytes());
        file.extend(b"MI");
        file.extend(be(MI_COMPRESSED));
        file.extend(be(z.len() as u32));
        file.extend(z);
        let m = read_matrix(&file, "M").unwrap();
        assert_eq!((m.rows, m.cols), (2, 2));
        // Column-major [1 2 3 4] is the matrix [1 3; 2 4].
        assert_eq!(m.data, vec![1.0, 3.0, 2.0, 4.0]);
    }

    #[test]
    fn errors_name_the_matrix() {
        let b = write_matrix(None, "Matrix_A", &a32(), Version::V6).unwrap();
        let e = read_matrix(&b, "Matrix_C").unwrap_err();
        assert!(e.contains("Matrix_C") && e.contains("Matrix_A"), "{e}");
        assert!(read_matrix(b"not a mat file at all", "A").is_err());
        let mut truncated = b.clone();
        truncated.truncate(150);
        assert!(read_matrix(&truncated, "Matrix_A").is_err());
        assert!(Version::from_format("7.3").is_err());
        assert!(Version::from_format("5").is_err());
    }
}
