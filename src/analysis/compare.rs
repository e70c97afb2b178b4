//! `hevfmu compare`: run the model with the measured inputs replayed, compare its outputs with the
//! measured ones, find the failing windows, write `compare.json`, `report.html` and the simulated
//! traces (`simulated.csv`).

use super::measurements::{
    self, Column, Measurements, Replay, Role, VarClass, MAX_INTERPOLATION_GAP_S, TIME_UNITS,
    UNIT_FACTORS,
};
use super::metrics::{j2951, signal_metrics, RoadLoad, SignalMetrics, J2951};
use super::windows::{annotate, detect, noise_sigma, Traces, Window, WindowOptions};
use crate::runner::archive::{extract, Limits, TempDir};
use crate::runner::fmu::{parse_model_description, status_name, Fmu, ModelDescription, VarType};
use crate::runner::master::{Algorithm, Options, System};
use crate::runner::ssd::Value;
use serde::Serialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug)]
pub enum ModelSource {
    /// A lone FMU: a `.fmu` archive or an unpacked folder.
    Fmu(PathBuf),
    /// An SSP system (`.ssp`, or a bare `.ssd`).
    System(PathBuf),
}

#[derive(Clone, Debug)]
pub struct CompareOptions {
    pub model: ModelSource,
    pub measurements: PathBuf,
    /// `name=value` parameter sets (`component.variable` for a system), and sensor maps
    /// `sensor(SIGNAL).gain` / `.offset` applied to the simulated traces ([`super::sensor`]).
    pub sets: Vec<(String, String)>,
    /// Communication step [s]; default: the measurement's time base (for a system, its median
    /// sample interval).
    pub step: Option<f64>,
    /// A system's master algorithm: Gauss-Seidel in connection order (the runner's default),
    /// or Jacobi, every FMU stepped on the previous exchange's values (as `fmpy.ssp` and
    /// `hevfmu simulate --jacobi` run it). Ignored for a lone FMU.
    pub jacobi: bool,
    /// Seconds added to every time of the record before anything reads it (0: as logged):
    /// a logger's clock offset, or fmpy.ssp's rows, which it labels with the start of the
    /// step whose results they hold ([`clock_offset_warning`]).
    pub time_shift_s: f64,
    pub progress: bool,
    pub windows: WindowOptions,
    /// Road-load coefficients for J2951; default: from the plant's parameters.
    pub road_load: Option<RoadLoad>,
    /// Go on when the time column looks logged in another unit than s ([`time_unit_slips`]);
    /// by default that is an error (the run would span the wrong length of time).
    pub ignore_unit_slips: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct SignalResult {
    pub name: String,
    pub unit: Option<String>,
    pub metrics: SignalMetrics,
    pub noise_sigma: f64,
    pub threshold: f64,
    pub windows: Vec<Window>,
    /// SAE J2951 figures (speed signals only): measured = target, simulated = driven.
    pub j2951: Option<J2951>,
    /// The affine map from the model's trace to the measured one (not for accumulated totals).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Calibration>,
}

/// `measured = gain * simulated + offset`, least squares over the samples where both are
/// finite, and the RMS error before and after the map. A sensor's scale or offset is the one
/// cause that such a map removes whole from a trace; physics the model lacks shows up in it
/// rarely, since its error changes with the operating point along the record.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Calibration {
    pub gain: f64,
    pub offset: f64,
    pub rms_before: f64,
    pub rms_after: f64,
    /// RMS error left by the best offset alone (gain 1).
    pub rms_offset_only: f64,
}

/// The [`Calibration`] of `measured` against `simulated`; None with fewer than 10 samples.
pub fn calibration(measured: &[f64], simulated: &[f64]) -> Option<Calibration> {
    let pairs: Vec<(f64, f64)> = simulated
        .iter()
        .zip(measured)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .map(|(&x, &y)| (x, y))
        .collect();
    if pairs.len() < 10 {
        return None;
    }
    let n = pairs.len() as f64;
    let mx = pairs.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pairs.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pairs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pairs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    // A trace that hardly moves carries no scale: an offset alone.
    let spread = pairs.iter().map(|p| p.0.abs()).fold(0.0, f64::max);
    let gain = if sxx > 1e-18 * n * spread.max(1e-300).powi(2) {
        sxy / sxx
    } else {
        1.0
    };
    let offset = my - gain * mx;
    let rms = |f: &dyn Fn(f64, f64) -> f64| {
        (pairs.iter().map(|&(x, y)| f(x, y).powi(2)).sum::<f64>() / n).sqrt()
    };
    Some(Calibration {
        gain,
        offset,
        rms_before: rms(&|x, y| y - x),
        rms_after: rms(&|x, y| y - gain * x - offset),
        rms_offset_only: rms(&|x, y| y - x - (my - mx)),
    })
}

/// A hint when signal `name` (noise standard deviation `sigma`) fails (its error at least 3
/// noise sigmas RMS) and its affine map `c` removes at least 80 % of the error beyond the
/// noise, with a scale or offset that is not nothing: what a sensor's calibration would leave.
/// `diagnose` gives it when nothing in the catalogue explains the record.
pub fn calibration_hint(
    name: &str,
    unit: Option<&str>,
    sigma: f64,
    c: &Calibration,
) -> Option<String> {
    if !(sigma > 0.0 && sigma.is_finite()) {
        return None;
    }
    let excess = |r: f64| (r * r - sigma * sigma).max(0.0);
    let fails = c.rms_before >= 3.0 * sigma;
    let explained = excess(c.rms_after) <= 0.2 * excess(c.rms_before);
    let moved = (c.gain - 1.0).abs() > 1e-3 || c.offset.abs() > sigma;
    if !(fails && explained && moved) {
        return None;
    }
    let unit = unit.unwrap_or("");
    Some(format!(
        "{}: the measured trace is {:.4} x the model's {:+.4} {unit}, to within {:.2} noise sigmas \
         RMS (the model alone: {:.1}); a sensor's scale or offset, outside the catalogue, would \
         explain this signal's error: check its calibration",
        name,
        c.gain,
        c.offset,
        c.rms_after / sigma,
        c.rms_before / sigma
    ))
}

/// Relative distance within which a measured-to-model ratio is taken for a unit's factor (or
/// -1 for a sign convention): wide enough for a model that is off as well (the shipped
/// example's nominal model, 17 % too fast, puts its speed in km/h at 2.975 x), narrow enough
/// that no two factors of one unit overlap (km/h and mph are 1.61 apart).
const UNIT_SLIP_TOLERANCE: f64 = 0.2;

/// What a measured-to-model ratio `ratio` of signal `name` (unit `unit`) looks like: a column
/// logged in another unit, or with the opposite sign convention. Checked only on a ratio that
/// explains the signal's error; the caller makes sure of that.
/// `magnitudes`: the largest magnitudes of the simulated and measured traces when known: a
/// fraction reads as a percentage only when the model's trace is one (within 1 in magnitude)
/// and the measured one leaves it (a small slip the model computes where the vehicle had a
/// hundred times more is physics, not a unit).
fn unit_slip_of(
    name: &str,
    unit: Option<&str>,
    ratio: f64,
    magnitudes: Option<(f64, f64)>,
) -> Option<String> {
    let near = |f: f64| (ratio / f - 1.0).abs() <= UNIT_SLIP_TOLERANCE;
    if near(-1.0) {
        return Some(format!(
            "{name}: the measured column is the model's with its sign flipped ({ratio:.3} x): \
             the logger's sign convention differs from the model's (its description says which \
             direction is positive); negate the column"
        ));
    }
    let unit = unit?;
    let a_fraction = magnitudes.is_none_or(|(sim, meas)| sim <= 1.0 && meas > 1.5);
    UNIT_FACTORS
        .iter()
        .filter(|(_, _, logged)| *logged != "%" || a_fraction)
        .find(|(si, f, _)| *si == unit && near(*f))
        .map(|(si, f, logged)| {
            format!(
                "{name}: the measured column reads {} x the model's, close to {}, the factor \
                 from {si} to {logged}: it looks logged in {logged}, and the measurements must \
                 be in the model's SI unit ({si}); convert the column",
                four_digits(ratio),
                four_digits(*f)
            )
        })
}

/// The largest finite magnitude in `x` (0 when there is none).
pub fn largest_magnitude(x: &[f64]) -> f64 {
    x.iter()
        .filter(|v| v.is_finite())
        .fold(0.0f64, |a, v| a.max(v.abs()))
}

/// A header's declared unit (after the reader's conversion to SI) against the model's unit of
/// the variable: an error naming the column when they differ (a unit the reader knows no
/// conversion for).
fn declared_units_agree(m: &Measurements, units: &HashMap<String, String>) -> Result<(), String> {
    for c in &m.columns {
        let (Some((declared, written)), Some(model)) = (&c.si_unit, units.get(&c.name)) else {
            continue;
        };
        if declared != model {
            let declared = if declared == written {
                declared.clone()
            } else {
                format!("{written} (in SI {declared})")
            };
            let known: Vec<&str> = UNIT_FACTORS
                .iter()
                .filter(|(si, _, _)| si == model)
                .map(|(_, _, logged)| *logged)
                .collect();
            return Err(format!(
                "{}: column '{}' declares the unit {declared} in its header, but the model's {} \
                 is in {model}{}; give it in {model}{}",
                m.file,
                c.name,
                c.name,
                if known.is_empty() {
                    String::new()
                } else {
                    format!(" (the reader converts {})", known.join(", "))
                },
                if known.is_empty() {
                    ""
                } else {
                    " or one of those"
                }
            ));
        }
    }
    Ok(())
}

/// What is checked before the run: a header's unit the model does not use is no measurement of
/// its variable (an error), and a time column in ms would make the run a thousand times too
/// long (an error unless `ignore_slips`; the time slips found otherwise).
fn checks_before_run(
    m: &Measurements,
    units: &HashMap<String, String>,
    ignore_slips: bool,
) -> Result<(Vec<String>, Option<String>), String> {
    declared_units_agree(m, units)?;
    let (slips, seconds_confirmed) = time_unit_evidence(m, units);
    // No pair to decide: a warning, not a refusal (a coarse log is possible).
    let coarse = (slips.is_empty() && !seconds_confirmed)
        .then(|| coarse_time_base_warning(m))
        .flatten();
    if slips.is_empty() || ignore_slips {
        Ok((slips, coarse))
    } else {
        Err(slips.join("; "))
    }
}

/// The unit of the rate of change of a quantity in `unit`, as the models spell units.
fn per_second(unit: &str) -> String {
    match unit {
        "J" => "W".into(),
        "1" | "" => "1/s".into(),
        u if u.ends_with("/s") => format!("{u}2"),
        u if u.ends_with("/s2") => format!("{}3", &u[..u.len() - 1]),
        u => format!("{u}/s"),
    }
}

/// The least-squares slope of the central-difference derivative of `x` against time `t` on
/// `y`, and their correlation (None with fewer than 20 usable samples).
fn derivative_slope(t: &[f64], x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let (mut dy, mut yy, mut dd, mut n) = (0.0, 0.0, 0.0, 0usize);
    for i in 1..t.len().saturating_sub(1) {
        let dt = t[i + 1] - t[i - 1];
        let d = (x[i + 1] - x[i - 1]) / dt;
        if d.is_finite() && y[i].is_finite() && dt > 0.0 {
            dy += d * y[i];
            yy += y[i] * y[i];
            dd += d * d;
            n += 1;
        }
    }
    (n >= 20 && yy > 0.0 && dd > 0.0).then(|| (dy / yy, dy / (dd * yy).sqrt()))
}

/// A time column logged in ms (or min, h) instead of s: two logged columns of which one is
/// the other's rate of change by their units (a speed and an acceleration, a distance and a
/// speed) say which unit the time was logged in, whatever the model. Against a time in ms a
/// speed's slope is a thousandth of the logged acceleration. Nothing when any such pair agrees
/// with seconds, or none is correlated enough to tell (|r| < 0.7).
pub fn time_unit_slips(m: &Measurements, units: &HashMap<String, String>) -> Vec<String> {
    time_unit_evidence(m, units).0
}

/// A record's samples this far apart (median, s) are coarser than any vehicle log's: see
/// [`coarse_time_base_warning`].
pub const COARSE_SAMPLE_INTERVAL_S: f64 = 5.0;

/// Without a pair of a signal and its rate to decide the time's unit: a median sample
/// interval of [`COARSE_SAMPLE_INTERVAL_S`] or more is what a time in ms makes of a log at 5 ms
/// or slower (a 10 Hz log reads 100 s apart), and no vehicle's dynamics are logged that coarse.
pub fn coarse_time_base_warning(m: &Measurements) -> Option<String> {
    let mut dt: Vec<f64> = m
        .time
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    if dt.len() < 2 {
        return None;
    }
    dt.sort_by(f64::total_cmp);
    let median = dt[dt.len() / 2];
    (median >= COARSE_SAMPLE_INTERVAL_S).then(|| {
        format!(
            "{}: the samples are {} s apart (median), coarser than any vehicle's dynamics: if \
             the time column is in ms, they are {} ms apart and the run spans 1000 times the \
             record's real length (no logged signal and its rate of change, such as a speed \
             and an acceleration, are there to tell); convert the time to s",
            m.file,
            four_digits(median),
            four_digits(median)
        )
    })
}

/// The slips [`time_unit_slips`] reports, and whether a pair confirmed the time in s.
fn time_unit_evidence(m: &Measurements, units: &HashMap<String, String>) -> (Vec<String>, bool) {
    let cols: Vec<&Column> = m
        .columns
        .iter()
        .filter(|c| units.contains_key(&c.name))
        .collect();
    let mut slips = Vec::new();
    for x in &cols {
        let rate = per_second(&units[&x.name]);
        for y in cols.iter().filter(|y| units[&y.name] == rate) {
            let Some((slope, r)) = derivative_slope(&m.time, &x.values, &y.values) else {
                continue;
            };
            if r < 0.7 {
                continue;
            }
            if (slope - 1.0).abs() < 0.2 {
                return (vec![], true);
            }
            // Against a time logged in a unit of `f` seconds, the rate reads `f` times the
            // logged derivative (in ms: 0.001).
            if let Some((unit, f)) = TIME_UNITS
                .iter()
                .filter(|(_, f)| *f != 1.0)
                .find(|(_, f)| (slope / f - 1.0).abs() < 0.2)
            {
                slips.push(format!(
                    "{}: the time column looks logged in {unit}, not s: the rate of change of \
                     '{}' against it is {} times the logged '{}' (correlation {:.2}; 1 with the \
                     time in s, {} with it in {unit}), so the run would span {} times the \
                     record's real length; convert the time to s (--ignore-unit-slips goes on \
                     anyway)",
                    m.file,
                    x.name,
                    four_digits(slope),
                    y.name,
                    r,
                    f,
                    four_digits(1.0 / f)
                ));
            }
        }
    }
    slips.truncate(1);
    (slips, false)
}

/// `x` to four significant digits, in exponent form when small or large.
fn four_digits(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        format!("{x}")
    } else if !(0.01..1e4).contains(&x.abs()) {
        format!("{x:.3e}")
    } else {
        format!(
            "{:.*}",
            (3 - x.abs().log10().floor() as i32).clamp(0, 5) as usize,
            x
        )
    }
}

/// A unit slip or flipped sign of a compared trace: the affine map `c` removes at least 90 %
/// of a failing signal's squared error (more than 3 noise sigmas RMS, noise sigma `sigma`)
/// with a gain at one of the unit's factors or at -1. `magnitudes`: the largest magnitudes of
/// the simulated and measured traces, when known (see [`unit_slip_of`]).
pub fn unit_slip_hint(
    name: &str,
    unit: Option<&str>,
    sigma: f64,
    c: &Calibration,
    magnitudes: Option<(f64, f64)>,
) -> Option<String> {
    let fails = c.rms_before > 3.0 * sigma.max(0.0) && c.rms_before > 0.0;
    let explained = c.rms_after * c.rms_after <= 0.1 * c.rms_before * c.rms_before;
    // The gain must be what removes the error: on a trace that hardly moves, the map's gain is
    // whatever the noise makes it, and an offset alone does as well.
    let by_the_gain = c.rms_after * c.rms_after <= 0.1 * c.rms_offset_only * c.rms_offset_only
        && c.rms_offset_only > 3.0 * sigma.max(0.0);
    if !(fails && explained && by_the_gain && c.gain.is_finite()) {
        return None;
    }
    unit_slip_of(name, unit, c.gain, magnitudes)
}

/// A unit slip of an accumulated total (distance, fuel, energy; noise sigma `sigma`): its change
/// over the record measured against simulated, at one of the unit's factors or at -1, when the
/// two changes differ by more than ten noise sigmas (a total that hardly moves, such as the
/// fuel of an electric drive, has a ratio the noise makes).
pub fn total_unit_slip_hint(t: &TotalError, sigma: f64) -> Option<String> {
    let material = (t.measured - t.simulated).abs() > 10.0 * sigma.max(0.0);
    if !(material && t.simulated.abs() > 1e-12 && t.measured.is_finite() && t.simulated.is_finite())
    {
        return None;
    }
    unit_slip_of(&t.signal, t.unit.as_deref(), t.measured / t.simulated, None)
}

/// Error of an accumulated quantity (fuel used, an energy) over the record.
#[derive(Clone, Debug, Serialize)]
pub struct TotalError {
    pub signal: String,
    pub unit: Option<String>,
    /// Change over the record (last minus first valid sample).
    pub measured: f64,
    pub simulated: f64,
    /// (simulated - measured) / |measured| in percent.
    pub error_percent: Option<f64>,
}

/// A system's master algorithm and the communication step it ran at.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Master {
    /// `gauss-seidel` (connection order) or `jacobi`.
    pub algorithm: Algorithm,
    pub step_s: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct CompareReport {
    pub model: String,
    pub model_kind: &'static str,
    pub measurements: String,
    pub samples: usize,
    pub start_s: f64,
    pub stop_s: f64,
    pub step_s: Option<f64>,
    /// How a system was stepped (absent for a lone FMU, which replays the record's times).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub master: Option<Master>,
    pub inputs: Vec<String>,
    pub parameters: Vec<(String, String)>,
    pub road_load: Option<RoadLoad>,
    pub window_options: WindowOptions,
    pub signals: Vec<SignalResult>,
    pub totals: Vec<TotalError>,
    pub warnings: Vec<String>,
    /// Compared columns (or totals) that look logged in another unit or with the other sign
    /// convention ([`unit_slip_hint`]); each is among the warnings too.
    pub unit_slips: Vec<String>,
}

/// Everything compare computed: the report plus the traces for plots.
pub struct Outcome {
    pub report: CompareReport,
    /// Measurement time base.
    pub time: Vec<f64>,
    /// (name, measured, simulated at the measurement times) per compared signal.
    pub signals: Vec<(String, Vec<f64>, Vec<f64>)>,
    /// The simulation on its own grid.
    pub sim: SimTraces,
}

/// Simulated traces on the simulation's communication grid.
#[derive(Clone, Debug, Default)]
pub struct SimTraces {
    pub time: Vec<f64>,
    pub columns: Vec<(String, Vec<f64>)>,
}

impl SimTraces {
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .find(|c| c.0 == name)
            .map(|c| c.1.as_slice())
    }

    /// Linear interpolation of column `name` onto `t` (NaN outside the simulated span).
    pub fn at_times(&self, name: &str, t: &[f64]) -> Option<Vec<f64>> {
        let x = self.column(name)?;
        let ts = &self.time;
        Some(
            t.iter()
                .map(|&tk| {
                    let k = ts.partition_point(|&s| s < tk - 1e-9);
                    if k >= ts.len() {
                        return f64::NAN;
                    }
                    if (ts[k] - tk).abs() <= 1e-9 || k == 0 {
                        return if (ts[k] - tk).abs() <= 1e-9 {
                            x[k]
                        } else {
                            f64::NAN
                        };
                    }
                    let w = (tk - ts[k - 1]) / (ts[k] - ts[k - 1]);
                    x[k - 1] + w * (x[k] - x[k - 1])
                })
                .collect(),
        )
    }

    pub fn write_csv(&self, path: &Path) -> Result<(), String> {
        use std::fmt::Write as _;
        let mut s = String::from("time");
        for (n, _) in &self.columns {
            s.push(',');
            s.push_str(n);
        }
        s.push('\n');
        for (k, t) in self.time.iter().enumerate() {
            let _ = write!(s, "{t}");
            for (_, v) in &self.columns {
                let _ = write!(s, ",{}", v[k]);
            }
            s.push('\n');
        }
        std::fs::write(path, s).map_err(|e| format!("cannot write {}: {e}", path.display()))
    }
}

/// The variable names whose traces annotate the failing windows.
pub const ANNOTATION_VARIABLES: &[&str] = &[
    "gear",
    "engine_on",
    "engine_speed",
    "motor_torque",
    "motor1_torque",
    "motor2_torque",
    "front_traction_limited",
    "rear_traction_limited",
    "battery_soc",
    "speed",
    "vehicle_speed",
];

pub(crate) fn classify_var(v: Option<&crate::runner::fmu::VarDesc>) -> VarClass {
    let Some(v) = v else {
        return VarClass::Unknown;
    };
    if v.ty == VarType::String {
        return VarClass::Other("a String variable".into());
    }
    match v.causality.as_str() {
        "input" => VarClass::Input,
        "output" | "local" => VarClass::Output,
        "parameter" | "calculatedParameter" => VarClass::Other("a parameter (use --set)".into()),
        other => VarClass::Other(format!("of causality {other}")),
    }
}

fn parse_value(name: &str, text: &str, ty: VarType) -> Result<Value, String> {
    let bad = || format!("--set {name}={text}: not a valid {ty:?}");
    Ok(match ty {
        VarType::Real => Value::Real(text.parse().map_err(|_| bad())?),
        VarType::Integer => Value::Integer(text.parse().map_err(|_| bad())?),
        VarType::Boolean => Value::Boolean(match text {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => return Err(bad()),
        }),
        VarType::String => Value::String(text.to_string()),
    })
}

pub fn value_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Real(x) => Some(*x),
        Value::Integer(x) => Some(*x as f64),
        Value::Boolean(b) => Some(*b as i32 as f64),
        Value::String(_) => None,
    }
}

/// Road load from a parameter lookup (the plant's names: mass, rolling_f0, rolling_f1,
/// gravity, air_density, drag_area or drag_coefficient x frontal_area).
fn road_load_from(p: &dyn Fn(&str) -> Option<f64>) -> Option<RoadLoad> {
    let mass = p("mass")?;
    // The cars' f0 (1 + f1 v), or the bus's C_h (0.0041 + c v) = 0.0041 C_h (1 + c / 0.0041 v).
    let (f0, f1) = match p("rolling_f0") {
        Some(f0) => (f0, p("rolling_f1").unwrap_or(0.0)),
        None => {
            let base = crate::models::power_split_bus::ROLLING_BASE_COEFFICIENT;
            let c_h = p("rolling_coefficient_scale")?;
            let c = p("rolling_speed_coefficient").unwrap_or(0.0);
            (base * c_h, c / base)
        }
    };
    let g = p("gravity").unwrap_or(9.80665);
    let rho = p("air_density").unwrap_or(1.2);
    let cda = p("drag_area").or_else(|| Some(p("drag_coefficient")? * p("frontal_area")?))?;
    Some(RoadLoad::from_plant(mass, f0, f1, g, rho, cda))
}

pub fn median_dt(t: &[f64]) -> f64 {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(|a, b| a.total_cmp(b));
    d[d.len() / 2]
}

/// The communication step a record's time base implies: its median interval, snapped to the
/// span divided by a whole number of steps when that is within 1e-6 of it. Times written in
/// decimal (0.1, 0.2, ... 40.1) differ by intervals a few ulps either side of 0.1, and their
/// median is one of those: a system run at 0.09999999999999432 s instead of 0.1 s counts its
/// controllers' timers one step longer (5 s of 0.1 s steps add up to just under 5), and in a
/// closed loop that moved an engine start by a step and then cancelled it, where the record
/// made at 0.1 s had the engine run for 5 s.
pub fn record_step(t: &[f64]) -> f64 {
    let med = median_dt(t);
    let span = t[t.len() - 1] - t[0];
    let n = (span / med).round();
    if n >= 1.0 && ((span / n) - med).abs() <= 1e-6 * med {
        span / n
    } else {
        med
    }
}

/// Seconds to the microsecond, without trailing zeros, for an option to pass: fmpy's times
/// accumulate t += h, and 0.09999999999998153 is its 0.1.
fn plain_seconds(x: f64) -> String {
    let t = format!("{x:.6}");
    let t = t.trim_end_matches('0').trim_end_matches('.');
    if t == "-0" {
        "0".into()
    } else {
        t.to_string()
    }
}

/// Read the record at `path` and move its times by `shift_s` ([`CompareOptions::time_shift_s`]).
pub fn read_record(
    path: &Path,
    classify: &dyn Fn(&str) -> measurements::VarClass,
    shift_s: f64,
) -> Result<Measurements, String> {
    if !shift_s.is_finite() {
        return Err(format!(
            "--time-shift {shift_s}: the shift must be a finite number of seconds"
        ));
    }
    let mut m = measurements::read(path, classify)?;
    if shift_s != 0.0 {
        m.time.iter_mut().for_each(|t| *t += shift_s);
        m.warnings.push(format!(
            "{}: every time moved by {shift_s:+} s (--time-shift): the record runs from {} s",
            m.file, m.time[0]
        ));
    }
    Ok(m)
}

/// A signal that depends on time alone (the driver's cycle speed) and lags the model by a
/// quarter of a communication step `step_s` or more says the record's clock is off, not the
/// model: fmpy.ssp labels each row with the start of the step whose results it holds, so its
/// records lead by one step (a record of `hev5_iw` made by fmpy.ssp at 10 ms: driver.cycle_speed
/// at -0.0097 s; the engine speed 1.49 rad/s RMS off with `--jacobi`, 1.006 once moved, the
/// noise 1). Nothing at a correlation below 0.99, where the lag is no clock's.
/// `shifted_s`: the `--time-shift` already given, to which the one named adds.
pub fn clock_offset_warning(
    signal: &str,
    lag_s: f64,
    corr: f64,
    step_s: f64,
    shifted_s: f64,
) -> Option<String> {
    if !(corr >= 0.99 && lag_s.abs() >= 0.25 * step_s) {
        return None;
    }
    // A whole number of steps when the lag is within a quarter step of one (fmpy's is one
    // step): moved so, the record leaves less than the quarter step that called for it.
    let steps = (-lag_s / step_s).round();
    let more = if steps != 0.0 && (-lag_s - steps * step_s).abs() < 0.25 * step_s {
        steps * step_s
    } else {
        -lag_s
    };
    let shift = shifted_s + more;
    Some(format!(
        "{signal} depends on time alone, yet it {} the model by {} s: the record's clock is off, \
         not the model ({}); pass --time-shift {} to move the record's times",
        if lag_s < 0.0 { "leads" } else { "lags" },
        four_digits(lag_s.abs()),
        if lag_s < 0.0 {
            "time stamps early: fmpy.ssp, for one, labels each row with the start of the step \
             whose results it holds"
        } else {
            "time stamps taken late"
        },
        plain_seconds(shift)
    ))
}

/// A system runs at the record's sample interval unless `--step` says otherwise, so a 10 Hz
/// record closes the loop at 10 Hz: controllers that sample every `rate_s` then see the plant
/// a whole interval late. That is how `synth --system` makes its records, but a vehicle (or a
/// co-simulation at the controllers' rate) closes it at their rate, and the two differ by that
/// alone: a clean record of `hev5_iw` made by fmpy.ssp at 10 ms read 8.8 rad/s RMS of engine
/// speed off at the record's 0.1 s, 2.0 at `--step 0.01` (noise 1 rad/s), 1.49 with `--jacobi`
/// as well.
pub fn slow_loop_warning(step_s: f64, rate_s: f64) -> Option<String> {
    if !(rate_s.is_finite() && rate_s > 0.0 && step_s > 1.5 * rate_s) {
        return None;
    }
    let (step, rate) = (plain_seconds(step_s), plain_seconds(rate_s));
    Some(format!(
        "the system runs at the record's sample interval, {step} s, so its controllers, which \
         sample every {rate} s, see the plant up to {step} s late: right for a record that \
         `synth --system` made (it runs so too), not for one logged on a vehicle or made by a \
         co-simulation at the controllers' rate; for those pass --step {rate} (and \
         --jacobi for a co-simulation with a Jacobi master, such as fmpy.ssp's)"
    ))
}

/// A closed loop runs at one communication step, and its controllers count time in steps: a
/// record whose intervals are not one step (a logger's jitter, dropped samples) does not say
/// which step its vehicle ran at. The warning names the spread and the step taken.
pub fn uneven_time_base_warning(t: &[f64]) -> Option<String> {
    if t.len() < 3 {
        return None;
    }
    let h = record_step(t);
    let (lo_f, hi_f) = t
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), d| {
            (a.min(d), b.max(d))
        });
    // Decimal times differ from the step by ulps; anything beyond 1e-6 is the record's own.
    // Microseconds are what a logger's jitter is read in.
    let us = |x: f64| {
        let s = format!("{x:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    let (lo, hi) = (us(lo_f), us(hi_f));
    ((hi_f - h).max(h - lo_f) > 1e-6 * h).then(|| {
        format!(
            "the record's sample intervals range from {lo} s to {hi} s; the system runs at one \
             communication step, {h} s (the median interval), and its controllers count time in \
             such steps: give --step with the step the vehicle's controllers ran at"
        )
    })
}

fn progress_bar(n: u64, msg: &str, on: bool) -> Option<indicatif::ProgressBar> {
    on.then(|| {
        let b = indicatif::ProgressBar::new(n);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {msg} [{bar:40}] {percent}% ({eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message(msg.to_string());
        b
    })
}

/// A lone FMU loaded from a `.fmu` (unpacked into a temporary folder kept alive) or a folder.
pub struct LoadedFmu {
    pub fmu: Fmu,
    _dir: Option<TempDir>,
}

pub fn load_fmu(path: &Path) -> Result<LoadedFmu, String> {
    if path.is_dir() {
        return Ok(LoadedFmu {
            fmu: Fmu::load(path, "model", false)?,
            _dir: None,
        });
    }
    if !path.exists() {
        return Err(format!("{}: no such FMU", path.display()));
    }
    let d = TempDir::new("compare-fmu")?;
    extract(path, &d.path, Limits::default())?;
    Ok(LoadedFmu {
        fmu: Fmu::load(&d.path, "model", false)?,
        _dir: Some(d),
    })
}

/// Classify measurement columns against a lone FMU.
pub fn fmu_classifier(fmu: &Fmu) -> impl Fn(&str) -> VarClass + '_ {
    move |n: &str| classify_var(fmu.md.var(n))
}

/// Run a lone FMU with the measured inputs replayed: parameters from `sets` (set in
/// initialization mode), inputs set before every step (see [`Replay`]), every output, local and
/// input recorded at every communication point. The grid is the measurement's time base, or
/// `t0, t0 + step, ...` up to its last time.
pub fn simulate_fmu(
    fmu: &mut Fmu,
    m: &Measurements,
    sets: &[(String, String)],
    step: Option<f64>,
    progress: bool,
) -> Result<SimTraces, String> {
    let t0 = m.time[0];
    let tn = *m.time.last().unwrap();
    let grid: Vec<f64> = match step {
        None => m.time.clone(),
        Some(h) => {
            if !(h > 0.0 && h.is_finite()) {
                return Err(format!("--step {h}: must be a positive number of seconds"));
            }
            let n = ((tn - t0) / h - 1e-9).ceil() as usize;
            (0..=n).map(|k| (t0 + k as f64 * h).min(tn)).collect()
        }
    };
    let name = fmu.md.model_name.clone();
    let call = |e: crate::runner::fmu::CallError, t: f64| {
        format!(
            "FMU {name} returned {} from {} at t = {t} s",
            status_name(e.status),
            e.function
        )
    };
    fmu.setup_and_enter_init(t0, Some(tn))
        .map_err(|e| call(e, t0))?;
    for (k, text) in sets {
        let v = fmu
            .md
            .var(k)
            .ok_or_else(|| format!("--set {k}: the FMU {name} has no variable '{k}'"))?
            .clone();
        let value = parse_value(k, text, v.ty)?;
        let r = match value {
            Value::Real(x) => fmu.set_real(&[v.vr], &[x]),
            Value::Integer(x) => fmu.set_integer(&[v.vr], &[x as i32]),
            Value::Boolean(b) => fmu.set_boolean(&[v.vr], &[b as i32]),
            Value::String(s) => fmu.set_string(v.vr, &s),
        };
        r.map_err(|e| format!("--set {k}={text}: {}", status_name(e.status)))?;
    }
    // Inputs: (type, vr, replay).
    let inputs: Vec<(VarType, u32, Replay)> = m
        .inputs()
        .filter_map(|c| {
            let v = fmu.md.var(&c.name)?;
            Some((v.ty, v.vr, Replay::new(&m.time, &c.values)))
        })
        .collect();
    let set_inputs = |fmu: &mut Fmu, t: f64| -> Result<(), String> {
        for (ty, vr, rep) in &inputs {
            let Some((x, _)) = rep.at(t) else { continue };
            let r = match ty {
                VarType::Real => fmu.set_real(&[*vr], &[x]),
                VarType::Integer => fmu.set_integer(&[*vr], &[x.round() as i32]),
                VarType::Boolean => fmu.set_boolean(&[*vr], &[(x > 0.5) as i32]),
                VarType::String => Ok(()),
            };
            r.map_err(|e| call(e, t))?;
        }
        Ok(())
    };
    set_inputs(fmu, t0)?;
    fmu.exit_init().map_err(|e| call(e, t0))?;
    let rec: Vec<(String, VarType, u32)> = fmu
        .md
        .variables
        .iter()
        .filter(|v| {
            v.ty != VarType::String && matches!(v.causality.as_str(), "output" | "local" | "input")
        })
        .map(|v| (v.name.clone(), v.ty, v.vr))
        .collect();
    let mut out = SimTraces {
        time: Vec::with_capacity(grid.len()),
        columns: rec
            .iter()
            .map(|r| (r.0.clone(), Vec::with_capacity(grid.len())))
            .collect(),
    };
    // One fmi2Get call per type and step (a call per variable cost as much as the steps).
    let of_type = |want: VarType| -> (Vec<usize>, Vec<u32>) {
        rec.iter()
            .enumerate()
            .filter(|(_, r)| r.1 == want)
            .map(|(k, r)| (k, r.2))
            .unzip()
    };
    let (real_cols, real_vrs) = of_type(VarType::Real);
    let (int_cols, int_vrs) = of_type(VarType::Integer);
    let (bool_cols, bool_vrs) = of_type(VarType::Boolean);
    let mut reals = vec![0.0; real_vrs.len()];
    let mut ints = vec![0; int_vrs.len()];
    let mut bools = vec![0; bool_vrs.len()];
    let mut record = |fmu: &Fmu, t: f64, out: &mut SimTraces| -> Result<(), String> {
        out.time.push(t);
        if !real_vrs.is_empty() {
            fmu.get_real(&real_vrs, &mut reals)
                .map_err(|e| call(e, t))?;
        }
        if !int_vrs.is_empty() {
            fmu.get_integer(&int_vrs, &mut ints)
                .map_err(|e| call(e, t))?;
        }
        if !bool_vrs.is_empty() {
            fmu.get_boolean(&bool_vrs, &mut bools)
                .map_err(|e| call(e, t))?;
        }
        for (&k, &x) in real_cols.iter().zip(&reals) {
            out.columns[k].1.push(x);
        }
        for (&k, &x) in int_cols.iter().zip(&ints) {
            out.columns[k].1.push(x as f64);
        }
        for (&k, &x) in bool_cols.iter().zip(&bools) {
            out.columns[k].1.push((x != 0) as i32 as f64);
        }
        Ok(())
    };
    record(fmu, t0, &mut out)?;
    let bar = progress_bar(grid.len() as u64, &name, progress && grid.len() > 2000);
    for k in 0..grid.len() - 1 {
        let (t, h) = (grid[k], grid[k + 1] - grid[k]);
        set_inputs(fmu, t)?;
        fmu.do_step(t, h).map_err(|e| call(e, t))?;
        record(fmu, grid[k + 1], &mut out)?;
        if let Some(b) = &bar {
            if k % 256 == 0 {
                b.set_position(k as u64);
            }
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let _ = fmu.terminate();
    Ok(out)
}

/// Classify measurement columns against a system: `component.variable`; inputs connected
/// inside the system are not replayable.
pub fn system_classifier<'a>(
    decl: &'a crate::runner::ssd::SystemDecl,
    mds: &'a [(String, ModelDescription)],
) -> impl Fn(&str) -> VarClass + 'a {
    let connected: Vec<String> = decl
        .connections
        .iter()
        .map(|c| format!("{}.{}", c.end_element, c.end_connector))
        .collect();
    move |n: &str| -> VarClass {
        let Some((comp, var)) = n.split_once('.') else {
            return VarClass::Unknown;
        };
        let Some((_, md)) = mds.iter().find(|f| f.0 == comp) else {
            return VarClass::Unknown;
        };
        match classify_var(md.var(var)) {
            VarClass::Input if connected.iter().any(|c| c == n) => VarClass::Other(
                "an input connected inside the system (its connection drives it, not the \
                     record)"
                    .into(),
            ),
            c => c,
        }
    }
}

/// Run options of a system over the measurement's time span: communication step `step` or
/// the measurement's median sample interval, `sets` as overrides, `record` recorded.
pub fn system_options(
    m: &Measurements,
    sets: &[(String, String)],
    record: Vec<String>,
    step: Option<f64>,
    jacobi: bool,
) -> Options {
    Options {
        start_time: Some(m.time[0]),
        stop_time: Some(*m.time.last().unwrap()),
        step_size: step.unwrap_or_else(|| record_step(&m.time)),
        algorithm: if jacobi {
            Algorithm::Jacobi
        } else {
            Algorithm::GaussSeidel
        },
        overrides: sets.to_vec(),
        record,
        progress: false,
        ..Options::default()
    }
}

/// Run a loaded system once and reset its FMUs (fmi2Reset), so the same instances run again.
pub fn run_system(sys: &mut System, opts: &Options) -> Result<SimTraces, String> {
    let mut buf = Vec::new();
    let r = sys.run(opts, &mut buf).map_err(|e| e.message);
    for f in sys.fmus.iter_mut() {
        f.reset()
            .map_err(|e| format!("{}: fmi2Reset failed: {}", f.name, status_name(e.status)))?;
    }
    r?;
    let text = String::from_utf8(buf).map_err(|_| "system results are not UTF-8")?;
    parse_results(&text)
}

/// Parse a results CSV written by [`System::run`].
fn parse_results(text: &str) -> Result<SimTraces, String> {
    let mut lines = text.lines();
    let header = lines.next().ok_or("the system wrote no results")?;
    let names: Vec<&str> = header.split(',').collect();
    let mut out = SimTraces {
        time: Vec::new(),
        columns: names[1..]
            .iter()
            .map(|n| (n.to_string(), Vec::new()))
            .collect(),
    };
    for line in lines {
        for (c, cell) in line.split(',').enumerate() {
            let x: f64 = cell
                .parse()
                .map_err(|_| format!("system results: '{cell}' is not a number"))?;
            if c == 0 {
                out.time.push(x);
            } else if c <= out.columns.len() {
                out.columns[c - 1].1.push(x);
            }
        }
    }
    Ok(out)
}

fn input_gap_warnings(m: &Measurements) -> Vec<String> {
    let mut w = Vec::new();
    for c in m.inputs() {
        let valid: Vec<usize> = (0..c.values.len())
            .filter(|&i| c.values[i].is_finite())
            .collect();
        let gaps: Vec<(f64, f64)> = valid
            .windows(2)
            .filter(|p| p[1] > p[0] + 1 && m.time[p[1]] - m.time[p[0]] > MAX_INTERPOLATION_GAP_S)
            .map(|p| (m.time[p[0]], m.time[p[1]]))
            .collect();
        if let Some(&(a, b)) = gaps.first() {
            w.push(format!(
                "input '{}': {} gap{} longer than {MAX_INTERPOLATION_GAP_S} s (first {a} s .. {b} s), \
                 held at the last valid value rather than interpolated",
                c.name,
                gaps.len(),
                if gaps.len() > 1 { "s" } else { "" }
            ));
        }
    }
    w
}

/// The replayed input columns of `m` that leave their variable's `[min, max]`: the model clamps
/// an input to its range, so the run sees the range's end where the record says more, and the
/// error that follows is the record's, not the model's. A factor that would bring the column
/// inside (degrees for rad, per cent for a fraction) is named.
/// The FMU's inputs that no column of the record drives: the run holds them at their start
/// values. A record with none of them drives nothing, and is most likely a simulation result
/// written without its inputs (fmpy's `simulate_fmu` returns the outputs only).
fn missing_input_warnings(m: &Measurements, md: &ModelDescription) -> Vec<String> {
    let inputs: Vec<&crate::runner::fmu::VarDesc> = md
        .variables
        .iter()
        .filter(|v| v.causality == "input" && v.ty != VarType::String)
        .collect();
    let absent: Vec<&&crate::runner::fmu::VarDesc> = inputs
        .iter()
        .filter(|v| m.column(&v.name).is_none())
        .collect();
    // A road grade held at zero is the level road most records are taken on: named only when
    // nothing at all drives the model.
    let missing: Vec<String> = absent
        .iter()
        .filter(|v| absent.len() == inputs.len() || !v.name.contains("grade"))
        .map(|v| {
            let start = v.start.as_deref().unwrap_or("0");
            let unit = v
                .unit
                .as_deref()
                .map(|u| format!(" {u}"))
                .unwrap_or_default();
            format!("{} = {start}{unit}", v.name)
        })
        .collect();
    if missing.is_empty() {
        return Vec::new();
    }
    if absent.len() == inputs.len() {
        return vec![format!(
            "{}: no column drives an input of {} (expected {}): the model runs undriven, every \
             input at its start value, and its comparison says nothing about the record; a \
             record for a lone FMU must log what drove it beside what it measured (fmpy's \
             simulate_fmu result holds the outputs only: write the input signals' columns too)",
            m.file,
            md.model_name,
            inputs
                .iter()
                .map(|v| v.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )];
    }
    vec![format!(
        "{}: no column for the input{} {}; held at {} start value{} over the whole run",
        m.file,
        if missing.len() == 1 { "" } else { "s" },
        missing.join(", "),
        if missing.len() == 1 { "its" } else { "their" },
        if missing.len() == 1 { "" } else { "s" },
    )]
}

fn input_range_warnings(m: &Measurements, md: &ModelDescription) -> Vec<String> {
    let mut w = Vec::new();
    for c in m.inputs() {
        let Some(v) = md.var(&c.name) else { continue };
        let (lo, hi) = (
            v.min.unwrap_or(f64::NEG_INFINITY),
            v.max.unwrap_or(f64::INFINITY),
        );
        let out: Vec<usize> = (0..c.values.len())
            .filter(|&i| c.values[i].is_finite() && !(lo..=hi).contains(&c.values[i]))
            .collect();
        let Some(&first) = out.first() else { continue };
        let unit = v.unit.as_deref().unwrap_or("");
        let largest = largest_magnitude(&c.values);
        let guess = match unit {
            "rad" if largest <= 90.0 => {
                " (its largest magnitude fits degrees: is it logged in deg? The model takes rad)"
            }
            "1" if largest <= 100.0 => {
                " (its largest magnitude fits a percentage: is it logged in %? The model takes a \
                 fraction)"
            }
            _ => "",
        };
        w.push(format!(
            "{}: input column '{}' leaves the variable's range [{lo}, {hi}] {unit} in {} of {} \
             samples (first at t = {} s: {}){guess}; the model clamps its inputs to their range, \
             so the run does not see what the record says there",
            m.file,
            c.name,
            out.len(),
            c.values.len(),
            m.time[first],
            c.values[first]
        ));
    }
    w
}

/// A compared signal fails this badly (RMS error in noise sigmas) before the replayed inputs
/// are rerun in other units: a torque in kN.m leaves the vehicle standing, far beyond it.
const INPUT_SLIP_FAILING_SIGMA: f64 = 10.0;

/// The squared error of each compared column of `m` against `sim`, in noise sigmas `sigmas`
/// (those of the first run when None; returned).
fn compared_ssr(m: &Measurements, sim: &SimTraces, sigmas: Option<&[f64]>) -> (f64, Vec<f64>, f64) {
    let mut total = 0.0;
    let mut used = Vec::new();
    let mut worst = 0.0f64;
    for (k, c) in m.compared().enumerate() {
        let Some(s) = sim.at_times(&c.name, &m.time) else {
            used.push(0.0);
            continue;
        };
        let r: Vec<f64> = s.iter().zip(&c.values).map(|(a, b)| a - b).collect();
        let sigma = match sigmas {
            Some(v) => v.get(k).copied().unwrap_or(0.0),
            None => noise_sigma(&r),
        };
        used.push(sigma);
        if sigma.is_nan() || sigma <= 0.0 {
            continue;
        }
        let (ss, n) = r
            .iter()
            .filter(|x| x.is_finite())
            .fold((0.0, 0usize), |(a, n), x| (a + (x / sigma).powi(2), n + 1));
        total += ss;
        if n > 0 {
            worst = worst.max((ss / n as f64).sqrt());
        }
    }
    (total, used, worst)
}

/// Replayed input columns logged in another unit (a torque in kN.m, a grade in degrees) or
/// with the other sign convention: the output's affine map cannot see them (a torque a
/// thousand times too small leaves the vehicle standing, no scale of the model's trace makes
/// it drive), so where a compared signal fails by more than [`INPUT_SLIP_FAILING_SIGMA`], the
/// lone FMU is rerun with each input read in each of its unit's other units and negated. A
/// reading that leaves at most a tenth of the compared signals' squared error is named.
fn input_unit_slips(
    fmu: &mut Fmu,
    m: &Measurements,
    sets: &[(String, String)],
    step: Option<f64>,
    sim: &SimTraces,
) -> Vec<String> {
    let (before, sigmas, worst) = compared_ssr(m, sim, None);
    if worst.is_nan() || worst <= INPUT_SLIP_FAILING_SIGMA || before.is_nan() || before <= 0.0 {
        return vec![];
    }
    let mut best: Option<(f64, String)> = None;
    for (k, c) in m.columns.iter().enumerate() {
        if c.role != Role::Input {
            continue;
        }
        let Some(unit) = fmu.md.var(&c.name).and_then(|v| v.unit.clone()) else {
            continue;
        };
        // A per-cent command leaves its fraction's range, which the range check names.
        let readings = UNIT_FACTORS
            .iter()
            .filter(|(si, _, logged)| *si == unit && *logged != "%")
            .map(|(_, f, logged)| {
                (
                    *f,
                    format!(
                        "looks logged in {logged}, not {unit}: read so (x {})",
                        four_digits(1.0 / f)
                    ),
                )
            })
            .chain(std::iter::once((
                -1.0,
                "looks logged with the other sign convention: read negated".to_string(),
            )));
        for (f, what) in readings {
            let mut read = m.clone();
            read.columns[k].values.iter_mut().for_each(|x| *x /= f);
            if fmu.reset().is_err() {
                return vec![];
            }
            let Ok(s2) = simulate_fmu(fmu, &read, sets, step, false) else {
                continue;
            };
            let (after, _, _) = compared_ssr(m, &s2, Some(&sigmas));
            if after <= 0.1 * before && best.as_ref().is_none_or(|b| after < b.0) {
                best = Some((
                    after,
                    format!(
                        "{}: input column '{}' {what}, it leaves {} % of the compared signals' \
                         squared error; the inputs must be in the model's SI unit ({unit}) and \
                         sign convention, so convert the column{}",
                        m.file,
                        c.name,
                        four_digits(100.0 * after / before),
                        if f.abs() > 10.0 {
                            " (or, since that reading all but removes it, check that the column \
                             does not act on the vehicle as logged at all: another route's grade, \
                             a signal the vehicle never got)"
                        } else {
                            ""
                        }
                    ),
                ));
            }
        }
    }
    let _ = fmu.reset();
    best.map(|b| b.1).into_iter().collect()
}

/// Whether a compared variable is a vehicle speed (J2951 applies).
pub fn is_speed(name: &str) -> bool {
    matches!(
        name.rsplit('.').next().unwrap_or(name),
        "speed" | "vehicle_speed"
    )
}

/// Whether a compared variable accumulates fuel or energy (the total error in % applies).
pub fn is_total(name: &str) -> bool {
    let v = name.rsplit('.').next().unwrap_or(name);
    // Stored energies (kinetic, potential) and balance residuals are not accumulated.
    let state = matches!(v, "kinetic_energy" | "potential_energy" | "energy_residual");
    v == "fuel_used" || v.ends_with("_work") || (v.contains("energy") && !state)
}

/// A system's declaration and its components' model descriptions, read without instantiating
/// anything (to classify measurement columns before the run).
/// The outputs of a system that depend on time alone, `component.variable`: the driver's
/// cycle speed. No model parameter moves them, and their lag is the record's clock.
pub fn time_only_signals(mds: &[(String, ModelDescription)]) -> Vec<String> {
    mds.iter()
        .filter(|(_, md)| md.model_name == "Driver" && md.var("cycle_speed").is_some())
        .map(|(c, _)| format!("{c}.cycle_speed"))
        .collect()
}

pub fn system_descriptions(
    path: &Path,
) -> Result<
    (
        crate::runner::ssd::SystemDecl,
        Vec<(String, ModelDescription)>,
    ),
    String,
> {
    let is_ssd = path.extension().is_some_and(|e| e == "ssd");
    let mut _dir = None;
    let root: PathBuf = if is_ssd {
        path.parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."))
    } else {
        let d = TempDir::new("compare-ssp")?;
        extract(path, &d.path, Limits::default())?;
        let p = d.path.clone();
        _dir = Some(d);
        p
    };
    let ssd = if is_ssd {
        path.to_path_buf()
    } else {
        root.join("SystemStructure.ssd")
    };
    let text = std::fs::read_to_string(&ssd)
        .map_err(|e| format!("cannot read {} ({e})", ssd.display()))?;
    let read = crate::runner::ssd::reader_for_dir(&root);
    let decl = crate::runner::ssd::parse_ssd(&text, &path.display().to_string(), &read)?;
    let mut mds = Vec::new();
    for c in &decl.components {
        let rel = crate::runner::archive::safe_relative(&c.source)
            .ok_or_else(|| format!("component {}: bad source {}", c.name, c.source))?;
        let fmu = root.join(rel);
        let file = std::fs::File::open(&fmu)
            .map_err(|e| format!("component {}: cannot open {}: {e}", c.name, fmu.display()))?;
        let mut zip = zip::ZipArchive::new(file)
            .map_err(|e| format!("{}: not a zip archive: {e}", fmu.display()))?;
        let mut entry = zip
            .by_name("modelDescription.xml")
            .map_err(|e| format!("{}: no modelDescription.xml: {e}", fmu.display()))?;
        let mut xml = String::new();
        std::io::Read::read_to_string(&mut entry, &mut xml)
            .map_err(|e| format!("{}: {e}", fmu.display()))?;
        let label = format!("{}!modelDescription.xml", fmu.display());
        mds.push((c.name.clone(), parse_model_description(&xml, &label)?));
    }
    Ok((decl, mds))
}

/// Run the comparison.
pub fn compare(o: &CompareOptions) -> Result<Outcome, String> {
    let mut warnings = Vec::new();
    // A sensor's calibration acts on the recorded traces, after the model's run.
    let (model_sets, sensor_maps) = super::sensor::split_sets(&o.sets)?;
    let time_slips;
    let mut master = None;
    let mut clock_signals: Vec<String> = Vec::new();
    let mut input_slips = Vec::new();
    let (m, mut sim, units, road_load, model_name, kind) = match &o.model {
        ModelSource::Fmu(path) => {
            let mut lf = load_fmu(path)?;
            if o.jacobi {
                warnings.push(
                    "--jacobi is ignored: a lone FMU has no master algorithm (it replays the \
                     record)"
                        .to_string(),
                );
            }
            let m = read_record(&o.measurements, &fmu_classifier(&lf.fmu), o.time_shift_s)?;
            warnings.extend(m.warnings.iter().cloned());
            warnings.extend(input_gap_warnings(&m));
            warnings.extend(missing_input_warnings(&m, &lf.fmu.md));
            warnings.extend(input_range_warnings(&m, &lf.fmu.md));
            let units: HashMap<String, String> = lf
                .fmu
                .md
                .variables
                .iter()
                .filter_map(|v| Some((v.name.clone(), v.unit.clone()?)))
                .collect();
            let md = lf.fmu.md.clone();
            let param = |n: &str| -> Option<f64> {
                if let Some((_, t)) = model_sets.iter().find(|(k, _)| k == n) {
                    return t.parse().ok();
                }
                md.var(n)?.start.as_ref()?.parse().ok()
            };
            let rl = o.road_load.or_else(|| road_load_from(&param));
            let (slips, coarse) = checks_before_run(&m, &units, o.ignore_unit_slips)?;
            time_slips = slips;
            warnings.extend(coarse);
            let sim = simulate_fmu(&mut lf.fmu, &m, &model_sets, o.step, o.progress)?;
            input_slips = input_unit_slips(&mut lf.fmu, &m, &model_sets, o.step, &sim);
            (m, sim, units, rl, md.model_name.clone(), "fmu")
        }
        ModelSource::System(path) => {
            let (decl, mds) = system_descriptions(path)?;
            let classify = system_classifier(&decl, &mds);
            let m = read_record(&o.measurements, &classify, o.time_shift_s)?;
            clock_signals = time_only_signals(&mds);
            warnings.extend(m.warnings.iter().cloned());
            let skipped: Vec<&str> = m.inputs().map(|c| c.name.as_str()).collect();
            if !skipped.is_empty() {
                warnings.push(format!(
                    "inputs of a system are not replayed (the system's own connections drive it); \
                     skipped: {}",
                    skipped.join(", ")
                ));
            }
            for c in super::lone::replayable_components(&decl, &o.measurements) {
                warnings.push(format!(
                    "{} logs every input the system connects into {c}: --replay {c} compares or \
                     diagnoses {c} alone with them replayed, where the controllers' own decisions \
                     (a shift or an engine start a step off) cannot blur the result; but what a \
                     controller's loop held (the bus's engine speed) is then held by nothing, and \
                     a small mismatch can move it onto another branch",
                    o.measurements.display()
                ));
            }
            let mut units = HashMap::new();
            for (fname, md) in &mds {
                for v in &md.variables {
                    if let Some(u) = &v.unit {
                        units.insert(format!("{fname}.{}", v.name), u.clone());
                    }
                }
            }
            // Parameters as the run will see them: start, system set, component set, --set.
            let mut record: Vec<String> = m.compared().map(|c| c.name.clone()).collect();
            // Component i's parameter as the run will see it: --set, the component's own set,
            // the system's, the start value.
            let param_of = |i: usize, n: &str| -> Option<f64> {
                let (fname, md) = &mds[i];
                let comp = &decl.components[i];
                let full = format!("{fname}.{n}");
                if let Some((_, t)) = model_sets.iter().find(|(k, _)| *k == full) {
                    return t.parse().ok();
                }
                if let Some(p) = comp.parameters.iter().rev().find(|p| p.name == n) {
                    return value_f64(&p.value);
                }
                if let Some(p) = decl.parameters.iter().rev().find(|p| p.name == full) {
                    return value_f64(&p.value);
                }
                md.var(n)?.start.as_ref()?.parse().ok()
            };
            let mut rl = o.road_load;
            for (i, (fname, md)) in mds.iter().enumerate() {
                for a in ANNOTATION_VARIABLES {
                    let n = format!("{fname}.{a}");
                    if md.var(a).is_some_and(|v| v.ty != VarType::String) && !record.contains(&n) {
                        record.push(n);
                    }
                }
                if rl.is_none() {
                    rl = road_load_from(&|n: &str| param_of(i, n));
                }
            }
            let name = decl.name.clone();
            let (slips, coarse) = checks_before_run(&m, &units, o.ignore_unit_slips)?;
            time_slips = slips;
            warnings.extend(coarse);
            if o.step.is_none() {
                warnings.extend(uneven_time_base_warning(&m.time));
                // The same look-up as the road load's, so a sample time set in the SSV counts.
                let rate = (0..mds.len())
                    .filter_map(|i| param_of(i, "sample_time"))
                    .fold(f64::INFINITY, f64::min);
                warnings.extend(slow_loop_warning(record_step(&m.time), rate));
            }
            let mut run_opts = system_options(&m, &model_sets, record, o.step, o.jacobi);
            run_opts.progress = o.progress;
            master = Some(Master {
                algorithm: run_opts.algorithm,
                step_s: run_opts.step_size,
            });
            let mut sys = System::load(path, &run_opts)?;
            let sim = run_system(&mut sys, &run_opts)?;
            (m, sim, units, rl, name, "system")
        }
    };
    super::sensor::apply(&mut sim, &sensor_maps)?;
    for s in &sensor_maps {
        warnings.push(format!(
            "the simulated {} is compared as its sensor would log it: {} x {:+} (--set {}, {})",
            s.signal,
            s.gain,
            s.offset,
            super::sensor::gain_name(&s.signal),
            super::sensor::offset_name(&s.signal)
        ));
    }
    let t = m.time.clone();
    let mut signals = Vec::new();
    let mut traces = Vec::new();
    let mut totals = Vec::new();
    let ann_cols: Vec<(String, Vec<f64>)> = sim.columns.clone();
    let tr = Traces {
        time: &sim.time,
        columns: &ann_cols,
    };
    for c in m.compared() {
        let Some(s) = sim.at_times(&c.name, &t) else {
            warnings.push(format!(
                "'{}' was not recorded by the simulation; not compared",
                c.name
            ));
            continue;
        };
        let metrics = signal_metrics(&t, &c.values, &s);
        let r: Vec<f64> = s.iter().zip(&c.values).map(|(a, b)| a - b).collect();
        let mut det = detect(&t, &r, metrics.measured_range, &o.windows);
        for w in det.windows.iter_mut() {
            annotate(w, &tr, o.windows.lead_s);
        }
        let j = if is_speed(&c.name) {
            match &road_load {
                Some(rl) => j2951(&t, &c.values, &s, rl),
                None => {
                    warnings.push(format!(
                        "{}: no road-load coefficients (the model has no mass, rolling \
                         (rolling_f0 or rolling_coefficient_scale) and drag parameters); J2951 \
                         figures skipped",
                        c.name
                    ));
                    None
                }
            }
        } else {
            None
        };
        if is_total(&c.name) {
            let idx: Vec<usize> = (0..t.len())
                .filter(|&i| c.values[i].is_finite() && s[i].is_finite())
                .collect();
            if let (Some(&a), Some(&b)) = (idx.first(), idx.last()) {
                let dm = c.values[b] - c.values[a];
                let ds = s[b] - s[a];
                totals.push(TotalError {
                    signal: c.name.clone(),
                    unit: units.get(&c.name).cloned(),
                    measured: dm,
                    simulated: ds,
                    error_percent: (dm.abs() > 1e-12).then(|| (ds - dm) / dm.abs() * 100.0),
                });
            }
        }
        signals.push(SignalResult {
            name: c.name.clone(),
            unit: units.get(&c.name).cloned(),
            metrics,
            noise_sigma: det.noise_sigma,
            threshold: det.threshold,
            windows: det.windows,
            j2951: j,
            calibration: if is_total(&c.name) {
                None
            } else {
                calibration(&c.values, &s)
            },
        });
        traces.push((c.name.clone(), c.values.clone(), s));
    }
    if signals.is_empty() {
        warnings.push(format!(
            "{}: no column names an output of the model; nothing was compared",
            m.file
        ));
    }
    // A column in km/h or rpm, or with the other sign convention, fails as a whole; say so
    // before anyone takes its error for the model's.
    let mut unit_slips = time_slips;
    unit_slips.extend(input_slips);
    unit_slips.extend(
        signals
            .iter()
            .zip(&traces)
            .filter_map(|(r, (_, meas, sim))| {
                unit_slip_hint(
                    &r.name,
                    r.unit.as_deref(),
                    r.noise_sigma,
                    r.calibration.as_ref()?,
                    Some((largest_magnitude(sim), largest_magnitude(meas))),
                )
            }),
    );
    unit_slips.extend(totals.iter().filter_map(|t| {
        let sigma = signals.iter().find(|r| r.name == t.signal)?.noise_sigma;
        total_unit_slip_hint(t, sigma)
    }));
    warnings.extend(unit_slips.iter().cloned());
    if let Some(h) = master.map(|x: Master| x.step_s) {
        warnings.extend(
            signals
                .iter()
                .filter(|r| clock_signals.contains(&r.name))
                .find_map(|r| {
                    clock_offset_warning(
                        &r.name,
                        r.metrics.lag_s?,
                        r.metrics.lag_correlation?,
                        h,
                        o.time_shift_s,
                    )
                }),
        );
    }
    let report = CompareReport {
        model: model_name,
        model_kind: kind,
        measurements: m.file.clone(),
        samples: t.len(),
        start_s: t[0],
        stop_s: *t.last().unwrap(),
        step_s: o.step,
        master,
        inputs: m
            .columns
            .iter()
            .filter(|c| c.role == Role::Input)
            .map(|c| c.name.clone())
            .collect(),
        parameters: o.sets.clone(),
        road_load,
        window_options: o.windows,
        signals,
        totals,
        warnings,
        unit_slips,
    };
    Ok(Outcome {
        report,
        time: t,
        signals: traces,
        sim,
    })
}

/// Write `DIR/compare.json`, `DIR/report.html` and `DIR/simulated.csv`.
pub fn write_outputs(out: &Outcome, dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let json = serde_json::to_string_pretty(&out.report).map_err(|e| e.to_string())?;
    let p = dir.join("compare.json");
    std::fs::write(&p, json).map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    let p = dir.join("report.html");
    std::fs::write(&p, crate::report::compare_html(out))
        .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    out.sim.write_csv(&dir.join("simulated.csv"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A speed and its acceleration (and the distance) logged against a time column in `unit`.
    fn logged(time_factor: f64, noise: f64) -> (Measurements, HashMap<String, String>) {
        let t: Vec<f64> = (0..600).map(|k| 0.1 * k as f64).collect();
        // A deterministic rough noise (no generator needed).
        let jitter = |k: usize| noise * ((k as f64 * 12.9898).sin() * 43758.5453).fract();
        let v: Vec<f64> = t.iter().map(|x| 10.0 + 5.0 * (0.3 * x).sin()).collect();
        let a: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(k, x)| 1.5 * (0.3 * x).cos() + jitter(k))
            .collect();
        let d: Vec<f64> = t
            .iter()
            .map(|x| 10.0 * x - 5.0 / 0.3 * ((0.3 * x).cos() - 1.0))
            .collect();
        let col = |name: &str, values: Vec<f64>| Column {
            name: name.into(),
            role: Role::Compared,
            values,
            si_unit: None,
        };
        let m = Measurements {
            file: "m.csv".into(),
            time: t.iter().map(|x| x * time_factor).collect(),
            columns: vec![col("speed", v), col("acceleration", a), col("distance", d)],
            warnings: vec![],
        };
        let units = [
            ("speed", "m/s"),
            ("acceleration", "m/s2"),
            ("distance", "m"),
        ]
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .into_iter()
        .collect();
        (m, units)
    }

    #[test]
    fn a_time_column_in_ms_or_minutes_is_told_by_a_speed_and_its_acceleration() {
        let (m, units) = logged(1.0, 0.1);
        assert!(time_unit_slips(&m, &units).is_empty());
        let (m, units) = logged(1000.0, 0.1);
        let w = time_unit_slips(&m, &units);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].contains("m.csv: the time column looks logged in ms"),
            "{}",
            w[0]
        );
        assert!(
            w[0].contains("1000 times the record's real length"),
            "{}",
            w[0]
        );
        let (m, units) = logged(1.0 / 60.0, 0.1);
        let w = time_unit_slips(&m, &units);
        assert!(w.len() == 1 && w[0].contains("logged in min"), "{w:?}");
        // An acceleration that is only noise tells nothing; nor does the distance alone
        // once its speed is gone.
        let (mut m, units) = logged(1000.0, 0.1);
        m.columns[1].values = (0..600).map(|k| ((k * 7919) % 13) as f64 - 6.0).collect();
        let w = time_unit_slips(&m, &units);
        assert!(w.len() == 1 && w[0].contains("'distance'"), "{w:?}");
        m.columns.remove(0);
        assert!(time_unit_slips(&m, &units).is_empty());
        // Without the pair the interval alone says it: 100 s apart is a 10 Hz log in ms.
        let w = coarse_time_base_warning(&m).expect("a coarse time base is named");
        assert!(
            w.contains("the samples are 100.0 s apart (median)") && w.contains("100.0 ms apart"),
            "{w}"
        );
        let (m, _) = logged(1.0, 0.1);
        assert_eq!(coarse_time_base_warning(&m), None);
        // Units the models use for rates.
        assert_eq!(per_second("m/s"), "m/s2");
        assert_eq!(per_second("m/s2"), "m/s3");
        assert_eq!(per_second("rad"), "rad/s");
        assert_eq!(per_second("J"), "W");
        assert_eq!(per_second("kg"), "kg/s");
    }

    fn map(gain: f64, rms_before: f64, rms_after: f64) -> Calibration {
        Calibration {
            gain,
            offset: 0.0,
            rms_before,
            rms_after,
            rms_offset_only: rms_before,
        }
    }

    #[test]
    fn a_unit_slip_or_a_flipped_sign_is_named_and_a_model_error_is_not() {
        let hint =
            |unit, gain, after| unit_slip_hint("x", Some(unit), 0.01, &map(gain, 5.0, after), None);
        assert_eq!(
            [3.6, 9.549296585513721, 2.7778e-7, -0.98, 1234.5, 0.0].map(four_digits),
            ["3.600", "9.549", "2.778e-7", "-0.9800", "1234", "0"].map(String::from)
        );
        let kmh = hint("m/s", 3.55, 0.5).expect("km/h");
        assert!(
            kmh.contains("looks logged in km/h") && kmh.contains("(m/s)"),
            "{kmh}"
        );
        assert!(hint("m/s", 2.2, 0.5).unwrap().contains("in mph"));
        assert!(hint("rad/s", 9.549, 0.1).unwrap().contains("in rpm"));
        assert!(hint("1", 100.0, 0.1).unwrap().contains("in %"));
        // A fraction in per cent: the model's trace within 1, the measured one beyond it. A
        // small slip the model computes where the vehicle had a hundred times more is not.
        let pct = |sim: f64, meas: f64| {
            unit_slip_hint(
                "x",
                Some("1"),
                0.01,
                &map(95.0, 5.0, 0.1),
                Some((sim, meas)),
            )
        };
        assert!(pct(0.8, 76.0).unwrap().contains("in %"));
        assert_eq!(pct(0.004, 0.38), None);
        assert_eq!(pct(3.0, 285.0), None);
        assert!(hint("A", -1.02, 0.2).unwrap().contains("sign flipped"));
        // Beyond the tolerance of every factor, in a unit without that factor, or a map that
        // leaves most of the error: no hint.
        assert!(hint("m/s", 2.975, 0.5).unwrap().contains("in km/h"));
        assert_eq!(hint("m/s", 2.75, 0.5), None);
        assert_eq!(hint("m/s", 1.15, 0.1), None);
        assert_eq!(hint("N.m", 3.6, 0.1), None);
        assert_eq!(hint("m/s", 3.6, 2.0), None);
        assert_eq!(hint("A", -1.0, 1.6), None);
        // A flat trace off by an offset, its gain set by the noise: an offset alone does as
        // well, so no unit is named.
        let flat = Calibration {
            rms_offset_only: 0.6,
            ..map(-1.0, 5.0, 0.5)
        };
        assert_eq!(unit_slip_hint("x", Some("V"), 0.01, &flat, None), None);
        // A voltage 20 V off whose model moves by less than the sensor's noise (sigma 0.007 V):
        // the noise sets the map's gain (here -1.0), and an offset does as well.
        let noise = [
            0.004, -0.011, 0.009, -0.002, 0.006, -0.008, 0.003, -0.005, 0.01, -0.006,
        ];
        let flat_real = calibration(
            &noise.map(|e| 300.0 + e),
            &[0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0].map(|n| 280.0 + 0.0128 * n),
        )
        .unwrap();
        assert!(
            (flat_real.gain + 1.0).abs() < 0.05 && flat_real.rms_before > 19.0,
            "{flat_real:?}"
        );
        assert_eq!(
            unit_slip_hint("x", Some("V"), 0.007, &flat_real, None),
            None
        );
        // A trace that agrees within its noise has nothing to name.
        assert_eq!(
            unit_slip_hint("x", Some("m/s"), 2.0, &map(3.6, 5.0, 0.5), None),
            None
        );
        let total = |unit: &str, measured, simulated| TotalError {
            signal: "d".into(),
            unit: Some(unit.into()),
            measured,
            simulated,
            error_percent: None,
        };
        assert!(total_unit_slip_hint(&total("m", 1.21, 1200.0), 0.1)
            .unwrap()
            .contains("in km,"));
        assert!(total_unit_slip_hint(&total("ml", 0.3, 310.0), 0.1)
            .unwrap()
            .contains("in l,"));
        assert_eq!(total_unit_slip_hint(&total("m", 1150.0, 1200.0), 0.1), None);
        assert_eq!(total_unit_slip_hint(&total("m", 1.0, 0.0), 0.1), None);
        // The fuel of an electric drive: two changes within the noise, of opposite signs.
        assert_eq!(total_unit_slip_hint(&total("ml", -0.02, 0.021), 0.01), None);
        assert!(total_unit_slip_hint(&total("J", -2e5, 2.1e5), 10.0)
            .unwrap()
            .contains("sign flipped"));
    }

    #[test]
    fn an_affine_map_is_fitted_exactly_and_a_flat_trace_gets_an_offset_only() {
        let sim = [0.0, 1.0, 2.0, 4.0, 5.0, 7.0, 8.0, 9.0, 11.0, 12.0];
        let measured: Vec<f64> = sim.iter().map(|x| 2.0 * x + 1.0).collect();
        let c = calibration(&measured, &sim).unwrap();
        assert!(
            (c.gain - 2.0).abs() < 1e-12 && (c.offset - 1.0).abs() < 1e-12,
            "{c:?}"
        );
        assert!(c.rms_after < 1e-12);
        // y - x = x + 1: mean of (x + 1)^2 over the ten samples.
        let ms: f64 = sim.iter().map(|x| (x + 1.0) * (x + 1.0)).sum::<f64>() / 10.0;
        assert!((c.rms_before - ms.sqrt()).abs() < 1e-12);
        let flat = [3.0; 12];
        let c = calibration(&[3.5; 12], &flat).unwrap();
        assert_eq!((c.gain, c.offset), (1.0, 0.5));
        assert!(calibration(&[1.0; 9], &[1.0; 9]).is_none());
    }

    #[test]
    fn a_sensor_scale_or_offset_is_named_and_noise_or_a_drifting_error_is_not() {
        let t: Vec<f64> = (0..3000).map(|i| 0.1 * i as f64).collect();
        let sim: Vec<f64> = t.iter().map(|&x| 12.0 + 9.0 * (x / 15.0).sin()).collect();
        // Uniform noise of standard deviation 0.07 / sqrt(12) = 0.0202, from a fixed LCG.
        let mut state = 12345u64;
        let noise: Vec<f64> = (0..t.len())
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.07
            })
            .collect();
        let signal = |f: &dyn Fn(usize) -> f64| -> Calibration {
            let m: Vec<f64> = (0..t.len()).map(f).collect();
            calibration(&m, &sim).unwrap()
        };
        let hint = |c: &Calibration| calibration_hint("speed", Some("m/s"), 0.0202, c);
        let c = signal(&|i| 1.03 * sim[i] + noise[i]);
        assert!(
            (c.gain - 1.03).abs() < 1e-3 && c.offset.abs() < 0.01,
            "{c:?}"
        );
        let hint_scaled = hint(&c).expect("a 3 % scale is named");
        assert!(
            hint_scaled.starts_with("speed: the measured trace is 1.03"),
            "{hint_scaled}"
        );
        let c = signal(&|i| sim[i] + 0.15 + noise[i]);
        assert!(
            (c.gain - 1.0).abs() < 1e-3 && (c.offset - 0.15).abs() < 0.005,
            "{c:?}"
        );
        let hint_biased = hint(&c).expect("a bias of 7 noise sigmas is named");
        assert!(
            hint_biased.contains("1.0000 x the model's +0.1"),
            "{hint_biased}"
        );
        assert!(hint(&signal(&|i| sim[i] + noise[i])).is_none());
        // An error that comes and goes along the record (physics the model lacks) is not an
        // affine map of the trace.
        let drifting = signal(&|i| sim[i] + 0.5 * (t[i] / 7.0).sin() + noise[i]);
        assert!(drifting.rms_before > 10.0 * 0.0202);
        assert!(hint(&drifting).is_none());
    }

    #[test]
    fn speed_and_total_names() {
        assert!(is_speed("speed") && is_speed("hev.vehicle_speed"));
        assert!(!is_speed("engine_speed") && !is_speed("hev.front_wheel_speed"));
        assert!(is_total("fuel_used") && is_total("hev.fuel_energy") && is_total("drive_work"));
        assert!(
            !is_total("speed") && !is_total("kinetic_energy") && !is_total("hev.potential_energy")
        );
    }

    #[test]
    fn a_decimal_time_base_gives_the_step_it_was_written_with() {
        // Times as a CSV holds them: decimals read back, not multiples of a float step.
        let t: Vec<f64> = (0..=2000)
            .map(|k| format!("{}", k as f64 * 0.1).parse::<f64>().unwrap())
            .collect();
        let med = median_dt(&t);
        assert_ne!(med, 0.1, "the median interval is a few ulps off ({med:e})");
        assert_eq!(record_step(&t), 0.1);
        // A time base that is not uniform keeps its median interval.
        let uneven = [0.0, 0.1, 0.25, 0.4, 0.5];
        assert_eq!(record_step(&uneven), median_dt(&uneven));
    }

    #[test]
    fn an_uneven_time_base_is_named_and_a_decimal_one_is_not() {
        let decimal: Vec<f64> = (0..=401)
            .map(|k| format!("{:.1}", k as f64 * 0.1).parse().unwrap())
            .collect();
        assert_eq!(uneven_time_base_warning(&decimal), None);
        // A logger's 2 ms jitter on a 0.1 s period.
        let jitter: Vec<f64> = (0..=400)
            .map(|k| k as f64 * 0.1 + if k % 7 == 3 { 0.002 } else { 0.0 })
            .collect();
        let w = uneven_time_base_warning(&jitter).expect("jitter is named");
        assert!(
            w.contains("--step") && w.contains("0.098") && w.contains("0.102"),
            "{w}"
        );
        // A dropped sample.
        let dropped: Vec<f64> = (0..=400)
            .filter(|&k| k != 200)
            .map(|k| k as f64 * 0.1)
            .collect();
        assert!(uneven_time_base_warning(&dropped).is_some());
    }

    #[test]
    fn sim_traces_interpolate_onto_measurement_times() {
        let s = SimTraces {
            time: vec![0.0, 1.0, 2.0],
            columns: vec![("x".into(), vec![0.0, 10.0, 20.0])],
        };
        let v = s.at_times("x", &[0.0, 0.5, 2.0, 3.0]).unwrap();
        assert_eq!(&v[..3], &[0.0, 5.0, 20.0]);
        assert!(v[3].is_nan());
        assert!(s.at_times("y", &[0.0]).is_none());
    }

    #[test]
    fn inputs_no_column_drives_are_named_and_an_undriven_record_is_called_so() {
        let xml = r#"<fmiModelDescription fmiVersion="2.0" modelName="Body" guid="g">
          <CoSimulation modelIdentifier="Body"/><ModelVariables>
            <ScalarVariable name="drive_torque" valueReference="1" causality="input">
              <Real unit="N.m" start="0"/></ScalarVariable>
            <ScalarVariable name="brake_torque" valueReference="2" causality="input">
              <Real unit="N.m" start="0"/></ScalarVariable>
            <ScalarVariable name="road_grade" valueReference="3" causality="input">
              <Real unit="rad" start="0"/></ScalarVariable>
            <ScalarVariable name="speed" valueReference="4" causality="output">
              <Real unit="m/s"/></ScalarVariable>
          </ModelVariables></fmiModelDescription>"#;
        let md = parse_model_description(xml, "m.xml").unwrap();
        let record = |names: &[&str]| Measurements {
            file: "m.csv".into(),
            time: vec![0.0, 0.1],
            columns: names
                .iter()
                .map(|n| Column {
                    name: n.to_string(),
                    role: if *n == "speed" {
                        Role::Compared
                    } else {
                        Role::Input
                    },
                    values: vec![0.0, 1.0],
                    si_unit: None,
                })
                .collect(),
            warnings: vec![],
        };
        // Every input logged, or all but the grade (a level road): nothing to say.
        let all = ["drive_torque", "brake_torque", "road_grade", "speed"];
        assert!(missing_input_warnings(&record(&all), &md).is_empty());
        assert!(missing_input_warnings(&record(&all[..2]), &md).is_empty());
        // A command missing is held at its start value, and said so.
        let w = missing_input_warnings(&record(&["drive_torque", "speed"]), &md);
        assert_eq!(
            w,
            [
                "m.csv: no column for the input brake_torque = 0 N.m; held at its start value \
              over the whole run"
            ]
        );
        // Outputs only (fmpy's result): the run is undriven, and the warning says why.
        let w = missing_input_warnings(&record(&["speed"]), &md);
        assert_eq!(w.len(), 1);
        assert!(
            w[0].contains("no column drives an input of Body (expected drive_torque, brake_torque, road_grade)"),
            "{w:?}"
        );
    }

    #[test]
    fn a_clock_offset_is_named_with_the_shift_to_pass() {
        // fmpy.ssp's record of hev5_iw at 10 ms: the cycle speed leads by 0.0097 s.
        let w = clock_offset_warning("driver.cycle_speed", -0.0097, 1.0, 0.01, 0.0).unwrap();
        assert!(
            w.contains("leads the model by 9.700e-3 s")
                && w.ends_with("--time-shift 0.01 to move the record's times"),
            "{w}"
        );
        // Late time stamps, not a whole step: the lag itself.
        let w = clock_offset_warning("driver.cycle_speed", 0.043, 0.999, 0.1, 0.0).unwrap();
        assert!(
            w.contains("lags the model") && w.contains("--time-shift -0.043 "),
            "{w}"
        );
        // Within a quarter step, or poorly correlated: nothing to say.
        assert_eq!(
            clock_offset_warning("d.cycle_speed", -0.002, 1.0, 0.01, 0.0),
            None
        );
        assert_eq!(
            clock_offset_warning("d.cycle_speed", -0.05, 0.9, 0.01, 0.0),
            None
        );
        // A shift already given: the one to pass is the sum.
        let w = clock_offset_warning("d.cycle_speed", -0.0101, 1.0, 0.01, 0.01).unwrap();
        assert!(w.contains("--time-shift 0.02 "), "{w}");
        assert_eq!(plain_seconds(0.09999999999998153), "0.1");
        assert_eq!(plain_seconds(-0.0000001), "0");
    }

    #[test]
    fn a_loop_closed_slower_than_its_controllers_is_named() {
        let w = slow_loop_warning(0.09999999999998153, 0.01).unwrap();
        assert!(
            w.contains("interval, 0.1 s") && w.contains("pass --step 0.01 (and --jacobi"),
            "{w}"
        );
        // At the controllers' rate, or with no controller declaring one: nothing to say.
        assert_eq!(slow_loop_warning(0.01, 0.01), None);
        assert_eq!(slow_loop_warning(0.1, f64::INFINITY), None);
    }

    #[test]
    fn road_load_from_either_drag_parametrisation() {
        let a = road_load_from(&|n| match n {
            "mass" => Some(1000.0),
            "rolling_f0" => Some(0.01),
            "drag_area" => Some(0.6),
            _ => None,
        })
        .unwrap();
        let b = road_load_from(&|n| match n {
            "mass" => Some(1000.0),
            "rolling_f0" => Some(0.01),
            "drag_coefficient" => Some(0.3),
            "frontal_area" => Some(2.0),
            _ => None,
        })
        .unwrap();
        assert!((a.f2_n_s2_m2 - b.f2_n_s2_m2).abs() < 1e-12);
        assert!((a.f2_n_s2_m2 - 0.36).abs() < 1e-12);
        assert!(road_load_from(&|_| None).is_none());
        // The bus: f_r = C_h (0.0041 + c v), by hand at C_h = 1.2, c = 9.17e-5 s/m.
        let bus = road_load_from(&|n| match n {
            "mass" => Some(12000.0),
            "rolling_coefficient_scale" => Some(1.2),
            "rolling_speed_coefficient" => Some(9.17e-5),
            "drag_coefficient" => Some(0.4),
            "frontal_area" => Some(9.0),
            _ => None,
        })
        .unwrap();
        let mg = 12000.0 * 9.80665;
        assert!((bus.f0_n - mg * 1.2 * 0.0041).abs() < 1e-9);
        assert!((bus.f1_n_s_m - mg * 1.2 * 9.17e-5).abs() < 1e-9);
        assert!((bus.f2_n_s2_m2 - 0.5 * 1.2 * 3.6).abs() < 1e-12);
    }
}
