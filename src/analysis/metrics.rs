//! Error metrics of a simulated signal against its measurement, and the SAE J2951 drive-quality
//! figures of a driven speed trace against its target.
//!
//! Conventions (all over the samples where both values are finite; gaps are excluded):
//! * residual `r = simulated - measured`; `bias = mean(r)` (positive: the model reads high);
//! * `rmse = sqrt(mean(r^2))`, `max_error = max |r|` (with the time where it occurs);
//! * `nrmse = rmse / (max(measured) - min(measured))`, a fraction (0.05 = 5 % of the measured
//!   range); undefined (None) for a constant measurement;
//! * `r2 = 1 - sum r^2 / sum (measured - mean(measured))^2` (1 perfect, 0 no better than the
//!   measured mean, negative worse);
//! * `lag_s` from the peak of the normalised cross-correlation of the mean-removed signals over
//!   lags up to +-[`MAX_LAG_S`] (at most a quarter of the record): **positive lag means the
//!   measurement is delayed behind the model**, `measured(t) ~ simulated(t - lag)` (a sensor
//!   lag shows as a positive value). Sub-sample resolution by a parabola through the peak.

use serde::Serialize;

pub const MAX_LAG_S: f64 = 10.0;

#[derive(Clone, Debug, Default, Serialize)]
pub struct SignalMetrics {
    /// Samples compared (both finite).
    pub n: usize,
    pub rmse: f64,
    pub nrmse: Option<f64>,
    pub max_error: f64,
    pub max_error_time_s: f64,
    pub bias: f64,
    pub r2: Option<f64>,
    pub lag_s: Option<f64>,
    /// Normalised cross-correlation at the lag.
    pub lag_correlation: Option<f64>,
    pub measured_range: f64,
}

/// Metrics of `sim` against `meas`, both sampled at `t`.
pub fn signal_metrics(t: &[f64], meas: &[f64], sim: &[f64]) -> SignalMetrics {
    let idx: Vec<usize> = (0..t.len().min(meas.len()).min(sim.len()))
        .filter(|&i| meas[i].is_finite() && sim[i].is_finite())
        .collect();
    let n = idx.len();
    if n == 0 {
        return SignalMetrics::default();
    }
    let mut sse = 0.0;
    let mut sum_r = 0.0;
    let mut max_e = 0.0;
    let mut max_t = t[idx[0]];
    let (mut lo, mut hi, mut sum_m) = (f64::MAX, f64::MIN, 0.0);
    for &i in &idx {
        let r = sim[i] - meas[i];
        sse += r * r;
        sum_r += r;
        if r.abs() > max_e {
            max_e = r.abs();
            max_t = t[i];
        }
        lo = lo.min(meas[i]);
        hi = hi.max(meas[i]);
        sum_m += meas[i];
    }
    let mean_m = sum_m / n as f64;
    let sst: f64 = idx.iter().map(|&i| (meas[i] - mean_m).powi(2)).sum();
    let rmse = (sse / n as f64).sqrt();
    let range = hi - lo;
    let lag = lag_by_xcorr(t, meas, sim, MAX_LAG_S);
    SignalMetrics {
        n,
        rmse,
        nrmse: (range > 1e-12).then(|| rmse / range),
        max_error: max_e,
        max_error_time_s: max_t,
        bias: sum_r / n as f64,
        r2: (sst > 1e-300).then(|| 1.0 - sse / sst),
        lag_s: lag.map(|l| l.0),
        lag_correlation: lag.map(|l| l.1),
        measured_range: range,
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// Linear resampling of (t, x) onto `t0 + k dt`; NaN where a neighbour is a gap.
fn resample(t: &[f64], x: &[f64], t0: f64, dt: f64, n: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(n);
    let mut j = 0;
    for k in 0..n {
        let tk = t0 + k as f64 * dt;
        while j + 1 < t.len() && t[j + 1] < tk {
            j += 1;
        }
        if j + 1 >= t.len() {
            out.push(if (tk - t[j]).abs() < 1e-9 {
                x[j]
            } else {
                f64::NAN
            });
            continue;
        }
        let w = ((tk - t[j]) / (t[j + 1] - t[j])).clamp(0.0, 1.0);
        out.push(x[j] + w * (x[j + 1] - x[j]));
    }
    out
}

/// (lag [s], correlation) maximising the normalised cross-correlation; see the module docs.
pub fn lag_by_xcorr(t: &[f64], meas: &[f64], sim: &[f64], max_lag_s: f64) -> Option<(f64, f64)> {
    if t.len() < 8 {
        return None;
    }
    let dt0 = median(t.windows(2).map(|w| w[1] - w[0]).collect())?;
    let dur = t[t.len() - 1] - t[0];
    let max_lag = max_lag_s.min(dur / 4.0);
    if dt0.is_nan() || dt0 <= 0.0 || max_lag < dt0 {
        return None;
    }
    // At most ~200 lags each way: coarser grid for long lags, refined by the parabola.
    let dt = dt0.max(max_lag / 200.0);
    let n = (dur / dt).floor() as usize + 1;
    let m = resample(t, meas, t[0], dt, n);
    let s = resample(t, sim, t[0], dt, n);
    let mean = |x: &[f64]| {
        let v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
        if v.is_empty() {
            0.0
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let (mm, ms) = (mean(&m), mean(&s));
    let m: Vec<f64> = m.iter().map(|v| v - mm).collect();
    let s: Vec<f64> = s.iter().map(|v| v - ms).collect();
    let lmax = (max_lag / dt).floor() as isize;
    let corr = |l: isize| -> f64 {
        let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
        for i in 0..n as isize {
            let j = i - l;
            if j < 0 || j >= n as isize {
                continue;
            }
            let (a, b) = (m[i as usize], s[j as usize]);
            if a.is_finite() && b.is_finite() {
                sxy += a * b;
                sxx += a * a;
                syy += b * b;
            }
        }
        if sxx > 0.0 && syy > 0.0 {
            sxy / (sxx * syy).sqrt()
        } else {
            f64::NAN
        }
    };
    let cs: Vec<f64> = (-lmax..=lmax).map(corr).collect();
    let (best, &cbest) = cs
        .iter()
        .enumerate()
        .filter(|(_, c)| c.is_finite())
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    let mut lag = (best as isize - lmax) as f64;
    if best > 0 && best + 1 < cs.len() {
        let (a, b, c) = (cs[best - 1], cbest, cs[best + 1]);
        let den = a - 2.0 * b + c;
        if a.is_finite() && c.is_finite() && den < 0.0 {
            lag += (0.5 * (a - c) / den).clamp(-0.5, 0.5);
        }
    }
    Some((lag * dt, cbest))
}

/// Road-load model of J2951: `F = f0 + f1 v + f2 v^2` (coast-down coefficients) plus the inertia
/// force `inertia_factor * mass * a`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RoadLoad {
    pub f0_n: f64,
    pub f1_n_s_m: f64,
    pub f2_n_s2_m2: f64,
    /// Test mass (equivalent test weight) [kg].
    pub mass_kg: f64,
    /// J2951 allows 1.5 % of the test mass for rotating inertia: 1.015.
    pub inertia_factor: f64,
}

impl RoadLoad {
    /// From the plant's parameters as the models define them: rolling resistance
    /// `f0 (1 + f1 |v|) m g`, aerodynamic drag `0.5 rho CdA v^2`.
    pub fn from_plant(
        mass_kg: f64,
        rolling_f0: f64,
        rolling_f1_s_m: f64,
        gravity: f64,
        air_density: f64,
        drag_area_m2: f64,
    ) -> RoadLoad {
        RoadLoad {
            f0_n: rolling_f0 * mass_kg * gravity,
            f1_n_s_m: rolling_f0 * rolling_f1_s_m * mass_kg * gravity,
            f2_n_s2_m2: 0.5 * air_density * drag_area_m2,
            mass_kg,
            inertia_factor: 1.015,
        }
    }
}

/// SAE J2951 drive-quality figures of a driven trace against its target (the measured trace is
/// the target, the simulated one the driven, in `compare`). Ratings are in percent:
/// `ER = (CE_d - CE_t) / CE_t`, `DR = (D_d - D_t) / D_t`, `EER = 1 - (D_d / CE_d) / (D_t / CE_t)`,
/// `IWR = (IW_d - IW_t) / IW_t`, `ASCR = (ASC_d - ASC_t) / ASC_t`; `RMSSE` is the root mean
/// square of the speed difference.
#[derive(Clone, Debug, Serialize)]
pub struct J2951 {
    pub cycle_energy_target_j: f64,
    pub cycle_energy_driven_j: f64,
    pub er_percent: Option<f64>,
    pub distance_target_m: f64,
    pub distance_driven_m: f64,
    pub dr_percent: Option<f64>,
    pub eer_percent: Option<f64>,
    pub inertial_work_target_j: f64,
    pub inertial_work_driven_j: f64,
    pub iwr_percent: Option<f64>,
    pub asc_target_m_s: f64,
    pub asc_driven_m_s: f64,
    pub ascr_percent: Option<f64>,
    pub rmsse_m_s: f64,
    pub rmsse_km_h: f64,
}

/// Per-trace sums of J2951: (cycle energy, distance, inertial work, absolute speed change).
///
/// Over each sample interval `[t_i, t_i+1]` with both speeds finite: `v = (v_i + v_i+1) / 2`,
/// `a = (v_i+1 - v_i) / dt`, `d = v dt`; the tractive force `F = f0 + f1 v + f2 v^2 + k m a`
/// counts only where positive (`CE += F d`); the inertial work counts where `k m a > 0`
/// (`IW += k m a d`); `ASC += |v_i+1 - v_i|`. Speeds are taken as magnitudes.
fn trace_sums(t: &[f64], v: &[f64], ok: &dyn Fn(usize) -> bool, rl: &RoadLoad) -> [f64; 4] {
    let mut s = [0.0; 4];
    let m = rl.inertia_factor * rl.mass_kg;
    for i in 0..t.len().saturating_sub(1) {
        if !ok(i) || !ok(i + 1) {
            continue;
        }
        let dt = t[i + 1] - t[i];
        let (v0, v1) = (v[i].abs(), v[i + 1].abs());
        let vm = 0.5 * (v0 + v1);
        let a = (v1 - v0) / dt;
        let d = vm * dt;
        let f = rl.f0_n + rl.f1_n_s_m * vm + rl.f2_n_s2_m2 * vm * vm + m * a;
        if f > 0.0 {
            s[0] += f * d;
        }
        if a > 0.0 {
            s[2] += m * a * d;
        }
        s[1] += d;
        s[3] += (v1 - v0).abs();
    }
    s
}

/// J2951 figures of `driven` against `target`, both sampled at `t` (None: fewer than two
/// common samples).
pub fn j2951(t: &[f64], target: &[f64], driven: &[f64], rl: &RoadLoad) -> Option<J2951> {
    let ok = |i: usize| target[i].is_finite() && driven[i].is_finite();
    let idx: Vec<usize> = (0..t.len()).filter(|&i| ok(i)).collect();
    if idx.len() < 2 {
        return None;
    }
    let st = trace_sums(t, target, &ok, rl);
    let sd = trace_sums(t, driven, &ok, rl);
    let rating = |d: f64, t: f64| (t.abs() > 1e-12).then(|| (d - t) / t * 100.0);
    let ms = idx
        .iter()
        .map(|&i| (driven[i] - target[i]).powi(2))
        .sum::<f64>()
        / idx.len() as f64;
    let eer = (st[0] > 1e-12 && sd[0] > 1e-12 && st[1] > 1e-12)
        .then(|| (1.0 - (sd[1] / sd[0]) / (st[1] / st[0])) * 100.0);
    Some(J2951 {
        cycle_energy_target_j: st[0],
        cycle_energy_driven_j: sd[0],
        er_percent: rating(sd[0], st[0]),
        distance_target_m: st[1],
        distance_driven_m: sd[1],
        dr_percent: rating(sd[1], st[1]),
        eer_percent: eer,
        inertial_work_target_j: st[2],
        inertial_work_driven_j: sd[2],
        iwr_percent: rating(sd[2], st[2]),
        asc_target_m_s: st[3],
        asc_driven_m_s: sd[3],
        ascr_percent: rating(sd[3], st[3]),
        rmsse_m_s: ms.sqrt(),
        rmsse_km_h: ms.sqrt() * 3.6,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn basic_metrics_by_hand() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let m = [0.0, 1.0, 2.0, 3.0];
        let s = [1.0, 1.0, 2.0, 1.0];
        // r = 1, 0, 0, -2
        let x = signal_metrics(&t, &m, &s);
        assert_eq!(x.n, 4);
        assert!(close(x.rmse, (5.0f64 / 4.0).sqrt(), 1e-12));
        assert!(close(x.nrmse.unwrap(), (5.0f64 / 4.0).sqrt() / 3.0, 1e-12));
        assert_eq!(x.max_error, 2.0);
        assert_eq!(x.max_error_time_s, 3.0);
        assert!(close(x.bias, -0.25, 1e-12));
        // SST = 2.25 + 0.25 + 0.25 + 2.25 = 5
        assert!(close(x.r2.unwrap(), 0.0, 1e-12));
    }

    #[test]
    fn gaps_are_excluded() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let m = [0.0, f64::NAN, 2.0, 4.0];
        let s = [0.0, 100.0, f64::NAN, 5.0];
        let x = signal_metrics(&t, &m, &s);
        assert_eq!(x.n, 2);
        assert!(close(x.rmse, 0.5f64.sqrt(), 1e-12));
        assert_eq!(x.max_error, 1.0);
    }

    #[test]
    fn perfect_match_and_constant_measurement() {
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let m: Vec<f64> = t.iter().map(|t| t.sin()).collect();
        let x = signal_metrics(&t, &m, &m);
        assert_eq!(x.rmse, 0.0);
        assert_eq!(x.r2, Some(1.0));
        let c = vec![2.0; 50];
        let x = signal_metrics(&t, &c, &c);
        assert_eq!(x.nrmse, None);
        assert_eq!(x.r2, None);
    }

    #[test]
    fn lag_sign_convention() {
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 0.01).collect();
        let f = |t: f64| (0.7 * t).sin() + 0.5 * (1.9 * t).sin();
        let sim: Vec<f64> = t.iter().map(|&t| f(t)).collect();
        // The measurement is the model delayed by 0.3 s: positive lag.
        let meas: Vec<f64> = t.iter().map(|&t| f(t - 0.3)).collect();
        let (lag, c) = lag_by_xcorr(&t, &meas, &sim, 5.0).unwrap();
        assert!(close(lag, 0.3, 0.011), "lag {lag}");
        assert!(c > 0.99);
        let (lag, _) = lag_by_xcorr(&t, &sim, &meas, 5.0).unwrap();
        assert!(close(lag, -0.3, 0.011), "lag {lag}");
    }

    fn rl() -> RoadLoad {
        RoadLoad {
            f0_n: 10.0,
            f1_n_s_m: 1.0,
            f2_n_s2_m2: 0.5,
            mass_kg: 1000.0,
            inertia_factor: 1.015,
        }
    }

    #[test]
    fn j2951_by_hand() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let target = [0.0, 1.0, 2.0, 2.0];
        // Interval energies: (10+0.5+0.125+1015)*0.5, (10+1.5+1.125+1015)*1.5, (10+2+2)*2.
        let ce_t = 1025.625 * 0.5 + 1027.625 * 1.5 + 14.0 * 2.0;
        let driven = [0.0, 2.0, 2.0, 2.0];
        // (10+1+0.5+2030)*1, 14*2, 14*2
        let ce_d = 2041.5 + 28.0 + 28.0;
        let j = j2951(&t, &target, &driven, &rl()).unwrap();
        assert!(close(j.cycle_energy_target_j, ce_t, 1e-9), "{j:?}");
        assert!(close(j.cycle_energy_driven_j, ce_d, 1e-9));
        assert!(close(
            j.er_percent.unwrap(),
            (ce_d - ce_t) / ce_t * 100.0,
            1e-9
        ));
        assert!(close(j.distance_target_m, 4.0, 1e-12));
        assert!(close(j.distance_driven_m, 5.0, 1e-12));
        assert!(close(j.dr_percent.unwrap(), 25.0, 1e-9));
        let eer = (1.0 - (5.0 / ce_d) / (4.0 / ce_t)) * 100.0;
        assert!(close(j.eer_percent.unwrap(), eer, 1e-9));
        // Inertial work: 1015*1*0.5 + 1015*1*1.5 = 2030; driven 2030*1*1 = 2030.
        assert!(close(j.inertial_work_target_j, 2030.0, 1e-9));
        assert!(close(j.inertial_work_driven_j, 2030.0, 1e-9));
        assert!(close(j.iwr_percent.unwrap(), 0.0, 1e-9));
        assert!(close(j.asc_target_m_s, 2.0, 1e-12));
        assert!(close(j.ascr_percent.unwrap(), 0.0, 1e-9));
        // RMSSE: one sample off by 1 m/s out of 4.
        assert!(close(j.rmsse_m_s, 0.5, 1e-12));
        assert!(close(j.rmsse_km_h, 1.8, 1e-12));
    }

    #[test]
    fn j2951_identical_traces_are_zero_and_braking_is_not_energy() {
        let t = [0.0, 1.0, 2.0];
        let v = [2.0, 1.0, 0.0];
        let j = j2951(&t, &v, &v, &rl()).unwrap();
        // Decelerating at 1 m/s2: F = 10 + 1.5 + 1.125 - 1015 < 0: no cycle energy.
        assert_eq!(j.cycle_energy_target_j, 0.0);
        assert_eq!(j.er_percent, None);
        assert_eq!(j.dr_percent, Some(0.0));
        assert_eq!(j.rmsse_m_s, 0.0);
    }

    #[test]
    fn road_load_from_plant_parameters() {
        let r = RoadLoad::from_plant(1000.0, 0.01, 0.02, 10.0, 1.2, 0.5);
        assert!(close(r.f0_n, 100.0, 1e-12));
        assert!(close(r.f1_n_s_m, 2.0, 1e-12));
        assert!(close(r.f2_n_s2_m2, 0.3, 1e-12));
    }
}
