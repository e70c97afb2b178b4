//! `hevfmu diagnose`: which missing effect or mis-set parameter explains the model's error.
//!
//! # Candidates
//! * kind "effect": every effect of the FMU's catalogue (`VendorAnnotations`, see
//!   [`crate::runner::fmu::EffectDesc`]) whose flag is false as configured; fitted: its
//!   `parameters`, starting at their start values, bounded by their `[min, max]`.
//! * kind "parameter": every parameter of [`PARAMETER_TABLE`] (by name pattern) or of a unit in
//!   [`PARAMETER_UNITS`], unless excluded by [`NOT_CANDIDATES`] or owned by an effect that is
//!   off as configured (its effect candidate fits it; while off it acts on nothing). The
//!   parameters of an effect that is on are the model's like any other: a drag area with
//!   aero_drag on can be mis-set. Fitted: the parameter itself, bounded by its `[min, max]`
//!   and by `[nominal / 3, 3 nominal]` ([`PARAMETER_RANGE_FACTOR`]; a significant fit at
//!   such an end is warned about, naming the `--set` that re-centres the range).
//! * kind "parameter", named `sensor(SIGNAL)`: each fitted signal's sensor calibration (see
//!   "Sensor calibration"); `--no-sensor-candidates` leaves them out.
//!
//! # Sensor calibration
//! A logged trace passed a sensor, and a sensor can be mis-calibrated: a wheel-speed sensor
//! set up for the wrong tyre reads a few per cent high, an accelerometer carries a bias. The
//! vehicle then does what the model says and only one column is off, by an affine map of the
//! true value. That is outside every catalogue, and without a candidate for it the nearest
//! physics takes it: a speed sensor 3 % high on the highway came out as a drag area 5 % low
//! (99.8 % explained), an accelerometer's bias as "none". So each fitted signal gets a
//! candidate `sensor(SIGNAL)` with two parameters, `sensor(SIGNAL).gain` (1 nominal, within a
//! factor [`SENSOR_GAIN_RANGE`]) and `sensor(SIGNAL).offset` (0 nominal, in the signal's unit),
//! that maps the simulated signal after the run ([`super::sensor`]; the controllers of a
//! closed loop see the model's value). Its fit needs one run of the model per setting of the
//! small mismatches (the map itself is applied to a kept run), and it is tested and judged as
//! any parameter candidate. Two rules keep it from taking what the catalogue explains: a
//! physical candidate that the held-out data cannot tell from a top sensor (within
//! [`VUONG_Z`]) is ranked before it ([`physical_before_sensor`]: on a lone SoC trace a
//! battery capacity and the SoC sensor's gain are the same fit), and a sensor is never a
//! second cause beside a top candidate (its map would take up whatever of the top's leftover
//! is affine in one signal). A scale error of a replayed input (a torque sensor reading high)
//! is no candidate: it changes the whole run, the way a proportional driveline loss does, and
//! is named in that effect's look-alike warning instead. Nor is a discrete output's (a gear).
//! The tolerance rule of the parameters does not apply: the null carries no sensor map, so
//! a sensor's fit is beyond it as soon as it is significant and removes enough. The
//! Bonferroni count includes the sensors, one per fitted signal. A sensor map given with
//! `--set` is part of the model as configured, and a sensor candidate of that signal is
//! fitted from gain 1 and offset 0 (the whole map), not on top of it.
//!
//! A gain that the small mismatches reproduce (all but [`GAIN_RIDGE_UNEXPLAINED`] of its
//! sensitivity: a wheel-speed sensor's gain against the wheel radius, with the mass, drag
//! area and inertias that keep the motion the speed records) lies on a ridge the record
//! cannot resolve. Fitted with every mismatch free it wandered along that ridge on the noise:
//! six noise draws of one record (its truth without mismatches) put the radius anywhere from
//! -2 % to +2 % and the gain as far either side of its truth, against intervals of +-1.1 %.
//! So that fit holds the mismatch the
//! ridge rests on (the one without which the others leave most of the gain's sensitivity) at
//! its nominal value, and widens the gain's interval by the gain change that mismatch's
//! tolerance stands in for ([`GainRidge`]); a warning names both. The six draws then gave
//! gains within 0.05 % of the truth.
//!
//! # Fit
//! Each candidate's parameters are fitted by Levenberg-Marquardt with forward-difference
//! sensitivities (one simulation per parameter per iteration, one FMU instance per worker reset
//! with fmi2Reset between runs) in coordinates scaled by the nominal value, within the bounds.
//! The objective is the sum of squared residuals (for a system, their Huber loss: see "Loss")
//! of the fitted signals, each divided by its noise standard deviation (estimated robustly from the nominal residual's first differences,
//! [`super::windows::noise_sigma`]). Fitted signals: the compared ones, except accumulated ones
//! (distance, fuel, energies: they integrate the same errors into random walks) when others
//! remain.
//!
//! # Loss
//! A closed loop makes its own decisions: the controllers shift gears and start the engine
//! when thresholds are crossed, and with the small parameter mismatches of a real vehicle
//! (see "Small mismatches") the model crosses some of them a few controller steps earlier or
//! later than the measured vehicle. Each such event leaves a second of residual tens of noise
//! sigmas high (an engine-speed jump), heavy-tailed and unrelated to any smooth effect; under
//! least squares one of them outweighs the rest of the record and steers the fit to whatever
//! value happens to move the event back (a manifold lag of 0.29 s came out at 0.35 s, its
//! held-out residual at 3.4 noise variances per sample). So for a system ([`LossChoice`],
//! `--loss`) every fit and test uses the Huber loss on the normalised residuals: squares within
//! [`HUBER_THRESHOLD_SIGMA`], linear beyond. It enters as the transformed residual
//! `sign(x) sqrt(2 c |x| - c^2)`, whose sum of squares is the Huber objective, so
//! Levenberg-Marquardt, the covariance, the lag line searches and the F test run unchanged on
//! it, and the linear mismatch solve is reweighted (IRLS). White noise puts 0.3 % of its
//! samples beyond 3 sigma, so for a model that agrees within the noise both losses judge
//! alike. A lone FMU replays the measured inputs, makes no such decisions, and keeps least
//! squares.
//!
//! # Sensor lag
//! Every measured signal passed a sensor with some bandwidth; a lag the model lacks leaves a
//! residual proportional to the signal's rate of change that no physical candidate should be
//! credited with (and that pulls the fit of one that acts under the same conditions, such as
//! tyre slip under acceleration). So each signal gets a first-order lag [`sensor_lag`] with its
//! own time constant in `[0, MAX_SENSOR_LAG_S]`: fitted first on the nominal model (golden
//! section per signal; the null and the explained fraction are against this), then jointly
//! with the parameters of every candidate (extra LM coordinates that need no simulation).
//! The lags enter the covariance, so their uncertainty widens the parameters' intervals; the
//! metrics of `compare` and `--apply` stay those of the raw model.
//!
//! # Small mismatches
//! No model's parameters are exact: a mass or rolling coefficient off by a fraction of a
//! percent drifts a replayed speed trace by more than a small effect moves it, and would pull
//! every candidate's fit. So every fit (each candidate's and the null's) also fits the relative
//! mismatch of every other parameter candidate, bounded to +-[`PARAMETER_TOLERANCE`], with a
//! prior row `eta / sigma` per mismatch (sigma of a uniform +-tolerance; one white-noise sample's
//! weight: it keeps mismatches the data do not see at zero). The mismatches enter linearly,
//! through the residual's sensitivity (a secant over [`MISMATCH_SECANT`]): at the nominal
//! model for a first optimum, then again at the candidate's first optimum (one simulation
//! per parameter candidate each time), where a large effect has moved the trajectory they act
//! on. Their uncertainty is part of the fit's
//! covariance, so it widens the candidate's intervals.
//!
//! # Several valleys
//! An effect's SSR can have several valleys: an RC branch whose resistance went to zero leaves
//! its capacitance without a gradient, a half-shaft mode near the sampling rate aliases. So an
//! effect with several parameters is first sliced across each parameter's whole range from the
//! start ([`SCAN_POINTS`] points, the lowest valleys refined, [`scan_valleys`]), and the local
//! search starts from the best point and, when the slices moved it, from the start as well (the
//! slices are greedy, one parameter after the other, and can lead away from a valley where the
//! parameters must move together); the lower optimum goes on. After it, every candidate
//! (effect or parameter) is sliced again through the optimum, and a point lower by more than
//! [`VALLEY_HOP_MIN_DROP`] restarts the local search there (at most [`MAX_VALLEY_HOPS`] times; a hop whose search ends
//! above the optimum it left goes back to it); the last slices widen the intervals. Every point
//! of a slice (and the start itself) is judged with its own best lags and mismatches (line
//! searches and a linear least-squares solve, no extra simulation): judged with the start's,
//! a polarisation voltage that the null had mimicked by a 0.6 s lag on the voltage sensor
//! looked worse near its truth than in a wrong valley.
//!
//! # Stops
//! At a standstill the speed clamps at zero, and the instant a vehicle comes to rest moves
//! with every resistive parameter: the sum of squares becomes faceted along the near-collinear
//! constant forces (a constant driveline loss, the rolling coefficient, the mass), and a search
//! linearised about one base can end tens of noise variances above the best one, short of the
//! truth. So a lone FMU's fits and tests leave out the samples within
//! [`DEFAULT_EXCLUDE_STOPS_S`] of a standstill ([`StopExclusion`], `--exclude-stops`; the
//! simulation still runs over the whole record and `--apply`'s metrics cover every sample). A
//! closed loop keeps them by default.
//!
//! # Training and held-out data
//! The record is cut into [`BLOCKS`] equal blocks of time; the even ones train, the odd ones are
//! held out. (The simulation always runs over the whole record; the split chooses which samples
//! enter the fit and which judge it.)
//!
//! # Confidence interval, effective samples
//! Covariance = s^2 (J^T J)^-1 x N / N_eff on the training samples (J over every coordinate:
//! parameters, lags, mismatches with their prior rows), s^2 = SSR / (N - p); N_eff from the
//! lag-1 autocorrelation rho of the fitted residual, N (1 - rho) / (1 + rho) per signal,
//! averaged over the signals (they see the same errors). The interval is +- t(0.975, N_eff)
//! standard errors, clipped to the bounds, unless the fit's SSR is flatter than its quadratic
//! approximation: along each parameter's linearised profile path (the others following at
//! their conditional optimum, direction cov e_i / cov_ii) the reach is widened until the
//! training SSR rises by the likelihood-ratio threshold t^2 s^2 (see [`profile_reach`]). A
//! purely quadratic SSR gives back the linearised interval; a valley bent by an unidentifiable
//! companion parameter (shaft damping next to a stiffness the data barely see) gives the
//! wider interval it deserves. For an effect with several parameters, each end then walks on
//! over the slice grid beyond it with the other parameters refitted at each point (the
//! profile itself, continued along the ridge walked so far; see [`profile_walk`]): the
//! linearised path and the fixed-companion slices both climb out of a bent ridge.
//!
//! # Explained fraction, significance, verdict
//! On held-out samples: explained_fraction = 1 - SSR_candidate / SSR_nominal. Test: the extra sum
//! of squares F = ((SSR_null - SSR_candidate) / p) / (SSR_candidate / N) x N_eff / N with (p,
//! N_eff) degrees of freedom, where the null is the nominal model with every parameter candidate's
//! mismatch fitted within +-[`PARAMETER_TOLERANCE`] (the small mismatches every real vehicle has
//! are not findings; a parameter candidate is fitted free, so it beats the null only when it is off
//! by more than the tolerance); a fit that only chases noise does worse on held-out data, so F <= 0
//! and p = 1. The verdict is the top candidate's kind when its p-value is below alpha / (number of
//! candidates) (Bonferroni, alpha = 0.01), it explains at least [`MIN_EXPLAINED`] of the held-out
//! residual and what it removes beyond the null is at least [`MIN_REMOVED_SIGMA`] noise standard
//! deviations RMS (below that the model already agrees within the noise) on the signal where it
//! removes most (each signal over its own held-out samples, in its own noise sigma: a rolling
//! radius shows in the engine speed, and pooled over six signals its 1.36 sigmas there were 0.76),
//! or, for an effect, a stricter version of the two on every sample inside its own acting windows
//! (training and held out: how big a change is there is a question of size; the held-out test has
//! already ruled out a fit to noise; see [`materiality`]); otherwise "none". The window rule is for
//! effects that act in a small part of a long record: an engine that runs only in the first seconds
//! of a highway cycle is all of the error there and a quarter of the record's, and its seconds can
//! lie in a training block.
//!
//! # Where it acts
//! Windows where the fitted candidate moves the simulated signals by more than 3 noise standard
//! deviations (1 s moving average of the largest normalised change, runs merged across 2 s gaps,
//! at least 1 s long; the 12 strongest, in time order).
//!
//! # --apply
//! Reruns `compare` with the top candidate at its fitted parameters and the small mismatch
//! corrections fitted alongside it, after a coordinate search on real runs over every sample
//! (steps of 0.4, 0.2 and 0.1 %, each kept only when it takes at least [`REFINE_MIN_GAIN`] noise
//! variances off the SSR): in a closed loop an engine start or a gear shift can move by tenths
//! of a second with a mismatch the linear solve leaves a few tenths of a per cent off. The
//! ranking, intervals and verdict come before it and do not see it.

use super::compare::{
    compare, is_total, run_system, simulate_fmu, system_classifier, system_descriptions,
    system_options, CompareOptions, ModelSource, Outcome, SimTraces,
};
use super::measurements::{self, Measurements};
use super::progress::Progress;
use super::stats::{effective_samples, f_sf, lag1_autocorrelation, t_quantile_two_sided};
use super::windows::{noise_sigma, WindowOptions};
use crate::runner::archive::{extract, Limits, TempDir};
use crate::runner::fmu::{Fmu, ModelDescription, VarType};
use crate::runner::master::System;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Parameter candidates by name: pattern (`*` at either end matches any text) and why.
pub const PARAMETER_TABLE: &[(&str, &str)] = &[
    ("mass", "vehicle mass"),
    ("*_mass", "component or payload mass"),
    ("drag_area", "aerodynamic drag area Cd A"),
    ("drag_coefficient", "aerodynamic drag coefficient"),
    ("frontal_area", "frontal area"),
    ("rolling_f*", "rolling-resistance coefficients"),
    // The rolling radius moves with tyre wear, pressure and size: a few per cent is common,
    // and it scales every wheel force and every speed a wheel or motor sensor reports.
    ("wheel_radius", "rolling radius of the wheels"),
    ("tyre_radius", "rolling radius of the tyres"),
    ("*inertia", "rotating inertia"),
    ("*efficiency*", "efficiencies"),
    ("*capacity*", "battery capacity"),
    ("*coefficient*", "other physical coefficients"),
];

/// Units that make any other Real fixed or tunable parameter a candidate: mass, area, inertia.
pub const PARAMETER_UNITS: &[&str] = &["kg", "m2", "kg.m2"];

/// Never candidates: numerical settings, initial conditions, constants of nature.
pub const NOT_CANDIDATES: &[&str] = &[
    "internal_step",
    "*_step",
    "initial_*",
    "gravity",
    "air_density",
    "*_time",
    "effect_*",
];

/// A parameter candidate is fitted within its nominal value divided and multiplied by this
/// (and its declared `[min, max]`): a value further off is a wrong model, not a mis-set value.
pub const PARAMETER_RANGE_FACTOR: f64 = 3.0;

/// Fraction of the held-out residual the top candidate must explain for a finding.
pub const MIN_EXPLAINED: f64 = 0.5;
/// Fraction of the whole record's held-out residual an effect judged where it acts must still
/// explain (see [`materiality`]).
pub const MIN_EXPLAINED_LOCAL: f64 = 0.1;
/// RMS an effect judged where it acts must remove there, in noise sigmas: as much as the change
/// that marks its windows.
pub const MIN_REMOVED_SIGMA_LOCAL: f64 = 3.0;
/// Total length of the acting windows an effect judged where it acts needs [s]: an event that
/// moves (a gear shift, an engine start) lasts a second or three; a missing effect acts as long
/// as its operating regime lasts.
pub const MIN_ACTING_S: f64 = 5.0;
/// RMS of what the candidate removes from the held-out residual, in noise sigmas, for a finding.
pub const MIN_REMOVED_SIGMA: f64 = 1.0;
/// A parameter candidate is a finding only when its fitted value is off the nominal by more
/// than this fraction (parameters are known to about +-2 %; less is not worth a correction).
pub const PARAMETER_TOLERANCE: f64 = 0.02;
/// Relative step of the secant that gives the mismatches' sensitivities (a quarter of the
/// tolerance: the mismatches that matter are the small ones).
pub const MISMATCH_SECANT: f64 = 0.005;
/// Largest sensor lag fitted [s] (see the module documentation, "Sensor lag").
pub const MAX_SENSOR_LAG_S: f64 = 1.0;
/// Scale of the lag coordinates in the fit [s].
const LAG_SCALE_S: f64 = 0.1;
/// Number of alternating training / held-out blocks.
pub const BLOCKS: usize = 10;
/// Family-wise significance level.
pub const ALPHA: f64 = 0.01;

fn glob(pattern: &str, name: &str) -> bool {
    match (pattern.strip_prefix('*'), pattern.strip_suffix('*')) {
        (Some(p), _) if p.ends_with('*') => name.contains(&p[..p.len() - 1]),
        (Some(p), _) => name.ends_with(p),
        (None, Some(p)) => name.starts_with(p),
        (None, None) => name == pattern,
    }
}

/// A parameter to fit.
#[derive(Clone, Debug, Serialize)]
pub struct FitParam {
    pub name: String,
    pub unit: Option<String>,
    pub nominal: f64,
    pub lo: f64,
    pub hi: f64,
}

/// A candidate explanation.
#[derive(Clone, Debug, Serialize)]
pub struct CandidateSpec {
    pub name: String,
    /// "effect" or "parameter".
    pub kind: &'static str,
    /// Extra sets that switch it on (the effect flag).
    pub switch: Vec<(String, String)>,
    pub params: Vec<FitParam>,
    /// Parameter candidates that are this effect by another name (see
    /// [`same_physics_first`]).
    pub same_physics_as: Vec<String>,
    /// Causes outside the catalogue that leave the same trace (the effect's `resembles`).
    pub resembles: String,
}

fn nominal_value(md: &ModelDescription, sets: &[(String, String)], name: &str) -> Option<f64> {
    configured_text(md, sets, name)?.trim().parse().ok()
}

/// The mis-set parameter candidates of a model as configured (`sets` override start values).
pub fn parameter_candidates(md: &ModelDescription, sets: &[(String, String)]) -> Vec<FitParam> {
    // The parameters of the effects that are off: their effect candidates fit them.
    let owned: Vec<&str> = md
        .effects
        .iter()
        .filter(|e| !is_on(md, sets, &e.flag))
        .flat_map(|e| e.parameters.iter().map(String::as_str))
        .collect();
    md.variables
        .iter()
        .filter(|v| {
            v.ty == VarType::Real
                && v.causality == "parameter"
                && matches!(v.variability.as_str(), "fixed" | "tunable")
                && !owned.contains(&v.name.as_str())
                && !NOT_CANDIDATES.iter().any(|p| glob(p, &v.name))
                && (PARAMETER_TABLE.iter().any(|(p, _)| glob(p, &v.name))
                    || v.unit
                        .as_deref()
                        .is_some_and(|u| PARAMETER_UNITS.contains(&u)))
        })
        .filter_map(|v| {
            let x = nominal_value(md, sets, &v.name)?;
            if !(x.is_finite() && x > 0.0) {
                return None;
            }
            Some(FitParam {
                name: v.name.clone(),
                unit: v.unit.clone(),
                nominal: x,
                lo: v
                    .min
                    .unwrap_or(f64::NEG_INFINITY)
                    .max(x / PARAMETER_RANGE_FACTOR),
                hi: v
                    .max
                    .unwrap_or(f64::INFINITY)
                    .min(PARAMETER_RANGE_FACTOR * x),
            })
        })
        .collect()
}

/// Whether the Boolean `flag` is true as configured (`sets` override its start value).
pub fn is_on(md: &ModelDescription, sets: &[(String, String)], flag: &str) -> bool {
    let text = configured_text(md, sets, flag).unwrap_or_default();
    matches!(text.trim(), "true" | "1")
}

/// The text of variable `name` as configured: the last of `sets` that names it, else its start
/// value.
pub fn configured_text(
    md: &ModelDescription,
    sets: &[(String, String)],
    name: &str,
) -> Option<String> {
    sets.iter()
        .rev()
        .find(|(k, _)| k == name)
        .map(|(_, v)| v.clone())
        .or_else(|| md.var(name)?.start.clone())
}

/// All candidates: effects not yet on, then mis-set parameters.
pub fn candidates(md: &ModelDescription, sets: &[(String, String)]) -> Vec<CandidateSpec> {
    let mut out = Vec::new();
    for e in &md.effects {
        if md.var(&e.flag).is_none() || is_on(md, sets, &e.flag) {
            continue;
        }
        let params = e
            .parameters
            .iter()
            .filter_map(|p| {
                let v = md.var(p).filter(|v| v.ty == VarType::Real)?;
                let x = nominal_value(md, sets, p)?;
                let lo = v.min.unwrap_or(if x > 0.0 { x / 10.0 } else { 0.0 });
                let hi = v.max.unwrap_or(if x > 0.0 { 10.0 * x } else { 1.0 });
                Some(FitParam {
                    name: p.clone(),
                    unit: v.unit.clone(),
                    nominal: x.clamp(lo, hi),
                    lo,
                    hi,
                })
            })
            .collect();
        out.push(CandidateSpec {
            name: e.name.clone(),
            kind: "effect",
            switch: vec![(e.flag.clone(), "true".into())],
            params,
            same_physics_as: e.same_physics_as.clone(),
            resembles: e.resembles.clone(),
        });
    }
    for p in parameter_candidates(md, sets) {
        out.push(CandidateSpec {
            name: p.name.clone(),
            kind: "parameter",
            switch: vec![],
            params: vec![p],
            same_physics_as: vec![],
            resembles: String::new(),
        });
    }
    out
}

#[derive(Clone, Debug, Serialize)]
pub struct Estimate {
    pub value: f64,
    pub ci_low: f64,
    pub ci_high: f64,
    pub unit: String,
}

/// One entry of the ranking, exactly as in `diagnosis.json`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Ranked {
    pub candidate: String,
    pub kind: String,
    pub explained_fraction: f64,
    pub p_value: f64,
    pub parameters: BTreeMap<String, Estimate>,
    pub windows: Vec<[f64; 2]>,
}

/// How a candidate's fit went (`diagnosis_details.json` and the report).
#[derive(Clone, Debug, Default, Serialize)]
pub struct FitDetail {
    pub candidate: String,
    pub nominal: BTreeMap<String, f64>,
    pub iterations: usize,
    /// Restarts of the local search from a lower valley found by the slices.
    pub valley_hops: usize,
    pub simulations: usize,
    pub train_ssr_nominal: f64,
    /// The training loss of the judged real run (prior rows of the mismatches included).
    pub train_ssr: f64,
    pub heldout_ssr_nominal: f64,
    /// The held-out loss of the judged real run: what the held-out test, the explained
    /// fraction and the windows rest on.
    pub heldout_ssr: f64,
    /// What the search's linearised mismatches promised at its optimum, training (prior rows
    /// included) and held out; a real run can be far worse in a closed loop (see
    /// [`LINEARISATION_WARN_RATIO`]).
    pub train_ssr_linearised: f64,
    pub heldout_ssr_linearised: f64,
    pub heldout_samples: usize,
    pub heldout_effective_samples: f64,
    /// Fitted relative mismatches of the other parameter candidates (within
    /// +-PARAMETER_TOLERANCE).
    pub mismatches: BTreeMap<String, f64>,
    /// Fitted first-order sensor lag per fitted signal [s].
    pub sensor_lags_s: BTreeMap<String, f64>,
    pub removed_rms_sigma: f64,
    /// 1 - SSR_candidate / SSR_nominal on the held-out samples inside the candidate's acting
    /// windows only (NaN without windows or held-out samples in them). The verdict's rules
    /// judge the whole record; an effect that acts in one window of a long record can explain
    /// all of it there and still too little of the record.
    pub explained_in_windows: f64,
    /// Held-out samples (over the signals) inside the acting windows.
    pub heldout_samples_in_windows: usize,
    /// 1 - SSR_candidate / SSR_nominal on every sample (training and held out) inside the
    /// acting windows (NaN without windows).
    pub explained_where_acting: f64,
    /// RMS removed beyond the null on every sample inside the acting windows, in noise sigmas.
    pub removed_where_acting_sigma: f64,
    /// Samples (over the signals) inside the acting windows.
    pub samples_where_acting: usize,
    /// Material by the window rule (see [`materiality`]), whatever the record-wide one said.
    pub material_where_acting: bool,
    pub f_statistic: f64,
    /// p-value of the F-test against the nominal model.
    pub p_value_nominal: f64,
    /// Held-out SSR of the null: the nominal model with every parameter candidate fitted
    /// within its tolerance (and the sensor lags).
    pub heldout_ssr_null: f64,
    /// RMS removed beyond the null, in noise sigmas.
    pub removed_beyond_tolerance_sigma: f64,
    /// The same signal by signal, each over its own held-out samples and in its own noise
    /// sigmas (the null of each signal: the null's run, or the nominal where that is better).
    pub removed_beyond_tolerance_sigma_by_signal: BTreeMap<String, f64>,
    pub significant: bool,
    pub material: bool,
    /// The loss over every sample (no prior rows) of the judged real run.
    pub real_run_ssr: f64,
    /// Vuong's statistic of this candidate against the top one on the held-out samples (how
    /// many standard errors its held-out SSR lies above the top's); None for the top itself.
    pub vuong_z_vs_top: Option<f64>,
    /// A sensor gain that the model's own parameters can stand in for (see "Sensor
    /// calibration"): the mismatch held at nominal in this fit, and by how much the gain's
    /// interval is widened for it.
    pub gain_ridge: Option<GainRidge>,
    pub error: Option<String>,
}

/// A sensor's gain whose sensitivity the small mismatches reproduce (a wheel-speed sensor's
/// gain against the wheel radius, with the mass, drag area and inertia that keep the
/// vehicle's motion unchanged): the record sees only their combination.
#[derive(Clone, Debug, Serialize)]
pub struct GainRidge {
    /// The mismatch held at its nominal value in the sensor's fit.
    pub held: String,
    #[serde(skip)]
    held_index: usize,
    /// The gain's index among the candidate's parameters.
    #[serde(skip)]
    gain_index: usize,
    /// The relative change of each mismatch that mimics a unit change of the gain (the
    /// least-squares combination at the nominal model; the held one included).
    pub along: BTreeMap<String, f64>,
    /// The gain change the held mismatch stands in for within +-[`PARAMETER_TOLERANCE`]
    /// (its sensitivity regressed on the gain's and the other mismatches'): what the gain's
    /// interval is widened by on each side.
    pub gain_reach: f64,
    /// The part of the gain's sensitivity that the mismatches leave (1 - R^2).
    pub unexplained: f64,
}

/// A sensor gain is on a ridge when the mismatches reproduce all but this fraction of its
/// sensitivity (a wheel-speed gain against the radius leaves 3e-4; a speed or acceleration
/// gain, which the vehicle's motion pins, 0.6 and more).
pub const GAIN_RIDGE_UNEXPLAINED: f64 = 1e-2;

/// The ridge of a sensor candidate's gain (None for any other candidate or off a ridge): the
/// gain's sensitivity at the nominal run regressed on the mismatches' over the training
/// samples; on a ridge the mismatch it rests on is the one held.
fn sensor_gain_ridge(
    pb: &Problem,
    c: &CandidateSpec,
    nuisance: &Nuisance,
    lags: &[f64],
    mask: &[Vec<bool>],
    sim0: &SimTraces,
) -> Option<GainRidge> {
    let signal = c.name.strip_prefix("sensor(")?.strip_suffix(')')?;
    let gain = super::sensor::gain_name(signal);
    let gi = c.params.iter().position(|p| p.name == gain)?;
    let k = pb.signals.iter().position(|s| s.0 == signal)?;
    let sampled = pb.sampled(sim0);
    let h = 1e-3;
    let mut moved = sampled.clone();
    moved[k].iter_mut().for_each(|x| *x *= 1.0 + h);
    let r0 = pb.train_raw(&pb.residuals_of(&sampled, lags), mask);
    let r1 = pb.train_raw(&pb.residuals_of(&moved, lags), mask);
    // Per unit of the gain's coordinate (its nominal is its scale).
    let per_unit = h * c.params[gi].nominal.abs().max(f64::MIN_POSITIVE);
    let y = DVector::from_iterator(
        r0.len(),
        r0.iter()
            .zip(&r1)
            .map(|(a, b)| finite_or_zero((b - a) / per_unit)),
    );
    let yy = y.norm_squared();
    let cols: Vec<(usize, DVector<f64>)> = (0..nuisance.params.len())
        .map(|j| (j, DVector::from_vec(pb.train_raw(&nuisance.sens[j], mask))))
        .filter(|(_, v)| v.len() == y.len() && v.norm_squared() > 0.0)
        .collect();
    if yy.is_nan() || yy <= 0.0 || cols.is_empty() {
        return None;
    }
    // The part of `target` that the columns `use_` leave, and their coefficients.
    let fit = |target: &DVector<f64>, use_: &[&DVector<f64>]| -> Option<(f64, DVector<f64>)> {
        let m = DMatrix::from_columns(&use_.iter().map(|v| (*v).clone()).collect::<Vec<_>>());
        let coef = (m.transpose() * &m)
            .cholesky()?
            .solve(&(m.transpose() * target));
        Some((
            (target - &m * &coef).norm_squared() / target.norm_squared(),
            coef,
        ))
    };
    let all: Vec<&DVector<f64>> = cols.iter().map(|(_, v)| v).collect();
    let (unexplained, coef) = fit(&y, &all)?;
    if unexplained.is_nan() || unexplained >= GAIN_RIDGE_UNEXPLAINED {
        return None;
    }
    // The mismatch the ridge rests on: the one whose absence leaves most of the gain's
    // sensitivity unexplained (the wheel radius for a wheel-speed gain; the mass and
    // inertias along with it can trade among themselves, so the largest coefficient need not
    // be it).
    let (a, _) = (0..cols.len())
        .filter_map(|a| {
            let rest: Vec<&DVector<f64>> = (0..cols.len())
                .filter(|&b| b != a)
                .map(|b| &cols[b].1)
                .collect();
            let left = if rest.is_empty() {
                1.0
            } else {
                fit(&y, &rest)?.0
            };
            Some((a, left))
        })
        .max_by(|p, q| p.1.total_cmp(&q.1))?;
    // The gain change that mimics the held mismatch's unit change: its sensitivity regressed
    // on the gain's and the other mismatches'.
    let mut with_gain: Vec<&DVector<f64>> = vec![&y];
    with_gain.extend((0..cols.len()).filter(|&b| b != a).map(|b| &cols[b].1));
    let (_, beta) = fit(&cols[a].1, &with_gain)?;
    let held_index = cols[a].0;
    Some(GainRidge {
        held: nuisance.params[held_index].name.clone(),
        held_index,
        gain_index: gi,
        along: cols
            .iter()
            .zip(coef.iter())
            .map(|((j, _), &x)| (nuisance.params[*j].name.clone(), x))
            .collect(),
        gain_reach: PARAMETER_TOLERANCE * beta[0].abs() * c.params[gi].nominal.abs(),
        unexplained,
    })
}

#[derive(Clone, Debug, Serialize)]
pub struct SignalChange {
    pub signal: String,
    pub unit: String,
    pub rmse_before: f64,
    pub rmse_after: f64,
    pub nrmse_before: Option<f64>,
    pub nrmse_after: Option<f64>,
    /// 100 (1 - rmse_after / rmse_before).
    pub reduction_percent: f64,
    pub noise_sigma: f64,
    /// The top candidate's fitted first-order sensor lag of this signal [s] (None: not a
    /// fitted signal).
    pub sensor_lag_s: Option<f64>,
    /// RMSE after, with the model's trace seen through that lag: `rmse_after` (like
    /// `compare`) takes the model's output as it is, so a fast signal keeps the error of the
    /// sensor's own dynamics, which no model parameter can remove.
    pub rmse_after_through_lag: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct WindowChange {
    pub signal: String,
    pub t0: f64,
    pub t1: f64,
    pub rms_before: f64,
    pub rms_after: f64,
}

/// `--apply`: the model rerun with the top candidate on and its fitted parameters.
#[derive(Clone, Debug, Serialize)]
pub struct Applied {
    pub candidate: String,
    pub sets: Vec<(String, String)>,
    /// The same rerun by hand.
    pub compare_command: String,
    pub signals: Vec<SignalChange>,
    /// The nominal model's failing windows, residual RMS before and after.
    pub windows: Vec<WindowChange>,
    /// The small mismatch corrections that a search on real runs moved before the rerun
    /// (None: it moved none; see [`refine_mismatches`]).
    pub mismatches_refined: Option<MismatchesRefined>,
}

/// What [`refine_mismatches`] changed.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MismatchesRefined {
    /// Parameter, relative mismatch fitted, relative mismatch after the search.
    pub moved: Vec<(String, f64, f64)>,
    /// SSR over every sample (the fits' loss, noise variances) before and after.
    pub ssr_before: f64,
    pub ssr_after: f64,
    pub simulations: usize,
}

/// The fits' loss over every sample (training and held out) of a real run with `sets` on top
/// of the model as configured, seen through the sensor `lags` (one per fitted signal);
/// infinite when the run fails.
fn real_run_ssr(
    pb: &Problem,
    runner: &mut Runner,
    mask: &[Vec<bool>],
    sets: &[(String, String)],
    lags: &[f64],
) -> f64 {
    let mut all = pb.base.clone();
    all.extend(sets.iter().cloned());
    let Ok(sim) = runner.run(pb.m, &all) else {
        return f64::INFINITY;
    };
    let r = pb.residuals_of(&pb.sampled(&sim), lags);
    pb.ssr_every(&r, mask).0
}

/// The fitted sensor lags of `f`, one per fitted signal of `pb`.
fn lags_of_fit(pb: &Problem, f: &FitOut) -> Vec<f64> {
    pb.signals
        .iter()
        .map(|s| f.detail.sensor_lags_s.get(&s.0).copied().unwrap_or(0.0))
        .collect()
}

/// A real run's loss above this multiple of what the fit's linearised mismatches promise, at
/// the same point, makes a warning.
pub const LINEARISATION_WARN_RATIO: f64 = 1.25;

/// One sentence on what [`refine_mismatches`] moved, for the console and the report.
pub fn describe_refinement(m: &MismatchesRefined) -> String {
    let moved: Vec<String> = m
        .moved
        .iter()
        .map(|(n, a, b)| format!("{n} {:+.2} -> {:+.2} %", 100.0 * a, 100.0 * b))
        .collect();
    format!(
        "the mismatch corrections were refined on real runs before the rerun ({} runs; SSR \
         {:.0} -> {:.0} noise variances): {}",
        m.simulations,
        m.ssr_before,
        m.ssr_after,
        moved.join(", ")
    )
}

struct Refined {
    sets: Vec<(String, String)>,
    report: MismatchesRefined,
}

/// Relative steps of the search in [`refine_mismatches`], largest first.
const REFINE_STEPS: [f64; 3] = [0.004, 0.002, 0.001];
/// What a step of [`refine_mismatches`] must take off the SSR [noise variances]: one
/// coordinate fitted to pure noise gains a chi-square with one degree of freedom, below 4 in
/// 95 % of cases.
const REFINE_MIN_GAIN: f64 = 4.0;

#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    pub verdict: String,
    pub ranking: Vec<Ranked>,
    /// Candidates the held-out data cannot tell from the top one: significant and material
    /// themselves, their held-out SSR within [`VUONG_Z`] standard errors of the top's (the
    /// same physics by another name, such as an extra wheel inertia and the wheels' inertia
    /// parameter). Empty on a "none" verdict.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub indistinguishable_from_top: Vec<String>,
    /// Parameters that move every compared sample exactly as the top parameter does (see
    /// [`ALIAS_TOLERANCE`]): only their combination is identifiable. Listed whatever the verdict.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub aliases_of_top: Vec<String>,
    /// A second cause fitted together with the top finding (see [`second_cause`]); `--apply`
    /// then applies both.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second_cause: Option<SecondCause>,
    /// Candidates that move no fitted signal of the record (see [`acts_on_record`]): not
    /// fitted, not ranked.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub not_acting: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub apply: Option<Applied>,
}

/// A top finding that leaves at least this many noise variances per held-out sample on some
/// signal (RMS 1.4 sigma: a single right cause leaves about one) is fitted again with each of
/// the other candidates beside it.
pub const SECOND_CAUSE_MIN_LEFT: f64 = 2.0;

/// How many of the ranking's next findings lead pairs of their own when the top's pairs leave
/// more than [`SECOND_CAUSE_MIN_LEFT`] (a lone FMU only; see the second-cause stage).
pub const WIDER_PAIR_LEADS: usize = 2;

/// A second candidate that, fitted together with the top finding, explains what the top
/// leaves: a real vehicle can have a missing effect and a mis-set parameter at once, and the
/// top alone then absorbs part of the other (a driveline loss fraction fitted at 0.099 for 0.04
/// beside a mass 9 % high).
#[derive(Clone, Debug, Serialize)]
pub struct SecondCause {
    pub candidate: String,
    pub kind: String,
    /// The candidate it was fitted with: the top, or one the held-out data cannot tell from
    /// the top (`indistinguishable_from_top`) when that pair fits better.
    pub with: String,
    /// F-test of the pair against the top alone on the held-out samples (significant below
    /// alpha / the number of pairs tried).
    pub p_value: f64,
    /// The share of the top's held-out residual that the pair removes.
    pub explained_fraction_of_left: f64,
    /// RMS removed beyond the top alone on the signal where the pair removes most, in that
    /// signal's noise sigmas.
    pub removed_sigma: f64,
    pub signal: String,
    /// The pair's fitted parameters: the top's refitted beside the second's.
    pub parameters: BTreeMap<String, Estimate>,
    /// The candidates tried beside the top, in order.
    pub tried: Vec<String>,
    /// The candidates tied with the top that this cause was also fitted beside.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub also_beside: Vec<String>,
}

/// How a pair compares with the top alone on the held-out samples, from their weighed,
/// normalised held-out residuals (concatenated signal after signal, `counts` samples each):
/// the F-test's p-value for `extra` more parameters with `n_eff` effective samples, the share
/// of the top's held-out SSR the pair removes, and the largest per-signal RMS removed (in
/// noise sigmas) with that signal's index.
fn judge_pair(
    top: &[f64],
    pair: &[f64],
    counts: &[usize],
    extra: usize,
    n_eff: f64,
) -> (f64, f64, f64, usize) {
    let sq = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>();
    let (h1, h2) = (sq(top), sq(pair));
    let nh = top.len().max(1) as f64;
    let fstat = if h2 > 0.0 && top.len() == pair.len() {
        (h1 - h2) / extra.max(1) as f64 / (h2 / nh) * (n_eff / nh)
    } else {
        0.0
    };
    let p = f_sf(fstat, extra.max(1) as f64, n_eff.max(1.0));
    let explained = if h1 > 0.0 { 1.0 - h2 / h1 } else { 0.0 };
    let (mut best, mut at) = (0.0, 0);
    let left_by_pair = left_by_signal(pair, counts);
    for (k, (t, q)) in left_by_signal(top, counts)
        .iter()
        .zip(left_by_pair)
        .enumerate()
    {
        let removed = (t - q).max(0.0).sqrt();
        if removed > best {
            (best, at) = (removed, k);
        }
    }
    (p, explained, best, at)
}

/// One sentence on a second cause, with the pair's fitted parameters (console and report).
pub fn describe_second_cause(sc: &SecondCause) -> String {
    format!(
        "second cause: {} ({}) beside {}: fitted together they remove {:.2} noise sigmas RMS \
         more on {} than {} alone and {:.1} % of what it leaves on the held-out data (p {}; \
         tried {}); together: {}",
        sc.candidate,
        sc.kind,
        sc.with,
        sc.removed_sigma,
        sc.signal,
        sc.with,
        100.0 * sc.explained_fraction_of_left,
        if sc.p_value > 0.0 {
            format!("= {:.2e}", sc.p_value)
        } else {
            "< 1e-300".to_string()
        },
        sc.tried.join(", "),
        format_estimates(&sc.parameters)
    ) + &if sc.also_beside.is_empty() {
        String::new()
    } else {
        format!(
            " (fitted beside the top and beside {}, which the held-out data cannot tell from \
             it; the best pair is kept)",
            sc.also_beside.join(", ")
        )
    }
}

/// Fitted parameters as `name=value [low, high] unit`, joined by "; " (the console's form).
pub fn format_estimates(parameters: &BTreeMap<String, Estimate>) -> String {
    let ps: Vec<String> = parameters
        .iter()
        .map(|(k, e)| {
            format!(
                "{k}={:.6} [{:.6}, {:.6}] {}",
                e.value, e.ci_low, e.ci_high, e.unit
            )
        })
        .collect();
    ps.join("; ")
}

/// Each signal's held-out SSR per sample, from the concatenated held-out residuals.
fn left_by_signal(heldout: &[f64], counts: &[usize]) -> Vec<f64> {
    let mut i0 = 0;
    counts
        .iter()
        .map(|&n| {
            let seg = &heldout[i0.min(heldout.len())..(i0 + n).min(heldout.len())];
            i0 += n;
            seg.iter().map(|x| x * x).sum::<f64>() / n.max(1) as f64
        })
        .collect()
}

/// The signal with the most left per held-out sample (`left_by_signal`): index and value.
fn worst_signal(left: &[f64]) -> Option<(usize, f64)> {
    left.iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// Two candidates that a pair can join: no shared parameter, and neither declared the same
/// physics as the other.
fn apart(a: &CandidateSpec, b: &CandidateSpec) -> bool {
    !a.params
        .iter()
        .any(|p| b.params.iter().any(|q| q.name == p.name))
        && !a.same_physics_as.contains(&b.name)
        && !b.same_physics_as.contains(&a.name)
}

/// A warning when the second cause and the top together still leave at least
/// [`SECOND_CAUSE_MIN_LEFT`] noise variances per held-out sample on some signal (`left`, in
/// `signals`' order): a third cause may be missing. The stage stops at two; applying the pair
/// and diagnosing again looks for the next.
fn third_cause_warning(pair: &str, left: &[f64], signals: &[&str]) -> Option<String> {
    let (k, worst) = worst_signal(left)?;
    (worst >= SECOND_CAUSE_MIN_LEFT).then(|| {
        format!(
            "{pair} together still leave {worst:.1} noise variances per held-out sample on {} \
             (a right cause leaves about one): a third cause may be missing, or physics \
             outside the catalogue; apply the pair (--apply, or its parameters with --set) and \
             diagnose again",
            signals.get(k).copied().unwrap_or("?")
        )
    })
}

/// The candidates a pair led by `lead` can take beside it, in ranking order: every fitted one
/// but those named in `skip` and the sensors (a sensor's map is no partner: fitted to what a
/// cause leaves, it takes up whatever of it is affine in one signal), and only those [`apart`]
/// from the lead.
fn pair_partners<'a>(
    fits: &[FitOut],
    cands: &'a [CandidateSpec],
    lead: &CandidateSpec,
    skip: &[&str],
) -> Vec<&'a CandidateSpec> {
    fits.iter()
        .filter(|f| f.ranked.explained_fraction.is_finite())
        .map(|f| f.ranked.candidate.as_str())
        .filter(|n| !skip.contains(n) && !super::sensor::is_sensor(n))
        .filter_map(|n| cands.iter().find(|c| c.name == n))
        .filter(|c| apart(c, lead))
        .collect()
}

/// The verdict of a ranking: the top's kind when it is a significant, material finding.
fn verdict_of(fits: &[FitOut]) -> String {
    match fits.first() {
        Some(f) if f.detail.significant && f.detail.material => f.ranked.kind.clone(),
        _ => "none".to_string(),
    }
}

/// The candidates the held-out data cannot tell from the top (Vuong's statistic below
/// `VUONG_Z`, and findings themselves), each fit's statistic against the top recorded.
fn tied_with_top(fits: &mut [FitOut], verdict: &str) -> Vec<String> {
    let mut tied = Vec::new();
    if let Some((top, rest)) = fits.split_first_mut() {
        top.detail.vuong_z_vs_top = None;
        let ratio =
            top.detail.heldout_samples as f64 / top.detail.heldout_effective_samples.max(1.0);
        for f in rest.iter_mut() {
            let z = vuong_z(&top.heldout, &f.heldout, ratio);
            f.detail.vuong_z_vs_top = Some(z);
            if verdict != "none" && f.detail.significant && f.detail.material && z < VUONG_Z {
                tied.push(f.ranked.candidate.clone());
            }
        }
    }
    tied
}

/// The top candidate and `x` as one candidate: the top's parameters start where its own fit
/// ended, `x`'s at their nominal values. A pair with an effect is searched as an effect (its
/// slices across each parameter's range before the local search, and the profile walks), so
/// the partner's valleys are found as they are for the effect alone.
fn pair_spec(top: &CandidateSpec, fitted: &Ranked, x: &CandidateSpec) -> CandidateSpec {
    let mut params = top.params.clone();
    for p in &mut params {
        if let Some(e) = fitted.parameters.get(&p.name) {
            p.nominal = e.value.clamp(p.lo, p.hi);
        }
    }
    params.extend(x.params.iter().cloned());
    CandidateSpec {
        name: format!("{} + {}", top.name, x.name),
        kind: if top.kind == "effect" || x.kind == "effect" {
            "effect"
        } else {
            "parameter"
        },
        switch: [top.switch.clone(), x.switch.clone()].concat(),
        params,
        same_physics_as: vec![],
        resembles: String::new(),
    }
}

/// `work(runner, i)` for every `i < n` on `threads` workers (0: one per core), each with its
/// own instances; the results in index order. `name(i)` is what the progress shows as done.
fn on_workers<T: Send>(
    model: &Model,
    n: usize,
    threads: usize,
    progress: &Progress,
    name: impl Fn(usize) -> String + Sync,
    work: impl Fn(&mut Runner, usize) -> T + Sync,
) -> Vec<Option<T>> {
    let threads = if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    }
    .min(n)
    .max(1);
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<T>>> = Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|sc| {
        for _ in 0..threads {
            sc.spawn(|| {
                let mut runner = Runner::new(model);
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= n {
                        break;
                    }
                    let r = work(&mut runner, i);
                    results.lock().unwrap()[i] = Some(r);
                    progress.done(&name(i));
                }
            });
        }
    });
    results.into_inner().unwrap()
}

/// Fits every spec on `threads` workers (0: one per core), each with its own instances; the
/// results in the specs' order, each with the simulations it ran.
fn fit_all(
    pb: &Problem,
    model: &Model,
    specs: &[CandidateSpec],
    ctx: &FitContext,
    threads: usize,
    progress: &Progress,
) -> Vec<Result<FitOut, String>> {
    let results = on_workers(
        model,
        specs.len(),
        threads,
        progress,
        |i| specs[i].name.clone(),
        |runner, i| {
            let before = runner.runs;
            fit_candidate(pb, runner, &specs[i], ctx).map(|f| (f, runner.runs - before))
        },
    );
    results
        .into_iter()
        .map(|r| match r {
            Some(Ok((mut f, runs))) => {
                f.detail.simulations = runs;
                Ok(f)
            }
            Some(Err(e)) => Err(e),
            None => Err("not fitted".into()),
        })
        .collect()
}

/// A fitted signal that moves by less than this many of its noise sigmas on every sample does
/// not move: what is left is rounding in the last bits.
const NOT_ACTING_SIGMA: f64 = 1e-6;

/// The probes of whether a candidate acts on the record: switched on as declared, and with
/// every parameter at the low and at the high end of its range.
fn probe_points(c: &CandidateSpec) -> Vec<Vec<f64>> {
    let nominal: Vec<f64> = c.params.iter().map(|p| p.nominal).collect();
    let low: Vec<f64> = c.params.iter().map(|p| p.lo).collect();
    let high: Vec<f64> = c.params.iter().map(|p| p.hi).collect();
    let mut points = vec![low, high];
    if !c.switch.is_empty() {
        points.insert(0, nominal);
    }
    points.retain(|x| x.iter().all(|v| v.is_finite()));
    points
}

/// Whether `c` moves some fitted signal of the record at one of its probes (see
/// [`probe_points`]). Not so: a battery's capacity in a record of a car without one, a grade
/// scale without a grade table, an effect whose signals are not logged and that moves none of
/// the others. Such a candidate cannot be tested: fitted, it returned the null's figures with an
/// interval spanning its whole range, and the null's mismatch fit as its "windows". A probe
/// that fails to run counts as acting (the fit will say why).
fn acts_on_record(
    pb: &Problem,
    runner: &mut Runner,
    c: &CandidateSpec,
    reference: &[Vec<f64>],
) -> bool {
    if super::sensor::is_sensor(&c.name) {
        return true;
    }
    let points = probe_points(c);
    if points.is_empty() {
        return true;
    }
    points.iter().any(|x| {
        let Ok(sim) = runner.run(pb.m, &sets_for(&pb.base, c, x)) else {
            return true;
        };
        pb.sampled(&sim)
            .iter()
            .zip(reference)
            .zip(&pb.signals)
            .any(|((a, b), (_, _, sigma))| {
                a.iter()
                    .zip(b)
                    .any(|(x, y)| match (x.is_nan(), y.is_nan()) {
                        (true, true) => false,
                        (false, false) => (x - y).abs() > NOT_ACTING_SIGMA * sigma,
                        _ => true,
                    })
            })
    })
}

/// Everything diagnose computed.
pub struct DiagnoseOutcome {
    pub diagnosis: Diagnosis,
    pub details: Vec<FitDetail>,
    pub fitted_signals: Vec<(String, f64)>,
    pub warnings: Vec<String>,
    pub baseline: Outcome,
    pub after: Option<Outcome>,
    /// Training mask on the measurement time base.
    pub train: Vec<bool>,
    /// The Huber threshold the fits used [noise sigmas]; None: least squares.
    pub huber_threshold_sigma: Option<f64>,
    /// The samples near a standstill left out of the fits and tests; None: every sample.
    pub stops_left_out: Option<StopsLeftOut>,
}

/// What `--exclude-stops` left out.
#[derive(Clone, Debug, Serialize)]
pub struct StopsLeftOut {
    pub window_s: f64,
    /// The measured column that told the standstills.
    pub speed_signal: String,
    pub samples_left_out: usize,
    pub samples: usize,
}

#[derive(Clone, Debug)]
pub struct DiagnoseOptions {
    /// The lone plant FMU (unless `system` is given).
    pub fmu: PathBuf,
    /// A closed-loop system (`.ssp` or `.ssd`) instead of a lone FMU: variables, sets and
    /// candidates are named `component.variable`.
    pub system: Option<PathBuf>,
    pub measurements: PathBuf,
    pub sets: Vec<(String, String)>,
    pub apply: bool,
    /// Only these candidates (named as in the ranking); empty: all of them. The test counts
    /// only the candidates considered (Bonferroni over them).
    pub candidates: Vec<String>,
    /// Parallel workers (each with its own FMU instance); 0 = available cores.
    pub threads: usize,
    pub alpha: f64,
    /// Fit the other parameter candidates' small mismatches inside every fit (see "Small
    /// mismatches"); false takes them as exact.
    pub mismatches: bool,
    /// Rank each fitted signal's sensor calibration beside the catalogue (see "Sensor
    /// calibration").
    pub sensors: bool,
    /// Go on when a compared column looks logged in another unit or with the other sign
    /// (compare's `unit_slips`); by default that is an error.
    pub ignore_unit_slips: bool,
    /// How the residuals are weighed (see "Loss").
    pub loss: LossChoice,
    /// Which samples near a standstill are left out of the fits and tests (see
    /// [`StopExclusion`] and [`near_standstill`]).
    pub exclude_stops: StopExclusion,
    /// A system's communication step [s]; default: the record's time base
    /// ([`record_step`](super::compare::record_step)). Ignored for a lone FMU, which replays
    /// the record's own times.
    pub step: Option<f64>,
    /// Step a system with the Jacobi master (compare's `jacobi`); ignored for a lone FMU.
    pub jacobi: bool,
    /// Seconds added to the record's times (compare's `time_shift_s`).
    pub time_shift_s: f64,
    /// Progress on stderr: a bar per stage on a terminal, a line per stage in a log.
    pub progress: bool,
}

/// Which samples near a standstill the fits and tests leave out.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum StopExclusion {
    /// [`DEFAULT_EXCLUDE_STOPS_S`] for a lone FMU whose measurements have a speed column;
    /// every sample for a closed-loop system (whose stops are also engine stops and gear
    /// changes, swept too thinly to change its default) and for sets without a speed.
    #[default]
    Auto,
    /// Every sample.
    Off,
    /// The samples within this many seconds of a standstill; an error without a speed column.
    Within(f64),
}

impl std::str::FromStr for StopExclusion {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "auto" => Ok(StopExclusion::Auto),
            "off" | "none" => Ok(StopExclusion::Off),
            t => {
                let w = t.parse::<f64>().map_err(|_| stop_window_error(t))?;
                Ok(StopExclusion::Within(check_stop_window(w)?))
            }
        }
    }
}

impl std::fmt::Display for StopExclusion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopExclusion::Auto => write!(f, "auto"),
            StopExclusion::Off => write!(f, "off"),
            StopExclusion::Within(w) => write!(f, "{w}"),
        }
    }
}

impl StopExclusion {
    /// The window to apply [s] and whether it was asked for explicitly (an explicit window
    /// without a speed column is an error; the automatic one is then skipped).
    pub fn window(self, closed_loop: bool) -> Option<(f64, bool)> {
        match self {
            StopExclusion::Auto if closed_loop => None,
            StopExclusion::Auto => Some((DEFAULT_EXCLUDE_STOPS_S, false)),
            StopExclusion::Off => None,
            StopExclusion::Within(w) => Some((w, true)),
        }
    }
}

/// The window [`StopExclusion::Auto`] leaves out around each standstill of a lone plant [s]:
/// over the VehicleBody sweep (seeds 1005-1009, every effect) it lifted the interval coverage
/// from 48/55 to 55/55 with every other criterion unchanged.
pub const DEFAULT_EXCLUDE_STOPS_S: f64 = 1.0;

/// [`StopExclusion::Auto`] keeps every sample of a record that stands (or is about to) for
/// more than this share of its samples: too little would be left to fit.
pub const AUTO_EXCLUDE_STOPS_MAX_SHARE: f64 = 0.6;

/// Below this measured speed the vehicle counts as standing [m/s].
pub const STOP_SPEED_M_S: f64 = 0.3;

/// The longest window [`StopExclusion::Within`] accepts [s].
pub const MAX_EXCLUDE_STOPS_S: f64 = 10.0;

fn stop_window_error(given: impl std::fmt::Display) -> String {
    format!("--exclude-stops {given}: expected auto, off or seconds in [0, {MAX_EXCLUDE_STOPS_S}]")
}

/// `w` if it is a window [`StopExclusion::Within`] accepts.
fn check_stop_window(w: f64) -> Result<f64, String> {
    if w.is_finite() && (0.0..=MAX_EXCLUDE_STOPS_S).contains(&w) {
        Ok(w)
    } else {
        Err(stop_window_error(w))
    }
}

/// Per sample: within `window_s` of a sample whose `speed` is below [`STOP_SPEED_M_S`] in
/// magnitude (NaN speeds are gaps, not stops). Linear in the samples.
///
/// Why a user may want these samples out: at a stop the speed clamps at zero, and the instant
/// a vehicle comes to rest moves with every resistive parameter. For a lone plant fitted
/// with the small mismatches the sum of squares then has several local minima tens of noise
/// variances apart along the near-collinear constant forces (a constant driveline loss, the
/// rolling coefficient and the mass), and where the search ends depends on the base it
/// linearises about; the constant came out short of the truth, its interval missing it.
/// Without the samples near the stops the same fits land on the truth, with wider intervals.
pub fn near_standstill(time: &[f64], speed: &[f64], window_s: f64) -> Vec<bool> {
    let n = time.len().min(speed.len());
    let stopped = |i: usize| speed[i].abs() < STOP_SPEED_M_S;
    let mut near = vec![false; time.len()];
    let mut last = f64::NEG_INFINITY;
    for i in 0..n {
        if stopped(i) {
            last = time[i];
        }
        near[i] = time[i] - last <= window_s;
    }
    let mut next = f64::INFINITY;
    for i in (0..n).rev() {
        if stopped(i) {
            next = time[i];
        }
        near[i] |= next - time[i] <= window_s;
    }
    near
}

/// The loss of every fit and test (see the module documentation, "Loss").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum LossChoice {
    /// Huber for a closed-loop system, squares for a lone FMU.
    #[default]
    Auto,
    Squares,
    Huber,
}

impl LossChoice {
    /// The Huber threshold in noise sigmas, or None for plain squares.
    pub fn huber_threshold(self, closed_loop: bool) -> Option<f64> {
        match self {
            LossChoice::Squares => None,
            LossChoice::Huber => Some(HUBER_THRESHOLD_SIGMA),
            LossChoice::Auto => closed_loop.then_some(HUBER_THRESHOLD_SIGMA),
        }
    }
}

/// Where the Huber loss turns from squares to linear [noise sigmas]: 3 sigma, so that white
/// noise alone (0.3 % of its samples beyond) is judged as by least squares.
pub const HUBER_THRESHOLD_SIGMA: f64 = 3.0;

impl Default for DiagnoseOptions {
    fn default() -> Self {
        DiagnoseOptions {
            fmu: PathBuf::new(),
            system: None,
            measurements: PathBuf::new(),
            sets: vec![],
            apply: false,
            candidates: vec![],
            threads: 0,
            alpha: ALPHA,
            mismatches: true,
            sensors: true,
            ignore_unit_slips: false,
            loss: LossChoice::Auto,
            exclude_stops: StopExclusion::Auto,
            step: None,
            jacobi: false,
            time_shift_s: 0.0,
            progress: false,
        }
    }
}

/// What a worker simulates: a lone FMU (unpacked folder) or a system (its path and the
/// variables to record).
enum Model<'a> {
    Fmu(&'a Path),
    /// The system, the variables to record, the communication step and whether Jacobi.
    System(&'a Path, &'a [String], Option<f64>, bool),
}

/// One FMU instance (or one loaded system) re-run many times (fmi2Reset between runs; reloaded
/// after a failure).
struct Runner<'a> {
    model: &'a Model<'a>,
    fmu: Option<Fmu>,
    system: Option<System>,
    runs: usize,
    /// The model sets and traces of the last run a sensor map was applied to.
    last: Option<(Vec<(String, String)>, SimTraces)>,
}

impl<'a> Runner<'a> {
    fn new(model: &'a Model<'a>) -> Self {
        Runner {
            model,
            fmu: None,
            system: None,
            runs: 0,
            last: None,
        }
    }
    fn run(&mut self, m: &Measurements, sets: &[(String, String)]) -> Result<SimTraces, String> {
        let (model_sets, maps) = super::sensor::split_sets(sets)?;
        if maps.is_empty() {
            return self.simulate(m, sets);
        }
        // A sensor map acts after the run: the fit of a calibration moves only the map, so
        // the model's run is kept for the next evaluation with the same model sets.
        let mut sim = match self.last.take() {
            Some((s, sim)) if s == model_sets => sim,
            _ => self.simulate(m, &model_sets)?,
        };
        self.last = Some((model_sets, sim.clone()));
        super::sensor::apply(&mut sim, &maps)?;
        Ok(sim)
    }
    fn simulate(
        &mut self,
        m: &Measurements,
        sets: &[(String, String)],
    ) -> Result<SimTraces, String> {
        self.runs += 1;
        match self.model {
            Model::Fmu(dir) => {
                if self.fmu.is_none() {
                    self.fmu = Some(Fmu::load(dir, "diagnose", false)?);
                }
                let fmu = self.fmu.as_mut().unwrap();
                let r = simulate_fmu(fmu, m, sets, None, false);
                if r.is_err() || fmu.reset().is_err() {
                    self.fmu = None;
                }
                r
            }
            Model::System(path, record, step, jacobi) => {
                let opts = system_options(m, sets, record.to_vec(), *step, *jacobi);
                if self.system.is_none() {
                    self.system = Some(System::load(path, &opts)?);
                }
                let r = run_system(self.system.as_mut().unwrap(), &opts);
                if r.is_err() {
                    self.system = None;
                }
                r
            }
        }
    }
}

/// The sets that configure component `comp` of a system, as `variable=value` texts: the
/// system-level and component-level parameter sets, then `sets` (`comp.variable`).
pub(crate) fn component_sets(
    decl: &crate::runner::ssd::SystemDecl,
    comp: &str,
    sets: &[(String, String)],
) -> Vec<(String, String)> {
    use crate::runner::ssd::Value;
    let text = |v: &Value| match v {
        Value::Real(x) => format!("{x}"),
        Value::Integer(x) => format!("{x}"),
        Value::Boolean(b) => format!("{b}"),
        Value::String(t) => t.clone(),
    };
    let prefix = format!("{comp}.");
    let mut out: Vec<(String, String)> = decl
        .parameters
        .iter()
        .filter_map(|p| Some((p.name.strip_prefix(&prefix)?.to_string(), text(&p.value))))
        .collect();
    if let Some(c) = decl.components.iter().find(|c| c.name == comp) {
        out.extend(
            c.parameters
                .iter()
                .map(|p| (p.name.clone(), text(&p.value))),
        );
    }
    out.extend(
        sets.iter()
            .filter_map(|(k, v)| Some((k.strip_prefix(&prefix)?.to_string(), v.clone()))),
    );
    out
}

/// Candidates and nuisance parameters of a system: those of every component that declares an
/// effect catalogue (the physical models; the controllers' parameters are software, known
/// exactly), named `component.name`.
fn system_candidates(
    decl: &crate::runner::ssd::SystemDecl,
    mds: &[(String, ModelDescription)],
    sets: &[(String, String)],
) -> (Vec<CandidateSpec>, Vec<FitParam>) {
    let (mut cands, mut nuisance) = (Vec::new(), Vec::new());
    for (comp, md) in mds.iter().filter(|(_, md)| !md.effects.is_empty()) {
        let cs = component_sets(decl, comp, sets);
        let q = |n: &str| format!("{comp}.{n}");
        let fp = |p: FitParam| FitParam {
            name: q(&p.name),
            ..p
        };
        for c in candidates(md, &cs) {
            cands.push(CandidateSpec {
                name: q(&c.name),
                kind: c.kind,
                switch: c.switch.iter().map(|(k, v)| (q(k), v.clone())).collect(),
                params: c.params.into_iter().map(fp).collect(),
                same_physics_as: c.same_physics_as.iter().map(|n| q(n)).collect(),
                resembles: c.resembles,
            });
        }
        nuisance.extend(parameter_candidates(md, &cs).into_iter().map(fp));
    }
    (cands, nuisance)
}

/// The small mismatches every model has, fitted inside every candidate's fit (and the null's):
/// the parameter candidates, each held within +-[`PARAMETER_TOLERANCE`] of its nominal value,
/// entering linearly through their sensitivities at the nominal model.
struct Nuisance {
    params: Vec<FitParam>,
    /// d(normalised residual)/d(relative change), per parameter, per signal, per sample (0
    /// where not finite).
    sens: Vec<Vec<Vec<f64>>>,
}

/// Standard deviation of a relative mismatch uniform in +-[`PARAMETER_TOLERANCE`].
fn prior_sigma() -> f64 {
    PARAMETER_TOLERANCE / 3f64.sqrt()
}

/// What every fit shares: the mismatches, where they start, the nominal run.
#[derive(Clone, Copy)]
struct FitContext<'a> {
    nuisance: &'a Nuisance,
    start: &'a Start,
    r0: &'a [Vec<f64>],
    mask: &'a [Vec<bool>],
    sim0: &'a SimTraces,
    /// The null's residual (None while the null itself is fitted): what a candidate removes
    /// inside its acting windows is measured beyond it.
    null_residual: Option<&'a [Vec<f64>]>,
}

/// Where the lag and mismatch coordinates of a fit start: the null's optimum (so that a
/// candidate that nests the null starts no worse than it), or the nominal lags and no
/// mismatch for the null itself.
struct Start {
    /// Per fitted signal [s].
    lags: Vec<f64>,
    /// Per nuisance parameter (index into `Nuisance::params`).
    mismatches: Vec<f64>,
}

impl Start {
    /// The nominal model's lags, no mismatch: where the null's fit starts.
    fn nominal(lags: &[f64], mismatches: usize) -> Start {
        Start {
            lags: lags.to_vec(),
            mismatches: vec![0.0; mismatches],
        }
    }
}

/// Per-signal residuals `r` shifted by the linear effect of relative mismatches `eta` with
/// sensitivities `sens` (per mismatch, per signal, per sample).
/// The sensitivity of the normalised residuals `here` (at the sets `sets`, where `p` is off
/// its nominal value by the relative mismatch `center`) to a relative mismatch of `p`: secants over +-[`MISMATCH_SECANT`] combined by minmod per sample
/// (the smaller when both agree in sign, else zero). An event that one of them moves across
/// a sample (a stop a step earlier: a jump of the acceleration) gives a huge one-sided secant
/// that is no sensitivity; minmod keeps the smooth part only. Two simulations.
fn mismatch_sensitivity(
    pb: &Problem,
    runner: &mut Runner,
    sets: &[(String, String)],
    p: &FitParam,
    center: f64,
    lags: &[f64],
    here: &[Vec<f64>],
) -> Result<Vec<Vec<f64>>, String> {
    let mut secant = |sign: f64| -> Result<Vec<Vec<f64>>, String> {
        let mut s = sets.to_vec();
        let x = secant_point(p, center, sign)?;
        s.push((p.name.clone(), format!("{x}")));
        let sim = runner
            .run(pb.m, &s)
            .map_err(|e| format!("the model fails at {} = {x}: {e}", p.name))?;
        Ok(pb
            .residuals(&sim, lags)
            .iter()
            .zip(here)
            .map(|(a, b)| {
                a.iter()
                    .zip(b)
                    .map(|(x, y)| finite_or_zero(sign * (x - y) / MISMATCH_SECANT))
                    .collect()
            })
            .collect())
    };
    // Next to a bound (an efficiency of 0.98 mismatched by +2 %) only the inner secant exists.
    let (up, down) = match (secant(1.0), secant(-1.0)) {
        (Ok(u), Ok(d)) => (u, d),
        (Ok(u), Err(_)) => (u.clone(), u),
        (Err(_), Ok(d)) => (d.clone(), d),
        (Err(e), Err(_)) => return Err(e),
    };
    Ok(up
        .iter()
        .zip(&down)
        .map(|(u, d)| u.iter().zip(d).map(|(&a, &b)| minmod(a, b)).collect())
        .collect())
}

/// The value of `p` at relative mismatch `center` plus `sign` secant steps, if it lies within
/// the parameter's range (an FMU refuses a value beyond it).
fn secant_point(p: &FitParam, center: f64, sign: f64) -> Result<f64, String> {
    let x = p.nominal * (1.0 + center + sign * MISMATCH_SECANT);
    if (p.lo..=p.hi).contains(&x) {
        Ok(x)
    } else {
        Err(format!("{} = {x} is outside [{}, {}]", p.name, p.lo, p.hi))
    }
}

/// Gauss-Newton passes over the mismatches at most: after the first optimum each pass
/// re-centres the simulation on the mismatches found and takes their sensitivities there.
pub const MAX_MISMATCH_PASSES: usize = 5;
/// From the third pass on, the passes stop once the re-centred run's SSR and the linearised
/// one differ by at most this (noise variances: half a white-noise sample).
pub const RECENTRE_TOLERANCE: f64 = 0.5;

/// The first step of the line searches that refit an effect's other parameters along a
/// profile (in the fit's coordinates: a fraction of each parameter's nominal value).
pub const COMPANION_STEP: f64 = 0.05;

/// Points of the slice scan over a candidate parameter's range (see the intervals in
/// `fit_candidate`).
pub const SCAN_POINTS: usize = 32;
/// Restarts of a candidate's local search from a lower valley of the slices through its optimum.
pub const MAX_VALLEY_HOPS: usize = 2;
/// The least SSR drop (in noise-variance units: one white-noise sample's worth) that makes a
/// valley of the slices worth a restart; smaller differences are the local search's tolerance.
pub const VALLEY_HOP_MIN_DROP: f64 = 1.0;

/// `n` points across `[lo, hi]`: geometric when the range is positive and spans more than a
/// decade, else even; none for an unbounded range.
fn scan_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite() && hi > lo) || n < 2 {
        return vec![];
    }
    (0..n)
        .map(|k| {
            let f = k as f64 / (n - 1) as f64;
            if lo > 0.0 && hi / lo > 10.0 {
                lo * (hi / lo).powf(f)
            } else {
                lo + f * (hi - lo)
            }
        })
        .collect()
}

/// Valleys of a slice scan refined by [`scan_valleys`].
const VALLEYS_REFINED: usize = 3;

/// `f` on every point of `grid` (ascending), and its lowest valleys refined: between the
/// neighbours of a grid point lower than both, a golden-section search (in log coordinates when
/// the grid is positive) adds its minimum. A valley narrower than the grid spacing (a mode
/// near the sampling rate) is found when it dips at a grid point's side. Returns all points
/// evaluated as (x, f(x)).
fn scan_valleys(grid: &[f64], mut f: impl FnMut(f64) -> f64) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = grid.iter().map(|&x| (x, f(x))).collect();
    let positive = grid.first().is_some_and(|&x| x > 0.0);
    let (to, from) = (
        |x: f64, p: bool| if p { x.ln() } else { x },
        |u: f64, p: bool| if p { u.exp() } else { u },
    );
    // The lowest few valleys only: a parameter that barely acts leaves a wiggly plateau.
    let mut valleys: Vec<usize> = (1..grid.len().saturating_sub(1))
        .filter(|&k| {
            let (l, m, r) = (pts[k - 1].1, pts[k].1, pts[k + 1].1);
            m.is_finite() && m <= l && m <= r && m < l.max(r)
        })
        .collect();
    valleys.sort_by(|&a, &b| pts[a].1.total_cmp(&pts[b].1));
    valleys.truncate(VALLEYS_REFINED);
    for k in valleys {
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut a, mut b) = (to(grid[k - 1], positive), to(grid[k + 1], positive));
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        let (mut fc, mut fd) = (f(from(c, positive)), f(from(d, positive)));
        for _ in 0..8 {
            if fc < fd {
                (b, d, fd) = (d, c, fc);
                c = b - g * (b - a);
                fc = f(from(c, positive));
            } else {
                (a, c, fc) = (c, d, fd);
                d = a + g * (b - a);
                fd = f(from(d, positive));
            }
        }
        let (u, fu) = if fc < fd { (c, fc) } else { (d, fd) };
        pts.push((from(u, positive), fu));
    }
    pts
}

/// The caveat on a closed loop's fitted values (see the call).
pub fn closed_loop_interval_warning(candidate: &str) -> String {
    format!(
        "{candidate} was fitted in a closed loop: the controllers' gear shifts and engine \
         starts move with every parameter, so the loss is faceted and the search can stop \
         short of its optimum by more than the intervals, which measure the noise, allow (in \
         this project's checks the interval missed the truth by 1-3 % in five of eight \
         closed-loop engine-lag sets, and by 1.1 % (a mass) and 4.6 % (an engine lag) in two \
         records that fmpy.ssp made). The ranking and the verdict stand; where the values \
         matter, log the \
         plant's commands and diagnose the plant alone (--replay), whose loss is smooth"
    )
}

/// The warning for a parameter candidate fitted at an end of its range that
/// [`PARAMETER_RANGE_FACTOR`] set (not at a declared physical limit).
fn range_end_warning(c: &CandidateSpec, r: &Ranked) -> Option<String> {
    let p = c.params.first().filter(|_| c.kind == "parameter")?;
    let e = r.parameters.get(&p.name)?;
    let at = |b: f64| (e.value - b).abs() <= 1e-6 * b.abs();
    let (end, factor) = if at(p.hi) && p.hi == PARAMETER_RANGE_FACTOR * p.nominal {
        (p.hi, format!("{PARAMETER_RANGE_FACTOR} times"))
    } else if at(p.lo) && p.lo == p.nominal / PARAMETER_RANGE_FACTOR {
        (p.lo, format!("1/{PARAMETER_RANGE_FACTOR} of"))
    } else {
        return None;
    };
    let unit = p.unit.as_deref().unwrap_or("");
    Some(format!(
        "{} was fitted at the end of its candidate range, {end:.6} {unit} ({factor} its value \
         as configured, {:.6} {unit}): the data want a value beyond it, so its fit and \
         ranking understate it. If the model's value can be that far off, diagnose again with \
         --set {}={end:.6} (the range is centred on the value as configured); otherwise \
         something else is missing",
        p.name, p.nominal, p.name
    ))
}

/// The warning for a sensor map fitted at an end of its range (a gain off by the factor
/// [`SENSOR_GAIN_RANGE`], an offset of half the signal's largest reading): no sensor is that far
/// out of calibration and still logs a plausible trace, so the map is standing in for an error
/// of the model or of the signal's scaling (a wrong unit), and its fit understates it.
fn sensor_range_end_warning(c: &CandidateSpec, r: &Ranked) -> Option<String> {
    if !super::sensor::is_sensor(&c.name) {
        return None;
    }
    let at_end: Vec<String> = c
        .params
        .iter()
        .filter_map(|p| {
            let e = r.parameters.get(&p.name)?;
            let tol = 1e-6 * p.lo.abs().max(p.hi.abs());
            let end = [p.lo, p.hi]
                .into_iter()
                .find(|b| (e.value - b).abs() <= tol)?;
            let unit = p.unit.as_deref().unwrap_or("");
            Some(
                format!("{} = {end:.6} {unit}", p.name)
                    .trim_end()
                    .to_string(),
            )
        })
        .collect();
    if at_end.is_empty() {
        return None;
    }
    Some(format!(
        "{} was fitted at the end of its range ({}): a sensor that far out of calibration is \
         implausible, so look for a wrong unit or scaling of the logged signal, or an error of \
         the model that this map only stands in for",
        c.name,
        at_end.join(", ")
    ))
}

/// The warning for a top sensor whose gain is on a ridge of the model's parameters.
fn gain_ridge_warning(candidate: &str, r: &GainRidge) -> String {
    let mut along: Vec<(&String, &f64)> = r
        .along
        .iter()
        .filter(|(n, x)| **n != r.held && x.abs() >= 0.1)
        .collect();
    along.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    let with = if along.is_empty() {
        String::new()
    } else {
        format!(
            " (with {} moving along)",
            along
                .iter()
                .map(|(n, _)| n.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    format!(
        "the gain of {candidate} cannot be told from the model's {}{with}: the record sees \
         only their combination, so the fit holds {} at its nominal value and widens the \
         gain's interval by the +-{:.4} that its +-{:.0} % tolerance stands in for; a \
         measurement of {} (or an independent reference of the signal) tells them apart",
        r.held,
        r.held,
        r.gain_reach,
        100.0 * PARAMETER_TOLERANCE,
        r.held
    )
}

/// A sensor lag of the top fit at its bound: no logger's filter is that slow, so the lag is
/// absorbing an error of the model (a wrong candidate's lone fit shifts the traces in time
/// to follow a missing force), and the fit and its verdict rest on that.
fn lag_bound_warning(candidate: &str, lags: &BTreeMap<String, f64>) -> Option<String> {
    let at_bound: Vec<&str> = lags
        .iter()
        .filter(|(_, &tau)| tau >= 0.99 * MAX_SENSOR_LAG_S)
        .map(|(s, _)| s.as_str())
        .collect();
    if at_bound.is_empty() {
        return None;
    }
    Some(format!(
        "the fit of {candidate} puts the sensor lag of {} at its bound of {MAX_SENSOR_LAG_S} s: \
         a lag that long is more likely the model's error, shifted in time to follow the \
         record, than a sensor's, so the fit rests on it; check the logger's filtering, or \
         look for a cause that the ranking's top leaves out (the second cause, the runners-up)",
        at_bound.join(", ")
    ))
}

/// The smaller of two slopes when they agree in sign, else zero.
fn minmod(a: f64, b: f64) -> f64 {
    if a * b <= 0.0 {
        0.0
    } else if a.abs() < b.abs() {
        a
    } else {
        b
    }
}

fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// Largest relative difference of two parameters' mismatch sensitivities for them to count as
/// aliases: a drag coefficient and a frontal area enter only as their product, and their secants
/// agree to rounding (about 1e-12); two parameters that merely look alike on one record differ
/// in the third digit.
pub const ALIAS_TOLERANCE: f64 = 1e-6;

/// Pairs of parameters whose small mismatches move every compared sample alike (`sens`: per
/// parameter, per signal, per sample). The record constrains only a combination of such a
/// pair, so no data of this kind can rank one above the other. A parameter that moves nothing
/// is nobody's alias.
fn aliased_pairs(params: &[FitParam], sens: &[Vec<Vec<f64>>]) -> Vec<(String, String)> {
    fn samples(s: &[Vec<f64>]) -> impl Iterator<Item = f64> + '_ {
        s.iter().flatten().copied()
    }
    let norms: Vec<f64> = sens
        .iter()
        .map(|s| samples(s).map(|x| x * x).sum::<f64>().sqrt())
        .collect();
    let n = sens.len().min(params.len());
    let mut out = Vec::new();
    for i in 0..n {
        for j in i + 1..n {
            let same_shape = sens[i].len() == sens[j].len()
                && sens[i]
                    .iter()
                    .zip(&sens[j])
                    .all(|(a, b)| a.len() == b.len());
            if !same_shape || norms[i] == 0.0 || norms[j] == 0.0 {
                continue;
            }
            let diff: f64 = samples(&sens[i])
                .zip(samples(&sens[j]))
                .map(|(x, y)| (x - y) * (x - y))
                .sum();
            if diff.sqrt() <= ALIAS_TOLERANCE * norms[i].max(norms[j]) {
                out.push((params[i].name.clone(), params[j].name.clone()));
            }
        }
    }
    out
}

/// The parameters aliased with `name` (see [`aliased_pairs`]).
fn aliases_of<'a>(pairs: &'a [(String, String)], name: &'a str) -> impl Iterator<Item = &'a str> {
    pairs.iter().filter_map(move |(a, b)| {
        if a == name {
            Some(b.as_str())
        } else if b == name {
            Some(a.as_str())
        } else {
            None
        }
    })
}

fn shift_by_mismatches(r: &mut [Vec<f64>], sens: &[Vec<Vec<f64>>], eta: &[f64]) {
    for (sj, &e) in sens.iter().zip(eta) {
        if e == 0.0 {
            continue;
        }
        for (rk, sk) in r.iter_mut().zip(sj) {
            for (x, d) in rk.iter_mut().zip(sk) {
                *x += e * d;
            }
        }
    }
}

/// The fitting problem: measured signals, their noise, the split.
struct Problem<'a> {
    m: &'a Measurements,
    /// (name, measured, sigma).
    signals: Vec<(String, Vec<f64>, f64)>,
    train: Vec<bool>,
    base: Vec<(String, String)>,
    /// Sensor lags of the nominal model's fit [s], one per signal: the start of every fit.
    lag0: Vec<f64>,
    /// Huber threshold [noise sigmas]; None: least squares.
    huber: Option<f64>,
}

impl Problem<'_> {
    /// Normalised residuals per signal (NaN at gaps or where the simulation has no value), the
    /// simulated signal seen through first-order sensor lags `lags` [s].
    fn residuals(&self, sim: &SimTraces, lags: &[f64]) -> Vec<Vec<f64>> {
        self.residuals_of(&self.sampled(sim), lags)
    }
    /// The simulated signals on the measurement time base (NaN where there is none).
    fn sampled(&self, sim: &SimTraces) -> Vec<Vec<f64>> {
        self.signals
            .iter()
            .map(|(n, meas, _)| {
                sim.at_times(n, &self.m.time)
                    .unwrap_or_else(|| vec![f64::NAN; meas.len()])
            })
            .collect()
    }
    /// A normalised residual as every fit and test weighs it: itself within the Huber
    /// threshold c, beyond it `sign(x) sqrt(2 c |x| - c^2)`, whose square is Huber's loss
    /// (so the sum of squares of these is the Huber objective, and Levenberg-Marquardt, the
    /// covariance and the F test work on them unchanged).
    fn robust(&self, x: f64) -> f64 {
        match self.huber {
            Some(c) if x.abs() > c => x.signum() * (2.0 * c * x.abs() - c * c).sqrt(),
            _ => x,
        }
    }
    /// The square root of the iteratively-reweighted-least-squares weight of a residual
    /// under the Huber loss, `sqrt(min(1, c / |x|))` (1 for least squares).
    fn row_weight(&self, x: f64) -> f64 {
        match self.huber {
            Some(c) if x.abs() > c => (c / x.abs()).sqrt(),
            _ => 1.0,
        }
    }
    /// [`Self::residuals`] of signals already on the measurement time base.
    fn residuals_of(&self, sampled: &[Vec<f64>], lags: &[f64]) -> Vec<Vec<f64>> {
        self.signals
            .iter()
            .zip(sampled)
            .enumerate()
            .map(|(k, ((_, meas, sigma), s))| {
                let s = sensor_lag(&self.m.time, s, lags.get(k).copied().unwrap_or(0.0));
                s.iter().zip(meas).map(|(a, b)| (a - b) / sigma).collect()
            })
            .collect()
    }
    /// The lag of signal `k` that minimises its training SSR against `sim` (golden section).
    /// `s`: the simulated signal on the measurement time base; `shift`: what the fitted
    /// mismatches add to its normalised residual (empty: nothing).
    fn fit_lag(&self, s: &[f64], k: usize, shift: &[f64]) -> f64 {
        let (_, meas, sigma) = &self.signals[k];
        let cost = |tau: f64| -> f64 {
            sensor_lag(&self.m.time, s, tau)
                .iter()
                .zip(meas)
                .enumerate()
                .filter(|(i, (a, b))| self.train[*i] && a.is_finite() && b.is_finite())
                .map(|(i, (a, b))| {
                    self.robust((a - b) / sigma + shift.get(i).copied().unwrap_or(0.0))
                        .powi(2)
                })
                .sum()
        };
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut a, mut b) = (0.0, MAX_SENSOR_LAG_S);
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        let (mut fc, mut fd) = (cost(c), cost(d));
        for _ in 0..30 {
            if fc < fd {
                (b, d, fd) = (d, c, fc);
                c = b - g * (b - a);
                fc = cost(c);
            } else {
                (a, c, fc) = (c, d, fd);
                d = a + g * (b - a);
                fd = cost(d);
            }
        }
        let best = 0.5 * (a + b);
        if cost(0.0) <= cost(best) {
            0.0
        } else {
            best
        }
    }
    /// Flattened finite training residuals as the fit weighs them ([`Self::robust`]; fixed
    /// index set from the nominal run: a sample that becomes non-finite counts as a large
    /// residual).
    fn train_vector(&self, r: &[Vec<f64>], mask: &[Vec<bool>]) -> DVector<f64> {
        DVector::from_vec(self.values(r, mask, true, |x| self.robust(x)))
    }
    /// [`Self::train_vector`] without the loss's weighing (for sensitivities).
    fn train_raw(&self, r: &[Vec<f64>], mask: &[Vec<bool>]) -> Vec<f64> {
        self.values(r, mask, true, |x| x)
    }
    /// The weighed held-out residuals, signal by signal (as [`Self::ssr`] sums them).
    fn heldout_values(&self, r: &[Vec<f64>], mask: &[Vec<bool>]) -> Vec<f64> {
        self.values(r, mask, false, |x| self.robust(x))
    }
    /// The training (`train`) or held-out samples of `r` inside `mask`, through `f`.
    fn values(
        &self,
        r: &[Vec<f64>],
        mask: &[Vec<bool>],
        train: bool,
        f: impl Fn(f64) -> f64,
    ) -> Vec<f64> {
        let mut v = Vec::new();
        for (rs, ms) in r.iter().zip(mask) {
            for (i, x) in rs.iter().enumerate() {
                if ms[i] && self.train[i] == train {
                    v.push(if x.is_finite() { f(*x) } else { 1e3 });
                }
            }
        }
        v
    }
    fn ssr(&self, r: &[Vec<f64>], mask: &[Vec<bool>], train: bool) -> (f64, usize) {
        self.ssr_by_signal(r, mask, train)
            .into_iter()
            .fold((0.0, 0), |(s, n), (a, m)| (s + a, n + m))
    }
    /// [`Problem::ssr`] of each signal apart, in the signals' order.
    fn ssr_by_signal(&self, r: &[Vec<f64>], mask: &[Vec<bool>], train: bool) -> Vec<(f64, usize)> {
        r.iter()
            .zip(mask)
            .map(|(rs, ms)| {
                let mut s = 0.0;
                let mut n = 0;
                for (i, x) in rs.iter().enumerate() {
                    if ms[i] && self.train[i] == train {
                        s += if x.is_finite() {
                            let y = self.robust(*x);
                            y * y
                        } else {
                            1e6
                        };
                        n += 1;
                    }
                }
                (s, n)
            })
            .collect()
    }
    /// [`Problem::ssr`] over the training and the held-out samples together.
    fn ssr_every(&self, r: &[Vec<f64>], mask: &[Vec<bool>]) -> (f64, usize) {
        let (a, n) = self.ssr(r, mask, true);
        let (b, m) = self.ssr(r, mask, false);
        (a + b, n + m)
    }
    /// Mean effective sample size over the signals of the part (train or held out).
    fn n_eff(&self, r: &[Vec<f64>], mask: &[Vec<bool>], train: bool) -> f64 {
        let mut total = 0.0;
        for (rs, ms) in r.iter().zip(mask) {
            let part: Vec<f64> = rs
                .iter()
                .enumerate()
                .filter(|(i, _)| ms[*i] && self.train[*i] == train)
                .map(|(_, x)| self.robust(*x))
                .collect();
            total += effective_samples(part.len(), lag1_autocorrelation(&part));
        }
        total / r.len().max(1) as f64
    }
}

fn sets_for(base: &[(String, String)], c: &CandidateSpec, x: &[f64]) -> Vec<(String, String)> {
    let mut s = base.to_vec();
    s.extend(c.switch.iter().cloned());
    for (p, v) in c.params.iter().zip(x) {
        s.push((p.name.clone(), format!("{v}")));
    }
    s
}

/// Training residual vector, per-signal residuals and the traces of one evaluation.
type Eval = Option<(DVector<f64>, Vec<Vec<f64>>, Rc<SimTraces>)>;
/// A point of a fit (its coordinates) with its evaluation.
type Point = Option<(Vec<f64>, DVector<f64>, Vec<Vec<f64>>, Rc<SimTraces>)>;

/// Where a local search stands: the point, its evaluation and the damping.
#[derive(Clone)]
struct Search {
    th: Vec<f64>,
    rv: DVector<f64>,
    rfull: Vec<Vec<f64>>,
    sim: Rc<SimTraces>,
    ssr: f64,
    lambda: f64,
}

/// The damping a local search starts with.
const INITIAL_DAMPING: f64 = 1e-2;

struct FitOut {
    ranked: Ranked,
    detail: FitDetail,
    sets: Vec<(String, String)>,
    /// The weighed, normalised held-out residuals in a fixed order (for the comparison with
    /// the top candidate).
    heldout: Vec<f64>,
    /// The residual over every sample, kept for the null only (see `FitContext::null_residual`).
    residual: Option<Vec<Vec<f64>>>,
}

/// When the top of the ranking (`ranked`: candidate and kind, best first) is a parameter that
/// an effect further down declares as the same physics (`same_physics_as`: the model uses only
/// the sum of the two, e.g. an extra wheel inertia and the wheels' inertia), and the data
/// cannot tell that effect's fit from the top's (`tied(i)`: within [`VUONG_Z`], and a finding
/// whenever the parameter is one), the index of the effect to put first. The catalogue names
/// the physics the model lacks; a parameter fitted off its tolerance in the direction the
/// effect adds is that physics. A parameter fitted the other way (below the nominal wheel
/// inertia, which no extra inertia reaches) leaves the effect's fit behind and keeps its place.
fn same_physics_first<'a>(
    ranked: &[(&str, &str)],
    same_physics_as: impl Fn(&str) -> &'a [String],
    tied: impl Fn(usize) -> bool,
) -> Option<usize> {
    let (top, kind) = *ranked.first()?;
    if kind != "parameter" {
        return None;
    }
    ranked
        .iter()
        .enumerate()
        .skip(1)
        .find_map(|(i, (name, kind))| {
            (*kind == "effect" && same_physics_as(name).iter().any(|p| p == top) && tied(i))
                .then_some(i)
        })
}

/// Standard errors (Vuong's statistic) by which a candidate's held-out SSR must exceed the
/// top's for the data to tell them apart (two-sided 5 %).
pub const VUONG_Z: f64 = 1.96;

/// Vuong's statistic for non-nested models on paired samples: the sum of `b^2 - a^2` over its
/// standard error, the per-sample variance scaled by `n / n_eff` for correlated residuals.
/// Positive: `b` fits worse. Identical residuals give 0.
fn vuong_z(a: &[f64], b: &[f64], n_over_neff: f64) -> f64 {
    let n = a.len().min(b.len());
    if n < 2 {
        return 0.0;
    }
    let l: Vec<f64> = a.iter().zip(b).map(|(x, y)| y * y - x * x).collect();
    let sum: f64 = l.iter().sum();
    let mean = sum / n as f64;
    let var = l.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
    let se = (n as f64 * var * n_over_neff.max(1.0)).sqrt();
    if se > 0.0 {
        sum / se
    } else if sum > 0.0 {
        f64::INFINITY
    } else {
        0.0
    }
}

/// Fit one candidate and judge it on the held-out samples.
fn fit_candidate(
    pb: &Problem,
    runner: &mut Runner,
    c: &CandidateSpec,
    ctx: &FitContext,
) -> Result<FitOut, String> {
    let FitContext {
        nuisance,
        start,
        r0,
        mask,
        sim0,
        null_residual,
    } = *ctx;
    let np = c.params.len();
    let scale: Vec<f64> = c
        .params
        .iter()
        .map(|p| {
            if p.nominal.abs() > 0.0 {
                p.nominal.abs()
            } else if (p.hi - p.lo).is_finite() {
                0.1 * (p.hi - p.lo)
            } else {
                1.0
            }
        })
        .collect();
    let to_x = |th: &[f64]| -> Vec<f64> {
        c.params
            .iter()
            .zip(th)
            .zip(&scale)
            .map(|((p, t), s)| (p.nominal + t * s).clamp(p.lo, p.hi))
            .collect()
    };
    let lo: Vec<f64> = c
        .params
        .iter()
        .zip(&scale)
        .map(|(p, s)| (p.lo - p.nominal) / s)
        .collect();
    let hi: Vec<f64> = c
        .params
        .iter()
        .zip(&scale)
        .map(|(p, s)| (p.hi - p.nominal) / s)
        .collect();
    // The fit's coordinates: the candidate's parameters, one sensor lag per signal, then the
    // relative mismatch of every other parameter candidate (lags and mismatches change no
    // simulation: the last run is reused).
    let ns = pb.signals.len();
    // A sensor gain on a ridge of the mismatches: one of them held, or the fit wanders along
    // the ridge on whatever slight asymmetry the record has (a wheel-speed gain came out 1.8 %
    // off with the radius at -1.6 %, the truth's at +0.2 %).
    let ridge = sensor_gain_ridge(pb, c, nuisance, &start.lags, mask, sim0);
    let active: Vec<usize> = (0..nuisance.params.len())
        .filter(|&j| !c.params.iter().any(|p| p.name == nuisance.params[j].name))
        .filter(|&j| ridge.as_ref().is_none_or(|r| r.held_index != j))
        .collect();
    let nn = active.len();
    let nt = np + ns + nn;
    let mut lo = lo;
    let mut hi = hi;
    lo.extend(std::iter::repeat_n(0.0, ns));
    hi.extend(std::iter::repeat_n(MAX_SENSOR_LAG_S / LAG_SCALE_S, ns));
    lo.extend(std::iter::repeat_n(-PARAMETER_TOLERANCE, nn));
    hi.extend(std::iter::repeat_n(PARAMETER_TOLERANCE, nn));
    let lags_of = |th: &[f64]| -> Vec<f64> {
        th[np..np + ns]
            .iter()
            .map(|t| (t * LAG_SCALE_S).clamp(0.0, MAX_SENSOR_LAG_S))
            .collect()
    };
    // The prior rows count like one white-noise sample each (the residuals are in noise
    // sigmas): they keep mismatches the data do not see at zero without pulling the others.
    let prior_w = 1.0 / prior_sigma();
    // Residuals seen through the lags and shifted by the mismatches; the training vector
    // ends with the mismatches' prior rows.
    // The mismatches' sensitivities: at the nominal model to start with, then again at the
    // candidate's first optimum (where a large effect has moved the trajectory they act on).
    let sens: RefCell<Vec<Vec<Vec<f64>>>> =
        RefCell::new(active.iter().map(|&j| nuisance.sens[j].clone()).collect());
    // The mismatches the simulations run with (Gauss-Newton outer steps: from the second pass
    // on, the simulation carries the mismatches found so far and the linear part only their
    // change, so that the judgement rests on real runs, not on the linearisation).
    let base: RefCell<Vec<f64>> = RefCell::new(vec![0.0; nn]);
    let deviation = |th: &[f64]| -> Vec<f64> {
        th[np + ns..]
            .iter()
            .zip(base.borrow().iter())
            .map(|(e, b)| e - b)
            .collect()
    };
    let with_base = |sets: Vec<(String, String)>| -> Vec<(String, String)> {
        let mut sets = sets;
        for (&j, &b) in active.iter().zip(base.borrow().iter()) {
            if b != 0.0 {
                let n = &nuisance.params[j];
                sets.push((n.name.clone(), format!("{}", n.nominal * (1.0 + b))));
            }
        }
        sets
    };
    let residuals = |sampled: &[Vec<f64>], th: &[f64]| -> (DVector<f64>, Vec<Vec<f64>>) {
        let mut r = pb.residuals_of(sampled, &lags_of(th));
        shift_by_mismatches(&mut r, &sens.borrow(), &deviation(th));
        let v = pb.train_vector(&r, mask);
        let n = v.len();
        let v = DVector::from_iterator(
            n + nn,
            v.iter()
                .copied()
                .chain(th[np + ns..].iter().map(|e| prior_w * e)),
        );
        (v, r)
    };
    // The last simulation, shared: the lag and mismatch coordinates reuse it.
    type Run = (Vec<f64>, Rc<SimTraces>, Rc<Vec<Vec<f64>>>);
    let mut cache: Option<Run> = None;
    let mut eval = |th: &[f64], runner: &mut Runner| -> Eval {
        let key: Vec<f64> = th[..np]
            .iter()
            .chain(base.borrow().iter())
            .copied()
            .collect();
        let (sim, sampled) = match &cache {
            Some((k, sim, sampled)) if *k == key => (sim.clone(), sampled.clone()),
            _ => {
                let sim = runner
                    .run(pb.m, &with_base(sets_for(&pb.base, c, &to_x(&th[..np]))))
                    .ok()?;
                let sampled = Rc::new(pb.sampled(&sim));
                let sim = Rc::new(sim);
                cache = Some((key, sim.clone(), sampled.clone()));
                (sim, sampled)
            }
        };
        let (v, r) = residuals(&sampled, th);
        Some((v, r, sim))
    };
    let (train0, _) = pb.ssr(r0, mask, true);
    let mut th = vec![0.0; np];
    th.extend(start.lags.iter().map(|l| l / LAG_SCALE_S));
    th.extend(
        active
            .iter()
            .map(|&j| start.mismatches.get(j).copied().unwrap_or(0.0)),
    );
    let (mut rv, mut rfull, mut sim) = match eval(&th, runner) {
        Some(e) => e,
        None if np > 0 => {
            // The start point fails: try the middle of the range.
            for i in 0..np {
                th[i] = 0.5 * (lo[i] + hi[i]);
            }
            eval(&th, runner).ok_or("the model fails at the parameters' start values")?
        }
        None => return Err("the model fails with the effect switched on".into()),
    };
    // The lags by a line search per signal on the current simulation: the SSR is flat in a
    // lag near zero (a lag far below the sample interval changes no sample), so gradient
    // steps alone cannot leave zero, nor cross the bumps between a short and a long lag.
    let refit_lags = |th: &mut Vec<f64>, sampled: &[Vec<f64>]| {
        let mut shift = vec![vec![0.0; pb.m.time.len()]; ns];
        shift_by_mismatches(&mut shift, &sens.borrow(), &deviation(th));
        for (k, sk) in shift.iter().enumerate() {
            th[np + k] = pb.fit_lag(&sampled[k], k, sk) / LAG_SCALE_S;
        }
    };
    // The nuisance coordinates at their best for a given simulation: lags by line search,
    // the mismatches (linear) by least squares with their prior rows, clamped to the
    // tolerance, twice in turn. A point of a slice is judged with its own best lags and
    // mismatches: judged with those of the start, an effect whose dynamics a sensor lag had
    // mimicked (a polarisation voltage behind a lagged voltage sensor) looks worse than it is
    // near its truth, and the search leaves for a wrong valley.
    let profile = |th: &mut Vec<f64>, sampled: &[Vec<f64>]| {
        for _ in 0..2 {
            refit_lags(th, sampled);
            if nn == 0 {
                break;
            }
            let r = pb.residuals_of(sampled, &lags_of(th));
            let mut rv0 = DVector::from_vec(pb.train_raw(&r, mask));
            let mut cols: Vec<DVector<f64>> = sens
                .borrow()
                .iter()
                .map(|sj| DVector::from_vec(pb.train_raw(sj, mask)))
                .collect();
            if pb.huber.is_some() {
                // Huber by reweighted least squares: rows weighed at the current mismatches.
                let mut now = r.clone();
                shift_by_mismatches(&mut now, &sens.borrow(), &deviation(th));
                let w = DVector::from_iterator(
                    rv0.len(),
                    pb.train_raw(&now, mask).iter().map(|&x| pb.row_weight(x)),
                );
                rv0.component_mul_assign(&w);
                for col in cols.iter_mut() {
                    col.component_mul_assign(&w);
                }
            }
            let mut a = DMatrix::<f64>::zeros(nn, nn);
            let mut b = DVector::<f64>::zeros(nn);
            let base_now = base.borrow().clone();
            for i in 0..nn {
                for k in 0..=i {
                    let v = cols[i].dot(&cols[k]);
                    a[(i, k)] = v;
                    a[(k, i)] = v;
                }
                a[(i, i)] += prior_w * prior_w;
                b[i] = -(cols[i].dot(&rv0) + prior_w * prior_w * base_now[i]);
            }
            let Some(d) = a.cholesky().map(|ch| ch.solve(&b)) else {
                break;
            };
            for i in 0..nn {
                th[np + ns + i] =
                    (base_now[i] + d[i]).clamp(-PARAMETER_TOLERANCE, PARAMETER_TOLERANCE);
            }
        }
        refit_lags(th, sampled);
    };
    // A point with its nuisance coordinates profiled (one simulation; the profile reuses it).
    let profiled = |t: Vec<f64>,
                    runner: &mut Runner,
                    eval: &mut dyn FnMut(&[f64], &mut Runner) -> Eval|
     -> Point {
        let (_, _, sim) = eval(&t, runner)?;
        let mut t = t;
        profile(&mut t, &pb.sampled(&sim));
        let (r, rf, s) = eval(&t, runner)?;
        Some((t, r, rf, s))
    };
    let mut ssr = rv.norm_squared();
    // The start's lags and mismatches are the null's: profiled for the candidate first.
    if let Some((t, r2, rf2, s2)) = profiled(th.clone(), runner, &mut eval) {
        if r2.norm_squared() < ssr {
            ssr = r2.norm_squared();
            (th, rv, rfull, sim) = (t, r2, rf2, s2);
        }
    }
    // A point of the slice through `th` along parameter i.
    let slice_point = |th: &[f64], i: usize, xg: f64| -> Vec<f64> {
        let mut t = th.to_vec();
        t[i] = ((xg - c.params[i].nominal) / scale[i]).clamp(lo[i], hi[i]);
        t
    };
    let start_point = Search {
        th: th.clone(),
        rv: rv.clone(),
        rfull: rfull.clone(),
        sim: sim.clone(),
        ssr,
        lambda: INITIAL_DAMPING,
    };
    // An effect with several parameters can have several valleys (see the intervals below):
    // before the local search, a slice across each parameter's range from the start point,
    // each point with its nuisance profiled; the search starts from the best point found.
    if c.kind == "effect" && np >= 2 {
        for i in 0..np {
            let p = &c.params[i];
            let points = scan_valleys(&scan_grid(p.lo, p.hi, SCAN_POINTS), |xg| {
                profiled(slice_point(&th, i, xg), runner, &mut eval)
                    .map_or(f64::INFINITY, |e| e.1.norm_squared())
            });
            let best = points
                .iter()
                .filter(|q| q.1 < ssr)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some(&(xb, _)) = best {
                if let Some((t, r2, rf2, s2)) = profiled(slice_point(&th, i, xb), runner, &mut eval)
                {
                    ssr = r2.norm_squared();
                    (th, rv, rfull, sim) = (t, r2, rf2, s2);
                }
            }
        }
    }
    // The slices are greedy, one parameter after the other: where the truth's valley needs the
    // parameters to move together (an RC branch whose resistance and capacitance trade against
    // the ohmic resistance), the first slice's best point can lead the search into a valley
    // the start would not have entered. The local search then runs from both, and the lower
    // optimum goes on.
    let mut plain_start = (th != start_point.th).then_some(start_point);
    let mut iterations = 0;
    let mut hops = 0;
    let fd = 1e-3;
    let jacobian = |th: &[f64],
                    rv: &DVector<f64>,
                    runner: &mut Runner,
                    eval: &mut dyn FnMut(&[f64], &mut Runner) -> Eval|
     -> DMatrix<f64> {
        let mut j = DMatrix::zeros(rv.len(), nt);
        let mut secant = |i: usize, h: f64| -> Option<DVector<f64>> {
            let mut t2 = th.to_vec();
            t2[i] += h;
            let (r2, _, _) = eval(&t2, runner)?;
            (r2.len() == rv.len()).then(|| (r2 - rv) / h)
        };
        for i in 0..nt {
            let up = (th[i] + fd <= hi[i]).then(|| secant(i, fd)).flatten();
            // A parameter that needs a simulation gets both one-sided secants, combined by
            // minmod (see `mismatch_sensitivity`: an event moved across a sample is no
            // sensitivity); lags and mismatches change no event.
            let down = (i < np && th[i] - fd >= lo[i])
                .then(|| secant(i, -fd))
                .flatten();
            let col = match (up, down) {
                (Some(u), Some(d)) => u.zip_map(&d, minmod),
                (Some(u), None) => u,
                (None, Some(d)) => d,
                (None, None) => match secant(i, -fd) {
                    Some(d) => d,
                    None => continue,
                },
            };
            j.set_column(i, &col);
        }
        j
    };
    let passes = if nn > 0 { MAX_MISMATCH_PASSES } else { 1 };
    // The local search from `s`: damped Gauss-Newton, with the mismatches re-centred between
    // passes (the simulations carry `base`, the sensitivities `sens` are taken there).
    let local_search = |s: &mut Search,
                        iterations: &mut usize,
                        runner: &mut Runner,
                        eval: &mut dyn FnMut(&[f64], &mut Runner) -> Eval| {
        for pass in 0..passes {
            if nt == 0 {
                break;
            }
            if pass >= 1 {
                // Re-centre: simulate with the mismatches found, sensitivities there.
                let linear_ssr = s.ssr;
                *base.borrow_mut() = s.th[np + ns..].to_vec();
                let x = to_x(&s.th[..np]);
                let lags = lags_of(&s.th);
                let Some((_, _, s_here)) = eval(&s.th, runner) else {
                    *base.borrow_mut() = vec![0.0; nn];
                    break;
                };
                let here = pb.residuals(&s_here, &lags);
                let sets = with_base(sets_for(&pb.base, c, &x));
                let mut fresh = Vec::with_capacity(nn);
                for (a, &j) in active.iter().enumerate() {
                    let n = &nuisance.params[j];
                    let center = base.borrow()[a];
                    match mismatch_sensitivity(pb, runner, &sets, n, center, &lags, &here) {
                        Ok(sj) => fresh.push(sj),
                        Err(_) => fresh.push(sens.borrow()[fresh.len()].clone()),
                    }
                }
                *sens.borrow_mut() = fresh;
                match eval(&s.th, runner) {
                    Some((r2, rf2, s2)) => {
                        s.ssr = r2.norm_squared();
                        (s.rv, s.rfull, s.sim) = (r2, rf2, s2);
                    }
                    None => break,
                }
                // The linearised mismatches agree with the real run at the optimum: done.
                // They need not: a secant over +-0.5 % is no tangent where a stop, which
                // clamps the speed at zero, moves with the parameter, and the linear model's
                // optimum then lies off the real one (an SSR 30 noise variances short).
                if pass >= 2 && (linear_ssr - s.ssr).abs() <= RECENTRE_TOLERANCE {
                    break;
                }
            }
            for _ in 0..20 {
                *iterations += 1;
                if ns > 0 {
                    let mut t2 = s.th.clone();
                    refit_lags(&mut t2, &pb.sampled(&s.sim));
                    if let Some((r2, rf2, s2)) = eval(&t2, runner) {
                        let v = r2.norm_squared();
                        if v < s.ssr {
                            (s.th, s.rv, s.rfull, s.sim, s.ssr) = (t2, r2, rf2, s2, v);
                        }
                    }
                }
                let jac = jacobian(&s.th, &s.rv, runner, eval);
                let a = jac.transpose() * &jac;
                let g = jac.transpose() * &s.rv;
                // Coordinates at a bound that the descent direction pushes further out stay
                // there for this step (projected steps along them would only be clipped and
                // stall the damping).
                let th = &s.th;
                let free: Vec<bool> = (0..nt)
                    .map(|i| !((th[i] <= lo[i] && g[i] > 0.0) || (th[i] >= hi[i] && g[i] < 0.0)))
                    .collect();
                let mut accepted = false;
                let mut step_norm = 0.0;
                let ssr_old = s.ssr;
                while s.lambda < 1e10 {
                    let mut m = a.clone();
                    let mut rhs = -&g;
                    for i in 0..nt {
                        m[(i, i)] += s.lambda * a[(i, i)].max(1e-12);
                        if !free[i] {
                            for k in 0..nt {
                                m[(i, k)] = 0.0;
                                m[(k, i)] = 0.0;
                            }
                            m[(i, i)] = 1.0;
                            rhs[i] = 0.0;
                        }
                    }
                    let Some(d) = m.lu().solve(&rhs) else {
                        s.lambda *= 10.0;
                        continue;
                    };
                    let tn: Vec<f64> = (0..nt)
                        .map(|i| (s.th[i] + d[i]).clamp(lo[i], hi[i]))
                        .collect();
                    step_norm = tn
                        .iter()
                        .zip(&s.th)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>()
                        .sqrt();
                    if step_norm < 1e-9 {
                        break;
                    }
                    if let Some((r2, rf2, s2)) = eval(&tn, runner) {
                        let v = r2.norm_squared();
                        if v < s.ssr {
                            (s.th, s.rv, s.rfull, s.sim, s.ssr) = (tn, r2, rf2, s2, v);
                            s.lambda = (s.lambda / 3.0).max(1e-7);
                            accepted = true;
                            break;
                        }
                    }
                    s.lambda *= 4.0;
                }
                // Converged when the SSR falls by less than a hundredth of one noise sample's
                // share (statistically nothing) or the step is negligible.
                if !accepted || (ssr_old - s.ssr) <= (1e-7 * ssr_old).max(1e-2) || step_norm < 1e-6
                {
                    break;
                }
            }
        }
    };
    let mut cur = Search {
        th,
        rv,
        rfull,
        sim,
        ssr,
        lambda: INITIAL_DAMPING,
    };
    // The slices of the last valley check (one per parameter, from the final optimum): the
    // intervals below reuse them.
    let mut slices: Vec<Vec<(f64, f64)>> = Vec::new();
    // The optimum a valley hop left, to return to if the hop's search ends higher.
    type Left = (Search, Vec<f64>, Vec<Vec<Vec<f64>>>, Vec<Vec<(f64, f64)>>);
    let mut left: Option<Left> = None;
    for hop in 0..=MAX_VALLEY_HOPS {
        if let Some(mut other) = plain_start.take() {
            // Both starts from the same nominal mismatches and their sensitivities.
            let (base0, sens0) = (base.borrow().clone(), sens.borrow().clone());
            local_search(&mut other, &mut iterations, runner, &mut eval);
            let (base1, sens1) = (base.replace(base0), sens.replace(sens0));
            local_search(&mut cur, &mut iterations, runner, &mut eval);
            if other.ssr < cur.ssr {
                cur = other;
                *base.borrow_mut() = base1;
                *sens.borrow_mut() = sens1;
            }
        } else {
            local_search(&mut cur, &mut iterations, runner, &mut eval);
        }
        // A hop's search can end above the optimum it left (its re-centred mismatches, run for
        // real, can undo what the linearised ones promised at the slice's point): back to
        // that optimum, with its mismatch base, sensitivities and slices.
        if let Some((k, kb, ks, ksl)) = left.take() {
            if cur.ssr.partial_cmp(&k.ssr) != Some(std::cmp::Ordering::Less) {
                cur = k;
                *base.borrow_mut() = kb;
                *sens.borrow_mut() = ks;
                slices = ksl;
                hops -= 1;
                break;
            }
        }
        // Several valleys (an RC branch whose resistance went to zero leaves its capacitance
        // without a gradient; an aliased half-shaft mode): a slice across each parameter's whole
        // range from the optimum. A point lower by more than one noise sample's worth restarts the
        // local search there; otherwise the slices serve the intervals. A parameter too: its
        // local search can stall where the other parameters' mismatches, at their tolerance,
        // stand in for it (a replayed drag coefficient 9 % high stopped at +1.2 % with the
        // frontal area's mismatch at +2 %, three times the truth's SSR).
        slices = (0..np)
            .map(|i| {
                let p = &c.params[i];
                scan_valleys(&scan_grid(p.lo, p.hi, SCAN_POINTS), |xg| {
                    profiled(slice_point(&cur.th, i, xg), runner, &mut eval)
                        .map_or(f64::INFINITY, |e| e.1.norm_squared())
                })
            })
            .collect();
        let lower = slices
            .iter()
            .enumerate()
            .flat_map(|(i, pts)| pts.iter().map(move |&(xg, sg)| (i, xg, sg)))
            .filter(|&(_, _, sg)| sg < cur.ssr - VALLEY_HOP_MIN_DROP)
            .min_by(|a, b| a.2.total_cmp(&b.2));
        let Some((i, xg, _)) = lower else { break };
        if hop == MAX_VALLEY_HOPS {
            break;
        }
        left = Some((
            cur.clone(),
            base.borrow().clone(),
            sens.borrow().clone(),
            slices.clone(),
        ));
        match profiled(slice_point(&cur.th, i, xg), runner, &mut eval) {
            Some((t, r2, rf2, s2)) => {
                cur.ssr = r2.norm_squared();
                (cur.th, cur.rv, cur.rfull, cur.sim) = (t, r2, rf2, s2);
                hops += 1;
            }
            None => break,
        }
    }
    let Search {
        th,
        rv,
        rfull,
        sim,
        ssr,
        ..
    } = cur;
    let mut jac = DMatrix::zeros(rv.len(), nt);
    if nt > 0 {
        // Sensitivities at the optimum for the interval.
        jac = jacobian(&th, &rv, runner, &mut eval);
    }
    let x = to_x(&th[..np]);
    // Confidence intervals.
    let (ntrain, _) = (rv.len(), ());
    let neff_train = pb.n_eff(&rfull, mask, true);
    let dof = (ntrain as f64 - nt as f64).max(1.0);
    let s2 = ssr / dof * (ntrain as f64 / neff_train.max(1.0));
    let tq = t_quantile_two_sided(0.05, neff_train.max(2.0));
    // A lag at zero has no sensitivity (a lag much shorter than the sample interval changes
    // no sample): such coordinates are left out of the inverse rather than making it singular.
    // A parameter of the candidate without sensitivity still makes it singular: its interval
    // is then its whole range.
    let keep: Vec<usize> = (0..nt)
        .filter(|&k| k < np || jac.column(k).norm() > 0.0)
        .collect();
    let jtj_inv = {
        let jr = jac.select_columns(&keep);
        (jr.transpose() * &jr).try_inverse().map(|inv_r| {
            let mut inv = DMatrix::zeros(nt, nt);
            for (a, &ka) in keep.iter().enumerate() {
                for (b, &kb) in keep.iter().enumerate() {
                    inv[(ka, kb)] = inv_r[(a, b)];
                }
            }
            inv
        })
    };
    let cov_stat = jtj_inv.map(|inv| inv * s2);
    // A point with the companions of parameter `i` (the candidate's other parameters)
    // refitted, one after the other, each by parabolic line searches on the profiled SSR:
    // three points [`COMPANION_STEP`] apart, then the parabola's vertex, the step quartered
    // when the best point is inside and doubled when it is an end; three rounds, none once the
    // SSR is below `enough`. (Gauss-Newton steps from millisecond secants under-stepped across
    // a slip curve's steep ridge, whose residual is rough at that scale: from 20 % off the
    // ridge, two steps left the SSR 645 above its floor; the ridge itself was within 28.)
    // The point and its SSR.
    let refit_companions = |t: Vec<f64>,
                            i: usize,
                            enough: f64,
                            runner: &mut Runner,
                            eval: &mut dyn FnMut(&[f64], &mut Runner) -> Eval|
     -> Option<(Vec<f64>, f64)> {
        let (mut t, rv, _, _) = profiled(t, runner, &mut *eval)?;
        let mut s = rv.norm_squared();
        for j in (0..np).filter(|&j| j != i) {
            let mut step = COMPANION_STEP;
            for _ in 0..3 {
                if s < enough {
                    return Some((t, s));
                }
                let x0 = t[j];
                let mut tried: Vec<(f64, Vec<f64>, f64)> = vec![(x0, t.clone(), s)];
                for x in [(x0 - step).max(lo[j]), (x0 + step).min(hi[j])] {
                    if x != x0 {
                        let mut u = t.clone();
                        u[j] = x;
                        if let Some((u, r, _, _)) = profiled(u, runner, &mut *eval) {
                            tried.push((x, u, r.norm_squared()));
                        }
                    }
                }
                if tried.len() == 3 {
                    let ((xm, _, fm), (xp, _, fp)) = (&tried[1], &tried[2]);
                    let (dm, dp) = (x0 - xm, x0 - xp);
                    let den = dm * (s - fp) - dp * (s - fm);
                    let num = dm * dm * (s - fp) - dp * dp * (s - fm);
                    // A minimum only where the three points curve upward.
                    if den.abs() > 0.0 && (fm - s) * dp - (fp - s) * dm < 0.0 {
                        let x = (x0 - 0.5 * num / den)
                            .clamp(xm - 2.0 * step, xp + 2.0 * step)
                            .clamp(lo[j], hi[j]);
                        if x != x0 && x != *xm && x != *xp {
                            let mut u = t.clone();
                            u[j] = x;
                            if let Some((u, r, _, _)) = profiled(u, runner, &mut *eval) {
                                tried.push((x, u, r.norm_squared()));
                            }
                        }
                    }
                }
                let best = tried
                    .iter()
                    .enumerate()
                    .min_by(|a, b| a.1 .2.total_cmp(&b.1 .2))
                    .map(|(k, _)| k)
                    .unwrap_or(0);
                let at_end = best == 1 || best == 2;
                let (_, u, su) = tried.swap_remove(best);
                (t, s) = (u, su);
                step = if at_end { 2.0 * step } else { 0.25 * step };
            }
        }
        Some((t, s))
    };
    // The likelihood-ratio threshold of the 95 % interval on the training SSR.
    let threshold = tq * tq * s2;
    let mut parameters = BTreeMap::new();
    let mut nominal = BTreeMap::new();
    for (i, p) in c.params.iter().enumerate() {
        let var_i = cov_stat.as_ref().map_or(f64::INFINITY, |cv| cv[(i, i)]);
        let (mut lo_x, mut hi_x) = (p.lo, p.hi);
        if var_i.is_finite() && var_i > 0.0 {
            let cv = cov_stat.as_ref().unwrap();
            let dir: Vec<f64> = (0..nt).map(|k| cv[(k, i)] / var_i).collect();
            let a0 = tq * var_i.sqrt();
            let mut side = |sign: f64| -> f64 {
                let a = profile_reach(a0, threshold, |a| {
                    let t: Vec<f64> = (0..nt)
                        .map(|k| (th[k] + sign * a * dir[k]).clamp(lo[k], hi[k]))
                        .collect();
                    let at_bound = (sign > 0.0 && t[i] >= hi[i]) || (sign < 0.0 && t[i] <= lo[i]);
                    let rise = eval(&t, runner).map_or(f64::INFINITY, |e| e.0.norm_squared() - ssr);
                    (rise, at_bound)
                });
                a * scale[i]
            };
            lo_x = (x[i] - side(-1.0)).max(p.lo);
            hi_x = (x[i] + side(1.0)).min(p.hi);
            // An effect's SSR can have several valleys (a half-shaft mode near the sampling
            // rate aliases: stiffnesses far apart fit alike); the local curvature sees only
            // its own. A slice across the whole range, the others at the optimum, adds every
            // value whose SSR stays within the threshold to the interval.
            for &(xg, sg) in slices.get(i).into_iter().flatten() {
                if sg - ssr < threshold {
                    lo_x = lo_x.min(xg);
                    hi_x = hi_x.max(xg);
                }
            }
            // The linearised path and the slices both hold the companions on a straight line
            // or at the optimum; where the parameters trade along a bent ridge (a slip curve's
            // stiffness against its shape) both climb out of it and end short. The profile
            // itself, with the companions refitted at each point, walks on from each end.
            if c.kind == "effect" && np >= 2 {
                let grid = scan_grid(p.lo, p.hi, SCAN_POINTS);
                for sign in [-1.0, 1.0] {
                    let edge = if sign < 0.0 { lo_x } else { hi_x };
                    let mut beyond: Vec<f64> = grid
                        .iter()
                        .copied()
                        .filter(|&xg| sign * (xg - edge) > 0.0)
                        .collect();
                    if sign < 0.0 {
                        beyond.reverse();
                    }
                    let mut ridge: Vec<Vec<f64>> = vec![th.clone()];
                    let reach = profile_walk(edge, &beyond, threshold, |xg| {
                        let mut t = slice_point(ridge.last().unwrap(), i, xg);
                        // The companions' start: along the ridge walked so far, or along the
                        // linearised path from the optimum.
                        let (a, b) = match ridge.len() {
                            1 => (&th, None),
                            n => (&ridge[n - 1], Some(&ridge[n - 2])),
                        };
                        for j in (0..np).filter(|&j| j != i) {
                            let slope = match b {
                                Some(b) if a[i] != b[i] => (a[j] - b[j]) / (a[i] - b[i]),
                                Some(_) => 0.0,
                                None => dir[j],
                            };
                            t[j] = (a[j] + (t[i] - a[i]) * slope).clamp(lo[j], hi[j]);
                        }
                        refit_companions(t, i, ssr + threshold, runner, &mut eval).map_or(
                            f64::INFINITY,
                            |(t, s)| {
                                ridge.push(t);
                                s - ssr
                            },
                        )
                    });
                    if sign < 0.0 {
                        lo_x = lo_x.min(reach);
                    } else {
                        hi_x = hi_x.max(reach);
                    }
                }
            }
        }
        // The held mismatch's tolerance, which the record cannot tell from the gain.
        if let Some(r) = ridge.as_ref().filter(|r| r.gain_index == i) {
            lo_x = (lo_x - r.gain_reach).max(p.lo);
            hi_x = (hi_x + r.gain_reach).min(p.hi);
        }
        parameters.insert(
            p.name.clone(),
            Estimate {
                value: x[i],
                ci_low: lo_x,
                ci_high: hi_x,
                unit: p.unit.clone().unwrap_or_default(),
            },
        );
        nominal.insert(p.name.clone(), p.nominal);
    }
    // The judgement rests on a real run. The search solves the mismatches linearly around its
    // last run, and in a closed loop an event that moves with a mismatch (an engine start the
    // power management triggers on a threshold) can make a real run at the optimum far worse
    // than the linearisation promised (a closed-loop rolling-resistance fit: 3.3x). Of two real
    // runs, at the fitted mismatches and at those the last run carried (each with its sensor
    // lags refitted), the one with the lower training loss is judged, and is what `--apply`
    // sets; the intervals above keep the local curvature.
    let (train_ssr_linearised, heldout_ssr_linearised) = (ssr, pb.ssr(&rfull, mask, false).0);
    let (th, rfull, sim, ssr) = if nn == 0 {
        (th, rfull, sim, ssr)
    } else {
        let carried = base.borrow().clone();
        let mut judged: Option<Search> = None;
        for mismatches in [th[np + ns..].to_vec(), carried] {
            *base.borrow_mut() = mismatches.clone();
            let mut t = th.clone();
            t[np + ns..].copy_from_slice(&mismatches);
            let Some((_, _, s)) = eval(&t, runner) else {
                continue;
            };
            refit_lags(&mut t, &pb.sampled(&s));
            let Some((rv, rfull, sim)) = eval(&t, runner) else {
                continue;
            };
            let ssr = rv.norm_squared();
            if judged.as_ref().is_none_or(|j| ssr < j.ssr) {
                judged = Some(Search {
                    th: t,
                    rv,
                    rfull,
                    sim,
                    ssr,
                    lambda: 0.0,
                });
            }
        }
        let j = judged.ok_or("the model fails in a real run at the fitted point")?;
        (j.th, j.rfull, j.sim, j.ssr)
    };
    let real_run = pb.ssr_every(&rfull, mask).0;
    // Held-out judgement.
    let (h0, nh) = pb.ssr(r0, mask, false);
    let (h1, _) = pb.ssr(&rfull, mask, false);
    let explained = if h0 > 0.0 { 1.0 - h1 / h0 } else { 0.0 };
    let neff_h = pb.n_eff(&rfull, mask, false);
    let p_eff = np.max(1) as f64;
    let f = if h1 > 0.0 && nh > 0 {
        (h0 - h1) / p_eff / (h1 / nh as f64) * (neff_h / nh as f64)
    } else if h0 > h1 {
        f64::INFINITY
    } else {
        0.0
    };
    let p_value = f_sf(f, p_eff, neff_h.max(1.0));
    let removed = ((h0 - h1).max(0.0) / nh.max(1) as f64).sqrt();
    let windows = acting_windows(&pb.m.time, pb, sim0, &sim);
    let in_windows = mask_within_windows(mask, &pb.m.time, &windows);
    let (h0_w, nh_w) = pb.ssr(r0, &in_windows, false);
    let (h1_w, _) = pb.ssr(&rfull, &in_windows, false);
    let explained_in_windows = if nh_w > 0 && h0_w > 0.0 {
        1.0 - h1_w / h0_w
    } else {
        f64::NAN
    };
    // The size of the change where it acts, on every sample there (training and held out): a
    // question of magnitude, not of overfitting, which the held-out test answers.
    let (a0_w, na_w) = pb.ssr_every(r0, &in_windows);
    let (a1_w, _) = pb.ssr_every(&rfull, &in_windows);
    let an_w = null_residual.map_or(a0_w, |rn| pb.ssr_every(rn, &in_windows).0.min(a0_w));
    let explained_where_acting = if na_w > 0 && a0_w > 0.0 {
        1.0 - a1_w / a0_w
    } else {
        f64::NAN
    };
    let removed_where_acting_sigma = ((an_w - a1_w).max(0.0) / na_w.max(1) as f64).sqrt();
    // What it removes beyond the null from each signal's held-out samples: a parameter that
    // shows in one signal (a rolling radius in the engine speed) is diluted in the pooled
    // figure by the signals it leaves alone.
    let removed_by_signal = {
        let nominal = pb.ssr_by_signal(r0, mask, false);
        let null = null_residual.map(|rn| pb.ssr_by_signal(rn, mask, false));
        let judged = pb.ssr_by_signal(&rfull, mask, false);
        pb.signals
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let (a0, n) = nominal[k];
                let an = null.as_ref().map_or(a0, |nl| nl[k].0.min(a0));
                let removed = ((an - judged[k].0).max(0.0) / n.max(1) as f64).sqrt();
                (s.0.clone(), removed)
            })
            .collect()
    };
    Ok(FitOut {
        ranked: Ranked {
            candidate: c.name.clone(),
            kind: c.kind.to_string(),
            explained_fraction: explained,
            p_value,
            parameters,
            windows,
        },
        detail: FitDetail {
            candidate: c.name.clone(),
            nominal,
            iterations,
            valley_hops: hops,
            simulations: 0,
            train_ssr_nominal: train0,
            train_ssr: ssr,
            heldout_ssr_nominal: h0,
            heldout_ssr: h1,
            train_ssr_linearised,
            heldout_ssr_linearised,
            heldout_samples: nh,
            heldout_effective_samples: neff_h,
            mismatches: active
                .iter()
                .zip(&th[np + ns..])
                .map(|(&j, e)| (nuisance.params[j].name.clone(), *e))
                .collect(),
            sensor_lags_s: pb
                .signals
                .iter()
                .zip(lags_of(&th))
                .map(|(s, l)| (s.0.clone(), l))
                .collect(),
            removed_rms_sigma: removed,
            explained_in_windows,
            heldout_samples_in_windows: nh_w,
            explained_where_acting,
            removed_where_acting_sigma,
            samples_where_acting: na_w,
            material_where_acting: false,
            f_statistic: f,
            p_value_nominal: p_value,
            heldout_ssr_null: h0,
            removed_beyond_tolerance_sigma: 0.0,
            removed_beyond_tolerance_sigma_by_signal: removed_by_signal,
            significant: false,
            vuong_z_vs_top: None,
            real_run_ssr: real_run,
            material: false,
            gain_ridge: ridge,
            error: None,
        },
        // What --apply sets: the candidate, and the small corrections of the other
        // parameters fitted alongside it (within the tolerance; the model the fit judged).
        sets: {
            let mut sets = sets_for(&[], c, &x);
            for (&j, &e) in active.iter().zip(&th[np + ns..]) {
                if e != 0.0 {
                    let n = &nuisance.params[j];
                    sets.push((n.name.clone(), format!("{}", n.nominal * (1.0 + e))));
                }
            }
            sets
        },
        heldout: pb.heldout_values(&rfull, mask),
        residual: null_residual.is_none().then_some(rfull),
    })
}

/// How far beyond `edge` the profile stays within `threshold`: `rise(x)` at the grid points
/// `beyond` (in walking order, away from the edge) until one rises to it; then two bisections
/// between the last point inside and the first outside. The edge itself when the first point is
/// already outside: the interval found before stands.
fn profile_walk(
    edge: f64,
    beyond: &[f64],
    threshold: f64,
    mut rise: impl FnMut(f64) -> f64,
) -> f64 {
    let mut inside = edge;
    for &x in beyond {
        if rise(x) < threshold {
            inside = x;
            continue;
        }
        if inside != edge {
            let mut out = x;
            for _ in 0..2 {
                let mid = 0.5 * (inside + out);
                if rise(mid) < threshold {
                    inside = mid;
                } else {
                    out = mid;
                }
            }
        }
        break;
    }
    inside
}

/// How far along a profile path the training SSR rises by less than `threshold`: `rise(a)`
/// gives the rise at distance `a` and whether the path has reached the parameter's bound. Starts
/// at the linearised reach `a0` (where a quadratic SSR rises by exactly the threshold); where
/// the SSR is flatter than the quadratic, doubles the reach until it rises enough (or the bound
/// stops it), then bisects. Never returns less than `a0`: a steeper SSR keeps the linearised
/// interval.
fn profile_reach(a0: f64, threshold: f64, mut rise: impl FnMut(f64) -> (f64, bool)) -> f64 {
    let (r, bound) = rise(a0);
    if r >= threshold || bound {
        return a0;
    }
    let (mut inside, mut outside) = (a0, None);
    let mut a = a0;
    for _ in 0..8 {
        a *= 2.0;
        let (r, bound) = rise(a);
        if r >= threshold {
            outside = Some(a);
            break;
        }
        inside = a;
        if bound {
            return a;
        }
    }
    let Some(mut out) = outside else {
        return inside;
    };
    for _ in 0..3 {
        let mid = 0.5 * (inside + out);
        if rise(mid).0 >= threshold {
            out = mid;
        } else {
            inside = mid;
        }
    }
    out
}

/// Whether a candidate is big enough to be a finding, and whether the window rule made it so: it
/// explains at least [`MIN_EXPLAINED`] and removes at least [`MIN_REMOVED_SIGMA`] beyond the null
/// over the held-out samples of the whole record, on the signal where it removes most; or it is an
/// effect that, over every sample inside its own acting windows (at least [`MIN_ACTING_S`] of
/// them), explains at least [`MIN_EXPLAINED`] and removes at least [`MIN_REMOVED_SIGMA_LOCAL`]
/// beyond the null, while it explains at least [`MIN_EXPLAINED_LOCAL`] of the whole record. (An
/// effect that acts in one window of a long record, an engine that runs only in the first seconds
/// of a highway cycle, is all of the error there and little of the record's; and its window may lie
/// in a training block.) The window rule is strict because a closed loop's own small mismatches
/// move its events: on effect-free closed-loop sets a candidate that put one gear shift or engine
/// start back in place explained 90-94 % of a 3 s window, removed 1.9-2.5 noise sigmas there and up
/// to 38 % of the record (a parameter, and an engine start-stop effect just behind it); the highway
/// engine lag explained 97 % of 12.7 s and removed 5.2 sigmas. Parameters act wherever the vehicle
/// moves, so the window rule is not for them. NaN never passes.
fn materiality(r: &Ranked, d: &FitDetail) -> (bool, bool) {
    // A parameter fitted inside the tolerance every fit allows is a mismatch, not a mis-set
    // parameter: the null covers it, except that the null moves its mismatches linearly and a
    // real run of the parameter can put a closed-loop event back in place (an effect-free
    // record: the mass at +0.3 % explained 94 % of one 3 s window, 3.8 sigmas there).
    if r.kind == "parameter" && !beyond_tolerance(r, d) {
        return (false, false);
    }
    let record = material_over_the_record(r, d);
    let acting_s: f64 = r.windows.iter().map(|w| w[1] - w[0]).sum();
    let where_acting = r.kind == "effect"
        && acting_s >= MIN_ACTING_S
        && r.explained_fraction >= MIN_EXPLAINED_LOCAL
        && d.explained_where_acting >= MIN_EXPLAINED
        && d.removed_where_acting_sigma >= MIN_REMOVED_SIGMA_LOCAL;
    (record || where_acting, where_acting)
}

/// Each fitted parameter of `r` with its offset from the nominal value, relative (`Some`)
/// where the nominal is known and non-zero.
fn relative_offsets<'a>(
    r: &'a Ranked,
    d: &'a FitDetail,
) -> impl Iterator<Item = (&'a String, Option<f64>)> + 'a {
    r.parameters.iter().map(|(name, e)| {
        let rel = d
            .nominal
            .get(name)
            .filter(|&&x0| x0 != 0.0)
            .map(|&x0| e.value / x0 - 1.0);
        (name, rel)
    })
}

/// Whether some fitted parameter of `r` lies beyond +-[`PARAMETER_TOLERANCE`] of its nominal
/// value (one without a relative offset counts as beyond, unless it sits at a zero nominal).
fn beyond_tolerance(r: &Ranked, d: &FitDetail) -> bool {
    relative_offsets(r, d).any(|(name, rel)| match rel {
        Some(rel) => rel.abs() > PARAMETER_TOLERANCE,
        None => !d.nominal.contains_key(name) || r.parameters[name].value != 0.0,
    })
}

/// The record-wide half of [`materiality`]: what the candidate removes beyond the null is
/// judged on the signal where it removes most (and on all of them pooled, which can only be
/// less), because a parameter that moves one signal of six (a rolling radius, seen in the
/// engine speed) would otherwise be diluted by the five it leaves alone.
fn material_over_the_record(r: &Ranked, d: &FitDetail) -> bool {
    material_removing(r, removed_where_most(d))
}

/// The record-wide thresholds, on a figure of what the candidate removes beyond the null.
fn material_removing(r: &Ranked, removed_sigma: f64) -> bool {
    r.explained_fraction >= MIN_EXPLAINED && removed_sigma >= MIN_REMOVED_SIGMA
}

/// The RMS removed beyond the null on the signal where the candidate removes most, in that
/// signal's noise sigmas (the pooled figure when it is more; NaN when the pooled one is).
fn removed_where_most(d: &FitDetail) -> f64 {
    if !d.removed_beyond_tolerance_sigma.is_finite() {
        return f64::NAN;
    }
    strongest_signal(d).map_or(d.removed_beyond_tolerance_sigma, |(_, x)| {
        x.max(d.removed_beyond_tolerance_sigma)
    })
}

/// What the "explained" column is measured against, and what the null alone explains on the
/// same held-out samples: every candidate is fitted beside the small mismatches, so a
/// candidate that adds nothing still shows the null's share (88.7 % on a replayed HWFET
/// record whose nominal model was off mostly by its mismatches), with p = 1.
pub fn explained_basis(out: &DiagnoseOutcome) -> Option<String> {
    let d = out.details.first()?;
    if !(d.heldout_ssr_nominal > 0.0 && d.heldout_ssr_null.is_finite()) {
        return None;
    }
    let null = 1.0 - d.heldout_ssr_null / d.heldout_ssr_nominal;
    if null.is_nan() || null < 0.005 {
        // No mismatches fitted (--no-mismatches), or they change nothing: nothing to add.
        return None;
    }
    Some(format!(
        "explained: the share of the nominal model's held-out residual a candidate removes; \
         the null alone (the small parameter mismatches within +-{:.0} %, fitted beside every \
         candidate) removes {:.1} %, and a candidate counts only for what it removes beyond \
         that (its p-value)",
        100.0 * PARAMETER_TOLERANCE,
        100.0 * null
    ))
}

/// When a rule other than the pooled record-wide one made the verdict (that rule alone would
/// have said "none"): one sentence saying which, for the console and the report. Either the
/// window rule, or the record-wide rule on the one signal where the candidate removes most.
pub fn verdict_basis(out: &DiagnoseOutcome) -> Option<String> {
    let (top, d) = (out.diagnosis.ranking.first()?, out.details.first()?);
    if out.diagnosis.verdict == "none" || material_removing(top, d.removed_beyond_tolerance_sigma) {
        return None;
    }
    if material_over_the_record(top, d) {
        let (signal, removed) = strongest_signal(d)?;
        return Some(format!(
            "judged on the signal where it shows most ({signal}): there it removes {removed:.2} \
             noise sigmas RMS beyond the nominal model (within the parameter tolerance) from \
             the held-out samples; pooled over all {} signals {:.2}, too little alone",
            d.removed_beyond_tolerance_sigma_by_signal.len(),
            d.removed_beyond_tolerance_sigma,
        ));
    }
    if !d.material_where_acting {
        return None;
    }
    let spans: Vec<String> = top
        .windows
        .iter()
        .map(|w| format!("{:.1}-{:.1} s", w[0], w[1]))
        .collect();
    Some(format!(
        "judged where it acts ({}): there it explains {:.1} % of the residual and removes {:.1} \
         noise sigmas RMS beyond the nominal model; over the whole record's held-out samples \
         {:.1} % and {:.2} sigmas (on its strongest signal), too little for the record-wide rule",
        spans.join(", "),
        100.0 * d.explained_where_acting,
        d.removed_where_acting_sigma,
        100.0 * top.explained_fraction,
        removed_where_most(d),
    ))
}

/// The signal where a candidate removes most beyond the null, and how much (noise sigmas RMS).
fn strongest_signal(d: &FitDetail) -> Option<(&str, f64)> {
    d.removed_beyond_tolerance_sigma_by_signal
        .iter()
        .filter(|(_, x)| x.is_finite())
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(s, &x)| (s.as_str(), x))
}

/// `mask` restricted to the samples whose time lies in one of `windows` ([t0, t1], inclusive).
fn mask_within_windows(mask: &[Vec<bool>], time: &[f64], windows: &[[f64; 2]]) -> Vec<Vec<bool>> {
    mask.iter()
        .map(|ms| {
            ms.iter()
                .zip(time)
                .map(|(&m, &t)| m && windows.iter().any(|w| t >= w[0] && t <= w[1]))
                .collect()
        })
        .collect()
}

/// The calibration hints ([`crate::analysis::compare::calibration_hint`]) of the fitted
/// signals against the null's traces, rebuilt from its normalised residual `r` (simulated
/// minus measured, over sigma, per signal).
fn sensor_calibration_hints(pb: &Problem, r: &[Vec<f64>], baseline: &Outcome) -> Vec<String> {
    use crate::analysis::compare::{calibration, calibration_hint};
    pb.signals
        .iter()
        .zip(r)
        .filter_map(|((name, meas, sigma), r)| {
            let sim: Vec<f64> = meas.iter().zip(r).map(|(m, r)| m + sigma * r).collect();
            let unit = signal_unit(baseline, name);
            calibration_hint(name, unit, *sigma, &calibration(meas, &sim)?)
        })
        .collect()
}

/// The unit of compared signal `name` in the baseline comparison.
fn signal_unit<'a>(baseline: &'a Outcome, name: &str) -> Option<&'a str> {
    baseline
        .report
        .signals
        .iter()
        .find(|s| s.name == name)
        .and_then(|s| s.unit.as_deref())
}

/// When the top of the ranking is a sensor calibration and a physical candidate further down
/// fits the held-out data as well (within [`VUONG_Z`], and a finding whenever the sensor is
/// one), the index of the first such candidate. A battery capacity and a state-of-charge
/// sensor's gain move a lone SoC trace alike; the catalogue and the model's parameters are
/// what the engineer came to check, and a sensor is named first only when the data say so.
fn physical_before_sensor(ranked: &[&str], tied: impl Fn(usize) -> bool) -> Option<usize> {
    let (top, rest) = ranked.split_first()?;
    if !super::sensor::is_sensor(top) {
        return None;
    }
    rest.iter()
        .enumerate()
        .find(|(i, name)| !super::sensor::is_sensor(name) && tied(i + 1))
        .map(|(i, _)| i + 1)
}

/// Widest sensor gain error a candidate is fitted over: a factor of this either way.
pub const SENSOR_GAIN_RANGE: f64 = 2.0;

/// Each fitted signal's sensor calibration as a candidate (see "Sensor calibration"; the
/// caller leaves out the discrete signals): the gain within [`SENSOR_GAIN_RANGE`] either way of 1, the offset within half the largest
/// measured magnitude (at least ten noise sigmas) either way of 0, in the signal's unit.
fn sensor_candidates(pb: &Problem, baseline: &Outcome) -> Vec<CandidateSpec> {
    use super::sensor::{candidate_name, gain_name, offset_name};
    pb.signals
        .iter()
        .map(|(name, meas, sigma)| {
            let unit = signal_unit(baseline, name).map(str::to_string);
            let largest = super::compare::largest_magnitude(meas);
            let half = (0.5 * largest).max(10.0 * sigma);
            CandidateSpec {
                name: candidate_name(name),
                kind: "parameter",
                switch: vec![],
                params: vec![
                    FitParam {
                        name: gain_name(name),
                        unit: Some("1".into()),
                        nominal: 1.0,
                        lo: 1.0 / SENSOR_GAIN_RANGE,
                        hi: SENSOR_GAIN_RANGE,
                    },
                    FitParam {
                        name: offset_name(name),
                        unit,
                        nominal: 0.0,
                        lo: -half,
                        hi: half,
                    },
                ],
                same_physics_as: vec![],
                resembles: format!(
                    "an error of the model that scales or shifts {name} and leaves the other \
                     signals alone"
                ),
            }
        })
        .collect()
}

/// A found effect is a trace in the data that the effect explains; causes outside the
/// catalogue that leave the same trace (the effect's `resembles`) are not ruled out by it, and
/// the engineer is the one who can check them (a sensor's calibration, the route's profile).
fn look_alike_warning(verdict: &str, cands: &[CandidateSpec], top: &str) -> Option<String> {
    let spec = cands.iter().find(|c| c.name == top)?;
    if verdict != "effect" || spec.kind != "effect" || spec.resembles.trim().is_empty() {
        return None;
    }
    Some(format!(
        "{top} explains the record, but so could causes outside the catalogue that leave the \
         same trace: {}. Rule them out before taking {top} as the cause",
        spec.resembles.trim()
    ))
}

/// The note for a "none" verdict whose top candidate is significant and explains at least
/// [`MIN_EXPLAINED`] of the held-out residual inside its own acting windows: the record-wide
/// rules may have missed an effect that acts in a small part of a long record. A parameter is
/// never judged by its windows, so for one the note says instead what a fit inside the
/// tolerance is (a mismatch that moved an event), and a parameter beyond it gets none.
fn local_effect_hint(verdict: &str, top: &FitOut) -> Option<String> {
    let d = &top.detail;
    // (A NaN share, no windows, gives no hint.)
    let explains_its_windows = d.explained_in_windows >= MIN_EXPLAINED;
    if verdict != "none" || !d.significant || !explains_its_windows {
        return None;
    }
    let spans: Vec<String> = top
        .ranked
        .windows
        .iter()
        .map(|w| format!("{:.1}-{:.1} s", w[0], w[1]))
        .collect();
    if top.ranked.kind == "parameter" {
        if beyond_tolerance(&top.ranked, d) {
            return None;
        }
        let offsets: Vec<String> = relative_offsets(&top.ranked, d)
            .filter_map(|(n, rel)| Some(format!("{n} {:+.2} %", 100.0 * rel?)))
            .collect();
        return Some(format!(
            "verdict none; the top candidate {} is significant (p = {:.1e}) but fitted inside the \
             +-{:.0} % that every fit allows its parameters ({}): a mismatch, not a mis-set \
             parameter. It explains {:.0} % of the held-out residual where it acts ({}): the \
             closed loop's events there (a gear shift, an engine start) move with mismatches this \
             small",
            top.ranked.candidate,
            top.ranked.p_value,
            100.0 * PARAMETER_TOLERANCE,
            offsets.join(", "),
            100.0 * d.explained_in_windows,
            spans.join(", "),
        ));
    }
    Some(format!(
        "verdict none, but the top candidate {} is significant (p = {:.1e}) and explains {:.0} % \
         of the held-out residual inside the windows where it acts ({}), {:.0} % of the whole \
         record: it may act only there. Diagnosing a record that ends soon after one of these \
         windows lets the rules judge it where it acts",
        top.ranked.candidate,
        top.ranked.p_value,
        100.0 * d.explained_in_windows,
        spans.join(", "),
        100.0 * top.ranked.explained_fraction,
    ))
}

/// A first-order sensor lag with time constant `tau` [s] on samples at times `t` (exact
/// discretisation of the lag for a signal held over each interval; NaN samples pass through
/// and do not disturb the state).
pub fn sensor_lag(t: &[f64], x: &[f64], tau: f64) -> Vec<f64> {
    if tau <= 0.0 {
        return x.to_vec();
    }
    let mut y = f64::NAN;
    let mut out = Vec::with_capacity(x.len());
    // A logger's time base is nearly uniform: the factor of the last interval serves the next
    // one of the same length (the same value, without an exp per sample).
    let (mut last_dt, mut last_gain) = (f64::NAN, f64::NAN);
    for (i, &v) in x.iter().enumerate() {
        if !v.is_finite() {
            out.push(v);
            continue;
        }
        if y.is_finite() && i > 0 {
            let dt = (t[i] - t[i - 1]).max(0.0);
            if dt != last_dt {
                (last_dt, last_gain) = (dt, 1.0 - (-dt / tau).exp());
            }
            y += last_gain * (v - y);
        } else {
            y = v;
        }
        out.push(y);
    }
    out
}

/// Where the fitted candidate changes the simulated signals by more than 3 noise sigmas.
fn acting_windows(t: &[f64], pb: &Problem, sim0: &SimTraces, sim1: &SimTraces) -> Vec<[f64; 2]> {
    let n = t.len();
    let mut d = vec![0.0f64; n];
    for (name, _, sigma) in &pb.signals {
        let (Some(a), Some(b)) = (sim0.at_times(name, t), sim1.at_times(name, t)) else {
            continue;
        };
        for i in 0..n {
            let x = ((b[i] - a[i]) / sigma).abs();
            if x.is_finite() {
                d[i] = d[i].max(x);
            }
        }
    }
    // 1 s centred moving average.
    let mut pre = vec![0.0; n + 1];
    for i in 0..n {
        pre[i + 1] = pre[i] + d[i];
    }
    let (mut lo, mut hi) = (0, 0);
    let mut s = vec![0.0; n];
    for i in 0..n {
        while t[lo] < t[i] - 0.5 {
            lo += 1;
        }
        while hi < n && t[hi] <= t[i] + 0.5 {
            hi += 1;
        }
        s[i] = (pre[hi] - pre[lo]) / (hi - lo).max(1) as f64;
    }
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for i in 0..n {
        if s[i] > 3.0 {
            match runs.last_mut() {
                Some(r) if t[i] - t[r.1] <= 2.0 => r.1 = i,
                _ => runs.push((i, i)),
            }
        }
    }
    let mut w: Vec<(f64, [f64; 2])> = runs
        .into_iter()
        .filter(|&(a, b)| t[b] - t[a] >= 1.0)
        .map(|(a, b)| {
            let strength: f64 = s[a..=b].iter().sum();
            (strength, [t[a], t[b]])
        })
        .collect();
    w.sort_by(|a, b| b.0.total_cmp(&a.0));
    w.truncate(12);
    let mut out: Vec<[f64; 2]> = w.into_iter().map(|x| x.1).collect();
    out.sort_by(|a, b| a[0].total_cmp(&b[0]));
    out
}

/// Run the diagnosis (and `--apply`).
pub fn diagnose(o: &DiagnoseOptions) -> Result<DiagnoseOutcome, String> {
    let mut warnings = Vec::new();
    let progress = Progress::new(o.progress, "diagnose");
    if let Some(h) = o.step {
        if !(h.is_finite() && h > 0.0) {
            return Err(format!(
                "--step {h}: the communication step must be a positive number of seconds"
            ));
        }
        if o.system.is_none() {
            warnings.push(format!(
                "--step {h} is ignored: a lone FMU replays the record on its own times"
            ));
        }
    }
    // Unpack once; every worker instantiates from the folder.
    let _tmp;
    let dir: PathBuf = if o.system.is_some() {
        PathBuf::new()
    } else if o.fmu.is_dir() {
        o.fmu.clone()
    } else {
        if !o.fmu.exists() {
            return Err(format!("{}: no such FMU", o.fmu.display()));
        }
        let d = TempDir::new("diagnose-fmu")?;
        extract(&o.fmu, &d.path, Limits::default())?;
        let p = d.path.clone();
        _tmp = d;
        p
    };
    // Baseline comparison (metrics, failing windows, traces for the report).
    let copts = CompareOptions {
        model: match &o.system {
            Some(p) => ModelSource::System(p.clone()),
            None => ModelSource::Fmu(dir.clone()),
        },
        measurements: o.measurements.clone(),
        sets: o.sets.clone(),
        step: o.step.filter(|_| o.system.is_some()),
        jacobi: o.jacobi,
        time_shift_s: o.time_shift_s,
        progress: false,
        windows: WindowOptions::default(),
        road_load: None,
        ignore_unit_slips: o.ignore_unit_slips,
    };
    progress.stage("comparing with the nominal model", 0);
    let baseline = compare(&copts)?;
    // Physics fitted to a column in km/h (or with the other sign) would be a confident
    // answer to the wrong question.
    if !baseline.report.unit_slips.is_empty() && !o.ignore_unit_slips {
        return Err(format!(
            "{}: {}; fix the column (or leave it out) before diagnosing, or every candidate \
             would be fitted to a unit error (--ignore-unit-slips goes on regardless)",
            o.measurements.display(),
            baseline.report.unit_slips.join("; ")
        ));
    }
    warnings.extend(baseline.report.warnings.iter().cloned());
    // The model, the measurements read against it, the candidates.
    // The discrete outputs among the compared columns (a gear, a flag: no sensor scales them).
    let discrete = |m: &Measurements, var: &dyn Fn(&str) -> Option<bool>| -> Vec<String> {
        m.compared()
            .filter(|c| var(&c.name).unwrap_or(false))
            .map(|c| c.name.clone())
            .collect()
    };
    // Those that move in whole steps (an Integer gear, a Boolean flag).
    let whole_steps = |v: &crate::runner::fmu::VarDesc| v.ty != VarType::Real;
    let mut time_only: Vec<String> = Vec::new();
    let (m, mut cands, nuisance, record, discrete, stepped) = match &o.system {
        None => {
            let fmu = Fmu::load(&dir, "diagnose", false)?;
            let m = super::compare::read_record(
                &o.measurements,
                &super::compare::fmu_classifier(&fmu),
                o.time_shift_s,
            )?;
            let d = discrete(&m, &|n| fmu.md.var(n).map(super::synth::is_discrete));
            let st = discrete(&m, &|n| fmu.md.var(n).map(whole_steps));
            (
                m,
                candidates(&fmu.md, &o.sets),
                parameter_candidates(&fmu.md, &o.sets),
                vec![],
                d,
                st,
            )
        }
        Some(path) => {
            let (decl, mds) = system_descriptions(path)?;
            let m = super::compare::read_record(
                &o.measurements,
                &system_classifier(&decl, &mds),
                o.time_shift_s,
            )?;
            let (c, n) = system_candidates(&decl, &mds, &o.sets);
            time_only = super::compare::time_only_signals(&mds);
            let record: Vec<String> = m.compared().map(|c| c.name.clone()).collect();
            let var = |n: &str| {
                let (comp, v) = n.split_once('.')?;
                let md = &mds.iter().find(|(c, _)| c == comp)?.1;
                md.var(v).cloned()
            };
            let d = discrete(&m, &|n| var(n).map(|v| super::synth::is_discrete(&v)));
            let st = discrete(&m, &|n| var(n).map(|v| whole_steps(&v)));
            (m, c, n, record, d, st)
        }
    };
    let model = match &o.system {
        None => Model::Fmu(&dir),
        Some(p) => Model::System(p, &record, o.step, o.jacobi),
    };
    let mut first = Runner::new(&model);
    let sim0 = first.run(&m, &o.sets)?;
    // Fitted signals and their noise.
    let compared: Vec<&measurements::Column> = m
        .compared()
        .filter(|c| sim0.column(&c.name).is_some())
        .collect();
    if compared.is_empty() {
        return Err(format!(
            "{}: no column names an output of the model; nothing to diagnose",
            m.file
        ));
    }
    let all_acc = compared.iter().all(|c| is_acc(&c.name));
    // A signal of time alone (the driver's cycle speed) moves with no candidate; fitted, an
    // exact one is weighed by the floor, and a clock a step off would put its residual,
    // the same for every candidate, into every test's noise.
    let clocked: Vec<&str> = compared
        .iter()
        .filter(|c| time_only.contains(&c.name))
        .map(|c| c.name.as_str())
        .collect();
    let all_clock = clocked.len() == compared.len();
    if !clocked.is_empty() && !all_clock {
        warnings.push(format!(
            "{} depend{} on time alone, which no candidate changes: compared (the lag checks the \
             record's clock), not fitted",
            clocked.join(", "),
            if clocked.len() == 1 { "s" } else { "" }
        ));
    }
    let chosen: Vec<&measurements::Column> = compared
        .iter()
        .copied()
        .filter(|c| all_acc || !is_acc(&c.name))
        .filter(|c| all_clock || !time_only.contains(&c.name))
        .collect();
    if chosen.is_empty() {
        return Err(format!(
            "{}: every compared column is accumulated or depends on time alone ({}); nothing a \
             candidate could be fitted to: log a speed, an acceleration or an engine speed",
            m.file,
            compared
                .iter()
                .map(|c| c.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let skipped: Vec<&str> = compared
        .iter()
        .filter(|c| !all_acc && is_acc(&c.name))
        .map(|c| c.name.as_str())
        .collect();
    if !skipped.is_empty() {
        warnings.push(format!(
            "accumulated signals are compared but not fitted (they integrate the same errors): {}",
            skipped.join(", ")
        ));
    }
    let mut signals = Vec::new();
    let mut noise_free = Vec::new();
    for c in &chosen {
        let s = sim0.at_times(&c.name, &m.time).unwrap();
        let r: Vec<f64> = s.iter().zip(&c.values).map(|(a, b)| a - b).collect();
        let range = {
            let v: Vec<f64> = c.values.iter().copied().filter(|x| x.is_finite()).collect();
            v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min)
        };
        let floor = 1e-6 * range.abs();
        let estimated = noise_sigma(&r);
        let sigma = if stepped.contains(&c.name) {
            // A signal in whole steps agrees with the model sample for sample or by a step:
            // its sample-to-sample scatter is zero and says nothing of its precision. Its
            // quantisation, a uniform step of 1, has the standard deviation 1 / sqrt(12): a
            // gear a sample early then weighs what a 3.5 sigma error does, not a million.
            estimated.max(1.0 / 12f64.sqrt())
        } else {
            if estimated <= floor {
                noise_free.push(c.name.clone());
            }
            estimated.max(floor).max(1e-12)
        };
        signals.push((c.name.clone(), c.values.clone(), sigma));
    }
    if !noise_free.is_empty() {
        warnings.push(format!(
            "{} show{} no scatter from sample to sample (below 1e-6 of the range): a simulated \
             or digitally logged signal? Weighted as if known to that precision, {} decide{} \
             every fit {} {} in; leave {} out of the record or add the logger's real noise",
            noise_free.join(", "),
            if noise_free.len() == 1 { "s" } else { "" },
            if noise_free.len() == 1 { "it" } else { "they" },
            if noise_free.len() == 1 { "s" } else { "" },
            if noise_free.len() == 1 { "it" } else { "they" },
            if noise_free.len() == 1 { "is" } else { "are" },
            if noise_free.len() == 1 { "it" } else { "them" },
        ));
    }
    let t0 = m.time[0];
    let span = (m.time[m.time.len() - 1] - t0).max(1e-9);
    let train: Vec<bool> = m
        .time
        .iter()
        .map(|t| {
            (((t - t0) / span * BLOCKS as f64).floor() as usize)
                .min(BLOCKS - 1)
                .is_multiple_of(2)
        })
        .collect();
    let mut pb = Problem {
        m: &m,
        signals,
        train: train.clone(),
        base: o.sets.clone(),
        lag0: vec![],
        huber: o.loss.huber_threshold(o.system.is_some()),
    };
    // The nominal model seen through its best sensor lags: the baseline every candidate must
    // beat (a candidate gets no credit for what a lag explains).
    let sampled0 = pb.sampled(&sim0);
    pb.lag0 = (0..pb.signals.len())
        .map(|k| pb.fit_lag(&sampled0[k], k, &[]))
        .collect();
    let pb = pb;
    let r0 = pb.residuals(&sim0, &pb.lag0);
    let mut mask: Vec<Vec<bool>> = r0
        .iter()
        .map(|r| r.iter().map(|x| x.is_finite()).collect())
        .collect();
    let speed = m.compared().find(|c| super::compare::is_speed(&c.name));
    let mut stops_left_out = None;
    let window = o.exclude_stops.window(o.system.is_some());
    if let Some((w, true)) = window {
        check_stop_window(w)?;
    }
    match (window, speed) {
        (None, _) | (Some((_, false)), None) => {}
        (Some((_, true)), None) => {
            return Err(format!(
                "--exclude-stops needs a measured speed column (speed or vehicle_speed) in {}",
                m.file
            ));
        }
        (Some((w, explicit)), Some(speed)) => {
            let near = near_standstill(&m.time, &speed.values, w);
            let out = near.iter().filter(|&&b| b).count();
            if !explicit && out as f64 > AUTO_EXCLUDE_STOPS_MAX_SHARE * m.time.len() as f64 {
                warnings.push(format!(
                    "more than {:.0} % of the samples of {} lie within {w} s of a standstill (measured {} below {STOP_SPEED_M_S} m/s): every sample is kept (--exclude-stops {w} leaves them out anyway)",
                    100.0 * AUTO_EXCLUDE_STOPS_MAX_SHARE,
                    m.file,
                    speed.name
                ));
            } else {
                for mk in mask.iter_mut() {
                    for (x, &b) in mk.iter_mut().zip(&near) {
                        *x &= !b;
                    }
                }
                if mask.iter().all(|mk| !mk.iter().any(|&x| x)) {
                    return Err(format!(
                        "--exclude-stops {w}: every sample of {} lies within {w} s of a standstill",
                        m.file
                    ));
                }
                stops_left_out = Some(StopsLeftOut {
                    window_s: w,
                    speed_signal: speed.name.clone(),
                    samples_left_out: out,
                    samples: m.time.len(),
                });
                if out > 0 {
                    warnings.push(format!(
                        "{out} of {} samples within {w} s of a standstill (measured {} below {STOP_SPEED_M_S} m/s) are left out of the fits and tests (--exclude-stops off keeps them)",
                        m.time.len(),
                        speed.name
                    ));
                }
            }
        }
    }
    if o.sensors {
        cands.extend(sensor_candidates(&pb, &baseline).into_iter().filter(|c| {
            !discrete
                .iter()
                .any(|d| *c.name == super::sensor::candidate_name(d))
        }));
    }
    if !o.candidates.is_empty() {
        if let Some(bad) = o
            .candidates
            .iter()
            .find(|n| !cands.iter().any(|c| &c.name == *n))
        {
            let all: Vec<&str> = cands.iter().map(|c| c.name.as_str()).collect();
            return Err(format!(
                "--candidates: '{bad}' is not a candidate of this model as configured ({})",
                all.join(", ")
            ));
        }
        cands.retain(|c| o.candidates.contains(&c.name));
    }
    if cands.is_empty() {
        warnings.push("the model has no candidate effect or parameter".into());
    }
    // Sensitivities of the residual to each parameter candidate's small mismatch, by a secant
    // over the tolerance (one simulation each), for the mismatch coordinates of every fit.
    let mut sens = Vec::new();
    let mut nuisance_params = Vec::new();
    if o.mismatches {
        progress.stage("sensitivities to the small mismatches", nuisance.len());
    }
    for n in nuisance.iter().filter(|_| o.mismatches) {
        let r = mismatch_sensitivity(&pb, &mut first, &o.sets, n, 0.0, &pb.lag0, &r0);
        progress.done(&n.name);
        match r {
            Ok(sj) => {
                sens.push(sj);
                nuisance_params.push(n.clone());
            }
            Err(e) => warnings.push(format!("mismatch of {} not fitted: {e}", n.name)),
        }
    }
    let nuisance = Nuisance {
        params: nuisance_params,
        sens,
    };
    let aliases = aliased_pairs(&nuisance.params, &nuisance.sens);
    // The null: the nominal model with its small mismatches and sensor lags fitted.
    let null_spec = CandidateSpec {
        name: "nominal model within the parameter tolerance".into(),
        kind: "null",
        switch: vec![],
        params: vec![],
        same_physics_as: vec![],
        resembles: String::new(),
    };
    let nominal_start = Start::nominal(&pb.lag0, nuisance.params.len());
    let heldout_nominal = pb.ssr(&r0, &mask, false).0;
    let ctx0 = FitContext {
        nuisance: &nuisance,
        start: &nominal_start,
        r0: &r0,
        mask: &mask,
        sim0: &sim0,
        null_residual: None,
    };
    progress.stage("fitting the null (mismatches and sensor lags)", 0);
    let (null, start, null_residual) = match fit_candidate(&pb, &mut first, &null_spec, &ctx0) {
        Ok(f) => {
            let d = &f.detail;
            let start = Start {
                lags: lags_of_fit(&pb, &f),
                mismatches: nuisance
                    .params
                    .iter()
                    .map(|p| d.mismatches.get(&p.name).copied().unwrap_or(0.0))
                    .collect(),
            };
            (d.heldout_ssr.min(heldout_nominal), start, f.residual)
        }
        Err(e) => {
            warnings.push(format!(
                "the null fit failed ({e}); the nominal model is the null"
            ));
            (
                heldout_nominal,
                Start::nominal(&pb.lag0, nuisance.params.len()),
                None,
            )
        }
    };
    let ctx = FitContext {
        start: &start,
        null_residual: Some(null_residual.as_deref().unwrap_or(&r0)),
        ..ctx0
    };
    drop(first);
    let k = cands.len().max(1) as f64;
    // A candidate that moves no fitted signal is not fitted: no test can find it, and its fit
    // would show the null's figures under its name. It still counts in k (the thresholds stay
    // those of every candidate considered).
    progress.stage("probing which candidates act on the record", cands.len());
    let reference = pb.sampled(&sim0);
    let acting = on_workers(
        &model,
        cands.len(),
        o.threads,
        &progress,
        |i| cands[i].name.clone(),
        |runner, i| acts_on_record(&pb, runner, &cands[i], &reference),
    );
    let mut not_acting = Vec::new();
    let mut kept = Vec::new();
    for (c, acts) in cands.into_iter().zip(acting) {
        if acts.unwrap_or(true) {
            kept.push(c);
        } else {
            not_acting.push(c.name);
        }
    }
    cands = kept;
    if !not_acting.is_empty() {
        warnings.push(format!(
            "{} move no fitted signal of this record, switched on or anywhere in their ranges \
             (by less than {NOT_ACTING_SIGMA:e} noise sigmas on every sample), and are left out \
             of the ranking (`not_acting` in diagnosis.json): a record that logs the signals \
             they act on, or the operating points where they act, can test them",
            not_acting.join(", ")
        ));
    }
    let mut fits: Vec<FitOut> = Vec::new();
    progress.stage("fitting the candidates", cands.len());
    for (c, r) in cands
        .iter()
        .zip(fit_all(&pb, &model, &cands, &ctx, o.threads, &progress))
    {
        match r {
            Ok(f) => fits.push(f),
            Err(e) => warnings.push(format!("candidate {}: {e}", c.name)),
        }
    }
    for f in fits.iter_mut() {
        let d = &mut f.detail;
        let np = f.ranked.parameters.len().max(1) as f64;
        let (h1, nh, ne) = (
            d.heldout_ssr,
            d.heldout_samples as f64,
            d.heldout_effective_samples,
        );
        let fstat = if h1 > 0.0 && nh > 0.0 {
            (null - h1) / np / (h1 / nh) * (ne / nh)
        } else {
            0.0
        };
        d.heldout_ssr_null = null;
        d.f_statistic = fstat;
        d.removed_beyond_tolerance_sigma = ((null - h1).max(0.0) / nh.max(1.0)).sqrt();
        f.ranked.p_value = f_sf(fstat, np, ne.max(1.0));
        d.significant = f.ranked.p_value < o.alpha / k;
        (d.material, d.material_where_acting) = materiality(&f.ranked, d);
    }
    fits.sort_by(|a, b| {
        let key = |f: &FitOut| {
            if f.ranked.explained_fraction.is_finite() {
                f.ranked.explained_fraction
            } else {
                f64::MIN
            }
        };
        key(b).total_cmp(&key(a))
    });
    // An effect that is the top parameter by another name comes first when the data cannot
    // tell their fits apart.
    if let Some((top, rest)) = fits.split_first() {
        let ratio =
            top.detail.heldout_samples as f64 / top.detail.heldout_effective_samples.max(1.0);
        let ranked: Vec<(&str, &str)> = fits
            .iter()
            .map(|f| (f.ranked.candidate.as_str(), f.ranked.kind.as_str()))
            .collect();
        let no_names: &[String] = &[];
        let same = |name: &str| {
            cands
                .iter()
                .find(|c| c.name == name)
                .map_or(no_names, |c| c.same_physics_as.as_slice())
        };
        let finding = |f: &FitOut| f.detail.significant && f.detail.material;
        // Tied: the data cannot tell the fits apart, and the effect is a finding whenever the
        // parameter is one (so the verdict never falls to "none" by the swap).
        let tied = |i: usize| {
            let f = &rest[i - 1];
            (finding(f) || !finding(top)) && vuong_z(&top.heldout, &f.heldout, ratio) < VUONG_Z
        };
        if let Some(i) = same_physics_first(&ranked, same, tied) {
            let (param, effect) = (&top.ranked, &fits[i].ranked);
            let fitted = param.parameters.values().next().map_or(String::new(), |e| {
                format!(" (fitted {:.4} {})", e.value, e.unit)
            });
            warnings.push(format!(
                "{} is the same physics as the parameter {}{}: the model uses only their sum, \
                 and the held-out data cannot tell the two fits apart, so the catalogue's effect \
                 is ranked first and the parameter follows it",
                effect.candidate, param.candidate, fitted
            ));
            // The effect to the top, the others (the parameter first) one place down.
            fits[..=i].rotate_right(1);
        }
    }
    // A sensor's calibration comes after a physical candidate the data cannot tell from it.
    let by_name: Vec<&str> = fits.iter().map(|f| f.ranked.candidate.as_str()).collect();
    let sensor_tied = |i: usize| {
        let (top, f) = (&fits[0], &fits[i]);
        let finding = |f: &FitOut| f.detail.significant && f.detail.material;
        let ratio =
            top.detail.heldout_samples as f64 / top.detail.heldout_effective_samples.max(1.0);
        f.ranked.explained_fraction.is_finite()
            && (finding(f) || !finding(top))
            && vuong_z(&top.heldout, &f.heldout, ratio) < VUONG_Z
    };
    if let Some(i) = physical_before_sensor(&by_name, sensor_tied) {
        let (sensor, physical) = (&fits[0].ranked.candidate, &fits[i].ranked.candidate);
        warnings.push(format!(
            "{physical} explains the record as well as {sensor} does (the held-out data cannot \
             tell their fits apart), so the model's physics is ranked first and the sensor \
             follows it; a check of the sensor's calibration tells the two apart"
        ));
        fits[..=i].rotate_right(1);
    }
    let mut verdict = verdict_of(&fits);
    // Which of the others the held-out data cannot tell from the top.
    let mut indistinguishable = tied_with_top(&mut fits, &verdict);
    // Parameters that act only in combination with the top one: the order between them is
    // arbitrary, so the diagnosis names them with it, whatever the verdict.
    let aliases_of_top_of = |fits: &[FitOut]| -> Vec<String> {
        fits.first()
            .filter(|t| t.ranked.kind == "parameter")
            .map(|t| {
                aliases_of(&aliases, &t.ranked.candidate)
                    .map(str::to_string)
                    .collect()
            })
            .unwrap_or_default()
    };
    let mut aliases_of_top = aliases_of_top_of(&fits);
    if let Some(top) = fits.first().filter(|_| !aliases_of_top.is_empty()) {
        warnings.push(format!(
            "{} moves every compared sample exactly as {} does (their sensitivities agree to \
             {ALIAS_TOLERANCE:e} relative): the record constrains only their combination (a \
             product such as drag coefficient x frontal area), so which of them is ranked \
             first is arbitrary, and a fitted change of one is the same change of the other",
            aliases_of_top.join(", "),
            top.ranked.candidate
        ));
    }
    if let Some(w) = fits
        .first()
        .and_then(|top| look_alike_warning(&verdict, &cands, &top.ranked.candidate))
    {
        warnings.push(w);
    }
    // Nothing in the catalogue explains the record: a failing signal that a sensor's scale or
    // offset would explain is the lead the engineer can follow. Judged against the null (the
    // nominal model with its small mismatches and sensor lags fitted), since the nominal
    // model's own mismatches leave errors close to a scale.
    if verdict == "none" {
        if let Some(r) = null_residual.as_deref() {
            warnings.extend(sensor_calibration_hints(&pb, r, &baseline));
        }
    }
    if let Some(hint) = fits
        .first()
        .and_then(|top| local_effect_hint(&verdict, top))
    {
        warnings.push(hint);
    }
    // A significant parameter fitted at the end of its candidate range wants a value beyond.
    for f in fits.iter().take(3).filter(|f| f.detail.significant) {
        let spec = cands.iter().find(|c| c.name == f.ranked.candidate);
        if let Some(w) = spec.and_then(|c| {
            range_end_warning(c, &f.ranked).or_else(|| sensor_range_end_warning(c, &f.ranked))
        }) {
            warnings.push(w);
        }
    }
    if let Some(w) = fits
        .first()
        .and_then(|top| lag_bound_warning(&top.ranked.candidate, &top.detail.sensor_lags_s))
    {
        warnings.push(w);
    }
    if let Some(w) = fits.first().and_then(|top| {
        let r = top.detail.gain_ridge.as_ref()?;
        Some(gain_ridge_warning(&top.ranked.candidate, r))
    }) {
        warnings.push(w);
    }
    // Every fit was judged on a real run; how far its linearised mismatches were off says
    // whether the search ended near the real optimum (`--apply` refines the mismatches then).
    if let Some(top) = fits.first() {
        let d = &top.detail;
        let promised = d.train_ssr_linearised + d.heldout_ssr_linearised;
        if d.real_run_ssr > LINEARISATION_WARN_RATIO * promised {
            warnings.push(format!(
                "the fit of {} solves the small mismatches linearly around its runs: they \
                 promised a loss of {:.0} noise variances over every sample, the better of \
                 its real runs gives {:.0} ({:.1}x). In a closed loop an event that moves with \
                 a mismatch (an engine start, a gear shift) does this. The verdict rests on \
                 the real run, so the fit may lie off the real optimum and understate the \
                 candidate",
                top.ranked.candidate,
                promised,
                d.real_run_ssr,
                d.real_run_ssr / promised.max(f64::MIN_POSITIVE)
            ));
        }
    }
    // A closed loop's fitted values carry an error the intervals do not: the controllers'
    // shifts and engine starts move with every parameter, so the loss is faceted and the
    // search can stop short of its optimum (README, "Closed-loop intervals fall short"). A
    // sensor's map moves no event: its loss is smooth.
    if let Some(top) = fits.first().filter(|t| {
        o.system.is_some()
            && verdict != "none"
            && !t.ranked.parameters.is_empty()
            && !super::sensor::is_sensor(&t.ranked.candidate)
    }) {
        warnings.push(closed_loop_interval_warning(&top.ranked.candidate));
    }
    // A finding that leaves more than the noise: is a second cause beside it?
    let mut second: Option<(SecondCause, FitOut)> = None;
    if let Some(top) = fits.first().filter(|_| verdict != "none") {
        let counts: Vec<usize> = pb
            .ssr_by_signal(&r0, &mask, false)
            .iter()
            .map(|x| x.1)
            .collect();
        let (at, worst) =
            worst_signal(&left_by_signal(&top.heldout, &counts)).unwrap_or((0, f64::NEG_INFINITY));
        let top_spec = cands.iter().find(|c| c.name == top.ranked.candidate);
        if let (Some(top_spec), true) = (top_spec, worst >= SECOND_CAUSE_MIN_LEFT) {
            // Every other candidate, significant alone or not, whatever its rank: in a
            // replayed ParallelHev record that lacked its battery resistance the mass 8 % high
            // was 5th and not significant alone (p = 0.06), and beside a mass 15 % high a
            // half-shaft compliance was 7th.
            let skip: Vec<&str> = std::iter::once(top.ranked.candidate.as_str())
                .chain(aliases_of_top.iter().map(String::as_str))
                .chain(indistinguishable.iter().map(String::as_str))
                .collect();
            let partners = pair_partners(&fits, &cands, top_spec, &skip);
            let pairs: Vec<CandidateSpec> = partners
                .iter()
                .map(|x| pair_spec(top_spec, &top.ranked, x))
                .collect();
            progress.stage(
                &format!("second causes beside {}", top.ranked.candidate),
                pairs.len(),
            );
            let pair_fits = fit_all(&pb, &model, &pairs, &ctx, o.threads, &progress);
            let tried: Vec<String> = partners.iter().map(|c| c.name.clone()).collect();
            let k = tried.len().max(1) as f64;
            // A pair against its first member alone: a second cause when it passes the
            // tests of a finding at alpha / (pairs tried).
            let judge = |x: &CandidateSpec, first: &FitOut, f: &FitOut, k: f64| {
                let (p, explained, removed, sig) = judge_pair(
                    &first.heldout,
                    &f.heldout,
                    &counts,
                    x.params.len(),
                    f.detail.heldout_effective_samples,
                );
                // A parameter refitted within the tolerance is a mismatch, not a cause.
                let beyond = x.kind != "parameter"
                    || x.params.iter().any(|q| {
                        f.ranked.parameters.get(&q.name).is_some_and(|e| {
                            q.nominal == 0.0
                                || (e.value / q.nominal - 1.0).abs() > PARAMETER_TOLERANCE
                        })
                    });
                let finding = p < o.alpha / k
                    && explained >= MIN_EXPLAINED
                    && removed >= MIN_REMOVED_SIGMA
                    && beyond;
                finding.then(|| SecondCause {
                    candidate: x.name.clone(),
                    kind: x.kind.to_string(),
                    with: first.ranked.candidate.clone(),
                    p_value: p,
                    explained_fraction_of_left: explained,
                    removed_sigma: removed,
                    signal: pb.signals[sig].0.clone(),
                    parameters: f.ranked.parameters.clone(),
                    tried: tried.clone(),
                    also_beside: vec![],
                })
            };
            let keep = |second: &mut Option<(SecondCause, FitOut)>,
                        cause: Option<SecondCause>,
                        f: FitOut| {
                let better = second
                    .as_ref()
                    .is_none_or(|(_, g)| f.detail.heldout_ssr < g.detail.heldout_ssr);
                if let (Some(cause), true) = (cause, better) {
                    *second = Some((cause, f));
                }
            };
            for ((x, r), name) in partners.iter().zip(pair_fits).zip(&tried) {
                match r {
                    Ok(f) => keep(&mut second, judge(x, top, &f, k), f),
                    Err(e) => {
                        warnings.push(format!("{} beside {}: {e}", name, top.ranked.candidate))
                    }
                }
            }
            // The top may be one of several candidates the held-out data cannot tell apart
            // (a constant loss and a rolling force): the second cause is then also fitted
            // beside each of the others, and the best pair goes on. In a replayed ParallelHev
            // record lacking a driveline loss and the battery resistance, rolling_f0 was on
            // top, tied with the loss; beside it the resistance was the second cause, but the
            // pair left the vehicle speed at four noise sigmas.
            if let Some(x) = second
                .as_ref()
                .and_then(|(sc, _)| cands.iter().find(|c| c.name == sc.candidate))
            {
                let firsts: Vec<(&FitOut, &CandidateSpec)> = indistinguishable
                    .iter()
                    .filter(|n| !super::sensor::is_sensor(n))
                    .filter_map(|n| {
                        let f = fits.iter().find(|f| f.ranked.candidate == *n)?;
                        let c = cands.iter().find(|c| c.name == *n)?;
                        apart(c, x).then_some((f, c))
                    })
                    .collect();
                let specs: Vec<CandidateSpec> = firsts
                    .iter()
                    .map(|(f, c)| pair_spec(c, &f.ranked, x))
                    .collect();
                progress.stage(
                    &format!("second causes beside the ties of {}", top.ranked.candidate),
                    specs.len(),
                );
                let tie_fits = fit_all(&pb, &model, &specs, &ctx, o.threads, &progress);
                let k = k + specs.len() as f64;
                for ((first, _), r) in firsts.iter().zip(tie_fits) {
                    match r {
                        Ok(f) => keep(&mut second, judge(x, first, &f, k), f),
                        Err(e) => warnings
                            .push(format!("{} beside {}: {e}", x.name, first.ranked.candidate)),
                    }
                }
                if let Some((sc, _)) = second.as_mut() {
                    sc.also_beside = firsts
                        .iter()
                        .map(|(f, _)| f.ranked.candidate.clone())
                        .collect();
                }
            }
            // Neither the top nor a candidate tied with it explains the record beside a second
            // cause: the top may itself stand in for the two causes. A record with a drag area
            // 21 % high and compliant half-shafts on a highway section put a rolling force on
            // top (it takes the drag's share of the resistance) and the compliance last; the
            // top's pairs left the wheel speed at 9.5 noise variances. So a lone FMU's
            // diagnosis then also fits pairs led by the next findings of the ranking, and a
            // pair that leaves less than SECOND_CAUSE_MIN_LEFT on every signal, where the top's
            // best leaves more, is the second cause (and its lead goes to the top below). Not
            // for a closed loop: each of its fits runs the loop, and its faceted loss leaves
            // more than the noise for right causes too.
            let still_left = |h: &[f64]| {
                worst_signal(&left_by_signal(h, &counts)).map_or(f64::INFINITY, |x| x.1)
            };
            let top_left = still_left(second.as_ref().map_or(&top.heldout, |s| &s.1.heldout));
            if o.system.is_none() && top_left >= SECOND_CAUSE_MIN_LEFT {
                let used: Vec<&str> = std::iter::once(top.ranked.candidate.as_str())
                    .chain(indistinguishable.iter().map(String::as_str))
                    .chain(aliases_of_top.iter().map(String::as_str))
                    .collect();
                let leads: Vec<(&FitOut, &CandidateSpec)> = fits[1..]
                    .iter()
                    .filter(|f| f.detail.significant && f.detail.material)
                    .filter(|f| {
                        let n = f.ranked.candidate.as_str();
                        !used.contains(&n) && !super::sensor::is_sensor(n)
                    })
                    .filter_map(|f| Some((f, cands.iter().find(|c| c.name == f.ranked.candidate)?)))
                    .take(WIDER_PAIR_LEADS)
                    .collect();
                let mut meta: Vec<(&FitOut, &CandidateSpec)> = Vec::new();
                let mut specs: Vec<CandidateSpec> = Vec::new();
                for (k_lead, (lf, lc)) in leads.iter().enumerate() {
                    // The top's pairs were fitted above, and a pair of two leads once.
                    let skip: Vec<&str> = leads[..=k_lead]
                        .iter()
                        .map(|(g, _)| g.ranked.candidate.as_str())
                        .chain(std::iter::once(top.ranked.candidate.as_str()))
                        .collect();
                    for c in pair_partners(&fits, &cands, lc, &skip) {
                        specs.push(pair_spec(lc, &lf.ranked, c));
                        meta.push((lf, c));
                    }
                }
                progress.stage("pairs led by the next findings", specs.len());
                let wide_fits = fit_all(&pb, &model, &specs, &ctx, o.threads, &progress);
                let k = k + specs.len() as f64;
                let mut best: Option<(SecondCause, FitOut)> = None;
                for ((lf, c), r) in meta.iter().zip(wide_fits) {
                    match r {
                        Ok(f) => keep(&mut best, judge(c, lf, &f, k), f),
                        Err(e) => {
                            warnings.push(format!("{} beside {}: {e}", c.name, lf.ranked.candidate))
                        }
                    }
                }
                let led: Vec<String> = leads
                    .iter()
                    .map(|(f, _)| f.ranked.candidate.clone())
                    .collect();
                let top_best_ssr = second
                    .as_ref()
                    .map_or(top.detail.heldout_ssr, |s| s.1.detail.heldout_ssr);
                match best {
                    Some((sc, f))
                        if still_left(&f.heldout) < SECOND_CAUSE_MIN_LEFT
                            && f.detail.heldout_ssr < top_best_ssr =>
                    {
                        warnings.push(format!(
                            "{} and the candidates tied with it leave {top_left:.1} noise \
                             variances per held-out sample on some signal beside every second \
                             cause tried; fitted as pairs led by the next findings ({}), {} \
                             and {} leave {:.1}: the pair explains the record, and {} stood in \
                             for it",
                            top.ranked.candidate,
                            led.join(", "),
                            sc.with,
                            sc.candidate,
                            still_left(&f.heldout),
                            top.ranked.candidate
                        ));
                        second = Some((sc, f));
                    }
                    _ if !specs.is_empty() => warnings.push(format!(
                        "pairs led by the next findings ({}) were fitted too, as the top's pairs \
                         leave {top_left:.1} noise variances per held-out sample; none leaves \
                         less than {SECOND_CAUSE_MIN_LEFT} on every signal",
                        led.join(", ")
                    )),
                    _ => {}
                }
            }
            if let Some((sc, f)) = &second {
                let names: Vec<&str> = pb.signals.iter().map(|s| s.0.as_str()).collect();
                warnings.extend(third_cause_warning(
                    &format!("{} and {}", sc.with, sc.candidate),
                    &left_by_signal(&f.heldout, &counts),
                    &names,
                ));
            } else {
                warnings.push(format!(
                    "{} leaves {:.1} noise variances per held-out sample on {} (a right cause \
                     leaves about one); no candidate fitted beside it explains that ({}): the \
                     missing physics may be outside the catalogue",
                    top.ranked.candidate,
                    worst,
                    pb.signals[at].0,
                    if tried.is_empty() {
                        "no significant candidate to try".to_string()
                    } else {
                        format!("tried {}", tried.join(", "))
                    }
                ));
            }
        }
    }
    // The best pair was found beside a candidate the held-out data cannot tell from the top,
    // not beside the top: alone the two are one explanation, with the second cause that one
    // explains more than the top does beside any candidate, so it leads the ranking (and its
    // kind is the verdict). In a record whose drag area was 21 % high and whose half-shafts
    // were compliant, a rotating inertia 2.5 times nominal topped the ranking, tied with the
    // compliance, and beside the compliance the drag area was the second cause.
    if let Some((with, cause)) = second
        .as_ref()
        .map(|s| (s.0.with.clone(), s.0.candidate.clone()))
    {
        let at = fits.iter().position(|f| f.ranked.candidate == with);
        if let Some(i) = at.filter(|&i| i > 0) {
            let tie = indistinguishable.contains(&with);
            let why = if tie {
                "the held-out data cannot tell the two apart alone, and"
            } else {
                "alone it explains less, but"
            };
            warnings.push(format!(
                "{} is ranked first instead of {}: {why} beside {} it explains the record \
                 better than {} does beside any candidate tried",
                with, fits[0].ranked.candidate, cause, fits[0].ranked.candidate
            ));
            let old_top = fits[0].ranked.candidate.clone();
            fits[..=i].rotate_right(1);
            if let Some((sc, _)) = second.as_mut() {
                // A tie's cause was fitted beside the old top too (its first stage).
                sc.also_beside = if tie { vec![old_top] } else { vec![] };
            }
            verdict = verdict_of(&fits);
            indistinguishable = tied_with_top(&mut fits, &verdict);
            aliases_of_top = aliases_of_top_of(&fits);
            warnings.extend(look_alike_warning(&verdict, &cands, &with));
        }
    }
    let mut runner = Runner::new(&model);
    let mut diagnosis = Diagnosis {
        verdict: verdict.clone(),
        ranking: fits.iter().map(|f| f.ranked.clone()).collect(),
        indistinguishable_from_top: indistinguishable,
        aliases_of_top,
        second_cause: second.as_ref().map(|s| s.0.clone()),
        not_acting,
        apply: None,
    };
    let mut after = None;
    if o.apply {
        match fits.first() {
            None => warnings.push("--apply: no candidate was fitted; nothing to apply".into()),
            Some(top) => {
                let top = second.as_ref().map_or(top, |s| &s.1);
                if verdict == "none" {
                    warnings.push(format!(
                        "--apply: the verdict is none; applied the top-ranked candidate {} all \
                         the same, which is not a significant finding",
                        top.ranked.candidate
                    ));
                }
                progress.stage(&format!("applying {}", top.ranked.candidate), 0);
                let refined = refine_mismatches(&pb, &mut runner, &mask, &nuisance, top);
                let top_sets = refined.as_ref().map_or(&top.sets, |r| &r.sets);
                let mut sets = o.sets.clone();
                sets.extend(top_sets.iter().cloned());
                let a = compare(&CompareOptions {
                    sets: sets.clone(),
                    ..copts.clone()
                })?;
                let mut ap = applied(
                    &baseline,
                    &a,
                    &top.ranked.candidate,
                    top_sets,
                    &top.detail.sensor_lags_s,
                    o,
                );
                ap.mismatches_refined = refined.map(|r| r.report);
                diagnosis.apply = Some(ap);
                after = Some(a);
            }
        }
    }
    progress.finish();
    Ok(DiagnoseOutcome {
        diagnosis,
        details: fits.into_iter().map(|f| f.detail).collect(),
        fitted_signals: pb.signals.iter().map(|s| (s.0.clone(), s.2)).collect(),
        warnings,
        baseline,
        after,
        train,
        huber_threshold_sigma: pb.huber,
        stops_left_out,
    })
}

/// The top candidate's mismatch corrections for `--apply`, refined by a coordinate search on
/// the real SSR over every sample (runs, not the fit's linearisation; the candidate's own
/// parameters and the sensor lags stay as fitted; the held-out judgement is made before and
/// does not see it, and an event in a held-out block counts as much as one in a training
/// block). The fits solve the mismatches linearly around each
/// run. In a closed loop an event's instant can depend on them far from linearly: an engine
/// start that the power management triggers when a slowly rising demand crosses a threshold
/// moved 0.15 s with a rolling-force error of 0.3 %, and that one start was three quarters of
/// the engine-speed error left after applying the right effect. None when no step lowers the
/// SSR.
fn refine_mismatches(
    pb: &Problem,
    runner: &mut Runner,
    mask: &[Vec<bool>],
    nuisance: &Nuisance,
    top: &FitOut,
) -> Option<Refined> {
    let lags = lags_of_fit(pb, top);
    // The candidate's own parameters (a parameter candidate is also a mismatch of the others'
    // fits) stay as fitted.
    let params: Vec<&FitParam> = nuisance
        .params
        .iter()
        .filter(|p| !top.ranked.parameters.contains_key(&p.name))
        .collect();
    if params.is_empty() {
        return None;
    }
    let is_nuisance = |n: &str| params.iter().any(|p| p.name == n);
    let fixed: Vec<(String, String)> = top
        .sets
        .iter()
        .filter(|(n, _)| !is_nuisance(n))
        .cloned()
        .collect();
    let fitted: Vec<f64> = params
        .iter()
        .map(|p| {
            top.sets
                .iter()
                .rev()
                .find(|(n, _)| *n == p.name)
                .and_then(|(_, v)| v.parse::<f64>().ok())
                .filter(|_| p.nominal != 0.0)
                .map_or(0.0, |v| v / p.nominal - 1.0)
        })
        .collect();
    let sets_at = |e: &[f64]| -> Vec<(String, String)> {
        let mut sets = fixed.clone();
        for (p, &x) in params.iter().zip(e) {
            if x != 0.0 {
                sets.push((p.name.clone(), format!("{}", p.nominal * (1.0 + x))));
            }
        }
        sets
    };
    let prior_w = 1.0 / prior_sigma();
    let prior = |e: &[f64]| -> f64 { e.iter().map(|x| (prior_w * x).powi(2)).sum() };
    let mut simulations = 0;
    let mut loss = |e: &[f64], runner: &mut Runner| -> f64 {
        simulations += 1;
        real_run_ssr(pb, runner, mask, &sets_at(e), &lags) + prior(e)
    };
    // The start is the fitted point, whose real run the diagnosis has made already.
    let before = top.detail.real_run_ssr + prior(&fitted);
    if !before.is_finite() {
        return None;
    }
    let (mut e, mut best) = (fitted.clone(), before);
    for step in REFINE_STEPS {
        for j in 0..e.len() {
            let mut tried = None;
            for sign in [1.0, -1.0] {
                let x = (e[j] + sign * step).clamp(-PARAMETER_TOLERANCE, PARAMETER_TOLERANCE);
                if x == e[j] {
                    continue;
                }
                let mut t = e.clone();
                t[j] = x;
                let v = loss(&t, runner);
                if v < best - REFINE_MIN_GAIN && tried.is_none_or(|(_, b)| v < b) {
                    tried = Some((x, v));
                }
            }
            if let Some((x, v)) = tried {
                (e[j], best) = (x, v);
            }
        }
    }
    if best >= before {
        return None;
    }
    Some(Refined {
        sets: sets_at(&e),
        report: MismatchesRefined {
            moved: params
                .iter()
                .zip(fitted.iter().zip(&e))
                .filter(|(_, (a, b))| a != b)
                .map(|(p, (&a, &b))| (p.name.clone(), a, b))
                .collect(),
            ssr_before: before,
            ssr_after: best,
            simulations,
        },
    })
}

fn is_acc(name: &str) -> bool {
    let v = name.rsplit('.').next().unwrap_or(name);
    v == "distance" || is_total(name)
}

fn rms(v: &[f64]) -> f64 {
    let x: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if x.is_empty() {
        return f64::NAN;
    }
    (x.iter().map(|a| a * a).sum::<f64>() / x.len() as f64).sqrt()
}

/// RMSE of `sim` seen through a first-order sensor lag of `lag_s` against `meas`, over the
/// samples where both are finite.
fn rmse_through_lag(t: &[f64], meas: &[f64], sim: &[f64], lag_s: f64) -> Option<f64> {
    let seen = sensor_lag(t, sim, lag_s);
    let r: Vec<f64> = seen
        .iter()
        .zip(meas)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| a - b)
        .collect();
    (!r.is_empty()).then(|| rms(&r))
}

fn applied(
    before: &Outcome,
    after: &Outcome,
    candidate: &str,
    sets: &[(String, String)],
    lags: &BTreeMap<String, f64>,
    o: &DiagnoseOptions,
) -> Applied {
    let mut signals = Vec::new();
    let mut windows = Vec::new();
    for (sb, (name, meas, simb)) in before.report.signals.iter().zip(&before.signals) {
        let Some(ia) = after.signals.iter().position(|s| &s.0 == name) else {
            continue;
        };
        let sa = &after.report.signals[ia];
        let (measa, sima) = (&after.signals[ia].1, &after.signals[ia].2);
        let lag = lags.get(name).copied();
        signals.push(SignalChange {
            signal: name.clone(),
            unit: sb.unit.clone().unwrap_or_default(),
            rmse_before: sb.metrics.rmse,
            rmse_after: sa.metrics.rmse,
            nrmse_before: sb.metrics.nrmse,
            nrmse_after: sa.metrics.nrmse,
            reduction_percent: if sb.metrics.rmse > 0.0 {
                100.0 * (1.0 - sa.metrics.rmse / sb.metrics.rmse)
            } else {
                0.0
            },
            noise_sigma: sb.noise_sigma,
            sensor_lag_s: lag,
            rmse_after_through_lag: lag.and_then(|l| rmse_through_lag(&after.time, measa, sima, l)),
        });
        for w in &sb.windows {
            let idx: Vec<usize> = (0..before.time.len())
                .filter(|&i| before.time[i] >= w.t0 && before.time[i] <= w.t1)
                .collect();
            let rb: Vec<f64> = idx.iter().map(|&i| simb[i] - meas[i]).collect();
            let ra: Vec<f64> = idx.iter().map(|&i| sima[i] - meas[i]).collect();
            windows.push(WindowChange {
                signal: name.clone(),
                t0: w.t0,
                t1: w.t1,
                rms_before: rms(&rb),
                rms_after: rms(&ra),
            });
        }
    }
    let compare_command = compare_command(o, sets);
    Applied {
        candidate: candidate.to_string(),
        sets: sets.to_vec(),
        compare_command,
        signals,
        windows,
        mismatches_refined: None,
    }
}

/// `w` as one word for a POSIX shell: as it is when it holds only characters no shell
/// treats specially, else in single quotes (`sensor(speed).gain=1.04` has parentheses).
fn shell_word(w: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_.:,=/+-@%".contains(c);
    if !w.is_empty() && w.chars().all(plain) {
        w.to_string()
    } else {
        format!("'{}'", w.replace('\'', "'\\''"))
    }
}

/// The `hevfmu compare` that reruns the model as `--apply` did: `o`'s sets and `sets`, and
/// for a system the same step, master and clock.
fn compare_command(o: &DiagnoseOptions, sets: &[(String, String)]) -> String {
    let all: Vec<(String, String)> = o.sets.iter().chain(sets).cloned().collect();
    // The run as the diagnosis made it: the same step, master and clock for a system.
    let mut how = String::new();
    if o.system.is_some() {
        if let Some(h) = o.step {
            how.push_str(&format!(" --step {h}"));
        }
        if o.jacobi {
            how.push_str(" --jacobi");
        }
    }
    if o.time_shift_s != 0.0 {
        how.push_str(&format!(" --time-shift {}", o.time_shift_s));
    }
    if o.ignore_unit_slips {
        how.push_str(" --ignore-unit-slips");
    }
    format!(
        "hevfmu compare {} --measurements {}{}{how} --out DIR",
        match &o.system {
            Some(p) => format!("--system {}", shell_word(&p.display().to_string())),
            None => format!("--fmu {}", shell_word(&o.fmu.display().to_string())),
        },
        shell_word(&o.measurements.display().to_string()),
        all.iter()
            .map(|(k, v)| format!(" --set {}", shell_word(&format!("{k}={v}"))))
            .collect::<String>()
    )
}

/// Write `DIR/diagnosis.json`, `DIR/diagnosis_details.json` and `DIR/report.html`.
pub fn write_outputs(out: &DiagnoseOutcome, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let w = |name: &str, text: String| -> Result<(), String> {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("cannot write {}: {e}", p.display()))
    };
    w(
        "diagnosis.json",
        serde_json::to_string_pretty(&out.diagnosis).map_err(|e| e.to_string())?,
    )?;
    let details = serde_json::json!({
        "fitted_signals": out.fitted_signals.iter()
            .map(|(n, s)| serde_json::json!({"signal": n, "noise_sigma": s})).collect::<Vec<_>>(),
        "blocks": BLOCKS,
        "alpha": ALPHA,
        "min_explained": MIN_EXPLAINED,
        "min_removed_sigma": MIN_REMOVED_SIGMA,
        "loss": match out.huber_threshold_sigma {
            Some(c) => serde_json::json!({"kind": "huber", "threshold_sigma": c}),
            None => serde_json::json!({"kind": "squares"}),
        },
        "stops_left_out": out.stops_left_out,
        "candidates": out.details,
        "warnings": out.warnings,
    });
    w(
        "diagnosis_details.json",
        serde_json::to_string_pretty(&details).map_err(|e| e.to_string())?,
    )?;
    w("report.html", crate::report::diagnose::diagnose_html(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rerun_command_runs_the_model_as_the_diagnosis_did() {
        let o = DiagnoseOptions {
            system: Some(PathBuf::from("sys/hev5 iw.ssp")),
            measurements: PathBuf::from("m.csv"),
            sets: vec![("plant.mass".into(), "1200".into())],
            step: Some(0.01),
            jacobi: true,
            time_shift_s: 0.01,
            ..Default::default()
        };
        let c = compare_command(&o, &[("plant.effect_engine_lag".into(), "true".into())]);
        assert_eq!(
            c,
            "hevfmu compare --system 'sys/hev5 iw.ssp' --measurements m.csv --set plant.mass=1200 \
             --set plant.effect_engine_lag=true --step 0.01 --jacobi --time-shift 0.01 --out DIR"
        );
        // A lone FMU has no step or master to repeat.
        let o = DiagnoseOptions {
            fmu: PathBuf::from("VehicleBody.fmu"),
            measurements: PathBuf::from("m.csv"),
            ..Default::default()
        };
        assert_eq!(
            compare_command(&o, &[]),
            "hevfmu compare --fmu VehicleBody.fmu --measurements m.csv --out DIR"
        );
    }

    #[test]
    fn the_error_through_the_fitted_lag_is_what_the_sensor_leaves() {
        // A measured step seen through a 0.2 s sensor: the model's true step misses it by the
        // lag's transient, and seen through the same lag not at all.
        let t: Vec<f64> = (0..60).map(|k| k as f64 * 0.1).collect();
        let sim: Vec<f64> = t.iter().map(|&x| if x < 1.0 { 0.0 } else { 5.0 }).collect();
        let meas = sensor_lag(&t, &sim, 0.2);
        let plain = rms(&sim
            .iter()
            .zip(&meas)
            .map(|(a, b)| a - b)
            .collect::<Vec<_>>());
        // By hand: errors 5 e^{-k/2} for k = 1, 2, ... after the step, over 60 samples.
        let q = (-1.0f64).exp();
        let by_hand = (25.0 * q / (1.0 - q) / 60.0).sqrt();
        assert!((plain - by_hand).abs() < 1e-9, "{plain} vs {by_hand}");
        assert!(rmse_through_lag(&t, &meas, &sim, 0.2).unwrap() < 1e-12);
        // A gap in the record is left out, not spread.
        let mut gappy = meas.clone();
        gappy[20] = f64::NAN;
        assert!(rmse_through_lag(&t, &gappy, &sim, 0.2).unwrap() < 1e-12);
        assert!(rmse_through_lag(&t, &[f64::NAN; 60], &sim, 0.2).is_none());
    }

    #[test]
    fn stop_exclusion_parses_and_defaults_per_kind_of_target() {
        use StopExclusion::*;
        assert_eq!("auto".parse::<StopExclusion>(), Ok(Auto));
        assert_eq!("off".parse::<StopExclusion>(), Ok(Off));
        assert_eq!(" 2.5 ".parse::<StopExclusion>(), Ok(Within(2.5)));
        for bad in ["11", "-1", "NaN", "inf", "soon", ""] {
            let e = bad.parse::<StopExclusion>().unwrap_err();
            assert!(e.contains("expected auto, off or seconds"), "{bad}: {e}");
        }
        assert_eq!(Auto.window(false), Some((DEFAULT_EXCLUDE_STOPS_S, false)));
        assert_eq!(Auto.window(true), None);
        assert_eq!(Off.window(false), None);
        assert_eq!(Within(2.0).window(true), Some((2.0, true)));
        for x in [Auto, Off, Within(0.5)] {
            assert_eq!(x.to_string().parse::<StopExclusion>(), Ok(x));
        }
    }

    #[test]
    fn samples_near_a_standstill_are_marked_on_both_sides() {
        let t: Vec<f64> = (0..12).map(|i| i as f64 * 0.5).collect();
        //            0.0  0.5  1.0  1.5  2.0  2.5  3.0  3.5  4.0  4.5  5.0  5.5
        let v = [
            5.0,
            5.0,
            5.0,
            5.0,
            0.1,
            0.0,
            4.0,
            5.0,
            5.0,
            f64::NAN,
            5.0,
            -0.2,
        ];
        let near = near_standstill(&t, &v, 1.0);
        let want = [
            false, false, true, true, true, true, true, true, false, true, true, true,
        ];
        assert_eq!(near, want);
        // No window: only the standing samples themselves.
        let only = near_standstill(&t, &v, 0.0);
        assert_eq!(only.iter().filter(|&&b| b).count(), 3);
        assert!(only[4] && only[5] && only[11]);
    }

    fn problem(m: &Measurements, huber: Option<f64>) -> Problem<'_> {
        Problem {
            m,
            signals: vec![],
            train: vec![true; m.time.len()],
            base: vec![],
            lag0: vec![],
            huber,
        }
    }

    /// A lone body's wheel-speed record in miniature: the speed pins the motion, and the wheel
    /// speed is the speed over the radius, so a wheel-speed gain is a radius mismatch (with a
    /// mass change keeping the wheel force's effect) while a speed gain is nobody's.
    #[test]
    fn a_wheel_speed_gain_rests_on_the_radius_and_a_speed_gain_on_nothing() {
        let n = 400;
        let time: Vec<f64> = (0..n).map(|k| 0.1 * k as f64).collect();
        let v: Vec<f64> = time
            .iter()
            .map(|t| 8.0 + 6.0 * (0.21 * t).sin() + 2.0 * (0.05 * t).cos())
            .collect();
        let r = 0.3;
        let w: Vec<f64> = v.iter().map(|x| x / r).collect();
        let m = Measurements {
            file: String::new(),
            time: time.clone(),
            columns: vec![],
            warnings: vec![],
        };
        let (sv, sw) = (0.02, 0.05);
        let mut pb = problem(&m, None);
        pb.signals = vec![
            ("speed".into(), v.clone(), sv),
            ("wheel_speed".into(), w.clone(), sw),
        ];
        pb.lag0 = vec![0.0, 0.0];
        let sim0 = SimTraces {
            time: time.clone(),
            columns: vec![
                ("speed".into(), v.clone()),
                ("wheel_speed".into(), w.clone()),
            ],
        };
        let mask = vec![vec![true; n]; 2];
        // Sensitivities per unit relative change, normalised: the radius scales the wheel
        // force down (the speed falls by a pattern g) and the wheel speed by 1/r; the mass
        // slows the vehicle alike; the rolling coefficient by another pattern.
        let g: Vec<f64> = time.iter().map(|t| -0.3 * t * (0.1 * t).cos()).collect();
        let h: Vec<f64> = time.iter().map(|t| -0.05 * t).collect();
        let column = |dv: &[f64], dw: &[f64]| -> Vec<Vec<f64>> {
            vec![
                dv.iter().map(|x| x / sv).collect(),
                dw.iter().map(|x| x / sw).collect(),
            ]
        };
        let radius = column(
            &g,
            &g.iter().zip(&w).map(|(a, b)| a / r - b).collect::<Vec<_>>(),
        );
        let mass = column(&g, &g.iter().map(|a| a / r).collect::<Vec<_>>());
        let rolling = column(&h, &h.iter().map(|a| a / r).collect::<Vec<_>>());
        let param = |name: &str| FitParam {
            name: name.into(),
            unit: None,
            nominal: 1.0,
            lo: 0.5,
            hi: 2.0,
        };
        let nuisance = Nuisance {
            params: vec![param("mass"), param("wheel_radius"), param("rolling_f0")],
            sens: vec![mass, radius, rolling],
        };
        let sensor = |signal: &str| CandidateSpec {
            name: super::super::sensor::candidate_name(signal),
            kind: "parameter",
            switch: vec![],
            params: vec![
                param(&super::super::sensor::gain_name(signal)),
                FitParam {
                    nominal: 0.0,
                    ..param(&super::super::sensor::offset_name(signal))
                },
            ],
            same_physics_as: vec![],
            resembles: String::new(),
        };
        let lags = [0.0, 0.0];
        let ridge = sensor_gain_ridge(&pb, &sensor("wheel_speed"), &nuisance, &lags, &mask, &sim0)
            .expect("a wheel-speed gain is on the radius's ridge");
        assert_eq!(ridge.held, "wheel_radius");
        assert_eq!(ridge.held_index, 1);
        assert_eq!(ridge.gain_index, 0);
        assert!(ridge.unexplained < 1e-9, "{}", ridge.unexplained);
        // A gain 1 % up is the radius 1 % down with the mass 1 % up.
        assert!(
            (ridge.along["wheel_radius"] + 1.0).abs() < 1e-6,
            "{:?}",
            ridge.along
        );
        assert!(
            (ridge.along["mass"] - 1.0).abs() < 1e-6,
            "{:?}",
            ridge.along
        );
        assert!(ridge.along["rolling_f0"].abs() < 1e-6, "{:?}", ridge.along);
        assert!(
            (ridge.gain_reach - PARAMETER_TOLERANCE).abs() < 1e-8,
            "{}",
            ridge.gain_reach
        );
        let w = gain_ridge_warning("sensor(wheel_speed)", &ridge);
        assert!(w.contains("holds wheel_radius at its nominal value"), "{w}");
        assert!(w.contains("with mass moving along"), "{w}");
        assert!(w.contains("+-0.0200"), "{w}");
        // The speed's gain: the motion itself, which no mismatch reproduces.
        assert!(sensor_gain_ridge(&pb, &sensor("speed"), &nuisance, &lags, &mask, &sim0).is_none());
        // Nor is a physical candidate ever on a ridge.
        let mut physical = sensor("wheel_speed");
        physical.name = "wheel_radius".into();
        assert!(sensor_gain_ridge(&pb, &physical, &nuisance, &lags, &mask, &sim0).is_none());
        // Without the radius among the mismatches the gain stands alone.
        let no_radius = Nuisance {
            params: vec![param("mass"), param("rolling_f0")],
            sens: vec![nuisance.sens[0].clone(), nuisance.sens[2].clone()],
        };
        assert!(
            sensor_gain_ridge(&pb, &sensor("wheel_speed"), &no_radius, &lags, &mask, &sim0)
                .is_none()
        );
    }

    #[test]
    fn huber_residuals_square_to_the_huber_loss_and_reweighting_matches_its_slope() {
        let m = Measurements {
            file: String::new(),
            time: vec![],
            columns: vec![],
            warnings: vec![],
        };
        let c = HUBER_THRESHOLD_SIGMA;
        let h = problem(&m, Some(c));
        let ls = problem(&m, None);
        for x in [
            -40.0, -3.5, -3.0, -1.2, 0.0, 0.7, 2.999, 3.0, 3.2, 12.0, 1e4,
        ] {
            // Least squares leaves every residual alone.
            assert_eq!(ls.robust(x), x);
            assert_eq!(ls.row_weight(x), 1.0);
            let huber_loss = if f64::abs(x) <= c {
                x * x
            } else {
                2.0 * c * x.abs() - c * c
            };
            let y = h.robust(x);
            assert!(
                (y * y - huber_loss).abs() <= 1e-9 * huber_loss.max(1.0),
                "{x}"
            );
            assert_eq!(y.signum(), x.signum(), "{x}");
            // IRLS: w x is the Huber influence, x within c, c sign(x) beyond.
            let w = h.row_weight(x).powi(2);
            let influence = x.clamp(-c, c);
            assert!((w * x - influence).abs() < 1e-12 * x.abs().max(1.0), "{x}");
        }
        // A 47-sigma outlier (an engine start a step early) weighs like 16.5 sigmas, not 47.
        assert!((h.robust(47.0) - (2.0 * c * 47.0 - c * c).sqrt()).abs() < 1e-12);
        assert!(h.robust(47.0) < 17.0);
    }

    #[test]
    fn the_loss_is_huber_for_closed_loop_systems_unless_chosen() {
        assert_eq!(LossChoice::Auto.huber_threshold(true), Some(3.0));
        assert_eq!(LossChoice::Auto.huber_threshold(false), None);
        assert_eq!(LossChoice::Squares.huber_threshold(true), None);
        assert_eq!(LossChoice::Huber.huber_threshold(false), Some(3.0));
    }

    #[test]
    fn an_effect_that_is_the_top_parameter_by_another_name_comes_first_when_tied() {
        let wheels = vec!["plant.wheels_inertia".to_string()];
        let same = |n: &str| -> &[String] {
            if n == "plant.rotating_inertia" {
                &wheels
            } else {
                &[]
            }
        };
        let ranked = [
            ("plant.wheels_inertia", "parameter"),
            ("plant.mass", "parameter"),
            ("plant.rotating_inertia", "effect"),
            ("plant.aero_drag", "effect"),
        ];
        assert_eq!(same_physics_first(&ranked, same, |_| true), Some(2));
        // The data tell them apart (or the effect's fit is not a finding): no change.
        assert_eq!(same_physics_first(&ranked, same, |i| i != 2), None);
        // Only a parameter on top gives way, and only to the effect that declares it.
        let effect_top = [
            ("plant.aero_drag", "effect"),
            ("plant.rotating_inertia", "effect"),
        ];
        assert_eq!(same_physics_first(&effect_top, same, |_| true), None);
        let other_top = [
            ("plant.mass", "parameter"),
            ("plant.rotating_inertia", "effect"),
        ];
        assert_eq!(same_physics_first(&other_top, same, |_| true), None);
        assert_eq!(same_physics_first(&[], same, |_| true), None);
    }

    #[test]
    fn set_words_are_quoted_for_the_shell_only_when_needed() {
        assert_eq!(shell_word("mass=1200"), "mass=1200");
        assert_eq!(
            shell_word("plant.grade_table=0:0,150:0.03"),
            "plant.grade_table=0:0,150:0.03"
        );
        assert_eq!(
            shell_word("sensor(speed).gain=1.04"),
            "'sensor(speed).gain=1.04'"
        );
        assert_eq!(shell_word("name=it's"), "'name=it'\\''s'");
    }

    #[test]
    fn a_sensor_on_top_yields_to_the_first_physical_candidate_tied_with_it() {
        let r = ["sensor(soc)", "sensor(speed)", "mass", "battery_capacity"];
        assert_eq!(physical_before_sensor(&r, |_| true), Some(2));
        assert_eq!(physical_before_sensor(&r, |i| i == 3), Some(3));
        // Told apart from every physical candidate: the sensor keeps its place.
        assert_eq!(physical_before_sensor(&r, |_| false), None);
        // Another sensor tied with it is no reason to move.
        assert_eq!(physical_before_sensor(&r, |i| i == 1), None);
        // A physical candidate on top is never moved by this rule.
        assert_eq!(
            physical_before_sensor(&["mass", "sensor(speed)"], |_| true),
            None
        );
        assert_eq!(physical_before_sensor(&[], |_| true), None);
    }

    #[test]
    fn parameters_that_act_only_as_a_product_are_aliases_and_look_alikes_are_not() {
        // Drag force 0.5 rho Cd A v^2 on a speed ramp: a relative change of Cd or of A moves
        // it by the same amount, to rounding; the mass moves an acceleration, a third one
        // nothing, a fourth is Cd's shape 0.1 % off.
        let v: Vec<f64> = (0..200).map(|k| 0.1 * k as f64).collect();
        let drag =
            |cd: f64, a: f64| -> Vec<f64> { v.iter().map(|x| 0.6 * cd * a * x * x).collect() };
        let secant = |f: &dyn Fn(f64) -> Vec<f64>| -> Vec<Vec<f64>> {
            let (u, d) = (f(1.0 + MISMATCH_SECANT), f(1.0 - MISMATCH_SECANT));
            vec![u
                .iter()
                .zip(&d)
                .map(|(a, b)| (a - b) / (2.0 * MISMATCH_SECANT))
                .collect()]
        };
        let s_cd = secant(&|k| drag(0.33 * k, 2.1));
        let s_a = secant(&|k| drag(0.33, 2.1 * k));
        let s_m = vec![v.iter().map(|x| 1.0 / (1.0 + x)).collect::<Vec<f64>>()];
        let s_zero = vec![vec![0.0; v.len()]];
        let s_near = vec![s_cd[0]
            .iter()
            .enumerate()
            .map(|(k, x)| x * (1.0 + 1e-3 * (k % 2) as f64))
            .collect()];
        let p = |n: &str| FitParam {
            name: n.into(),
            unit: None,
            nominal: 1.0,
            lo: 0.5,
            hi: 2.0,
        };
        let params = ["cd", "mass", "area", "dead", "dead2", "near"].map(p);
        let sens = vec![s_cd, s_m, s_a, s_zero.clone(), s_zero, s_near];
        let pairs = aliased_pairs(&params, &sens);
        assert_eq!(pairs, [("cd".to_string(), "area".to_string())]);
        assert_eq!(aliases_of(&pairs, "area").collect::<Vec<_>>(), ["cd"]);
        assert_eq!(aliases_of(&pairs, "cd").collect::<Vec<_>>(), ["area"]);
        assert_eq!(aliases_of(&pairs, "mass").count(), 0);
    }

    #[test]
    fn the_parallel_hev_declares_its_wheel_inertia_the_same_physics_as_rotating_inertia() {
        let md = crate::runner::fmu::parse_model_description(
            include_str!("../../modelDescription/ParallelHev.xml"),
            "ParallelHev.xml",
        )
        .unwrap();
        let c = candidates(&md, &[]);
        let ri = c.iter().find(|c| c.name == "rotating_inertia").unwrap();
        assert_eq!(ri.same_physics_as, ["wheels_inertia"]);
        // Both stay candidates: a wheel inertia below Table 1's is the parameter's alone.
        assert!(c
            .iter()
            .any(|c| c.name == "wheels_inertia" && c.kind == "parameter"));
    }

    /// The parameters of an effect that is on are mis-set candidates like any other; those of
    /// an effect that is off belong to its effect candidate.
    #[test]
    fn an_effect_that_is_on_leaves_its_parameters_to_the_parameter_candidates() {
        let md = crate::runner::fmu::parse_model_description(
            include_str!("../../modelDescription/VehicleBody.xml"),
            "VehicleBody.xml",
        )
        .unwrap();
        let names = |sets: &[(String, String)]| -> Vec<(String, &'static str)> {
            candidates(&md, sets)
                .into_iter()
                .map(|c| (c.name, c.kind))
                .collect()
        };
        let paper = names(&[]);
        for p in [
            "drag_area",
            "rolling_f1",
            "rotating_inertia",
            "wheel_radius",
        ] {
            assert!(paper.contains(&(p.into(), "parameter")), "{p}: {paper:?}");
        }
        assert!(!paper.iter().any(|(n, _)| n == "aero_drag"));
        let off = [("effect_aero_drag".to_string(), "false".to_string())];
        let c = names(&off);
        assert!(c.contains(&("aero_drag".into(), "effect")), "{c:?}");
        assert!(!c.iter().any(|(n, _)| n == "drag_area"), "{c:?}");
        // An effect's parameter never appears twice.
        for sets in [&[][..], &off[..]] {
            let c = names(sets);
            for (i, a) in c.iter().enumerate() {
                assert!(!c[i + 1..].iter().any(|b| b.0 == a.0), "{a:?} twice");
            }
        }
    }

    #[test]
    fn a_found_effect_names_what_outside_the_catalogue_looks_like_it() {
        for xml in [
            include_str!("../../modelDescription/VehicleBody.xml"),
            include_str!("../../modelDescription/ParallelHev.xml"),
            include_str!("../../modelDescription/PowerSplitBus.xml"),
        ] {
            let md = crate::runner::fmu::parse_model_description(xml, "x.xml").unwrap();
            let cands = candidates(&md, &[]);
            for e in cands.iter().filter(|c| c.kind == "effect") {
                let w = look_alike_warning("effect", &cands, &e.name)
                    .unwrap_or_else(|| panic!("{}: no look-alikes", e.name));
                assert!(
                    w.contains(e.resembles.trim()) && w.starts_with(&e.name),
                    "{w}"
                );
                // Only a finding of the effect carries the caveat.
                assert!(look_alike_warning("none", &cands, &e.name).is_none());
                assert!(look_alike_warning("parameter", &cands, &e.name).is_none());
            }
            let p = cands.iter().find(|c| c.kind == "parameter").unwrap();
            assert!(look_alike_warning("effect", &cands, &p.name).is_none());
        }
        let md = crate::runner::fmu::parse_model_description(
            include_str!("../../modelDescription/VehicleBody.xml"),
            "x.xml",
        )
        .unwrap();
        let w = look_alike_warning("effect", &candidates(&md, &[]), "driveline_losses").unwrap();
        assert!(w.contains("torque sensor's scale error"), "{w}");
    }

    #[test]
    fn the_rolling_radius_is_a_candidate_of_every_plant_and_the_clutch_geometry_is_not() {
        for (xml, radius) in [
            (
                include_str!("../../modelDescription/VehicleBody.xml"),
                "wheel_radius",
            ),
            (
                include_str!("../../modelDescription/ParallelHev.xml"),
                "tyre_radius",
            ),
            (
                include_str!("../../modelDescription/PowerSplitBus.xml"),
                "wheel_radius",
            ),
        ] {
            let md = crate::runner::fmu::parse_model_description(xml, "x.xml").unwrap();
            let c = parameter_candidates(&md, &[]);
            let r = c.iter().find(|p| p.name == radius).expect(radius);
            assert!(r.lo < r.nominal && r.nominal < r.hi, "{r:?}");
            assert!(!c
                .iter()
                .any(|p| p.name.starts_with("clutch_") && p.name.ends_with("_radius")));
        }
    }

    #[test]
    fn a_parameter_fitted_at_the_end_of_its_range_is_warned_about() {
        let spec = |lo: f64, hi: f64| CandidateSpec {
            name: "plant.mass".into(),
            kind: "parameter",
            switch: vec![],
            params: vec![FitParam {
                name: "plant.mass".into(),
                unit: Some("kg".into()),
                nominal: 1000.0,
                lo,
                hi,
            }],
            same_physics_as: vec![],
            resembles: String::new(),
        };
        let ranked = |value: f64| Ranked {
            candidate: "plant.mass".into(),
            kind: "parameter".into(),
            explained_fraction: 0.9,
            p_value: 0.0,
            parameters: [("plant.mass".to_string(), mass_estimate(value))].into(),
            windows: vec![],
        };
        let band = spec(1000.0 / 3.0, 3000.0);
        let w = range_end_warning(&band, &ranked(3000.0)).unwrap();
        assert!(
            w.contains("--set plant.mass=3000") && w.contains("3 times"),
            "{w}"
        );
        let w = range_end_warning(&band, &ranked(1000.0 / 3.0)).unwrap();
        assert!(w.contains("1/3 of"), "{w}");
        assert!(range_end_warning(&band, &ranked(2999.0)).is_none());
        // A declared physical limit is no candidate range to widen.
        assert!(range_end_warning(&spec(0.0, 1200.0), &ranked(1200.0)).is_none());
        let mut effect = band.clone();
        effect.kind = "effect";
        assert!(range_end_warning(&effect, &ranked(3000.0)).is_none());
    }

    #[test]
    fn a_sensor_map_fitted_at_the_end_of_its_range_is_warned_about() {
        let est = |value: f64, unit: &str| Estimate {
            value,
            ci_low: value,
            ci_high: value,
            unit: unit.into(),
        };
        let spec = CandidateSpec {
            name: super::super::sensor::candidate_name("speed"),
            kind: "parameter",
            switch: vec![],
            params: vec![
                FitParam {
                    name: super::super::sensor::gain_name("speed"),
                    unit: Some("1".into()),
                    nominal: 1.0,
                    lo: 1.0 / SENSOR_GAIN_RANGE,
                    hi: SENSOR_GAIN_RANGE,
                },
                FitParam {
                    name: super::super::sensor::offset_name("speed"),
                    unit: Some("m/s".into()),
                    nominal: 0.0,
                    lo: -12.0,
                    hi: 12.0,
                },
            ],
            same_physics_as: vec![],
            resembles: String::new(),
        };
        let ranked = |gain: f64, offset: f64| Ranked {
            candidate: spec.name.clone(),
            kind: "parameter".into(),
            explained_fraction: 0.9,
            p_value: 0.0,
            parameters: [
                (spec.params[0].name.clone(), est(gain, "1")),
                (spec.params[1].name.clone(), est(offset, "m/s")),
            ]
            .into(),
            windows: vec![],
        };
        let w = sensor_range_end_warning(&spec, &ranked(SENSOR_GAIN_RANGE, 0.1)).unwrap();
        assert!(
            w.contains("sensor(speed).gain = 2.000000 1") && !w.contains("offset"),
            "{w}"
        );
        let w = sensor_range_end_warning(&spec, &ranked(1.01, -12.0)).unwrap();
        assert!(w.contains("sensor(speed).offset = -12.000000 m/s"), "{w}");
        assert!(sensor_range_end_warning(&spec, &ranked(1.04, 0.2)).is_none());
        // Only sensor maps: a parameter candidate has its own rule.
        let mut other = spec.clone();
        other.name = "plant.mass".into();
        assert!(sensor_range_end_warning(&other, &ranked(SENSOR_GAIN_RANGE, 0.0)).is_none());
    }

    #[test]
    fn glob_patterns() {
        assert!(glob("mass", "mass") && !glob("mass", "massive"));
        assert!(glob("*_mass", "battery_mass") && !glob("*_mass", "mass"));
        assert!(glob("rolling_f*", "rolling_f1"));
        assert!(glob("*efficiency*", "motor_efficiency_peak"));
        assert!(glob("initial_*", "initial_speed"));
    }

    #[test]
    fn the_window_mask_keeps_only_masked_samples_inside_the_windows() {
        let time = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let mask = vec![vec![true, true, true, false, true, true], vec![true; 6]];
        let w = mask_within_windows(&mask, &time, &[[1.0, 3.0], [5.0, 6.0]]);
        assert_eq!(
            w,
            vec![
                vec![false, true, true, false, false, true],
                vec![false, true, true, true, false, true]
            ]
        );
        assert!(mask_within_windows(&mask, &time, &[])
            .iter()
            .all(|m| m.iter().all(|&x| !x)));
    }

    /// A fitted mass at `value` with a +-3 kg interval.
    fn mass_estimate(value: f64) -> Estimate {
        Estimate {
            value,
            ci_low: value - 3.0,
            ci_high: value + 3.0,
            unit: "kg".into(),
        }
    }

    #[test]
    fn a_significant_candidate_that_explains_its_windows_is_pointed_out_on_a_none_verdict() {
        let top = |significant: bool, local: f64| FitOut {
            ranked: Ranked {
                candidate: "plant.engine_lag".into(),
                kind: "effect".into(),
                explained_fraction: 0.25,
                p_value: 5e-15,
                windows: vec![[2.8, 14.3]],
                ..Default::default()
            },
            detail: FitDetail {
                significant,
                explained_in_windows: local,
                ..Default::default()
            },
            sets: Vec::new(),
            heldout: Vec::new(),
            residual: None,
        };
        let hint = local_effect_hint("none", &top(true, 0.9)).expect("a hint");
        assert!(
            hint.contains("plant.engine_lag") && hint.contains("2.8-14.3 s"),
            "{hint}"
        );
        assert!(hint.contains("90 %") && hint.contains("25 %"), "{hint}");
        // No hint when the verdict already names it, the candidate is not significant, it
        // explains too little even where it acts, or it acts nowhere (NaN).
        assert!(local_effect_hint("effect", &top(true, 0.9)).is_none());
        assert!(local_effect_hint("none", &top(false, 0.9)).is_none());
        assert!(local_effect_hint("none", &top(true, 0.3)).is_none());
        assert!(local_effect_hint("none", &top(true, f64::NAN)).is_none());
        // A parameter is never judged by its windows: inside the tolerance the note says it
        // is a mismatch (the effect-free closed loop's mass at +0.3 %); beyond it, no note.
        let parameter = |value: f64| {
            let mut t = top(true, 0.94);
            t.ranked.candidate = "plant.mass".into();
            t.ranked.kind = "parameter".into();
            t.ranked.parameters =
                BTreeMap::from([("plant.mass".to_string(), mass_estimate(value))]);
            t.detail.nominal = BTreeMap::from([("plant.mass".to_string(), 1130.0)]);
            t
        };
        let hint = local_effect_hint("none", &parameter(1133.3)).expect("a note");
        assert!(
            hint.contains("a mismatch") && hint.contains("plant.mass +0.29 %"),
            "{hint}"
        );
        assert!(!hint.contains("may act only there"), "{hint}");
        assert!(local_effect_hint("none", &parameter(1243.0)).is_none());
    }

    #[test]
    fn a_pair_that_still_leaves_more_than_the_noise_is_warned_of() {
        let signals = ["speed", "wheel_speed"];
        assert!(third_cause_warning("a and b", &[1.1, 1.9], &signals).is_none());
        let w = third_cause_warning("a and b", &[1.1, 3.25], &signals).unwrap();
        assert!(
            w.contains("a and b together still leave 3.2") && w.contains("on wheel_speed"),
            "{w}"
        );
        assert!(third_cause_warning("a and b", &[], &signals).is_none());
    }

    #[test]
    fn a_pair_is_judged_against_the_top_alone_signal_by_signal() {
        // Two signals of 400 held-out samples: the top leaves 3 sigma RMS on the first and the
        // noise on the second; the pair leaves the noise on both.
        let n = 400;
        let top: Vec<f64> = (0..2 * n)
            .map(|i| if i < n { 3.0 } else { 1.0 } * if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let pair: Vec<f64> = (0..2 * n)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let counts = [n, n];
        assert_eq!(left_by_signal(&top, &counts), vec![9.0, 1.0]);
        let (p, explained, removed, at) = judge_pair(&top, &pair, &counts, 1, 2.0 * n as f64);
        // SSR 4000 -> 800: 80 % of what the top leaves; sqrt(8) sigmas on the first signal.
        assert!((explained - 0.8).abs() < 1e-12, "{explained}");
        assert!((removed - 8f64.sqrt()).abs() < 1e-12, "{removed}");
        assert_eq!(at, 0);
        assert!(p < 1e-100, "{p}");
        // A pair no better than the top: nothing explained, p = 1, nothing removed.
        let (p, explained, removed, _) = judge_pair(&top, &top, &counts, 2, 2.0 * n as f64);
        assert_eq!((explained, removed), (0.0, 0.0));
        assert!(p > 0.99, "{p}");
        // A pair worse than the top removes nothing on either signal.
        let (_, explained, removed, _) = judge_pair(&pair, &top, &counts, 1, 2.0 * n as f64);
        assert!(explained < 0.0);
        assert_eq!(removed, 0.0);
        // Fewer effective samples weaken the test of the same reduction.
        let (p_few, ..) = judge_pair(&top, &pair, &counts, 1, 8.0);
        assert!(p_few > 1e-6, "{p_few}");
    }

    #[test]
    fn a_pair_starts_the_top_where_its_fit_ended_and_switches_both_on() {
        let fp = |name: &str, nominal: f64| FitParam {
            name: name.into(),
            unit: None,
            nominal,
            lo: 0.0,
            hi: 10.0 * nominal,
        };
        let top = CandidateSpec {
            name: "driveline_losses".into(),
            kind: "effect",
            switch: vec![("effect_driveline_losses".into(), "true".into())],
            params: vec![fp("c0", 10.0), fp("c1", 0.03)],
            same_physics_as: vec![],
            resembles: String::new(),
        };
        let mass = CandidateSpec {
            name: "mass".into(),
            kind: "parameter",
            switch: vec![],
            params: vec![fp("mass", 1130.0)],
            same_physics_as: vec![],
            resembles: String::new(),
        };
        let est = |v: f64| Estimate {
            value: v,
            ci_low: v,
            ci_high: v,
            unit: String::new(),
        };
        let fitted = Ranked {
            parameters: [("c0".to_string(), est(9.8)), ("c1".to_string(), est(5.0))]
                .into_iter()
                .collect(),
            ..Default::default()
        };
        let pair = pair_spec(&top, &fitted, &mass);
        assert_eq!(pair.name, "driveline_losses + mass");
        assert_eq!(pair.switch, top.switch);
        // Searched as an effect (slices and profile walks); two parameters as a parameter.
        assert_eq!(pair.kind, "effect");
        assert_eq!(pair_spec(&mass, &fitted, &mass).kind, "parameter");
        let starts: Vec<(&str, f64)> = pair
            .params
            .iter()
            .map(|p| (p.name.as_str(), p.nominal))
            .collect();
        // c1's fit beyond its range is clamped to it; the mass starts at its nominal value.
        assert_eq!(starts, vec![("c0", 9.8), ("c1", 0.3), ("mass", 1130.0)]);
    }

    #[test]
    fn a_candidate_is_material_over_the_record_or_where_it_acts() {
        // A candidate whose one parameter (a mass, nominal 1130 kg) is fitted at `value`.
        let fitted = |kind: &str, explained: f64, windows: &[[f64; 2]], value: f64| {
            let r = Ranked {
                kind: kind.into(),
                explained_fraction: explained,
                windows: windows.to_vec(),
                parameters: BTreeMap::from([("mass".to_string(), mass_estimate(value))]),
                ..Default::default()
            };
            let d = FitDetail {
                nominal: BTreeMap::from([("mass".to_string(), 1130.0)]),
                ..Default::default()
            };
            (r, d)
        };
        // Fitted 10 % off its nominal value (beyond the tolerance).
        let m = |kind: &str,
                 explained: f64,
                 windows: &[[f64; 2]],
                 removed: f64,
                 local: f64,
                 removed_local: f64| {
            let (r, mut d) = fitted(kind, explained, windows, 1243.0);
            d.removed_beyond_tolerance_sigma = removed;
            d.explained_where_acting = local;
            d.removed_where_acting_sigma = removed_local;
            materiality(&r, &d)
        };
        let nan = f64::NAN;
        // The record-wide rule alone, for either kind.
        assert_eq!(m("effect", 0.6, &[], 1.2, nan, 0.0), (true, false));
        assert_eq!(m("parameter", 0.6, &[], 1.2, nan, 0.0), (true, false));
        // Too little of the record, or too small against the noise, and nowhere acting.
        assert_eq!(m("effect", 0.4, &[], 1.2, nan, 0.0), (false, false));
        assert_eq!(m("effect", 0.6, &[], 0.8, nan, 0.0), (false, false));
        // The highway engine lag: a quarter of the record, all of its 12.7 s.
        let lag = [[2.8, 14.3], [298.8, 300.0]];
        assert_eq!(m("effect", 0.235, &lag, 0.2, 0.97, 5.2), (true, true));
        // Where it acts it must pass every part of the rule.
        assert_eq!(m("effect", 0.235, &lag, 0.2, 0.4, 5.2), (false, false));
        assert_eq!(m("effect", 0.235, &lag, 0.2, 0.97, 2.9), (false, false));
        assert_eq!(m("effect", 0.05, &lag, 0.2, 0.97, 5.2), (false, false));
        assert_eq!(
            m("effect", 0.235, &[[2.8, 7.0]], 0.2, 0.97, 5.2),
            (false, false)
        );
        assert_eq!(m("parameter", 0.235, &lag, 0.2, 0.97, 5.2), (false, false));
        // An engine start put back in place on an effect-free closed loop.
        assert_eq!(
            m("effect", 0.38, &[[192.2, 195.3]], 0.37, 0.94, 1.9),
            (false, false)
        );
        assert_eq!(m("effect", nan, &lag, nan, nan, nan), (false, false));
        // A parameter fitted inside the tolerance is a mismatch, however much it explains.
        let inside = |value: f64| {
            let (r, mut d) = fitted("parameter", 0.9, &[], value);
            d.removed_beyond_tolerance_sigma = 5.0;
            materiality(&r, &d).0
        };
        assert!(!inside(1133.3));
        assert!(!inside(1130.0 * 0.985));
        assert!(inside(1130.0 * 1.025));
        assert!(inside(1130.0 * 0.97));
        // The record-wide rule judges the signal where the candidate removes most: the
        // ParallelHev's tyre radius +3.9 % removed 0.76 sigmas pooled over six signals, nearly
        // all of it from the engine speed.
        let by_signal = |removed: f64, signals: &[(&str, f64)]| {
            let (r, mut d) = fitted("parameter", 0.99, &[], 1243.0);
            d.removed_beyond_tolerance_sigma = removed;
            d.removed_beyond_tolerance_sigma_by_signal =
                signals.iter().map(|&(s, x)| (s.to_string(), x)).collect();
            materiality(&r, &d).0
        };
        let quiet = [("vehicle_speed", 0.3), ("battery_current", 0.1)];
        assert!(!by_signal(0.76, &quiet));
        assert!(by_signal(
            0.76,
            &[quiet[0], quiet[1], ("engine_speed", 1.36)]
        ));
        assert!(!by_signal(0.76, &[quiet[0], ("engine_speed", 0.95)]));
        // A signal's figure never makes a broken pooled one pass, nor a NaN signal pass.
        assert!(!by_signal(f64::NAN, &[("engine_speed", 1.36)]));
        assert!(!by_signal(0.76, &[("engine_speed", f64::NAN)]));
        // Nor does it lower the pooled figure.
        assert!(by_signal(1.2, &[("engine_speed", 0.4)]));
    }

    #[test]
    fn a_sensor_lag_at_its_bound_in_the_top_fit_is_warned_about() {
        let lags = |v: f64| -> BTreeMap<String, f64> {
            [
                ("speed".to_string(), 0.09),
                ("battery_voltage".to_string(), v),
            ]
            .into_iter()
            .collect()
        };
        assert!(lag_bound_warning("driveline_losses", &lags(0.12)).is_none());
        assert!(lag_bound_warning("driveline_losses", &lags(0.98)).is_none());
        let w = lag_bound_warning("battery_resistance", &lags(0.99999973)).unwrap();
        assert!(
            w.contains("battery_resistance")
                && w.contains("battery_voltage")
                && !w.contains("speed,")
                && !w.contains("  "),
            "{w}"
        );
    }

    #[test]
    fn sensor_lag_is_a_first_order_lag() {
        let t: Vec<f64> = (0..=20).map(|k| k as f64 * 0.05).collect();
        let x: Vec<f64> = t
            .iter()
            .map(|&ti| if ti > 0.0 { 1.0 } else { 0.0 })
            .collect();
        let y = sensor_lag(&t, &x, 0.5);
        // Step response 1 - exp(-(t - dt) / tau) of a signal held over each interval.
        assert!(
            (y[10] - (1.0 - (-0.5f64 / 0.5).exp())).abs() < 1e-12,
            "{}",
            y[10]
        );
        assert_eq!(sensor_lag(&t, &x, 0.0), x);
        let mut g = x.clone();
        g[5] = f64::NAN;
        let z = sensor_lag(&t, &g, 0.5);
        assert!(z[5].is_nan() && (z[6] - y[6]).abs() < 0.2);
    }

    #[test]
    fn vuong_statistic_tells_a_worse_fit_from_an_equal_one() {
        let mut g = crate::analysis::stats::Rng::new(7);
        let a: Vec<f64> = (0..2000).map(|_| g.normal()).collect();
        // The same residuals: nothing to tell.
        assert_eq!(vuong_z(&a, &a, 1.0), 0.0);
        // The same predictions up to a millionth of a sigma: far inside the threshold.
        let same: Vec<f64> = a.iter().map(|x| x + 1e-6).collect();
        assert!(vuong_z(&a, &same, 1.0).abs() < VUONG_Z);
        // A prediction off by a fifth of a sigma everywhere: the SSR grows by 0.04 n = 80
        // noise variances, its standard error is 0.4 sqrt(n) = 18, so z is about 4.5 (+-1).
        let worse: Vec<f64> = a.iter().map(|x| x + 0.2).collect();
        let z = vuong_z(&a, &worse, 1.0);
        assert!(z > 3.0, "{z}");
        // Correlated residuals (n / n_eff = 16) quarter the statistic: no longer told apart.
        assert!((vuong_z(&a, &worse, 16.0) - z / 4.0).abs() < 1e-12);
        assert!(vuong_z(&a, &worse, 16.0) < VUONG_Z);
    }

    #[test]
    fn mismatch_secants_stay_inside_the_parameter_range() {
        // The bus's converter efficiency 0.98 at a +2 % mismatch: the outer secant point
        // 0.98 x 1.025 = 1.0045 is beyond its maximum 1 (the FMU would refuse it), the inner
        // one is used alone.
        let p = FitParam {
            name: "converter_efficiency".into(),
            unit: None,
            nominal: 0.98,
            lo: 0.5,
            hi: 1.0,
        };
        assert!(secant_point(&p, 0.02, 1.0).is_err());
        let down = secant_point(&p, 0.02, -1.0).unwrap();
        assert!((down - 0.98 * (1.0 + 0.02 - MISMATCH_SECANT)).abs() < 1e-15);
        assert!(secant_point(&p, 0.0, 1.0).is_ok());
    }

    #[test]
    fn minmod_keeps_the_smooth_part_of_two_secants() {
        assert_eq!(minmod(2.0, 3.0), 2.0);
        assert_eq!(minmod(-5.0, -1.0), -1.0);
        // An event moved across a sample on one side only: a huge one-sided secant is dropped.
        assert_eq!(minmod(1e4, -0.1), 0.0);
        assert_eq!(minmod(0.0, 1.0), 0.0);
    }

    #[test]
    fn scan_valleys_finds_a_valley_narrower_than_the_grid() {
        // Two valleys: a broad one at 1000 (depth 1) and a narrow deep one at 8739 (depth 0),
        // 3 % wide, between grid points a factor 1.28 apart.
        let f = |x: f64| {
            let broad = 1.0 + ((x / 1000.0).ln() / 0.5).powi(2).min(4.0);
            let narrow = 5.0 * (1.0 - (-((x / 8739.0).ln() / 0.03).powi(2)).exp());
            broad.min(narrow)
        };
        let grid = scan_grid(100.0, 200000.0, 32);
        let coarse = grid.iter().map(|&x| f(x)).fold(f64::INFINITY, f64::min);
        assert!(
            coarse > 0.5,
            "the grid alone misses the narrow valley ({coarse})"
        );
        let pts = scan_valleys(&grid, f);
        let best = pts.iter().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        assert!((best.0 / 8739.0 - 1.0).abs() < 0.02, "{best:?}");
        assert!(best.1 < 0.05, "{best:?}");
    }

    #[test]
    fn scan_grid_is_geometric_over_decades_and_even_otherwise() {
        let g = scan_grid(100.0, 200000.0, 12);
        assert_eq!(g.len(), 12);
        assert!((g[0] - 100.0).abs() < 1e-9 && (g[11] - 200000.0).abs() < 1e-6);
        let ratio = g[1] / g[0];
        assert!(g.windows(2).all(|w| (w[1] / w[0] - ratio).abs() < 1e-9));
        let e = scan_grid(0.0, 0.3, 4);
        assert!((e[1] - 0.1).abs() < 1e-12 && (e[3] - 0.3).abs() < 1e-12);
        assert!(scan_grid(0.0, f64::INFINITY, 12).is_empty());
    }

    #[test]
    fn profile_walk_follows_the_profile_past_the_edge_and_stops_where_it_rises() {
        let rise = |x: f64| x * x;
        // The first point beyond already rises past the threshold: the edge stands, and
        // no bisection is spent on it.
        let mut calls = 0;
        let w = profile_walk(1.0, &[2.5, 3.0], 4.0, |x| {
            calls += 1;
            rise(x)
        });
        assert_eq!((w, calls), (1.0, 1));
        // Inside at 1.5, out at 2.5: bisected to 1.75 (2.0 rises by exactly 4: outside).
        assert_eq!(profile_walk(1.0, &[1.5, 2.5, 3.5], 4.0, rise), 1.75);
        // Walking down, the same.
        assert_eq!(profile_walk(-1.0, &[-1.5, -2.5], 4.0, rise), -1.75);
        // Inside all the way: the last point (the range's end).
        assert_eq!(profile_walk(0.0, &[0.5, 1.0, 1.5], 4.0, rise), 1.5);
        // A failed point (NaN) counts as outside: 1.0 stops the walk, 0.75 fails, 0.625 holds.
        let failing = |x: f64| if x > 0.7 { f64::NAN } else { 0.0 };
        assert_eq!(profile_walk(0.0, &[0.5, 1.0], 4.0, failing), 0.625);
        assert_eq!(profile_walk(0.0, &[], 4.0, rise), 0.0);
    }

    #[test]
    fn profile_reach_widens_only_where_the_ssr_is_flat() {
        // Quadratic SSR rise a^2 reaching the threshold 4 at a0 = 2: the linearised reach.
        assert_eq!(profile_reach(2.0, 4.0, |a| (a * a, false)), 2.0);
        // Steeper than quadratic: still a0.
        assert_eq!(profile_reach(2.0, 4.0, |a| (10.0 * a * a, false)), 2.0);
        // Four times flatter: the threshold is reached at a = 4 (bisected to within 1/8 of the
        // last doubling, from above).
        let a = profile_reach(2.0, 4.0, |a| (0.25 * a * a, false));
        assert!((4.0..=4.5).contains(&a), "{a}");
        // Flat until the bound at a = 5: stops there (the caller clips to the bound).
        let b = profile_reach(2.0, 4.0, |a| (0.0, a >= 5.0));
        assert!((5.0..=8.0).contains(&b), "{b}");
    }
}
