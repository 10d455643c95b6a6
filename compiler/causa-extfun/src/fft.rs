//! `ModelicaFFT`: the real discrete Fourier transform behind
//! `Modelica.Math.FastFourierTransform` (MSL 4.1.0 `ModelicaFFT.c`,
//! `ModelicaFFT_kiss_fftr`): for `u[nu]` with `nu` even, the bins
//! `k = 0..nu/2` of `X_k = Σ_n u_n e^{-2πi k n / nu}` as amplitudes
//! `|X_k| / (nu/2 + 1)` and phases `atan2(Im X_k, Re X_k)` (radians), the
//! library's own scaling. Computed directly (O(nu²)), with each angle
//! reduced exactly (`k n mod nu`) before the trigonometric functions.

/// `(info, amplitudes, phases)`: `info` is 0, or 1 when `nu` is odd.
pub fn real_fft(u: &[f64]) -> (i64, Vec<f64>, Vec<f64>) {
    let nu = u.len();
    if !nu.is_multiple_of(2) {
        return (1, Vec::new(), Vec::new());
    }
    let nf = nu / 2 + 1;
    let mut amplitudes = Vec::with_capacity(nf);
    let mut phases = Vec::with_capacity(nf);
    for k in 0..nf {
        let (mut re, mut im) = (0.0, 0.0);
        for (n, &x) in u.iter().enumerate() {
            let m = (k * n) % nu;
            let angle = std::f64::consts::TAU * m as f64 / nu as f64;
            re += x * angle.cos();
            im -= x * angle.sin();
        }
        amplitudes.push((re * re + im * im).sqrt() / nf as f64);
        phases.push(im.atan2(re));
    }
    (0, amplitudes, phases)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_and_sine_bins() {
        // u_n = 2 + 3 cos(2π 2n/8) + 1 sin(2π 3n/8): X_0 = 16, X_2 = 12,
        // X_3 = -4i, scaled by 1/(8/2 + 1) = 1/5.
        let u: Vec<f64> = (0..8)
            .map(|n| {
                let t = std::f64::consts::TAU * n as f64 / 8.0;
                2.0 + 3.0 * (2.0 * t).cos() + (3.0 * t).sin()
            })
            .collect();
        let (info, a, p) = real_fft(&u);
        assert_eq!(info, 0);
        let want = [16.0 / 5.0, 0.0, 12.0 / 5.0, 4.0 / 5.0, 0.0];
        for (x, w) in a.iter().zip(want) {
            assert!((x - w).abs() < 1e-12, "{a:?}");
        }
        assert!(p[2].abs() < 1e-12);
        assert!((p[3] + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(real_fft(&[1.0, 2.0, 3.0]).0, 1);
    }
}
