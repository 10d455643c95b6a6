//! `ModelicaStrings`: the string functions behind
//! `Modelica.Utilities.Strings` (indices are 1-based, as in Modelica;
//! strings are treated as sequences of bytes, as the C functions do).

pub fn length(s: &str) -> i64 {
    s.len() as i64
}

/// `substring(string, startIndex, endIndex)`: empty when `endIndex <
/// startIndex`; indices are clamped to the string.
pub fn substring(s: &str, start: i64, end: i64) -> Result<String, String> {
    let n = s.len() as i64;
    if start < 1 || start > n.max(1) {
        return Err(format!(
            "substring: startIndex = {start} is not in 1..{}",
            n.max(1)
        ));
    }
    let end = end.min(n);
    if end < start {
        return Ok(String::new());
    }
    Ok(String::from_utf8_lossy(&s.as_bytes()[start as usize - 1..end as usize]).into_owned())
}

/// `compare(s1, s2, caseSensitive)`: 1 less, 2 equal, 3 greater
/// (`Modelica.Utilities.Types.Compare`).
pub fn compare(a: &str, b: &str, case_sensitive: bool) -> i64 {
    let ord = if case_sensitive {
        a.as_bytes().cmp(b.as_bytes())
    } else {
        a.to_ascii_lowercase()
            .as_bytes()
            .cmp(b.to_ascii_lowercase().as_bytes())
    };
    match ord {
        std::cmp::Ordering::Less => 1,
        std::cmp::Ordering::Equal => 2,
        std::cmp::Ordering::Greater => 3,
    }
}

/// The index of the first character at or after `start` that is not
/// white space (`length + 1` when there is none).
pub fn skip_white_space(s: &str, start: i64) -> i64 {
    let b = s.as_bytes();
    let mut i = start.max(1) as usize;
    while i <= b.len() && b[i - 1].is_ascii_whitespace() {
        i += 1;
    }
    i as i64
}

/// A 32-bit hash of the string (FNV-1a, as a signed Integer).
pub fn hash_string(s: &str) -> i64 {
    let mut h: u32 = 0x811c_9dc5;
    for &c in s.as_bytes() {
        h ^= c as u32;
        h = h.wrapping_mul(0x0100_0193);
    }
    h as i32 as i64
}

/// `scanReal(string, startIndex, unsigned)`: `(nextIndex, number)`;
/// `nextIndex == startIndex` when no number is found.
pub fn scan_real(s: &str, start: i64, unsigned: bool) -> (i64, f64) {
    let b = s.as_bytes();
    let i0 = skip_white_space(s, start) as usize;
    let mut i = i0;
    let at = |i: usize| b.get(i - 1).copied();
    if !unsigned && matches!(at(i), Some(b'+' | b'-')) {
        i += 1;
    }
    let digits = |mut i: usize| {
        while matches!(at(i), Some(c) if c.is_ascii_digit()) {
            i += 1;
        }
        i
    };
    let int_end = digits(i);
    let mut end = int_end;
    let mut any = int_end > i;
    if at(end) == Some(b'.') {
        let frac_end = digits(end + 1);
        any |= frac_end > end + 1;
        end = frac_end;
    }
    if !any {
        return (start, 0.0);
    }
    if matches!(at(end), Some(b'e' | b'E')) {
        let mut j = end + 1;
        if matches!(at(j), Some(b'+' | b'-')) {
            j += 1;
        }
        let k = digits(j);
        if k > j {
            end = k;
        }
    }
    match s[i0 - 1..end - 1].parse::<f64>() {
        Ok(v) => (end as i64, v),
        Err(_) => (start, 0.0),
    }
}

/// `scanInteger(string, startIndex, unsigned)`: `(nextIndex, number)`.
/// A number with a fraction or exponent is not an Integer.
pub fn scan_integer(s: &str, start: i64, unsigned: bool) -> (i64, i64) {
    let b = s.as_bytes();
    let i0 = skip_white_space(s, start) as usize;
    let mut i = i0;
    if !unsigned && matches!(b.get(i - 1), Some(b'+' | b'-')) {
        i += 1;
    }
    let d0 = i;
    while matches!(b.get(i - 1), Some(c) if c.is_ascii_digit()) {
        i += 1;
    }
    if i == d0 || matches!(b.get(i - 1), Some(b'.' | b'e' | b'E')) {
        return (start, 0);
    }
    match s[i0 - 1..i - 1].parse::<i64>() {
        Ok(v) => (i as i64, v),
        Err(_) => (start, 0),
    }
}

/// `scanString(string, startIndex)`: a string in double quotes (with
/// backslash escapes): `(nextIndex, string)`.
pub fn scan_string(s: &str, start: i64) -> (i64, String) {
    let b = s.as_bytes();
    let i0 = skip_white_space(s, start) as usize;
    if b.get(i0 - 1) != Some(&b'"') {
        return (start, String::new());
    }
    let mut out = Vec::new();
    let mut i = i0 + 1;
    while let Some(&c) = b.get(i - 1) {
        match c {
            b'"' => return (i as i64 + 1, String::from_utf8_lossy(&out).into_owned()),
            b'\\' => {
                if let Some(&n) = b.get(i) {
                    out.push(match n {
                        b'n' => b'\n',
                        b't' => b'\t',
                        other => other,
                    });
                }
                i += 2;
            }
            _ => {
                out.push(c);
                i += 1;
            }
        }
    }
    (start, String::new())
}

/// `scanIdentifier(string, startIndex)`: a Modelica identifier
/// (a letter or `_`, then letters, digits and `_`): `(nextIndex, identifier)`.
pub fn scan_identifier(s: &str, start: i64) -> (i64, String) {
    let b = s.as_bytes();
    let i0 = skip_white_space(s, start) as usize;
    let mut i = i0;
    if !matches!(b.get(i - 1), Some(c) if c.is_ascii_alphabetic() || *c == b'_') {
        return (start, String::new());
    }
    while matches!(b.get(i - 1), Some(c) if c.is_ascii_alphanumeric() || *c == b'_') {
        i += 1;
    }
    (i as i64, s[i0 - 1..i - 1].to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substring_and_length() {
        assert_eq!(length("table.txt"), 9);
        assert_eq!(substring("table.txt", 7, 9).unwrap(), "txt");
        assert_eq!(substring("abc", 2, 10).unwrap(), "bc");
        assert_eq!(substring("abc", 3, 2).unwrap(), "");
        assert!(substring("abc", 0, 2).is_err());
    }

    #[test]
    fn compare_orders_and_folds_case() {
        assert_eq!(compare("a", "b", true), 1);
        assert_eq!(compare("B", "b", false), 2);
        assert_eq!(compare("B", "b", true), 1);
        assert_eq!(compare("c", "b", true), 3);
    }

    #[test]
    fn scanning() {
        assert_eq!(scan_real("  -1.5e2 x", 1, false), (9, -150.0));
        assert_eq!(scan_real("x", 1, false), (1, 0.0));
        assert_eq!(scan_real("-2", 1, true), (1, 0.0));
        assert_eq!(scan_real(".5", 1, false), (3, 0.5));
        assert_eq!(scan_integer(" 42;", 1, false), (4, 42));
        assert_eq!(scan_integer("4.2", 1, false), (1, 0));
        assert_eq!(scan_string(" \"a\\\"b\" c", 1), (8, "a\"b".to_owned()));
        assert_eq!(scan_identifier(" _ab1 + c", 1), (6, "_ab1".to_owned()));
        assert_eq!(scan_identifier("1a", 1), (1, String::new()));
        assert_eq!(skip_white_space("  a", 1), 3);
        assert_eq!(skip_white_space("  ", 1), 3);
    }

    #[test]
    fn hash_is_fnv1a() {
        // FNV-1a of "a" is 0xe40c292c.
        assert_eq!(hash_string("a"), 0xe40c_292c_u32 as i32 as i64);
    }
}
