//! Levenberg-Marquardt training of the 2-H-1 engine network, modelled on MATLAB's `trainlm`:
//! Jacobian of the per-sample errors with respect to all weights, step from
//! `(J^T J + mu I) dw = J^T e`, `mu` divided by 10 after a successful step and multiplied by 10 after
//! a failed one, early stopping after `max_fail` consecutive epochs without validation improvement
//! (the best-validation weights are returned), random train/validation/test division like
//! `dividerand` (70/15/15 by default).
//!
//! Errors and MSE are computed on mapminmax-normalised outputs ([-1, 1]) as MATLAB does internally,
//! so an MSE here is comparable with the paper's Figure 7 (about 5e-5 at 35 neurons).

use super::dataset::{Sample, Segment};
use super::rng::SplitMix64;
use crate::components::engine_ann::{EngineAnn, TrainingMetadata};
use nalgebra::{DMatrix, DMatrixView, DVector, DVectorView};
use serde::{Deserialize, Serialize};

/// Training options; defaults are MATLAB's `trainlm`/`dividerand` defaults where one exists.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainOptions {
    /// Maximum epochs (trainlm: 1000).
    pub max_epochs: usize,
    /// Initial damping (trainlm: 0.001).
    pub mu_init: f64,
    /// Factor after a successful step (trainlm: 0.1).
    pub mu_dec: f64,
    /// Factor after a failed step (trainlm: 10).
    pub mu_inc: f64,
    /// Training stops when mu exceeds this (trainlm: 1e10).
    pub mu_max: f64,
    /// Consecutive validation failures before stopping (trainlm: 6).
    pub max_fail: usize,
    /// Stop when the norm of the MSE gradient falls below this (trainlm: 1e-7).
    pub min_grad: f64,
    /// Stop when the training MSE reaches this (trainlm: 0).
    pub goal: f64,
    /// Fraction of samples for validation (dividerand: 0.15).
    pub val_fraction: f64,
    /// Fraction of samples for the test subset (dividerand: 0.15).
    pub test_fraction: f64,
    /// The training subset is randomly subsampled to at most this many samples so that an LM epoch
    /// (cost ~ N P^2) stays in the millisecond range; 3000 keeps the paper's 35-neuron net fast.
    pub max_train_samples: usize,
    /// Seed of the division, the subsampling and the Nguyen-Widrow initialisation.
    pub seed: u64,
    /// Independent initialisations; the one with the lowest validation MSE is kept.
    pub restarts: usize,
}

impl Default for TrainOptions {
    fn default() -> Self {
        Self {
            max_epochs: 1000,
            mu_init: 1e-3,
            mu_dec: 0.1,
            mu_inc: 10.0,
            mu_max: 1e10,
            max_fail: 6,
            min_grad: 1e-7,
            goal: 0.0,
            val_fraction: 0.15,
            test_fraction: 0.15,
            max_train_samples: 3000,
            seed: 1,
            restarts: 1,
        }
    }
}

/// Outcome of one training run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainReport {
    /// Hidden neurons.
    pub hidden: usize,
    /// Weights and biases (4 H + 1).
    pub parameters: usize,
    /// Epochs run (of the kept restart).
    pub epochs: usize,
    /// Why the kept run stopped.
    pub stop_reason: String,
    /// Normalised-output MSE on the training, validation and test subsets.
    pub mse_train: f64,
    /// See `mse_train`.
    pub mse_val: f64,
    /// See `mse_train`.
    pub mse_test: f64,
    /// Correlation coefficient between network output and target, per subset and on all data.
    pub r_train: f64,
    /// See `r_train`.
    pub r_val: f64,
    /// See `r_train`.
    pub r_test: f64,
    /// See `r_train`.
    pub r_all: f64,
    /// Subset sizes (training after subsampling).
    pub samples_train: usize,
    /// See `samples_train`.
    pub samples_val: usize,
    /// See `samples_train`.
    pub samples_test: usize,
    /// Training MSE after each accepted epoch (first entry: initial weights).
    pub mse_history: Vec<f64>,
}

/// One point of the hidden-neuron sweep (the paper's Figure 7).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SweepPoint {
    /// Hidden neurons.
    pub hidden: usize,
    /// Normalised MSE on the training subset.
    pub mse_train: f64,
    /// Correlation coefficient on the training subset.
    pub r_train: f64,
    /// Normalised MSE on the validation subset.
    pub mse_val: f64,
    /// Correlation coefficient on all data passed in.
    pub r_all: f64,
    /// Epochs run.
    pub epochs: usize,
}

/// Error statistics of a group of samples. Percentages are relative to the reference torque passed
/// to [`evaluate`] (the engine's peak full-load torque), i.e.
/// `error_pct = 100 (T_ann - T_measured) / T_ref`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ErrorStats {
    /// Samples in the group.
    pub samples: usize,
    /// Signed error of largest magnitude, percent of the reference torque (the paper's Table 2
    /// reports this signed value).
    pub max_error_pct: f64,
    /// Largest |error| in N m.
    pub max_abs_error_n_m: f64,
    /// Root mean square error in N m.
    pub rmse_n_m: f64,
}

impl ErrorStats {
    fn empty() -> Self {
        Self {
            samples: 0,
            max_error_pct: 0.0,
            max_abs_error_n_m: 0.0,
            rmse_n_m: 0.0,
        }
    }

    fn add(&mut self, err_n_m: f64, ref_n_m: f64) {
        if err_n_m.abs() > self.max_abs_error_n_m || self.samples == 0 {
            self.max_abs_error_n_m = err_n_m.abs();
            self.max_error_pct = 100.0 * err_n_m / ref_n_m;
        }
        // Accumulate the sum of squares in rmse_n_m and take the root in `finish`.
        self.rmse_n_m += err_n_m * err_n_m;
        self.samples += 1;
    }

    fn finish(&mut self) {
        if self.samples > 0 {
            self.rmse_n_m = (self.rmse_n_m / self.samples as f64).sqrt();
        }
    }
}

/// Evaluation of a network on a dataset.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EvalReport {
    /// Reference torque for the percentages (N m).
    pub reference_torque_n_m: f64,
    /// All samples.
    pub overall: ErrorStats,
    /// One entry per cycle present, ascending: `(cycle, stats)`.
    pub per_cycle: Vec<(u32, ErrorStats)>,
    /// Per segment, in the order start, normal, stop, off (absent segments have 0 samples).
    pub per_segment: Vec<(Segment, ErrorStats)>,
    /// Normalised-output MSE (using the network's own output range).
    pub mse: f64,
    /// Correlation coefficient.
    pub r: f64,
}

/// Per-cycle and per-segment error of `ann` on `data`. The percentage is the error relative to
/// `reference_torque_n_m` (use the engine's peak full-load torque, 1204.6 N m for the shipped 8.5 L
/// map): relative-to-sample errors explode near zero torque, which an engine crosses at every start
/// and stop, so a fixed full-scale reference is the meaningful choice.
pub fn evaluate(
    ann: &EngineAnn,
    data: &[Sample],
    reference_torque_n_m: f64,
) -> Result<EvalReport, String> {
    if !(reference_torque_n_m.is_finite() && reference_torque_n_m > 0.0) {
        return Err(format!(
            "evaluate: reference torque must be > 0 N m, got {reference_torque_n_m}"
        ));
    }
    if data.is_empty() {
        return Err("evaluate: no samples".into());
    }
    let mut overall = ErrorStats::empty();
    let mut per_cycle: Vec<(u32, ErrorStats)> = Vec::new();
    let segs = [Segment::Start, Segment::Normal, Segment::Stop, Segment::Off];
    let mut per_segment: Vec<(Segment, ErrorStats)> =
        segs.iter().map(|s| (*s, ErrorStats::empty())).collect();
    for s in data {
        let e = ann.predict(s.engine_speed_rad_s, s.fuel_rate_kg_s) - s.engine_torque_n_m;
        overall.add(e, reference_torque_n_m);
        let pos = match per_cycle.binary_search_by_key(&s.cycle, |c| c.0) {
            Ok(p) => p,
            Err(p) => {
                per_cycle.insert(p, (s.cycle, ErrorStats::empty()));
                p
            }
        };
        per_cycle[pos].1.add(e, reference_torque_n_m);
        let k = segs.iter().position(|x| *x == s.segment).unwrap_or(0);
        per_segment[k].1.add(e, reference_torque_n_m);
    }
    overall.finish();
    per_cycle.iter_mut().for_each(|c| c.1.finish());
    per_segment.iter_mut().for_each(|c| c.1.finish());
    let (mse, r) = mse_and_r(ann, data);
    Ok(EvalReport {
        reference_torque_n_m,
        overall,
        per_cycle,
        per_segment,
        mse,
        r,
    })
}

/// Normalised-output MSE and correlation coefficient R of `ann` on `data`.
pub fn mse_and_r(ann: &EngineAnn, data: &[Sample]) -> (f64, f64) {
    let mut y = Vec::with_capacity(data.len());
    let mut t = Vec::with_capacity(data.len());
    for s in data {
        y.push(ann.normalise_output(ann.predict(s.engine_speed_rad_s, s.fuel_rate_kg_s)));
        t.push(ann.normalise_output(s.engine_torque_n_m));
    }
    (mse(&y, &t), correlation(&y, &t))
}

fn mse(y: &[f64], t: &[f64]) -> f64 {
    if y.is_empty() {
        return f64::NAN;
    }
    y.iter().zip(t).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / y.len() as f64
}

/// Pearson correlation; NaN for fewer than two samples or a constant series.
pub fn correlation(y: &[f64], t: &[f64]) -> f64 {
    let n = y.len() as f64;
    if y.len() < 2 {
        return f64::NAN;
    }
    let my = y.iter().sum::<f64>() / n;
    let mt = t.iter().sum::<f64>() / n;
    let (mut syy, mut stt, mut syt) = (0.0, 0.0, 0.0);
    for (a, b) in y.iter().zip(t) {
        syy += (a - my) * (a - my);
        stt += (b - mt) * (b - mt);
        syt += (a - my) * (b - mt);
    }
    syt / (syy * stt).sqrt()
}

/// Parameter vector layout: for each hidden neuron h `[w1_h_speed, w1_h_fuel, b1_h]`, then `w2`
/// (H entries), then `b2`; P = 4 H + 1 (141 for the paper's 35 neurons).
struct Net {
    h: usize,
    p: Vec<f64>,
}

impl Net {
    fn n_params(h: usize) -> usize {
        4 * h + 1
    }

    #[inline]
    fn forward(&self, x: [f64; 2]) -> f64 {
        let h = self.h;
        let mut y = self.p[4 * h];
        for k in 0..h {
            let a = (self.p[3 * k] * x[0] + self.p[3 * k + 1] * x[1] + self.p[3 * k + 2]).tanh();
            y += self.p[3 * h + k] * a;
        }
        y
    }

    /// Writes dy/dp into `row` and returns y.
    #[inline]
    fn forward_jac(&self, x: [f64; 2], row: &mut [f64]) -> f64 {
        let h = self.h;
        let mut y = self.p[4 * h];
        for k in 0..h {
            let a = (self.p[3 * k] * x[0] + self.p[3 * k + 1] * x[1] + self.p[3 * k + 2]).tanh();
            let v = self.p[3 * h + k];
            y += v * a;
            let d = v * (1.0 - a * a);
            row[3 * k] = d * x[0];
            row[3 * k + 1] = d * x[1];
            row[3 * k + 2] = d;
            row[3 * h + k] = a;
        }
        row[4 * h] = 1.0;
        y
    }

    fn mse(&self, xs: &[[f64; 2]], ts: &[f64]) -> f64 {
        if xs.is_empty() {
            return f64::NAN;
        }
        xs.iter()
            .zip(ts)
            .map(|(x, t)| (t - self.forward(*x)).powi(2))
            .sum::<f64>()
            / xs.len() as f64
    }

    /// Nguyen-Widrow: hidden weight vectors of norm 0.7 H^(1/n) with random directions and biases
    /// spread over [-norm, norm], so the tanh active regions tile the normalised input square.
    fn nguyen_widrow(h: usize, rng: &mut SplitMix64) -> Self {
        let beta = 0.7 * (h as f64).powf(0.5);
        let mut p = vec![0.0; Self::n_params(h)];
        for k in 0..h {
            let (a, b) = loop {
                let a = rng.range(-1.0, 1.0);
                let b = rng.range(-1.0, 1.0);
                if a * a + b * b > 1e-6 {
                    break (a, b);
                }
            };
            let n = (a * a + b * b).sqrt();
            p[3 * k] = beta * a / n;
            p[3 * k + 1] = beta * b / n;
            p[3 * k + 2] = beta * rng.range(-1.0, 1.0);
        }
        for k in 0..h {
            p[3 * h + k] = rng.range(-0.5, 0.5);
        }
        p[4 * h] = rng.range(-0.5, 0.5);
        Self { h, p }
    }
}

struct LmRun {
    net: Net,
    epochs: usize,
    stop_reason: String,
    history: Vec<f64>,
    best_val: f64,
}

fn lm(
    mut net: Net,
    tx: &[[f64; 2]],
    tt: &[f64],
    vx: &[[f64; 2]],
    vt: &[f64],
    o: &TrainOptions,
) -> Result<LmRun, String> {
    let n = tx.len();
    let np = Net::n_params(net.h);
    let mut jac = vec![0.0; n * np];
    let mut err = vec![0.0; n];
    let mut jj = DMatrix::<f64>::zeros(np, np);
    let mut je = DVector::<f64>::zeros(np);
    let mut mu = o.mu_init;
    let mut perf = net.mse(tx, tt);
    let mut history = vec![perf];
    let has_val = !vx.is_empty();
    let mut best_val = if has_val { net.mse(vx, vt) } else { perf };
    let mut best_p = net.p.clone();
    let mut fails = 0usize;
    let mut epochs = 0usize;
    let mut trial = net.p.clone();
    let stop_reason;
    loop {
        if perf <= o.goal {
            stop_reason = "goal";
            break;
        }
        if epochs >= o.max_epochs {
            stop_reason = "max epochs";
            break;
        }
        for i in 0..n {
            let row = &mut jac[i * np..(i + 1) * np];
            err[i] = tt[i] - net.forward_jac(tx[i], row);
        }
        // `jac` holds J^T column-major (one sample per column), so J^T J is one GEMM
        // (nalgebra hands large products to matrixmultiply).
        let jt = DMatrixView::from_slice(&jac, np, n);
        let j = jt.transpose();
        jt.mul_to(&j, &mut jj);
        jt.mul_to(&DVectorView::from_slice(&err, n), &mut je);
        let grad = 2.0 * je.norm() / n as f64;
        if grad < o.min_grad {
            stop_reason = "min grad";
            break;
        }
        let mut accepted = false;
        while mu <= o.mu_max {
            let mut a = jj.clone();
            for k in 0..np {
                a[(k, k)] += mu;
            }
            let dx = match a.clone().cholesky() {
                Some(ch) => ch.solve(&je),
                None => match a.lu().solve(&je) {
                    Some(v) => v,
                    None => {
                        mu *= o.mu_inc;
                        continue;
                    }
                },
            };
            for k in 0..np {
                trial[k] = net.p[k] + dx[k];
            }
            std::mem::swap(&mut net.p, &mut trial);
            let perf2 = net.mse(tx, tt);
            if perf2.is_finite() && perf2 < perf {
                perf = perf2;
                mu *= o.mu_dec;
                accepted = true;
                break;
            }
            std::mem::swap(&mut net.p, &mut trial);
            mu *= o.mu_inc;
        }
        if !accepted {
            stop_reason = "mu max";
            break;
        }
        epochs += 1;
        history.push(perf);
        if has_val {
            let v = net.mse(vx, vt);
            if v < best_val {
                best_val = v;
                best_p.copy_from_slice(&net.p);
                fails = 0;
            } else {
                fails += 1;
                if fails >= o.max_fail {
                    stop_reason = "validation stop";
                    break;
                }
            }
        } else {
            best_val = perf;
            best_p.copy_from_slice(&net.p);
        }
    }
    if has_val {
        net.p = best_p;
    }
    if !net.p.iter().all(|v| v.is_finite()) {
        return Err("train: weights became non-finite".into());
    }
    Ok(LmRun {
        net,
        epochs,
        stop_reason: stop_reason.into(),
        history,
        best_val,
    })
}

fn check_options(hidden: usize, o: &TrainOptions) -> Result<(), String> {
    if hidden == 0 {
        return Err("train: hidden must be >= 1".into());
    }
    if !(o.mu_init > 0.0
        && o.mu_dec > 0.0
        && o.mu_dec < 1.0
        && o.mu_inc > 1.0
        && o.mu_max > o.mu_init)
    {
        return Err("train: need mu_init > 0, 0 < mu_dec < 1 < mu_inc, mu_max > mu_init".into());
    }
    let f = o.val_fraction + o.test_fraction;
    if !(o.val_fraction >= 0.0 && o.test_fraction >= 0.0 && f < 0.9) {
        return Err(format!(
            "train: val_fraction ({}) and test_fraction ({}) must be >= 0 with a sum below 0.9",
            o.val_fraction, o.test_fraction
        ));
    }
    if o.max_train_samples < 10 {
        return Err("train: max_train_samples must be >= 10".into());
    }
    Ok(())
}

/// Trains a 2-`hidden`-1 network on `data` (all segments present are used; filter beforehand to
/// train e.g. a normal-operation-only network).
pub fn train(
    data: &[Sample],
    hidden: usize,
    opts: &TrainOptions,
) -> Result<(EngineAnn, TrainReport), String> {
    check_options(hidden, opts)?;
    if data.len() < 20 {
        return Err(format!(
            "train: need at least 20 samples, got {}",
            data.len()
        ));
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for s in data {
        let v = [s.engine_speed_rad_s, s.fuel_rate_kg_s, s.engine_torque_n_m];
        for k in 0..3 {
            if !v[k].is_finite() {
                return Err(format!(
                    "train: non-finite value in cycle {} part {} at t = {} s",
                    s.cycle, s.part, s.time_s
                ));
            }
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let names = ["engine_speed_rad_s", "fuel_rate_kg_s", "engine_torque_n_m"];
    for k in 0..3 {
        if hi[k] <= lo[k] {
            return Err(format!(
                "train: `{}` is constant in the data; cannot normalise",
                names[k]
            ));
        }
    }
    let norm = |v: f64, k: usize| 2.0 * (v - lo[k]) / (hi[k] - lo[k]) - 1.0;
    let mut rng = SplitMix64::new(opts.seed);
    let mut idx: Vec<usize> = (0..data.len()).collect();
    rng.shuffle(&mut idx);
    let n_val = (opts.val_fraction * data.len() as f64).round() as usize;
    let n_test = (opts.test_fraction * data.len() as f64).round() as usize;
    let (val_idx, rest) = idx.split_at(n_val);
    let (test_idx, train_idx) = rest.split_at(n_test);
    let train_idx = &train_idx[..train_idx.len().min(opts.max_train_samples)];
    let pack = |ix: &[usize]| -> (Vec<[f64; 2]>, Vec<f64>) {
        ix.iter()
            .map(|&i| {
                let s = &data[i];
                (
                    [norm(s.engine_speed_rad_s, 0), norm(s.fuel_rate_kg_s, 1)],
                    norm(s.engine_torque_n_m, 2),
                )
            })
            .unzip()
    };
    let (tx, tt) = pack(train_idx);
    let (vx, vt) = pack(val_idx);
    let (sx, st) = pack(test_idx);
    let mut best: Option<LmRun> = None;
    for _ in 0..opts.restarts.max(1) {
        let run = lm(
            Net::nguyen_widrow(hidden, &mut rng),
            &tx,
            &tt,
            &vx,
            &vt,
            opts,
        )?;
        if best.as_ref().is_none_or(|b| run.best_val < b.best_val) {
            best = Some(run);
        }
    }
    let run = best.ok_or("train: no run")?;
    let h = hidden;
    let p = &run.net.p;
    let w1 = (0..h).map(|k| [p[3 * k], p[3 * k + 1]]).collect();
    let b1 = (0..h).map(|k| p[3 * k + 2]).collect();
    let w2 = p[3 * h..4 * h].to_vec();
    let mut ann = EngineAnn::new(
        [lo[0], lo[1]],
        [hi[0], hi[1]],
        lo[2],
        hi[2],
        w1,
        b1,
        w2,
        p[4 * h],
    )?;
    let eval = |xs: &[[f64; 2]], ts: &[f64]| -> (f64, f64) {
        let y: Vec<f64> = xs.iter().map(|x| run.net.forward(*x)).collect();
        (mse(&y, ts), correlation(&y, ts))
    };
    let (mse_train, r_train) = eval(&tx, &tt);
    let (mse_val, r_val) = eval(&vx, &vt);
    let (mse_test, r_test) = eval(&sx, &st);
    let (_, r_all) = mse_and_r(&ann, data);
    ann.training = TrainingMetadata {
        algorithm: Some("levenberg-marquardt".into()),
        epochs: Some(run.epochs),
        stop_reason: Some(run.stop_reason.clone()),
        seed: Some(opts.seed),
        mse_train: Some(mse_train),
        r_train: Some(r_train),
        samples_train: Some(tx.len()),
        data: None,
    };
    let report = TrainReport {
        hidden,
        parameters: Net::n_params(h),
        epochs: run.epochs,
        stop_reason: run.stop_reason,
        mse_train,
        mse_val,
        mse_test,
        r_train,
        r_val,
        r_test,
        r_all,
        samples_train: tx.len(),
        samples_val: vx.len(),
        samples_test: sx.len(),
        mse_history: run.history,
    };
    Ok((ann, report))
}

/// Trains one network per hidden-neuron count (same options and seed each time) and reports MSE
/// and R, reproducing the paper's Figure 7 experiment.
pub fn sweep(
    data: &[Sample],
    hidden_counts: impl IntoIterator<Item = usize>,
    opts: &TrainOptions,
) -> Result<Vec<SweepPoint>, String> {
    let mut out = Vec::new();
    for h in hidden_counts {
        let (_, r) = train(data, h, opts)?;
        out.push(SweepPoint {
            hidden: h,
            mse_train: r.mse_train,
            r_train: r.r_train,
            mse_val: r.mse_val,
            r_all: r.r_all,
            epochs: r.epochs,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn synthetic(n: usize, seed: u64) -> Vec<Sample> {
        // A smooth nonlinear "engine-like" surface the network must be able to fit.
        let mut r = SplitMix64::new(seed);
        (0..n)
            .map(|i| {
                let w = r.range(60.0, 220.0);
                let f = r.range(0.0, 0.012);
                let t = 4.0e4 * f * (1.0 - 0.2 * ((w - 140.0) / 80.0).powi(2)) * (150.0 / w).sqrt()
                    - 60.0
                    - 0.2 * w;
                Sample {
                    cycle: 1,
                    part: 1,
                    time_s: i as f64 * 0.02,
                    engine_speed_rad_s: w,
                    fuel_rate_kg_s: f,
                    engine_torque_n_m: t,
                    segment: Segment::Normal,
                }
            })
            .collect()
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let mut rng = SplitMix64::new(3);
        let mut net = Net::nguyen_widrow(4, &mut rng);
        let x = [0.3, -0.7];
        let mut row = vec![0.0; Net::n_params(4)];
        net.forward_jac(x, &mut row);
        for (k, dk) in row.iter().enumerate() {
            let p0 = net.p[k];
            net.p[k] = p0 + 1e-6;
            let yp = net.forward(x);
            net.p[k] = p0 - 1e-6;
            let ym = net.forward(x);
            net.p[k] = p0;
            assert!((dk - (yp - ym) / 2e-6).abs() < 1e-7, "param {k}");
        }
    }

    #[test]
    fn lm_fits_a_smooth_surface_and_is_deterministic() {
        let data = synthetic(600, 5);
        let o = TrainOptions {
            seed: 11,
            max_epochs: 150,
            ..Default::default()
        };
        let (ann, rep) = train(&data, 6, &o).unwrap();
        assert!(rep.r_train > 0.999, "{rep:?}");
        assert!(
            rep.mse_history.windows(2).all(|w| w[1] <= w[0]),
            "LM accepts only improving steps"
        );
        assert!(rep.mse_history.last().unwrap() < &(rep.mse_history[0] * 1e-2));
        assert_eq!(rep.samples_train + rep.samples_val + rep.samples_test, 600);
        let (ann2, _) = train(&data, 6, &o).unwrap();
        assert_eq!(ann, ann2);
        // Held-out samples from the same surface.
        let (m, r) = mse_and_r(&ann, &synthetic(200, 99));
        assert!(m < 1e-3 && r > 0.999, "{m} {r}");
    }

    #[test]
    fn early_stopping_returns_best_validation_weights() {
        let mut data = synthetic(300, 8);
        let mut r = SplitMix64::new(1);
        for s in &mut data {
            s.engine_torque_n_m += 40.0 * r.normal(); // heavy noise invites over-fitting
        }
        let o = TrainOptions {
            seed: 2,
            ..Default::default()
        };
        let (_, rep) = train(&data, 20, &o).unwrap();
        assert_eq!(rep.stop_reason, "validation stop");
        assert!(rep.epochs < 1000);
    }

    #[test]
    fn sweep_improves_with_neurons_and_bad_options_are_rejected() {
        let data = synthetic(500, 4);
        let o = TrainOptions {
            seed: 3,
            max_epochs: 150,
            ..Default::default()
        };
        let pts = sweep(&data, [1, 6], &o).unwrap();
        assert_eq!(pts.len(), 2);
        assert!(pts[1].mse_train < pts[0].mse_train);
        assert!(train(&data, 0, &o).is_err());
        assert!(train(&data[..5], 3, &o).is_err());
        let bad = TrainOptions {
            val_fraction: 0.8,
            ..o.clone()
        };
        assert!(train(&data, 3, &bad).unwrap_err().contains("val_fraction"));
    }

    #[test]
    fn evaluate_uses_signed_max_relative_to_reference() {
        let ann = EngineAnn::new(
            [0.0, 0.0],
            [1.0, 1.0],
            0.0,
            100.0,
            vec![[0.0, 0.0]],
            vec![0.0],
            vec![0.0],
            -1.0,
        )
        .unwrap(); // predicts 0 N m everywhere
        let mk = |c, t, seg| Sample {
            cycle: c,
            part: 1,
            time_s: 0.0,
            engine_speed_rad_s: 0.5,
            fuel_rate_kg_s: 0.5,
            engine_torque_n_m: t,
            segment: seg,
        };
        let d = [
            mk(2, 30.0, Segment::Normal),
            mk(1, -10.0, Segment::Stop),
            mk(2, -12.0, Segment::Start),
        ];
        let ev = evaluate(&ann, &d, 1000.0).unwrap();
        assert_eq!(ev.per_cycle.len(), 2);
        assert_eq!(ev.per_cycle[0].0, 1);
        assert!((ev.per_cycle[0].1.max_error_pct - 1.0).abs() < 1e-12);
        assert!((ev.per_cycle[1].1.max_error_pct + 3.0).abs() < 1e-12);
        assert!((ev.overall.max_abs_error_n_m - 30.0).abs() < 1e-12);
        assert_eq!(ev.per_segment[0].1.samples, 1);
        assert!(evaluate(&ann, &d, 0.0).is_err());
    }
}
