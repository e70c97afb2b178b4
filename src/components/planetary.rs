//! Dual-planetary power-split of the 12 t hybrid bus (paper eqs. 1-19).
//!
//! Topology: PG1 is the power-split device with the engine on the carrier, MG1 on the sun and the
//! output on the ring; PG2 is MG2's reducer (ring fixed to the housing, MG2 on the sun, carrier
//! rigidly tied to PG1's ring), so `w_m = (1 + k2) w_r`; the ring drives the wheels through the final
//! drive `i0`, `v = w_r R_t / i0`.
//!
//! # State and constraint
//! The system has two degrees of freedom, engine (carrier) speed `w_e` and ring speed `w_r`. MG1's
//! speed is never integrated: it is derived from eq. (6), `w_g = (1 + k1) w_e - k1 w_r`, so the
//! kinematic constraint holds to rounding by construction.
//!
//! # Sign convention
//! All three source torques are *motor* torques: positive `T_e`, `T_g`, `T_m` accelerate their
//! shaft in the positive rotation direction; the mechanical power a source delivers is `T w`. For
//! MG1 this is the opposite of the sign printed in eq. (3) (`I'_g dw_g/dt = F1 S1 - T_g`) and the
//! same as eq. (17) (`U1 = -dT_g/dt / (k1 I'_g)`): with the sun equation written
//! `I'_g dw_g/dt = F1 S1 + T_g`, eliminating the gear force from eqs. (2), (3), (6), (13) gives
//! exactly eq. (16) with the ERRATA correction and a *negative* MG1 term. MG1 generating while the
//! engine drives (the usual EVT case, `w_g > 0`) therefore has `T_g < 0`.
//!
//! # 2 x 2 equations of motion
//! With the sun-level gear torque `X = F1 S1` (`F1 R1 = k1 X`):
//! ```text
//! [ I'_e + (1+k1)^2 I'_g     -k1 (1+k1) I'_g      ] [dw_e/dt]   [ T_e + (1+k1) T_g            ]
//! [ -k1 (1+k1) I'_g          I'_o / i0 + k1^2 I'_g ] [dw_r/dt] = [ (1+k2) T_m - k1 T_g - T_f/i0 ]
//! ```
//! (the second row is eq. (13) divided by `i0`), a symmetric positive-definite mass matrix whose
//! quadratic form is the kinetic energy `1/2 (I'_e w_e^2 + I'_g w_g^2 + I'_o/i0 w_r^2)`, and
//! `I'_o = R_t^2 m / i0 + n_t I_t / i0 + I_r1 i0 + (I_m + I_s2)(1+k2)^2 i0 + I_c2 i0`.
//!
//! # EV mode
//! In EV mode the bus's engine is stopped and MG2 drives alone while MG1 idles (`T_g = 0`). Nothing
//! in the gear set then pins the carrier: the reaction of MG1's rotor inertia on the sun tries to
//! drag the carrier. What keeps `w_e = 0` is the dead engine's static friction (breakaway plus
//! compression of the cylinder near TDC), modelled as a carrier hold: while `w_e = 0` and the
//! torque needed to hold the carrier stays within `carrier_hold_capacity_n_m`, the carrier is
//! locked and the system reduces to one DOF (`w_r`), otherwise it slips and the 2-DOF equations
//! apply. In the plain EV launch (`T_g = 0`) the needed hold torque is *negative*: the gear set drags
//! the carrier forwards with `k1 (1+k1) I'_g dw_r/dt` (about 57 N m at 1.9 m/s2), so a one-way
//! clutch, which only resists reverse rotation, would not help there; it matters when MG1 adds
//! traction with `T_g < 0`, which pushes the carrier backwards. The same hold model covers both.
//! Holding by MG1 alone is impossible: with `w_e = 0` MG1's torque is exactly what loads the carrier.
//! Once slipped, the engine's own friction (the bus's unfuelled engine torque, which opposes the
//! motion in either direction) slows it, and a step that would cross zero ends at rest, where the
//! hold can catch it again.
//!
//! # Resistance (eqs. 10-12)
//! `T_f = T_fb + m g f_r(v) R_t + F_w(v) R_t` at the wheels, all opposing motion; `f_r(v)` and the
//! aerodynamic drag force `F_w(v)` are look-up tables (the paper uses tables for both). Signs are
//! regularised with `tanh(v / 0.05 m/s)` so that resistance vanishes smoothly at standstill instead
//! of chattering. The brake torque `T_fb` is the mechanical (friction) brake only; regenerative
//! braking is a negative `T_m`.

use super::interp::scan_segment;
use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};
use std::cell::Cell;

/// Bus parameters. Defaults: the paper's Table 1 where given, otherwise as documented per field.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default)]
pub struct PowerSplitParams {
    /// PG1 ring/sun teeth ratio (2.63).
    pub k1: f64,
    /// PG2 ring/sun teeth ratio (2.11).
    pub k2: f64,
    /// Final drive ratio (4.88).
    pub final_drive_ratio: f64,
    /// Gross vehicle mass (12 000 kg).
    pub mass_kg: f64,
    /// Wheel radius (0.51 m; Table 1 prints m^2, see ERRATA).
    pub wheel_radius_m: f64,
    /// Gravitational acceleration (9.81 m/s2).
    pub gravity_m_s2: f64,
    /// Engine inertia `I_e` (1.35 kg m2).
    pub engine_inertia_kg_m2: f64,
    /// MG1 rotor inertia `I_g` (0.33 kg m2).
    pub mg1_inertia_kg_m2: f64,
    /// MG2 rotor inertia `I_m` (0.33 kg m2).
    pub mg2_inertia_kg_m2: f64,
    /// PG1 ring inertia `I_r1` (0.0015 kg m2).
    pub ring1_inertia_kg_m2: f64,
    /// PG1 sun inertia `I_s1` (0.0015 kg m2).
    pub sun1_inertia_kg_m2: f64,
    /// PG1 carrier inertia `I_c1` (0.0015 kg m2).
    pub carrier1_inertia_kg_m2: f64,
    /// PG2 sun inertia `I_s2` (0.0015 kg m2; Table 1 gives one value per member type).
    pub sun2_inertia_kg_m2: f64,
    /// PG2 carrier inertia `I_c2` (0.0015 kg m2).
    pub carrier2_inertia_kg_m2: f64,
    /// Inertia of one wheel with its tyre `I_t`, not given in the paper. Default 15 kg m2: a
    /// 275/70 R22.5 city-bus tyre (~65 kg, radius of gyration ~0.42 m, ~11.5 kg m2) on a steel
    /// 22.5" rim (~40 kg at ~0.27 m, ~3 kg m2).
    pub tyre_inertia_kg_m2: f64,
    /// Number of wheels counted in `I'_o` (4, as eq. 16's `4 I_t`; a bus with twin rear tyres has
    /// 6 tyres on 4 wheel positions, counted here through `tyre_inertia_kg_m2`).
    pub wheel_count: f64,
    /// Speeds of the rolling-resistance table (m/s, ascending).
    pub rolling_table_speed_m_s: Vec<f64>,
    /// Rolling-resistance coefficient per table speed. Default: Gillespie's radial truck-tyre
    /// correlation `f_r = C_h (0.0041 + 0.000041 V_mph)` with `C_h = 1.2` (worn city pavement),
    /// tabulated 0-100 km/h every 10 km/h.
    pub rolling_table_coefficient: Vec<f64>,
    /// Speeds of the aerodynamic-drag table (m/s, ascending).
    pub aero_table_speed_m_s: Vec<f64>,
    /// Drag force per table speed (N). Default `0.5 rho A C_D v^2` with rho = 1.2 kg/m3 (not given
    /// in the paper; air at 20 C), A = 9.0 m2, C_D = 0.4 (Table 1), every 1 m/s up to 30 m/s.
    pub aero_table_force_n: Vec<f64>,
    /// Holding torque the stopped engine's static friction can give the carrier in EV mode
    /// (default 250 N m, about twice the 8.5 L diesel's motoring friction near standstill).
    pub carrier_hold_capacity_n_m: f64,
    /// Half-shaft compliance between the final drive and the wheels (None: rigid, the paper's
    /// model). See [`ShaftCompliance`].
    pub shaft_compliance: Option<ShaftCompliance>,
}

/// Torsional compliance of the half-shafts (both driven wheels together, referred to the
/// wheels): the shaft torque `T_s = k phi + c (w_r / i0 - w_w)` with the twist
/// `phi = integral (w_r / i0 - w_w) dt` couples the ring side (gear sets, machines, engine) to
/// the wheel side `J_w = R_t^2 m + n_t I_t` (vehicle and tyres), which adds a third degree of
/// freedom `w_w` and the twist: the driveline's torsional ("shuffle") mode behind jerk.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ShaftCompliance {
    /// `k`, N m/rad at the wheels.
    pub stiffness_n_m_per_rad: f64,
    /// `c`, N m s/rad at the wheels.
    pub damping_n_m_s_per_rad: f64,
}

impl Default for PowerSplitParams {
    fn default() -> Self {
        let kmh: Vec<f64> = (0..=10).map(|k| 10.0 * k as f64).collect();
        let rolling_table_speed_m_s = kmh.iter().map(|v| v / 3.6).collect();
        let rolling_table_coefficient = kmh
            .iter()
            .map(|v| 1.2 * (0.0041 + 0.000041 * v / 1.609_344))
            .collect();
        let aero_table_speed_m_s: Vec<f64> = (0..=30).map(|v| v as f64).collect();
        let aero_table_force_n = aero_table_speed_m_s
            .iter()
            .map(|v| 0.5 * 1.2 * 9.0 * 0.4 * v * v)
            .collect();
        Self {
            k1: 2.63,
            k2: 2.11,
            final_drive_ratio: 4.88,
            mass_kg: 12_000.0,
            wheel_radius_m: 0.51,
            gravity_m_s2: 9.81,
            engine_inertia_kg_m2: 1.35,
            mg1_inertia_kg_m2: 0.33,
            mg2_inertia_kg_m2: 0.33,
            ring1_inertia_kg_m2: 0.0015,
            sun1_inertia_kg_m2: 0.0015,
            carrier1_inertia_kg_m2: 0.0015,
            sun2_inertia_kg_m2: 0.0015,
            carrier2_inertia_kg_m2: 0.0015,
            tyre_inertia_kg_m2: 15.0,
            wheel_count: 4.0,
            rolling_table_speed_m_s,
            rolling_table_coefficient,
            aero_table_speed_m_s,
            aero_table_force_n,
            carrier_hold_capacity_n_m: 250.0,
            shaft_compliance: None,
        }
    }
}

/// Dynamic state: the two independent speeds.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PowerSplitState {
    /// Engine = PG1 carrier speed.
    pub engine_speed_rad_s: f64,
    /// PG1 ring = PG2 carrier speed.
    pub ring_speed_rad_s: f64,
    /// Wheel speed (with shaft compliance only; rigid, the wheels turn at `w_r / i0`).
    #[serde(default)]
    pub wheel_speed_rad_s: f64,
    /// Half-shaft twist, final-drive side minus wheel angle (with shaft compliance only).
    #[serde(default)]
    pub twist_rad: f64,
}

/// Torque inputs (motor convention, see module docs).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PowerSplitInputs {
    /// Engine brake torque on the carrier.
    pub engine_torque_n_m: f64,
    /// MG1 torque on PG1's sun.
    pub mg1_torque_n_m: f64,
    /// MG2 torque on PG2's sun.
    pub mg2_torque_n_m: f64,
    /// Mechanical brake torque at the wheels (>= 0, opposes motion).
    pub brake_torque_n_m: f64,
    /// Signed load torque at the wheels (the road slope: positive uphill), acting on the wheel
    /// side of a compliant shaft.
    #[serde(default)]
    pub wheel_load_torque_n_m: f64,
}

/// Time derivatives of the torque inputs, for the analytic jerk.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct TorqueRates {
    /// dT_e/dt.
    pub engine_n_m_s: f64,
    /// dT_g/dt.
    pub mg1_n_m_s: f64,
    /// dT_m/dt.
    pub mg2_n_m_s: f64,
    /// dT_fb/dt.
    pub brake_n_m_s: f64,
}

/// Accelerations and the carrier hold reaction.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PowerSplitAccel {
    /// dw_e/dt.
    pub engine_rad_s2: f64,
    /// dw_r/dt.
    pub ring_rad_s2: f64,
    /// dw_g/dt from eq. (6).
    pub mg1_rad_s2: f64,
    /// Torque the carrier hold applies (0 when not holding).
    pub carrier_hold_torque_n_m: f64,
    /// Whether the carrier is held at rest (EV mode).
    pub carrier_held: bool,
    /// dw_w/dt (the ring's `dw_r/dt / i0` when rigid).
    pub wheel_rad_s2: f64,
    /// Half-shaft torque at the wheels (the torque the rigid shaft transmits without compliance).
    pub shaft_torque_n_m: f64,
    /// Kinetic energy the carrier hold took when it stopped the engine in this step (set by
    /// [`PowerSplit::step`]; 0 from [`PowerSplit::accelerations`]).
    #[serde(default)]
    pub engine_stop_loss_j: f64,
}

/// Relative torque changing rates, eqs. (17)-(19), in rad/s^3 (contributions to
/// `[...] d^2 w_r / dt^2`).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct RelativeTorqueRates {
    /// U1 (MG1).
    pub u1: f64,
    /// U2 (MG2).
    pub u2: f64,
    /// U3 (engine).
    pub u3: f64,
}

/// Road-load forces at the wheels (see [`PowerSplit::road_load_forces_n`]).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct RoadLoad {
    pub rolling_n: f64,
    pub aero_n: f64,
}

/// The speed-dependent parts of the driving resistance at one ring speed
/// ([`PowerSplit::resistance_at`]).
#[derive(Clone, Copy, Debug)]
pub struct ResistanceAt {
    /// The regularised sign of the speed, `tanh(v / 0.05 m/s)`, and its derivative in v.
    sgn: f64,
    dsgn: f64,
    rolling_torque_n_m: f64,
    aero_torque_n_m: f64,
    dmag_dv: f64,
    dv_dwr: f64,
}

impl ResistanceAt {
    /// `T_f` with the mechanical brake torque `brake_torque_n_m` and its derivative with
    /// respect to the ring speed.
    #[inline]
    pub fn torque_n_m(&self, brake_torque_n_m: f64) -> (f64, f64) {
        let mag = brake_torque_n_m.max(0.0) + self.rolling_torque_n_m + self.aero_torque_n_m;
        let tf = self.sgn * mag;
        let dtf_dv = self.dsgn * mag + self.sgn * self.dmag_dv;
        (tf, dtf_dv * self.dv_dwr)
    }
}

/// The power-split model; construct with [`PowerSplit::new`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PowerSplit {
    /// Parameters.
    pub params: PowerSplitParams,
    /// Tyre slip of the driven wheels, quasi-static: wheel speed over `v / R_t` (1 without
    /// slip; see [`PowerSplit::set_wheel_speed_factor`]).
    wheel_speed_factor: f64,
    /// Its reciprocal, set with it: the mass matrix, speeds and jerks of every RK4 stage
    /// multiply by it (exactly 1 without slip) instead of dividing.
    rolling_ratio: f64,
    /// The segments the last road-load look-ups found (hints for [`scan_segment`], not state:
    /// any value gives the same result).
    #[serde(skip)]
    rolling_segment: Cell<u32>,
    #[serde(skip)]
    aero_segment: Cell<u32>,
}

const V_REG_M_S: f64 = 0.05;

/// Below this backward speed [rad/s] (about 5 rpm) a dead engine turning backwards stops: its
/// compression and breakaway friction (the hold) take over from the motoring torque, which
/// vanishes with the speed and would let it creep for ever against the smallest torque.
pub const BACKWARD_STICK_SPEED_RAD_S: f64 = 0.5;

/// Whether a step of the engine speed from `before` to `after` ends at rest: one that would
/// cross zero does (forwards, the carrier hold catches a dying engine there), and so does one
/// that ends slower than [`BACKWARD_STICK_SPEED_RAD_S`] backwards (dragged past the hold, the
/// engine's friction brings it back).
fn comes_to_rest(before: f64, after: f64) -> bool {
    let crosses = before * after < 0.0;
    let creeps_backwards = before < 0.0 && after > -BACKWARD_STICK_SPEED_RAD_S;
    crosses || creeps_backwards
}

fn check_table(name_x: &str, xs: &[f64], name_y: &str, ys: &[f64]) -> Result<(), String> {
    if xs.len() < 2 || xs.len() != ys.len() {
        return Err(format!(
            "power split: `{name_x}` and `{name_y}` need equal lengths >= 2 (got {} and {})",
            xs.len(),
            ys.len()
        ));
    }
    for (k, w) in xs.windows(2).enumerate() {
        if w[1] <= w[0] || w[1].is_nan() {
            return Err(format!(
                "power split: `{name_x}` must ascend (entry {})",
                k + 1
            ));
        }
    }
    if let Some(k) = xs.iter().chain(ys).position(|v| !v.is_finite()) {
        return Err(format!(
            "power split: non-finite table entry {k} in `{name_x}`/`{name_y}`"
        ));
    }
    if xs[0] != 0.0 {
        return Err(format!("power split: `{name_x}` must start at 0 m/s"));
    }
    Ok(())
}

/// Interpolates an ascending table starting at 0; extrapolates the last segment beyond the end.
/// Returns (value, slope).
fn table(xs: &[f64], ys: &[f64], x: f64, hint: &Cell<u32>) -> (f64, f64) {
    // Looked up about fourteen times per internal step: a walk from 0 was a sixth of the bus
    // plant's work.
    let i = scan_segment(xs, x, hint);
    let slope = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]);
    (ys[i] + slope * (x - xs[i]), slope)
}

impl PowerSplit {
    /// Validates the parameters.
    pub fn new(params: PowerSplitParams) -> Result<Self, String> {
        let p = &params;
        let pos = [
            ("k1", p.k1),
            ("k2", p.k2),
            ("final_drive_ratio", p.final_drive_ratio),
            ("mass_kg", p.mass_kg),
            ("wheel_radius_m", p.wheel_radius_m),
            ("engine_inertia_kg_m2", p.engine_inertia_kg_m2),
            ("mg1_inertia_kg_m2", p.mg1_inertia_kg_m2),
            ("mg2_inertia_kg_m2", p.mg2_inertia_kg_m2),
        ];
        for (n, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("power split: `{n}` must be > 0, got {v}"));
            }
        }
        let nonneg = [
            ("gravity_m_s2", p.gravity_m_s2),
            ("ring1_inertia_kg_m2", p.ring1_inertia_kg_m2),
            ("sun1_inertia_kg_m2", p.sun1_inertia_kg_m2),
            ("carrier1_inertia_kg_m2", p.carrier1_inertia_kg_m2),
            ("sun2_inertia_kg_m2", p.sun2_inertia_kg_m2),
            ("carrier2_inertia_kg_m2", p.carrier2_inertia_kg_m2),
            ("tyre_inertia_kg_m2", p.tyre_inertia_kg_m2),
            ("wheel_count", p.wheel_count),
            ("carrier_hold_capacity_n_m", p.carrier_hold_capacity_n_m),
        ];
        for (n, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("power split: `{n}` must be >= 0, got {v}"));
            }
        }
        check_table(
            "rolling_table_speed_m_s",
            &p.rolling_table_speed_m_s,
            "rolling_table_coefficient",
            &p.rolling_table_coefficient,
        )?;
        check_table(
            "aero_table_speed_m_s",
            &p.aero_table_speed_m_s,
            "aero_table_force_n",
            &p.aero_table_force_n,
        )?;
        Ok(Self {
            params,
            wheel_speed_factor: 1.0,
            rolling_ratio: 1.0,
            rolling_segment: Cell::new(0),
            aero_segment: Cell::new(0),
        })
    }

    /// The bus with Table 1 values and documented defaults.
    pub fn bus_default() -> Self {
        Self {
            params: PowerSplitParams::default(),
            wheel_speed_factor: 1.0,
            rolling_ratio: 1.0,
            rolling_segment: Cell::new(0),
            aero_segment: Cell::new(0),
        }
    }

    /// `I'_e = I_e + I_c1`.
    pub fn engine_side_inertia(&self) -> f64 {
        self.params.engine_inertia_kg_m2 + self.params.carrier1_inertia_kg_m2
    }

    /// `I'_g = I_g + I_s1`.
    pub fn mg1_side_inertia(&self) -> f64 {
        self.params.mg1_inertia_kg_m2 + self.params.sun1_inertia_kg_m2
    }

    /// The driven wheels turn at `k v / R_t` (tyre slip: `k = 1 / (1 - s)` under drive, `1 - s`
    /// under braking), with `k` held over the coming steps. The car's mass then weighs
    /// `m R_t^2 / k` at the wheels (`m dv/dt = m R_t / k dw/dt`), its speed is `w R_t / k`, and
    /// every road-load torque stays the force times `R_t`. 1 is the rigid rolling of the paper.
    pub fn set_wheel_speed_factor(&mut self, k: f64) {
        self.wheel_speed_factor = k;
        self.rolling_ratio = 1.0 / k;
    }

    /// `1 / k`: the car's speed over the driven wheels' `w R_t`.
    pub fn rolling_ratio(&self) -> f64 {
        self.rolling_ratio
    }

    pub fn wheel_speed_factor(&self) -> f64 {
        self.wheel_speed_factor
    }

    /// `I'_o` (wheel-level torque per ring acceleration, eq. 16).
    pub fn output_inertia(&self) -> f64 {
        let p = &self.params;
        let i0 = p.final_drive_ratio;
        p.wheel_radius_m * p.wheel_radius_m * p.mass_kg * self.rolling_ratio / i0
            + p.wheel_count * p.tyre_inertia_kg_m2 / i0
            + p.ring1_inertia_kg_m2 * i0
            + (p.mg2_inertia_kg_m2 + p.sun2_inertia_kg_m2) * (1.0 + p.k2).powi(2) * i0
            + p.carrier2_inertia_kg_m2 * i0
    }

    /// Wheel-side inertia behind a compliant shaft, at the wheels: `J_w = R_t^2 m + n_t I_t`
    /// (`i0` times its share of `I'_o`).
    pub fn wheel_side_inertia(&self) -> f64 {
        let p = &self.params;
        p.wheel_radius_m * p.wheel_radius_m * p.mass_kg * self.rolling_ratio
            + p.wheel_count * p.tyre_inertia_kg_m2
    }

    /// The part of `I'_o` in the ring's equation: all of it when rigid, the gear sets and MG2
    /// only (`I'_o - J_w / i0`) behind a compliant shaft.
    fn ring_row_output_inertia(&self) -> f64 {
        let p = &self.params;
        match p.shaft_compliance {
            None => self.output_inertia(),
            Some(_) => {
                let i0 = p.final_drive_ratio;
                p.ring1_inertia_kg_m2 * i0
                    + (p.mg2_inertia_kg_m2 + p.sun2_inertia_kg_m2) * (1.0 + p.k2).powi(2) * i0
                    + p.carrier2_inertia_kg_m2 * i0
            }
        }
    }

    /// The symmetric 2 x 2 mass matrix for `(w_e, w_r)` (behind a compliant shaft: without the
    /// wheel side, which has its own equation).
    pub fn mass_matrix(&self) -> Matrix2<f64> {
        let k1 = self.params.k1;
        let ig = self.mg1_side_inertia();
        let off = -k1 * (1.0 + k1) * ig;
        Matrix2::new(
            self.engine_side_inertia() + (1.0 + k1).powi(2) * ig,
            off,
            off,
            self.ring_row_output_inertia() / self.params.final_drive_ratio + k1 * k1 * ig,
        )
    }

    /// Half-shaft torque at the wheels of a compliant shaft (None when rigid).
    pub fn compliant_shaft_torque_n_m(&self, s: &PowerSplitState) -> Option<f64> {
        self.params.shaft_compliance.map(|c| {
            c.stiffness_n_m_per_rad * s.twist_rad
                + c.damping_n_m_s_per_rad
                    * (s.ring_speed_rad_s / self.params.final_drive_ratio - s.wheel_speed_rad_s)
        })
    }

    /// The ring speed the road load sees (`i0 w_w` behind a compliant shaft).
    pub fn load_ring_speed_rad_s(&self, s: &PowerSplitState) -> f64 {
        match self.params.shaft_compliance {
            None => s.ring_speed_rad_s,
            Some(_) => s.wheel_speed_rad_s * self.params.final_drive_ratio,
        }
    }

    /// MG1 speed from eq. (6).
    pub fn mg1_speed_rad_s(&self, s: &PowerSplitState) -> f64 {
        (1.0 + self.params.k1) * s.engine_speed_rad_s - self.params.k1 * s.ring_speed_rad_s
    }

    /// MG2 speed, eq. (7) with PG2's carrier on PG1's ring.
    pub fn mg2_speed_rad_s(&self, s: &PowerSplitState) -> f64 {
        (1.0 + self.params.k2) * s.ring_speed_rad_s
    }

    /// Wheel speed.
    pub fn wheel_speed_rad_s(&self, s: &PowerSplitState) -> f64 {
        match self.params.shaft_compliance {
            None => s.ring_speed_rad_s / self.params.final_drive_ratio,
            Some(_) => s.wheel_speed_rad_s,
        }
    }

    /// Vehicle speed `v = w_r R_t / (i0 k)`.
    pub fn vehicle_speed_m_s(&self, s: &PowerSplitState) -> f64 {
        self.wheel_speed_rad_s(s) * self.params.wheel_radius_m * self.rolling_ratio
    }

    /// Ring speed for a vehicle speed.
    pub fn ring_speed_for_vehicle_speed(&self, v_m_s: f64) -> f64 {
        v_m_s * self.params.final_drive_ratio / self.params.wheel_radius_m * self.wheel_speed_factor
    }

    /// Driving-resistance torque at the wheels `T_f` (eq. 10) and its derivative with respect to
    /// the ring speed (for the jerk).
    pub fn resistance_torque_n_m(
        &self,
        ring_speed_rad_s: f64,
        brake_torque_n_m: f64,
    ) -> (f64, f64) {
        self.resistance_at(ring_speed_rad_s)
            .torque_n_m(brake_torque_n_m)
    }

    /// The rolling-resistance coefficient and the aerodynamic force at the speed magnitude
    /// `a` [m/s], each with its slope: the two road-load look-ups.
    fn road_load_tables(&self, a: f64) -> ((f64, f64), (f64, f64)) {
        let p = &self.params;
        (
            table(
                &p.rolling_table_speed_m_s,
                &p.rolling_table_coefficient,
                a,
                &self.rolling_segment,
            ),
            table(
                &p.aero_table_speed_m_s,
                &p.aero_table_force_n,
                a,
                &self.aero_segment,
            ),
        )
    }

    /// The road-load part of `T_f` at one ring speed, for several brake torques: the look-ups
    /// and the sign regularisation once.
    pub fn resistance_at(&self, ring_speed_rad_s: f64) -> ResistanceAt {
        let p = &self.params;
        let dv_dwr = p.wheel_radius_m / p.final_drive_ratio * self.rolling_ratio;
        let v = ring_speed_rad_s * dv_dwr;
        let a = v.abs();
        let ((fr, dfr), (fw, dfw)) = self.road_load_tables(a);
        let sgn = (v / V_REG_M_S).tanh();
        ResistanceAt {
            sgn,
            dsgn: (1.0 - sgn * sgn) / V_REG_M_S,
            rolling_torque_n_m: p.mass_kg * p.gravity_m_s2 * fr * p.wheel_radius_m,
            aero_torque_n_m: fw * p.wheel_radius_m,
            dmag_dv: (p.mass_kg * p.gravity_m_s2 * dfr + dfw) * p.wheel_radius_m * v.signum(),
            dv_dwr,
        }
    }

    /// The rolling-resistance and aerodynamic parts of `T_f / R_t` (N, positive against forward
    /// motion, with the same sign regularisation).
    pub fn road_load_forces_n(&self, ring_speed_rad_s: f64) -> RoadLoad {
        let p = &self.params;
        let v = ring_speed_rad_s * p.wheel_radius_m / p.final_drive_ratio * self.rolling_ratio;
        let a = v.abs();
        let ((fr, _), (fw, _)) = self.road_load_tables(a);
        let sgn = (v / V_REG_M_S).tanh();
        RoadLoad {
            rolling_n: sgn * p.mass_kg * p.gravity_m_s2 * fr,
            aero_n: sgn * fw,
        }
    }

    /// Generalised forces of the 2-DOF equations.
    /// Behind a compliant shaft the ring row is loaded by the shaft torque instead of the road.
    pub fn generalized_forces(&self, s: &PowerSplitState, u: &PowerSplitInputs) -> Vector2<f64> {
        self.forces_with_ring_load(u, self.ring_load_torque_n_m(s, u))
    }

    fn forces_with_ring_load(&self, u: &PowerSplitInputs, tf: f64) -> Vector2<f64> {
        let p = &self.params;
        Vector2::new(
            u.engine_torque_n_m + (1.0 + p.k1) * u.mg1_torque_n_m,
            (1.0 + p.k2) * u.mg2_torque_n_m - p.k1 * u.mg1_torque_n_m - tf / p.final_drive_ratio,
        )
    }

    /// Wheel-level torque loading the ring row: `T_f` plus the wheel load when rigid, the shaft
    /// torque behind a compliant shaft.
    fn ring_load_torque_n_m(&self, s: &PowerSplitState, u: &PowerSplitInputs) -> f64 {
        match self.compliant_shaft_torque_n_m(s) {
            Some(ts) => ts,
            None => {
                let (tf, _) = self.resistance_torque_n_m(s.ring_speed_rad_s, u.brake_torque_n_m);
                if u.wheel_load_torque_n_m == 0.0 {
                    tf
                } else {
                    tf + u.wheel_load_torque_n_m
                }
            }
        }
    }

    /// Free-carrier accelerations `(dw_e/dt, dw_r/dt)` for given source torques and wheel-level
    /// resistance torque `T_f` (the bare 2x2 solve of the module docs, by Cramer's rule: the
    /// matrix is SPD with a well-separated diagonal).
    pub fn solve_accelerations(
        &self,
        engine_torque_n_m: f64,
        mg1_torque_n_m: f64,
        mg2_torque_n_m: f64,
        resistance_torque_n_m: f64,
    ) -> (f64, f64) {
        let p = &self.params;
        let m = self.mass_matrix();
        let q0 = engine_torque_n_m + (1.0 + p.k1) * mg1_torque_n_m;
        let q1 = (1.0 + p.k2) * mg2_torque_n_m
            - p.k1 * mg1_torque_n_m
            - resistance_torque_n_m / p.final_drive_ratio;
        let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
        (
            (q0 * m[(1, 1)] - m[(0, 1)] * q1) / det,
            (m[(0, 0)] * q1 - m[(1, 0)] * q0) / det,
        )
    }

    /// Accelerations, with the EV-mode carrier hold when the engine is at rest.
    pub fn accelerations(&self, s: &PowerSplitState, u: &PowerSplitInputs) -> PowerSplitAccel {
        let m = self.mass_matrix();
        let load = self.ring_load_torque_n_m(s, u);
        let q = self.forces_with_ring_load(u, load);
        let k1 = self.params.k1;
        if s.engine_speed_rad_s == 0.0 {
            // Held carrier: row 2 alone gives the ring; row 1 gives the holding torque.
            let ar = q[1] / m[(1, 1)];
            let hold = m[(0, 1)] * ar - q[0];
            if hold.abs() <= self.params.carrier_hold_capacity_n_m {
                let (aw, ts) = self.wheel_side(s, u, ar, load);
                return PowerSplitAccel {
                    engine_rad_s2: 0.0,
                    ring_rad_s2: ar,
                    mg1_rad_s2: -k1 * ar,
                    carrier_hold_torque_n_m: hold,
                    carrier_held: true,
                    wheel_rad_s2: aw,
                    shaft_torque_n_m: ts,
                    engine_stop_loss_j: 0.0,
                };
            }
        }
        let (ae, ar) = self.solve_accelerations(
            u.engine_torque_n_m,
            u.mg1_torque_n_m,
            u.mg2_torque_n_m,
            load,
        );
        let (aw, ts) = self.wheel_side(s, u, ar, load);
        PowerSplitAccel {
            engine_rad_s2: ae,
            ring_rad_s2: ar,
            mg1_rad_s2: (1.0 + k1) * ae - k1 * ar,
            carrier_hold_torque_n_m: 0.0,
            carrier_held: false,
            wheel_rad_s2: aw,
            shaft_torque_n_m: ts,
            engine_stop_loss_j: 0.0,
        }
    }

    /// Wheel acceleration and shaft torque: behind a compliant shaft from the wheel equation
    /// `J_w dw_w/dt = T_s - T_f(w_w) - T_load`; rigid, the wheels follow the ring and the shaft
    /// carries what accelerates them and overcomes the road.
    /// `ring_load` is what loads the ring row (see `ring_load_torque_n_m`).
    fn wheel_side(
        &self,
        s: &PowerSplitState,
        u: &PowerSplitInputs,
        ring_rad_s2: f64,
        ring_load: f64,
    ) -> (f64, f64) {
        let i0 = self.params.final_drive_ratio;
        match self.params.shaft_compliance {
            Some(_) => {
                let ts = ring_load;
                let (tf, _) =
                    self.resistance_torque_n_m(s.wheel_speed_rad_s * i0, u.brake_torque_n_m);
                (
                    (ts - tf - u.wheel_load_torque_n_m) / self.wheel_side_inertia(),
                    ts,
                )
            }
            None => {
                let aw = ring_rad_s2 / i0;
                (aw, self.wheel_side_inertia() * aw + ring_load)
            }
        }
    }

    /// Kinetic energy of all rotating and translating masses.
    /// Behind a compliant shaft, plus the wheel side's kinetic and the shaft's spring energy.
    pub fn kinetic_energy_j(&self, s: &PowerSplitState) -> f64 {
        let e = self.inertial_energy_j(s);
        if self.wheel_speed_factor == 1.0 {
            return e;
        }
        // With tyre slip the mass's share of `inertial_energy_j` is `k m v^2 / 2`.
        let p = &self.params;
        let v = self.vehicle_speed_m_s(s);
        e - 0.5 * (self.wheel_speed_factor - 1.0) * p.mass_kg * v * v
    }

    /// `x^T M x / 2` over the speeds (plus the wheel side and the shaft's spring behind a
    /// compliant shaft): the kinetic energy without tyre slip. With it, the car's mass weighs
    /// `m R_t^2 / k` at the wheels, and this is `k` times its kinetic energy: what the
    /// equations of motion conserve, the difference to [`Self::kinetic_energy_j`] being the
    /// slip's work.
    pub fn inertial_energy_j(&self, s: &PowerSplitState) -> f64 {
        let x = Vector2::new(s.engine_speed_rad_s, s.ring_speed_rad_s);
        let e = 0.5 * (x.transpose() * self.mass_matrix() * x)[0];
        match self.params.shaft_compliance {
            None => e,
            Some(c) => {
                e + 0.5 * self.wheel_side_inertia() * s.wheel_speed_rad_s * s.wheel_speed_rad_s
                    + 0.5 * c.stiffness_n_m_per_rad * s.twist_rad * s.twist_rad
            }
        }
    }

    /// Advances the state by `dt_s` with classical RK4, inputs held over the step. Allocation-free.
    /// The engine speed may not cross zero (see [`comes_to_rest`]).
    pub fn step(
        &self,
        s: &mut PowerSplitState,
        u: &PowerSplitInputs,
        dt_s: f64,
    ) -> PowerSplitAccel {
        self.step_from(s, u, dt_s, None)
    }

    /// [`PowerSplit::step`] with the accelerations at the start already known (`first`, as
    /// [`PowerSplit::accelerations`] gave them at this very state and these inputs): the plant
    /// evaluates them for its outputs at the end of every step, and the next step's first RK4
    /// stage is the same call.
    pub fn step_from(
        &self,
        s: &mut PowerSplitState,
        u: &PowerSplitInputs,
        dt_s: f64,
        first: Option<PowerSplitAccel>,
    ) -> PowerSplitAccel {
        if self.params.shaft_compliance.is_some() {
            return self.step_compliant(s, u, dt_s, first);
        }
        let f = |x: &PowerSplitState| {
            let a = self.accelerations(x, u);
            (a.engine_rad_s2, a.ring_rad_s2)
        };
        let add = |x: &PowerSplitState, k: (f64, f64), h: f64| PowerSplitState {
            engine_speed_rad_s: x.engine_speed_rad_s + h * k.0,
            ring_speed_rad_s: x.ring_speed_rad_s + h * k.1,
            ..*x
        };
        let a0 = first.unwrap_or_else(|| self.accelerations(s, u));
        let k1 = (a0.engine_rad_s2, a0.ring_rad_s2);
        let k2 = f(&add(s, k1, 0.5 * dt_s));
        let k3 = f(&add(s, k2, 0.5 * dt_s));
        let k4 = f(&add(s, k3, dt_s));
        let held = a0.carrier_held;
        s.ring_speed_rad_s += dt_s / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        let mut a0 = a0;
        let we = s.engine_speed_rad_s + dt_s / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        a0.engine_stop_loss_j = self.advance_engine(s, held, we);
        a0
    }

    /// Sets the engine speed to `after` (from the speed in `s`): 0 while the carrier is `held`;
    /// otherwise brings the engine to rest where [`comes_to_rest`] says so. The hold stops it with an impulse on the carrier alone,
    /// so the ring row's momentum `M_10 w_e + M_11 w_r` is kept: `w_r += M_10 / M_11 w_e` (the
    /// machines geared to the engine carry the ring along). Returns the kinetic energy this
    /// plastic stop takes, `w_e^2 det(M) / (2 M_11)`, for the ledger.
    fn advance_engine(&self, s: &mut PowerSplitState, held: bool, after: f64) -> f64 {
        if held {
            s.engine_speed_rad_s = 0.0;
            return 0.0;
        }
        if !comes_to_rest(s.engine_speed_rad_s, after) {
            s.engine_speed_rad_s = after;
            return 0.0;
        }
        let m = self.mass_matrix();
        s.ring_speed_rad_s += m[(1, 0)] / m[(1, 1)] * after;
        s.engine_speed_rad_s = 0.0;
        0.5 * after * after * m.determinant() / m[(1, 1)]
    }

    /// RK4 over `(w_e, w_r, w_w, phi)` with a compliant shaft, inputs held; the carrier hold and
    /// the engine's stop as in the rigid step. The torsional mode
    /// `sqrt(k (1/J_ring + 1/J_w))` is at most about 150 rad/s over the documented parameter
    /// ranges (J_ring ~ 90-130 kg m2 at the wheels), so `|lambda h| < 0.3` at the 1 ms step, deep
    /// inside RK4's stability region: no sub-steps.
    fn step_compliant(
        &self,
        s: &mut PowerSplitState,
        u: &PowerSplitInputs,
        dt_s: f64,
        first: Option<PowerSplitAccel>,
    ) -> PowerSplitAccel {
        let i0 = self.params.final_drive_ratio;
        let rates = |x: &PowerSplitState, held: bool| {
            let a = self.accelerations(x, u);
            [
                if held { 0.0 } else { a.engine_rad_s2 },
                a.ring_rad_s2,
                a.wheel_rad_s2,
                x.ring_speed_rad_s / i0 - x.wheel_speed_rad_s,
            ]
        };
        let add = |x: &PowerSplitState, k: &[f64; 4], h: f64| PowerSplitState {
            engine_speed_rad_s: x.engine_speed_rad_s + h * k[0],
            ring_speed_rad_s: x.ring_speed_rad_s + h * k[1],
            wheel_speed_rad_s: x.wheel_speed_rad_s + h * k[2],
            twist_rad: x.twist_rad + h * k[3],
        };
        let a0 = first.unwrap_or_else(|| self.accelerations(s, u));
        let held = a0.carrier_held;
        let k1 = [
            a0.engine_rad_s2,
            a0.ring_rad_s2,
            a0.wheel_rad_s2,
            s.ring_speed_rad_s / i0 - s.wheel_speed_rad_s,
        ];
        let k2 = rates(&add(s, &k1, 0.5 * dt_s), held);
        let k3 = rates(&add(s, &k2, 0.5 * dt_s), held);
        let k4 = rates(&add(s, &k3, dt_s), held);
        let inc = |i: usize| dt_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        s.ring_speed_rad_s += inc(1);
        s.wheel_speed_rad_s += inc(2);
        s.twist_rad += inc(3);
        let mut a0 = a0;
        a0.engine_stop_loss_j = self.advance_engine(s, held, s.engine_speed_rad_s + inc(0));
        a0
    }

    /// Vehicle jerk behind a compliant shaft, from the wheel equation:
    /// `j = R_t / J_w (dT_s/dt - dT_f/dt - dT_load/dt)` with
    /// `dT_s/dt = k (w_r / i0 - w_w) + c (dw_r/dt / i0 - dw_w/dt)` (None when rigid);
    /// `wheel_load_rate_n_m_s` is the rate of `PowerSplitInputs::wheel_load_torque_n_m`.
    pub fn vehicle_jerk_compliant_m_s3(
        &self,
        s: &PowerSplitState,
        u: &PowerSplitInputs,
        r: &TorqueRates,
        wheel_load_rate_n_m_s: f64,
    ) -> Option<f64> {
        let c = self.params.shaft_compliance?;
        let p = &self.params;
        let i0 = p.final_drive_ratio;
        let a = self.accelerations(s, u);
        let dts = c.stiffness_n_m_per_rad * (s.ring_speed_rad_s / i0 - s.wheel_speed_rad_s)
            + c.damping_n_m_s_per_rad * (a.ring_rad_s2 / i0 - a.wheel_rad_s2);
        let (_, dtf_dwr) = self.resistance_torque_n_m(s.wheel_speed_rad_s * i0, u.brake_torque_n_m);
        let rho = self.rolling_ratio;
        let v = s.wheel_speed_rad_s * p.wheel_radius_m * rho;
        let dtf = dtf_dwr * a.wheel_rad_s2 * i0 + (v / V_REG_M_S).tanh() * r.brake_n_m_s;
        Some(
            p.wheel_radius_m * rho * (dts - dtf - wheel_load_rate_n_m_s)
                / self.wheel_side_inertia(),
        )
    }

    /// Coefficient of `d^2 w_r/dt^2` on the left of eq. (16) (ERRATA form).
    pub fn jerk_lhs_coefficient(&self) -> f64 {
        let (k1, i0) = (self.params.k1, self.params.final_drive_ratio);
        let (ie, ig, io) = (
            self.engine_side_inertia(),
            self.mg1_side_inertia(),
            self.output_inertia(),
        );
        io / (k1 * k1 * i0 * ig) + (1.0 + 1.0 / k1).powi(2) * io / (i0 * ie) + 1.0
    }

    /// Relative torque changing rates U1, U2, U3 (eqs. 17-19, motor convention for MG1).
    pub fn relative_torque_rates(&self, r: &TorqueRates) -> RelativeTorqueRates {
        let (k1, k2) = (self.params.k1, self.params.k2);
        let (ie, ig) = (self.engine_side_inertia(), self.mg1_side_inertia());
        RelativeTorqueRates {
            u1: -r.mg1_n_m_s / (k1 * ig),
            u2: (1.0 + k2) * ((1.0 + 1.0 / k1).powi(2) / ie + 1.0 / (k1 * k1 * ig)) * r.mg2_n_m_s,
            u3: (1.0 + 1.0 / k1) / ie * r.engine_n_m_s,
        }
    }

    /// Ring jerk `d^2 w_r/dt^2` from eq. (16) with the ERRATA correction, the total derivative of
    /// the resistance torque `dT_f/dt = dT_f/dw_r dw_r/dt + (dT_f/dT_fb) dT_fb/dt` evaluated at the
    /// state. Valid with the carrier free (engine turning); in EV mode with the carrier held, see
    /// [`PowerSplit::ring_jerk_rad_s3`].
    pub fn ring_jerk_eq16_rad_s3(
        &self,
        s: &PowerSplitState,
        u: &PowerSplitInputs,
        r: &TorqueRates,
    ) -> f64 {
        self.ring_jerk_eq16_at_rad_s3(s, u, r, &self.accelerations(s, u))
    }

    /// [`PowerSplit::ring_jerk_eq16_rad_s3`] with the accelerations `a` at `s` and `u` known.
    pub fn ring_jerk_eq16_at_rad_s3(
        &self,
        s: &PowerSplitState,
        u: &PowerSplitInputs,
        r: &TorqueRates,
        a: &PowerSplitAccel,
    ) -> f64 {
        let (k1, i0) = (self.params.k1, self.params.final_drive_ratio);
        let (ie, ig) = (self.engine_side_inertia(), self.mg1_side_inertia());
        let uu = self.relative_torque_rates(r);
        let dtf = self.resistance_rate(s, u, r, a.ring_rad_s2);
        let u4 = -((1.0 + 1.0 / k1).powi(2) / (i0 * ie) + 1.0 / (k1 * k1 * i0 * ig)) * dtf;
        (uu.u1 + uu.u2 + uu.u3 + u4) / self.jerk_lhs_coefficient()
    }

    fn resistance_rate(
        &self,
        s: &PowerSplitState,
        u: &PowerSplitInputs,
        r: &TorqueRates,
        ring_acc: f64,
    ) -> f64 {
        let (_, dtf_dwr) = self.resistance_torque_n_m(s.ring_speed_rad_s, u.brake_torque_n_m);
        let v = self.vehicle_speed_m_s(s);
        dtf_dwr * ring_acc + (v / V_REG_M_S).tanh() * r.brake_n_m_s
    }

    /// Ring jerk in either mode: `M^-1 dQ/dt` (free) or `dQ_2/dt / M_22` (carrier held).
    pub fn ring_jerk_rad_s3(
        &self,
        s: &PowerSplitState,
        u: &PowerSplitInputs,
        r: &TorqueRates,
    ) -> f64 {
        self.ring_jerk_at_rad_s3(s, u, r, &self.accelerations(s, u))
    }

    /// [`PowerSplit::ring_jerk_rad_s3`] with the accelerations `a` at `s` and `u` known.
    pub fn ring_jerk_at_rad_s3(
        &self,
        s: &PowerSplitState,
        u: &PowerSplitInputs,
        r: &TorqueRates,
        a: &PowerSplitAccel,
    ) -> f64 {
        let p = &self.params;
        let dtf = self.resistance_rate(s, u, r, a.ring_rad_s2);
        let dq = Vector2::new(
            r.engine_n_m_s + (1.0 + p.k1) * r.mg1_n_m_s,
            (1.0 + p.k2) * r.mg2_n_m_s - p.k1 * r.mg1_n_m_s - dtf / p.final_drive_ratio,
        );
        let m = self.mass_matrix();
        if a.carrier_held {
            return dq[1] / m[(1, 1)];
        }
        let det = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
        (m[(0, 0)] * dq[1] - m[(1, 0)] * dq[0]) / det
    }

    /// Vehicle jerk, eq. (15): `j = (d^2 w_r/dt^2) R_t / (i0 k)`.
    pub fn vehicle_jerk_m_s3(&self, ring_jerk_rad_s3: f64) -> f64 {
        ring_jerk_rad_s3 * self.params.wheel_radius_m / self.params.final_drive_ratio
            * self.rolling_ratio
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_interpolates_inside_and_extends_its_end_segments() {
        let xs = [0.0, 1.0, 3.0, 6.0];
        let ys = [2.0, 4.0, 0.0, 3.0];
        let h = Cell::new(0);
        // Hand values: on a breakpoint the lower segment is used (its slope is reported).
        for (x, y, slope) in [
            (0.5, 3.0, 2.0),
            (1.0, 4.0, 2.0),
            (2.0, 2.0, -2.0),
            (3.0, 0.0, -2.0),
            (4.5, 1.5, 1.0),
            (8.0, 5.0, 1.0),
            (-1.0, 0.0, 2.0),
        ] {
            assert_eq!(table(&xs, &ys, x, &h), (y, slope), "x = {x}");
        }
        assert_eq!(table(&[0.0, 2.0], &[1.0, 5.0], 7.0, &h), (15.0, 2.0));
        assert!(table(&xs, &ys, f64::NAN, &h).0.is_nan());
        assert_eq!(table(&xs, &ys, f64::NAN, &h).1, 2.0);
    }

    #[test]
    fn table_picks_the_segment_a_scan_from_the_start_picks() {
        let xs: Vec<f64> = (0..=30).map(|v| v as f64 * 0.7).collect();
        let ys: Vec<f64> = xs.iter().map(|v| v * v - 3.0 * v).collect();
        let scan = |x: f64| {
            let i = crate::components::interp::scan_from_start(&xs, x);
            let slope = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]);
            (ys[i] + slope * (x - xs[i]), slope)
        };
        let h = Cell::new(0);
        // Up the axis and down again: each look-up starts from the segment the last one found.
        for k in (-20..=520).chain((-20..=520).rev()) {
            let x = k as f64 * 0.05;
            assert_eq!(table(&xs, &ys, x, &h), scan(x), "x = {x}");
        }
        for &x in &xs {
            assert_eq!(table(&xs, &ys, x, &h), scan(x), "breakpoint {x}");
        }
    }

    fn lossless() -> PowerSplit {
        let mut p = PowerSplitParams::default();
        p.rolling_table_coefficient
            .iter_mut()
            .for_each(|c| *c = 0.0);
        p.aero_table_force_n.iter_mut().for_each(|c| *c = 0.0);
        PowerSplit::new(p).unwrap()
    }

    /// Smooth, time-varying EVT operation: engine driving, MG1 generating, MG2 assisting.
    fn evt_inputs(t: f64) -> (PowerSplitInputs, TorqueRates) {
        let (w, w2) = (1.7, 3.1);
        let u = PowerSplitInputs {
            engine_torque_n_m: 600.0 + 200.0 * (w * t).sin(),
            mg1_torque_n_m: -160.0 - 50.0 * (w2 * t).cos(),
            mg2_torque_n_m: 300.0 + 250.0 * (0.9 * t).sin(),
            brake_torque_n_m: 0.0,
            ..Default::default()
        };
        let r = TorqueRates {
            engine_n_m_s: 200.0 * w * (w * t).cos(),
            mg1_n_m_s: 50.0 * w2 * (w2 * t).sin(),
            mg2_n_m_s: 250.0 * 0.9 * (0.9 * t).cos(),
            brake_n_m_s: 0.0,
        };
        (u, r)
    }

    #[test]
    fn solution_satisfies_the_papers_gear_equations() {
        // Recover the gear force from eq. (2), then check eqs. (3) and (13) with it: the 2x2 solve
        // must reproduce the original per-member equations, not just itself.
        let ps = PowerSplit::bus_default();
        let p = &ps.params;
        let s = PowerSplitState {
            engine_speed_rad_s: 150.0,
            ring_speed_rad_s: 80.0,
            ..Default::default()
        };
        let (u, _) = evt_inputs(0.3);
        let a = ps.accelerations(&s, &u);
        let (tf0, _) = ps.resistance_torque_n_m(s.ring_speed_rad_s, u.brake_torque_n_m);
        let (ae, ar) =
            ps.solve_accelerations(u.engine_torque_n_m, u.mg1_torque_n_m, u.mg2_torque_n_m, tf0);
        assert_eq!((ae, ar), (a.engine_rad_s2, a.ring_rad_s2));
        let x = (u.engine_torque_n_m - ps.engine_side_inertia() * a.engine_rad_s2) / (1.0 + p.k1);
        let sun = ps.mg1_side_inertia() * a.mg1_rad_s2 - (x + u.mg1_torque_n_m);
        let (tf, _) = ps.resistance_torque_n_m(s.ring_speed_rad_s, 0.0);
        let i0 = p.final_drive_ratio;
        let out = ps.output_inertia() * a.ring_rad_s2
            - ((u.mg2_torque_n_m * (1.0 + p.k2) + p.k1 * x) * i0 - tf);
        assert!(sun.abs() < 1e-9 * x.abs(), "eq. (3) residual {sun}");
        assert!(
            out.abs() < 1e-9 * (u.mg2_torque_n_m * i0).abs(),
            "eq. (13) residual {out}"
        );
        // Mass matrix is symmetric positive definite.
        let m = ps.mass_matrix();
        assert!(m[(0, 0)] > 0.0 && m.determinant() > 0.0 && m[(0, 1)] == m[(1, 0)]);
    }

    #[test]
    fn constraint_and_power_balance_over_a_run() {
        let ps = lossless();
        let mut s = PowerSplitState {
            engine_speed_rad_s: 120.0,
            ring_speed_rad_s: 50.0,
            ..Default::default()
        };
        let dt = 1e-3;
        let mut t = 0.0;
        let mut worst_rel = 0.0f64;
        for _ in 0..5000 {
            let (u, _) = evt_inputs(t);
            let wg = ps.mg1_speed_rad_s(&s);
            let c = (1.0 + ps.params.k1) * s.engine_speed_rad_s
                - wg
                - ps.params.k1 * s.ring_speed_rad_s;
            assert!(
                c.abs() <= 1e-12 * s.engine_speed_rad_s.abs().max(1.0),
                "constraint (6): {c}"
            );
            // Instantaneous power balance: source power = load power + dE/dt.
            let a = ps.accelerations(&s, &u);
            let p_src = u.engine_torque_n_m * s.engine_speed_rad_s
                + u.mg1_torque_n_m * wg
                + u.mg2_torque_n_m * ps.mg2_speed_rad_s(&s);
            let m = ps.mass_matrix();
            let x = Vector2::new(s.engine_speed_rad_s, s.ring_speed_rad_s);
            let de_dt = (x.transpose() * m * Vector2::new(a.engine_rad_s2, a.ring_rad_s2))[0];
            let (tf, _) = ps.resistance_torque_n_m(s.ring_speed_rad_s, u.brake_torque_n_m);
            let p_load = tf * ps.wheel_speed_rad_s(&s);
            let rel = (p_src - p_load - de_dt).abs() / p_src.abs().max(1.0);
            worst_rel = worst_rel.max(rel);
            ps.step(&mut s, &u, dt);
            t += dt;
        }
        assert!(worst_rel < 1e-6, "power balance {worst_rel}");
        assert!(s.ring_speed_rad_s > 50.0, "bus accelerated");
    }

    #[test]
    fn energy_integral_matches_work_with_losses_off() {
        // Integrated check of the same balance: work done by the sources over a run equals the
        // change of kinetic energy (RK4 at 1 ms: relative error well below 1e-6).
        let ps = lossless();
        let mut s = PowerSplitState {
            engine_speed_rad_s: 100.0,
            ring_speed_rad_s: 30.0,
            ..Default::default()
        };
        let u = PowerSplitInputs {
            engine_torque_n_m: 500.0,
            mg1_torque_n_m: -120.0,
            mg2_torque_n_m: 200.0,
            brake_torque_n_m: 0.0,
            ..Default::default()
        };
        let e0 = ps.kinetic_energy_j(&s);
        let (mut work, dt) = (0.0, 1e-3);
        for _ in 0..2000 {
            // Trapezoidal work over the step with RK4 speeds.
            let p0 = u.engine_torque_n_m * s.engine_speed_rad_s
                + u.mg1_torque_n_m * ps.mg1_speed_rad_s(&s)
                + u.mg2_torque_n_m * ps.mg2_speed_rad_s(&s);
            ps.step(&mut s, &u, dt);
            let p1 = u.engine_torque_n_m * s.engine_speed_rad_s
                + u.mg1_torque_n_m * ps.mg1_speed_rad_s(&s)
                + u.mg2_torque_n_m * ps.mg2_speed_rad_s(&s);
            work += 0.5 * (p0 + p1) * dt;
        }
        let de = ps.kinetic_energy_j(&s) - e0;
        assert!(
            (de - work).abs() < 1e-6 * work.abs(),
            "dE {de} vs work {work}"
        );
    }

    #[test]
    fn ev_launch_matches_hand_integration_of_eq13() {
        // EV launch: engine stopped, MG1 idle, MG2 constant torque. With w_e = 0 and T_g = 0, eq.
        // (6) gives w_g = -k1 w_r and eq. (3) F1 S1 = I'_g dw_g/dt = -k1 I'_g dw_r/dt, so eq. (13)
        // becomes (I'_o + i0 k1^2 I'_g) dw_r/dt = i0 (1+k2) T_m - T_f(w_r): integrate that scalar
        // equation by hand (explicit midpoint, fine step) and compare.
        let ps = PowerSplit::bus_default();
        let p = ps.params.clone();
        let tm = 800.0;
        let u = PowerSplitInputs {
            mg2_torque_n_m: tm,
            ..Default::default()
        };
        let mut s = PowerSplitState::default();
        let (dt, n) = (1e-3, 8000);
        let mut a_held = true;
        for _ in 0..n {
            let a = ps.step(&mut s, &u, dt);
            a_held &= a.carrier_held;
        }
        assert!(a_held, "carrier must stay held in EV mode");
        let hold = ps.accelerations(&s, &u).carrier_hold_torque_n_m;
        assert!(
            hold < 0.0,
            "the gear set drags the carrier forwards, the hold pulls back: {hold}"
        );
        assert_eq!(s.engine_speed_rad_s, 0.0);
        let i0 = p.final_drive_ratio;
        let lhs = ps.output_inertia() + i0 * p.k1 * p.k1 * ps.mg1_side_inertia();
        let v_reg = 0.05;
        let tf = |wr: f64| {
            let v: f64 = wr * p.wheel_radius_m / i0;
            let vk = v * 3.6 / 1.609_344;
            let fr = 1.2 * (0.0041 + 0.000041 * vk);
            (v / v_reg).tanh()
                * (p.mass_kg * 9.81 * fr + 0.5 * 1.2 * 9.0 * 0.4 * v * v)
                * p.wheel_radius_m
        };
        let f = |wr: f64| (i0 * (1.0 + p.k2) * tm - tf(wr)) / lhs;
        let (mut wr, h) = (0.0, 1e-4);
        for _ in 0..(n * 10) {
            let mid = wr + 0.5 * h * f(wr);
            wr += h * f(mid);
        }
        assert!(
            (s.ring_speed_rad_s - wr).abs() < 1e-4 * wr,
            "{} vs {wr}",
            s.ring_speed_rad_s
        );
        // Plausibility: 800 N m x 3.11 x 4.88 / 0.51 m = 23.8 kN on ~12.3 t equivalent mass gives
        // 1.93 m/s^2 before resistance (~0.1-0.2 m/s^2 here): 8 s -> about 14-15 m/s.
        let v = ps.vehicle_speed_m_s(&s);
        assert!(v > 13.5 && v < 15.5, "{v}");
        // MG1 freewheels backwards at k1 times the ring speed.
        assert!((ps.mg1_speed_rad_s(&s) + p.k1 * s.ring_speed_rad_s).abs() < 1e-12);
    }

    #[test]
    fn the_holds_stop_keeps_the_ring_rows_momentum_and_books_what_it_takes() {
        let ps = PowerSplit::bus_default();
        let m = ps.mass_matrix();
        let momentum =
            |s: &PowerSplitState| m[(1, 0)] * s.engine_speed_rad_s + m[(1, 1)] * s.ring_speed_rad_s;
        // Backwards and slower than the stick speed after the step; then a forward crossing.
        for (before, after) in [(-0.8, -0.3), (0.2, -0.1)] {
            let moving = PowerSplitState {
                engine_speed_rad_s: after,
                ring_speed_rad_s: 40.0,
                ..Default::default()
            };
            let mut s = PowerSplitState {
                engine_speed_rad_s: before,
                ..moving
            };
            let loss = ps.advance_engine(&mut s, false, after);
            assert_eq!(s.engine_speed_rad_s, 0.0);
            assert!((momentum(&s) - momentum(&moving)).abs() < 1e-12 * momentum(&moving).abs());
            // (The difference of two large energies: rounding at 1e-15 of them.)
            let total = ps.kinetic_energy_j(&moving);
            let taken = total - ps.kinetic_energy_j(&s);
            assert!(
                loss > 0.0 && (loss - taken).abs() < 1e-13 * total,
                "{loss} {taken}"
            );
        }
        // Neither crossing nor creeping: the speed is taken as it is, nothing is lost.
        for (before, after) in [(-5.0, -4.0), (3.0, 2.0), (0.0, -0.1)] {
            let mut s = PowerSplitState {
                engine_speed_rad_s: before,
                ring_speed_rad_s: 40.0,
                ..Default::default()
            };
            assert_eq!(ps.advance_engine(&mut s, false, after), 0.0);
            assert_eq!((s.engine_speed_rad_s, s.ring_speed_rad_s), (after, 40.0));
        }
    }

    #[test]
    fn carrier_slips_when_hold_capacity_is_exceeded() {
        let ps = PowerSplit::bus_default();
        let s = PowerSplitState {
            engine_speed_rad_s: 0.0,
            ring_speed_rad_s: 20.0,
            ..Default::default()
        };
        // MG1 motoring hard with the engine dead: its reaction on the carrier exceeds the engine's
        // static friction, so the engine is spun up (this is how MG1 cranks it).
        let u = PowerSplitInputs {
            mg1_torque_n_m: 300.0,
            ..Default::default()
        };
        let a = ps.accelerations(&s, &u);
        assert!(!a.carrier_held && a.engine_rad_s2 > 0.0);
        let small = PowerSplitInputs {
            mg1_torque_n_m: 20.0,
            ..Default::default()
        };
        assert!(ps.accelerations(&s, &small).carrier_held);
    }

    #[test]
    fn analytic_jerk_matches_numerical_derivative_of_acceleration() {
        let ps = PowerSplit::bus_default();
        let mut s = PowerSplitState {
            engine_speed_rad_s: 140.0,
            ring_speed_rad_s: 60.0,
            ..Default::default()
        };
        let dt = 1e-4;
        let mut t = 0.0;
        let mut prev: Option<f64> = None;
        let mut checked = 0;
        for k in 0..30000 {
            let (u, _) = evt_inputs(t);
            let acc = ps.accelerations(&s, &u).ring_rad_s2;
            if let Some(ap) = prev {
                if k % 1000 == 0 {
                    // Backward difference of the acceleration vs the analytic jerk at the midpoint.
                    let num = (acc - ap) / dt;
                    let (um, rm) = evt_inputs(t - 0.5 * dt);
                    let mid = PowerSplitState {
                        engine_speed_rad_s: s.engine_speed_rad_s
                            - 0.5 * dt * ps.accelerations(&s, &u).engine_rad_s2,
                        ring_speed_rad_s: s.ring_speed_rad_s - 0.5 * dt * acc,
                        ..Default::default()
                    };
                    let eq16 = ps.ring_jerk_eq16_rad_s3(&mid, &um, &rm);
                    let gen = ps.ring_jerk_rad_s3(&mid, &um, &rm);
                    assert!(
                        (eq16 - gen).abs() <= 1e-9 * gen.abs().max(1.0),
                        "eq16 {eq16} vs M^-1 dQ {gen}"
                    );
                    assert!(
                        (num - eq16).abs() <= 1e-3 * eq16.abs().max(1.0),
                        "t {t}: numeric {num} vs eq16 {eq16}"
                    );
                    checked += 1;
                }
            }
            prev = Some(acc);
            ps.step(&mut s, &u, dt);
            t += dt;
        }
        assert!(checked >= 25);
        // U2 dominates for an MG2 torque step as in the paper's Table 3 peak a.
        let uu = ps.relative_torque_rates(&TorqueRates {
            mg2_n_m_s: 1000.0,
            engine_n_m_s: 1000.0,
            mg1_n_m_s: 1000.0,
            brake_n_m_s: 0.0,
        });
        assert!(uu.u2 > uu.u3 && uu.u1 < 0.0);
    }

    fn compliant(k: f64, c: f64) -> PowerSplit {
        PowerSplit::new(PowerSplitParams {
            shaft_compliance: Some(ShaftCompliance {
                stiffness_n_m_per_rad: k,
                damping_n_m_s_per_rad: c,
            }),
            ..Default::default()
        })
        .unwrap()
    }

    #[test]
    fn compliant_shaft_oscillates_at_the_two_inertia_frequency() {
        // EV mode (carrier held: 100 N m keeps the carrier's reaction below the hold capacity even
        // on the light ring side), no road load, undamped: a step of MG2 torque from rest
        // excites the two-inertia mode w_n = sqrt(k (1/J_r + 1/J_w)) with J_r = i0^2 M_22 (the
        // ring side at the wheels) and J_w = R_t^2 m + 4 I_t. The twist oscillates about its
        // mean T J_w / (J_r + J_w) / k with that period, and the energy is conserved.
        let mut p = PowerSplitParams::default();
        p.rolling_table_coefficient
            .iter_mut()
            .for_each(|c| *c = 0.0);
        p.aero_table_force_n.iter_mut().for_each(|c| *c = 0.0);
        let k = 1.0e5;
        p.shaft_compliance = Some(ShaftCompliance {
            stiffness_n_m_per_rad: k,
            damping_n_m_s_per_rad: 0.0,
        });
        let ps = PowerSplit::new(p.clone()).unwrap();
        let i0 = p.final_drive_ratio;
        let jr = i0 * i0 * ps.mass_matrix()[(1, 1)];
        let jw = ps.wheel_side_inertia();
        assert!((jw - (0.51f64.powi(2) * 12000.0 + 60.0)).abs() < 1e-9);
        let wn = (k * (1.0 / jr + 1.0 / jw)).sqrt();
        let u = PowerSplitInputs {
            mg2_torque_n_m: 100.0,
            ..Default::default()
        };
        let t_wheel = 100.0 * (1.0 + p.k2) * i0;
        let mean_twist = t_wheel * jw / (jr + jw) / k;
        let mut s = PowerSplitState::default();
        let dt = 1e-3;
        let mut work = 0.0;
        let mut crossings = Vec::new();
        let mut prev = -mean_twist;
        for n in 1..=3000 {
            let w0 = ps.mg2_speed_rad_s(&s);
            let a = ps.step(&mut s, &u, dt);
            assert!(a.carrier_held);
            work += 100.0 * 0.5 * (w0 + ps.mg2_speed_rad_s(&s)) * dt;
            let d = s.twist_rad - mean_twist;
            if prev < 0.0 && d >= 0.0 {
                crossings.push(n as f64 * dt - dt * d / (d - prev));
            }
            prev = d;
            assert!(s.twist_rad >= -1e-12 && s.twist_rad <= 2.0 * mean_twist * (1.0 + 1e-6));
        }
        let periods: Vec<f64> = crossings.windows(2).map(|w| w[1] - w[0]).collect();
        let period = periods.iter().sum::<f64>() / periods.len() as f64;
        let expected = std::f64::consts::TAU / wn;
        assert!(
            (period - expected).abs() < 1e-3 * expected,
            "{period} vs {expected} ({} periods)",
            periods.len()
        );
        // Spring plus kinetic energy equals the work of MG2 (RK4 at 1 ms, lossless).
        let e = ps.kinetic_energy_j(&s);
        assert!((e - work).abs() < 1e-6 * work, "{e} vs {work}");
        // The wheels gain the mean acceleration T / (J_r + J_w).
        let v = ps.vehicle_speed_m_s(&s);
        let v_mean = t_wheel / (jr + jw) * 3.0 * 0.51;
        assert!((v - v_mean).abs() < 0.01 * v_mean, "{v} vs {v_mean}");
    }

    #[test]
    fn damped_compliant_shaft_settles_to_the_rigid_solution() {
        // With damping the shuffle decays (log decrement ~ 2 pi zeta) and the vehicle then
        // accelerates like the rigid driveline; the analytic jerk matches the numeric one.
        let rigid = PowerSplit::bus_default();
        let ps = compliant(1.0e5, 2000.0);
        let u = PowerSplitInputs {
            engine_torque_n_m: 500.0,
            mg1_torque_n_m: -140.0,
            mg2_torque_n_m: 300.0,
            ..Default::default()
        };
        let mut s = PowerSplitState {
            engine_speed_rad_s: 120.0,
            ring_speed_rad_s: 50.0,
            wheel_speed_rad_s: 50.0 / 4.88,
            twist_rad: 0.0,
        };
        let mut sr = s;
        let dt = 1e-3;
        let mut worst = 0.0f64;
        for n in 0..3000 {
            let a = ps.accelerations(&s, &u);
            let acc = a.wheel_rad_s2 * 0.51;
            if n > 0 && n % 50 == 0 {
                // Midpoint derivative against the analytic jerk at the same state.
                let mut ahead = s;
                ps.step(&mut ahead, &u, 1e-6);
                let num = (ps.accelerations(&ahead, &u).wheel_rad_s2 * 0.51 - acc) / 1e-6;
                let an = ps
                    .vehicle_jerk_compliant_m_s3(&s, &u, &TorqueRates::default(), 0.0)
                    .unwrap();
                worst = worst.max((num - an).abs() / an.abs().max(0.1));
            }
            ps.step(&mut s, &u, dt);
            rigid.step(&mut sr, &u, dt);
        }
        assert!(worst < 1e-3, "analytic vs numeric jerk: {worst}");
        let (ac, ar) = (
            ps.accelerations(&s, &u).wheel_rad_s2 * 0.51,
            rigid.accelerations(&sr, &u).ring_rad_s2 * 0.51 / 4.88,
        );
        assert!((ac - ar).abs() < 1e-3 * ar.abs(), "{ac} vs {ar}");
        let (vc, vr) = (ps.vehicle_speed_m_s(&s), rigid.vehicle_speed_m_s(&sr));
        assert!((vc - vr).abs() < 2e-3 * vr, "{vc} vs {vr}");
        // The shaft then carries what the rigid driveline transmits.
        let ts_c = ps.accelerations(&s, &u).shaft_torque_n_m;
        let ts_r = rigid.accelerations(&sr, &u).shaft_torque_n_m;
        assert!((ts_c - ts_r).abs() < 2e-3 * ts_r.abs(), "{ts_c} vs {ts_r}");
        assert_eq!(rigid.compliant_shaft_torque_n_m(&sr), None);
    }

    #[test]
    fn bad_parameters_are_rejected() {
        let p = PowerSplitParams {
            k1: -1.0,
            ..Default::default()
        };
        assert!(PowerSplit::new(p).unwrap_err().contains("k1"));
        let mut p = PowerSplitParams::default();
        p.aero_table_force_n.pop();
        assert!(PowerSplit::new(p).unwrap_err().contains("aero_table"));
    }
}
