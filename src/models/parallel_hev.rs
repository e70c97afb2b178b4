//! `ParallelHev`: the plant of the parallel-HEV paper, wired to `plants::parallel_hev`.

use crate::components::dc_motor::DcMotorParams;
use crate::components::engine_lag::EngineLag;
use crate::components::half_shaft::HalfShaft;
use crate::components::starter::StartStop;
use crate::components::vehicle_body::{DrivelineLosses, GradeProfile};
use crate::fmi2::generated::parallel_hev::{v, INFO, N_BOOLEAN, N_INTEGER, N_REAL};
use crate::fmi2::vars::{ModelInfo, Store};
use crate::model::{clamp_input, Log, Model, Resources, StepError};
use crate::plants::parallel_hev::{
    Configuration, Inputs, MotorVariant, ParallelHevPlant, Params, SlipCurve, State,
};
use serde::{Deserialize, Serialize};

/// The plant is built from the parameters at initialization. Its FMU state is the parameter set
/// plus the dynamic state; restoring rebuilds the plant from the parameters (the engine map is
/// embedded in the library and identical to the shipped resource files).
#[derive(Clone, Default)]
pub struct ParallelHev {
    plant: Option<ParallelHevPlant>,
}

#[derive(Serialize, Deserialize)]
struct Saved {
    params: Option<Params>,
    state: Option<State>,
}

impl Serialize for ParallelHev {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        Saved {
            params: self.plant.as_ref().map(|p| p.params().clone()),
            state: self.plant.as_ref().map(|p| p.state().clone()),
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for ParallelHev {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let saved = Saved::deserialize(d)?;
        let plant = match (saved.params, saved.state) {
            (Some(p), Some(st)) => {
                let mut plant = ParallelHevPlant::new(p).map_err(serde::de::Error::custom)?;
                plant.set_state(st);
                Some(plant)
            }
            _ => None,
        };
        Ok(ParallelHev { plant })
    }
}

fn params(s: &Store) -> Result<Params, String> {
    let configuration = match s[v::CONFIGURATION] {
        0 => Configuration::Conventional,
        1 => Configuration::Differential,
        2 => Configuration::InWheel,
        c => return Err(format!("configuration {c} is not 0, 1 or 2")),
    };
    let variant = match s[v::MOTOR_VARIANT] {
        5 => MotorVariant::Kw5,
        12 => MotorVariant::Kw12,
        m => return Err(format!("motor_variant {m} is not 5 or 12 (kW)")),
    };
    let mut p = Params::new(configuration, variant);
    p.body.mass_kg = s[v::MASS_KG];
    p.body.tyre_radius_m = s[v::TYRE_RADIUS_M];
    p.body.drag_coefficient = if s[v::EFFECT_AERO_DRAG] {
        s[v::DRAG_COEFFICIENT]
    } else {
        0.0
    };
    p.body.frontal_area_m2 = s[v::FRONTAL_AREA_M2];
    p.body.air_density_kg_per_m3 = s[v::AIR_DENSITY_KG_M3];
    p.body.rolling_f0 = s[v::ROLLING_F0];
    p.body.rolling_f1_s_per_m = if s[v::EFFECT_ROLLING_SPEED_DEPENDENCE] {
        s[v::ROLLING_F1_S_M]
    } else {
        0.0
    };
    p.traction.wheelbase_m = s[v::WHEELBASE_M];
    p.traction.cg_height_m = s[v::CG_HEIGHT_M];
    p.traction.cg_to_front_axle_m = s[v::CG_TO_FRONT_AXLE_M];
    p.traction.cg_to_rear_axle_m = s[v::CG_TO_REAR_AXLE_M];
    p.traction.friction_coefficient = s[v::ROAD_FRICTION];
    p.engine.inertia_kg_m2 = s[v::ENGINE_INERTIA_KG_M2];
    p.engine.idle_speed_rad_s = s[v::IDLE_SPEED_RAD_S];
    p.engine.fuel_density_kg_per_l = s[v::FUEL_DENSITY_KG_M3] / 1000.0;
    p.gearbox.ratios = [
        s[v::GEAR_RATIO_1],
        s[v::GEAR_RATIO_2],
        s[v::GEAR_RATIO_3],
        s[v::GEAR_RATIO_4],
        s[v::GEAR_RATIO_5],
    ];
    p.gearbox.gear_inertias_kg_m2 = [
        s[v::GEAR_INERTIA_1_KG_M2],
        s[v::GEAR_INERTIA_2_KG_M2],
        s[v::GEAR_INERTIA_3_KG_M2],
        s[v::GEAR_INERTIA_4_KG_M2],
        s[v::GEAR_INERTIA_5_KG_M2],
    ];
    p.gearbox.differential_ratio = s[v::DIFFERENTIAL_RATIO];
    p.gearbox.differential_inertia_kg_m2 = s[v::DIFFERENTIAL_INERTIA_KG_M2];
    p.gearbox.wheels_inertia_kg_m2 = s[v::WHEELS_INERTIA_KG_M2];
    p.gearbox.efficiency = s[v::DRIVELINE_EFFICIENCY];
    p.clutch.friction_coefficient = s[v::CLUTCH_FRICTION_COEFFICIENT];
    p.clutch.faces = s[v::CLUTCH_FACES];
    p.clutch.outer_radius_m = s[v::CLUTCH_OUTER_RADIUS_M];
    p.clutch.inner_radius_m = s[v::CLUTCH_INNER_RADIUS_M];
    p.clutch.normal_force_n = s[v::CLUTCH_NORMAL_FORCE_N];
    p.clutch.disengage_time_s = s[v::SHIFT_DISENGAGE_TIME_S];
    p.clutch.synchronise_time_s = s[v::SHIFT_SYNCHRONISE_TIME_S];
    p.clutch.engage_time_s = s[v::SHIFT_ENGAGE_TIME_S];
    p.motor = DcMotorParams {
        torque_constant_v_s_per_rad: s[v::MOTOR_TORQUE_CONSTANT_V_S_RAD],
        armature_resistance_ohm: s[v::MOTOR_ARMATURE_RESISTANCE_OHM],
        armature_inductance_h: s[v::MOTOR_ARMATURE_INDUCTANCE_H],
        regen_fraction: if s[v::EFFECT_REGEN_LIMIT] {
            s[v::REGEN_FRACTION]
        } else {
            1.0
        },
        ..p.motor
    };
    if s[v::EFFECT_MOTOR_CURRENT_DYNAMICS] {
        p.motor.current_bandwidth_rad_s = s[v::MOTOR_CURRENT_BANDWIDTH_RAD_S];
    } else {
        p.motor.ideal_current = true;
    }
    if s[v::EFFECT_ROAD_GRADE] {
        let mut g =
            GradeProfile::parse(s.str(v::GRADE_TABLE)).map_err(|e| format!("grade_table: {e}"))?;
        let scale = s[v::GRADE_SCALE];
        g.grade_rad.iter_mut().for_each(|x| *x *= scale);
        p.road_grade_profile = Some(g);
    }
    if s[v::EFFECT_ENGINE_LAG] {
        p.effects.engine_lag = Some(EngineLag {
            time_constant_s: s[v::ENGINE_LAG_TIME_CONSTANT_S],
        });
    }
    if s[v::EFFECT_DRIVELINE_LOSSES] {
        p.effects.driveline_losses = Some(DrivelineLosses {
            constant_n_m: s[v::DRIVELINE_LOSS_CONSTANT_N_M],
            fraction: s[v::DRIVELINE_LOSS_FRACTION],
        });
    }
    if s[v::EFFECT_ROTATING_INERTIA] {
        p.effects.extra_rotating_inertia_kg_m2 = s[v::EXTRA_ROTATING_INERTIA_KG_M2];
    }
    p.effects.ideal_shift = !s[v::EFFECT_CLUTCH_SLIP];
    if s[v::EFFECT_ENGINE_START_STOP] {
        p.effects.start_stop = Some(StartStop {
            starter_torque_n_m: s[v::STARTER_TORQUE_N_M],
            firing_speed_rad_s: s[v::FIRING_SPEED_RAD_S],
            start_fuel_kg: s[v::START_FUEL_KG],
        });
    }
    if s[v::EFFECT_DRIVELINE_COMPLIANCE] {
        p.effects.compliance = Some(HalfShaft {
            stiffness_n_m_per_rad: s[v::DRIVELINE_STIFFNESS_N_M_RAD],
            damping_n_m_s_per_rad: s[v::DRIVELINE_DAMPING_N_M_S_RAD],
        });
    }
    if s[v::EFFECT_TYRE_SLIP] {
        p.effects.tyre_slip = Some(SlipCurve {
            stiffness_b: s[v::TYRE_SLIP_STIFFNESS],
            shape_c: s[v::TYRE_SLIP_SHAPE],
        });
    }
    p.battery.capacity_ah = s[v::BATTERY_CAPACITY_A_H];
    p.battery.cells_in_series = s[v::BATTERY_CELLS_IN_SERIES];
    if s[v::EFFECT_BATTERY_RESISTANCE] {
        p.battery.r0_cell_ohm = s[v::BATTERY_R0_CELL_OHM];
        p.battery.r1_cell_ohm = s[v::BATTERY_R1_CELL_OHM];
        p.battery.c1_cell_f = s[v::BATTERY_C1_CELL_F];
    } else {
        p.battery.r0_cell_ohm = 0.0;
        p.battery.r1_cell_ohm = 0.0;
    }
    p.battery.dc_link_voltage_v = s[v::DC_LINK_VOLTAGE_V];
    p.battery.converter_efficiency = s[v::CONVERTER_EFFICIENCY];
    p.brake.front_share = s[v::BRAKE_FRONT_SHARE];
    p.initial_soc = s[v::INITIAL_SOC];
    p.internal_step_s = s[v::INTERNAL_STEP_S];
    if (p.traction.cg_to_front_axle_m + p.traction.cg_to_rear_axle_m - p.traction.wheelbase_m).abs()
        > 1e-6
    {
        return Err(format!(
            "cg_to_front_axle ({}) + cg_to_rear_axle ({}) must equal the wheelbase ({})",
            p.traction.cg_to_front_axle_m, p.traction.cg_to_rear_axle_m, p.traction.wheelbase_m
        ));
    }
    if p.clutch.inner_radius_m >= p.clutch.outer_radius_m {
        return Err("clutch_inner_radius must be smaller than clutch_outer_radius".into());
    }
    Ok(p)
}

/// Inputs clamped to their physical ranges (a warning once per cause).
fn inputs(s: &Store, log: &mut dyn Log) -> Inputs {
    let throttle = clamp_input(log, "throttle", s[v::THROTTLE], 0.0, 1.0, "");
    let mut gear = s[v::GEAR_REQUEST];
    if !(0..=5).contains(&gear) {
        log.warn_once(
            "gear_request",
            &format!("gear_request {gear} clamped to 0..5"),
        );
        gear = gear.clamp(0, 5);
    }
    let brake = clamp_input(
        log,
        "brake_torque_request",
        s[v::BRAKE_TORQUE_REQUEST_N_M],
        0.0,
        f64::INFINITY,
        "N.m",
    );
    let grade = clamp_input(log, "road_grade", s[v::ROAD_GRADE_RAD], -0.5, 0.5, "rad");
    Inputs {
        throttle,
        gear_request: gear,
        motor_torque_request_n_m: s[v::MOTOR_TORQUE_REQUEST_N_M],
        brake_torque_request_n_m: brake,
        road_grade_rad: grade,
        engine_on: s[v::ENGINE_ON],
    }
}

impl Model for ParallelHev {
    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn resource_files() -> Vec<(&'static str, &'static [u8])> {
        vec![
            (
                "si_1l_full_load.csv",
                include_bytes!("../../data/engines/si_1l_full_load.csv"),
            ),
            (
                "si_1l_bsfc.csv",
                include_bytes!("../../data/engines/si_1l_bsfc.csv"),
            ),
            (
                "ENGINE_DATA_README.md",
                include_bytes!("../../data/engines/README.md"),
            ),
        ]
    }

    fn documentation() -> &'static str {
        include_str!("../../modelDescription/ParallelHev.html")
    }

    fn instantiate(resources: &Resources) -> Result<Self, String> {
        // The maps must parse: a corrupt shipped map is caught here as well as by the manifest.
        let full = resources.text("si_1l_full_load.csv")?;
        let bsfc = resources.text("si_1l_bsfc.csv")?;
        crate::components::engine_map::EngineMap::from_csv(&full, &bsfc)
            .map_err(|e| format!("{}: {e}", resources.describe("si_1l_*.csv")))?;
        Ok(ParallelHev { plant: None })
    }

    fn initialize(&mut self, s: &mut Store, log: &mut dyn Log) -> Result<(), String> {
        let p = params(s)?;
        let plant = ParallelHevPlant::new(p)?;
        self.plant = Some(plant);
        self.update_outputs(s, log);
        Ok(())
    }

    fn max_internal_step_s(&self, s: &Store) -> f64 {
        s[v::INTERNAL_STEP_S]
    }

    fn step(
        &mut self,
        s: &mut Store,
        _t: f64,
        dt: f64,
        log: &mut dyn Log,
    ) -> Result<(), StepError> {
        let u = inputs(s, log);
        let plant = self
            .plant
            .as_mut()
            .ok_or_else(|| StepError::Error("the plant is not initialized".into()))?;
        plant.set_tunable(s[v::AIR_DENSITY_KG_M3], s[v::ROAD_FRICTION]);
        let gear_before = plant.gear();
        plant.step(&u, dt).map_err(StepError::Discard)?;
        let gear_after = plant.gear();
        if gear_after != gear_before {
            log.event(&format!("gear {gear_before} -> {gear_after}"));
        }
        Ok(())
    }

    fn step_n(
        &mut self,
        s: &mut Store,
        _t: f64,
        dt: f64,
        n: u64,
        log: &mut dyn Log,
    ) -> Result<(), (u64, StepError)> {
        // The inputs are held over the communication step: read and clamp them once.
        let u = inputs(s, log);
        let plant = self
            .plant
            .as_mut()
            .ok_or_else(|| (0, StepError::Error("the plant is not initialized".into())))?;
        plant.set_tunable(s[v::AIR_DENSITY_KG_M3], s[v::ROAD_FRICTION]);
        let mut gear = plant.gear();
        plant
            .step_repeated(&u, dt, n, |p, _| {
                let g = p.gear();
                if g != gear {
                    log.event(&format!("gear {gear} -> {g}"));
                    gear = g;
                }
            })
            .map_err(|(k, e)| (k, StepError::Discard(e)))
    }

    fn update_outputs(&mut self, s: &mut Store, _log: &mut dyn Log) {
        let Some(plant) = &self.plant else { return };
        let o = plant.outputs();
        // One size test for the writes below instead of a bounds check per output.
        s.assert_sizes(N_REAL, N_INTEGER, N_BOOLEAN);
        s[v::VEHICLE_SPEED_M_S] = o.vehicle_speed_m_s;
        s[v::ACCELERATION_M_S2] = o.acceleration_m_s2;
        s[v::JERK_M_S3] = o.jerk_m_s3;
        s[v::DISTANCE_M] = o.distance_m;
        s[v::ENGINE_SPEED_RAD_S] = o.engine_speed_rad_s;
        s[v::ENGINE_TORQUE_N_M] = o.engine_torque_n_m;
        s[v::FUEL_RATE_KG_S] = o.fuel_rate_kg_s;
        s[v::FUEL_USED_ML] = o.fuel_used_ml;
        s[v::GEAR] = o.gear;
        s[v::CLUTCH_SLIP_SPEED_RAD_S] = o.clutch_slip_rad_s;
        s[v::CLUTCH_LOCKED] = o.clutch_locked;
        s[v::CLUTCH_PHASE] = o.clutch_phase;
        s[v::CLUTCH_CAPACITY_N_M] = o.clutch_capacity_n_m;
        s[v::CLUTCH_TORQUE_N_M] = o.clutch_torque_n_m;
        s[v::ENGINE_WHEEL_TORQUE_N_M] = o.engine_wheel_torque_n_m;
        s[v::MOTOR1_SPEED_RAD_S] = o.motor_speed_rad_s[0];
        s[v::MOTOR1_TORQUE_N_M] = o.motor_torque_n_m[0];
        s[v::MOTOR1_CURRENT_A] = o.motor_current_a[0];
        s[v::MOTOR1_VOLTAGE_V] = o.motor_voltage_v[0];
        s[v::MOTOR2_SPEED_RAD_S] = o.motor_speed_rad_s[1];
        s[v::MOTOR2_TORQUE_N_M] = o.motor_torque_n_m[1];
        s[v::MOTOR2_CURRENT_A] = o.motor_current_a[1];
        s[v::MOTOR2_VOLTAGE_V] = o.motor_voltage_v[1];
        s[v::BATTERY_CURRENT_A] = o.battery_current_a;
        s[v::BATTERY_VOLTAGE_V] = o.battery_voltage_v;
        s[v::BATTERY_SOC] = o.battery_soc;
        s[v::FRONT_WHEEL_SPEED_RAD_S] = o.front_wheel_speed_rad_s;
        s[v::REAR_WHEEL_SPEED_RAD_S] = o.rear_wheel_speed_rad_s;
        s[v::FRONT_TRACTIVE_FORCE_N] = o.front_tractive_force_n;
        s[v::REAR_TRACTIVE_FORCE_N] = o.rear_tractive_force_n;
        s[v::FRONT_TRACTION_LIMIT_N] = o.front_traction_limit_n;
        s[v::REAR_TRACTION_LIMIT_N] = o.rear_traction_limit_n;
        s[v::FRONT_TRACTION_LIMITED] = o.front_traction_limited;
        s[v::REAR_TRACTION_LIMITED] = o.rear_traction_limited;
        s[v::DRIVELINE_LOSS_TORQUE_N_M] = o.driveline_loss_torque_n_m;
        s[v::STARTER_SHAFT_TORQUE_N_M] = o.starter_torque_n_m;
        s[v::STARTER_WORK_J] = o.energy.starter_work_j;
        s[v::FRONT_SHAFT_TORQUE_N_M] = o.front_shaft_torque_n_m;
        s[v::FRONT_SHAFT_TWIST_RAD] = o.front_shaft_twist_rad;
        s[v::FRONT_TYRE_SLIP] = o.front_tyre_slip;
        s[v::REAR_TYRE_SLIP] = o.rear_tyre_slip;
        let e = &o.energy;
        s[v::ENGINE_SHAFT_WORK_J] = e.engine_shaft_work_j;
        s[v::FUEL_ENERGY_J] = e.fuel_energy_j;
        s[v::BATTERY_CHEMICAL_ENERGY_J] = e.battery_chemical_j;
        s[v::TOTAL_LOSSES_J] = e.total_losses_j();
        s[v::KINETIC_ENERGY_J] = e.kinetic_j;
        s[v::POTENTIAL_ENERGY_J] = e.potential_j;
        s[v::ENERGY_RESIDUAL_J] = e.residual_j();
    }

    fn audit_scenarios() -> Vec<Vec<(&'static str, f64)>> {
        vec![
            vec![
                ("configuration", 2.0),
                ("throttle", 0.3),
                ("motor_torque_request", 50.0),
                ("road_grade", 0.01),
            ],
            vec![
                ("configuration", 1.0),
                ("motor_variant", 5.0),
                ("brake_torque_request", 10.0),
            ],
            // The effects that are on in the paper switched off, the grade table on.
            vec![
                ("configuration", 2.0),
                ("initial_soc", 0.7),
                ("motor_torque_request", -50.0),
                ("effect_aero_drag", 0.0),
                ("effect_rolling_speed_dependence", 0.0),
                ("effect_road_grade", 1.0),
                ("effect_regen_limit", 0.0),
                ("effect_battery_resistance", 0.0),
                ("effect_motor_current_dynamics", 0.0),
            ],
            // Every effect beyond the paper on, the slipping shift off.
            vec![
                ("configuration", 1.0),
                ("initial_soc", 0.7),
                ("throttle", 0.4),
                ("motor_torque_request", 30.0),
                ("effect_engine_lag", 1.0),
                ("effect_engine_start_stop", 1.0),
                ("effect_clutch_slip", 0.0),
                ("effect_driveline_losses", 1.0),
                ("effect_rotating_inertia", 1.0),
                ("effect_driveline_compliance", 1.0),
                ("effect_tyre_slip", 1.0),
            ],
        ]
    }
}

#[cfg(test)]
mod effect_tests {
    use super::*;
    use crate::model::NullLog;

    struct Run {
        motor_torque: Vec<f64>,
        motor_current: Vec<f64>,
        battery_voltage: Vec<f64>,
        battery_current: Vec<f64>,
        speed: Vec<f64>,
    }

    /// In-wheel hybrid from rest, engine off: 2 s of motoring at 100 N m per motor, then 2 s of a 150 N m
    /// regenerative request, with some flags changed.
    fn run(flags: &[(crate::fmi2::vars::BooleanVar, bool)], table: Option<&str>) -> Run {
        let res = Resources::embedded(&ParallelHev::resource_files());
        let mut m = ParallelHev::instantiate(&res).unwrap();
        let mut s = Store::with_start_values(&INFO);
        s[v::CONFIGURATION] = 2;
        s[v::INITIAL_SOC] = 0.7;
        for (f, x) in flags {
            s[*f] = *x;
        }
        if let Some(t) = table {
            s.set_str(v::GRADE_TABLE, t);
        }
        let mut log = NullLog::default();
        m.initialize(&mut s, &mut log).unwrap();
        let mut r = Run {
            motor_torque: vec![],
            motor_current: vec![],
            battery_voltage: vec![],
            battery_current: vec![],
            speed: vec![],
        };
        s[v::ENGINE_ON] = false;
        s[v::GEAR_REQUEST] = 0;
        for k in 0..400 {
            s[v::MOTOR_TORQUE_REQUEST_N_M] = if k < 200 { 100.0 } else { -150.0 };
            m.step(&mut s, k as f64 * 0.01, 0.01, &mut log).unwrap();
            m.update_outputs(&mut s, &mut log);
            r.motor_torque.push(s[v::MOTOR1_TORQUE_N_M]);
            r.motor_current.push(s[v::MOTOR1_CURRENT_A]);
            r.battery_voltage.push(s[v::BATTERY_VOLTAGE_V]);
            r.battery_current.push(s[v::BATTERY_CURRENT_A]);
            r.speed.push(s[v::VEHICLE_SPEED_M_S]);
        }
        r
    }

    #[test]
    fn new_effect_flags_reach_the_plant_parameters() {
        let mut s = Store::with_start_values(&INFO);
        let p = params(&s).unwrap();
        // Off by default (clutch_slip on): the paper's plant.
        assert_eq!(
            p.effects,
            crate::plants::parallel_hev::PlantEffects::default()
        );
        s[v::EFFECT_ENGINE_LAG] = true;
        s[v::ENGINE_LAG_TIME_CONSTANT_S] = 0.25;
        s[v::EFFECT_ENGINE_START_STOP] = true;
        s[v::STARTER_TORQUE_N_M] = 30.0;
        s[v::EFFECT_CLUTCH_SLIP] = false;
        s[v::EFFECT_DRIVELINE_LOSSES] = true;
        s[v::DRIVELINE_LOSS_CONSTANT_N_M] = 7.0;
        s[v::EFFECT_ROTATING_INERTIA] = true;
        s[v::EXTRA_ROTATING_INERTIA_KG_M2] = 2.5;
        s[v::EFFECT_DRIVELINE_COMPLIANCE] = true;
        s[v::DRIVELINE_STIFFNESS_N_M_RAD] = 20_000.0;
        s[v::EFFECT_TYRE_SLIP] = true;
        s[v::TYRE_SLIP_STIFFNESS] = 8.0;
        let fx = params(&s).unwrap().effects;
        assert_eq!(fx.engine_lag.unwrap().time_constant_s, 0.25);
        assert_eq!(fx.start_stop.unwrap().starter_torque_n_m, 30.0);
        assert!(fx.ideal_shift);
        assert_eq!(fx.driveline_losses.unwrap().constant_n_m, 7.0);
        assert_eq!(fx.extra_rotating_inertia_kg_m2, 2.5);
        assert_eq!(fx.compliance.unwrap().stiffness_n_m_per_rad, 20_000.0);
        let slip = fx.tyre_slip.unwrap();
        assert_eq!((slip.stiffness_b, slip.shape_c), (8.0, 1.65));
        // A shape that never reaches the peak is refused with the parameter's name.
        s[v::TYRE_SLIP_SHAPE] = 1.0;
        let e = params(&s).unwrap().validate().unwrap_err();
        assert!(e.contains("tyre_slip_shape"), "{e}");
    }

    #[test]
    fn effect_flags_switch_the_plant_physics() {
        let nominal = run(&[], None);
        // Paper: regeneration limited to 20 % of the envelope (40 N m at low speed).
        assert!(
            nominal.motor_torque[399] > -41.0,
            "{}",
            nominal.motor_torque[399]
        );
        let regen = run(&[(v::EFFECT_REGEN_LIMIT, false)], None);
        assert!(
            (regen.motor_torque[399] + 150.0).abs() < 2.0,
            "{}",
            regen.motor_torque[399]
        );
        // Ideal battery: the terminal voltage no longer sags with the current.
        let ideal = run(&[(v::EFFECT_BATTERY_RESISTANCE, false)], None);
        let sag = |r: &Run| r.battery_voltage[1] - r.battery_voltage[199];
        assert!(ideal.battery_current[150] > 10.0);
        assert!(
            sag(&ideal).abs() < 0.05 && sag(&nominal) > 0.3,
            "{} {}",
            sag(&ideal),
            sag(&nominal)
        );
        // Instant current: the torque is there at the first sample.
        let instant = run(&[(v::EFFECT_MOTOR_CURRENT_DYNAMICS, false)], None);
        assert!(
            (instant.motor_torque[0] - 100.0).abs() < 1e-9,
            "{}",
            instant.motor_torque[0]
        );
        assert!(nominal.motor_torque[0] < 99.0);
        let i_ss = nominal.motor_current[150];
        assert!((instant.motor_current[150] - i_ss).abs() < 0.01 * i_ss);
        // Grade table: 5 % uphill from the start slows the car.
        let hill = run(&[(v::EFFECT_ROAD_GRADE, true)], Some("0:0.05"));
        assert!(nominal.speed[399] - hill.speed[399] > 0.5);
        let no_aero = run(
            &[
                (v::EFFECT_AERO_DRAG, false),
                (v::EFFECT_ROLLING_SPEED_DEPENDENCE, false),
            ],
            None,
        );
        assert!(no_aero.speed[399] > nominal.speed[399]);
    }
}
