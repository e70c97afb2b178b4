//! The time windows where the model fails: the residual is beyond what the measurement noise
//! explains.
//!
//! 1. The noise level is estimated robustly from the high-frequency part of the residual: the
//!    median absolute deviation of its first differences, scaled to a Gaussian standard deviation
//!    (x 1.4826) and divided by sqrt 2 (a difference of two independent samples has twice the
//!    variance). Slow model errors hardly change first differences, so they do not inflate it.
//! 2. |residual| is smoothed by a centred moving average over `smooth_s`.
//! 3. Samples are flagged where the smoothed |residual| exceeds the threshold
//!    `max(k sigma, rel_floor * measured range)` (the floor keeps noise-free data from flagging
//!    rounding errors); runs of flagged samples closer than `merge_gap_s` are merged and windows
//!    shorter than `min_duration_s` dropped. Each window is trimmed to its first and last sample
//!    whose own |residual| exceeds the threshold (the moving average would widen it).
//! 4. Each window is annotated from the simulated traces where they exist: the operating mode and
//!    the events in the window (and `lead_s` before it, since a cause precedes its effect).

use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Clone, Copy, Debug, Serialize)]
pub struct WindowOptions {
    pub k: f64,
    pub smooth_s: f64,
    pub min_duration_s: f64,
    pub merge_gap_s: f64,
    pub rel_floor: f64,
    pub lead_s: f64,
}

impl Default for WindowOptions {
    fn default() -> Self {
        WindowOptions {
            k: 3.0,
            smooth_s: 1.0,
            min_duration_s: 1.0,
            merge_gap_s: 2.0,
            rel_floor: 2e-3,
            lead_s: 1.0,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct Event {
    pub kind: String,
    pub time_s: f64,
    pub detail: String,
}

#[derive(Clone, Debug, Default, Serialize)]
pub struct Annotation {
    /// E.g. "accelerating, engine on, gear 2".
    pub mode: String,
    pub events: Vec<Event>,
    /// Fraction of the window's samples in a condition (regenerative_braking, traction_limited,
    /// low_soc, engine_on).
    pub fractions: BTreeMap<String, f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Window {
    pub t0: f64,
    pub t1: f64,
    pub peak_abs_residual: f64,
    pub mean_residual: f64,
    pub rms_residual: f64,
    pub annotation: Annotation,
}

#[derive(Clone, Debug, Serialize)]
pub struct Detection {
    pub noise_sigma: f64,
    pub threshold: f64,
    pub windows: Vec<Window>,
}

/// Robust noise standard deviation of `r` (NaN = gap) from its first differences.
pub fn noise_sigma(r: &[f64]) -> f64 {
    let mut d: Vec<f64> = r
        .windows(2)
        .filter(|w| w[0].is_finite() && w[1].is_finite())
        .map(|w| w[1] - w[0])
        .collect();
    if d.is_empty() {
        return 0.0;
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    let m = med(&mut d);
    let mut dev: Vec<f64> = d.iter().map(|x| (x - m).abs()).collect();
    1.4826 * med(&mut dev) / std::f64::consts::SQRT_2
}

/// Centred moving average of |r| over `span_s` (gaps excluded; NaN where no valid sample).
fn smooth_abs(t: &[f64], r: &[f64], span_s: f64) -> Vec<f64> {
    let n = t.len();
    let mut sum = vec![0.0; n + 1];
    let mut cnt = vec![0usize; n + 1];
    for i in 0..n {
        let ok = r[i].is_finite();
        sum[i + 1] = sum[i] + if ok { r[i].abs() } else { 0.0 };
        cnt[i + 1] = cnt[i] + ok as usize;
    }
    let half = 0.5 * span_s;
    let (mut lo, mut hi) = (0, 0);
    (0..n)
        .map(|i| {
            while t[lo] < t[i] - half {
                lo += 1;
            }
            while hi < n && t[hi] <= t[i] + half {
                hi += 1;
            }
            let c = cnt[hi] - cnt[lo];
            if c == 0 || !r[i].is_finite() {
                f64::NAN
            } else {
                (sum[hi] - sum[lo]) / c as f64
            }
        })
        .collect()
}

/// Failing windows of residual `r = sim - meas` at times `t`; `scale` is the measured range.
pub fn detect(t: &[f64], r: &[f64], scale: f64, o: &WindowOptions) -> Detection {
    let sigma = noise_sigma(r);
    let threshold = (o.k * sigma).max(o.rel_floor * scale).max(1e-12);
    let s = smooth_abs(t, r, o.smooth_s);
    // Runs of flagged samples as (first, last) indices.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for i in 0..t.len() {
        if s[i].is_finite() && s[i] > threshold {
            match runs.last_mut() {
                Some(last) if t[i] - t[last.1] <= o.merge_gap_s => last.1 = i,
                _ => runs.push((i, i)),
            }
        }
    }
    // The moving average spreads a run by up to half a span each side: trim each run to its
    // first and last sample whose own |residual| is beyond the threshold.
    let beyond = |i: usize| r[i].is_finite() && r[i].abs() > threshold;
    let windows = runs
        .into_iter()
        .filter_map(|(a, b)| {
            let a2 = (a..=b).find(|&i| beyond(i))?;
            let b2 = (a..=b).rev().find(|&i| beyond(i))?;
            Some((a2, b2))
        })
        .filter(|&(a, b)| t[b] - t[a] >= o.min_duration_s)
        .map(|(a, b)| {
            let vals: Vec<f64> = r[a..=b].iter().copied().filter(|x| x.is_finite()).collect();
            let n = vals.len().max(1) as f64;
            Window {
                t0: (t[a] * 1e6).round() / 1e6,
                t1: (t[b] * 1e6).round() / 1e6,
                peak_abs_residual: vals.iter().fold(0.0, |m, x| m.max(x.abs())),
                mean_residual: vals.iter().sum::<f64>() / n,
                rms_residual: (vals.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
                annotation: Annotation::default(),
            }
        })
        .collect();
    Detection {
        noise_sigma: sigma,
        threshold,
        windows,
    }
}

/// Simulated traces by name; a name matches a column equal to it or ending in `.name` (a
/// system's `component.name`).
pub struct Traces<'a> {
    pub time: &'a [f64],
    pub columns: &'a [(String, Vec<f64>)],
}

impl Traces<'_> {
    pub fn get(&self, name: &str) -> Option<&[f64]> {
        let suffix = format!(".{name}");
        self.columns
            .iter()
            .find(|(n, _)| n == name || n.ends_with(&suffix))
            .map(|(_, v)| v.as_slice())
    }
    fn all(&self, pred: &dyn Fn(&str) -> bool) -> Vec<&[f64]> {
        self.columns
            .iter()
            .filter(|(n, _)| pred(n.rsplit('.').next().unwrap_or(n)))
            .map(|(_, v)| v.as_slice())
            .collect()
    }
}

/// Engine speed below which the engine counts as stopped [rad/s] (when there is no `engine_on`).
pub const ENGINE_RUNNING_RAD_S: f64 = 30.0;
/// Battery state of charge counted as low.
pub const LOW_SOC: f64 = 0.45;
/// Motor torque below which a motor counts as regenerating [N.m].
pub const REGEN_TORQUE_N_M: f64 = -1.0;

/// Annotate window `w` from the simulated traces `tr`.
pub fn annotate(w: &mut Window, tr: &Traces, lead_s: f64) {
    let t = tr.time;
    let lo = t.partition_point(|&x| x < w.t0 - lead_s);
    let hi = t.partition_point(|&x| x <= w.t1);
    let in_w0 = t.partition_point(|&x| x < w.t0);
    if hi <= lo + 1 {
        return;
    }
    let mut a = Annotation::default();
    let frac = |v: &[f64], pred: &dyn Fn(f64) -> bool| {
        let vals: Vec<f64> = v[in_w0..hi]
            .iter()
            .copied()
            .filter(|x| x.is_finite())
            .collect();
        if vals.is_empty() {
            0.0
        } else {
            vals.iter().filter(|&&x| pred(x)).count() as f64 / vals.len() as f64
        }
    };
    // Events: changes of discrete signals between consecutive samples.
    let mut transitions = |v: &[f64], kind_up: &str, kind_down: &str, level: f64, detail: bool| {
        for i in lo + 1..hi {
            let (p, q) = (v[i - 1], v[i]);
            if !(p.is_finite() && q.is_finite()) {
                continue;
            }
            let (up, down) = if detail {
                (q > p, q < p)
            } else {
                (p < level && q >= level, p >= level && q < level)
            };
            if up || down {
                a.events.push(Event {
                    kind: (if up { kind_up } else { kind_down }).to_string(),
                    time_s: t[i],
                    detail: if detail {
                        format!("{p} -> {q}")
                    } else {
                        String::new()
                    },
                });
            }
        }
    };
    if let Some(g) = tr.get("gear") {
        transitions(g, "gear_shift", "gear_shift", 0.0, true);
    }
    let engine_on = tr.get("engine_on");
    if let Some(e) = engine_on {
        transitions(e, "engine_start", "engine_stop", 0.5, false);
    } else if let Some(e) = tr.get("engine_speed") {
        transitions(
            e,
            "engine_start",
            "engine_stop",
            ENGINE_RUNNING_RAD_S,
            false,
        );
    }
    let mut modes: Vec<String> = Vec::new();
    let speed = tr.get("vehicle_speed").or_else(|| tr.get("speed"));
    if let Some(v) = speed {
        let (v0, v1) = (v[in_w0.min(hi - 1)], v[hi - 1]);
        let dt = t[hi - 1] - t[in_w0.min(hi - 1)];
        let mean_a = if dt > 0.0 { (v1 - v0) / dt } else { 0.0 };
        let moving = frac(v, &|x| x.abs() > 0.1);
        modes.push(
            if moving < 0.5 {
                "standstill"
            } else if mean_a > 0.1 {
                "accelerating"
            } else if mean_a < -0.1 {
                "decelerating"
            } else {
                "cruising"
            }
            .to_string(),
        );
    }
    if let Some(e) = engine_on {
        let f = frac(e, &|x| x > 0.5);
        a.fractions.insert("engine_on".into(), f);
        modes.push(if f >= 0.5 { "engine on" } else { "engine off" }.to_string());
    } else if let Some(e) = tr.get("engine_speed") {
        let f = frac(e, &|x| x > ENGINE_RUNNING_RAD_S);
        a.fractions.insert("engine_on".into(), f);
        modes.push(if f >= 0.5 { "engine on" } else { "engine off" }.to_string());
    }
    if let Some(g) = tr.get("gear") {
        let mut counts: BTreeMap<i64, usize> = BTreeMap::new();
        for x in g[in_w0..hi].iter().filter(|x| x.is_finite()) {
            *counts.entry(x.round() as i64).or_default() += 1;
        }
        if let Some((gear, _)) = counts.iter().max_by_key(|(_, c)| **c) {
            modes.push(if *gear == 0 {
                "neutral".to_string()
            } else {
                format!("gear {gear}")
            });
        }
    }
    let motors =
        tr.all(&|n| n.starts_with("motor") && n.ends_with("_torque") && !n.contains("request"));
    if !motors.is_empty() {
        let vals: Vec<bool> = (in_w0..hi)
            .map(|i| motors.iter().any(|m| m[i] < REGEN_TORQUE_N_M))
            .collect();
        let f = vals.iter().filter(|&&b| b).count() as f64 / vals.len().max(1) as f64;
        a.fractions.insert("regenerative_braking".into(), f);
        if f > 0.0 {
            let first = vals.iter().position(|&b| b).unwrap_or(0);
            a.events.push(Event {
                kind: "regenerative_braking".into(),
                time_s: t[in_w0 + first],
                detail: format!("{:.0} % of the window", 100.0 * f),
            });
            if f >= 0.5 {
                modes.push("regenerating".to_string());
            }
        }
    }
    let limited = tr.all(&|n| n.ends_with("traction_limited"));
    if !limited.is_empty() {
        let vals: Vec<bool> = (in_w0..hi)
            .map(|i| limited.iter().any(|m| m[i] > 0.5))
            .collect();
        let f = vals.iter().filter(|&&b| b).count() as f64 / vals.len().max(1) as f64;
        a.fractions.insert("traction_limited".into(), f);
        if f > 0.0 {
            let first = vals.iter().position(|&b| b).unwrap_or(0);
            a.events.push(Event {
                kind: "traction_limited".into(),
                time_s: t[in_w0 + first],
                detail: format!("{:.0} % of the window", 100.0 * f),
            });
        }
    }
    if let Some(soc) = tr.get("battery_soc") {
        let f = frac(soc, &|x| x < LOW_SOC);
        a.fractions.insert("low_soc".into(), f);
        if f > 0.0 {
            let first = (in_w0..hi).find(|&i| soc[i] < LOW_SOC).unwrap_or(in_w0);
            a.events.push(Event {
                kind: "low_soc".into(),
                time_s: t[first],
                detail: format!("battery_soc {:.3} < {LOW_SOC}", soc[first]),
            });
            modes.push("low SoC".to_string());
        }
    }
    a.events.sort_by(|x, y| x.time_s.total_cmp(&y.time_s));
    a.mode = modes
        .into_iter()
        .filter(|m| !m.is_empty())
        .collect::<Vec<_>>()
        .join(", ");
    w.annotation = a;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic Gaussian noise (Box-Muller over a small LCG).
    fn noise(n: usize, sigma: f64, seed: u64) -> Vec<f64> {
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut u = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| sigma * (-2.0 * u().ln()).sqrt() * (2.0 * std::f64::consts::PI * u()).cos())
            .collect()
    }

    fn times(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|i| i as f64 * dt).collect()
    }

    #[test]
    fn noise_sigma_is_robust_to_slow_errors() {
        let t = times(5000, 0.1);
        let n = noise(5000, 0.2, 1);
        let r: Vec<f64> = t
            .iter()
            .zip(&n)
            .map(|(t, e)| e + 3.0 * (t / 50.0).sin())
            .collect();
        let s = noise_sigma(&r);
        assert!((s - 0.2).abs() < 0.02, "sigma {s}");
    }

    #[test]
    fn a_bump_in_a_known_window_is_found() {
        let t = times(3000, 0.1);
        let mut r = noise(3000, 0.1, 7);
        // Bump of height 1 (10 sigma) on 120 s .. 140 s.
        for (i, x) in r.iter_mut().enumerate() {
            let tt = t[i];
            if (120.0..=140.0).contains(&tt) {
                *x += 1.0;
            }
        }
        let d = detect(&t, &r, 10.0, &WindowOptions::default());
        assert_eq!(d.windows.len(), 1, "{:?}", d.windows);
        let w = &d.windows[0];
        assert!(
            (w.t0 - 120.0).abs() < 1.0 && (w.t1 - 140.0).abs() < 1.0,
            "{w:?}"
        );
        assert!(w.mean_residual > 0.8);
    }

    #[test]
    fn pure_noise_gives_no_window() {
        for seed in 0..20 {
            let t = times(3000, 0.1);
            let r = noise(3000, 0.5, seed);
            let d = detect(&t, &r, 10.0, &WindowOptions::default());
            assert!(d.windows.is_empty(), "seed {seed}: {:?}", d.windows);
        }
    }

    #[test]
    fn nearby_windows_merge_and_short_ones_drop() {
        let t = times(2000, 0.1);
        let mut r = vec![0.0; 2000];
        for (i, x) in r.iter_mut().enumerate() {
            let tt = t[i];
            if (10.0..15.0).contains(&tt)
                || (16.0..20.0).contains(&tt)
                || (50.0..50.3).contains(&tt)
            {
                *x = 1.0;
            }
        }
        let d = detect(&t, &r, 1.0, &WindowOptions::default());
        assert_eq!(d.windows.len(), 1, "{:?}", d.windows);
        let w = &d.windows[0];
        assert!(
            (w.t0 - 10.0).abs() < 0.15 && (w.t1 - 19.9).abs() < 0.15,
            "{w:?}"
        );
    }

    #[test]
    fn annotations_from_traces() {
        let t = times(200, 0.1);
        let gear: Vec<f64> = t
            .iter()
            .map(|&x| if x < 10.0 { 2.0 } else { 3.0 })
            .collect();
        let eng: Vec<f64> = t.iter().map(|&x| if x < 5.0 { 0.0 } else { 1.0 }).collect();
        let speed: Vec<f64> = t.iter().map(|&x| 2.0 * x).collect();
        let mt: Vec<f64> = t
            .iter()
            .map(|&x| if x > 15.0 { -20.0 } else { 10.0 })
            .collect();
        let soc = vec![0.4; 200];
        let lim: Vec<f64> = t
            .iter()
            .map(|&x| if x > 18.0 { 1.0 } else { 0.0 })
            .collect();
        let cols = vec![
            ("hev.gear".to_string(), gear),
            ("hev.engine_on".to_string(), eng),
            ("hev.vehicle_speed".to_string(), speed),
            ("hev.motor1_torque".to_string(), mt),
            ("hev.battery_soc".to_string(), soc),
            ("hev.front_traction_limited".to_string(), lim),
        ];
        let tr = Traces {
            time: &t,
            columns: &cols,
        };
        let mut w = Window {
            t0: 5.5,
            t1: 19.9,
            peak_abs_residual: 1.0,
            mean_residual: 1.0,
            rms_residual: 1.0,
            annotation: Annotation::default(),
        };
        annotate(&mut w, &tr, 1.0);
        let kinds: Vec<&str> = w
            .annotation
            .events
            .iter()
            .map(|e| e.kind.as_str())
            .collect();
        assert!(kinds.contains(&"gear_shift"), "{kinds:?}");
        assert!(kinds.contains(&"engine_start"), "{kinds:?}");
        assert!(kinds.contains(&"regenerative_braking"), "{kinds:?}");
        assert!(kinds.contains(&"traction_limited"), "{kinds:?}");
        assert!(kinds.contains(&"low_soc"), "{kinds:?}");
        let shift = w
            .annotation
            .events
            .iter()
            .find(|e| e.kind == "gear_shift")
            .unwrap();
        assert!((shift.time_s - 10.0).abs() < 0.11 && shift.detail == "2 -> 3");
        assert!(
            w.annotation.mode.contains("accelerating"),
            "{}",
            w.annotation.mode
        );
        assert!(w.annotation.mode.contains("engine on"));
        assert!(w.annotation.mode.contains("gear 3"));
        assert!(w.annotation.mode.contains("low SoC"));
    }

    #[test]
    fn engine_speed_crossing_without_engine_on() {
        let t = times(100, 0.1);
        let we: Vec<f64> = t
            .iter()
            .map(|&x| if x < 5.0 { 80.0 } else { 0.0 })
            .collect();
        let cols = vec![("engine_speed".to_string(), we)];
        let tr = Traces {
            time: &t,
            columns: &cols,
        };
        let mut w = Window {
            t0: 4.0,
            t1: 9.0,
            peak_abs_residual: 0.0,
            mean_residual: 0.0,
            rms_residual: 0.0,
            annotation: Annotation::default(),
        };
        annotate(&mut w, &tr, 0.0);
        assert_eq!(w.annotation.events.len(), 1);
        assert_eq!(w.annotation.events[0].kind, "engine_stop");
        assert!(w.annotation.mode.contains("engine off"));
    }
}
