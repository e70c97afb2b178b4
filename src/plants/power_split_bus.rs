//! Power-split hybrid city bus (12 t): dual planetary (PG1 power split, PG2 MG2 reducer) with the
//! full-time ANN engine model, look-up-table MG1/MG2, a 600 V lithium-ion pack, friction brakes
//! driven by the brake cylinder pressure, and a traction-limit check. Free of FMI types.
//!
//! # Composition
//! * Mechanics: [`PowerSplit`] (2 DOF: engine = PG1 carrier speed, ring speed; MG1 speed from
//!   eq. 6, MG2 speed `(1 + k2) w_r`; EV carrier hold when the engine is at rest). Torques are
//!   motor torques; MG1 generating while the engine drives has `T_g < 0` (see the planetary
//!   module).
//! * Engine: `T_e = ANN(w_e, m_f)`, the 2-H-1 network of `engine_ann.rs` evaluated on the engine
//!   speed and the *delivered* fuel rate. The ECU injects nothing below
//!   `min_injection_speed_rad_s` (43 rad/s: the diesel's firing limit 35 rad/s plus the 8 rad/s
//!   injection-enable margin of the data generator), so a stopped engine cannot start itself: it
//!   has to be cranked by MG1 against the carrier hold, as in the data the network was trained on.
//! * MG1/MG2: [`MgTable`] (torque = load x envelope at the present speed, efficiency map). Their
//!   DC power is drawn from the battery through the DC/DC converter.
//! * Battery: [`Battery`] sized for the bus: 162 NMC cells in series (600 V nominal at 3.70 V per
//!   cell, 486-680 V), 40 Ah (24 kWh), 1.0 mOhm + 0.5 mOhm per cell (pack 0.16 + 0.08 Ohm), 400 A
//!   discharge / 300 A charge (10C / 7.5C; 240 kW / 180 kW at nominal voltage, covering MG2's
//!   170 kW plus MG1), converter 98 %. The pack does not reduce the MG torques when it reaches its
//!   limits: it delivers what it can, flags `battery_limited`, and the plant books the difference
//!   as `electrical_shortfall_j`.
//! * Brake: `T_fb = brake_gain x p_brake`, all wheels together. Default gain 0.06 N m/Pa: 8 bar of
//!   brake-cylinder pressure gives 48 kN m, i.e. 94 kN at 0.51 m, 0.8 g on 12 t (a city bus's
//!   full-pressure deceleration); pressure clamped to 0..1 MPa.
//! * Road grade: the slope force `m g sin(theta)` acts at the wheels; it enters the planetary as
//!   the equivalent MG2-shaft torque `-m g sin(theta) R_t / (i0 (1 + k2))` (exact, the shafts are
//!   rigidly geared), so the rolling resistance keeps `m g` (cos theta ~ 1 below 0.3 rad).
//! * Traction: the tyre force needed for the present acceleration,
//!   `F = m a + F_roll + F_aero + m g sin(theta)`, is split to the driven rear axle (minus the front
//!   brake share) and compared with `mu W` of each axle from [`TractionParams::axle_loads_n`]
//!   (weight transfer included). The result is the flag `traction_limited` (with effect
//!   tyre_slip the rear axle force also sets the driven tyres' slip).
//!
//! # Integration and jerk
//! Fixed internal step (<= 1 ms). At the start of a step the source torques are evaluated at the
//! state with the present inputs and held over the step (zero-order hold), the mechanics advance by
//! RK4, the battery by its exact step for the mean electrical power. At the end of the step the
//! outputs are evaluated at the new state with the same inputs, and both jerks are finite
//! differences over that internal step of what was reported before the step:
//! * `jerk` (analytic, eq. 16 with the ERRATA correction): source-torque rates
//!   `dT/dt = (T_now - T_prev) / dt`, resistance rate from its speed derivative; in EV mode (carrier
//!   held) the one-DOF form `dQ_2/dt / M_22`.
//! * `jerk_numeric`: `(a_now - a_prev) / dt`.
//!
//! [`PowerSplitBusPlant::take_interval_means`] averages both jerks and U1-U3 over a communication
//! step (the FMU reports these means, so an input change at a communication point shows as
//! `delta / h` there instead of falling between samples).
//! They agree to O(dt) wherever the inputs are continuous; an input step produces a one-step spike
//! of height `delta / dt` in both, and a carrier hold/release switches the form of eq. 16, so the two
//! differ in that single step. U1-U3 (eqs. 17-19) are the contributions of MG1, MG2 and the
//! engine to the right side of eq. 16 in rad/s^3 (ring angular jerk times the left coefficient).
//!
//! # Bookkeeping
//! Fuel used (ml) = integral of the delivered fuel rate / diesel density (850 kg/m3); energy
//! integrals (J) of engine, MG1, MG2 shaft work, MG electrical energy, battery chemical energy,
//! brake and driving-resistance dissipation, kinetic and potential energy, and the mechanical
//! residual `sources - (dE_kin + dE_pot + dissipated)`.
//!
//! # Effects (the catalogue of the modelDescription)
//! The paper's model is the nominal one. Effects that are a parameter at zero when off
//! (aero_drag, rolling_speed_dependence, rotating_inertia, battery_resistance) are set by the FMU
//! layer; the others live in [`BusEffects`] and `PowerSplitParams::shaft_compliance`:
//! * road grade profile over distance, added to the grade input (taken at the distance at the
//!   start of each step);
//! * regen limit: MG2's generating load capped at a share of its envelope;
//! * engine lag: `tau dT_e/dt = T_ANN - T_e`, stepped exactly for the ANN torque held over the
//!   step (the lagged torque starts in equilibrium);
//! * driveline losses `c0 + c1 |i0 ((1 + k2) T_m - k1 T_g)|`, friction-like at the wheels like
//!   the brake, booked separately in the ledger;
//! * engine start/stop: the unfired engine's compression pulsation `-A sin(2 theta)` with a crank
//!   angle state, added to the mean torque while it turns without fuel;
//! * driveline compliance: half-shafts between the final drive and the wheels (see the planetary
//!   module); the slope then acts on the wheel side, the jerk comes from the wheel equation, the
//!   spring energy is in the kinetic energy and the damper's dissipation in the ledger;
//! * tyre slip: the driven rear tyres turn at the quasi-static slip of [`SlipCurve`] for the
//!   rear axle force of the previous step ([`PowerSplitBusPlant::update_tyre_slip`]); the
//!   planetary then weighs the car's mass as `m R_t^2 / k` at the wheels
//!   ([`PowerSplit::set_wheel_speed_factor`]), and the slip's work is a loss in the ledger.
//!   Beyond the curve's peak the rigid drive keeps the peak slip (the traction flag is set).
//!
//! With every effect at its nominal setting the arithmetic is exactly that of the plant without
//! the catalogue (the bus study's outputs are byte-identical).
//!
//! The step does not allocate.

use crate::components::battery::{Battery, BatteryOutput, BatteryParams, BatteryState};
use crate::components::engine_ann::EngineAnn;
use crate::components::mg_table::{MgOutput, MgTable, MgTableParams};
use crate::components::planetary::{
    PowerSplit, PowerSplitAccel, PowerSplitInputs, PowerSplitParams, PowerSplitState,
    RelativeTorqueRates, TorqueRates,
};
use crate::components::slip_curve::{slip_factor, SlipCurve};
use crate::components::traction::TractionParams;
use crate::components::vehicle_body::{DrivelineLosses, GradeProfile};
use serde::{Deserialize, Serialize};

/// Bus pack (see module docs).
pub fn bus_battery_params() -> BatteryParams {
    BatteryParams {
        capacity_ah: 40.0,
        cells_in_series: 162.0,
        r0_cell_ohm: 1.0e-3,
        r1_cell_ohm: 0.5e-3,
        c1_cell_f: 40_000.0,
        max_discharge_current_a: 400.0,
        max_charge_current_a: 300.0,
        converter_efficiency: 0.98,
        dc_link_voltage_v: 650.0,
        ..BatteryParams::default()
    }
}

/// City-bus axle geometry for the traction check: 5.9 m wheelbase, laden CG 3.5 m behind the
/// front axle (about 40/60 front/rear static load, typical of a rear-engined 12 m bus), CG height
/// 1.0 m, dry asphalt mu = 0.8.
pub fn bus_traction_params() -> TractionParams {
    TractionParams {
        wheelbase_m: 5.9,
        cg_to_front_axle_m: 3.5,
        cg_to_rear_axle_m: 2.4,
        cg_height_m: 1.0,
        friction_coefficient: 0.8,
    }
}

/// Width of the governor's fuel droop below the engine's top speed.
const GOVERNOR_DROOP_RAD_S: f64 = 15.0;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Params {
    pub split: PowerSplitParams,
    pub mg1: MgTableParams,
    pub mg2: MgTableParams,
    pub battery: BatteryParams,
    pub traction: TractionParams,
    /// Wheel brake torque (all wheels) per brake cylinder pressure, N m/Pa.
    pub brake_gain_n_m_per_pa: f64,
    /// Share of the friction brake force at the front axle.
    pub brake_front_share: f64,
    /// Diesel density for the fuel volume (850 kg/m3).
    pub fuel_density_kg_m3: f64,
    /// Diesel lower heating value (43 MJ/kg, as the engine map's provenance).
    pub fuel_lhv_j_kg: f64,
    /// No injection below this engine speed.
    pub min_injection_speed_rad_s: f64,
    pub initial_soc: f64,
    pub initial_engine_speed_rad_s: f64,
    pub initial_vehicle_speed_m_s: f64,
    /// Fixed internal step, at most 1 ms.
    pub internal_step_s: f64,
    /// Effects beyond the paper's model (all off by default).
    #[serde(default)]
    pub effects: BusEffects,
}

/// Steepest road the plant accepts (input and grade profile together): the rolling resistance
/// keeps `m g` (cos theta ~ 1).
pub const MAX_GRADE_RAD: f64 = 0.3;

/// The optional effects of the catalogue that are not simply a parameter at zero (see the
/// modelDescription's VendorAnnotations). `None` = off.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct BusEffects {
    /// Road grade over the distance travelled (already multiplied by its scale), added to the
    /// road_grade input.
    pub grade_profile: Option<GradeProfile>,
    /// MG2's generating torque limited to this share of its generating envelope.
    pub regen_fraction: Option<f64>,
    /// Time constant of the engine torque's first-order lag behind the ANN torque.
    pub engine_lag_time_constant_s: Option<f64>,
    /// Mesh and bearing losses at the wheels.
    pub driveline_losses: Option<DrivelineLosses>,
    /// Amplitude of the unfired engine's compression pulsation.
    pub engine_compression_torque_n_m: Option<f64>,
    /// Longitudinal slip of the driven rear tyres on the slip curve.
    #[serde(default)]
    pub tyre_slip: Option<SlipCurve>,
}

/// Compression strokes per crank revolution of the 4-cylinder four-stroke diesel.
pub const COMPRESSIONS_PER_REVOLUTION: f64 = 2.0;

impl Default for Params {
    fn default() -> Self {
        Self {
            split: PowerSplitParams::default(),
            mg1: MgTable::bus_mg1().params,
            mg2: MgTable::bus_mg2().params,
            battery: bus_battery_params(),
            traction: bus_traction_params(),
            brake_gain_n_m_per_pa: 0.06,
            brake_front_share: 0.5,
            fuel_density_kg_m3: 850.0,
            fuel_lhv_j_kg: 43.0e6,
            min_injection_speed_rad_s: 43.0,
            initial_soc: 0.6,
            initial_engine_speed_rad_s: 0.0,
            initial_vehicle_speed_m_s: 0.0,
            internal_step_s: 1e-3,
            effects: BusEffects::default(),
        }
    }
}

/// Inputs (already clamped by the caller).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// Fuel mass flow commanded to the injectors.
    pub fuel_rate_command_kg_s: f64,
    /// MG1 load signal in [-1, 1] (motor convention, positive accelerates the sun forwards).
    pub mg1_load: f64,
    /// MG2 load signal in [-1, 1].
    pub mg2_load: f64,
    /// Brake cylinder pressure (>= 0).
    pub brake_pressure_pa: f64,
    /// Road slope, positive uphill.
    pub road_grade_rad: f64,
}

/// Energy integrals since the start (J).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Energy {
    pub fuel_j: f64,
    pub engine_work_j: f64,
    pub mg1_work_j: f64,
    pub mg2_work_j: f64,
    /// DC energy drawn by both machines (negative: generated).
    pub mg_electrical_j: f64,
    pub battery_chemical_j: f64,
    pub battery_terminal_j: f64,
    /// DC energy the pack could not supply or absorb (its limits).
    pub electrical_shortfall_j: f64,
    pub brake_j: f64,
    /// Dissipated by the driveline losses.
    #[serde(default)]
    pub driveline_loss_j: f64,
    /// Dissipated in the half-shafts' damping (effect driveline_compliance).
    #[serde(default)]
    pub shaft_damping_j: f64,
    /// Dissipated by the driven tyres' slip (effect tyre_slip): the work of accelerating the
    /// car's mass through the slipping contact, and the kinetic energy of the machines whose
    /// speed a changed slip moved.
    #[serde(default)]
    pub tyre_slip_loss_j: f64,
    /// Taken by the carrier hold when it stops a turning engine (a plastic stop, see
    /// `PowerSplit::step`).
    #[serde(default)]
    pub engine_stop_loss_j: f64,
    pub resistance_j: f64,
    pub kinetic_j: f64,
    pub potential_j: f64,
    /// Work done on the slope.
    pub grade_work_j: f64,
    /// Source work minus (change of kinetic energy + slope work + dissipation).
    pub mechanical_residual_j: f64,
}

/// Dynamic state (what an FMU state must carry besides the parameters).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    pub split: PowerSplitState,
    pub battery: BatteryState,
    pub time_s: f64,
    pub distance_m: f64,
    pub fuel_used_kg: f64,
    pub energy: Energy,
    pub initial_kinetic_j: f64,
    /// Outputs of the last evaluation (the "previous" values of the finite differences).
    pub out: Outputs,
    pub battery_out: BatteryReport,
    /// Whether `out` holds an evaluation (false before the first).
    pub evaluated: bool,
    /// Time integrals of jerk, jerk_numeric, U1, U2, U3 and the time since the last
    /// [`PowerSplitBusPlant::take_interval_means`].
    pub interval_sums: [f64; 6],
    /// Means returned by the last `take_interval_means` with a non-empty interval.
    pub interval_means: IntervalMeans,
    /// Engine torque delivered through the lag (effect engine_lag only).
    #[serde(default)]
    pub engine_lag_torque_n_m: f64,
    /// Crank angle modulo the pulsation period (effect engine_start_stop only).
    #[serde(default)]
    pub engine_crank_angle_rad: f64,
    /// Slip of the driven rear tyres (effect tyre_slip only; signed like their force).
    #[serde(default)]
    pub rear_tyre_slip: f64,
    /// Their wheel speed over `v / R_t`, minus 1 (0 without slip).
    #[serde(default)]
    pub wheel_speed_excess: f64,
}

/// Means over a communication interval (see [`PowerSplitBusPlant::take_interval_means`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IntervalMeans {
    pub jerk_m_s3: f64,
    pub jerk_numeric_m_s3: f64,
    pub u: RelativeTorqueRates,
}

/// Battery part of the outputs (step averages of the last step).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BatteryReport {
    pub current_a: f64,
    pub voltage_v: f64,
    pub limited: bool,
}

/// Outputs at the present state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Outputs {
    pub engine_speed_rad_s: f64,
    pub mg1_speed_rad_s: f64,
    pub mg2_speed_rad_s: f64,
    pub ring_speed_rad_s: f64,
    pub engine_torque_n_m: f64,
    /// The ANN's torque at the present speed and fuel (engine_torque without the lag).
    pub engine_torque_static_n_m: f64,
    pub mg1_torque_n_m: f64,
    pub mg2_torque_n_m: f64,
    pub brake_torque_n_m: f64,
    /// Driveline loss torque magnitude at the wheels (friction-like, like the brake).
    pub driveline_loss_torque_n_m: f64,
    /// Equivalent MG2-shaft torque of the road slope (see module docs); 0 with a compliant
    /// shaft, where the slope acts on the wheel side as `grade_torque_wheel_n_m`.
    pub grade_torque_mg2_n_m: f64,
    pub grade_torque_wheel_n_m: f64,
    pub wheel_speed_rad_s: f64,
    /// Half-shaft twist and torque (twist 0 when rigid).
    pub driveline_twist_rad: f64,
    pub driveline_shaft_torque_n_m: f64,
    pub vehicle_speed_m_s: f64,
    pub acceleration_m_s2: f64,
    pub ring_acceleration_rad_s2: f64,
    pub jerk_m_s3: f64,
    pub jerk_numeric_m_s3: f64,
    pub u: RelativeTorqueRates,
    pub fuel_rate_kg_s: f64,
    pub mg1_electrical_w: f64,
    pub mg2_electrical_w: f64,
    pub carrier_held: bool,
    pub carrier_hold_torque_n_m: f64,
    pub traction_limited: bool,
    pub rear_axle_force_n: f64,
    pub rear_axle_limit_n: f64,
    /// Aerodynamic drag and rolling resistance at the present speed, positive against forward
    /// motion (the parts of `T_f / R_t` without the brake).
    pub aero_drag_force_n: f64,
    pub rolling_resistance_force_n: f64,
    /// Slope force `m g sin(theta)` with the grade profile included (positive uphill).
    pub grade_force_n: f64,
    /// Slip of the driven rear tyres, `(w R_t - v) / max(|v|, |w R_t|)` (0 without effect
    /// tyre_slip).
    pub rear_tyre_slip: f64,
}

/// Source torques and related values at one state and input.
#[derive(Clone, Copy, Debug, Default)]
struct Sources {
    fuel_kg_s: f64,
    engine_n_m: f64,
    engine_static_n_m: f64,
    mg1: MgOutput,
    mg2: MgOutput,
    brake_n_m: f64,
    loss_n_m: f64,
    grade_mg2_n_m: f64,
    /// The slope's torque at the wheels when it acts behind a compliant shaft (else 0: it is in
    /// `grade_mg2_n_m`).
    grade_wheel_n_m: f64,
}

#[derive(Clone, Debug)]
pub struct PowerSplitBusPlant {
    params: Params,
    split: PowerSplit,
    mg1: MgTable,
    mg2: MgTable,
    battery: Battery,
    ann: EngineAnn,
    state: State,
    /// The sources of the last evaluation and what they were computed from. The outputs are
    /// evaluated at the end of every internal step, and the next step starts from the very same
    /// state and (held) inputs: reusing them saves one ANN engine evaluation (35 `tanh`) and two
    /// machine-map look-ups per internal step, about a third of the plant's cost. Bit-compared,
    /// so a state set from outside (tyre slip, FMU state restore) or a changed input misses.
    sources_memo: Option<(SourcesKey, Sources)>,
    /// The last network evaluation, by its clamped inputs' bits: a stopped or unfuelled engine
    /// below the data's speed range asks the same question every step.
    ann_memo: std::cell::Cell<Option<([u64; 2], f64)>>,
    /// The accelerations of the last evaluation and what they were computed from: the next
    /// step's first RK4 stage asks for them again at the same state and inputs (a sixth of the
    /// step's dynamics). Bit-compared like the sources.
    accel_memo: Option<(AccelKey, PowerSplitAccel)>,
}

/// Everything [`PowerSplit::accelerations`] reads that changes during a run, as bit patterns:
/// the state, the torques and the tyre slip's wheel-speed factor.
type AccelKey = [u64; 10];

fn accel_key(split: &PowerSplit, s: &PowerSplitState, u: &PowerSplitInputs) -> AccelKey {
    [
        s.engine_speed_rad_s,
        s.ring_speed_rad_s,
        s.wheel_speed_rad_s,
        s.twist_rad,
        u.engine_torque_n_m,
        u.mg1_torque_n_m,
        u.mg2_torque_n_m,
        u.brake_torque_n_m,
        u.wheel_load_torque_n_m,
        split.wheel_speed_factor(),
    ]
    .map(f64::to_bits)
}

/// Everything `sources` reads that changes during a run, as bit patterns.
type SourcesKey = [u64; 12];

fn positive(name: &str, v: f64) -> Result<(), String> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(format!("`{name}` must be > 0, got {v}"))
    }
}

impl PowerSplitBusPlant {
    /// Validates the parameters and sets the initial state.
    pub fn new(params: Params, ann: EngineAnn) -> Result<Self, String> {
        let p = &params;
        positive("brake_gain", p.brake_gain_n_m_per_pa)?;
        positive("fuel_density", p.fuel_density_kg_m3)?;
        positive("fuel_lhv", p.fuel_lhv_j_kg)?;
        if !(p.internal_step_s > 0.0 && p.internal_step_s <= 1e-3) {
            return Err(format!(
                "`internal_step` must be in (0, 1 ms], got {} s",
                p.internal_step_s
            ));
        }
        if !(0.0..=1.0).contains(&p.initial_soc) {
            return Err(format!(
                "`initial_soc` must be in 0..1, got {}",
                p.initial_soc
            ));
        }
        if !(0.0..=1.0).contains(&p.brake_front_share) {
            return Err(format!(
                "`brake_front_share` must be in 0..1, got {}",
                p.brake_front_share
            ));
        }
        if !(p.min_injection_speed_rad_s.is_finite() && p.min_injection_speed_rad_s >= 0.0) {
            return Err("`min_injection_speed` must be >= 0".into());
        }
        if !(p.initial_engine_speed_rad_s.is_finite() && p.initial_engine_speed_rad_s >= 0.0) {
            return Err("`initial_engine_speed` must be >= 0".into());
        }
        if !p.initial_vehicle_speed_m_s.is_finite() {
            return Err("`initial_vehicle_speed` must be finite".into());
        }
        p.traction.validate()?;
        if let Some(tau) = p.effects.engine_lag_time_constant_s {
            positive("engine_torque_time_constant", tau)?;
        }
        if let Some(l) = p.effects.driveline_losses {
            if !(l.constant_n_m >= 0.0 && l.fraction >= 0.0 && l.fraction < 1.0) {
                return Err(
                    "`driveline_loss_constant` must be >= 0 and `driveline_loss_fraction` in [0, 1)"
                        .into(),
                );
            }
        }
        if let Some(a) = p.effects.engine_compression_torque_n_m {
            if !(a.is_finite() && a >= 0.0) {
                return Err(format!("`engine_compression_torque` must be >= 0, got {a}"));
            }
        }
        if let Some(c) = &p.effects.tyre_slip {
            c.validate()?;
        }
        if let Some(f) = p.effects.regen_fraction {
            if !(0.0..=1.0).contains(&f) {
                return Err(format!("`regen_fraction` must be in 0..1, got {f}"));
            }
        }
        let split = PowerSplit::new(p.split.clone())?;
        let mg1 = MgTable::new(p.mg1.clone())?;
        let mg2 = MgTable::new(p.mg2.clone())?;
        let battery = Battery::new(p.battery.clone())?;
        let ring = split.ring_speed_for_vehicle_speed(p.initial_vehicle_speed_m_s);
        let st = PowerSplitState {
            engine_speed_rad_s: p.initial_engine_speed_rad_s,
            ring_speed_rad_s: ring,
            wheel_speed_rad_s: ring / p.split.final_drive_ratio,
            twist_rad: 0.0,
        };
        let ke = split.kinetic_energy_j(&st);
        let state = State {
            split: st,
            battery: BatteryState {
                soc: p.initial_soc,
                polarisation_v: 0.0,
            },
            initial_kinetic_j: ke,
            energy: Energy {
                kinetic_j: ke,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut plant = Self {
            params,
            split,
            mg1,
            mg2,
            battery,
            ann,
            state,
            sources_memo: None,
            accel_memo: None,
            ann_memo: std::cell::Cell::new(None),
        };
        plant.state.battery_out.voltage_v = plant.battery.ocv_pack_v(plant.state.battery.soc);
        Ok(plant)
    }

    pub fn params(&self) -> &Params {
        &self.params
    }
    pub fn ann(&self) -> &EngineAnn {
        &self.ann
    }
    pub fn split(&self) -> &PowerSplit {
        &self.split
    }
    pub fn state(&self) -> &State {
        &self.state
    }
    pub fn set_state(&mut self, state: State) {
        self.split
            .set_wheel_speed_factor(1.0 + state.wheel_speed_excess);
        self.state = state;
    }
    pub fn outputs(&self) -> &Outputs {
        &self.state.out
    }
    pub fn soc(&self) -> f64 {
        self.state.battery.soc
    }
    pub fn fuel_used_ml(&self) -> f64 {
        self.state.fuel_used_kg / self.params.fuel_density_kg_m3 * 1e6
    }

    /// The data-driven engine knows only the region its data covered: it is evaluated inside
    /// its input range (clamped, like a look-up table) and never gives drive torque without fuel.
    /// Without both guards an unfuelled engine spun above the training speeds extrapolates to a
    /// positive torque and runs away.
    /// Turned backwards (the gear set drags a dead engine past its hold under hard braking), the
    /// engine fires nothing and its friction opposes the motion: the motoring torque of the same
    /// speed forwards, mirrored. The network knows no negative speeds; clamped to zero, it would
    /// give no drag and let the engine spin backwards for ever.
    pub fn engine_torque_n_m(&self, engine_speed_rad_s: f64, fuel_rate_kg_s: f64) -> f64 {
        if engine_speed_rad_s < 0.0 {
            return -self.engine_torque_n_m(-engine_speed_rad_s, 0.0);
        }
        let (lo, hi) = self.ann.input_range();
        let x = [
            engine_speed_rad_s.clamp(lo[0], hi[0]),
            fuel_rate_kg_s.clamp(lo[1], hi[1]),
        ];
        let key = x.map(f64::to_bits);
        let t = match self.ann_memo.get() {
            Some((k, t)) if k == key => t,
            _ => {
                let t = self.ann.predict(x[0], x[1]);
                self.ann_memo.set(Some((key, t)));
                t
            }
        };
        if fuel_rate_kg_s <= 0.0 {
            t.min(0.0)
        } else {
            t
        }
    }

    /// The fuel the injectors deliver at engine speed `we` for the command in `u`.
    fn injected_fuel_kg_s(&self, we: f64, u: &Inputs) -> f64 {
        // The governor injects only between the firing speed and the top of the engine's data
        // range (the rated speed of the 8.5 L diesel): above it the fuel is cut, as every diesel
        // governor does, and the engine cannot be driven where its model knows nothing.
        // A droop of GOVERNOR_DROOP_RAD_S below the limit keeps the cut smooth (a hard cut would
        // chatter at the limit and inject a torque square wave into the driveline).
        let top = self.ann.input_range().1[0];
        let droop = ((top - we) / GOVERNOR_DROOP_RAD_S).clamp(0.0, 1.0);
        if we >= self.params.min_injection_speed_rad_s {
            u.fuel_rate_command_kg_s.max(0.0) * droop
        } else {
            0.0
        }
    }

    /// `sources`, reused when nothing it reads has changed since the last call.
    fn sources_memoised(&mut self, s: &PowerSplitState, u: &Inputs) -> Sources {
        let key: SourcesKey = [
            s.engine_speed_rad_s,
            s.ring_speed_rad_s,
            s.wheel_speed_rad_s,
            s.twist_rad,
            u.fuel_rate_command_kg_s,
            u.mg1_load,
            u.mg2_load,
            u.brake_pressure_pa,
            u.road_grade_rad,
            self.state.engine_lag_torque_n_m,
            self.state.engine_crank_angle_rad,
            self.split.wheel_speed_factor(),
        ]
        .map(f64::to_bits);
        if let Some((k, src)) = &self.sources_memo {
            if *k == key {
                return *src;
            }
        }
        let src = self.sources(s, u);
        self.sources_memo = Some((key, src));
        src
    }

    fn sources(&self, s: &PowerSplitState, u: &Inputs) -> Sources {
        let p = &self.params;
        let we = s.engine_speed_rad_s;
        let fuel = self.injected_fuel_kg_s(we, u);
        let mg1 = self.mg1.operate(self.split.mg1_speed_rad_s(s), u.mg1_load);
        let w_m = self.split.mg2_speed_rad_s(s);
        let mg2 = self
            .mg2
            .operate(w_m, self.mg2_load_with_regen_limit(w_m, u.mg2_load));
        let sp = &p.split;
        let loss_n_m = match p.effects.driveline_losses {
            Some(l) => l.torque_n_m(
                sp.final_drive_ratio * ((1.0 + sp.k2) * mg2.torque_n_m - sp.k1 * mg1.torque_n_m),
            ),
            None => 0.0,
        };
        let grade_wheel = sp.mass_kg * sp.gravity_m_s2 * u.road_grade_rad.sin() * sp.wheel_radius_m;
        let engine_static_n_m = self.engine_torque_n_m(we, fuel);
        let mean_n_m = match p.effects.engine_lag_time_constant_s {
            Some(_) => self.state.engine_lag_torque_n_m,
            None => engine_static_n_m,
        };
        Sources {
            fuel_kg_s: fuel,
            engine_n_m: match p.effects.engine_compression_torque_n_m {
                Some(a) if fuel == 0.0 && we > 0.0 => {
                    mean_n_m
                        - a * (COMPRESSIONS_PER_REVOLUTION * self.state.engine_crank_angle_rad)
                            .sin()
                }
                _ => mean_n_m,
            },
            engine_static_n_m,
            mg1,
            mg2,
            brake_n_m: p.brake_gain_n_m_per_pa * u.brake_pressure_pa.max(0.0),
            loss_n_m,
            grade_mg2_n_m: if sp.shaft_compliance.is_some() {
                0.0
            } else {
                -grade_wheel / (sp.final_drive_ratio * (1.0 + sp.k2))
            },
            grade_wheel_n_m: if sp.shaft_compliance.is_some() {
                grade_wheel
            } else {
                0.0
            },
        }
    }

    /// MG2's load signal with the regen limit: generating (load against the rotation) is capped
    /// at `regen_fraction` of the envelope, motoring is untouched.
    fn mg2_load_with_regen_limit(&self, mg2_speed_rad_s: f64, load: f64) -> f64 {
        match self.params.effects.regen_fraction {
            Some(f) if mg2_speed_rad_s >= 0.0 => load.max(-f),
            Some(f) => load.min(f),
            None => load,
        }
    }

    fn split_inputs(src: &Sources) -> PowerSplitInputs {
        PowerSplitInputs {
            engine_torque_n_m: src.engine_n_m,
            mg1_torque_n_m: src.mg1.torque_n_m,
            mg2_torque_n_m: src.mg2.torque_n_m + src.grade_mg2_n_m,
            brake_torque_n_m: src.brake_n_m + src.loss_n_m,
            wheel_load_torque_n_m: src.grade_wheel_n_m,
        }
    }

    /// Evaluates the outputs at the present state for inputs `u`, differencing against the last
    /// evaluation over `dt_s` (no differences when `dt_s` is 0 or nothing was evaluated yet).
    fn evaluate(&mut self, u: &Inputs, dt_s: f64) {
        let s = self.state.split;
        if !self.state.evaluated {
            // The lagged torque starts in equilibrium with the initial operating point.
            let we = s.engine_speed_rad_s;
            self.state.engine_lag_torque_n_m =
                self.engine_torque_n_m(we, self.injected_fuel_kg_s(we, u));
        }
        let src = self.sources_memoised(&s, u);
        let pin = Self::split_inputs(&src);
        let acc = self.split.accelerations(&s, &pin);
        self.accel_memo = Some((accel_key(&self.split, &s, &pin), acc));
        let ps = &self.split;
        let sp = &self.params.split;
        // (With tyre slip the car moves at the wheels' speed over k.)
        let rho = ps.rolling_ratio();
        let r_over_i0 = sp.wheel_radius_m / sp.final_drive_ratio * rho;
        let a_v = match sp.shaft_compliance {
            None => acc.ring_rad_s2 * r_over_i0,
            Some(_) => acc.wheel_rad_s2 * sp.wheel_radius_m * rho,
        };
        let prev = self.state.out;
        let have_prev = self.state.evaluated && dt_s > 0.0;
        let rate = |now: f64, before: f64| {
            if have_prev {
                (now - before) / dt_s
            } else {
                0.0
            }
        };
        let real = TorqueRates {
            engine_n_m_s: rate(src.engine_n_m, prev.engine_torque_n_m),
            mg1_n_m_s: rate(src.mg1.torque_n_m, prev.mg1_torque_n_m),
            mg2_n_m_s: rate(src.mg2.torque_n_m, prev.mg2_torque_n_m),
            brake_n_m_s: rate(
                src.brake_n_m + src.loss_n_m,
                prev.brake_torque_n_m + prev.driveline_loss_torque_n_m,
            ),
        };
        let effective = TorqueRates {
            mg2_n_m_s: rate(
                src.mg2.torque_n_m + src.grade_mg2_n_m,
                prev.mg2_torque_n_m + prev.grade_torque_mg2_n_m,
            ),
            ..real
        };
        let (jerk, jerk_num) = if have_prev {
            let compliant = ps.vehicle_jerk_compliant_m_s3(
                &s,
                &pin,
                &real,
                rate(src.grade_wheel_n_m, prev.grade_torque_wheel_n_m),
            );
            let jerk = match compliant {
                Some(j) => j,
                None if acc.carrier_held => {
                    ps.vehicle_jerk_m_s3(ps.ring_jerk_at_rad_s3(&s, &pin, &effective, &acc))
                }
                None => {
                    ps.vehicle_jerk_m_s3(ps.ring_jerk_eq16_at_rad_s3(&s, &pin, &effective, &acc))
                }
            };
            (jerk, (a_v - prev.acceleration_m_s2) / dt_s)
        } else {
            (0.0, 0.0)
        };
        // Traction check.
        let v = ps.vehicle_speed_m_s(&s);
        let load_ring_speed = ps.load_ring_speed_rad_s(&s);
        let (tf_nobrake, _) = ps.resistance_torque_n_m(load_ring_speed, 0.0);
        let road = ps.road_load_forces_n(load_ring_speed);
        let grade_force = sp.mass_kg * sp.gravity_m_s2 * u.road_grade_rad.sin();
        let tyre_force = sp.mass_kg * a_v + tf_nobrake / sp.wheel_radius_m + grade_force;
        let brake_force = (v / 0.05).tanh() * src.brake_n_m / sp.wheel_radius_m;
        let front = -brake_force * self.params.brake_front_share;
        let rear = tyre_force - front;
        let tr = &self.params.traction;
        let (wf, wr) = tr.axle_loads_n(sp.mass_kg, sp.gravity_m_s2, u.road_grade_rad, a_v);
        let mu = tr.friction_coefficient;
        let (lim_f, lim_r) = (mu * wf.max(0.0), mu * wr.max(0.0));
        self.state.out = Outputs {
            engine_speed_rad_s: s.engine_speed_rad_s,
            mg1_speed_rad_s: ps.mg1_speed_rad_s(&s),
            mg2_speed_rad_s: ps.mg2_speed_rad_s(&s),
            ring_speed_rad_s: s.ring_speed_rad_s,
            engine_torque_n_m: src.engine_n_m,
            engine_torque_static_n_m: src.engine_static_n_m,
            mg1_torque_n_m: src.mg1.torque_n_m,
            mg2_torque_n_m: src.mg2.torque_n_m,
            brake_torque_n_m: src.brake_n_m,
            driveline_loss_torque_n_m: src.loss_n_m,
            grade_torque_mg2_n_m: src.grade_mg2_n_m,
            grade_torque_wheel_n_m: src.grade_wheel_n_m,
            wheel_speed_rad_s: ps.wheel_speed_rad_s(&s),
            driveline_twist_rad: s.twist_rad,
            driveline_shaft_torque_n_m: acc.shaft_torque_n_m,
            vehicle_speed_m_s: v,
            acceleration_m_s2: a_v,
            ring_acceleration_rad_s2: acc.ring_rad_s2,
            jerk_m_s3: jerk,
            jerk_numeric_m_s3: jerk_num,
            u: ps.relative_torque_rates(&real),
            fuel_rate_kg_s: src.fuel_kg_s,
            mg1_electrical_w: src.mg1.electrical_power_w,
            mg2_electrical_w: src.mg2.electrical_power_w,
            carrier_held: acc.carrier_held,
            carrier_hold_torque_n_m: acc.carrier_hold_torque_n_m,
            traction_limited: rear.abs() > lim_r || front.abs() > lim_f,
            rear_axle_force_n: rear,
            rear_axle_limit_n: lim_r,
            aero_drag_force_n: road.aero_n,
            rolling_resistance_force_n: road.rolling_n,
            grade_force_n: grade_force,
            rear_tyre_slip: self.state.rear_tyre_slip,
        };
        self.state.evaluated = true;
    }

    /// Outputs for the present state and inputs without advancing time (initialization, and after
    /// an input change at a communication point). Keeps the finite-difference history.
    pub fn refresh(&mut self, u: &Inputs) {
        if !self.state.evaluated {
            let u = self.with_grade_profile(u);
            self.evaluate(&u, 0.0);
        }
    }

    /// Means of jerk, jerk_numeric (m/s3) and U1-U3 (rad/s3) over the steps since the previous
    /// call: the numeric jerk is exactly `(a_now - a_then) / interval`, the U's are the source
    /// torque changes over the interval scaled as eqs. 17-19. With no step in between, the
    /// previous means.
    pub fn take_interval_means(&mut self) -> IntervalMeans {
        let m = self.state.interval_sums;
        let t = m[5];
        if t > 0.0 {
            self.state.interval_means = IntervalMeans {
                jerk_m_s3: m[0] / t,
                jerk_numeric_m_s3: m[1] / t,
                u: RelativeTorqueRates {
                    u1: m[2] / t,
                    u2: m[3] / t,
                    u3: m[4] / t,
                },
            };
            self.state.interval_sums = [0.0; 6];
        }
        self.state.interval_means
    }

    /// The inputs with the grade profile at the present distance added (the inputs themselves
    /// without the effect).
    fn with_grade_profile(&self, u: &Inputs) -> Inputs {
        match &self.params.effects.grade_profile {
            Some(g) => Inputs {
                road_grade_rad: (u.road_grade_rad + g.eval(self.state.distance_m))
                    .clamp(-MAX_GRADE_RAD, MAX_GRADE_RAD),
                ..*u
            },
            None => *u,
        }
    }

    /// Advances by `dt_s` (0 < dt_s <= internal step) with inputs `u` held (the grade profile
    /// is taken at the distance at the start of the step).
    pub fn step(&mut self, u: &Inputs, dt_s: f64) -> Result<(), String> {
        let u_now = self.with_grade_profile(u);
        if self.params.effects.tyre_slip.is_some() && self.state.evaluated {
            self.update_tyre_slip();
        }
        self.step_effective(&u_now, dt_s)?;
        let u_next = self.with_grade_profile(u);
        self.evaluate(&u_next, dt_s);
        let o = &self.state.out;
        let values = [
            o.jerk_m_s3,
            o.jerk_numeric_m_s3,
            o.u.u1,
            o.u.u2,
            o.u.u3,
            1.0,
        ];
        for (sum, x) in self.state.interval_sums.iter_mut().zip(values) {
            *sum += x * dt_s;
        }
        Ok(())
    }

    /// Effect tyre_slip: the driven tyres take the slip that transmits the rear axle force of
    /// the last evaluation, held over the coming step. The car's speed stays; the wheels, the
    /// ring and the machines geared to it move to `k v / R_t`, and the kinetic energy that
    /// moves is booked with the slip loss.
    fn update_tyre_slip(&mut self) {
        let Some(curve) = self.params.effects.tyre_slip else {
            return;
        };
        let out = &self.state.out;
        // The limit is mu W of the rear axle: the curve on a unit friction coefficient.
        let slip = curve.steady_slip(out.rear_axle_force_n, out.rear_axle_limit_n, 1.0);
        let v = out.vehicle_speed_m_s;
        // (No slip gives exactly 1.)
        let k_new = slip_factor(slip, v);
        let k_old = self.split.wheel_speed_factor();
        self.state.rear_tyre_slip = slip;
        if k_new == k_old {
            return;
        }
        let before = self.split.kinetic_energy_j(&self.state.split);
        let s = &mut self.state.split;
        let scale = k_new / k_old;
        s.ring_speed_rad_s *= scale;
        s.wheel_speed_rad_s *= scale;
        self.split.set_wheel_speed_factor(k_new);
        self.state.wheel_speed_excess = k_new - 1.0;
        let after = self.split.kinetic_energy_j(&self.state.split);
        self.state.energy.tyre_slip_loss_j += before - after;
        self.state.energy.kinetic_j = after;
    }

    /// The step proper with the effective inputs; leaves the outputs to the caller.
    fn step_effective(&mut self, u: &Inputs, dt_s: f64) -> Result<(), String> {
        if !(dt_s > 0.0 && dt_s <= self.params.internal_step_s * (1.0 + 1e-9)) {
            return Err(format!(
                "step {dt_s} s outside (0, internal_step = {} s]",
                self.params.internal_step_s
            ));
        }
        if !self.state.evaluated {
            self.evaluate(u, 0.0);
        }
        let s0 = self.state.split;
        let src = self.sources_memoised(&s0, u);
        let pin = Self::split_inputs(&src);
        let ps = &self.split;
        let sp = &self.params.split;
        // Electrical side: mean DC power of the step (torques held, speeds trapezoidal).
        let mut s1 = s0;
        let first = match &self.accel_memo {
            Some((k, a)) if *k == accel_key(ps, &s0, &pin) => Some(*a),
            _ => None,
        };
        let stop_loss_j = ps.step_from(&mut s1, &pin, dt_s, first).engine_stop_loss_j;
        if !(s1.engine_speed_rad_s.is_finite() && s1.ring_speed_rad_s.is_finite()) {
            return Err("non-finite speed".into());
        }
        let w_g = 0.5 * (ps.mg1_speed_rad_s(&s0) + ps.mg1_speed_rad_s(&s1));
        let w_m = 0.5 * (ps.mg2_speed_rad_s(&s0) + ps.mg2_speed_rad_s(&s1));
        let w_e = 0.5 * (s0.engine_speed_rad_s + s1.engine_speed_rad_s);
        let p_mg1 = self.mg1.electrical_power_w(w_g, src.mg1.torque_n_m);
        let p_mg2 = self.mg2.electrical_power_w(w_m, src.mg2.torque_n_m);
        let p_link = p_mg1 + p_mg2;
        let p_term = self.battery.terminal_power_for_link_w(p_link);
        let bo: BatteryOutput = self
            .battery
            .step_power(&mut self.state.battery, p_term, dt_s);
        // Mechanical bookkeeping (trapezoidal in the speeds; torques held).
        let wheel = |s: &PowerSplitState| ps.wheel_speed_rad_s(s);
        let (wr0, wr1) = (ps.load_ring_speed_rad_s(&s0), ps.load_ring_speed_rad_s(&s1));
        let (r0, r1) = (ps.resistance_at(wr0), ps.resistance_at(wr1));
        let (tf0, _) = r0.torque_n_m(0.0);
        let (tf1, _) = r1.torque_n_m(0.0);
        let (tb0, _) = r0.torque_n_m(pin.brake_torque_n_m);
        let (tb1, _) = r1.torque_n_m(pin.brake_torque_n_m);
        // The loss part of the friction-like torque (exactly T_f without it when there is none).
        let (tl0, tl1) = if src.loss_n_m > 0.0 {
            (r0.torque_n_m(src.loss_n_m).0, r1.torque_n_m(src.loss_n_m).0)
        } else {
            (tf0, tf1)
        };
        let (ww0, ww1) = (wheel(&s0), wheel(&s1));
        let v0 = ps.vehicle_speed_m_s(&s0);
        let v1 = ps.vehicle_speed_m_s(&s1);
        let dx = 0.5 * (v0 + v1) * dt_s;
        let e = &mut self.state.energy;
        e.fuel_j += src.fuel_kg_s * dt_s * self.params.fuel_lhv_j_kg;
        e.engine_work_j += src.engine_n_m * w_e * dt_s;
        e.mg1_work_j += src.mg1.torque_n_m * w_g * dt_s;
        e.mg2_work_j += src.mg2.torque_n_m * w_m * dt_s;
        e.mg_electrical_j += p_link * dt_s;
        e.battery_chemical_j += bo.chemical_power_w * dt_s;
        e.battery_terminal_j += bo.terminal_power_w * dt_s;
        e.electrical_shortfall_j +=
            (p_link - self.battery.link_power_for_terminal_w(bo.terminal_power_w)) * dt_s;
        e.resistance_j += 0.5 * (tf0 * ww0 + tf1 * ww1) * dt_s;
        e.brake_j += 0.5 * ((tb0 - tl0) * ww0 + (tb1 - tl1) * ww1) * dt_s;
        e.driveline_loss_j += 0.5 * ((tl0 - tf0) * ww0 + (tl1 - tf1) * ww1) * dt_s;
        e.grade_work_j += -src.grade_mg2_n_m * w_m * dt_s;
        if let Some(c) = sp.shaft_compliance {
            e.grade_work_j += src.grade_wheel_n_m * 0.5 * (ww0 + ww1) * dt_s;
            let slip = |s: &PowerSplitState| {
                s.ring_speed_rad_s / sp.final_drive_ratio - s.wheel_speed_rad_s
            };
            let (d0, d1) = (slip(&s0), slip(&s1));
            e.shaft_damping_j += c.damping_n_m_s_per_rad * 0.5 * (d0 * d0 + d1 * d1) * dt_s;
        }
        e.potential_j += sp.mass_kg * sp.gravity_m_s2 * u.road_grade_rad.sin() * dx;
        e.engine_stop_loss_j += stop_loss_j;
        e.kinetic_j = ps.kinetic_energy_j(&s1);
        if ps.wheel_speed_factor() != 1.0 {
            // The equations of motion conserve the inertial energy (k m v^2 / 2 for the car);
            // what it gains beyond the kinetic energy went through the slipping contact.
            let inertial = ps.inertial_energy_j(&s1) - ps.inertial_energy_j(&s0) + stop_loss_j;
            e.tyre_slip_loss_j += inertial - (e.kinetic_j - ps.kinetic_energy_j(&s0));
        }
        e.mechanical_residual_j = e.engine_work_j + e.mg1_work_j + e.mg2_work_j
            - (e.kinetic_j - self.state.initial_kinetic_j)
            - e.grade_work_j
            - e.resistance_j
            - e.brake_j
            - e.driveline_loss_j
            - e.shaft_damping_j
            - e.tyre_slip_loss_j
            - e.engine_stop_loss_j;
        if let Some(tau) = self.params.effects.engine_lag_time_constant_s {
            // Exact first-order response to the ANN torque held over the step.
            let t = &mut self.state.engine_lag_torque_n_m;
            *t += (src.engine_static_n_m - *t) * -(-dt_s / tau).exp_m1();
        }
        if self.params.effects.engine_compression_torque_n_m.is_some() {
            let period = std::f64::consts::TAU / COMPRESSIONS_PER_REVOLUTION;
            self.state.engine_crank_angle_rad =
                (self.state.engine_crank_angle_rad + w_e * dt_s).rem_euclid(period);
        }
        self.state.split = s1;
        self.state.distance_m += dx;
        self.state.fuel_used_kg += src.fuel_kg_s * dt_s;
        self.state.time_s += dt_s;
        self.state.battery_out = BatteryReport {
            current_a: bo.current_a,
            voltage_v: bo.terminal_voltage_v,
            limited: bo.limited,
        };
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ann::engine_cmd::SHIPPED_ENGINE_ANN;
    use crate::components::planetary::ShaftCompliance;

    fn ann() -> EngineAnn {
        EngineAnn::from_json_str(SHIPPED_ENGINE_ANN).unwrap()
    }

    fn lossless_params() -> Params {
        let mut p = Params::default();
        p.split
            .rolling_table_coefficient
            .iter_mut()
            .for_each(|c| *c = 0.0);
        p.split.aero_table_force_n.iter_mut().for_each(|c| *c = 0.0);
        for mg in [&mut p.mg1, &mut p.mg2] {
            mg.efficiency
                .iter_mut()
                .for_each(|row| row.iter_mut().for_each(|e| *e = 1.0));
            mg.min_efficiency = 1.0;
        }
        p.battery.converter_efficiency = 1.0;
        p
    }

    /// Smooth EVT drive: engine fuelled, MG1 generating, MG2 assisting, slowly varying.
    fn evt(t: f64) -> Inputs {
        Inputs {
            fuel_rate_command_kg_s: 0.006 + 0.002 * (1.3 * t).sin(),
            mg1_load: -0.4 - 0.1 * (2.1 * t).cos(),
            mg2_load: 0.3 + 0.2 * (0.7 * t).sin(),
            brake_pressure_pa: 0.0,
            road_grade_rad: 0.0,
        }
    }

    fn running(p: Params) -> PowerSplitBusPlant {
        let p = Params {
            initial_engine_speed_rad_s: 120.0,
            initial_vehicle_speed_m_s: 5.0,
            ..p
        };
        PowerSplitBusPlant::new(p, ann()).unwrap()
    }

    #[test]
    fn the_memoised_sources_give_the_steps_of_a_plant_that_recomputes_them() {
        // The effects that feed the sources on (lag, compression pulsation, losses; tyre slip
        // moves the state between steps, so the memo never hits with it),
        // inputs held over ten internal steps and then one of them changed (each in turn, as
        // an FMU host may set a single input), a stop and start of the fuel, and a state
        // restored from earlier: the plant with its memos must step exactly as one whose
        // memos are emptied before every step.
        let mut p = Params {
            initial_engine_speed_rad_s: 120.0,
            initial_vehicle_speed_m_s: 5.0,
            ..Params::default()
        };
        p.effects.engine_lag_time_constant_s = Some(0.2);
        p.effects.engine_compression_torque_n_m = Some(300.0);
        p.effects.driveline_losses = Some(DrivelineLosses {
            constant_n_m: 100.0,
            fraction: 0.03,
        });
        let mut memo = PowerSplitBusPlant::new(p.clone(), ann()).unwrap();
        let mut fresh = PowerSplitBusPlant::new(p, ann()).unwrap();
        let mut saved = None;
        let mut u = evt(0.0);
        for k in 0..3000 {
            if k % 10 == 0 {
                let b = (k / 10) as f64;
                match (k / 10) % 5 {
                    0 => u.fuel_rate_command_kg_s = 0.006 + 0.002 * b.sin(),
                    1 => u.mg1_load = -0.4 - 0.1 * b.cos(),
                    2 => u.mg2_load = 0.3 + 0.2 * (0.7 * b).sin(),
                    3 => u.brake_pressure_pa = 2e4 * (1.0 + b.sin()),
                    _ => u.road_grade_rad = 0.01 * b.sin(),
                }
                if (1200..1800).contains(&k) {
                    u.fuel_rate_command_kg_s = 0.0;
                }
            }
            if k == 1000 {
                saved = Some(memo.state().clone());
            }
            if k == 2000 {
                let s = saved.clone().unwrap();
                memo.set_state(s.clone());
                fresh.set_state(s);
            }
            fresh.sources_memo = None;
            fresh.ann_memo.set(None);
            fresh.accel_memo = None;
            memo.step(&u, 1e-3).unwrap();
            fresh.step(&u, 1e-3).unwrap();
            assert_eq!(memo.state(), fresh.state(), "step {k}");
        }
    }

    #[test]
    fn kinematic_constraint_holds_at_every_step() {
        let mut b = running(Params::default());
        let k1 = b.params().split.k1;
        for k in 0..3000 {
            let t = k as f64 * 1e-3;
            b.step(&evt(t), 1e-3).unwrap();
            let o = b.outputs();
            let c = (1.0 + k1) * o.engine_speed_rad_s - o.mg1_speed_rad_s - k1 * o.ring_speed_rad_s;
            let scale = o.engine_speed_rad_s.abs() + o.ring_speed_rad_s.abs();
            assert!(c.abs() <= 8.0 * f64::EPSILON * scale * (1.0 + k1), "{c}");
            let c2 = o.mg2_speed_rad_s - (1.0 + b.params().split.k2) * o.ring_speed_rad_s;
            assert!(c2.abs() <= 4.0 * f64::EPSILON * o.mg2_speed_rad_s.abs());
        }
    }

    #[test]
    fn power_balance_with_losses_off() {
        // Engine shaft power + DC power delivered to the machines = rate of change of the kinetic
        // energy, at every step (no resistance, MG efficiency 1, converter 1).
        let mut b = running(lossless_params());
        let mut worst = 0.0f64;
        for k in 0..3000 {
            let u = evt(k as f64 * 1e-3);
            b.step(&u, 1e-3).unwrap();
            let o = *b.outputs();
            let ps = b.split();
            let s = b.state().split;
            let m = ps.mass_matrix();
            let pin = PowerSplitInputs {
                engine_torque_n_m: o.engine_torque_n_m,
                mg1_torque_n_m: o.mg1_torque_n_m,
                mg2_torque_n_m: o.mg2_torque_n_m,
                brake_torque_n_m: 0.0,
                ..Default::default()
            };
            let a = ps.accelerations(&s, &pin);
            let x = nalgebra::Vector2::new(s.engine_speed_rad_s, s.ring_speed_rad_s);
            let de =
                (x.transpose() * m * nalgebra::Vector2::new(a.engine_rad_s2, a.ring_rad_s2))[0];
            let p_in = o.engine_torque_n_m * o.engine_speed_rad_s
                + o.mg1_electrical_w
                + o.mg2_electrical_w;
            let scale = (o.engine_torque_n_m * o.engine_speed_rad_s).abs()
                + o.mg1_electrical_w.abs()
                + o.mg2_electrical_w.abs();
            worst = worst.max((p_in - de).abs() / scale);
        }
        eprintln!("power balance: worst relative {worst}");
        assert!(worst < 1e-6, "power balance {worst}");
        // Integrated ledger: source work = kinetic energy change (residual of the quadrature only).
        let e = b.state().energy;
        let work = e.engine_work_j + e.mg1_work_j + e.mg2_work_j;
        assert!(
            e.mechanical_residual_j.abs() < 1e-6 * work.abs().max(e.kinetic_j),
            "{e:?}"
        );
        assert!((e.mg_electrical_j - e.mg1_work_j - e.mg2_work_j).abs() < 1e-6 * e.kinetic_j);
    }

    #[test]
    fn ev_launch_matches_hand_integration_of_eq13() {
        // Engine stopped, MG1 idle, MG2 at half load. With w_e = 0, T_g = 0, eq. (13) reduces to
        // (I'_o + i0 k1^2 I'_g) dw_r/dt = i0 (1 + k2) T_m(w_m) - T_f(w_r).
        let mut b = PowerSplitBusPlant::new(Params::default(), ann()).unwrap();
        let u = Inputs {
            mg2_load: 0.5,
            ..Default::default()
        };
        let n = 6000;
        for _ in 0..n {
            b.step(&u, 1e-3).unwrap();
            assert!(b.outputs().carrier_held);
            assert_eq!(b.outputs().engine_speed_rad_s, 0.0);
            assert_eq!(b.outputs().fuel_rate_kg_s, 0.0);
        }
        let p = b.params().split.clone();
        let ps = b.split();
        let mg2 = MgTable::bus_mg2();
        let i0 = p.final_drive_ratio;
        let lhs = ps.output_inertia() + i0 * p.k1 * p.k1 * ps.mg1_side_inertia();
        let f = |wr: f64| {
            let tm = mg2.torque_n_m((1.0 + p.k2) * wr, 0.5);
            (i0 * (1.0 + p.k2) * tm - ps.resistance_torque_n_m(wr, 0.0).0) / lhs
        };
        let (mut wr, h) = (0.0, 1e-4);
        for _ in 0..(n * 10) {
            let mid = wr + 0.5 * h * f(wr);
            wr += h * f(mid);
        }
        let got = b.outputs().ring_speed_rad_s;
        assert!((got - wr).abs() < 1e-4 * wr, "{got} vs {wr}");
        // 500 N m on MG2: 500 x 3.11 x 4.88 / 0.51 = 14.9 kN on ~12.4 t equivalent mass, about
        // 1.2 m/s2 before ~0.1 m/s2 of resistance; 6 s -> about 6.6 m/s.
        let v = b.outputs().vehicle_speed_m_s;
        assert!(v > 6.0 && v < 7.2, "{v}");
        eprintln!("EV launch: {got} rad/s vs hand {wr} rad/s, v = {v} m/s");
        assert!(b.soc() < 0.6 && b.state().battery_out.current_a > 0.0);
    }

    #[test]
    fn an_engine_driven_backwards_past_the_hold_comes_back_to_rest_and_is_held() {
        // At standstill MG1 at full generating load pushes the stopped carrier backwards with
        // (1 + k1) |T_g|, far beyond the hold; released, nothing but the engine's own friction
        // acts on it (about 7 s from -73 rad/s). Without that friction it would spin backwards
        // for ever, and without the stick speed creep at a few hundredths of a rad/s.
        let mut b = PowerSplitBusPlant::new(Params::default(), ann()).unwrap();
        let push = Inputs {
            mg1_load: -1.0,
            brake_pressure_pa: 8e5,
            ..Default::default()
        };
        for _ in 0..300 {
            b.step(&push, 1e-3).unwrap();
        }
        let pushed = b.outputs().engine_speed_rad_s;
        assert!(pushed < -5.0, "the hold must slip: {pushed} rad/s");
        let rest = Inputs {
            brake_pressure_pa: 8e5,
            ..Default::default()
        };
        for _ in 0..10_000 {
            b.step(&rest, 1e-3).unwrap();
            assert!(b.outputs().engine_speed_rad_s <= 0.0);
        }
        let o = b.outputs();
        assert_eq!(o.engine_speed_rad_s, 0.0, "pushed to {pushed} rad/s");
        assert!(o.carrier_held);
        // The stop is booked: what the ledger leaves is quadrature error.
        let e = &b.state().energy;
        assert!(e.engine_stop_loss_j > 0.1, "{e:?}");
        assert!(
            e.mechanical_residual_j.abs() < 1e-6 * e.mg1_work_j.abs(),
            "{e:?}"
        );
        for w in [1.0, 10.0, 55.0] {
            let drag = b.engine_torque_n_m(-w, 0.0);
            assert!(
                drag > 0.0 && drag == -b.engine_torque_n_m(w, 0.0),
                "{w}: {drag}"
            );
        }
    }

    #[test]
    fn unfuelled_engine_never_drives_and_the_ann_is_not_extrapolated() {
        let b = running(Params::default());
        let net = ann();
        let (lo, hi) = net.input_range();
        for we in [0.0, 100.0, hi[0], 2.0 * hi[0], 20.0 * hi[0]] {
            assert!(
                b.engine_torque_n_m(we, 0.0) <= 0.0,
                "no fuel, no drive torque at {we} rad/s"
            );
        }
        let f = 0.5 * (lo[1] + hi[1]);
        assert_eq!(b.engine_torque_n_m(3.0 * hi[0], f), net.predict(hi[0], f));
        assert_eq!(
            b.engine_torque_n_m(0.5 * hi[0], 10.0 * hi[1]),
            net.predict(0.5 * hi[0], hi[1])
        );
    }

    #[test]
    fn ann_inside_the_plant_equals_predict() {
        let mut b = running(Params::default());
        let net = ann();
        for k in 0..500 {
            b.step(&evt(k as f64 * 1e-3), 1e-3).unwrap();
            let o = b.outputs();
            assert!(o.fuel_rate_kg_s > 0.0);
            assert_eq!(
                o.engine_torque_n_m,
                net.predict(o.engine_speed_rad_s, o.fuel_rate_kg_s)
            );
        }
    }

    #[test]
    fn analytic_and_numeric_jerk_agree_on_smooth_inputs() {
        let mut b = running(Params::default());
        let mut checked = 0;
        let mut worst = 0.0f64;
        for k in 0..4000 {
            b.step(&evt(k as f64 * 1e-3), 1e-3).unwrap();
            let o = b.outputs();
            if k > 2 {
                assert!(!o.carrier_held);
                let err = (o.jerk_m_s3 - o.jerk_numeric_m_s3).abs();
                worst = worst.max(err / o.jerk_numeric_m_s3.abs().max(0.05));
                checked += 1;
            }
        }
        assert!(checked > 3000);
        eprintln!("jerk: worst relative mismatch {worst}");
        assert!(worst < 1e-2, "worst relative jerk mismatch {worst}");
        // A step of the MG2 load is a one-step spike of the same size in both.
        let u0 = evt(4.0);
        let u1 = Inputs {
            mg2_load: u0.mg2_load + 0.2,
            ..u0
        };
        b.step(&u1, 1e-3).unwrap();
        let o = b.outputs();
        assert!(o.jerk_m_s3 > 10.0, "{}", o.jerk_m_s3);
        assert!((o.jerk_m_s3 - o.jerk_numeric_m_s3).abs() < 1e-2 * o.jerk_m_s3);
        assert!(o.u.u2 > 0.0);
        // Interval means: the numeric one telescopes to the change of acceleration.
        let a0 = b.outputs().acceleration_m_s2;
        b.take_interval_means();
        for _ in 0..10 {
            b.step(&u0, 1e-3).unwrap();
        }
        let m = b.take_interval_means();
        let (j, jn) = (m.jerk_m_s3, m.jerk_numeric_m_s3);
        assert!(m.u.u2 < 0.0);
        let da = (b.outputs().acceleration_m_s2 - a0) / 0.01;
        assert!((jn - da).abs() < 1e-9 * da.abs().max(1.0), "{jn} vs {da}");
        assert!(
            jn < -10.0 && (j - jn).abs() < 1e-2 * jn.abs(),
            "{j} vs {jn}"
        );
        assert_eq!(b.take_interval_means(), m);
    }

    #[test]
    fn engine_start_stop_adds_the_compression_pulsation_while_unfired() {
        // MG1 cranks the stopped engine from EV drive at 5 m/s: unfired, the engine torque is
        // the mean (ANN) torque minus A sin(2 theta), theta the integrated crank angle; fired,
        // the mean torque alone. The ripple shows in the vehicle jerk.
        let a = 400.0;
        let p = Params {
            initial_vehicle_speed_m_s: 5.0,
            effects: BusEffects {
                engine_compression_torque_n_m: Some(a),
                ..Default::default()
            },
            ..Params::default()
        };
        let mut b = PowerSplitBusPlant::new(p.clone(), ann()).unwrap();
        let mut nominal = PowerSplitBusPlant::new(
            Params {
                effects: BusEffects::default(),
                ..p
            },
            ann(),
        )
        .unwrap();
        let crank = Inputs {
            mg1_load: 0.4,
            mg2_load: 0.2,
            ..Default::default()
        };
        let (mut theta, mut prev_we) = (0.0f64, 0.0f64);
        let (mut jerk_sq, mut jerk_sq_nominal, mut unfired) = (0.0, 0.0, 0);
        for k in 0..1200 {
            let fire = k >= 900;
            let u = Inputs {
                fuel_rate_command_kg_s: if fire { 0.004 } else { 0.0 },
                ..crank
            };
            b.step(&u, 1e-3).unwrap();
            nominal.step(&u, 1e-3).unwrap();
            let o = *b.outputs();
            let we = o.engine_speed_rad_s;
            theta += 0.5 * (prev_we + we) * 1e-3;
            prev_we = we;
            let mean = b.engine_torque_n_m(we, o.fuel_rate_kg_s);
            assert_eq!(o.engine_torque_static_n_m, mean);
            if o.fuel_rate_kg_s == 0.0 && we > 0.0 {
                let expected = mean - a * (2.0 * theta).sin();
                assert!(
                    (o.engine_torque_n_m - expected).abs() < 1e-6 * a,
                    "k {k}: {} vs {expected}",
                    o.engine_torque_n_m
                );
                unfired += 1;
                if k > 5 {
                    jerk_sq += o.jerk_numeric_m_s3.powi(2);
                    jerk_sq_nominal += nominal.outputs().jerk_numeric_m_s3.powi(2);
                }
            } else {
                assert_eq!(o.engine_torque_n_m, mean, "k {k}");
            }
        }
        assert!(unfired > 300, "{unfired} unfired steps");
        assert!(b.outputs().fuel_rate_kg_s > 0.0, "the engine fired");
        assert!(theta > 10.0, "the engine turned {theta} rad");
        // Ripple of +-400 N m on the carrier: the ring feels it through PG1.
        assert!(
            jerk_sq > 4.0 * jerk_sq_nominal,
            "{jerk_sq} vs {jerk_sq_nominal}"
        );
        let e = b.state().energy;
        assert!(e.mechanical_residual_j.abs() < 1e-6 * e.kinetic_j, "{e:?}");
    }

    #[test]
    fn driveline_compliance_rings_after_a_torque_step_and_the_ledger_closes() {
        // EVT drive at 5 m/s on a 2 % slope, then a step of MG2 load: rigid, the jerk is one
        // spike; compliant, the driveline's shuffle mode rings at about
        // sqrt(k (1/J_r + 1/J_w)) / 2 pi and decays. The analytic (wheel-equation) jerk agrees
        // with the differenced acceleration, and the mechanical ledger, with the spring energy
        // and the damper's dissipation, closes.
        let base = Params {
            initial_engine_speed_rad_s: 120.0,
            initial_vehicle_speed_m_s: 5.0,
            ..Params::default()
        };
        let mut p = base.clone();
        p.split.shaft_compliance = Some(ShaftCompliance {
            stiffness_n_m_per_rad: 1.0e5,
            damping_n_m_s_per_rad: 500.0,
        });
        let mut b = PowerSplitBusPlant::new(p, ann()).unwrap();
        let mut rigid = PowerSplitBusPlant::new(base, ann()).unwrap();
        let u0 = Inputs {
            fuel_rate_command_kg_s: 0.005,
            mg1_load: -0.35,
            mg2_load: 0.2,
            road_grade_rad: 0.02,
            ..Default::default()
        };
        let u1 = Inputs {
            mg2_load: 0.4,
            ..u0
        };
        let (mut worst, mut amplitude) = (0.0f64, 0.0f64);
        let mut sign_changes = 0;
        let mut last_sign = 0.0;
        let mut late_max = 0.0f64;
        for k in 0..3000 {
            let u = if k < 1000 { u0 } else { u1 };
            b.step(&u, 1e-3).unwrap();
            rigid.step(&u, 1e-3).unwrap();
            let o = b.outputs();
            assert!(!o.carrier_held);
            if k > 1005 {
                let (j, jn) = (o.jerk_m_s3, o.jerk_numeric_m_s3);
                worst = worst.max((j - jn).abs());
                amplitude = amplitude.max(jn.abs());
                let s = jn.signum();
                if s != last_sign && jn.abs() > 0.2 {
                    sign_changes += 1;
                    last_sign = s;
                }
                if k > 2500 {
                    late_max = late_max.max(jn.abs());
                }
            }
            let r = rigid.outputs();
            assert_eq!(r.driveline_twist_rad, 0.0);
            assert_eq!(r.wheel_speed_rad_s, r.ring_speed_rad_s / 4.88);
        }
        // The backward difference lags the instantaneous jerk by half a step: at ~34 rad/s
        // that is a mismatch of about 0.017 of the amplitude.
        assert!(
            worst < 0.03 * amplitude,
            "analytic vs numeric jerk: {worst} of {amplitude}"
        );
        // 1.5 s at ~5.4 Hz: several swings, decaying (zeta ~ 0.08: e^-(2 pi 5.4 0.08 1.5) ~ 2 %).
        assert!(sign_changes >= 8, "{sign_changes} swings");
        assert!(late_max < 1.0, "decayed: {late_max}");
        // The shaft carries the slope and the drive: twist k phi ~ shaft torque.
        let o = b.outputs();
        assert!(o.driveline_twist_rad > 0.0);
        assert!(
            (o.driveline_shaft_torque_n_m - 1.0e5 * o.driveline_twist_rad).abs()
                < 0.05 * o.driveline_shaft_torque_n_m
        );
        // The same mean motion as the rigid driveline.
        let (vc, vr) = (o.vehicle_speed_m_s, rigid.outputs().vehicle_speed_m_s);
        assert!((vc - vr).abs() < 0.01 * vr, "{vc} vs {vr}");
        let e = b.state().energy;
        assert!(e.shaft_damping_j > 0.0);
        let work = e.engine_work_j + e.mg1_work_j + e.mg2_work_j;
        assert!(e.mechanical_residual_j.abs() < 1e-5 * work.abs(), "{e:?}");
    }

    #[test]
    fn tyre_slip_turns_the_machines_faster_than_the_bus_and_the_ledger_closes() {
        // EVT drive at 5 m/s on a 2 % slope with a soft slip curve (B 5): the driven tyres
        // slip by the curve's slip for the rear axle force of the step before, the wheels,
        // ring and MG2 turn at v / (R_t (1 - s)), a braking phase turns them at v (1 - |s|) / R_t,
        // and the mechanical ledger, with the slip's loss, still closes.
        let base = Params {
            initial_engine_speed_rad_s: 120.0,
            initial_vehicle_speed_m_s: 5.0,
            ..Params::default()
        };
        let curve = SlipCurve {
            stiffness_b: 5.0,
            shape_c: 1.65,
        };
        let mut p = base.clone();
        p.effects.tyre_slip = Some(curve);
        let mut b = PowerSplitBusPlant::new(p, ann()).unwrap();
        let mut rigid = PowerSplitBusPlant::new(base, ann()).unwrap();
        let drive = Inputs {
            fuel_rate_command_kg_s: 0.005,
            mg1_load: -0.35,
            mg2_load: 0.4,
            road_grade_rad: 0.02,
            ..Default::default()
        };
        let brake = Inputs {
            mg2_load: -0.3,
            brake_pressure_pa: 2e5,
            ..drive
        };
        let (r_t, i0) = (0.51, 4.88);
        let (mut driving, mut braking) = (0, 0);
        for k in 0..4000 {
            let u = if k < 2500 { drive } else { brake };
            let before = *b.outputs();
            b.step(&u, 1e-3).unwrap();
            rigid.step(&u, 1e-3).unwrap();
            let o = b.outputs();
            // The slip of this step is the curve's for the force of the last one, by hand:
            // F / (mu W) = sin(C atan(B s)).
            let ratio = before.rear_axle_force_n / before.rear_axle_limit_n;
            if k > 0 && ratio.abs() < 0.9 {
                let s_hand = (ratio.asin() / 1.65).tan() / 5.0;
                assert!((o.rear_tyre_slip - s_hand).abs() < 1e-12, "k {k}");
            }
            let v = o.vehicle_speed_m_s;
            let s = o.rear_tyre_slip;
            let kin = if s * v > 0.0 {
                driving += 1;
                1.0 / (1.0 - s.abs())
            } else {
                braking += (s != 0.0) as usize;
                1.0 - s.abs()
            };
            let w = v * kin / r_t;
            assert!((o.wheel_speed_rad_s - w).abs() < 1e-9 * w.max(1.0), "k {k}");
            assert!(
                (o.ring_speed_rad_s - i0 * w).abs() < 1e-9 * w.max(1.0),
                "k {k}"
            );
        }
        assert!(driving > 2000 && braking > 1000, "{driving} {braking}");
        // A few per cent of slip under 2 % of grade and MG2's drive.
        let o = b.outputs();
        assert!(
            o.rear_tyre_slip < -0.005,
            "braking slip {}",
            o.rear_tyre_slip
        );
        // The same motion as rolling without slip, to within the slip's losses.
        let (vs, vr) = (o.vehicle_speed_m_s, rigid.outputs().vehicle_speed_m_s);
        assert!((vs - vr).abs() < 0.02 * vr, "{vs} vs {vr}");
        let e = b.state().energy;
        assert!(e.tyre_slip_loss_j > 0.0, "{e:?}");
        let work = e.engine_work_j + e.mg1_work_j + e.mg2_work_j;
        assert!(
            e.mechanical_residual_j.abs() < 1e-3 * e.tyre_slip_loss_j,
            "{e:?}"
        );
        assert!(e.mechanical_residual_j.abs() < 1e-5 * work.abs(), "{e:?}");
        // The slip state travels with the FMU state.
        let st = b.state().clone();
        let mut c = PowerSplitBusPlant::new(b.params().clone(), ann()).unwrap();
        c.set_state(st);
        b.step(&brake, 1e-3).unwrap();
        c.step(&brake, 1e-3).unwrap();
        assert_eq!(b.outputs(), c.outputs());
    }

    #[test]
    fn a_slip_curve_that_never_peaks_is_refused() {
        let mut p = Params::default();
        p.effects.tyre_slip = Some(SlipCurve {
            stiffness_b: 10.0,
            shape_c: 1.0,
        });
        assert!(PowerSplitBusPlant::new(p, ann()).is_err());
    }

    #[test]
    fn brake_grade_fuel_and_traction() {
        // Braking from 10 m/s on the level at 3 bar: deceleration ~ 0.06*3e5/0.51/12.3 t.
        let p = Params {
            initial_vehicle_speed_m_s: 10.0,
            ..Params::default()
        };
        let mut b = PowerSplitBusPlant::new(p, ann()).unwrap();
        let u = Inputs {
            brake_pressure_pa: 3e5,
            ..Default::default()
        };
        b.step(&u, 1e-3).unwrap();
        let a = b.outputs().acceleration_m_s2;
        assert!(a < -2.5 && a > -3.2, "{a}");
        assert!(!b.outputs().traction_limited);
        for _ in 0..5000 {
            b.step(&u, 1e-3).unwrap();
        }
        assert!(b.outputs().vehicle_speed_m_s.abs() < 0.1);
        assert!(b.state().energy.brake_j > 0.5 * 12000.0 * 100.0 * 0.9);
        // Full pressure at 10 m/s asks more than the tyres can give.
        let p = Params {
            initial_vehicle_speed_m_s: 10.0,
            ..Params::default()
        };
        let mut hard = PowerSplitBusPlant::new(p, ann()).unwrap();
        let full = Inputs {
            brake_pressure_pa: 1e6,
            ..Default::default()
        };
        hard.step(&full, 1e-3).unwrap();
        assert!(hard.outputs().traction_limited);
        // Uphill at rest with no brake the bus rolls back.
        let mut b = PowerSplitBusPlant::new(Params::default(), ann()).unwrap();
        let hill = Inputs {
            road_grade_rad: 0.05,
            ..Default::default()
        };
        for _ in 0..1000 {
            b.step(&hill, 1e-3).unwrap();
        }
        assert!(b.outputs().vehicle_speed_m_s < -0.3);
        assert!(b.state().energy.potential_j < 0.0);
        // Fuel: 0.006 kg/s for 1 s is 7.06 ml.
        let mut b = running(Params::default());
        let f = Inputs {
            fuel_rate_command_kg_s: 0.006,
            mg1_load: -0.3,
            ..Default::default()
        };
        // The injected fuel is the command unless the governor's droop trims it near the top
        // speed; the used volume is the integral of what was injected.
        let mut injected_kg = 0.0;
        for _ in 0..1000 {
            b.step(&f, 1e-3).unwrap();
            injected_kg += b.outputs().fuel_rate_kg_s * 1e-3;
            assert!(b.outputs().fuel_rate_kg_s <= 0.006 + 1e-15);
        }
        assert!(
            injected_kg > 0.5 * 0.006,
            "the engine is fuelled most of the time"
        );
        let expected_ml = injected_kg / 850.0 * 1e6;
        assert!(
            (b.fuel_used_ml() - expected_ml).abs() < 1e-3 * expected_ml,
            "{} vs {expected_ml}",
            b.fuel_used_ml()
        );
        assert!(
            b.state().energy.mechanical_residual_j.abs() < 1e-3 * b.state().energy.engine_work_j
        );
    }
}
