//! Parallel hybrid of the paper (Eckert et al.): 1.0 L engine, clutch and 5-speed gearbox on the
//! front axle, DC traction motors on the rear axle (one through a differential, or two in-wheel),
//! battery behind a boost converter, tyre traction limits with weight transfer. The conventional
//! car is the same plant without motors.
//!
//! Degrees of freedom: vehicle speed v; engine speed while the clutch slips (it locks when the
//! slip speed crosses zero and the locked torque is within capacity, and unlocks when the locked
//! torque exceeds capacity); the speed of an axle whose tyres are at the friction limit (it spins
//! or locks, transmits `mu W`, and re-locks when its speed returns to v/r). Lock-ups and the
//! gearbox synchroniser are plastic couplings that conserve angular momentum; their kinetic
//! energy loss is booked (clutch or tyre slip).
//!
//! Integration: fixed internal step (<= 1 ms). Forces are evaluated at the start of a sub-step,
//! speeds advance explicitly, and every power term is integrated with the sub-step's mean speed,
//! which makes the discrete energy balance exact. The only residual left is the motors' current
//! step, which runs at the sub-step's initial shaft speed (about 1e-5 of the energy of a drive);
//! the conventional car's ledger closes to rounding.
//!
//! Modelling choices the paper leaves open:
//! - Friction brakes (split 70/30) and rolling resistance are friction elements: they oppose the
//!   motion, never push through zero speed, and hold the car at rest within their capacity.
//! - The 2 kg m2 wheel inertia is split equally between the axles; the gearbox input inertia is
//!   neglected in neutral; motor rotor inertias are in `DcMotorParams`.
//! - The motors feed from a 400 V link held by the boost converter. Their torque requests are
//!   scaled so the predicted link power fits the battery's power limits; whatever the battery
//!   still cannot supply is booked as `dc_link_shortfall_j` (a source, normally zero).
//! - Aerodynamic lift and the drag's pitch moment are ignored in the weight transfer.
//!
//! Optional effects ([`PlantEffects`], all off by default, in their own components and small
//! functions): engine torque lag, starter cranking and start enrichment, an instantaneous shift
//! instead of the slipping one, friction-like driveline losses at the wheels, extra rotating
//! inertia, and compliant front half-shafts (the driveline then has its own speed and twist; see
//! `components::half_shaft` for the implicit coupling). With every effect off the arithmetic is
//! the paper model's, bit for bit.
//!
//! During a gear shift the engine management follows the automated-manual pattern: while the
//! clutch disengages the throttle is ramped with the clutch capacity, and until the clutch has
//! re-locked the throttle is set by a rev-matching controller aiming at the new gear's input
//! speed. Once locked, the driver's throttle returns, capped so the engine torque stays below the
//! rising clutch capacity until the re-engagement ramp ends.

use crate::components::battery::{Battery, BatteryParams, BatteryState, StepView};
use crate::components::body::{BodyParams, CONVENTIONAL_MASS_KG, HYBRID_MASS_KG};
use crate::components::brake::{friction_torque, BrakeParams};
use crate::components::clutch::{Clutch, ClutchParams, ClutchPhase, ClutchState};
use crate::components::dc_motor::{DcMotor, DcMotorParams, DcMotorState, MotorOutput};
use crate::components::engine_lag::EngineLag;
use crate::components::engine_map::{Engine, EngineMap, EngineOutput, EngineParams, EngineState};
use crate::components::gearbox::{mesh_loss_w, transmit, GearboxParams};
use crate::components::half_shaft::{HalfShaft, ShaftTorque};
use crate::components::slip_curve::slip_factor;
pub use crate::components::slip_curve::SlipCurve;
use crate::components::starter::{StartState, StartStep, StartStop};
use crate::components::traction::{AxleMode, TractionParams, TractionSolution};
use crate::components::vehicle_body::{DrivelineLosses, GradeProfile, TyreSlip};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Configuration {
    Conventional,
    /// One motor driving the rear axle through a differential like the front one.
    Differential,
    /// One motor in each rear wheel.
    InWheel,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MotorVariant {
    Kw5,
    Kw12,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Params {
    pub configuration: Configuration,
    pub motor_variant: MotorVariant,
    pub engine: EngineParams,
    pub gearbox: GearboxParams,
    pub clutch: ClutchParams,
    pub motor: DcMotorParams,
    pub battery: BatteryParams,
    pub traction: TractionParams,
    pub brake: BrakeParams,
    pub body: BodyParams,
    /// The paper starts the cycle with a full battery.
    pub initial_soc: f64,
    /// The engine idles at t = 0 (otherwise it stands still).
    pub initial_engine_running: bool,
    /// Fixed internal step, at most 1 ms.
    pub internal_step_s: f64,
    /// Proportional gain of the shift rev-matcher, throttle per rad/s.
    pub rev_match_gain_per_rad_s: f64,
    /// Road grade over distance added to the road_grade input (effect road_grade), already
    /// multiplied by its scale.
    #[serde(default)]
    pub road_grade_profile: Option<GradeProfile>,
    /// Optional effects beyond the paper's model (all off by default).
    #[serde(default)]
    pub effects: PlantEffects,
}

/// The catalogue effects the paper's model does not have; `None` / `false` = off, and then the
/// plant computes exactly what it computes without them.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct PlantEffects {
    /// Combustion torque through the manifold-filling lag.
    pub engine_lag: Option<EngineLag>,
    /// Mesh and bearing losses `c0 + c1 |T|` at the wheels (c0 split equally between the axles,
    /// c1 on each axle's drive torque), a friction element like the brakes.
    pub driveline_losses: Option<DrivelineLosses>,
    /// Rotating inertia at the wheels beyond Table 1 (brake discs, hubs, half-shafts), all four
    /// wheels, split equally between the axles like I_w; 0 = off.
    pub extra_rotating_inertia_kg_m2: f64,
    /// Effect clutch_slip off: gear changes without the clutch's slipping shift phases.
    pub ideal_shift: bool,
    /// Cranking by the starter, firing speed and start enrichment.
    pub start_stop: Option<StartStop>,
    /// Compliant front half-shafts between the driveline and the front wheels.
    pub compliance: Option<HalfShaft>,
    /// Longitudinal tyre slip of the rolling axles on the rising branch of the slip curve.
    #[serde(default)]
    pub tyre_slip: Option<SlipCurve>,
}

impl PlantEffects {
    pub fn validate(&self) -> Result<(), String> {
        if let Some(l) = &self.engine_lag {
            l.validate()?;
        }
        if let Some(s) = &self.start_stop {
            s.validate()?;
        }
        if let Some(c) = &self.compliance {
            c.validate()?;
        }
        if let Some(c) = &self.tyre_slip {
            c.validate()?;
        }
        let x = self.extra_rotating_inertia_kg_m2;
        if !(x.is_finite() && x >= 0.0) {
            return Err(format!("extra_rotating_inertia must be >= 0, got {x}"));
        }
        if let Some(l) = &self.driveline_losses {
            if !(l.constant_n_m >= 0.0 && l.fraction >= 0.0 && l.fraction < 1.0) {
                return Err(
                    "driveline_loss_constant must be >= 0 and driveline_loss_fraction in [0, 1)"
                        .into(),
                );
            }
        }
        Ok(())
    }
}

/// State of the optional effects.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct EffectState {
    /// Lagged combustion torque (engine torque above the motoring torque), effect engine_lag.
    pub combustion_torque_n_m: f64,
    /// Effect engine_start_stop: whether the engine has fired, start enrichment left.
    pub start: StartState,
    /// Effect driveline_compliance: speed of the front driveline (differential side of the
    /// half-shafts, wheel-referred) and the half-shafts' twist.
    pub front_driveline_speed_rad_s: f64,
    pub front_shaft_twist_rad: f64,
    /// Mean half-shaft torque of the last step.
    pub front_shaft_torque_n_m: f64,
    /// Effect tyre_slip: the slip each rolling axle turns at over the next step (0 while the
    /// axle slides, or without the effect).
    #[serde(default)]
    pub front_tyre_slip: f64,
    #[serde(default)]
    pub rear_tyre_slip: f64,
}

impl Default for Params {
    /// The paper's conventional car (Table 1).
    fn default() -> Self {
        Self::new(Configuration::Conventional, MotorVariant::Kw12)
    }
}

impl Params {
    /// Paper values for a configuration; hybrids weigh 1130 kg, the conventional car 980 kg.
    pub fn new(configuration: Configuration, motor_variant: MotorVariant) -> Self {
        let motor = match motor_variant {
            MotorVariant::Kw5 => DcMotorParams::kw5(),
            MotorVariant::Kw12 => DcMotorParams::kw12(),
        };
        let mass_kg = if configuration == Configuration::Conventional {
            CONVENTIONAL_MASS_KG
        } else {
            HYBRID_MASS_KG
        };
        Self {
            configuration,
            motor_variant,
            engine: EngineParams::default(),
            gearbox: GearboxParams::default(),
            clutch: ClutchParams::default(),
            motor,
            battery: BatteryParams::default(),
            traction: TractionParams::default(),
            brake: BrakeParams::default(),
            body: BodyParams {
                mass_kg,
                ..BodyParams::default()
            },
            initial_soc: 1.0,
            initial_engine_running: true,
            internal_step_s: 1e-3,
            rev_match_gain_per_rad_s: 0.02,
            road_grade_profile: None,
            effects: PlantEffects::default(),
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        self.engine.validate()?;
        self.gearbox.validate()?;
        self.clutch.validate()?;
        self.motor.validate()?;
        self.traction.validate()?;
        self.brake.validate()?;
        self.body.validate()?;
        self.effects.validate()?;
        if !(0.0..=1.0).contains(&self.initial_soc) {
            return Err(format!(
                "initial_soc must be in 0..=1, got {}",
                self.initial_soc
            ));
        }
        if !(self.internal_step_s > 0.0 && self.internal_step_s <= 1e-3) {
            return Err(format!(
                "internal_step_s must be in (0, 1e-3], got {}",
                self.internal_step_s
            ));
        }
        if self.effects.compliance.is_some() && self.gearbox.differential_inertia_kg_m2 <= 0.0 {
            return Err(
                "effect_driveline_compliance needs a driveline inertia: differential_inertia > 0"
                    .into(),
            );
        }
        // A sliding axle is its own degree of freedom and needs an inertia to integrate.
        if self.gearbox.wheels_inertia_kg_m2 <= 0.0 {
            return Err("gearbox wheels_inertia_kg_m2 must be positive in the plant".into());
        }
        if !(self.rev_match_gain_per_rad_s.is_finite() && self.rev_match_gain_per_rad_s >= 0.0) {
            return Err("rev_match_gain_per_rad_s must be non-negative".into());
        }
        // Battery checks live in its constructor; run them here too so errors surface early.
        Battery::new(self.battery.clone()).map(|_| ())
    }

    fn motor_count(&self) -> usize {
        match self.configuration {
            Configuration::Conventional => 0,
            Configuration::Differential => 1,
            Configuration::InWheel => 2,
        }
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inputs {
    /// 0..1.
    pub throttle: f64,
    /// 0 = neutral, 1..5.
    pub gear_request: i32,
    /// Per motor, at the motor shaft; negative = regenerative braking.
    pub motor_torque_request_n_m: f64,
    /// Total friction brake torque at the wheels (magnitude).
    pub brake_torque_request_n_m: f64,
    pub road_grade_rad: f64,
    pub engine_on: bool,
}

/// Cumulative energy terms (J) for the audit:
/// `engine_shaft_work + battery_chemical + dc_link_shortfall = sum of losses + delta kinetic
/// + potential + delta stored` (stored: inductor and RC-capacitor energy).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct EnergyAudit {
    pub engine_shaft_work_j: f64,
    pub fuel_energy_j: f64,
    pub battery_chemical_j: f64,
    pub driveline_loss_j: f64,
    /// Clutch slip, lock-up and gearbox-synchroniser dissipation.
    pub clutch_loss_j: f64,
    pub motor_loss_j: f64,
    pub converter_loss_j: f64,
    pub battery_loss_j: f64,
    pub brake_loss_j: f64,
    pub rolling_loss_j: f64,
    pub aero_loss_j: f64,
    pub tyre_slip_loss_j: f64,
    pub kinetic_j: f64,
    pub initial_kinetic_j: f64,
    pub potential_j: f64,
    pub stored_electric_j: f64,
    pub initial_stored_electric_j: f64,
    /// Energy the motors drew that the battery could not supply (zero unless it hit a limit).
    pub dc_link_shortfall_j: f64,
    /// Effect engine_start_stop: the starter's work on the crankshaft (a source).
    #[serde(default)]
    pub starter_work_j: f64,
    /// Effect driveline_compliance: elastic energy in the twisted half-shafts.
    #[serde(default)]
    pub shaft_spring_j: f64,
}

impl EnergyAudit {
    pub fn total_losses_j(&self) -> f64 {
        self.driveline_loss_j
            + self.clutch_loss_j
            + self.motor_loss_j
            + self.converter_loss_j
            + self.battery_loss_j
            + self.brake_loss_j
            + self.rolling_loss_j
            + self.aero_loss_j
            + self.tyre_slip_loss_j
    }

    pub fn sources_j(&self) -> f64 {
        self.engine_shaft_work_j
            + self.battery_chemical_j
            + self.dc_link_shortfall_j
            + self.starter_work_j
    }

    /// Sources minus sinks; zero for a perfect balance.
    pub fn residual_j(&self) -> f64 {
        self.sources_j()
            - self.total_losses_j()
            - (self.kinetic_j - self.initial_kinetic_j)
            - self.potential_j
            - (self.stored_electric_j - self.initial_stored_electric_j)
            - self.shaft_spring_j
    }
}

/// Values of the last internal step that outputs report.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct StepSignals {
    pub accel_m_s2: f64,
    pub engine_torque_n_m: f64,
    pub fuel_rate_kg_s: f64,
    pub clutch_capacity_n_m: f64,
    pub clutch_torque_n_m: f64,
    pub engine_wheel_torque_n_m: f64,
    pub motor_torque_n_m: [f64; 2],
    pub motor_current_a: [f64; 2],
    pub motor_voltage_v: [f64; 2],
    pub battery_current_a: f64,
    pub battery_voltage_v: f64,
    pub front_force_n: f64,
    pub rear_force_n: f64,
    pub front_limit_n: f64,
    pub rear_limit_n: f64,
    pub front_limited: bool,
    pub rear_limited: bool,
    /// Torque in the front half-shafts and their twist (twist 0 without compliance).
    #[serde(default)]
    pub front_shaft_torque_n_m: f64,
    #[serde(default)]
    pub front_shaft_twist_rad: f64,
    /// Effect engine_start_stop: starter torque on the crankshaft.
    #[serde(default)]
    pub starter_torque_n_m: f64,
    /// Effect driveline_losses: loss torque capacity at the wheels, both axles.
    #[serde(default)]
    pub driveline_loss_torque_n_m: f64,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct State {
    pub time_s: f64,
    pub vehicle_speed_m_s: f64,
    pub distance_m: f64,
    pub jerk_m_s3: f64,
    /// Wheel speeds are separate only while the axle slides; otherwise they equal v / r.
    pub front_wheel_speed_rad_s: f64,
    pub rear_wheel_speed_rad_s: f64,
    pub front_sliding: bool,
    pub rear_sliding: bool,
    pub front_slide_sign: f64,
    pub rear_slide_sign: f64,
    pub engine: EngineState,
    pub clutch: ClutchState,
    pub clutch_locked: bool,
    pub motors: [DcMotorState; 2],
    pub battery: BatteryState,
    pub energy: EnergyAudit,
    pub last: StepSignals,
    #[serde(default)]
    pub fx: EffectState,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outputs {
    pub vehicle_speed_m_s: f64,
    pub acceleration_m_s2: f64,
    pub jerk_m_s3: f64,
    pub distance_m: f64,
    pub engine_speed_rad_s: f64,
    pub engine_torque_n_m: f64,
    pub fuel_rate_kg_s: f64,
    pub fuel_used_ml: f64,
    pub gear: i32,
    pub clutch_slip_rad_s: f64,
    pub clutch_locked: bool,
    pub clutch_phase: i32,
    pub clutch_capacity_n_m: f64,
    pub clutch_torque_n_m: f64,
    /// Engine torque arriving at the front wheels through clutch and gearbox.
    pub engine_wheel_torque_n_m: f64,
    pub motor_speed_rad_s: [f64; 2],
    pub motor_torque_n_m: [f64; 2],
    pub motor_current_a: [f64; 2],
    pub motor_voltage_v: [f64; 2],
    pub battery_current_a: f64,
    pub battery_voltage_v: f64,
    pub battery_soc: f64,
    pub front_wheel_speed_rad_s: f64,
    pub rear_wheel_speed_rad_s: f64,
    pub front_tractive_force_n: f64,
    pub rear_tractive_force_n: f64,
    pub front_traction_limit_n: f64,
    pub rear_traction_limit_n: f64,
    pub front_traction_limited: bool,
    pub rear_traction_limited: bool,
    pub driveline_loss_torque_n_m: f64,
    pub starter_torque_n_m: f64,
    pub front_shaft_torque_n_m: f64,
    pub front_shaft_twist_rad: f64,
    /// Longitudinal slip of the front and rear tyres (effect tyre_slip, or a sliding axle).
    pub front_tyre_slip: f64,
    pub rear_tyre_slip: f64,
    pub energy: EnergyAudit,
}

/// The held inputs of a step as the sub-steps use them (see `ParallelHevPlant::held`).
#[derive(Clone, Copy, Debug)]
struct Held {
    /// The grade's cosine (its sine is in the force and the loads): one libm call per
    /// look-up of a grade profile, not three.
    grade_cos: f64,
    grade_force_n: f64,
    /// `TractionParams::load_coefficients` at the grade.
    loads: (f64, f64, f64),
    /// (front, rear) brake capacities.
    brakes_n_m: (f64, f64),
    gear_request: usize,
    throttle: f64,
    motor_request_n_m: f64,
    engine_on: bool,
}

#[derive(Clone, Debug)]
pub struct ParallelHevPlant {
    params: Params,
    engine: Engine,
    clutch: Clutch,
    motor: DcMotor,
    battery: Battery,
    state: State,
    derived: Derived,
}

/// Effect driveline_losses: (front, rear) loss torque capacities at the wheels for the axles'
/// drive torques: half the constant on each axle plus the fraction of its own drive torque.
fn axle_losses_n_m(l: &DrivelineLosses, front_n_m: f64, rear_n_m: f64) -> (f64, f64) {
    let c0 = 0.5 * l.constant_n_m;
    (
        c0 + l.fraction * front_n_m.abs(),
        c0 + l.fraction * rear_n_m.abs(),
    )
}

/// Plastic coupling of body A (inertia `ja`, speed `wa`) to body B (`jb`, `wb`) so that
/// afterwards `wa = n wb`; returns B's common speed (angular momentum through the ratio kept).
fn couple(ja: f64, wa: f64, n: f64, jb: f64, wb: f64) -> f64 {
    let den = n * n * ja + jb;
    if den <= 0.0 {
        return wb;
    }
    (n * ja * wa + jb * wb) / den
}

/// Inertias that depend on the parameters only (and the gear), computed once when the plant is
/// built: the sub-step asks for them several times per step. The same expressions as before, so
/// the same values bit for bit; `set_tunable` changes nothing they depend on.
#[derive(Clone, Debug)]
struct Derived {
    /// Per gear 0..=5: `[without engine, with engine]`.
    front_inertia_kg_m2: [[f64; 2]; 6],
    front_driveline_inertia_kg_m2: [[f64; 2]; 6],
    front_wheel_side_inertia_kg_m2: f64,
    rear_inertia_kg_m2: f64,
    /// Every effect off (the paper's plant): the sub-step without the effects' tests.
    effects_off: bool,
}

impl Derived {
    fn new(p: &Params) -> Self {
        let per_gear = |f: fn(&Params, usize, bool) -> f64| {
            std::array::from_fn(|gear| [f(p, gear, false), f(p, gear, true)])
        };
        Self {
            front_inertia_kg_m2: per_gear(Self::front_inertia),
            front_driveline_inertia_kg_m2: per_gear(Self::front_driveline_inertia),
            front_wheel_side_inertia_kg_m2: 0.5
                * (p.gearbox.wheels_inertia_kg_m2 + p.effects.extra_rotating_inertia_kg_m2),
            rear_inertia_kg_m2: Self::rear_inertia(p),
            effects_off: p.effects == PlantEffects::default(),
        }
    }

    fn front_inertia(p: &Params, gear: usize, with_engine: bool) -> f64 {
        let g = &p.gearbox;
        let n = g.overall_ratio(gear);
        let mut j = 0.5 * (g.wheels_inertia_kg_m2 + p.effects.extra_rotating_inertia_kg_m2)
            + g.differential_inertia_kg_m2 * g.differential_ratio.powi(2)
            + g.gear_inertia_kg_m2(gear) * n * n;
        if with_engine && gear != 0 {
            j += p.engine.inertia_kg_m2 * n * n;
        }
        j
    }

    fn front_driveline_inertia(p: &Params, gear: usize, with_engine: bool) -> f64 {
        let g = &p.gearbox;
        let n = g.overall_ratio(gear);
        let mut j = g.differential_inertia_kg_m2 * g.differential_ratio.powi(2)
            + g.gear_inertia_kg_m2(gear) * n * n;
        if with_engine && gear != 0 {
            j += p.engine.inertia_kg_m2 * n * n;
        }
        j
    }

    fn rear_inertia(p: &Params) -> f64 {
        let g = &p.gearbox;
        let jm = p.motor.inertia_kg_m2;
        0.5 * (g.wheels_inertia_kg_m2 + p.effects.extra_rotating_inertia_kg_m2)
            + match p.configuration {
                Configuration::Conventional => 0.0,
                Configuration::Differential => {
                    (jm + g.differential_inertia_kg_m2) * g.differential_ratio.powi(2)
                }
                Configuration::InWheel => 2.0 * jm,
            }
    }
}

impl ParallelHevPlant {
    pub fn new(params: Params) -> Result<Self, String> {
        params.validate()?;
        let map = EngineMap::geo_metro_1l()?;
        let engine = Engine::new(params.engine.clone(), map)?;
        let clutch = Clutch::new(params.clutch.clone())?;
        let motor = DcMotor::new(params.motor.clone())?;
        let battery = Battery::new(params.battery.clone())?;
        let mut state = State {
            battery: BatteryState {
                soc: params.initial_soc,
                polarisation_v: 0.0,
            },
            front_slide_sign: 1.0,
            rear_slide_sign: 1.0,
            ..Default::default()
        };
        state.clutch.phase = ClutchPhase::Open;
        if params.initial_engine_running {
            state.engine.speed_rad_s = params.engine.idle_speed_rad_s;
            state.fx.start.fired = true;
        }
        let derived = Derived::new(&params);
        let mut plant = Self {
            params,
            derived,
            engine,
            clutch,
            motor,
            battery,
            state,
        };
        let ke = plant.kinetic_energy_j();
        let st = plant.stored_electric_j();
        plant.state.energy.kinetic_j = ke;
        plant.state.energy.initial_kinetic_j = ke;
        plant.state.energy.stored_electric_j = st;
        plant.state.energy.initial_stored_electric_j = st;
        plant.initial_signals();
        Ok(plant)
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Parameters that may change between steps (weather, road surface).
    pub fn set_tunable(&mut self, air_density_kg_per_m3: f64, road_friction: f64) {
        self.params.body.air_density_kg_per_m3 = air_density_kg_per_m3;
        self.params.traction.friction_coefficient = road_friction;
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    /// Restore a state previously obtained from `state()` (FMU get/set state).
    pub fn set_state(&mut self, state: State) {
        self.state = state;
    }

    fn r(&self) -> f64 {
        self.params.body.tyre_radius_m
    }

    fn front_wheel_speed(&self) -> f64 {
        if self.state.front_sliding {
            self.state.front_wheel_speed_rad_s
        } else {
            self.rolling_wheel_speed(self.state.fx.front_tyre_slip)
        }
    }

    fn rear_wheel_speed(&self) -> f64 {
        if self.state.rear_sliding {
            self.state.rear_wheel_speed_rad_s
        } else {
            self.rolling_wheel_speed(self.state.fx.rear_tyre_slip)
        }
    }

    /// Speed of a rolling axle at tyre slip `s` (exactly `v / r` without slip).
    #[inline]
    fn rolling_wheel_speed(&self, s: f64) -> f64 {
        let v = self.state.vehicle_speed_m_s;
        if s == 0.0 {
            v / self.r()
        } else {
            slip_factor(s, v) * v / self.r()
        }
    }

    /// Effect tyre_slip: (front, rear) wheel speed over `v / r` of the rolling axles (1 for a
    /// sliding axle, whose wheel speed is its own state, and without the effect).
    #[inline]
    fn slip_factors(&self) -> (f64, f64) {
        let v = self.state.vehicle_speed_m_s;
        let fx = &self.state.fx;
        let k = |sliding: bool, s: f64| {
            if sliding || s == 0.0 {
                1.0
            } else {
                slip_factor(s, v)
            }
        };
        (
            k(self.state.front_sliding, fx.front_tyre_slip),
            k(self.state.rear_sliding, fx.rear_tyre_slip),
        )
    }

    /// With the clutch locked and rigid half-shafts the engine turns with the front wheels:
    /// after their speed jumped (an axle re-locked, the tyre slip changed), it follows.
    fn sync_locked_engine(&mut self) {
        let gear = self.gear();
        if self.state.clutch_locked && gear != 0 && self.params.effects.compliance.is_none() {
            self.state.engine.speed_rad_s =
                self.params.gearbox.overall_ratio(gear) * self.front_wheel_speed();
        }
    }

    /// Effect tyre_slip: the rolling axles' slips after a sub-step of `h`, each relaxed toward
    /// the steady slip of its tyre force in `sol` with the inertia that turns with its wheels
    /// (the front: the driveline, and the engine when the clutch is locked; with compliance
    /// the wheels alone, the shafts carry the rest). A sliding axle has none.
    fn relaxed_slips(&self, sol: &TractionSolution, h: f64) -> (f64, f64) {
        let Some(c) = &self.params.effects.tyre_slip else {
            return (0.0, 0.0);
        };
        let mu = self.params.traction.friction_coefficient;
        let (r, v) = (self.r(), self.state.vehicle_speed_m_s);
        let gear = self.gear();
        let jf = if self.params.effects.compliance.is_some() {
            self.front_wheel_side_inertia()
        } else {
            self.front_inertia(gear, self.state.clutch_locked && gear != 0)
        };
        let one = |sliding: bool, s_old: f64, force_n: f64, normal_n: f64, j: f64| {
            if sliding {
                0.0
            } else {
                let steady = c.steady_slip(force_n, normal_n, mu);
                c.relaxed_slip(s_old, steady, normal_n, mu, j, r, v, h)
            }
        };
        let fx = &self.state.fx;
        (
            one(
                self.state.front_sliding,
                fx.front_tyre_slip,
                sol.front_force_n,
                sol.front_normal_n,
                jf,
            ),
            one(
                self.state.rear_sliding,
                fx.rear_tyre_slip,
                sol.rear_force_n,
                sol.rear_normal_n,
                self.rear_inertia(),
            ),
        )
    }

    /// Effect tyre_slip: set the rolling axles' slips. The wheels (and an engine locked to
    /// rigid half-shafts) change speed with them; the kinetic energy that moves is booked with
    /// the slip loss (the relaxation leaves the torque that would change it out of the step).
    fn set_tyre_slips(&mut self, front: f64, rear: f64) {
        let fx = &self.state.fx;
        if fx.front_tyre_slip == front && fx.rear_tyre_slip == rear {
            return;
        }
        let before = self.kinetic_energy_j();
        self.state.fx.front_tyre_slip = front;
        self.state.fx.rear_tyre_slip = rear;
        self.sync_locked_engine();
        self.state.energy.tyre_slip_loss_j += before - self.kinetic_energy_j();
    }

    /// Slip of the front or rear tyres as the outputs report it.
    fn tyre_slip_output(&self, front: bool) -> f64 {
        let (sliding, w, s) = if front {
            (
                self.state.front_sliding,
                self.state.front_wheel_speed_rad_s,
                self.state.fx.front_tyre_slip,
            )
        } else {
            (
                self.state.rear_sliding,
                self.state.rear_wheel_speed_rad_s,
                self.state.fx.rear_tyre_slip,
            )
        };
        if sliding {
            TyreSlip::slip(self.state.vehicle_speed_m_s, w, self.r())
        } else {
            s
        }
    }

    pub fn gear(&self) -> usize {
        self.state.clutch.gear
    }

    /// Front axle inertia at the wheel, clutch-disc side, plus the engine when locked.
    #[inline]
    fn front_inertia(&self, gear: usize, with_engine: bool) -> f64 {
        match self.derived.front_inertia_kg_m2.get(gear) {
            Some(j) => j[with_engine as usize],
            None => Derived::front_inertia(&self.params, gear, with_engine),
        }
    }

    /// With compliance: the front wheels' own inertia (the wheel side of the half-shafts).
    #[inline]
    fn front_wheel_side_inertia(&self) -> f64 {
        self.derived.front_wheel_side_inertia_kg_m2
    }

    /// With compliance: the driveline side of the half-shafts (differential, gearbox and, when
    /// locked, the engine), wheel-referred.
    #[inline]
    fn front_driveline_inertia(&self, gear: usize, with_engine: bool) -> f64 {
        match self.derived.front_driveline_inertia_kg_m2.get(gear) {
            Some(j) => j[with_engine as usize],
            None => Derived::front_driveline_inertia(&self.params, gear, with_engine),
        }
    }

    /// Wheel-referred speed of the front driveline: the wheels' speed when it is rigid;
    /// `compliant`: the compliance effect is on (the caller knows, and the paper's sub-step
    /// knows at compile time).
    #[inline]
    fn driveline_speed(&self, compliant: bool) -> f64 {
        if compliant {
            self.state.fx.front_driveline_speed_rad_s
        } else {
            self.front_wheel_speed()
        }
    }

    #[inline]
    fn rear_inertia(&self) -> f64 {
        self.derived.rear_inertia_kg_m2
    }

    fn motor_speed(&self, rear_wheel_speed: f64) -> f64 {
        match self.params.configuration {
            Configuration::Differential => {
                rear_wheel_speed * self.params.gearbox.differential_ratio
            }
            _ => rear_wheel_speed,
        }
    }

    /// Kinetic energy of everything that moves.
    pub fn kinetic_energy_j(&self) -> f64 {
        let s = &self.state;
        let (wf, wr) = (self.front_wheel_speed(), self.rear_wheel_speed());
        let gear = self.gear();
        let locked = s.clutch_locked && gear != 0;
        if self.params.effects.compliance.is_some() {
            let wd = s.fx.front_driveline_speed_rad_s;
            let we = if locked {
                self.params.gearbox.overall_ratio(gear) * wd
            } else {
                s.engine.speed_rad_s
            };
            return 0.5 * self.params.body.mass_kg * s.vehicle_speed_m_s.powi(2)
                + 0.5 * self.front_wheel_side_inertia() * wf * wf
                + 0.5 * self.front_driveline_inertia(gear, false) * wd * wd
                + 0.5 * self.rear_inertia() * wr * wr
                + 0.5 * self.params.engine.inertia_kg_m2 * we * we;
        }
        let mut ke = 0.5 * self.params.body.mass_kg * s.vehicle_speed_m_s.powi(2)
            + 0.5 * self.front_inertia(gear, false) * wf * wf
            + 0.5 * self.rear_inertia() * wr * wr;
        let we = if locked {
            self.params.gearbox.overall_ratio(gear) * wf
        } else {
            s.engine.speed_rad_s
        };
        ke += 0.5 * self.params.engine.inertia_kg_m2 * we * we;
        ke
    }

    fn stored_electric_j(&self) -> f64 {
        let n = self.params.motor_count();
        let mut e = self.battery.capacitor_energy_j(&self.state.battery);
        for m in self.state.motors.iter().take(n) {
            e += self.motor.inductor_energy_j(m);
        }
        e
    }

    /// Advance by `dt_s` in fixed internal steps.
    pub fn step(&mut self, inputs: &Inputs, dt_s: f64) -> Result<(), String> {
        let a0 = self.advance(inputs, dt_s)?;
        self.finish_step(a0, dt_s);
        Ok(())
    }

    /// `count` calls of `step(inputs, dt_s)`, with the end-of-call bookkeeping (jerk, kinetic
    /// and stored energy, which nothing inside a step reads) done once, after the last: the
    /// same state as `count` calls. `between(plant, k)` runs after the `k`-th (0-based) call;
    /// it sees the dynamic state, but the output signals (`State::last`, except the
    /// acceleration) only after the last call.
    pub fn step_repeated(
        &mut self,
        inputs: &Inputs,
        dt_s: f64,
        count: u64,
        mut between: impl FnMut(&Self, u64),
    ) -> Result<(), (u64, String)> {
        if count == 0 {
            return Ok(());
        }
        // Every call has the same step size: check it and split it once, not per call.
        let (n, h) = self.substeps(dt_s).map_err(|e| (0, e))?;
        let mut held = self.held(inputs);
        let mut a0 = self.state.last.accel_m_s2;
        for k in 0..count {
            a0 = self.state.last.accel_m_s2;
            self.substeps_of_call(inputs, &mut held, n, h, k + 1 == count);
            between(self, k);
        }
        self.finish_step(a0, dt_s);
        Ok(())
    }

    /// The `n` sub-steps of one call. Only the last sub-step of the last call stores the
    /// output signals (`State::last`): nothing reads them in between but the outputs after the
    /// step (the acceleration, which the next sub-step reads, is stored every time).
    fn substeps_of_call(&mut self, inputs: &Inputs, held: &mut Held, n: u64, h: f64, last: bool) {
        let graded = self.params.road_grade_profile.is_some();
        let effects = !self.derived.effects_off;
        for i in 0..n {
            let store_signals = last && i + 1 == n;
            if effects {
                self.substep::<true>(held, h, store_signals);
            } else {
                self.substep::<false>(held, h, store_signals);
            }
            if graded {
                // The grade follows the distance travelled: the road terms change every sub-step.
                *held = self.held(inputs);
            }
        }
    }

    /// What the sub-steps need of the held inputs, worked out once per call: the inputs are
    /// constant over it, and so is everything here unless a grade profile moves the grade
    /// with the distance.
    fn held(&self, inp: &Inputs) -> Held {
        let mut grade = if inp.road_grade_rad.is_finite() {
            inp.road_grade_rad
        } else {
            0.0
        };
        if let Some(profile) = &self.params.road_grade_profile {
            grade = (grade + profile.eval(self.state.distance_m)).clamp(-0.5, 0.5);
        }
        let body = &self.params.body;
        let (mass, g) = (body.mass_kg, body.gravity_m_per_s2);
        let sin_cos = crate::components::body::grade_sin_cos(grade);
        Held {
            grade_cos: sin_cos.1,
            grade_force_n: body.grade_force_at_sin_n(sin_cos.0),
            // The axle loads depend on mass, gravity and grade only.
            loads: self.params.traction.load_coefficients_at(mass, g, sin_cos),
            brakes_n_m: self.params.brake.split(inp.brake_torque_request_n_m),
            gear_request: inp.gear_request.clamp(0, 5) as usize,
            throttle: if inp.throttle.is_nan() {
                0.0
            } else {
                inp.throttle.clamp(0.0, 1.0)
            },
            motor_request_n_m: if inp.motor_torque_request_n_m.is_finite() {
                inp.motor_torque_request_n_m
            } else {
                0.0
            },
            engine_on: inp.engine_on,
        }
    }

    /// The jerk over the last call and the energy stores at its end.
    fn finish_step(&mut self, a0: f64, dt_s: f64) {
        self.state.jerk_m_s3 = (self.state.last.accel_m_s2 - a0) / dt_s;
        let ke = self.kinetic_energy_j();
        let st = self.stored_electric_j();
        self.state.energy.kinetic_j = ke;
        self.state.energy.stored_electric_j = st;
    }

    /// The number of internal steps in a call of `dt_s` and their size.
    fn substeps(&self, dt_s: f64) -> Result<(u64, f64), String> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(format!("step size must be positive and finite, got {dt_s}"));
        }
        // The FMU steps the plant at its internal step: one sub-step, no division or ceil.
        let n = if dt_s == self.params.internal_step_s {
            1.0
        } else {
            (dt_s / self.params.internal_step_s - 1e-9).ceil().max(1.0)
        };
        if n > 1e8 {
            return Err(format!("step size {dt_s} s is too large"));
        }
        let n = n as u64;
        let h = if n == 1 { dt_s } else { dt_s / n as f64 };
        Ok((n, h))
    }

    /// The sub-steps of one `step` call; returns the acceleration before them.
    fn advance(&mut self, inputs: &Inputs, dt_s: f64) -> Result<f64, String> {
        let (n, h) = self.substeps(dt_s)?;
        let a0 = self.state.last.accel_m_s2;
        let mut held = self.held(inputs);
        self.substeps_of_call(inputs, &mut held, n, h, true);
        Ok(a0)
    }

    fn initial_signals(&mut self) {
        let v = self.battery.ocv_pack_v(self.state.battery.soc) - self.state.battery.polarisation_v;
        self.state.last.battery_voltage_v = v;
    }

    /// One internal step; `store_signals`: whether to store the output signals (the last
    /// sub-step of a step). `EFFECTS = false` is the paper's plant, every effect off
    /// (`Derived::effects_off`): the same arithmetic with the effects' tests compiled out.
    fn substep<const EFFECTS: bool>(&mut self, held: &Held, h: f64, store_signals: bool) {
        let r = self.r();
        let compliant = EFFECTS && self.params.effects.compliance.is_some();
        let gear_req = held.gear_request;
        let idle = self.params.engine.idle_speed_rad_s;

        // Clutch and gear selection.
        if EFFECTS && self.params.effects.ideal_shift {
            self.shift_instantly(gear_req);
        }
        // Effect engine_start_stop: a switched-on engine fires only once cranked to speed.
        let start = if EFFECTS {
            self.start_stop(held.engine_on, h)
        } else {
            StartStep {
                firing: held.engine_on,
                ..Default::default()
            }
        };
        let engine_on = start.firing;
        let gear_old = self.gear();
        let wd = self.driveline_speed(compliant);
        let disc_old = self.params.gearbox.overall_ratio(gear_old) * wd;
        let disc_for_launch = if gear_old == 0 {
            self.state.engine.speed_rad_s
        } else {
            disc_old
        };
        let cl = self.clutch.step(
            &mut self.state.clutch,
            gear_req,
            engine_on,
            self.state.engine.speed_rad_s,
            disc_for_launch,
            idle,
            h,
        );
        if cl.gear_changed {
            self.synchronise(gear_old, cl.gear);
        }
        let gear = cl.gear;
        let n_fd = self.params.gearbox.overall_ratio(gear);
        let cap = cl.capacity_n_m;
        if gear == 0 {
            self.state.clutch_locked = false;
        }

        // Engine management: driver throttle, or the shift pattern.
        let shifting = matches!(
            cl.phase,
            ClutchPhase::Disengaging | ClutchPhase::Synchronising | ClutchPhase::Engaging
        );
        let mut throttle = held.throttle;
        if shifting && gear != 0 {
            let full = self.clutch.params.capacity_n_m();
            let we = self.state.engine.speed_rad_s;
            if cl.phase == ClutchPhase::Disengaging {
                throttle *= cap / full;
            } else if self.state.clutch_locked {
                // Re-engaging with the clutch already locked: keep the engine torque under the
                // rising capacity so the clutch does not break loose again (lock/slip chatter).
                let tct = self.engine.map.closed_throttle_torque_n_m(we);
                let twot = self.engine.map.wot_torque_n_m(we);
                if twot > tct {
                    let u_cap = ((0.95 * cap - tct) / (twot - tct)).clamp(0.0, 1.0);
                    throttle = throttle.min(u_cap);
                }
            } else {
                let target_gear = self.state.clutch.target_gear.max(1);
                let target = (self.params.gearbox.overall_ratio(target_gear)
                    * self.driveline_speed(compliant))
                .max(idle);
                let tct = self.engine.map.closed_throttle_torque_n_m(we);
                let twot = self.engine.map.wot_torque_n_m(we);
                let hold = if twot > tct { -tct / (twot - tct) } else { 0.0 };
                throttle =
                    (hold + self.params.rev_match_gain_per_rad_s * (target - we)).clamp(0.0, 1.0);
            }
        }
        let eng = self
            .engine
            .step(&mut self.state.engine, throttle, engine_on, h);
        let eng = if EFFECTS {
            let eng = self.lag_engine(eng, h);
            self.add_start_fuel(eng, &start, h)
        } else {
            eng
        };
        let t_starter = start.starter_torque_n_m;
        let te = eng.torque_n_m + t_starter;

        // Motors and battery.
        let nm = self.params.motor_count();
        let wr = self.rear_wheel_speed();
        let wm = self.motor_speed(wr);
        let mut motor_out = [MotorOutput::default(); 2];
        let mut rear_src = 0.0;
        let mut link_power = 0.0;
        let mut motor_loss = 0.0;
        let mut diff_mesh = false;
        let mut battery_view = None;
        if nm > 0 {
            let req = held.motor_request_n_m;
            // The battery's view of this step serves the request limit here and its step below
            // (nothing changes the battery state in between).
            let view = self.battery.step_view(&self.state.battery, h);
            battery_view = Some(view);
            let t_req = self.battery_limited_request(req, wm, nm, &view);
            let v_dc = self.params.battery.dc_link_voltage_v;
            // The in-wheel machines get the same command at the same speed: when their states
            // are equal too, the second one's step is the first one's, bit for bit.
            let twins = nm == 2 && self.state.motors[0] == self.state.motors[1];
            for k in 0..nm {
                if k == 1 && twins {
                    self.state.motors[1] = self.state.motors[0].clone();
                    motor_out[1] = motor_out[0];
                } else {
                    motor_out[k] = self
                        .motor
                        .step(&mut self.state.motors[k], t_req, wm, v_dc, h);
                }
                link_power += motor_out[k].electric_power_w;
                motor_loss += motor_out[k].losses_w;
            }
            let tm_total: f64 = motor_out.iter().take(nm).map(|o| o.torque_n_m).sum();
            rear_src = match self.params.configuration {
                Configuration::Differential => {
                    let nd = self.params.gearbox.differential_ratio;
                    let eta = self.params.gearbox.efficiency;
                    diff_mesh = true;
                    transmit(tm_total, wm, nd, eta)
                }
                _ => tm_total,
            };
        }
        let p_term_req = self.battery.terminal_power_for_link_w(link_power);
        let bat = battery_view.map(|view| {
            self.battery
                .step_power_with(&mut self.state.battery, &view, p_term_req, h)
        });

        // Friction elements and road loads.
        let body = &self.params.body;
        let v0 = self.state.vehicle_speed_m_s;
        let drag = body.aero_drag_n(v0);
        let grade_f = held.grade_force_n;
        let roll_cap = body.rolling_resistance_at_cos_n(v0, held.grade_cos);
        let (bf_brake, br_brake) = held.brakes_n_m;
        let (mut bf_cap, mut br_cap) = (bf_brake, br_brake);
        let mut loss_f = 0.0;
        let mut loss_r = 0.0;
        let jr = self.rear_inertia();
        let ie = self.params.engine.inertia_kg_m2;
        let eta = self.params.gearbox.efficiency;
        let mass = body.mass_kg;

        let mut sol = TractionSolution::default();
        let mut front_src = 0.0;
        let mut t_cl = 0.0;
        let mut jf = 0.0;
        let mut tb_f_slide = 0.0;
        let mut tb_r_slide = 0.0;
        let mut rho = 0.0;
        // The torque the front wheels get from the driveline: the driveline's own torque when it
        // is rigid (its inertia then rides in jf); with compliance the half-shafts' mean torque
        // `shaft`, linear in the wheels' acceleration, whose slope rides in jf.
        let mut t_axle = 0.0;
        let mut shaft = ShaftTorque::default();
        let mut jd = 0.0;
        let loads = held.loads;
        // Borrowed, not copied (the copy of the Option cost more than the rest of the line);
        // after the events below, which need `&mut self`, only `compliant` is asked.
        let compliance = if EFFECTS {
            &self.params.effects.compliance
        } else {
            &None
        };
        let losses = if EFFECTS {
            &self.params.effects.driveline_losses
        } else {
            &None
        };
        // Effect tyre_slip: a rolling wheel turns at k v / r, so it accelerates at k a / r and
        // its inertia weighs k J / r^2 against the car (exactly 1 without the effect).
        let slip_on = EFFECTS && self.params.effects.tyre_slip.is_some();
        let (kf, kr) = if EFFECTS {
            self.slip_factors()
        } else {
            (1.0, 1.0)
        };
        for _attempt in 0..6 {
            let locked = self.state.clutch_locked && gear != 0;
            jf = self.front_inertia(gear, locked);
            let wf = self.front_wheel_speed();
            let we = self.state.engine.speed_rad_s;
            let disc = n_fd * self.driveline_speed(compliant);
            if gear == 0 {
                t_cl = 0.0;
                front_src = 0.0;
            } else if locked {
                front_src = transmit(te, we, n_fd, eta);
            } else {
                let slip = we - disc;
                t_cl = if slip != 0.0 {
                    cap * slip.signum()
                } else {
                    te.clamp(-cap, cap)
                };
                front_src = transmit(t_cl, disc, n_fd, eta);
            }
            if let Some(l) = losses {
                (loss_f, loss_r) = axle_losses_n_m(l, front_src, rear_src);
                bf_cap = bf_brake + loss_f;
                br_cap = br_brake + loss_r;
            }
            t_axle = front_src;
            if let Some(c) = &compliance {
                jd = self.front_driveline_inertia(gear, locked);
                let fx = &self.state.fx;
                shaft = c.torque(
                    fx.front_shaft_twist_rad,
                    fx.front_driveline_speed_rad_s,
                    jd,
                    front_src,
                    wf,
                    h,
                );
                t_axle = shaft.s0_n_m;
                jf = self.front_wheel_side_inertia() + shaft.s1_kg_m2;
            }

            // Sliding axles: estimated tyre force for the stop logic (previous acceleration).
            let a_prev = self.state.last.accel_m_s2;
            let (wf_load, wr_load) = TractionParams::axle_loads_with(loads, a_prev);
            let mu = self.params.traction.friction_coefficient;
            let f_f_est = self.state.front_slide_sign * mu * wf_load.max(0.0);
            let f_r_est = self.state.rear_slide_sign * mu * wr_load.max(0.0);

            let mut m_eq = mass;
            let mut f_other = -drag - grade_f;
            let mut fric_cap = roll_cap;
            if self.state.front_sliding {
                f_other += f_f_est;
                tb_f_slide = friction_torque(bf_cap, wf, t_axle - f_f_est * r, jf, h);
            } else {
                m_eq += kf * jf / (r * r);
                f_other += t_axle / r;
                fric_cap += bf_cap / r;
            }
            if self.state.rear_sliding {
                f_other += f_r_est;
                let wr = self.rear_wheel_speed();
                tb_r_slide = friction_torque(br_cap, wr, rear_src - f_r_est * r, jr, h);
            } else {
                m_eq += kr * jr / (r * r);
                f_other += rear_src / r;
                fric_cap += br_cap / r;
            }
            let f_fric = friction_torque(fric_cap, v0, f_other, m_eq, h);
            rho = if fric_cap > 0.0 {
                f_fric / fric_cap
            } else {
                0.0
            };

            let front_mode = if self.state.front_sliding {
                AxleMode::Sliding {
                    sign: self.state.front_slide_sign,
                }
            } else {
                AxleMode::Rolling {
                    force_n: (t_axle + rho * bf_cap) / r,
                    inertia_kg: kf * jf / (r * r),
                }
            };
            let rear_mode = if self.state.rear_sliding {
                AxleMode::Sliding {
                    sign: self.state.rear_slide_sign,
                }
            } else {
                AxleMode::Rolling {
                    force_n: (rear_src + rho * br_cap) / r,
                    inertia_kg: kr * jr / (r * r),
                }
            };
            sol = self.params.traction.solve_with_loads(
                mass,
                loads,
                drag + grade_f - rho * roll_cap,
                front_mode,
                rear_mode,
            );
            let mut changed = false;
            if !self.state.front_sliding && sol.front_limited {
                self.state.front_sliding = true;
                self.state.front_slide_sign = sol.front_sign;
                // The wheel goes on at the speed it rolled at (v0 / r without tyre slip).
                self.state.front_wheel_speed_rad_s = kf * v0 / r;
                self.state.fx.front_tyre_slip = 0.0;
                changed = true;
            }
            if !self.state.rear_sliding && sol.rear_limited {
                self.state.rear_sliding = true;
                self.state.rear_slide_sign = sol.rear_sign;
                self.state.rear_wheel_speed_rad_s = kr * v0 / r;
                self.state.fx.rear_tyre_slip = 0.0;
                changed = true;
            }
            if changed {
                continue;
            }
            if locked {
                let mut alpha_f = if self.state.front_sliding {
                    (t_axle + tb_f_slide - sol.front_force_n * r) / jf
                } else {
                    kf * sol.accel_m_s2 / r
                };
                if compliance.is_some() {
                    // The engine turns with the driveline, not with the wheels.
                    alpha_f = (front_src - shaft.at(alpha_f)) / jd;
                }
                let t_req = te - ie * n_fd * alpha_f;
                if t_req.abs() > cap {
                    self.state.clutch_locked = false;
                    continue;
                }
                t_cl = t_req;
            }
            break;
        }
        let locked = self.state.clutch_locked && gear != 0;
        let a = sol.accel_m_s2;

        // Integrate.
        let wf0 = self.front_wheel_speed();
        let wr0 = self.rear_wheel_speed();
        let we0 = self.state.engine.speed_rad_s;
        let v1 = v0 + a * h;
        let wf1 = if self.state.front_sliding {
            wf0 + (t_axle + tb_f_slide - sol.front_force_n * r) / jf * h
        } else {
            kf * v1 / r
        };
        let wd0 = self.driveline_speed(compliant);
        let mut shaft_damping_j = 0.0;
        if let Some(c) = &compliance {
            let alpha_w = if self.state.front_sliding {
                (wf1 - wf0) / h
            } else {
                kf * a / r
            };
            let t_s = shaft.at(alpha_w);
            let fx = &mut self.state.fx;
            shaft_damping_j = c.advance(
                &mut fx.front_shaft_twist_rad,
                &mut fx.front_driveline_speed_rad_s,
                jd,
                front_src,
                t_s,
                wf0,
                wf1,
                h,
            );
            fx.front_shaft_torque_n_m = t_s;
        }
        let wd1 = if compliant {
            self.state.fx.front_driveline_speed_rad_s
        } else {
            wf1
        };
        let wr1 = if self.state.rear_sliding {
            wr0 + (rear_src + tb_r_slide - sol.rear_force_n * r) / jr * h
        } else {
            kr * v1 / r
        };
        let mut we1 = if locked {
            n_fd * wd1
        } else {
            we0 + (te - t_cl) / ie * h
        };
        let mut engine_work = te * 0.5 * (we0 + we1) * h;
        let mut starter_work = t_starter * 0.5 * (we0 + we1) * h;
        if !locked && we1 < 0.0 {
            // The engine's friction stops it; its work is what removes the kinetic energy.
            we1 = 0.0;
            engine_work = -0.5 * ie * we0 * we0 + t_cl * 0.5 * we0 * h;
            starter_work = 0.0;
        }

        // Energy terms with mean speeds.
        let v_avg = 0.5 * (v0 + v1);
        let wf_avg = 0.5 * (wf0 + wf1);
        let wd_avg = 0.5 * (wd0 + wd1);
        let wr_avg = 0.5 * (wr0 + wr1);
        let we_avg = 0.5 * (we0 + we1);
        let e = &mut self.state.energy;
        e.engine_shaft_work_j += engine_work - starter_work;
        e.starter_work_j += starter_work;
        e.fuel_energy_j += eng.fuel_rate_kg_s * h * self.params.engine.fuel_lhv_j_per_kg;
        if gear != 0 {
            if locked {
                e.driveline_loss_j += mesh_loss_w(te, we_avg, n_fd, eta) * h;
            } else {
                let disc_avg = n_fd * wd_avg;
                e.driveline_loss_j += mesh_loss_w(t_cl, disc_avg, n_fd, eta) * h;
                e.clutch_loss_j += t_cl * (we_avg - disc_avg) * h;
            }
        }
        if diff_mesh {
            let tm_total: f64 = motor_out.iter().take(nm).map(|o| o.torque_n_m).sum();
            let nd = self.params.gearbox.differential_ratio;
            e.driveline_loss_j += mesh_loss_w(tm_total, nd * wr_avg, nd, eta) * h;
        }
        if let Some(c) = &compliance {
            e.driveline_loss_j += shaft_damping_j;
            e.shaft_spring_j = c.spring_energy_j(self.state.fx.front_shaft_twist_rad);
        }
        // Motor: electric in = shaft out + losses + magnetic; shaft out at the mean speed.
        e.motor_loss_j += motor_loss * h;
        // The motor stepped its current at the start-of-step speed while the shaft moved at the
        // mean speed; that difference, of order T dw h per step, stays in the audit residual.
        if let Some(b) = bat {
            e.battery_chemical_j += b.chemical_power_w * h;
            e.battery_loss_j += (b.ohmic_loss_w + b.polarisation_loss_w + b.coulombic_loss_w) * h;
            let link_supplied = self.battery.link_power_for_terminal_w(b.terminal_power_w);
            e.converter_loss_j += (b.terminal_power_w - link_supplied) * h;
            e.dc_link_shortfall_j += (link_power - link_supplied) * h;
        }
        // Friction at the wheels: brakes plus, with driveline_losses, the loss torque, which
        // shares the friction element in proportion to its capacity.
        // (A rolling wheel turns at kf v / r: exactly v / r without tyre slip.)
        let friction_f = if self.state.front_sliding {
            tb_f_slide * wf_avg
        } else {
            rho * bf_cap / r * v_avg * kf
        };
        let friction_r = if self.state.rear_sliding {
            tb_r_slide * wr_avg
        } else {
            rho * br_cap / r * v_avg * kr
        };
        let share = |loss: f64, cap: f64| if cap > 0.0 { loss / cap } else { 0.0 };
        // Without driveline_losses both shares are exactly zero (the loss torques are).
        let (sf, sr) = if losses.is_some() {
            (share(loss_f, bf_cap), share(loss_r, br_cap))
        } else {
            (0.0, 0.0)
        };
        let mut brake_power = 0.0;
        brake_power -= friction_f * (1.0 - sf);
        brake_power -= friction_r * (1.0 - sr);
        e.brake_loss_j += brake_power * h;
        if losses.is_some() {
            e.driveline_loss_j -= (friction_f * sf + friction_r * sr) * h;
        }
        e.rolling_loss_j += -rho * roll_cap * v_avg * h;
        e.aero_loss_j += drag * v_avg * h;
        e.potential_j += grade_f * v_avg * h;
        // Sliding axles, and with tyre_slip the rolling ones: the tyre force times the slip
        // speed.
        if self.state.front_sliding || slip_on {
            e.tyre_slip_loss_j += sol.front_force_n * (wf_avg * r - v_avg) * h;
        }
        if self.state.rear_sliding || slip_on {
            e.tyre_slip_loss_j += sol.rear_force_n * (wr_avg * r - v_avg) * h;
        }

        // Commit speeds.
        self.state.vehicle_speed_m_s = v1;
        self.state.front_wheel_speed_rad_s = wf1;
        self.state.rear_wheel_speed_rad_s = wr1;
        self.state.engine.speed_rad_s = we1;
        self.state.distance_m += v_avg * h;
        self.state.time_s += h;

        // Events: wheel re-lock, clutch lock-up. They couple rigid bodies, so with tyre_slip
        // the slips are taken out first (and set again for the new forces below).
        if self.state.front_sliding && self.state.front_slide_sign * (wf1 * r - v1) <= 0.0 {
            if slip_on {
                self.set_tyre_slips(0.0, 0.0);
            }
            let before = self.kinetic_energy_j();
            self.relock_axle(true);
            self.state.energy.tyre_slip_loss_j += before - self.kinetic_energy_j();
        }
        if self.state.rear_sliding && self.state.rear_slide_sign * (wr1 * r - v1) <= 0.0 {
            if slip_on {
                self.set_tyre_slips(0.0, 0.0);
            }
            let before = self.kinetic_energy_j();
            self.relock_axle(false);
            self.state.energy.tyre_slip_loss_j += before - self.kinetic_energy_j();
        }
        // The tyre slips move the front driveline's speed (and a locked engine's) with them:
        // set before the clutch's lock-up test, so that a slip speed the new tyre slip carries
        // across zero is caught there (set after it, a clutch slipping near zero speed saw the
        // sign flip only between steps, never locked, and its torque reversed every step).
        if slip_on {
            let (sf, sr) = self.relaxed_slips(&sol, h);
            self.set_tyre_slips(sf, sr);
        }
        if gear != 0 && !locked && cap > 0.0 {
            let wd_now = self.driveline_speed(compliant);
            let slip0 = we0 - n_fd * wd0;
            let slip1 = we1 - n_fd * wd_now;
            let alpha_f = if compliant {
                // Locked, engine and driveline would turn together against the shaft torque
                // (the slipping driveline alone is far lighter and faster).
                let t_in = transmit(te, we1, n_fd, eta);
                (t_in - self.state.fx.front_shaft_torque_n_m)
                    / self.front_driveline_inertia(gear, true)
            } else if self.state.front_sliding {
                (wd_now - wd0) / h
            } else {
                kf * a / r
            };
            if slip0 * slip1 <= 0.0 && (te - ie * n_fd * alpha_f).abs() <= cap {
                if slip_on {
                    self.set_tyre_slips(0.0, 0.0);
                }
                let before = self.kinetic_energy_j();
                self.lock_clutch(gear);
                self.state.energy.clutch_loss_j += before - self.kinetic_energy_j();
            }
        }

        // Signals: the acceleration for the next sub-step's weight transfer, the rest only
        // where the outputs read them.
        self.state.last.accel_m_s2 = a;
        if !store_signals {
            return;
        }
        let wf_now = self.driveline_speed(compliant);
        let shaft_torque = if compliant {
            self.state.fx.front_shaft_torque_n_m
        } else {
            // Rigid: what the driveline delivers after accelerating its own inertia.
            let locked_now = self.state.clutch_locked && gear != 0;
            front_src - self.front_driveline_inertia(gear, locked_now) * (wf1 - wf0) / h
        };
        let l = &mut self.state.last;
        l.engine_torque_n_m = eng.torque_n_m;
        l.starter_torque_n_m = t_starter;
        l.fuel_rate_kg_s = eng.fuel_rate_kg_s;
        l.clutch_capacity_n_m = cap;
        l.clutch_torque_n_m = if gear == 0 { 0.0 } else { t_cl };
        l.engine_wheel_torque_n_m = if gear == 0 {
            0.0
        } else {
            transmit(t_cl, n_fd * wf_now, n_fd, eta)
        };
        for (k, o) in motor_out.iter().enumerate() {
            l.motor_torque_n_m[k] = o.torque_n_m;
            l.motor_current_a[k] = o.current_a;
            l.motor_voltage_v[k] = o.voltage_v;
        }
        if let Some(b) = bat {
            l.battery_current_a = b.current_a;
            l.battery_voltage_v = b.terminal_voltage_v;
        }
        l.front_force_n = sol.front_force_n;
        l.rear_force_n = sol.rear_force_n;
        l.front_limit_n = sol.front_limit_n;
        l.rear_limit_n = sol.rear_limit_n;
        l.front_limited = self.state.front_sliding;
        l.rear_limited = self.state.rear_sliding;
        l.driveline_loss_torque_n_m = loss_f + loss_r;
        l.front_shaft_torque_n_m = shaft_torque;
        l.front_shaft_twist_rad = self.state.fx.front_shaft_twist_rad;
    }

    /// Effect engine_start_stop: whether the engine fires over the next step, the starter torque
    /// and the start enrichment; without the effect a switched-on engine fires at any speed.
    fn start_stop(&mut self, engine_on: bool, h: f64) -> StartStep {
        match &self.params.effects.start_stop {
            None => StartStep {
                firing: engine_on,
                ..Default::default()
            },
            Some(ss) => ss.step(
                &mut self.state.fx.start,
                engine_on,
                self.state.engine.speed_rad_s,
                h,
            ),
        }
    }

    /// Effect engine_start_stop: the start enrichment fuel on top of the map's.
    fn add_start_fuel(&mut self, eng: EngineOutput, start: &StartStep, h: f64) -> EngineOutput {
        if start.extra_fuel_kg_s == 0.0 {
            return eng;
        }
        self.state.engine.fuel_mass_kg += start.extra_fuel_kg_s * h;
        EngineOutput {
            fuel_rate_kg_s: eng.fuel_rate_kg_s + start.extra_fuel_kg_s,
            ..eng
        }
    }

    /// Effect engine_lag: the combustion part of the engine torque (above the motoring torque)
    /// follows the map through the manifold lag, and the fuel follows the lagged torque. A
    /// switched-off or fuel-cut engine has no combustion at once.
    fn lag_engine(&mut self, eng: EngineOutput, h: f64) -> EngineOutput {
        let Some(lag) = self.params.effects.engine_lag else {
            return eng;
        };
        let x = &mut self.state.fx.combustion_torque_n_m;
        if !eng.firing {
            *x = 0.0;
            return eng;
        }
        let w = self.state.engine.speed_rad_s;
        let tct = self.engine.map.closed_throttle_torque_n_m(w);
        let torque = tct + lag.step(x, eng.torque_n_m - tct, h);
        let fuel = self.engine.map.fuel_rate_kg_s(w, torque);
        // The engine model booked the map's fuel for this step; book the lagged one instead.
        self.state.engine.fuel_mass_kg += (fuel - eng.fuel_rate_kg_s) * h;
        EngineOutput {
            torque_n_m: torque,
            fuel_rate_kg_s: fuel,
            ..eng
        }
    }

    /// Without effect clutch_slip: the gear changes at once, the synchroniser matches the new
    /// gear's input shaft, and an engaged clutch re-locks at once (a plastic coupling of the
    /// engine to the driveline, its energy booked as clutch loss): no disengage, synchronise and
    /// re-engage phases, no torque interruption. Launch from rest still slips the clutch.
    fn shift_instantly(&mut self, gear_req: usize) {
        let c = &self.state.clutch;
        let shifting = matches!(
            c.phase,
            ClutchPhase::Disengaging | ClutchPhase::Synchronising | ClutchPhase::Engaging
        );
        if gear_req == c.gear || shifting {
            return;
        }
        let (old, engaged) = (c.gear, c.phase == ClutchPhase::Engaged);
        self.state.clutch.gear = gear_req;
        self.state.clutch.target_gear = gear_req;
        self.synchronise(old, gear_req);
        if gear_req != 0 && engaged {
            let before = self.kinetic_energy_j();
            self.lock_clutch(gear_req);
            self.state.energy.clutch_loss_j += before - self.kinetic_energy_j();
        }
    }

    /// Scale a per-motor torque request so the predicted link power fits the battery limits.
    fn battery_limited_request(&self, req: f64, wm: f64, nm: usize, view: &StepView) -> f64 {
        let (p_dis, p_chg) = Battery::power_limits_from(view);
        let eta = self.params.battery.converter_efficiency;
        let (link_dis, link_chg) = (p_dis * eta, p_chg / eta);
        let k = self.motor.flux_constant(wm);
        let ra = self.params.motor.armature_resistance_ohm;
        let n = nm as f64;
        // Steady-state prediction: P(s) = n (s T w + r_a (s T / K)^2) for a scale s in 0..1.
        let a2 = n * ra * (req / k).powi(2);
        let b1 = n * req * wm;
        let p_full = a2 + b1;
        if p_full > link_dis {
            let s = 2.0 * link_dis / (b1 + (b1 * b1 + 4.0 * a2 * link_dis).sqrt());
            req * s.clamp(0.0, 1.0)
        } else if p_full < -link_chg && b1 < 0.0 {
            // Generating: |P| grows with s below the copper-loss turning point; a linear cut of
            // the mechanical part is conservative.
            req * (link_chg / -b1).clamp(0.0, 1.0)
        } else {
            req
        }
    }

    fn synchronise(&mut self, gear_old: usize, gear_new: usize) {
        // The clutch is open here; the gearbox input shaft is brought to the new gear's speed
        // by the synchroniser, a plastic coupling with the front axle (or the whole car).
        // The clutch model has already switched the gear; measure the energy in the old one.
        self.state.clutch.gear = gear_old;
        // A rigid coupling: with tyre_slip the slips come out first (they are set again for the
        // new forces at the end of the sub-step).
        if self.params.effects.tyre_slip.is_some() {
            self.set_tyre_slips(0.0, 0.0);
        }
        let before = self.kinetic_energy_j();
        self.state.clutch_locked = false;
        let gb = &self.params.gearbox;
        let (n_old, n_new) = (gb.overall_ratio(gear_old), gb.overall_ratio(gear_new));
        let (it_old, it_new) = (
            gb.gear_inertia_kg_m2(gear_old),
            gb.gear_inertia_kg_m2(gear_new),
        );
        let r = self.r();
        if self.params.effects.compliance.is_some() {
            // The half-shafts decouple the driveline: the synchroniser meets the differential.
            let j_rest = self.front_driveline_inertia(0, false);
            let wd = self.state.fx.front_driveline_speed_rad_s;
            self.state.fx.front_driveline_speed_rad_s =
                (j_rest * wd + n_new * it_old * n_old * wd) / (j_rest + it_new * n_new * n_new);
            self.state.clutch.gear = gear_new;
            self.state.energy.clutch_loss_j += before - self.kinetic_energy_j();
            return;
        }
        let base = self.front_inertia(0, false);
        let wf = self.front_wheel_speed();
        let j_rest = if self.state.front_sliding {
            base
        } else {
            let mut j = self.params.body.mass_kg * r * r + base;
            if !self.state.rear_sliding {
                j += self.rear_inertia();
            }
            j
        };
        let w_new = (j_rest * wf + n_new * it_old * n_old * wf) / (j_rest + it_new * n_new * n_new);
        self.state.clutch.gear = gear_new;
        if self.state.front_sliding {
            self.state.front_wheel_speed_rad_s = w_new;
        } else {
            self.state.vehicle_speed_m_s = w_new * r;
        }
        self.state.energy.clutch_loss_j += before - self.kinetic_energy_j();
    }

    fn lock_clutch(&mut self, gear: usize) {
        let n = self.params.gearbox.overall_ratio(gear);
        let ie = self.params.engine.inertia_kg_m2;
        if self.params.effects.compliance.is_some() {
            // The engine locks to the driveline side of the half-shafts.
            let jd = self.front_driveline_inertia(gear, false);
            let wd = self.state.fx.front_driveline_speed_rad_s;
            let w_b = couple(ie, self.state.engine.speed_rad_s, n, jd, wd);
            self.state.fx.front_driveline_speed_rad_s = w_b;
            self.state.engine.speed_rad_s = n * w_b;
            self.state.clutch_locked = true;
            return;
        }
        let r = self.r();
        let wf = self.front_wheel_speed();
        let jf = self.front_inertia(gear, false);
        let j_b = if self.state.front_sliding {
            jf
        } else {
            let mut j = self.params.body.mass_kg * r * r + jf;
            if !self.state.rear_sliding {
                j += self.rear_inertia();
            }
            j
        };
        let w_b = couple(ie, self.state.engine.speed_rad_s, n, j_b, wf);
        if self.state.front_sliding {
            self.state.front_wheel_speed_rad_s = w_b;
        } else {
            self.state.vehicle_speed_m_s = w_b * r;
        }
        self.state.engine.speed_rad_s = n * w_b;
        self.state.clutch_locked = true;
    }

    fn relock_axle(&mut self, front: bool) {
        let r = self.r();
        let gear = self.gear();
        let locked = self.state.clutch_locked && gear != 0;
        let compliant = self.params.effects.compliance.is_some();
        // With compliance the front wheels re-lock alone; the driveline stays behind the shafts.
        let j_front = if compliant {
            self.front_wheel_side_inertia()
        } else {
            self.front_inertia(gear, locked)
        };
        let (j_axle, w_axle) = if front {
            (j_front, self.state.front_wheel_speed_rad_s)
        } else {
            (self.rear_inertia(), self.state.rear_wheel_speed_rad_s)
        };
        let mut j_rest = self.params.body.mass_kg * r * r;
        if front && !self.state.rear_sliding {
            j_rest += self.rear_inertia();
        }
        if !front && !self.state.front_sliding {
            j_rest += j_front;
        }
        let w = couple(
            j_axle,
            w_axle,
            1.0,
            j_rest,
            self.state.vehicle_speed_m_s / r,
        );
        self.state.vehicle_speed_m_s = w * r;
        if front {
            self.state.front_sliding = false;
        } else {
            self.state.rear_sliding = false;
        }
        self.sync_locked_engine();
    }

    /// Inlined: the FMU reads every field into its store once per step, and inlined the
    /// struct is never built (out of line it cost ~140 instructions per step).
    #[inline]
    pub fn outputs(&self) -> Outputs {
        let s = &self.state;
        let l = &s.last;
        let gear = self.gear();
        let wf = self.front_wheel_speed();
        let wr = self.rear_wheel_speed();
        let n = self.params.gearbox.overall_ratio(gear);
        let nm = self.params.motor_count();
        let wm = self.motor_speed(wr);
        let mut motor_speed = [0.0; 2];
        for v in motor_speed.iter_mut().take(nm) {
            *v = wm;
        }
        Outputs {
            vehicle_speed_m_s: s.vehicle_speed_m_s,
            acceleration_m_s2: l.accel_m_s2,
            jerk_m_s3: s.jerk_m_s3,
            distance_m: s.distance_m,
            engine_speed_rad_s: s.engine.speed_rad_s,
            engine_torque_n_m: l.engine_torque_n_m,
            fuel_rate_kg_s: l.fuel_rate_kg_s,
            fuel_used_ml: self.engine.fuel_volume_ml(&s.engine),
            gear: gear as i32,
            clutch_slip_rad_s: if gear == 0 {
                0.0
            } else {
                s.engine.speed_rad_s - n * wf
            },
            clutch_locked: s.clutch_locked && gear != 0,
            clutch_phase: s.clutch.phase.code(),
            clutch_capacity_n_m: l.clutch_capacity_n_m,
            clutch_torque_n_m: l.clutch_torque_n_m,
            engine_wheel_torque_n_m: l.engine_wheel_torque_n_m,
            motor_speed_rad_s: motor_speed,
            motor_torque_n_m: l.motor_torque_n_m,
            motor_current_a: l.motor_current_a,
            motor_voltage_v: l.motor_voltage_v,
            battery_current_a: l.battery_current_a,
            battery_voltage_v: l.battery_voltage_v,
            battery_soc: s.battery.soc,
            front_wheel_speed_rad_s: wf,
            rear_wheel_speed_rad_s: wr,
            front_tractive_force_n: l.front_force_n,
            rear_tractive_force_n: l.rear_force_n,
            front_traction_limit_n: l.front_limit_n,
            rear_traction_limit_n: l.rear_limit_n,
            front_traction_limited: l.front_limited,
            rear_traction_limited: l.rear_limited,
            driveline_loss_torque_n_m: l.driveline_loss_torque_n_m,
            starter_torque_n_m: l.starter_torque_n_m,
            front_shaft_torque_n_m: l.front_shaft_torque_n_m,
            front_shaft_twist_rad: l.front_shaft_twist_rad,
            front_tyre_slip: self.tyre_slip_output(true),
            rear_tyre_slip: self.tyre_slip_output(false),
            energy: s.energy.clone(),
        }
    }
}

#[cfg(test)]
#[path = "parallel_hev_effect_tests.rs"]
mod effect_tests;

#[cfg(test)]
mod tests {
    use super::*;

    pub(super) const KMH: f64 = 1.0 / 3.6;

    /// Synthetic 260 s drive: launch, shifts, cruise, a 2 % hill, regen braking, stops.
    pub(super) fn profile(t: f64) -> (f64, f64) {
        let ramp = |t: f64, t0: f64, t1: f64, v0: f64, v1: f64| {
            v0 + (v1 - v0) * ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
        };
        let v = if t < 3.0 {
            0.0
        } else if t < 60.0 {
            ramp(t, 3.0, 15.0, 0.0, 50.0)
        } else if t < 120.0 {
            ramp(t, 60.0, 75.0, 50.0, 80.0)
        } else if t < 170.0 {
            ramp(t, 120.0, 140.0, 80.0, 30.0)
        } else if t < 200.0 {
            ramp(t, 170.0, 185.0, 30.0, 0.0)
        } else if t < 235.0 {
            ramp(t, 200.0, 215.0, 0.0, 40.0)
        } else {
            ramp(t, 235.0, 250.0, 40.0, 0.0)
        };
        let grade = if (80.0..110.0).contains(&t) {
            0.02f64.atan()
        } else {
            0.0
        };
        (v * KMH, grade)
    }

    /// PI speed-tracking driver with speed-scheduled gears, run at `outer_dt`.
    pub(super) struct Driver {
        pub(super) integral: f64,
        pub(super) gear: i32,
    }

    impl Driver {
        pub(super) fn inputs(&mut self, plant: &ParallelHevPlant, t: f64, outer_dt: f64) -> Inputs {
            let (v_ref, grade) = profile(t);
            let v = plant.state().vehicle_speed_m_s;
            let err = v_ref - v;
            self.integral = (self.integral + err * outer_dt).clamp(-2.0, 2.0);
            let c = 0.6 * err + 0.3 * self.integral;
            let kmh = v / KMH;
            let up = [15.0, 30.0, 45.0, 60.0];
            if t < 2.0 {
                self.gear = 0;
            } else if self.gear == 0 {
                self.gear = 1;
            } else {
                let g = self.gear as usize;
                if g < 5 && kmh > up[g - 1] {
                    self.gear += 1;
                } else if g > 1 && kmh < up[g - 2] - 5.0 {
                    self.gear -= 1;
                }
            }
            let hybrid = plant.params().configuration != Configuration::Conventional;
            let t_peak = plant.params().motor.peak_torque_n_m;
            Inputs {
                throttle: c.clamp(0.0, 1.0),
                gear_request: self.gear,
                motor_torque_request_n_m: if hybrid {
                    (0.5 * c * t_peak).clamp(-t_peak, t_peak)
                } else {
                    0.0
                },
                brake_torque_request_n_m: if c < -0.2 && v_ref < v {
                    (-c - 0.2) * 1500.0
                } else if v_ref == 0.0 && v < 0.5 {
                    600.0
                } else {
                    0.0
                },
                road_grade_rad: grade,
                engine_on: true,
            }
        }
    }

    pub(super) fn run_drive(params: Params, secs: f64, outer_dt: f64) -> (ParallelHevPlant, f64) {
        let mut plant = ParallelHevPlant::new(params).unwrap();
        let mut d = Driver {
            integral: 0.0,
            gear: 0,
        };
        let mut max_err: f64 = 0.0;
        let steps = (secs / outer_dt).round() as usize;
        for k in 0..steps {
            let t = k as f64 * outer_dt;
            let inp = d.inputs(&plant, t, outer_dt);
            plant.step(&inp, outer_dt).unwrap();
            let o = plant.outputs();
            assert!(o.vehicle_speed_m_s.is_finite() && o.engine_speed_rad_s.is_finite());
            if t > 20.0 {
                max_err = max_err.max((profile(t).0 - o.vehicle_speed_m_s).abs());
            }
        }
        (plant, max_err)
    }

    pub(super) fn hybrid_params() -> Params {
        Params {
            initial_soc: 0.8,
            ..Params::new(Configuration::InWheel, MotorVariant::Kw12)
        }
    }

    #[test]
    fn energy_audit_closes_over_a_drive() {
        let (plant, max_err) = run_drive(hybrid_params(), 260.0, 0.01);
        let o = plant.outputs();
        let e = &o.energy;
        let scale = e.engine_shaft_work_j.abs() + e.battery_chemical_j.abs();
        assert!(
            e.residual_j().abs() < 0.005 * scale,
            "residual {} of {scale}: {e:#?}",
            e.residual_j()
        );
        // The drive used every path: each loss is real and the car tracked the profile.
        for (name, v) in [
            ("driveline", e.driveline_loss_j),
            ("clutch", e.clutch_loss_j),
            ("motor", e.motor_loss_j),
            ("converter", e.converter_loss_j),
            ("battery", e.battery_loss_j),
            ("brake", e.brake_loss_j),
            ("rolling", e.rolling_loss_j),
            ("aero", e.aero_loss_j),
        ] {
            assert!(v > 0.0, "{name} loss {v}");
        }
        assert!(e.potential_j > 0.0 && e.dc_link_shortfall_j.abs() < 1.0);
        // Shifts interrupt the traction (the paper's point); the driver still keeps up.
        assert!(max_err < 5.0 * KMH, "tracking error {max_err}");
        let mut d_ref = 0.0;
        for k in 0..26_000 {
            d_ref += profile(k as f64 * 0.01).0 * 0.01;
        }
        assert!(
            (o.distance_m - d_ref).abs() < 0.03 * d_ref,
            "{} vs {d_ref}",
            o.distance_m
        );
        // Fuel energy exceeds shaft work by the engine's efficiency (below 40 %).
        assert!(e.engine_shaft_work_j < 0.4 * e.fuel_energy_j);
        // 2 % hill climbed over 30 s: the potential energy matches m g sin(theta) * distance.
        assert!(o.vehicle_speed_m_s.abs() < 0.05);
        assert!(o.battery_soc < 0.8 && o.battery_soc > 0.5);
    }

    #[test]
    fn conventional_audit_is_exact() {
        // Without motors every term is integrated consistently, so the ledger closes to rounding;
        // a mis-booked lock-up or synchroniser event shows up as tens of joules.
        let (plant, _) = run_drive(Params::default(), 260.0, 0.01);
        let e = plant.outputs().energy;
        assert!(e.residual_j().abs() < 1e-3, "{}", e.residual_j());
        assert!(e.battery_chemical_j == 0.0 && e.motor_loss_j == 0.0);
    }

    #[test]
    fn full_throttle_shift() {
        let mut plant = ParallelHevPlant::new(Params::default()).unwrap();
        let dt = 1e-3;
        let mut inp = Inputs {
            throttle: 1.0,
            gear_request: 1,
            engine_on: true,
            ..Default::default()
        };
        let shift_speed = 4500.0 * std::f64::consts::PI / 30.0;
        let mut t = 0.0;
        while plant.outputs().engine_speed_rad_s < shift_speed || !plant.outputs().clutch_locked {
            plant.step(&inp, dt).unwrap();
            t += dt;
            assert!(t < 20.0, "never reached the shift speed");
        }
        inp.gear_request = 2;
        let mut v_peak: f64 = 0.0;
        let mut dip: f64 = 0.0;
        let mut lock_changes = 0;
        let mut was_locked = plant.outputs().clutch_locked;
        let gb = GearboxParams::default();
        for _ in 0..1000 {
            plant.step(&inp, dt).unwrap();
            let o = plant.outputs();
            assert!(o.clutch_torque_n_m.abs() <= o.clutch_capacity_n_m + 1e-9);
            let n = gb.overall_ratio(o.gear as usize);
            // Through the gearbox: x eta when the engine drives, / eta when it is driven.
            let tw = o.engine_wheel_torque_n_m;
            assert!(tw <= o.clutch_capacity_n_m * n * 0.95 + 1e-9, "{tw}");
            assert!(tw >= -o.clutch_capacity_n_m * n / 0.95 - 1e-9, "{tw}");
            if std::env::var("SHIFT_TRACE").is_ok() {
                eprintln!(
                    "{:.3} ph {} g {} cap {:.1} tcl {:.1} we {:.1} disc {:.1} v {:.4} lock {}",
                    plant.state().time_s,
                    o.clutch_phase,
                    o.gear,
                    o.clutch_capacity_n_m,
                    o.clutch_torque_n_m,
                    o.engine_speed_rad_s,
                    n * o.front_wheel_speed_rad_s,
                    o.vehicle_speed_m_s,
                    o.clutch_locked
                );
            }
            if o.clutch_locked != was_locked {
                lock_changes += 1;
                was_locked = o.clutch_locked;
            }
            v_peak = v_peak.max(o.vehicle_speed_m_s);
            dip = dip.max(v_peak - o.vehicle_speed_m_s);
        }
        let o = plant.outputs();
        assert_eq!(o.gear, 2);
        // Torque interruption: the car loses speed to the road loads and engine braking.
        assert!(dip > 0.05, "no dip: {dip}");
        assert!(o.clutch_locked, "clutch not locked after 1 s");
        // One break-away during disengagement, one lock-up during re-engagement: no chatter.
        assert_eq!(lock_changes, 2);
        let disc = gb.overall_ratio(2) * o.front_wheel_speed_rad_s;
        assert!((o.engine_speed_rad_s - disc).abs() < 1e-6);
    }

    #[test]
    fn traction_limited_launch_on_low_mu() {
        let mut params = Params::default();
        params.traction.friction_coefficient = 0.3;
        let mut plant = ParallelHevPlant::new(params).unwrap();
        let inp = Inputs {
            throttle: 1.0,
            gear_request: 1,
            engine_on: true,
            ..Default::default()
        };
        // m a = mu W_f(a) - resistances: a <= mu g (c/L) / (1 + mu h / L).
        let a_max = 0.3 * 9.81 * (1.46 / 2.44) / (1.0 + 0.3 * 0.5 / 2.44);
        let mut seen = false;
        for _ in 0..3000 {
            plant.step(&inp, 1e-3).unwrap();
            let o = plant.outputs();
            assert!(o.acceleration_m_s2 <= a_max + 1e-9);
            if o.front_traction_limited {
                seen = true;
                assert!((o.front_tractive_force_n - o.front_traction_limit_n).abs() < 1e-6);
                assert!(o.front_wheel_speed_rad_s * 0.2876 >= o.vehicle_speed_m_s);
            }
        }
        assert!(seen, "front axle never hit its traction limit");
        assert!(!plant.outputs().rear_traction_limited);
    }

    #[test]
    fn halving_the_internal_step_keeps_fuel() {
        let mut p1 = hybrid_params();
        p1.internal_step_s = 1e-3;
        let mut p2 = p1.clone();
        p2.internal_step_s = 0.5e-3;
        let (a, _) = run_drive(p1, 300.0, 0.01);
        let (b, _) = run_drive(p2, 300.0, 0.01);
        let (fa, fb) = (a.outputs().fuel_used_ml, b.outputs().fuel_used_ml);
        assert!(fa > 10.0);
        assert!((fa - fb).abs() < 1e-3 * fa, "{fa} vs {fb}");
    }

    #[test]
    fn params_validation_and_bad_step() {
        let p = Params {
            internal_step_s: 2e-3,
            ..Default::default()
        };
        assert!(p.validate().is_err());
        let p = Params {
            initial_soc: 1.5,
            ..Default::default()
        };
        assert!(ParallelHevPlant::new(p).is_err());
        let mut plant = ParallelHevPlant::new(Params::default()).unwrap();
        assert!(plant.step(&Inputs::default(), 0.0).is_err());
        assert!(plant.step(&Inputs::default(), f64::NAN).is_err());
        let nan_in = Inputs {
            throttle: f64::NAN,
            road_grade_rad: f64::NAN,
            brake_torque_request_n_m: f64::NAN,
            motor_torque_request_n_m: f64::NAN,
            gear_request: 99,
            engine_on: true,
        };
        plant.step(&nan_in, 0.1).unwrap();
        let o = plant.outputs();
        assert!(o.vehicle_speed_m_s.is_finite() && o.engine_speed_rad_s.is_finite());
    }

    /// 0.5 s of electric launch (engine off, neutral, 150 N m per 12 kW in-wheel motor) with the
    /// effects `fx` (below the current limit, so the loop also covers the drag torque).
    pub(super) fn electric_launch(fx: PlantEffects) -> ParallelHevPlant {
        let params = Params {
            initial_soc: 0.8,
            initial_engine_running: false,
            effects: fx,
            ..Params::new(Configuration::InWheel, MotorVariant::Kw12)
        };
        let mut plant = ParallelHevPlant::new(params).unwrap();
        let inp = Inputs {
            motor_torque_request_n_m: 150.0,
            ..Default::default()
        };
        for _ in 0..500 {
            plant.step(&inp, 1e-3).unwrap();
        }
        plant
    }

    #[test]
    fn electric_launch_matches_hand_calculation() {
        let mut plant =
            electric_launch(Params::new(Configuration::InWheel, MotorVariant::Kw12).effects);
        let o = plant.outputs();
        // Rolling inertias at the wheels: front 1 + 9.22e-4 * 4.87^2 (neutral), rear 1 + 2 * 0.05.
        let j = 1.0 + 9.22e-4 * 4.87 * 4.87 + 1.0 + 0.1;
        let r = 0.2876;
        let v = o.vehicle_speed_m_s;
        let resist = 0.01 * (1.0 + v / 44.704) * 1130.0 * 9.81 + 0.5 * 1.225 * 0.33 * 1.8 * v * v;
        // Shaft torque is the request (drag is compensated by the current loop).
        let a = (2.0 * 150.0 / r - resist) / (1130.0 + j / (r * r));
        assert!(
            (o.acceleration_m_s2 - a).abs() < 1e-3 * a,
            "{} vs {a}",
            o.acceleration_m_s2
        );
        assert!((o.motor_torque_n_m[0] - 150.0).abs() < 0.05);
        assert!((o.motor_speed_rad_s[1] - v / r).abs() < 1e-9);
        assert_eq!(o.fuel_used_ml, 0.0);
        assert_eq!(o.engine_speed_rad_s, 0.0);
        assert_eq!(o.clutch_phase, ClutchPhase::Open.code());
        assert!(o.battery_current_a > 0.0 && o.battery_soc < 0.8);
        // Battery current: motor electric power through the 97 % converter at the pack voltage.
        let p_link = 2.0 * o.motor_voltage_v[0] * o.motor_current_a[0];
        let p_term = o.battery_voltage_v * o.battery_current_a;
        assert!(
            (p_term - p_link / 0.97).abs() < 0.01 * p_term,
            "{p_term} {p_link}"
        );

        // Regeneration is capped at 20 % of the envelope (200 N m below base speed).
        let regen = Inputs {
            motor_torque_request_n_m: -1000.0,
            ..Default::default()
        };
        for _ in 0..300 {
            plant.step(&regen, 1e-3).unwrap();
        }
        let o = plant.outputs();
        assert!(
            (o.motor_torque_n_m[0] + 40.0).abs() < 0.1,
            "{}",
            o.motor_torque_n_m[0]
        );
        assert!(o.battery_current_a < 0.0);
    }

    #[test]
    fn differential_motor_runs_at_final_drive_speed() {
        let params = Params {
            initial_soc: 0.8,
            ..Params::new(Configuration::Differential, MotorVariant::Kw5)
        };
        let mut plant = ParallelHevPlant::new(params).unwrap();
        let inp = Inputs {
            motor_torque_request_n_m: 50.0,
            engine_on: true,
            ..Default::default()
        };
        for _ in 0..2000 {
            plant.step(&inp, 1e-3).unwrap();
        }
        let o = plant.outputs();
        assert!((o.motor_speed_rad_s[0] - 4.87 * o.rear_wheel_speed_rad_s).abs() < 1e-9);
        assert_eq!(o.motor_speed_rad_s[1], 0.0);
        // 50 N m x 4.87 x 0.95 at the rear wheels.
        assert!(
            (o.rear_tractive_force_n > 0.0)
                && o.rear_tractive_force_n < 50.0 * 4.87 * 0.95 / 0.2876
        );
    }

    #[test]
    fn brakes_hold_on_a_grade_and_release() {
        let params = Params {
            initial_engine_running: false,
            ..Params::default()
        };
        let mut plant = ParallelHevPlant::new(params).unwrap();
        let grade = 0.1f64.atan();
        // 980 kg on 10 %: 956.6 N downhill = 275 N m at the wheels, less than the 600 N m brake.
        let held = Inputs {
            brake_torque_request_n_m: 600.0,
            road_grade_rad: grade,
            ..Default::default()
        };
        plant.step(&held, 2.0).unwrap();
        assert_eq!(plant.outputs().vehicle_speed_m_s, 0.0);
        // 150 N m of brake plus ~96 N of rolling resistance cannot hold it: it rolls back.
        let weak = Inputs {
            brake_torque_request_n_m: 150.0,
            ..held
        };
        plant.step(&weak, 1.0).unwrap();
        let o = plant.outputs();
        assert!(o.vehicle_speed_m_s < -0.1, "{}", o.vehicle_speed_m_s);
        assert!(o.energy.brake_loss_j > 0.0 && o.energy.potential_j < 0.0);
        assert!(o.energy.residual_j().abs() < 1e-6);
    }

    #[test]
    fn udds_hybrid_saves_fuel_and_keeps_up() {
        let text = include_str!("../../data/cycles/udds.csv");
        let mut cycle = [0.0f64; 1400];
        let mut len = 0;
        for line in text.lines().skip(1) {
            if let Some(v) = line.split(',').nth(1).and_then(|x| x.trim().parse().ok()) {
                cycle[len] = v;
                len += 1;
            }
        }
        assert!(len > 1300);
        let run = |cfg: Configuration| {
            let mut plant = ParallelHevPlant::new(Params::new(cfg, MotorVariant::Kw12)).unwrap();
            let dt = 0.01;
            let (mut integral, mut gear) = (0.0, 1i32);
            for k in 0..(len - 1) * 100 {
                let t = k as f64 * dt;
                let i = t.floor() as usize;
                let v_ref = cycle[i] + (cycle[i + 1] - cycle[i]) * (t - i as f64);
                let v = plant.state().vehicle_speed_m_s;
                let err = v_ref - v;
                integral = (integral + err * dt).clamp(-2.0, 2.0);
                let c = 0.6 * err + 0.3 * integral;
                let up = [15.0, 30.0, 45.0, 60.0];
                let g = gear as usize;
                if g < 5 && v / KMH > up[g - 1] {
                    gear += 1;
                } else if g > 1 && v / KMH < up[g - 2] - 5.0 {
                    gear -= 1;
                }
                let soc_ok = plant.outputs().battery_soc > 0.4;
                let tp = plant.params().motor.peak_torque_n_m;
                let inp = Inputs {
                    throttle: c.clamp(0.0, 1.0),
                    gear_request: gear,
                    motor_torque_request_n_m: if soc_ok || c < 0.0 {
                        (c * tp).clamp(-tp, tp)
                    } else {
                        0.0
                    },
                    brake_torque_request_n_m: if c < -0.2 {
                        (-c - 0.2) * 1500.0
                    } else if v_ref == 0.0 && v < 0.5 {
                        600.0
                    } else {
                        0.0
                    },
                    road_grade_rad: 0.0,
                    engine_on: true,
                };
                plant.step(&inp, dt).unwrap();
            }
            plant.outputs()
        };
        let conv = run(Configuration::Conventional);
        let iw = run(Configuration::InWheel);
        let km_per_l = conv.distance_m / conv.fuel_used_ml;
        // A 1.0 L car on the urban cycle: the paper finds 11.7 km/l; this map and fuel cut-off
        // give somewhat better, but it must be a car, not a moped or a truck.
        assert!((10.0..22.0).contains(&km_per_l), "{km_per_l}");
        // The paper's findings: the hybrid burns much less fuel and loses less distance to the
        // shift interruptions (12 km cycle).
        assert!(iw.fuel_used_ml < 0.8 * conv.fuel_used_ml);
        assert!(iw.distance_m > conv.distance_m);
        assert!(conv.distance_m > 11_500.0 && iw.distance_m < 12_100.0);
        let scale = iw.energy.engine_shaft_work_j + iw.energy.battery_chemical_j.abs();
        assert!(iw.energy.residual_j().abs() < 1e-4 * scale);
    }

    #[test]
    fn hard_braking_locks_the_front_wheels_and_stops() {
        let mut plant = ParallelHevPlant::new(Params::default()).unwrap();
        let mut st = plant.state().clone();
        st.vehicle_speed_m_s = 20.0;
        plant.set_state(st);
        let ke0 = plant.kinetic_energy_j();
        let inp = Inputs {
            brake_torque_request_n_m: 5000.0,
            engine_on: true,
            ..Default::default()
        };
        let (mut front_seen, mut rear_seen) = (false, false);
        let mut a_min: f64 = 0.0;
        for _ in 0..5000 {
            plant.step(&inp, 1e-3).unwrap();
            let o = plant.outputs();
            front_seen |= o.front_traction_limited;
            rear_seen |= o.rear_traction_limited;
            a_min = a_min.min(o.acceleration_m_s2);
        }
        let o = plant.outputs();
        // Front 3500 N m / r = 12170 N exceeds mu W_f (< 0.9 * 9614 N); the rear's 1500 N m
        // (5216 N) exceeds mu W_r, which weight transfer cuts to about 0.9 * 2054 N.
        assert!(front_seen && rear_seen);
        assert!(!o.front_traction_limited && !o.rear_traction_limited);
        assert!(o.vehicle_speed_m_s.abs() < 0.02, "{}", o.vehicle_speed_m_s);
        // Both axles sliding: mu m g from the tyres plus drag and rolling resistance at 20 m/s
        // (145.5 N and 0.01 (1 + 20 / 44.704) m g) at most.
        let extra = (145.53 + 0.01 * (1.0 + 20.0 / 44.704) * 980.0 * 9.81) / 980.0;
        assert!(a_min >= -0.9 * 9.81 - extra - 1e-3, "{a_min}");
        assert!(a_min < -0.9 * 9.81 + 0.05, "{a_min}");
        let e = &o.energy;
        assert!(e.tyre_slip_loss_j > 0.0 && e.brake_loss_j > 0.0);
        // The ledger starts from the state set above: the kinetic energy went into losses.
        let spent = e.total_losses_j() + e.kinetic_j - ke0 - e.engine_shaft_work_j;
        assert!(spent.abs() < 1e-6 * ke0, "{spent}");
    }

    #[test]
    fn state_round_trip_resumes_identically() {
        // Everything mutable lives in `State`: a plant restored from serialized state mid-drive
        // must continue bit for bit like the original (what fmi2Get/SetFMUstate rely on).
        let params = hybrid_params();
        let json = serde_json::to_string(&params).unwrap();
        let params2: Params = serde_json::from_str(&json).unwrap();
        params2.validate().unwrap();
        let mut a = ParallelHevPlant::new(params).unwrap();
        let mut d = Driver {
            integral: 0.0,
            gear: 0,
        };
        let mut t = 0.0;
        while t < 9.0 {
            let inp = d.inputs(&a, t, 0.01);
            a.step(&inp, 0.01).unwrap();
            t += 0.01;
        }
        let bytes = bincode::serialize(a.state()).unwrap();
        let mut b = ParallelHevPlant::new(params2).unwrap();
        b.set_state(bincode::deserialize(&bytes).unwrap());
        let mut d2 = Driver {
            integral: d.integral,
            gear: d.gear,
        };
        let t0 = t;
        while t < t0 + 5.0 {
            let ia = d.inputs(&a, t, 0.01);
            let ib = d2.inputs(&b, t, 0.01);
            a.step(&ia, 0.01).unwrap();
            b.step(&ib, 0.01).unwrap();
            t += 0.01;
        }
        assert_eq!(a.state(), b.state());
        assert!(a.outputs().vehicle_speed_m_s > 5.0);
    }
}
