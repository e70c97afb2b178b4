//! Small statistics for `diagnose`: the F and Student-t distributions (through the regularized
//! incomplete beta function), the effective sample size of an autocorrelated residual, and a
//! seeded random number generator for `synth`.

/// ln Gamma(x) for x > 0 (Lanczos approximation, g = 7, 9 terms; |error| < 1e-13).
pub fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Continued fraction of the incomplete beta function (modified Lentz evaluation).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..=300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        // Even step.
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        // Odd step.
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// The regularized incomplete beta function I_x(a, b), a, b > 0, 0 <= x <= 1.
pub fn beta_inc(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    let front = ln_front.exp();
    // The continued fraction converges fast for x < (a + 1) / (a + b + 2); use the symmetry
    // I_x(a, b) = 1 - I_{1-x}(b, a) otherwise.
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_cf(a, b, x) / a
    } else {
        1.0 - front * beta_cf(b, a, 1.0 - x) / b
    }
}

/// P(F > f) for F ~ F(d1, d2).
pub fn f_sf(f: f64, d1: f64, d2: f64) -> f64 {
    if f.is_nan() || f <= 0.0 {
        return 1.0;
    }
    if !f.is_finite() {
        return 0.0;
    }
    beta_inc(0.5 * d2, 0.5 * d1, d2 / (d2 + d1 * f)).clamp(0.0, 1.0)
}

/// Two-sided P(|T| > t) for Student's T with `nu` degrees of freedom.
pub fn t_two_sided(t: f64, nu: f64) -> f64 {
    beta_inc(0.5 * nu, 0.5, nu / (nu + t * t))
}

/// The t quantile with two-sided tail probability `alpha` (e.g. 0.05 -> 1.96 for large nu).
pub fn t_quantile_two_sided(alpha: f64, nu: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1e3);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if t_two_sided(mid, nu) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Lag-1 autocorrelation of the finite samples of `r` (pairs of consecutive finite samples).
pub fn lag1_autocorrelation(r: &[f64]) -> f64 {
    let v: Vec<f64> = r.iter().copied().filter(|x| x.is_finite()).collect();
    if v.len() < 3 {
        return 0.0;
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let var: f64 = v.iter().map(|x| (x - mean) * (x - mean)).sum();
    if var <= 0.0 {
        return 0.0;
    }
    let cov: f64 = r
        .windows(2)
        .filter(|w| w[0].is_finite() && w[1].is_finite())
        .map(|w| (w[0] - mean) * (w[1] - mean))
        .sum();
    cov / var
}

/// Effective number of independent samples of an autocorrelated series of `n` samples whose
/// lag-1 autocorrelation is `rho`, under an AR(1) model: n (1 - rho) / (1 + rho); rho is clamped
/// to [0, 0.999] (negative correlation is not credited) and the result to [2, n].
pub fn effective_samples(n: usize, rho: f64) -> f64 {
    let rho = if rho.is_finite() {
        rho.clamp(0.0, 0.999)
    } else {
        0.999
    };
    (n as f64 * (1.0 - rho) / (1.0 + rho)).clamp(2.0_f64.min(n as f64), n as f64)
}

/// splitmix64: a small, well-mixed, seeded generator (reproducible across platforms).
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x5DEE_CE66_D1CE_4E5B)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_and_beta_match_known_values() {
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
        // I_x(1, 1) = x; I_x(a, 1) = x^a.
        assert!((beta_inc(1.0, 1.0, 0.3) - 0.3).abs() < 1e-12);
        assert!((beta_inc(3.0, 1.0, 0.5) - 0.125).abs() < 1e-12);
        assert!((beta_inc(2.5, 4.0, 0.4) + beta_inc(4.0, 2.5, 0.6) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn f_and_t_tails() {
        // F(1, nu) = T(nu)^2.
        assert!((f_sf(4.0, 1.0, 10.0) - t_two_sided(2.0, 10.0)).abs() < 1e-12);
        // Tabulated: F(1, 10) 5 % point 4.9646; F(3, 20) 1 % point 4.938.
        assert!((f_sf(4.9646, 1.0, 10.0) - 0.05).abs() < 1e-4);
        assert!((f_sf(4.938, 3.0, 20.0) - 0.01).abs() < 1e-4);
        assert_eq!(f_sf(-1.0, 2.0, 10.0), 1.0);
        assert!((t_quantile_two_sided(0.05, 1e6) - 1.95996).abs() < 1e-3);
        assert!((t_quantile_two_sided(0.05, 10.0) - 2.2281).abs() < 1e-3);
    }

    #[test]
    fn effective_samples_shrink_with_correlation() {
        let mut g = Rng::new(1);
        let white: Vec<f64> = (0..20000).map(|_| g.normal()).collect();
        assert!(lag1_autocorrelation(&white).abs() < 0.03);
        let mut ar = vec![0.0; 20000];
        for i in 1..ar.len() {
            ar[i] = 0.9 * ar[i - 1] + white[i];
        }
        let rho = lag1_autocorrelation(&ar);
        assert!((rho - 0.9).abs() < 0.02, "{rho}");
        let ne = effective_samples(20000, rho);
        assert!((ne - 20000.0 * 0.1 / 1.9).abs() < 150.0, "{ne}");
        let m = white.iter().sum::<f64>() / white.len() as f64;
        let v = white.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / white.len() as f64;
        assert!(m.abs() < 0.03 && (v - 1.0).abs() < 0.03);
    }
}
