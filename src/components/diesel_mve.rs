//! Mean-value diesel engine of city-bus size (8.5 L, 4 cylinders, 205 kW) with the start/stop
//! physics that matter in a power-split hybrid, and a generator of synthetic "cycle/part" engine
//! datasets for training the full-time ANN engine model.
//!
//! # Engine model
//! * **Fuel to torque.** The shipped map (`data/engines/ci_8p5l_bsfc.csv`, Detroit Diesel Series 50
//!   via ADVISOR) gives brake specific fuel consumption on a speed x brake-torque grid. Each grid
//!   point is turned into fuel per crank radian `q = m_f / w` and indicated torque
//!   `T_i = T_b + T_fr(w)`; per speed row `T_i(q)` is piecewise linear through the origin (no fuel,
//!   no indicated work), rows are blended linearly in speed and held constant outside the map's
//!   speed range. Working with fuel *per radian* is what makes the same fuel rate give more torque
//!   at low speed (more fuel per cycle), the regime an engine start visits.
//! * **Friction** (incl. pumping and the net compression loss) from Heywood's DI-diesel FMEP
//!   correlation `fmep = 75 kPa + 48 kPa N/1000rpm + 0.4 kPa (S_p / (m/s))^2`,
//!   `T_fr = fmep V_d / (4 pi)`, regularised by `tanh(w / w_s)` so it vanishes at standstill
//!   (a Coulomb jump at w = 0 is neither measurable at 10-100 Hz nor integrable with a fixed step).
//!   The map's closed-throttle column (a spark-ignition correlation, far above diesel motoring
//!   torque at high speed) is parsed but not used for friction.
//! * **Combustion onset.** No autoignition below `firing_speed_rad_s` (compression temperature too
//!   low at cranking speed): indicated torque is zero there whatever the fuel.
//! * **Combustion lag.** Indicated torque follows its steady value through a first-order lag with
//!   time constant `tau = (half a firing interval) / w + ignition delay`
//!   `= 2 pi / (n_cyl w) + tau_ign`, i.e. the mean wait for the next cylinder to fire after a fuel
//!   change (about 10 ms at 1400 rpm, 40 ms at cranking speed).
//! * **Rotor dynamics** `I_e dw/dt = T_b + T_ext`, with `T_ext` the torque applied by the power-split
//!   (MG1 through PG1's carrier) and `w >= 0` (a diesel cannot run backwards; the reaction is taken
//!   by static friction).
//! * **Cranking** is simply `T_ext > 0` with no fuel; **shut-down** is fuel cut, after which friction
//!   (and optionally a braking `T_ext`) decays the speed. The **torque overshoot** after onset is
//!   produced by the ECU's start fuel quantity in the dataset generator, above what the engine needs
//!   to idle, until the speed governor takes back the fuel.
//!
//! # Dataset generator
//! [`generate_dataset`] simulates `cycles x parts` bus drive phases like the paper's Figure 6
//! (parking/EV launch with engine off, engine start, EVT-S heavy load, EVT-E cruise, unload, engine
//! stop, regenerative braking and parking with the engine off), with seeded random durations, speeds
//! and loads, and records speed, fuel rate and brake torque with sensor noise. The engine is the
//! model above, so torque is a *dynamic* function of fuel (combustion lag) that a static
//! (speed, fuel) -> torque network can only approximate; the ECU's torque rate limits keep that lag
//! error to a few percent. During starts the engine visits fuel-free cranking below idle and rich
//! start fuelling at 40-70 rad/s, a region normal operation (idle and above, fuelled) never shows.

use crate::ann::dataset::{Sample, Segment};
use crate::ann::rng::SplitMix64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Shipped BSFC map of the 8.5 L diesel.
pub const CI_8P5L_BSFC_CSV: &str = include_str!("../../data/engines/ci_8p5l_bsfc.csv");
/// Shipped full-load curve of the 8.5 L diesel.
pub const CI_8P5L_FULL_LOAD_CSV: &str = include_str!("../../data/engines/ci_8p5l_full_load.csv");

/// Engine parameters. Defaults: Detroit Diesel Series 50 (8.5 L inline 4, bore x stroke
/// 149 x 165 mm, 205 kW at 2100 rpm), inertia from the paper's Table 1.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default)]
pub struct DieselMveParams {
    /// Swept volume (default 8.5e-3 m3).
    pub displacement_m3: f64,
    /// Number of cylinders (default 4).
    pub cylinders: u32,
    /// Stroke, for the mean piston speed in the friction correlation (default 0.165 m).
    pub stroke_m: f64,
    /// Crankshaft + flywheel inertia (default 1.35 kg m2, paper Table 1 `I_e`).
    pub inertia_kg_m2: f64,
    /// Idle speed (default 68.07 rad/s = 650 rpm, the map's lowest row).
    pub idle_speed_rad_s: f64,
    /// Rated / governed maximum speed (default 219.9 rad/s = 2100 rpm).
    pub max_speed_rad_s: f64,
    /// Minimum speed for autoignition (default 35 rad/s = 334 rpm).
    pub firing_speed_rad_s: f64,
    /// Ignition delay added to the firing-interval wait (default 1 ms).
    pub ignition_delay_s: f64,
    /// Diesel lower heating value (default 43.0e6 J/kg, as in the map's provenance).
    pub lower_heating_value_j_kg: f64,
    /// FMEP constant term (default 75e3 Pa).
    pub fmep_const_pa: f64,
    /// FMEP term per 1000 rpm (default 48e3 Pa).
    pub fmep_per_krpm_pa: f64,
    /// FMEP term per (m/s)^2 of mean piston speed (default 400 Pa).
    pub fmep_per_piston_speed_sq_pa: f64,
    /// Speed scale of the friction regularisation at standstill (default 3 rad/s).
    pub friction_smoothing_speed_rad_s: f64,
}

impl Default for DieselMveParams {
    fn default() -> Self {
        Self {
            displacement_m3: 8.5e-3,
            cylinders: 4,
            stroke_m: 0.165,
            inertia_kg_m2: 1.35,
            idle_speed_rad_s: 650.0 * PI / 30.0,
            max_speed_rad_s: 2100.0 * PI / 30.0,
            firing_speed_rad_s: 35.0,
            ignition_delay_s: 1e-3,
            lower_heating_value_j_kg: 43.0e6,
            fmep_const_pa: 75e3,
            fmep_per_krpm_pa: 48e3,
            fmep_per_piston_speed_sq_pa: 400.0,
            friction_smoothing_speed_rad_s: 3.0,
        }
    }
}

/// Dynamic state (cloned/serialised by the FMU layer).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct DieselMveState {
    /// Crankshaft speed.
    pub engine_speed_rad_s: f64,
    /// Lagged indicated (combustion) torque.
    pub indicated_torque_n_m: f64,
}

/// Full-load curve.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct FullLoadCurve {
    /// Ascending speeds.
    pub speed_rad_s: Vec<f64>,
    /// Maximum brake torque per speed.
    pub max_torque_n_m: Vec<f64>,
    /// Closed-throttle torque per speed (informational, see module docs).
    pub closed_throttle_torque_n_m: Vec<f64>,
}

/// Indicated-torque table built from the BSFC map.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct FuelTable {
    speed_rad_s: Vec<f64>,
    /// Per speed row: fuel per radian (kg/rad), ascending, starting at 0.
    q_kg_rad: Vec<Vec<f64>>,
    /// Per speed row: indicated torque at those q.
    ti_n_m: Vec<Vec<f64>>,
}

/// The engine model: parameters plus map tables (built once; stepping does not allocate).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DieselMve {
    /// Parameters.
    pub params: DieselMveParams,
    full_load: FullLoadCurve,
    table: FuelTable,
}

fn parse_csv_numbers(
    text: &str,
    what: &str,
    ncols: usize,
    header: &[&str],
) -> Result<Vec<Vec<f64>>, String> {
    let mut rows = Vec::new();
    let mut seen_header = false;
    for (n, line) in text.lines().enumerate() {
        let line_no = n + 1;
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(|s| s.trim()).collect();
        if !seen_header {
            if fields != header {
                return Err(format!(
                    "{what} line {line_no}: header must be `{}`, got `{}`",
                    header.join(","),
                    line.trim()
                ));
            }
            seen_header = true;
            continue;
        }
        if fields.len() != ncols {
            return Err(format!(
                "{what} line {line_no}: {} fields, expected {ncols}",
                fields.len()
            ));
        }
        let mut row = Vec::with_capacity(ncols);
        for (c, f) in fields.iter().enumerate() {
            match f.parse::<f64>() {
                Ok(v) if v.is_finite() => row.push(v),
                _ => {
                    return Err(format!(
                        "{what} line {line_no}, column {} (`{}`): `{f}` is not a finite number",
                        c + 1,
                        header[c]
                    ))
                }
            }
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(format!("{what}: no data rows"));
    }
    Ok(rows)
}

/// Parses a full-load CSV (`speed_rad_s,max_torque_nm,closed_throttle_torque_nm`).
pub fn parse_full_load_csv(text: &str) -> Result<FullLoadCurve, String> {
    let rows = parse_csv_numbers(
        text,
        "full-load CSV",
        3,
        &["speed_rad_s", "max_torque_nm", "closed_throttle_torque_nm"],
    )?;
    for (k, w) in rows.windows(2).enumerate() {
        if w[1][0] <= w[0][0] {
            return Err(format!(
                "full-load CSV line {}, column 1 (`speed_rad_s`): speeds must ascend",
                k + 3
            ));
        }
    }
    for (k, r) in rows.iter().enumerate() {
        if r[1] <= 0.0 {
            return Err(format!(
                "full-load CSV line {}, column 2 (`max_torque_nm`): must be > 0",
                k + 2
            ));
        }
    }
    Ok(FullLoadCurve {
        speed_rad_s: rows.iter().map(|r| r[0]).collect(),
        max_torque_n_m: rows.iter().map(|r| r[1]).collect(),
        closed_throttle_torque_n_m: rows.iter().map(|r| r[2]).collect(),
    })
}

/// A rectangular BSFC map.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct BsfcGrid {
    /// Ascending speeds.
    pub speed_rad_s: Vec<f64>,
    /// Ascending brake torques.
    pub torque_n_m: Vec<f64>,
    /// `bsfc_g_per_kwh[speed][torque]`.
    pub bsfc_g_per_kwh: Vec<Vec<f64>>,
}

/// Parses a long-format BSFC grid (`speed_rad_s,torque_nm,bsfc_g_per_kwh`). The grid must be complete and rectangular, grouped by
/// speed, both axes ascending.
pub fn parse_bsfc_csv(text: &str) -> Result<BsfcGrid, String> {
    let rows = parse_csv_numbers(
        text,
        "BSFC CSV",
        3,
        &["speed_rad_s", "torque_nm", "bsfc_g_per_kwh"],
    )?;
    let mut speeds: Vec<f64> = Vec::new();
    let mut torques: Vec<f64> = Vec::new();
    let mut bsfc: Vec<Vec<f64>> = Vec::new();
    for (k, r) in rows.iter().enumerate() {
        let line = k + 2;
        if r[1] <= 0.0 || r[2] <= 0.0 {
            return Err(format!("BSFC CSV line {line}: torque and BSFC must be > 0"));
        }
        if speeds.last() != Some(&r[0]) {
            if let Some(&last) = speeds.last() {
                if r[0] <= last {
                    return Err(format!(
                        "BSFC CSV line {line}, column 1 (`speed_rad_s`): speeds must ascend"
                    ));
                }
            }
            speeds.push(r[0]);
            bsfc.push(Vec::new());
        }
        let row = bsfc.len() - 1;
        let j = bsfc[row].len();
        if row == 0 {
            if let Some(&last) = torques.last() {
                if r[1] <= last {
                    return Err(format!(
                        "BSFC CSV line {line}, column 2 (`torque_nm`): torques must ascend"
                    ));
                }
            }
            torques.push(r[1]);
        } else if j >= torques.len() || (torques[j] - r[1]).abs() > 1e-9 {
            return Err(format!(
                "BSFC CSV line {line}, column 2 (`torque_nm`): {} does not match the torque axis of the first speed",
                r[1]
            ));
        }
        bsfc[row].push(r[2]);
    }
    for (i, row) in bsfc.iter().enumerate() {
        if row.len() != torques.len() {
            return Err(format!(
                "BSFC CSV: speed {} has {} torque points, the first speed has {}",
                speeds[i],
                row.len(),
                torques.len()
            ));
        }
    }
    if speeds.len() < 2 || torques.len() < 2 {
        return Err("BSFC CSV: need at least 2 speeds and 2 torques".into());
    }
    Ok(BsfcGrid {
        speed_rad_s: speeds,
        torque_n_m: torques,
        bsfc_g_per_kwh: bsfc,
    })
}

/// Linear interpolation in an ascending table, held constant outside.
fn interp_clamped(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[n - 1] {
        return ys[n - 1];
    }
    let mut i = 0;
    while x > xs[i + 1] {
        i += 1;
    }
    let f = (x - xs[i]) / (xs[i + 1] - xs[i]);
    ys[i] + f * (ys[i + 1] - ys[i])
}

/// Linear interpolation that extrapolates with the last segment beyond the top end.
fn interp_extrap_up(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    let mut i = 0;
    while i + 2 < n && x > xs[i + 1] {
        i += 1;
    }
    let f = (x - xs[i]) / (xs[i + 1] - xs[i]);
    ys[i] + f * (ys[i + 1] - ys[i])
}

impl DieselMve {
    /// Builds the model from map CSV texts.
    pub fn from_csv_strs(
        params: DieselMveParams,
        bsfc_csv: &str,
        full_load_csv: &str,
    ) -> Result<Self, String> {
        let p = &params;
        let checks = [
            ("displacement_m3", p.displacement_m3),
            ("stroke_m", p.stroke_m),
            ("inertia_kg_m2", p.inertia_kg_m2),
            ("idle_speed_rad_s", p.idle_speed_rad_s),
            ("firing_speed_rad_s", p.firing_speed_rad_s),
            ("lower_heating_value_j_kg", p.lower_heating_value_j_kg),
            (
                "friction_smoothing_speed_rad_s",
                p.friction_smoothing_speed_rad_s,
            ),
        ];
        for (name, v) in checks {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("diesel MVE: `{name}` must be > 0, got {v}"));
            }
        }
        if p.cylinders == 0 {
            return Err("diesel MVE: `cylinders` must be >= 1".into());
        }
        if !(p.max_speed_rad_s > p.idle_speed_rad_s && p.idle_speed_rad_s > p.firing_speed_rad_s) {
            return Err(
                "diesel MVE: need firing_speed_rad_s < idle_speed_rad_s < max_speed_rad_s".into(),
            );
        }
        let full_load = parse_full_load_csv(full_load_csv)?;
        let BsfcGrid {
            speed_rad_s: speeds,
            torque_n_m: torques,
            bsfc_g_per_kwh: bsfc,
        } = parse_bsfc_csv(bsfc_csv)?;
        let mut me = Self {
            params,
            full_load,
            table: FuelTable {
                speed_rad_s: speeds.clone(),
                q_kg_rad: Vec::new(),
                ti_n_m: Vec::new(),
            },
        };
        for (i, &w) in speeds.iter().enumerate() {
            let tfr = me.friction_torque_n_m(w);
            let mut q = vec![0.0];
            let mut ti = vec![0.0];
            for (j, &tb) in torques.iter().enumerate() {
                // bsfc g/kWh -> kg/J is bsfc / 3.6e9.
                let mdot = bsfc[i][j] * tb * w / 3.6e9;
                let qq = mdot / w;
                if qq <= *q.last().unwrap_or(&0.0) {
                    return Err(format!(
                        "BSFC map: fuel per radian does not increase with torque at speed {w} rad/s, torque {tb} N m"
                    ));
                }
                q.push(qq);
                ti.push(tb + tfr);
            }
            me.table.q_kg_rad.push(q);
            me.table.ti_n_m.push(ti);
        }
        Ok(me)
    }

    /// The 8.5 L bus diesel with default parameters and the shipped map.
    pub fn bus_default() -> Result<Self, String> {
        Self::from_csv_strs(
            DieselMveParams::default(),
            CI_8P5L_BSFC_CSV,
            CI_8P5L_FULL_LOAD_CSV,
        )
    }

    /// Friction (incl. pumping) torque, >= 0, acting against rotation.
    pub fn friction_torque_n_m(&self, engine_speed_rad_s: f64) -> f64 {
        let p = &self.params;
        let w = engine_speed_rad_s.max(0.0);
        let krpm = w * 30.0 / PI / 1000.0;
        let piston_speed = p.stroke_m * w / PI;
        let fmep = p.fmep_const_pa
            + p.fmep_per_krpm_pa * krpm
            + p.fmep_per_piston_speed_sq_pa * piston_speed * piston_speed;
        fmep * p.displacement_m3 / (4.0 * PI) * (w / p.friction_smoothing_speed_rad_s).tanh()
    }

    /// Steady-state indicated torque for a speed and fuel rate (no lag); zero below firing speed.
    pub fn steady_indicated_torque_n_m(&self, engine_speed_rad_s: f64, fuel_rate_kg_s: f64) -> f64 {
        if engine_speed_rad_s < self.params.firing_speed_rad_s || fuel_rate_kg_s <= 0.0 {
            return 0.0;
        }
        let q = fuel_rate_kg_s / engine_speed_rad_s;
        let s = &self.table.speed_rad_s;
        let row_val =
            |i: usize| interp_extrap_up(&self.table.q_kg_rad[i], &self.table.ti_n_m[i], q);
        let n = s.len();
        if engine_speed_rad_s <= s[0] {
            return row_val(0);
        }
        if engine_speed_rad_s >= s[n - 1] {
            return row_val(n - 1);
        }
        let mut i = 0;
        while engine_speed_rad_s > s[i + 1] {
            i += 1;
        }
        let f = (engine_speed_rad_s - s[i]) / (s[i + 1] - s[i]);
        (1.0 - f) * row_val(i) + f * row_val(i + 1)
    }

    /// Steady-state brake torque for a speed and fuel rate.
    pub fn steady_brake_torque_n_m(&self, engine_speed_rad_s: f64, fuel_rate_kg_s: f64) -> f64 {
        self.steady_indicated_torque_n_m(engine_speed_rad_s, fuel_rate_kg_s)
            - self.friction_torque_n_m(engine_speed_rad_s)
    }

    /// Full-load brake torque (held constant outside the curve's speed range).
    pub fn max_brake_torque_n_m(&self, engine_speed_rad_s: f64) -> f64 {
        interp_clamped(
            &self.full_load.speed_rad_s,
            &self.full_load.max_torque_n_m,
            engine_speed_rad_s,
        )
    }

    /// Peak of the full-load curve (the reference for percentage errors).
    pub fn peak_torque_n_m(&self) -> f64 {
        self.full_load
            .max_torque_n_m
            .iter()
            .cloned()
            .fold(f64::MIN, f64::max)
    }

    /// The full-load curve.
    pub fn full_load(&self) -> &FullLoadCurve {
        &self.full_load
    }

    /// ECU calibration: fuel rate giving `brake_torque_n_m` in steady state at this speed, limited to
    /// [0, full load]. Zero below firing speed. Bisection on the monotone map; no allocation.
    pub fn fuel_for_brake_torque_kg_s(
        &self,
        engine_speed_rad_s: f64,
        brake_torque_n_m: f64,
    ) -> f64 {
        let w = engine_speed_rad_s;
        if w < self.params.firing_speed_rad_s {
            return 0.0;
        }
        let target = brake_torque_n_m.min(self.max_brake_torque_n_m(w));
        if self.steady_brake_torque_n_m(w, 0.0) >= target {
            return 0.0;
        }
        let mut lo = 0.0;
        let mut hi = 1e-3 * w; // 1 g/rad is far beyond any full-load injection
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if self.steady_brake_torque_n_m(w, mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Combustion lag time constant at a speed.
    pub fn combustion_lag_s(&self, engine_speed_rad_s: f64) -> f64 {
        let w = engine_speed_rad_s.max(self.params.firing_speed_rad_s);
        2.0 * PI / (self.params.cylinders as f64 * w) + self.params.ignition_delay_s
    }

    /// Brake torque of the current state.
    pub fn brake_torque_n_m(&self, state: &DieselMveState) -> f64 {
        state.indicated_torque_n_m - self.friction_torque_n_m(state.engine_speed_rad_s)
    }

    /// Advances the state by `dt_s` with the given fuel rate and external (carrier) torque, positive
    /// in the direction of rotation (cranking). Returns the brake torque at the start of the step.
    /// Allocation-free.
    pub fn step(
        &self,
        state: &mut DieselMveState,
        fuel_rate_kg_s: f64,
        external_torque_n_m: f64,
        dt_s: f64,
    ) -> f64 {
        let w = state.engine_speed_rad_s;
        let tb = self.brake_torque_n_m(state);
        let ti_ss = self.steady_indicated_torque_n_m(w, fuel_rate_kg_s.max(0.0));
        let a = 1.0 - (-dt_s / self.combustion_lag_s(w)).exp();
        state.indicated_torque_n_m += a * (ti_ss - state.indicated_torque_n_m);
        let w_new = w + dt_s * (tb + external_torque_n_m) / self.params.inertia_kg_m2;
        state.engine_speed_rad_s = w_new.max(0.0);
        tb
    }
}

/// Sensor noise of the generated data (Gaussian, standard deviations).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default)]
pub struct NoiseSpec {
    /// Absolute torque noise (default 2 N m).
    pub torque_n_m: f64,
    /// Relative torque noise (default 0.2 %).
    pub torque_rel: f64,
    /// Speed noise while turning (default 0.15 rad/s; a stopped crank reads exactly 0).
    pub speed_rad_s: f64,
    /// Relative fuel-rate noise (default 0.5 %; no injection reads exactly 0).
    pub fuel_rel: f64,
}

impl Default for NoiseSpec {
    fn default() -> Self {
        Self {
            torque_n_m: 2.0,
            torque_rel: 0.002,
            speed_rad_s: 0.15,
            fuel_rel: 0.005,
        }
    }
}

/// What to generate.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default)]
pub struct DatasetSpec {
    /// Number of cycles (default 6, as the paper's Table 2).
    pub cycles: u32,
    /// Parts per cycle (default 10).
    pub parts_per_cycle: u32,
    /// Output sample rate (default 50 Hz; 10-100 Hz allowed).
    pub sample_rate_hz: f64,
    /// Integration step of the simulation (default 1 ms).
    pub internal_step_s: f64,
    /// Master seed; every (cycle, part) derives its own stream from it.
    pub seed: u64,
    /// Sensor noise.
    pub noise: NoiseSpec,
}

impl Default for DatasetSpec {
    fn default() -> Self {
        Self {
            cycles: 6,
            parts_per_cycle: 10,
            sample_rate_hz: 50.0,
            internal_step_s: 1e-3,
            seed: 2024,
            noise: NoiseSpec::default(),
        }
    }
}

#[derive(Clone, Copy, Debug)]
enum PhaseEnd {
    After(f64),
    SpeedAbove(f64),
    SpeedBelow(f64),
}

#[derive(Clone, Copy, Debug)]
enum Mg1 {
    /// MG1 tracks the speed reference (PI + feed-forward of the engine torque request).
    SpeedControl,
    /// MG1 applies a fixed carrier torque while the engine is above 10 rad/s (braking at stop).
    Torque(f64),
}

#[derive(Clone, Copy, Debug)]
struct Phase {
    end: PhaseEnd,
    segment: Segment,
    /// Brake-torque request target and rate limit.
    torque_n_m: f64,
    torque_rate: f64,
    /// Speed reference target and rate limit.
    speed_rad_s: f64,
    speed_rate: f64,
    /// Fuel enabled (ECU); when false the fuel command ramps to zero at `cut_rate` (1/s).
    fuel: bool,
    cut_rate: f64,
    mg1: Mg1,
}

/// Per-cycle "driver" variation applied to all parts of a cycle. It skews how often high loads,
/// speeds and rates occur (exponents on the uniform draws) but keeps the physical envelope the same
/// for every cycle, as one engine in one bus would.
struct CycleStyle {
    load: f64,
    rate: f64,
}

/// Draw in [lo, hi) with density skewed by `gamma` (< 1 favours hi, > 1 favours lo).
fn skewed(r: &mut SplitMix64, lo: f64, hi: f64, gamma: f64) -> f64 {
    lo + (hi - lo) * r.uniform().powf(gamma)
}

fn part_schedule(e: &DieselMve, r: &mut SplitMix64, style: &CycleStyle) -> Vec<Phase> {
    let idle = e.params.idle_speed_rad_s;
    let mut v = Vec::new();
    let base = Phase {
        end: PhaseEnd::After(1.0),
        segment: Segment::Off,
        torque_n_m: 0.0,
        torque_rate: 1e9,
        speed_rad_s: 0.0,
        speed_rate: 1e9,
        fuel: false,
        cut_rate: 1e9,
        mg1: Mg1::Torque(0.0),
    };
    // Parking and EV launch: engine off.
    v.push(Phase {
        end: PhaseEnd::After(r.range(3.0, 7.0)),
        ..base
    });
    // Cranking by MG1 to the ECU's injection-enable speed (a calibration: 8 rad/s above the
    // firing limit), no fuel.
    let inj = e.params.firing_speed_rad_s + 8.0;
    v.push(Phase {
        end: PhaseEnd::SpeedAbove(inj),
        segment: Segment::Start,
        speed_rad_s: inj + 8.0,
        speed_rate: r.range(150.0, 250.0),
        mg1: Mg1::SpeedControl,
        ..base
    });
    // Combustion onset: the calibrated start fuel ramps in while MG1 holds the engine below idle,
    // then the torque overshoot decays as the governor takes fuel back and the speed reaches idle.
    // The start quantity is an ECU calibration, so it varies little from start to start.
    let peak = 320.0 * r.range(0.93, 1.07);
    let ramp = r.range(0.4, 0.55);
    let start = Phase {
        end: PhaseEnd::After(ramp + r.range(0.15, 0.3)),
        segment: Segment::Start,
        torque_n_m: peak,
        torque_rate: (peak + 80.0) / ramp,
        speed_rad_s: idle * r.range(0.95, 1.0),
        speed_rate: r.range(18.0, 28.0),
        fuel: true,
        mg1: Mg1::SpeedControl,
        ..base
    };
    v.push(start);
    v.push(Phase {
        end: PhaseEnd::After(r.range(0.5, 0.8)),
        torque_n_m: r.range(60.0, 120.0),
        torque_rate: r.range(500.0, 800.0),
        speed_rad_s: idle * r.range(1.0, 1.08),
        speed_rate: r.range(30.0, 50.0),
        ..start
    });
    // EVT-S: the bus accelerates, so the engine speed sweeps up through its band while the load
    // alternates between very high and medium with large torque changing rates.
    let n_s = 8 + r.below(5);
    let (w_lo, w_hi) = (r.range(95.0, 110.0), r.range(195.0, 208.0));
    for k in 0..n_s {
        let ws = w_lo + (w_hi - w_lo) * (k as f64 + r.range(0.7, 1.0)) / n_s as f64;
        let frac = if k % 2 == 0 {
            skewed(r, 0.8, 0.98, style.load)
        } else {
            skewed(r, 0.45, 0.7, style.load)
        };
        v.push(Phase {
            end: PhaseEnd::After(r.range(0.7, 1.3)),
            segment: Segment::Normal,
            torque_n_m: frac * e.max_brake_torque_n_m(ws),
            torque_rate: skewed(r, 500.0, 1200.0, style.rate),
            speed_rad_s: ws,
            speed_rate: 150.0,
            fuel: true,
            mg1: Mg1::SpeedControl,
            ..base
        });
    }
    // EVT-E: economic cruise; the supervisor walks the speed down the economic band at low and
    // moderate load.
    let n_e = 6 + r.below(4);
    let (w_hi, w_lo) = (r.range(145.0, 160.0), r.range(75.0, 85.0));
    for k in 0..n_e {
        let we = w_hi - (w_hi - w_lo) * (k as f64 + r.range(0.7, 1.0)) / n_e as f64;
        let frac = if k % 2 == 0 {
            skewed(r, 0.3, 0.5, style.load)
        } else {
            skewed(r, 0.08, 0.25, style.load)
        };
        v.push(Phase {
            end: PhaseEnd::After(r.range(1.5, 3.0)),
            segment: Segment::Normal,
            torque_n_m: frac * e.max_brake_torque_n_m(we),
            torque_rate: skewed(r, 300.0, 1000.0, style.rate),
            speed_rad_s: we,
            speed_rate: r.range(40.0, 80.0),
            fuel: true,
            mg1: Mg1::SpeedControl,
            ..base
        });
    }
    // Unload before the stop: torque to zero, speed to idle (still fuelled, normal operation).
    v.push(Phase {
        end: PhaseEnd::After(r.range(0.9, 1.6)),
        segment: Segment::Normal,
        torque_n_m: 0.0,
        torque_rate: r.range(500.0, 1000.0),
        speed_rad_s: idle * r.range(1.0, 1.1),
        speed_rate: r.range(80.0, 140.0),
        fuel: true,
        mg1: Mg1::SpeedControl,
        ..base
    });
    // Stop: fuel cut (short ramp), MG1 free or braking, friction decays the speed.
    let brake = if r.uniform() < 0.5 {
        0.0
    } else {
        -r.range(50.0, 250.0)
    };
    v.push(Phase {
        end: PhaseEnd::SpeedBelow(0.05),
        segment: Segment::Stop,
        fuel: false,
        cut_rate: 1.0 / r.range(0.08, 0.2),
        mg1: Mg1::Torque(brake),
        ..base
    });
    // Regenerative braking and parking: engine off.
    v.push(Phase {
        end: PhaseEnd::After(r.range(5.0, 9.0)),
        ..base
    });
    v
}

fn rate_limit(x: f64, target: f64, rate: f64, dt: f64) -> f64 {
    let d = (target - x).clamp(-rate * dt, rate * dt);
    x + d
}

/// Simulates one part. Deterministic in (spec.seed, cycle, part).
pub fn generate_part(
    engine: &DieselMve,
    spec: &DatasetSpec,
    cycle: u32,
    part: u32,
) -> Result<Vec<Sample>, String> {
    check_spec(spec)?;
    let mut style_rng =
        SplitMix64::new(spec.seed ^ (u64::from(cycle)).wrapping_mul(0xD1B5_4A32_D192_ED03));
    let style = CycleStyle {
        load: style_rng.range(0.7, 1.4),
        rate: style_rng.range(0.7, 1.4),
    };
    let mut r = SplitMix64::new(
        spec.seed ^ (u64::from(cycle) << 32 | u64::from(part)).wrapping_mul(0x9E37_79B9_7F4A_7C15),
    );
    let schedule = part_schedule(engine, &mut r, &style);
    let dt = spec.internal_step_s;
    let steps_per_sample = (1.0 / (spec.sample_rate_hz * dt)).round().max(1.0) as usize;
    let (kp, ki, mg1_max) = (60.0, 600.0, 1500.0);
    let mut st = DieselMveState::default();
    let mut t = 0.0;
    let mut k = 0usize;
    let (mut treq, mut wref, mut integ, mut fuel_scale) = (0.0, 0.0, 0.0, 0.0f64);
    let ecu_steps = (0.01 / dt).round().max(1.0) as usize;
    let mut fuel_cmd = 0.0;
    let mut out = Vec::new();
    let mut fuelled = false;
    for ph in &schedule {
        let t0 = t;
        if ph.fuel && !fuelled {
            // First injection: the request starts from the unfuelled (friction) torque so the ECU
            // ramps the fuel in from zero rather than stepping to the friction-compensating amount.
            treq = engine.steady_brake_torque_n_m(st.engine_speed_rad_s, 0.0);
        }
        fuelled = ph.fuel;
        loop {
            let w = st.engine_speed_rad_s;
            let done = match ph.end {
                PhaseEnd::After(d) => t - t0 >= d,
                PhaseEnd::SpeedAbove(x) => w >= x || t - t0 > 5.0,
                PhaseEnd::SpeedBelow(x) => w <= x || t - t0 > 10.0,
            };
            if done {
                if let PhaseEnd::SpeedBelow(_) = ph.end {
                    // Static friction holds the crank once it has (nearly) stopped.
                    st.engine_speed_rad_s = 0.0;
                    st.indicated_torque_n_m = 0.0;
                }
                break;
            }
            let wref_prev = wref;
            treq = rate_limit(treq, ph.torque_n_m, ph.torque_rate, dt);
            wref = rate_limit(wref, ph.speed_rad_s, ph.speed_rate, dt);
            fuel_scale = if ph.fuel {
                1.0
            } else {
                (fuel_scale - ph.cut_rate * dt).max(0.0)
            };
            // The ECU recomputes its fuel command at its 10 ms task rate.
            if k.is_multiple_of(ecu_steps) {
                fuel_cmd = engine.fuel_for_brake_torque_kg_s(w, treq);
            }
            let fuel = if ph.fuel || fuel_scale > 0.0 {
                fuel_cmd * fuel_scale
            } else {
                0.0
            };
            let text = match ph.mg1 {
                Mg1::SpeedControl => {
                    let e = wref - w;
                    let ff =
                        -treq * fuel_scale + engine.params.inertia_kg_m2 * (wref - wref_prev) / dt;
                    let u = ff + kp * e + ki * integ;
                    if u.abs() < mg1_max {
                        integ += e * dt;
                    }
                    u.clamp(-mg1_max, mg1_max)
                }
                Mg1::Torque(tq) => {
                    integ = 0.0;
                    if w > 10.0 {
                        tq
                    } else {
                        0.0
                    }
                }
            };
            if k.is_multiple_of(steps_per_sample) {
                let tb = engine.brake_torque_n_m(&st);
                let n = &spec.noise;
                let wm = if w > 0.5 {
                    (w + n.speed_rad_s * r.normal()).max(0.0)
                } else {
                    0.0
                };
                let fm = if fuel > 0.0 {
                    (fuel * (1.0 + n.fuel_rel * r.normal())).max(0.0)
                } else {
                    0.0
                };
                let tm = tb + (n.torque_n_m + n.torque_rel * tb.abs()) * r.normal();
                out.push(Sample {
                    cycle,
                    part,
                    // From the step count, so the column has no accumulated rounding.
                    time_s: k as f64 * dt,
                    engine_speed_rad_s: wm,
                    fuel_rate_kg_s: fm,
                    engine_torque_n_m: tm,
                    segment: ph.segment,
                });
            }
            engine.step(&mut st, fuel, text, dt);
            t += dt;
            k += 1;
        }
    }
    Ok(out)
}

fn check_spec(spec: &DatasetSpec) -> Result<(), String> {
    if !(10.0..=100.0).contains(&spec.sample_rate_hz) {
        return Err(format!(
            "dataset: `sample_rate_hz` must be within 10-100 Hz, got {}",
            spec.sample_rate_hz
        ));
    }
    if !(spec.internal_step_s > 0.0 && spec.internal_step_s <= 2e-3) {
        return Err(format!(
            "dataset: `internal_step_s` must be in (0, 2 ms], got {}",
            spec.internal_step_s
        ));
    }
    if spec.cycles == 0 || spec.parts_per_cycle == 0 {
        return Err("dataset: `cycles` and `parts_per_cycle` must be >= 1".into());
    }
    Ok(())
}

/// Simulates all cycles and parts (cycle-major, part-minor, time ascending).
pub fn generate_dataset(engine: &DieselMve, spec: &DatasetSpec) -> Result<Vec<Sample>, String> {
    check_spec(spec)?;
    let mut all = Vec::new();
    for c in 1..=spec.cycles {
        for p in 1..=spec.parts_per_cycle {
            all.extend(generate_part(engine, spec, c, p)?);
        }
    }
    Ok(all)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eng() -> DieselMve {
        DieselMve::bus_default().unwrap()
    }

    #[test]
    fn steady_map_reproduces_the_bsfc_grid() {
        let e = eng();
        // Grid point (125.66 rad/s, 738.132 N m, 197 g/kWh): the fuel that map point burns must
        // give back its brake torque.
        let (w, tb, bsfc) = (125.6637, 738.132, 197.0);
        let mdot = bsfc * tb * w / 3.6e9;
        assert!((e.steady_brake_torque_n_m(w, mdot) - tb).abs() < 1e-6);
        // Brake efficiency there: 3.6e6 / (bsfc * LHV[kJ/g]) = 42.5 %.
        let eta = tb * w / (mdot * 43.0e6);
        assert!((eta - 3.6e6 / (197.0 * 43.0e3)).abs() < 1e-9);
        // ECU inverse is consistent with the forward map.
        let f = e.fuel_for_brake_torque_kg_s(150.0, 500.0);
        assert!((e.steady_brake_torque_n_m(150.0, f) - 500.0).abs() < 1e-6);
        // Same fuel rate at half the speed is twice the fuel per cycle: more torque.
        let f = 0.004;
        assert!(
            e.steady_indicated_torque_n_m(45.0, f) > 1.4 * e.steady_indicated_torque_n_m(68.07, f)
        );
        assert_eq!(
            e.steady_indicated_torque_n_m(30.0, f),
            0.0,
            "no combustion below firing speed"
        );
        assert!((e.peak_torque_n_m() - 1204.62).abs() < 1e-9);
    }

    #[test]
    fn friction_follows_heywood_fmep() {
        let e = eng();
        // 1200 rpm: N/1000 = 1.2, S_p = 2 * 0.165 * 20 = 6.6 m/s,
        // fmep = 75 + 57.6 + 0.4 * 43.56 = 150.02 kPa -> T = fmep * 8.5e-3 / (4 pi).
        let w = 1200.0 * PI / 30.0;
        let expect = 150.024e3 * 8.5e-3 / (4.0 * PI);
        assert!((e.friction_torque_n_m(w) - expect).abs() < 1e-3 * expect);
        assert_eq!(e.friction_torque_n_m(0.0), 0.0);
    }

    #[test]
    fn cranking_onset_lag_and_coast_down() {
        let e = eng();
        let dt = 1e-3;
        let mut s = DieselMveState::default();
        // Cranking with 400 N m and fuel offered: no combustion below firing speed.
        while s.engine_speed_rad_s < 30.0 {
            e.step(&mut s, 0.005, 400.0, dt);
            assert_eq!(s.indicated_torque_n_m, 0.0);
        }
        assert!(
            e.brake_torque_n_m(&s) < -40.0,
            "a cranked engine absorbs friction torque"
        );
        // Hold at 100 rad/s and step the fuel: torque rises with the combustion lag.
        s.engine_speed_rad_s = 100.0;
        let fuel = e.fuel_for_brake_torque_kg_s(100.0, 600.0);
        let tau = e.combustion_lag_s(100.0);
        let mut t = 0.0;
        while t < tau - 1e-9 {
            s.engine_speed_rad_s = 100.0;
            e.step(&mut s, fuel, 0.0, dt);
            t += dt;
        }
        let ti_ss = e.steady_indicated_torque_n_m(100.0, fuel);
        let frac = s.indicated_torque_n_m / ti_ss;
        assert!(
            (frac - (1.0 - (-1.0f64).exp())).abs() < 0.03,
            "one time constant -> 63 %, got {frac}"
        );
        // Fuel cut at idle: speed decays to rest by friction alone within a few seconds.
        s = DieselMveState {
            engine_speed_rad_s: e.params.idle_speed_rad_s,
            indicated_torque_n_m: 0.0,
        };
        let mut t = 0.0;
        while s.engine_speed_rad_s > 0.1 && t < 10.0 {
            e.step(&mut s, 0.0, 0.0, dt);
            t += dt;
        }
        // Initial deceleration ~ T_fr(idle)/I_e = 75/1.35 = 55 rad/s^2 -> a bit over 1 s.
        assert!(t > 0.8 && t < 4.0, "coast-down took {t} s");
    }

    #[test]
    fn csv_errors_name_line_and_column() {
        let p = DieselMveParams::default();
        let bad = CI_8P5L_BSFC_CSV.replacen("231.0", "x", 1);
        let e = DieselMve::from_csv_strs(p.clone(), &bad, CI_8P5L_FULL_LOAD_CSV).unwrap_err();
        assert!(e.contains("line 3") && e.contains("column 3"), "{e}");
        let e = parse_full_load_csv("speed_rad_s,max_torque_nm\n").unwrap_err();
        assert!(e.contains("line 1"), "{e}");
        let missing: String = CI_8P5L_BSFC_CSV
            .lines()
            .take(30)
            .collect::<Vec<_>>()
            .join("\n");
        assert!(parse_bsfc_csv(&missing).is_err());
    }

    #[test]
    fn generated_part_has_the_bus_phases_and_is_seeded() {
        let e = eng();
        let spec = DatasetSpec::default();
        let a = generate_part(&e, &spec, 1, 1).unwrap();
        let b = generate_part(&e, &spec, 1, 1).unwrap();
        assert_eq!(a, b);
        let c = generate_part(&e, &spec, 1, 2).unwrap();
        assert_ne!(a.len(), c.len());
        let seq: Vec<Segment> = a.iter().fold(Vec::new(), |mut v, s| {
            if v.last() != Some(&s.segment) {
                v.push(s.segment);
            }
            v
        });
        assert_eq!(
            seq,
            [
                Segment::Off,
                Segment::Start,
                Segment::Normal,
                Segment::Stop,
                Segment::Off
            ]
        );
        let dt = a[1].time_s - a[0].time_s;
        assert!((dt - 0.02).abs() < 1e-9);
        let start: Vec<&Sample> = a.iter().filter(|s| s.segment == Segment::Start).collect();
        // Cranking: fuel-free samples with negative torque.
        assert!(start.iter().any(|s| s.fuel_rate_kg_s == 0.0
            && s.engine_speed_rad_s > 10.0
            && s.engine_torque_n_m < -30.0));
        // Start fuelling below idle.
        assert!(start
            .iter()
            .any(|s| s.engine_speed_rad_s < 60.0 && s.engine_torque_n_m > 150.0));
        // Torque overshoot after onset: the start peak is well above the torque the start window
        // settles to.
        let peak = start
            .iter()
            .map(|s| s.engine_torque_n_m)
            .fold(f64::MIN, f64::max);
        let settled = start.last().unwrap().engine_torque_n_m;
        assert!(peak > settled + 100.0, "peak {peak} settled {settled}");
        // Stop window: fuel cut, negative (friction) torque while the engine runs down.
        let stop: Vec<&Sample> = a.iter().filter(|s| s.segment == Segment::Stop).collect();
        assert!(stop
            .iter()
            .filter(|s| s.engine_speed_rad_s > 5.0)
            .all(|s| s.engine_torque_n_m < 30.0));
        assert!(stop
            .iter()
            .any(|s| s.fuel_rate_kg_s == 0.0 && s.engine_torque_n_m < -30.0));
        // Heavy load in normal operation.
        let tmax = a
            .iter()
            .map(|s| s.engine_torque_n_m)
            .fold(f64::MIN, f64::max);
        assert!(tmax > 0.6 * 1204.0, "{tmax}");
        // Normal operation never runs below idle.
        let wmin = a
            .iter()
            .filter(|s| s.segment == Segment::Normal)
            .map(|s| s.engine_speed_rad_s)
            .fold(f64::MAX, f64::min);
        assert!(wmin > 0.9 * e.params.idle_speed_rad_s, "{wmin}");
        assert!(a
            .iter()
            .filter(|s| s.segment == Segment::Off)
            .all(|s| s.engine_speed_rad_s == 0.0 && s.fuel_rate_kg_s == 0.0));
        assert!(generate_part(
            &e,
            &DatasetSpec {
                sample_rate_hz: 1000.0,
                ..spec
            },
            1,
            1
        )
        .is_err());
    }
}
