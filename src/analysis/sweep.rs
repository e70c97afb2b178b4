//! Seed sweeps of `synth` + `diagnose` over every effect of a model's catalogue: how often the
//! hidden effect is found, how often effect-free sets give "none", how far `--apply` cuts the
//! error, and whether the intervals cover the truth (the acceptance figures of the measurement
//! workflow).
//!
//! # Sets
//! For each effect of the catalogue (`VendorAnnotations`, optionally filtered) and each seed:
//! * the nominal configuration is `shared` plus the effect's flag set to false (the model as an
//!   engineer has it, lacking that effect, even where the shared configuration switches it on);
//! * the truth has the effect on, each of its Real parameters drawn per seed away from its start
//!   value: the start times a factor `exp(+-U(ln 1.3, ln 2))` (up or down at random), clipped to
//!   the parameter's range (when clipping lands within 10 % of the start, the other direction);
//! * an effect-free set with the same nominal configuration and seed (only sensors and the small
//!   parameter mismatches of [`super::synth`]) measures the false-finding rate.
//!
//! With [`Hide::Parameters`] the sets hide a mis-set parameter instead: for each parameter
//! candidate of the diagnosis (optionally filtered) the truth has that parameter at its nominal
//! value times `exp(+-U(ln 1.08, ln 1.3))` ([`draw_mis_set`]: well beyond the +-2 % that every
//! fit lets the other parameters move, within the candidate's fitted range; drawn per seed and
//! name, [`mis_set_truth`]), the model its nominal value; expected are that parameter on top
//! and the verdict "parameter". (An effect's parameters are drawn from the seed's generator in
//! catalogue order, so on one seed the first parameter of every effect is off by the same
//! factor; over the seeds each effect's draws are independent.)
//!
//! With [`Hide::Pairs`] each set hides two causes at once, named `a+b` (each an effect of the
//! catalogue or a parameter candidate, drawn as above, the effects switched off in the model;
//! `effects` lists the pairs, by default every pair of catalogue effects). Expected: one of
//! them on top, and the other as the diagnosis's `second_cause` beside it; the intervals
//! checked are the joint fit's.
//!
//! With [`Hide::Sensors`] each set has one measured signal logged through a mis-calibrated
//! sensor (`synth --sensor-error`), the model unchanged: a cause outside every catalogue.
//! Expected: `sensor(SIGNAL)` on top, the verdict "parameter", its gain and offset intervals
//! covering the truth ([`sensor_truth`]), and after `--apply` the signal at its floor.
//!
//! # Criteria
//! * ranked first: the top candidate of the ranking is the hidden effect (or parameter); found:
//!   additionally the verdict is "effect" (or "parameter"); first or tied: ranked first, or
//!   among the candidates the held-out data cannot tell from the top (`indistinguishable_from_top`,
//!   Vuong's test), or a parameter that acts only in combination with the top one
//!   (`aliases_of_top`: a frontal area beside a drag coefficient): a miss of "ranked first" that
//!   is tied is one the data could not have decided, not a wrong call (shown beside the
//!   criterion, never counted for it);
//! * none on clean sets: the verdict on the effect-free set is "none";
//! * noise floor of a signal: the NRMSE of the measured signal against the truth run's own
//!   noise-free output (sensor lag, noise and quantisation are all a perfect model cannot
//!   remove). NRMSE as in [`super::metrics`]: RMSE / range of the measured signal;
//! * affected signals: the fitted (not accumulated) compared signals whose NRMSE with the
//!   nominal model is at least [`AFFECTED_FLOOR_FACTOR`] times their noise floor (a signal the
//!   hidden effect hardly moves cannot lose 70 % of its error). A set with no affected signal
//!   is counted as "invisible";
//! * apply reduction: after `--apply`, every affected signal's NRMSE fell by at least 70 %;
//!   within floor: every affected signal ends within 1.5 times its noise floor; both rates are
//!   over the visible sets (those with an affected signal: on an invisible set the criteria
//!   are vacuous, and the table counts them apart);
//! * CI coverage: per parameter of the hidden effect, its truth lies in `[ci_low, ci_high]` of
//!   the effect's entry in the ranking (wherever it is ranked).

use super::compare::is_total;
use super::diagnose::{diagnose, DiagnoseOptions};
use super::metrics::signal_metrics;
use super::stats::Rng;
use super::synth::{synth, SynthOptions};
use crate::runner::fmu::{ModelDescription, VarType};
use serde::Serialize;
use std::path::PathBuf;

/// A signal is affected when the nominal NRMSE is at least this many noise floors.
pub const AFFECTED_FLOOR_FACTOR: f64 = 4.0;
/// Required NRMSE reduction of the affected signals after `--apply`.
pub const MIN_APPLY_REDUCTION: f64 = 0.7;
/// Affected signals must end within this factor of their noise floor after `--apply`.
pub const FLOOR_FACTOR: f64 = 1.5;

#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// The plant FMU (lone-plant sets).
    pub fmu: PathBuf,
    /// A closed-loop system instead: the effects of its components with a catalogue, named
    /// `component.effect`.
    pub system: Option<PathBuf>,
    /// Effects to sweep (default: the whole catalogue).
    pub effects: Option<Vec<String>>,
    pub seeds: std::ops::Range<u64>,
    pub cycle: String,
    pub section: Option<(f64, f64)>,
    pub signals: Vec<String>,
    pub noise: String,
    /// Configuration of truth and nominal model alike (e.g. the route's grade table).
    pub shared: Vec<(String, String)>,
    pub threads: usize,
    /// Scratch folder for the sets.
    pub dir: PathBuf,
    /// Print one line per set to stderr.
    pub verbose: bool,
    /// Passed to every diagnosis (`DiagnoseOptions::exclude_stops`).
    pub exclude_stops: super::diagnose::StopExclusion,
    /// With `system` (a bare `.ssd`): the closed loop makes each record, but for this
    /// component's FMU alone (`synth --replay`), and the diagnosis is of that FMU with the
    /// logged commands replayed; the effects are then named without the component.
    pub replay: Option<String>,
    /// What the sets hide: an effect of the catalogue, or a mis-set parameter.
    pub hide: Hide,
}

/// What a sweep's sets hide from the model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Hide {
    /// A catalogue effect, switched off in the model (`effects` filters them).
    #[default]
    Effects,
    /// A parameter candidate off its nominal value (`effects` filters them by name).
    Parameters,
    /// Two causes at once, `a+b`: effects or parameter candidates (`effects` lists the pairs;
    /// by default every pair of catalogue effects).
    Pairs,
    /// A mis-calibrated sensor of a fitted signal, outside every catalogue (`effects` filters
    /// them by candidate name, `sensor(SIGNAL)`; see [`sensor_truth`]).
    Sensors,
}

/// One measurement set with a hidden effect, and its clean twin.
#[derive(Clone, Debug, Serialize)]
pub struct SetResult {
    /// The hidden effect or parameter, named as the ranking names it.
    pub effect: String,
    /// "effect" or "parameter": the verdict a finding must give (with two causes: that of
    /// the one on top, or of the first when neither is).
    pub kind: String,
    pub seed: u64,
    pub truth: Vec<(String, f64)>,
    pub verdict: String,
    pub top: String,
    pub ranked_first: bool,
    /// Ranked first, indistinguishable from the top on the held-out data, or its alias.
    pub tied_first: bool,
    /// (parameter, truth, fitted, ci_low, ci_high).
    pub estimates: Vec<(String, f64, f64, f64, f64)>,
    /// (signal, noise floor, NRMSE before, NRMSE after) of the affected signals.
    pub affected: Vec<(String, f64, f64, f64)>,
    pub apply_reduction_ok: bool,
    pub within_floor_ok: bool,
    pub clean_verdict: String,
    pub clean_top: String,
    /// With two hidden causes: the other one is the diagnosis's second cause beside the top.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second_found: Option<bool>,
    /// With two hidden causes: the second cause the diagnosis named, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub second: Option<String>,
}

/// Rates of one effect over the seeds.
#[derive(Clone, Debug, Default, Serialize)]
pub struct EffectRow {
    pub effect: String,
    pub sets: usize,
    pub ranked_first: usize,
    /// Ranked first or indistinguishable from the top (not an acceptance criterion).
    pub tied_first: usize,
    pub found: usize,
    pub clean_none: usize,
    pub invisible: usize,
    /// Of the visible sets.
    pub apply_reduction_ok: usize,
    pub within_floor_ok: usize,
    /// Median over the sets of the smallest NRMSE reduction of the affected signals.
    pub median_reduction: f64,
    pub ci_covered: usize,
    pub ci_total: usize,
}

impl EffectRow {
    pub fn rate(k: usize, n: usize) -> f64 {
        if n == 0 {
            f64::NAN
        } else {
            k as f64 / n as f64
        }
    }
}

/// The flag and the Real parameters of an effect.
fn effect_info(md: &ModelDescription, name: &str) -> Option<(String, Vec<String>)> {
    let e = md.effects.iter().find(|e| e.name == name)?;
    let ps = e
        .parameters
        .iter()
        .filter(|p| md.var(p).is_some_and(|v| v.ty == VarType::Real))
        .cloned()
        .collect();
    Some((e.flag.clone(), ps))
}

/// A mis-set parameter's truth: `nominal` times or divided by `exp(U(ln 1.08, ln 1.3))`,
/// clipped to `[lo, hi]` (when clipping lands within 5 % of the nominal, the other direction).
pub fn draw_mis_set(rng: &mut Rng, nominal: f64, lo: f64, hi: f64) -> f64 {
    draw_factor_off(rng, nominal, lo, hi, (1.08, 1.3), 0.05)
}

/// The truth of a mis-set parameter `name` on `seed` ([`draw_mis_set`]), from a generator of
/// its own: every parameter of a seed gets its own factor and direction. (Until `draw_mis_set`
/// drew from the seed's generator alone, so every parameter of a seed was off by the same
/// factor: seed 1100 by 1/1.132, 1101 by 1.098, 2100 by 1.091.)
pub fn mis_set_truth(seed: u64, name: &str, nominal: f64, lo: f64, hi: f64) -> f64 {
    let mut rng =
        Rng::new(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5EED ^ super::synth::fnv1a(name));
    draw_mis_set(&mut rng, nominal, lo, hi)
}

/// `x` times or divided by a factor drawn log-uniformly in `factors`, up or down at random,
/// clipped to `[lo, hi]`; when clipping lands within `min_off` (relative) of `x`, the other
/// direction.
fn draw_factor_off(
    rng: &mut Rng,
    x: f64,
    lo: f64,
    hi: f64,
    factors: (f64, f64),
    min_off: f64,
) -> f64 {
    let (a, b) = (factors.0.ln(), factors.1.ln());
    let f = (a + rng.uniform() * (b - a)).exp();
    let up = rng.uniform() < 0.5;
    let pick = |up: bool| (if up { x * f } else { x / f }).clamp(lo, hi);
    let y = pick(up);
    if (y - x).abs() < min_off * x.abs() {
        pick(!up)
    } else {
        y
    }
}

/// The configuration `sets` of a system's component `prefix` (`plant.`), under its own names.
fn component_sets(sets: &[(String, String)], prefix: &str) -> Vec<(String, String)> {
    sets.iter()
        .filter_map(|(k, v)| Some((k.strip_prefix(prefix)?.to_string(), v.clone())))
        .collect()
}

/// A truth value away from the start value (see the module documentation).
pub fn draw_away(rng: &mut Rng, start: f64, lo: f64, hi: f64) -> f64 {
    if start == 0.0 {
        // The factor and direction are drawn all the same, so the draws that follow do not
        // depend on which branch was taken.
        let _ = (rng.uniform(), rng.uniform());
        let (a, b) = (lo.max(0.0), if hi.is_finite() { hi } else { 1.0 });
        return a + (0.1 + 0.3 * rng.uniform()) * (b - a);
    }
    draw_factor_off(rng, start, lo, hi, (1.3, 2.0), 0.1)
}

/// The gain and offset of signal `signal`'s mis-calibrated sensor on seed `seed`: the gain 1
/// times or divided by `exp(U(ln 1.02, ln 1.06))` (a wheel-speed sensor set up for another
/// tyre is a few per cent off), the offset `+-U(3, 8)` of the signal's default noise sigma
/// (none for a signal without one).
pub fn sensor_truth(seed: u64, signal: &str) -> (f64, f64) {
    let mut rng =
        Rng::new(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5E05 ^ super::synth::fnv1a(signal));
    let gain = draw_factor_off(&mut rng, 1.0, 0.0, f64::INFINITY, (1.02, 1.06), 0.0);
    let size = 3.0 + 5.0 * rng.uniform();
    let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
    let offset = sign * size * super::synth::default_noise(signal).sigma;
    (gain, offset)
}

fn is_acc(name: &str) -> bool {
    let v = name.rsplit('.').next().unwrap_or(name);
    v == "distance" || is_total(name)
}

/// One set with the effect hidden and its clean twin.
pub fn run_set(
    o: &SweepOptions,
    md: &ModelDescription,
    effect: &str,
    seed: u64,
) -> Result<SetResult, String> {
    // In a system: `component.effect`, its variables `component.variable`.
    let (prefix, bare) = match (&o.system, effect.split_once('.')) {
        _ if o.hide == Hide::Sensors => (String::new(), effect),
        (Some(_), Some((c, e))) => (format!("{c}."), e),
        _ => (String::new(), effect),
    };
    if o.hide == Hide::Sensors && o.replay.is_some() {
        return Err("a sensor sweep runs on a lone plant or a closed loop, not a replay".into());
    }
    let q = |n: &str| format!("{prefix}{n}");
    let mut rng = Rng::new(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x5EED);
    let mut sets = o.shared.clone();
    // The causes hidden: one, or two named `a+b`, each an effect of the catalogue or (with
    // `Hide::Parameters`, or in a pair when the catalogue has no such effect) a parameter
    // candidate.
    let parts: Vec<&str> = match o.hide {
        Hide::Pairs => bare.split('+').collect(),
        _ => vec![bare],
    };
    if o.hide == Hide::Pairs && parts.len() != 2 {
        return Err(format!("{effect}: a pair is named a+b"));
    }
    let mut kinds = Vec::new();
    let mut truth: Vec<(String, f64)> = Vec::new();
    let mut specs = Vec::new();
    let mut params = Vec::new();
    let mut sensor_errors = Vec::new();
    for part in &parts {
        if o.hide == Hide::Sensors {
            let signal = part
                .strip_prefix("sensor(")
                .and_then(|x| x.strip_suffix(')'))
                .ok_or_else(|| format!("{part}: a sensor is named sensor(SIGNAL)"))?;
            let (gain, offset) = sensor_truth(seed, signal);
            sensor_errors.push(format!("{signal}=gain:{gain},offset:{offset}"));
            truth.push((super::sensor::gain_name(signal), gain));
            truth.push((super::sensor::offset_name(signal), offset));
            kinds.push("parameter");
            continue;
        }
        let as_effect = match o.hide {
            Hide::Effects | Hide::Sensors => true,
            Hide::Parameters => false,
            Hide::Pairs => md.effects.iter().any(|e| e.name == *part),
        };
        if as_effect {
            let (flag, ps) = effect_info(md, part)
                .ok_or_else(|| format!("no effect {part} in the catalogue"))?;
            // The model lacks the effect, whatever its default and the shared configuration
            // say.
            sets.push((q(&flag), "false".into()));
            let drawn: Vec<(String, f64)> = ps
                .iter()
                .filter_map(|p| {
                    let v = md.var(p)?;
                    let start: f64 = v.start.as_ref()?.trim().parse().ok()?;
                    let lo = v.min.unwrap_or(f64::NEG_INFINITY);
                    let hi = v.max.unwrap_or(f64::INFINITY);
                    Some((q(p), draw_away(&mut rng, start, lo, hi)))
                })
                .collect();
            specs.push(format!(
                "{prefix}{part}={}",
                drawn
                    .iter()
                    .map(|(k, v)| format!("{}:{v}", &k[prefix.len()..]))
                    .collect::<Vec<_>>()
                    .join(",")
            ));
            truth.extend(drawn);
            kinds.push("effect");
        } else {
            let c = super::diagnose::parameter_candidates(md, &component_sets(&sets, &prefix))
                .into_iter()
                .find(|c| c.name == *part)
                .ok_or_else(|| format!("{prefix}{part} is not a parameter candidate"))?;
            let x = mis_set_truth(seed, part, c.nominal, c.lo, c.hi);
            truth.push((q(part), x));
            params.push((q(part), format!("{x}")));
            kinds.push("parameter");
        }
    }
    let tag = format!("{}-{seed}", effect.replace('+', "-and-"));
    let base = SynthOptions {
        fmu: o.fmu.clone(),
        system: o.system.clone(),
        cycle: o.cycle.clone(),
        section: o.section,
        noise: o.noise.clone(),
        seed,
        sets: sets.clone(),
        signals: o.signals.clone(),
        replay: o.replay.clone(),
        ..Default::default()
    };
    let csv = o.dir.join(format!("{tag}.csv"));
    let s = synth(&SynthOptions {
        effects: specs,
        params,
        sensor_errors,
        out: csv.clone(),
        ..base.clone()
    })?;
    // A replay record is diagnosed on the component's FMU alone, under its own names.
    let (model_fmu, model_system, sets, effect, truth) = match &s.truth.replay {
        None => (
            o.fmu.clone(),
            o.system.clone(),
            sets,
            effect.to_string(),
            truth,
        ),
        Some(note) => {
            let root = o
                .system
                .as_ref()
                .and_then(|p| p.parent())
                .ok_or("a replay sweep needs --system")?;
            let truth = truth
                .into_iter()
                .map(|(k, v)| (k[prefix.len()..].to_string(), v))
                .collect();
            (
                root.join(&note.fmu),
                None,
                note.sets.clone(),
                bare.to_string(),
                truth,
            )
        }
    };
    let effect = effect.as_str();
    // The causes as the ranking names them.
    let causes: Vec<String> = match o.hide {
        Hide::Pairs => {
            let own = effect.strip_prefix(&prefix).unwrap_or(effect);
            let pre = &effect[..effect.len() - own.len()];
            own.split('+').map(|c| format!("{pre}{c}")).collect()
        }
        _ => vec![effect.to_string()],
    };
    // A mis-calibrated sensor's floor is against the truth as that sensor logs it: the map is
    // what `--apply` should add, the lag, noise and quantisation what it cannot remove.
    let floor: Vec<(String, f64)> = s
        .measured
        .iter()
        .zip(&s.clean)
        .filter_map(|((n, meas), (_, clean))| {
            let logged: Vec<f64> = match s.truth.sensor_errors.get(n) {
                Some(e) => clean.iter().map(|x| e.gain * x + e.offset).collect(),
                None => clean.clone(),
            };
            Some((n.clone(), signal_metrics(&s.time, meas, &logged).nrmse?))
        })
        .collect();
    let d = diagnose(&DiagnoseOptions {
        fmu: model_fmu.clone(),
        system: model_system.clone(),
        measurements: csv.clone(),
        sets: sets.clone(),
        apply: true,
        threads: o.threads,
        exclude_stops: o.exclude_stops,
        ..Default::default()
    })?
    .diagnosis;
    let top = d
        .ranking
        .first()
        .map(|r| r.candidate.clone())
        .unwrap_or_default();
    let on_top = causes.iter().position(|c| *c == top);
    let kind = kinds[on_top.unwrap_or(0)];
    let tied_first = causes.iter().any(|c| {
        *c == top
            || d.indistinguishable_from_top.iter().any(|x| x == c)
            || d.aliases_of_top.iter().any(|x| x == c)
    });
    let second = d.second_cause.as_ref().map(|sc| sc.candidate.clone());
    // With two causes: the other one beside the top.
    let second_found = (causes.len() == 2)
        .then(|| on_top.is_some_and(|i| second.as_deref() == Some(causes[1 - i].as_str())));
    let mut estimates = Vec::new();
    let mut estimate = |ps: &std::collections::BTreeMap<String, super::diagnose::Estimate>| {
        for (p, t) in &truth {
            if let Some(e) = ps.get(p) {
                estimates.push((p.clone(), *t, e.value, e.ci_low, e.ci_high));
            }
        }
    };
    match (&d.second_cause, second_found) {
        // The joint fit's intervals, when it is the pair hidden.
        (Some(sc), Some(true)) => estimate(&sc.parameters),
        // Otherwise each cause's own entry in the ranking (wherever it is ranked).
        _ => {
            for c in &causes {
                if let Some(r) = d.ranking.iter().find(|r| r.candidate == *c) {
                    estimate(&r.parameters);
                }
            }
        }
    }
    let mut affected = Vec::new();
    let (mut red_ok, mut floor_ok) = (false, false);
    if let Some(a) = &d.apply {
        for sc in &a.signals {
            let Some(&(_, fl)) = floor.iter().find(|f| f.0 == sc.signal) else {
                continue;
            };
            let (Some(b), Some(af)) = (sc.nrmse_before, sc.nrmse_after) else {
                continue;
            };
            if !is_acc(&sc.signal) && b >= AFFECTED_FLOOR_FACTOR * fl {
                affected.push((sc.signal.clone(), fl, b, af));
            }
        }
        red_ok = !affected.is_empty()
            && affected
                .iter()
                .all(|(_, _, b, a)| 1.0 - a / b >= MIN_APPLY_REDUCTION);
        floor_ok =
            !affected.is_empty() && affected.iter().all(|(_, fl, _, a)| *a <= FLOOR_FACTOR * fl);
    } else {
        // No apply (verdict none): the affected signals still tell whether the effect showed.
        let before = super::compare::compare(&super::compare::CompareOptions {
            model: match &model_system {
                Some(p) => super::compare::ModelSource::System(p.clone()),
                None => super::compare::ModelSource::Fmu(model_fmu.clone()),
            },
            measurements: csv.clone(),
            sets: sets.clone(),
            step: None,
            jacobi: false,
            time_shift_s: 0.0,
            progress: false,
            windows: Default::default(),
            ignore_unit_slips: false,
            road_load: None,
        })?;
        for sr in &before.report.signals {
            let Some(&(_, fl)) = floor.iter().find(|f| f.0 == sr.name) else {
                continue;
            };
            if let Some(b) = sr.metrics.nrmse {
                if !is_acc(&sr.name) && b >= AFFECTED_FLOOR_FACTOR * fl {
                    affected.push((sr.name.clone(), fl, b, b));
                }
            }
        }
    }
    let clean_csv = o.dir.join(format!("{tag}-clean.csv"));
    synth(&SynthOptions {
        out: clean_csv.clone(),
        ..base
    })?;
    let dc = diagnose(&DiagnoseOptions {
        fmu: model_fmu,
        system: model_system,
        measurements: clean_csv.clone(),
        sets,
        apply: false,
        threads: o.threads,
        exclude_stops: o.exclude_stops,
        ..Default::default()
    })?
    .diagnosis;
    let _ = std::fs::remove_file(&csv);
    let _ = std::fs::remove_file(&clean_csv);
    Ok(SetResult {
        effect: effect.to_string(),
        kind: kind.to_string(),
        seed,
        truth,
        verdict: d.verdict.clone(),
        ranked_first: on_top.is_some(),
        tied_first,
        top,
        estimates,
        affected,
        apply_reduction_ok: red_ok,
        within_floor_ok: floor_ok,
        clean_verdict: dc.verdict,
        clean_top: dc
            .ranking
            .first()
            .map(|r| r.candidate.clone())
            .unwrap_or_default(),
        second_found,
        second,
    })
}

/// Sweep every selected effect over the seeds; one row per effect.
pub fn sweep(o: &SweepOptions) -> Result<(Vec<EffectRow>, Vec<SetResult>), String> {
    std::fs::create_dir_all(&o.dir)
        .map_err(|e| format!("cannot create {}: {e}", o.dir.display()))?;
    // (effect as named in the diagnosis, the model description that declares it)
    let mut names: Vec<(String, ModelDescription)> = Vec::new();
    // What a component hides: its catalogue's effects, or its parameter candidates as the
    // shared configuration leaves them (components without a catalogue have none).
    let hidden = |md: &ModelDescription, prefix: &str| -> Vec<String> {
        match o.hide {
            Hide::Effects => md.effects.iter().map(|e| e.name.clone()).collect(),
            // The fitted signals, once (named in full; see below).
            Hide::Sensors => vec![],
            Hide::Parameters if md.effects.is_empty() => vec![],
            Hide::Parameters => {
                super::diagnose::parameter_candidates(md, &component_sets(&o.shared, prefix))
                    .into_iter()
                    .map(|c| c.name)
                    .collect()
            }
            Hide::Pairs if md.effects.is_empty() => vec![],
            // The pairs asked for (each cause an effect or a parameter candidate), or every
            // pair of the catalogue's effects.
            Hide::Pairs => match &o.effects {
                Some(f) => f
                    .iter()
                    .filter(|x| x.contains('+'))
                    .map(|x| x.strip_prefix(prefix).unwrap_or(x).to_string())
                    .collect(),
                None => {
                    let e: Vec<&str> = md.effects.iter().map(|e| e.name.as_str()).collect();
                    let mut pairs = Vec::new();
                    for (i, a) in e.iter().enumerate() {
                        for b in &e[i + 1..] {
                            pairs.push(format!("{a}+{b}"));
                        }
                    }
                    pairs
                }
            },
        }
    };
    match &o.system {
        None => {
            let md = super::compare::load_fmu(&o.fmu)?.fmu.md.clone();
            for n in hidden(&md, "") {
                names.push((n, md.clone()));
            }
        }
        Some(p) => {
            let (_, mds) = super::compare::system_descriptions(p)?;
            for (c, md) in &mds {
                for n in hidden(md, &format!("{c}.")) {
                    names.push((format!("{c}.{n}"), md.clone()));
                }
            }
        }
    }
    if o.hide == Hide::Sensors {
        let md = match &o.system {
            None => super::compare::load_fmu(&o.fmu)?.fmu.md.clone(),
            Some(p) => super::compare::system_descriptions(p)?
                .1
                .into_iter()
                .next()
                .map(|(_, md)| md)
                .ok_or("the system has no component")?,
        };
        for sig in o.signals.iter().filter(|s| !is_acc(s)) {
            names.push((super::sensor::candidate_name(sig), md.clone()));
        }
    }
    names.retain(|(n, _)| {
        // A sensor is named by its signal in full (`sensor(plant.vehicle_speed)`).
        let bare = if super::sensor::is_sensor(n) {
            n.as_str()
        } else {
            n.rsplit('.').next().unwrap_or(n)
        };
        o.effects
            .as_ref()
            .is_none_or(|f| f.iter().any(|x| x == n || x == bare))
    });
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for (name, md) in &names {
        let mut row = EffectRow {
            effect: name.clone(),
            ..Default::default()
        };
        let mut reductions = Vec::new();
        for seed in o.seeds.clone() {
            let r = run_set(o, md, name, seed)?;
            if o.verbose {
                eprintln!("{}", describe(&r));
            }
            row.sets += 1;
            row.ranked_first += r.ranked_first as usize;
            row.tied_first += r.tied_first as usize;
            // With two causes, found also needs the other as the second cause.
            row.found +=
                (r.ranked_first && r.verdict == r.kind && r.second_found != Some(false)) as usize;
            row.clean_none += (r.clean_verdict == "none") as usize;
            row.invisible += r.affected.is_empty() as usize;
            row.apply_reduction_ok += r.apply_reduction_ok as usize;
            row.within_floor_ok += r.within_floor_ok as usize;
            if let Some(m) = r
                .affected
                .iter()
                .map(|(_, _, b, a)| 1.0 - a / b)
                .min_by(f64::total_cmp)
            {
                reductions.push(m);
            }
            for (_, t, _, lo, hi) in &r.estimates {
                row.ci_total += 1;
                row.ci_covered += (lo <= t && t <= hi) as usize;
            }
            all.push(r);
        }
        reductions.sort_by(f64::total_cmp);
        row.median_reduction = reductions
            .get(reductions.len() / 2)
            .copied()
            .unwrap_or(f64::NAN);
        rows.push(row);
    }
    Ok((rows, all))
}

/// One line per set (the truth in full, so that `synth --effect` can remake the set by hand).
pub fn describe(r: &SetResult) -> String {
    let est: Vec<String> = r
        .estimates
        .iter()
        .map(|(p, t, v, lo, hi)| {
            format!(
                "{p} truth {} fit {} [{}, {}]{}",
                significant(*t),
                significant(*v),
                significant(*lo),
                significant(*hi),
                if lo <= t && t <= hi { "" } else { " MISS" }
            )
        })
        .collect();
    let aff: Vec<String> = r
        .affected
        .iter()
        .map(|(s, fl, b, a)| format!("{s} floor {fl:.5} {b:.5}->{a:.5}"))
        .collect();
    format!(
        "{} seed {}: verdict {} top {}{} | {} | {} | clean: {} ({})",
        r.effect,
        r.seed,
        r.verdict,
        r.top,
        if !r.ranked_first && r.tied_first {
            " (tied with the effect)"
        } else {
            ""
        },
        est.join("; "),
        aff.join("; "),
        r.clean_verdict,
        r.clean_top
    ) + &match r.second_found {
        None => String::new(),
        Some(ok) => format!(
            " | second cause: {}{}",
            r.second.as_deref().unwrap_or("none"),
            if ok { "" } else { " MISS" }
        ),
    }
}

/// Five significant digits (a cell resistance of 0.001135 ohm, not 0.0011), so that a line
/// shows how the interval lies about the truth.
fn significant(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (4 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{x:.decimals$}")
}

/// The table as Markdown.
pub fn table(rows: &[EffectRow]) -> String {
    let pct = |k: usize, n: usize| {
        let r = EffectRow::rate(k, n);
        if r.is_nan() {
            "-".to_string()
        } else {
            format!("{:.0} % ({k}/{n})", 100.0 * r)
        }
    };
    let mut s = String::from(
        "| effect | ranked first | first or tied | found (first + verdict effect) | none on clean \
         sets | apply: NRMSE -70 % (visible sets) | within 1.5x noise floor (visible sets) | \
         median reduction | CI covers truth | invisible sets |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            r.effect,
            pct(r.ranked_first, r.sets),
            pct(r.tied_first, r.sets),
            pct(r.found, r.sets),
            pct(r.clean_none, r.sets),
            pct(r.apply_reduction_ok, r.sets - r.invisible),
            pct(r.within_floor_ok, r.sets - r.invisible),
            // No visible set: no reduction to take the median of.
            if r.median_reduction.is_finite() {
                format!("{:.0} %", 100.0 * r.median_reduction)
            } else {
                "-".to_string()
            },
            pct(r.ci_covered, r.ci_total),
            r.invisible
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_print_five_significant_digits() {
        assert_eq!(significant(0.0011350897887634705), "0.0011351");
        assert_eq!(significant(26861.69753653342), "26862");
        assert_eq!(significant(0.7567265258423136), "0.75673");
        assert_eq!(significant(0.0), "0");
    }

    #[test]
    fn a_row_without_visible_sets_shows_dashes_not_nan() {
        let invisible = EffectRow {
            effect: "tyre_slip".into(),
            sets: 2,
            ranked_first: 1,
            tied_first: 2,
            found: 1,
            clean_none: 2,
            invisible: 2,
            median_reduction: f64::NAN,
            ci_covered: 3,
            ci_total: 3,
            ..Default::default()
        };
        let visible = EffectRow {
            effect: "aero_drag".into(),
            sets: 1,
            ranked_first: 1,
            tied_first: 1,
            found: 1,
            clean_none: 1,
            apply_reduction_ok: 1,
            within_floor_ok: 1,
            median_reduction: 0.834,
            ci_covered: 1,
            ci_total: 1,
            ..Default::default()
        };
        let t = table(&[invisible, visible]);
        assert!(!t.contains("NaN"), "{t}");
        assert!(
            t.contains("| tyre_slip | 50 % (1/2) | 100 % (2/2) | 50 % (1/2) | 100 % (2/2) | - | - | - | 100 % (3/3) | 2 |"),
            "{t}"
        );
        assert!(t.contains("| 83 % |"), "{t}");
    }

    #[test]
    fn mis_set_parameters_are_off_by_8_to_30_percent_within_the_range() {
        let mut rng = Rng::new(11);
        let (mut up, mut down) = (0, 0);
        for _ in 0..400 {
            let x = draw_mis_set(&mut rng, 1000.0, 0.0, f64::INFINITY);
            let f = if x > 1000.0 { x / 1000.0 } else { 1000.0 / x };
            assert!((1.08 - 1e-9..=1.3 + 1e-9).contains(&f), "{x}");
            if x > 1000.0 {
                up += 1
            } else {
                down += 1
            }
            // A range that ends 2 % above the nominal: only downwards.
            let y = draw_mis_set(&mut rng, 1000.0, 0.0, 1020.0);
            assert!(y <= 1000.0 / 1.08 + 1e-9, "{y}");
        }
        assert!(up > 150 && down > 150, "{up} up, {down} down");
    }

    #[test]
    fn each_parameter_of_a_seed_is_mis_set_by_a_factor_of_its_own() {
        // Same nominal and range, one seed: the factors differ by parameter, repeat by name.
        let names = [
            "mass",
            "drag_area",
            "rolling_f0",
            "rolling_f1",
            "wheel_radius",
            "rotating_inertia",
        ];
        let x: Vec<f64> = names
            .iter()
            .map(|n| mis_set_truth(1100, n, 1.0, 0.0, 10.0))
            .collect();
        for (i, a) in x.iter().enumerate() {
            assert!(x[i + 1..].iter().all(|b| b != a), "{x:?}");
            assert_eq!(*a, mis_set_truth(1100, names[i], 1.0, 0.0, 10.0));
            assert_ne!(*a, mis_set_truth(1101, names[i], 1.0, 0.0, 10.0));
        }
        // Both directions over the seeds for one name.
        let ups = (0..200)
            .filter(|&s| mis_set_truth(s, "mass", 1.0, 0.0, 10.0) > 1.0)
            .count();
        assert!((60..140).contains(&ups), "{ups} of 200 up");
    }

    #[test]
    fn component_sets_keep_the_components_own_names() {
        let sets = vec![
            ("plant.mass".to_string(), "1200".to_string()),
            ("driver.cycle".to_string(), "udds".to_string()),
        ];
        assert_eq!(
            component_sets(&sets, "plant."),
            vec![("mass".to_string(), "1200".to_string())]
        );
        assert_eq!(component_sets(&sets, ""), sets);
    }

    #[test]
    fn truth_values_are_away_from_the_start() {
        let mut rng = Rng::new(7);
        for _ in 0..200 {
            let x = draw_away(&mut rng, 10.0, 1.0, 50.0);
            assert!((1.0..=50.0).contains(&x));
            let f = if x > 10.0 { x / 10.0 } else { 10.0 / x };
            assert!((1.3 - 1e-9..=2.0 + 1e-9).contains(&f), "{x}");
            // At the top of the range: only downwards.
            let y = draw_away(&mut rng, 2.0, 1.0, 2.0);
            assert!((1.0..=2.0 / 1.3 + 1e-9).contains(&y), "{y}");
            let z = draw_away(&mut rng, 0.0, 0.0, 1.0);
            assert!((0.1..=0.4).contains(&z), "{z}");
        }
    }
}
