//! `ModelicaRandom`: Vigna's xorshift generators (xorshift64*,
//! xorshift128+, xorshift1024*; S. Vigna, "An experimental exploration of
//! Marsaglia's xorshift generators, scrambled", ACM TOMS 42 (2016)) on the
//! Integer state vectors of `Modelica.Math.Random.Generators` (pairs of
//! 32-bit Integers, low word first, form one 64-bit word), the impure
//! generator with its global state, and the automatic seed.

use std::sync::Mutex;

/// A 64-bit word as a Real in (0, 1): signed, times 2⁻⁶⁴, plus 1/2 (the
/// mapping the MSL documents, after Doornik's "Conversion of
/// high-period random numbers to floating point").
pub fn to_unit(x: u64) -> f64 {
    (x as i64) as f64 * 5.421_010_862_427_522e-20 + 0.5
}

fn words(state: &[i64]) -> Vec<u64> {
    state
        .chunks(2)
        .map(|p| (p[0] as u32 as u64) | ((p.get(1).copied().unwrap_or(0) as u32 as u64) << 32))
        .collect()
}

fn ints(words: &[u64]) -> Vec<i64> {
    let mut out = Vec::with_capacity(2 * words.len());
    for &w in words {
        out.push(w as u32 as i32 as i64);
        out.push((w >> 32) as u32 as i32 as i64);
    }
    out
}

fn check(state: &[i64], n: usize, name: &str) -> Result<(), String> {
    if state.len() != n {
        return Err(format!(
            "{name} needs a state of {n} Integers, not {}",
            state.len()
        ));
    }
    Ok(())
}

/// xorshift64*: `(stateOut, y)` from a state of 2 Integers.
pub fn xorshift64star(state: &[i64]) -> Result<(Vec<i64>, f64), String> {
    check(state, 2, "xorshift64*")?;
    let mut x = words(state)[0];
    x ^= x >> 12;
    x ^= x << 25;
    x ^= x >> 27;
    x = x.wrapping_mul(2_685_821_657_736_338_717);
    Ok((ints(&[x]), to_unit(x)))
}

/// xorshift128+: `(stateOut, y)` from a state of 4 Integers.
pub fn xorshift128plus(state: &[i64]) -> Result<(Vec<i64>, f64), String> {
    check(state, 4, "xorshift128+")?;
    let w = words(state);
    let (mut s1, s0) = (w[0], w[1]);
    s1 ^= s1 << 23;
    let new1 = (s1 ^ s0 ^ (s1 >> 17) ^ (s0 >> 26)).wrapping_add(s0);
    Ok((ints(&[s0, new1]), to_unit(new1)))
}

fn step1024(s: &mut [u64; 16], p: &mut usize) -> f64 {
    *p &= 15;
    let mut s0 = s[*p];
    *p = (*p + 1) & 15;
    let mut s1 = s[*p];
    s1 ^= s1 << 31;
    s1 ^= s1 >> 11;
    s0 ^= s0 >> 30;
    s[*p] = s0 ^ s1;
    to_unit(s[*p].wrapping_mul(1_181_783_497_276_652_981))
}

/// xorshift1024*: `(stateOut, y)` from a state of 33 Integers (16 words
/// and the index).
pub fn xorshift1024star(state: &[i64]) -> Result<(Vec<i64>, f64), String> {
    check(state, 33, "xorshift1024*")?;
    let w = words(&state[..32]);
    let mut s = [0u64; 16];
    s.copy_from_slice(&w);
    let mut p = state[32] as usize;
    let y = step1024(&mut s, &mut p);
    let mut out = ints(&s);
    out.push(p as i64);
    Ok((out, y))
}

/// The impure generator's global state (`setInternalState` /
/// `impureRandom`), one per simulation.
#[derive(Debug, Default)]
pub struct Impure {
    state: Mutex<Option<([u64; 16], usize, i64)>>,
}

impl Impure {
    /// `ModelicaRandom_setInternalState_xorshift1024star(state, id)`.
    pub fn set_state(&self, state: &[i64], id: i64) -> Result<(), String> {
        check(state, 33, "the impure generator")?;
        let mut s = [0u64; 16];
        s.copy_from_slice(&words(&state[..32]));
        *self.state.lock().map_err(|e| e.to_string())? = Some((s, state[32] as usize, id));
        Ok(())
    }

    /// `ModelicaRandom_impureRandom_xorshift1024star(id)`.
    pub fn next(&self, id: i64) -> Result<f64, String> {
        let mut g = self.state.lock().map_err(|e| e.to_string())?;
        match g.as_mut() {
            Some((s, p, sid)) if *sid == id => Ok(step1024(s, p)),
            _ => Err("impureRandom is called before initializeImpureRandom".into()),
        }
    }
}

/// `ModelicaRandom_automaticGlobalSeed`: from the wall clock (the
/// milliseconds of the current day) and the process id, never zero.
pub fn automatic_global_seed() -> i64 {
    let ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() % 86_400_000)
        .unwrap_or(0) as i64;
    1 + ms + 6007 * std::process::id() as i64 % 100_000
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xorshift64star_by_hand() {
        // State 1: x = 1; x ^= x >> 12 → 1; x ^= x << 25 → 1 + 2^25;
        // x ^= x >> 27 → unchanged; times the multiplier.
        let (out, y) = xorshift64star(&[1, 0]).unwrap();
        let x = (1u64 + (1 << 25)).wrapping_mul(2_685_821_657_736_338_717);
        assert_eq!(
            out,
            vec![x as u32 as i32 as i64, (x >> 32) as u32 as i32 as i64]
        );
        assert_eq!(y, to_unit(x));
        assert!(y > 0.0 && y < 1.0);
    }

    #[test]
    fn xorshift128plus_by_hand() {
        // s1 = 1, s0 = 2: s1 ^= s1 << 23 → 1 + 2^23; new = (s1 ^ 2 ^ 64 ^ 0) + 2.
        let (out, y) = xorshift128plus(&[1, 0, 2, 0]).unwrap();
        let s1 = 1u64 + (1 << 23);
        let new = (s1 ^ 2 ^ (s1 >> 17)) + 2;
        assert_eq!(out, vec![2, 0, new as i64, 0]);
        assert_eq!(y, to_unit(new));
    }

    #[test]
    fn xorshift1024star_and_the_impure_generator_agree() {
        let mut state: Vec<i64> = (1..=32).collect();
        state.push(0);
        let (out, y) = xorshift1024star(&state).unwrap();
        assert_eq!(out[32], 1);
        let g = Impure::default();
        assert!(g.next(7).is_err());
        g.set_state(&state, 7).unwrap();
        assert_eq!(g.next(7).unwrap(), y);
        let (_, y2) = xorshift1024star(&out).unwrap();
        assert_eq!(g.next(7).unwrap(), y2);
        assert!(g.next(8).is_err());
        assert!(xorshift1024star(&state[..5]).is_err());
    }

    #[test]
    fn unit_mapping_stays_inside() {
        assert_eq!(to_unit(0), 0.5);
        // -1 · 2⁻⁶⁴ + 1/2 rounds to 1/2; the most negative word maps to 0.
        assert_eq!(to_unit(u64::MAX), 0.5);
        assert_eq!(to_unit(1 << 63), 0.0);
        assert!(to_unit(i64::MAX as u64) <= 1.0);
        assert_ne!(automatic_global_seed(), 0);
    }
}
