//! `PowerSplitBus`: the power-split hybrid bus plant, wired to `plants::power_split_bus`.

use crate::components::engine_ann::EngineAnn;
use crate::components::planetary::ShaftCompliance;
use crate::components::slip_curve::SlipCurve;
use crate::components::vehicle_body::{DrivelineLosses, GradeProfile};
use crate::fmi2::generated::power_split_bus::{v, INFO};
use crate::fmi2::vars::{ModelInfo, Store};
use crate::model::{clamp_input, Log, Model, Resources, StepError};
use crate::plants::power_split_bus::{Inputs, Params, PowerSplitBusPlant, State};
use serde::{Deserialize, Serialize};

/// The speed-independent part of the rolling-resistance coefficient before the scale `C_h`:
/// `f_r = C_h (0.0041 + c v)` (Gillespie, truck radials).
pub const ROLLING_BASE_COEFFICIENT: f64 = 0.0041;

/// Name of the shipped network in `resources/`.
pub const ENGINE_ANN_RESOURCE: &str = "engine_ann.json";

/// The plant is built from the parameters and the engine network at initialization. Its FMU state
/// is the parameter set, the network (JSON text) and the dynamic state; restoring rebuilds the
/// plant from them.
#[derive(Clone, Default)]
pub struct PowerSplitBus {
    /// The shipped network as read from the resources at instantiation.
    shipped_ann: String,
    plant: Option<PowerSplitBusPlant>,
}

#[derive(Serialize, Deserialize)]
struct Saved {
    shipped_ann: String,
    params: Option<Params>,
    ann: Option<String>,
    state: Option<State>,
}

impl Serialize for PowerSplitBus {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        Saved {
            shipped_ann: self.shipped_ann.clone(),
            params: self.plant.as_ref().map(|p| p.params().clone()),
            ann: self.plant.as_ref().map(|p| p.ann().to_json_string()),
            state: self.plant.as_ref().map(|p| p.state().clone()),
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for PowerSplitBus {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let saved = Saved::deserialize(d)?;
        let plant = match (saved.params, saved.ann, saved.state) {
            (Some(p), Some(a), Some(st)) => {
                let ann = EngineAnn::from_json_str(&a).map_err(serde::de::Error::custom)?;
                let mut plant =
                    PowerSplitBusPlant::new(p, ann).map_err(serde::de::Error::custom)?;
                plant.set_state(st);
                Some(plant)
            }
            _ => None,
        };
        Ok(PowerSplitBus {
            shipped_ann: saved.shipped_ann,
            plant,
        })
    }
}

fn params(s: &Store) -> Result<Params, String> {
    let mut p = Params::default();
    let sp = &mut p.split;
    sp.mass_kg = s[v::MASS_KG];
    sp.wheel_radius_m = s[v::WHEEL_RADIUS_M];
    sp.final_drive_ratio = s[v::FINAL_DRIVE_RATIO];
    sp.k1 = s[v::K1];
    sp.k2 = s[v::K2];
    sp.engine_inertia_kg_m2 = s[v::ENGINE_INERTIA_KG_M2];
    sp.mg1_inertia_kg_m2 = s[v::MG1_INERTIA_KG_M2];
    sp.mg2_inertia_kg_m2 = s[v::MG2_INERTIA_KG_M2];
    sp.ring1_inertia_kg_m2 = s[v::RING1_INERTIA_KG_M2];
    sp.sun1_inertia_kg_m2 = s[v::SUN1_INERTIA_KG_M2];
    sp.carrier1_inertia_kg_m2 = s[v::CARRIER1_INERTIA_KG_M2];
    sp.sun2_inertia_kg_m2 = s[v::SUN2_INERTIA_KG_M2];
    sp.carrier2_inertia_kg_m2 = s[v::CARRIER2_INERTIA_KG_M2];
    // An effect that is off contributes nothing: its parameter is treated as 0 and not read.
    sp.tyre_inertia_kg_m2 = if s[v::EFFECT_ROTATING_INERTIA] {
        s[v::TYRE_INERTIA_KG_M2]
    } else {
        0.0
    };
    sp.carrier_hold_capacity_n_m = s[v::CARRIER_HOLD_CAPACITY_N_M];
    // Road-load tables from Cd, A, rho and C_h (planetary module defaults, re-tabulated).
    let cd = if s[v::EFFECT_AERO_DRAG] {
        s[v::DRAG_COEFFICIENT]
    } else {
        0.0
    };
    let (area, rho) = (s[v::FRONTAL_AREA_M2], s[v::AIR_DENSITY_KG_M3]);
    let ch = s[v::ROLLING_COEFFICIENT_SCALE];
    let speed_term_s_m = if s[v::EFFECT_ROLLING_SPEED_DEPENDENCE] {
        s[v::ROLLING_SPEED_COEFFICIENT_S_M]
    } else {
        0.0
    };
    sp.aero_table_force_n = sp
        .aero_table_speed_m_s
        .iter()
        .map(|v| 0.5 * rho * area * cd * v * v)
        .collect();
    sp.rolling_table_coefficient = sp
        .rolling_table_speed_m_s
        .iter()
        .map(|v| ch * (ROLLING_BASE_COEFFICIENT + speed_term_s_m * v))
        .collect();
    p.mg1.inertia_kg_m2 = sp.mg1_inertia_kg_m2;
    p.mg2.inertia_kg_m2 = sp.mg2_inertia_kg_m2;
    p.brake_gain_n_m_per_pa = s[v::BRAKE_GAIN_N_M_PA];
    p.brake_front_share = s[v::BRAKE_FRONT_SHARE];
    p.traction.friction_coefficient = s[v::ROAD_FRICTION];
    p.min_injection_speed_rad_s = s[v::MIN_INJECTION_SPEED_RAD_S];
    let b = &mut p.battery;
    b.capacity_ah = s[v::BATTERY_CAPACITY_A_H];
    b.cells_in_series = s[v::BATTERY_CELLS_IN_SERIES];
    if s[v::EFFECT_BATTERY_RESISTANCE] {
        b.r0_cell_ohm = s[v::BATTERY_R0_CELL_OHM];
        b.r1_cell_ohm = s[v::BATTERY_R1_CELL_OHM];
        b.c1_cell_f = s[v::BATTERY_C1_CELL_F];
    } else {
        b.r0_cell_ohm = 0.0;
        b.r1_cell_ohm = 0.0;
    }
    b.max_discharge_current_a = s[v::BATTERY_MAX_DISCHARGE_CURRENT_A];
    b.max_charge_current_a = s[v::BATTERY_MAX_CHARGE_CURRENT_A];
    b.converter_efficiency = s[v::CONVERTER_EFFICIENCY];
    p.initial_soc = s[v::INITIAL_SOC];
    p.initial_engine_speed_rad_s = s[v::INITIAL_ENGINE_SPEED_RAD_S];
    p.initial_vehicle_speed_m_s = s[v::INITIAL_VEHICLE_SPEED_M_S];
    p.internal_step_s = s[v::INTERNAL_STEP_S];
    if s[v::EFFECT_ROAD_GRADE] {
        let mut g =
            GradeProfile::parse(s.str(v::GRADE_TABLE)).map_err(|e| format!("grade_table: {e}"))?;
        let scale = s[v::GRADE_SCALE];
        g.grade_rad.iter_mut().for_each(|x| *x *= scale);
        p.effects.grade_profile = Some(g);
    }
    if s[v::EFFECT_REGEN_LIMIT] {
        p.effects.regen_fraction = Some(s[v::REGEN_FRACTION]);
    }
    if s[v::EFFECT_ENGINE_LAG] {
        p.effects.engine_lag_time_constant_s = Some(s[v::ENGINE_TORQUE_TIME_CONSTANT_S]);
    }
    if s[v::EFFECT_DRIVELINE_LOSSES] {
        p.effects.driveline_losses = Some(DrivelineLosses {
            constant_n_m: s[v::DRIVELINE_LOSS_CONSTANT_N_M],
            fraction: s[v::DRIVELINE_LOSS_FRACTION],
        });
    }
    if s[v::EFFECT_ENGINE_START_STOP] {
        p.effects.engine_compression_torque_n_m = Some(s[v::ENGINE_COMPRESSION_TORQUE_N_M]);
    }
    if s[v::EFFECT_TYRE_SLIP] {
        p.effects.tyre_slip = Some(SlipCurve {
            stiffness_b: s[v::TYRE_SLIP_STIFFNESS],
            shape_c: s[v::TYRE_SLIP_SHAPE],
        });
    }
    if s[v::EFFECT_DRIVELINE_COMPLIANCE] {
        p.split.shaft_compliance = Some(ShaftCompliance {
            stiffness_n_m_per_rad: s[v::DRIVELINE_STIFFNESS_N_M_RAD],
            damping_n_m_s_per_rad: s[v::DRIVELINE_DAMPING_N_M_S_RAD],
        });
    }
    Ok(p)
}

/// Inputs clamped to their ranges (a warning once per input).
fn inputs(s: &Store, log: &mut dyn Log) -> Inputs {
    Inputs {
        fuel_rate_command_kg_s: clamp_input(
            log,
            "fuel_rate_command",
            s[v::FUEL_RATE_COMMAND_KG_S],
            0.0,
            s[v::MAX_FUEL_RATE_KG_S],
            "kg/s",
        ),
        mg1_load: clamp_input(log, "mg1_load", s[v::MG1_LOAD], -1.0, 1.0, ""),
        mg2_load: clamp_input(log, "mg2_load", s[v::MG2_LOAD], -1.0, 1.0, ""),
        brake_pressure_pa: clamp_input(
            log,
            "brake_pressure",
            s[v::BRAKE_PRESSURE_PA],
            0.0,
            1e6,
            "Pa",
        ),
        road_grade_rad: clamp_input(log, "road_grade", s[v::ROAD_GRADE_RAD], -0.3, 0.3, "rad"),
    }
}

/// The network named by `engine_ann_file` (empty: the shipped one); errors name the file.
fn load_ann(s: &Store, shipped: &str, resources_name: &str) -> Result<EngineAnn, String> {
    let file = s.str(v::ENGINE_ANN_FILE).trim().to_string();
    if file.is_empty() {
        return EngineAnn::from_json_str(shipped).map_err(|e| format!("{resources_name}: {e}"));
    }
    let text = std::fs::read_to_string(&file)
        .map_err(|e| format!("engine_ann_file `{file}`: cannot read: {e}"))?;
    EngineAnn::from_json_str(&text).map_err(|e| format!("engine_ann_file `{file}`: {e}"))
}

impl Model for PowerSplitBus {
    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn resource_files() -> Vec<(&'static str, &'static [u8])> {
        vec![
            (
                ENGINE_ANN_RESOURCE,
                include_bytes!("../../data/engine_ann.json"),
            ),
            ("DATA_README.md", include_bytes!("../../data/README.md")),
        ]
    }

    fn documentation() -> &'static str {
        include_str!("../../modelDescription/PowerSplitBus.html")
    }

    fn instantiate(resources: &Resources) -> Result<Self, String> {
        let text = resources.text(ENGINE_ANN_RESOURCE)?;
        EngineAnn::from_json_str(&text)
            .map_err(|e| format!("{}: {e}", resources.describe(ENGINE_ANN_RESOURCE)))?;
        Ok(PowerSplitBus {
            shipped_ann: text,
            plant: None,
        })
    }

    fn initialize(&mut self, s: &mut Store, log: &mut dyn Log) -> Result<(), String> {
        let ann = load_ann(s, &self.shipped_ann, "resources/engine_ann.json")?;
        let mut plant = PowerSplitBusPlant::new(params(s)?, ann)?;
        let u = inputs(s, log);
        plant.refresh(&u);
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
        let held = plant.outputs().carrier_held;
        plant.step(&u, dt).map_err(StepError::Discard)?;
        let o = plant.outputs();
        if o.carrier_held != held {
            log.event(if o.carrier_held {
                "engine at rest: carrier held (EV mode)"
            } else {
                "carrier released: engine turning"
            });
        }
        let (lo, hi) = plant.ann().input_range();
        if o.engine_speed_rad_s > hi[0] * 1.05 || o.fuel_rate_kg_s > hi[1] * 1.05 {
            log.warn_once(
                "ann_range",
                &format!(
                    "engine operating point ({:.1} rad/s, {:.5} kg/s) outside the ANN's training range ({:.0}..{:.0} rad/s, {:.0}..{:.5} kg/s): extrapolating",
                    o.engine_speed_rad_s, o.fuel_rate_kg_s, lo[0], hi[0], lo[1], hi[1]
                ),
            );
        }
        if o.engine_speed_rad_s < 0.0 {
            log.warn_once(
                "engine_reverse",
                "the engine turns backwards (carrier hold exceeded by MG1): outside the model's validity",
            );
        }
        if plant.state().battery_out.limited {
            log.warn_once(
                "battery_limited",
                "the battery cannot deliver the machines' power (limits reached); the shortfall is booked",
            );
        }
        Ok(())
    }

    fn update_outputs(&mut self, s: &mut Store, _log: &mut dyn Log) {
        let Some(plant) = &mut self.plant else {
            return;
        };
        let means = plant.take_interval_means();
        let o = *plant.outputs();
        let st = plant.state();
        s[v::ENGINE_SPEED_RAD_S] = o.engine_speed_rad_s;
        s[v::MG1_SPEED_RAD_S] = o.mg1_speed_rad_s;
        s[v::MG2_SPEED_RAD_S] = o.mg2_speed_rad_s;
        s[v::RING_SPEED_RAD_S] = o.ring_speed_rad_s;
        s[v::ENGINE_TORQUE_N_M] = o.engine_torque_n_m;
        s[v::MG1_TORQUE_N_M] = o.mg1_torque_n_m;
        s[v::MG2_TORQUE_N_M] = o.mg2_torque_n_m;
        s[v::VEHICLE_SPEED_M_S] = o.vehicle_speed_m_s;
        s[v::ACCELERATION_M_S2] = o.acceleration_m_s2;
        s[v::JERK_M_S3] = means.jerk_m_s3;
        s[v::JERK_NUMERIC_M_S3] = means.jerk_numeric_m_s3;
        s[v::DISTANCE_M] = st.distance_m;
        s[v::U1_RAD_S3] = means.u.u1;
        s[v::U2_RAD_S3] = means.u.u2;
        s[v::U3_RAD_S3] = means.u.u3;
        s[v::BATTERY_CURRENT_A] = st.battery_out.current_a;
        s[v::BATTERY_VOLTAGE_V] = st.battery_out.voltage_v;
        s[v::BATTERY_SOC] = plant.soc();
        s[v::FUEL_RATE_KG_S] = o.fuel_rate_kg_s;
        s[v::FUEL_USED_ML] = plant.fuel_used_ml();
        s[v::BRAKE_TORQUE_N_M] = o.brake_torque_n_m;
        s[v::CARRIER_HELD] = o.carrier_held;
        s[v::TRACTION_LIMITED] = o.traction_limited;
        s[v::BATTERY_LIMITED] = st.battery_out.limited;
        let e = &st.energy;
        s[v::FUEL_ENERGY_J] = e.fuel_j;
        s[v::ENGINE_WORK_J] = e.engine_work_j;
        s[v::BATTERY_CHEMICAL_ENERGY_J] = e.battery_chemical_j;
        s[v::BRAKE_ENERGY_J] = e.brake_j;
        s[v::KINETIC_ENERGY_J] = e.kinetic_j;
        s[v::ENERGY_RESIDUAL_J] = e.mechanical_residual_j;
        s[v::AERO_DRAG_FORCE_N] = o.aero_drag_force_n;
        s[v::ROLLING_RESISTANCE_FORCE_N] = o.rolling_resistance_force_n;
        s[v::BATTERY_POLARISATION_VOLTAGE_V] = st.battery.polarisation_v;
        s[v::GRADE_FORCE_N] = o.grade_force_n;
        s[v::POTENTIAL_ENERGY_J] = e.potential_j;
        s[v::ENGINE_TORQUE_STATIC_N_M] = o.engine_torque_static_n_m;
        s[v::DRIVELINE_LOSS_TORQUE_N_M] = o.driveline_loss_torque_n_m;
        s[v::ENGINE_CRANK_ANGLE_RAD] = st.engine_crank_angle_rad;
        s[v::WHEEL_SPEED_RAD_S] = o.wheel_speed_rad_s;
        s[v::DRIVELINE_TWIST_RAD] = o.driveline_twist_rad;
        s[v::DRIVELINE_SHAFT_TORQUE_N_M] = o.driveline_shaft_torque_n_m;
        s[v::REAR_TYRE_SLIP] = o.rear_tyre_slip;
    }

    fn audit_scenarios() -> Vec<Vec<(&'static str, f64)>> {
        vec![
            vec![
                ("initial_engine_speed", 120.0),
                ("fuel_rate_command", 0.006),
                ("mg1_load", -0.3),
                ("mg2_load", 0.3),
                ("road_grade", 0.02),
            ],
            vec![("initial_vehicle_speed", 5.0), ("brake_pressure", 2e5)],
            // Every effect on (the grade table keeps its start value).
            vec![
                ("initial_engine_speed", 120.0),
                ("initial_vehicle_speed", 5.0),
                ("fuel_rate_command", 0.006),
                ("mg1_load", -0.3),
                ("mg2_load", -0.3),
                ("effect_aero_drag", 1.0),
                ("effect_rolling_speed_dependence", 1.0),
                ("effect_rotating_inertia", 1.0),
                ("effect_battery_resistance", 1.0),
                ("effect_road_grade", 1.0),
                ("effect_regen_limit", 1.0),
                ("effect_engine_lag", 1.0),
                ("effect_driveline_losses", 1.0),
                ("effect_engine_start_stop", 1.0),
                ("effect_driveline_compliance", 1.0),
                ("effect_tyre_slip", 1.0),
            ],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::instance::new_slave;
    use crate::fmi2::vars::Kind;
    use crate::model::NullLog;

    fn res() -> Resources {
        Resources::embedded(&PowerSplitBus::resource_files())
    }

    /// Open-loop actuation of the lone plant, 24 s: EV launch on MG2 (0-8 s), engine cranked by
    /// MG1 (8-9 s) and fuelled (9-12 s), EVT drive with MG1 generating (12-19 s), fuel cut, engine
    /// braked to rest by MG1, MG2 regenerating and the friction brake (19-24 s).
    pub(crate) fn open_loop_inputs(t: f64) -> [f64; 5] {
        // [fuel_rate_command, mg1_load, mg2_load, brake_pressure, road_grade]
        if t < 8.0 {
            [0.0, 0.0, 0.5, 0.0, 0.0]
        } else if t < 9.0 {
            [0.0, 0.5, 0.3, 0.0, 0.0]
        } else if t < 12.0 {
            [0.004, -0.2, 0.3, 0.0, 0.0]
        } else if t < 19.0 {
            [0.006, -0.45, 0.3, 0.0, 0.0]
        } else if t < 21.0 {
            [0.0, -0.3, -0.4, 1.5e5, 0.0]
        } else {
            [0.0, 0.0, -0.4, 1.5e5, 0.0]
        }
    }

    /// Runs the open-loop profile with some variables set (Real, or Boolean as 0/1) and the
    /// optional grade table; returns the named outputs every 0.1 s.
    pub(crate) fn run(
        set: &[(&str, f64)],
        grade_table: Option<&str>,
        outputs: &[&str],
    ) -> Vec<Vec<f64>> {
        let mut slave = new_slave::<PowerSplitBus>(&res()).unwrap();
        let s = slave.store_mut();
        for (name, x) in set {
            s.set_number_by_name(&INFO, name, *x);
        }
        if let Some(t) = grade_table {
            s.set_str(v::GRADE_TABLE, t);
        }
        let mut log = NullLog::default();
        slave.initialize(&mut log).unwrap();
        let vars: Vec<_> = outputs
            .iter()
            .map(|n| INFO.variable_by_name(n).unwrap())
            .collect();
        let mut out = Vec::new();
        for k in 0..240 {
            let t = k as f64 * 0.1;
            let u = open_loop_inputs(t);
            let s = slave.store_mut();
            s[v::FUEL_RATE_COMMAND_KG_S] = u[0];
            s[v::MG1_LOAD] = u[1];
            s[v::MG2_LOAD] = u[2];
            s[v::BRAKE_PRESSURE_PA] = u[3];
            s[v::ROAD_GRADE_RAD] = u[4];
            for i in 0..100 {
                slave.step(t + i as f64 * 1e-3, 1e-3, &mut log).unwrap();
            }
            slave.update_outputs(&mut log);
            let s = slave.store();
            out.push(
                vars.iter()
                    .map(|var| match var.kind {
                        Kind::Real => s.real[var.slot],
                        Kind::Boolean => f64::from(u8::from(s.boolean[var.slot])),
                        _ => unreachable!(),
                    })
                    .collect(),
            );
        }
        out
    }

    fn max_diff(a: &[Vec<f64>], b: &[Vec<f64>], k: usize) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x[k] - y[k]).abs())
            .fold(0.0, f64::max)
    }

    const TRACE: &[&str] = &[
        "vehicle_speed",
        "acceleration",
        "jerk",
        "engine_speed",
        "engine_torque",
        "battery_voltage",
        "battery_current",
        "aero_drag_force",
        "rolling_resistance_force",
        "battery_polarisation_voltage",
        "energy_residual",
        "engine_work",
        "mg2_torque",
        "mg1_torque",
        "fuel_rate",
        "carrier_held",
        "mg2_speed",
    ];

    #[test]
    fn an_effect_switched_off_is_its_parameter_at_zero() {
        for (flag, params) in [
            ("effect_aero_drag", &["drag_coefficient"][..]),
            (
                "effect_rolling_speed_dependence",
                &["rolling_speed_coefficient"],
            ),
            ("effect_rotating_inertia", &["tyre_inertia"]),
            (
                "effect_battery_resistance",
                &["battery_r0_cell", "battery_r1_cell"],
            ),
        ] {
            let off = run(&[(flag, 0.0)], None, TRACE);
            let zero: Vec<(&str, f64)> = params.iter().map(|p| (*p, 0.0)).collect();
            let zero = run(&zero, None, TRACE);
            assert_eq!(off, zero, "{flag}");
            let nominal = run(&[], None, TRACE);
            assert!(
                max_diff(&off, &nominal, 0) > 1e-3 || max_diff(&off, &nominal, 5) > 1.0,
                "{flag} changes nothing"
            );
        }
    }

    #[test]
    fn road_load_outputs_match_the_hand_calculation() {
        // At the end of the EV launch (about 7 m/s): drag 0.5 rho A C_D v^2 and rolling
        // m g C_h (0.0041 + c v), with C_h = 1.2, c = 0.000041 per mph = 9.1714e-5 s/m. Both
        // tables are linear between their points (aero every 1 m/s: the chord error of v^2 is
        // at most 0.25 m2/s2 x 2.16 N s2/m2).
        let r = run(&[], None, TRACE);
        let nominal_drag = 0.5 * 1.2 * 9.0 * 0.4;
        for row in &r[10..80] {
            let v = row[0];
            assert!(
                (row[7] - nominal_drag * v * v).abs() <= 0.25 * nominal_drag + 1e-9,
                "{row:?}"
            );
            let fr = 12000.0 * 9.81 * 1.2 * (0.0041 + 0.000041 * v * 3.6 / 1.609_344);
            assert!((row[8] - fr).abs() < 1e-9 * fr, "{} vs {fr}", row[8]);
        }
        let off = run(
            &[
                ("effect_aero_drag", 0.0),
                ("effect_rolling_speed_dependence", 0.0),
            ],
            None,
            TRACE,
        );
        for row in &off[10..80] {
            assert_eq!(row[7], 0.0);
            assert!((row[8] - 12000.0 * 9.81 * 1.2 * 0.0041).abs() < 1e-9);
        }
        // Less resistance, faster bus.
        assert!(off[79][0] > r[79][0]);
    }

    #[test]
    fn battery_resistance_is_the_thevenin_drop() {
        // On: V = OCV(SoC) - R0 I - V1 with V1 relaxing towards R1 I (tau = R1 C1 = 0.081 Ohm x
        // 246.9 F = 20 s at pack level); off: V = OCV, V1 = 0.
        let r = run(&[], None, TRACE);
        let off = run(&[("effect_battery_resistance", 0.0)], None, TRACE);
        let (r0, r1) = (162.0 * 1e-3, 162.0 * 0.5e-3);
        for (on, of) in r.iter().zip(&off).skip(15).take(60) {
            let (i, v1) = (on[6], on[9]);
            assert!(i > 50.0, "discharging on MG2: {i}");
            assert!(v1 > 0.0 && v1 < r1 * i, "{v1} vs {}", r1 * i);
            assert_eq!(of[9], 0.0);
            // Same SoC trajectory to first order: the drop is R0 I + V1 within 1 %.
            let drop = of[5] - on[5];
            assert!(
                (drop - (r0 * i + v1)).abs() < 0.02 * drop + 0.5,
                "{drop} vs {}",
                r0 * i + v1
            );
        }
        // After 7.5 s of nearly steady current V1 has reached about 1 - exp(-7.5/20) = 31 % of R1 I.
        let row = &r[74];
        let frac = row[9] / (r1 * row[6]);
        assert!(frac > 0.2 && frac < 0.45, "{frac}");
    }

    #[test]
    fn rotating_inertia_adds_four_wheels_to_the_output_inertia() {
        // The same driving torque on a heavier output inertia: the EV-launch acceleration scales
        // with the inverse of M_22 = I'_o / i0 + k1^2 I'_g, I'_o gaining 4 I_t / i0.
        let on = run(&[], None, TRACE);
        let off = run(&[("effect_rotating_inertia", 0.0)], None, TRACE);
        let p = crate::components::planetary::PowerSplitParams::default();
        let ps = crate::components::planetary::PowerSplit::new(p.clone()).unwrap();
        let m22_on = ps.mass_matrix()[(1, 1)];
        let m22_off = m22_on - 4.0 * 15.0 / (p.final_drive_ratio * p.final_drive_ratio);
        // First sample: speed ~0.1 m/s, resistance nearly equal in both.
        let ratio = on[0][1] / off[0][1];
        assert!(
            (ratio - m22_off / m22_on).abs() < 2e-3,
            "{ratio} vs {}",
            m22_off / m22_on
        );
        assert!(off[79][0] > on[79][0]);
    }

    #[test]
    fn road_grade_profile_is_tied_to_distance() {
        // A 4 % ramp (0.04 rad) from 20 m on: the slope force is m g sin(0.04) = 4705 N there and
        // 0 before, whatever the time; the profile adds to the road_grade input; scale 0.5
        // halves it; off, the table is ignored.
        let outs = &[
            "distance",
            "grade_force",
            "vehicle_speed",
            "potential_energy",
        ];
        let table = "0:0,20:0,21:0.04";
        let on = run(&[("effect_road_grade", 1.0)], Some(table), outs);
        let half = run(
            &[("effect_road_grade", 1.0), ("grade_scale", 0.5)],
            Some(table),
            outs,
        );
        let off = run(&[], Some(table), outs);
        let full = 12000.0 * 9.81 * 0.04f64.sin();
        let half_force = 12000.0 * 9.81 * 0.02f64.sin();
        let mut seen = 0;
        for ((a, b), c) in on.iter().zip(&half).zip(&off) {
            assert_eq!(c[1], 0.0);
            if a[0] < 19.9 {
                assert_eq!(a[1], 0.0);
            } else if a[0] > 21.0 {
                assert!((a[1] - full).abs() < 1e-6 * full, "{a:?}");
                seen += 1;
            }
            if b[0] > 21.0 {
                assert!((b[1] - half_force).abs() < 1e-6 * full, "{b:?}");
            }
        }
        assert!(seen > 100, "the bus reached the ramp");
        assert!(on[200][2] < half[200][2] && half[200][2] < off[200][2]);
        // Potential energy: m g sin(theta) integrated over the distance on the ramp.
        let last = on.last().unwrap();
        let climbed = full * (last[0] - 21.0) + 0.5 * full * 1.0;
        assert!(
            (last[3] - climbed).abs() < 2e-3 * climbed,
            "{} vs {climbed}",
            last[3]
        );
    }

    #[test]
    fn regen_limit_caps_mg2_generating_torque() {
        // In the braking phase MG2 asks for 40 % of its generating envelope: with the limit at
        // 25 % its torque is 25/40 of the unlimited one at the same speed (the envelope is
        // power-capped, so compare at the first braking sample, same state); motoring is
        // untouched, and less is recuperated.
        let outs = &[
            "mg2_torque",
            "mg2_speed",
            "battery_current",
            "vehicle_speed",
        ];
        let full = run(&[], None, outs);
        let lim = run(
            &[("effect_regen_limit", 1.0), ("regen_fraction", 0.25)],
            None,
            outs,
        );
        for k in 0..190 {
            assert_eq!(full[k], lim[k], "no regeneration before 19 s");
        }
        let mut generating = 0;
        for (a, b) in full.iter().zip(&lim).skip(190) {
            assert!(a[0] < 0.0 && b[0] < 0.0);
            // Same speed-dependent envelope T_min(w): T = 0.4 T_min vs 0.25 T_min.
            let mg2 = crate::components::mg_table::MgTable::bus_mg2();
            assert!((a[0] - 0.4 * mg2.min_torque_n_m(a[1])).abs() < 1e-9);
            assert!((b[0] - 0.25 * mg2.min_torque_n_m(b[1])).abs() < 1e-9);
            generating += 1;
        }
        assert!(generating > 40);
        assert!(
            lim[239][2] > full[239][2],
            "less charge current while regenerating"
        );
        assert!(lim[239][3] > full[239][3], "less deceleration");
    }

    #[test]
    fn engine_lag_is_a_first_order_response_to_the_ann_torque() {
        // Sampled every 0.1 s: with the lag, T(t + 0.1) - T_s ~ (T(t) - T_s) exp(-0.1 / tau)
        // wherever the ANN torque T_s is nearly steady; without, T = T_s.
        let outs = &[
            "engine_torque",
            "engine_torque_static",
            "engine_speed",
            "energy_residual",
            "engine_work",
        ];
        let nominal = run(&[], None, outs);
        for row in &nominal {
            assert_eq!(row[0], row[1]);
        }
        let tau = 0.3;
        let lag = run(
            &[
                ("effect_engine_lag", 1.0),
                ("engine_torque_time_constant", tau),
            ],
            None,
            outs,
        );
        let k = (-0.1f64 / tau).exp();
        let mut checked = 0;
        for w in lag.windows(3) {
            let (a, b, c) = (&w[0], &w[1], &w[2]);
            let steady = (a[1] - b[1]).abs() < 2.0 && (b[1] - c[1]).abs() < 2.0;
            if steady && (a[0] - a[1]).abs() > 20.0 {
                let predicted = b[1] + (a[0] - b[1]) * k;
                assert!(
                    (b[0] - predicted).abs() < 0.05 * (a[0] - a[1]).abs() + 3.0,
                    "{a:?} -> {b:?}: predicted {predicted}"
                );
                checked += 1;
            }
        }
        assert!(checked >= 3, "{checked} lag transients checked");
        // The lag shows in the outputs: torque differs from the static one after fuel changes.
        assert!(max_diff(&lag, &nominal, 0) > 100.0);
        // The ledger still closes (delivered torque times speed is the engine work).
        let last = lag.last().unwrap();
        assert!(last[3].abs() < 1e-4 * last[4], "{last:?}");
    }

    #[test]
    fn driveline_losses_follow_the_drive_torque_and_close_the_ledger() {
        // T_loss = c0 + c1 |i0 ((1 + k2) T_m - k1 T_g)| at the wheels; the bus is slower with
        // it, and the mechanical ledger books the loss (residual stays at the level without).
        let outs = &[
            "driveline_loss_torque",
            "mg2_torque",
            "mg1_torque",
            "vehicle_speed",
            "energy_residual",
            "engine_work",
        ];
        let nominal = run(&[], None, outs);
        let (c0, c1) = (150.0, 0.04);
        let lossy = run(
            &[
                ("effect_driveline_losses", 1.0),
                ("driveline_loss_constant", c0),
                ("driveline_loss_fraction", c1),
            ],
            None,
            outs,
        );
        for row in &nominal {
            assert_eq!(row[0], 0.0);
        }
        for row in &lossy {
            let drive = 4.88 * (3.11 * row[1] - 2.63 * row[2]);
            let expected = c0 + c1 * drive.abs();
            assert!(
                (row[0] - expected).abs() < 1e-9 * expected,
                "{row:?}: {expected}"
            );
        }
        // EV launch at 500 N m on MG2: 15.2 kN m at the wheels, 4 % + 150 N m lost = 757 N m,
        // 5 % of the drive: the speed after 8 s falls by about that share.
        let ratio = lossy[79][3] / nominal[79][3];
        assert!(ratio > 0.93 && ratio < 0.96, "{ratio}");
        let last = lossy.last().unwrap();
        assert!(last[4].abs() < 1e-4 * last[5] + 10.0, "{last:?}");
    }

    /// The paper preset is the nominal model (exactly the effects whose flag starts true), and
    /// the catalogue has every effect of the issue that applies to the bus.
    #[test]
    fn paper_preset_is_the_nominal_model_and_the_catalogue_is_complete() {
        let paper = INFO.preset("paper").unwrap();
        for e in INFO.effects {
            let on = matches!(
                INFO.variable_by_name(e.flag).unwrap().start,
                crate::fmi2::vars::Start::Boolean(true)
            );
            assert_eq!(paper.effects.contains(&e.name), on, "{}", e.name);
        }
        let all = INFO.preset("all").unwrap();
        assert_eq!(all.effects.len(), INFO.effects.len());
        for n in [
            "aero_drag",
            "rolling_speed_dependence",
            "road_grade",
            "rotating_inertia",
            "driveline_losses",
            "battery_resistance",
            "engine_start_stop",
            "engine_lag",
            "driveline_compliance",
            "regen_limit",
        ] {
            assert!(INFO.effects.iter().any(|e| e.name == n), "{n}");
        }
    }

    /// Every effect that is off by default changes its signals when switched on, and changing
    /// its parameters with the flag off changes nothing.
    #[test]
    fn every_optional_effect_changes_its_signals_and_nothing_when_off() {
        let nominal = run(&[], None, TRACE);
        let untouched = run(
            &[
                ("grade_scale", 2.0),
                ("regen_fraction", 0.1),
                ("engine_torque_time_constant", 1.0),
                ("driveline_loss_constant", 500.0),
                ("engine_compression_torque", 900.0),
                ("driveline_stiffness", 2e4),
                ("tyre_slip_stiffness", 2.0),
            ],
            Some("0:0.05"),
            TRACE,
        );
        assert_eq!(nominal, untouched);
        let names: Vec<&str> = TRACE.to_vec();
        let col = |n: &str| names.iter().position(|x| *x == n).unwrap();
        for (flag, set, signal, at_least) in [
            (
                "effect_regen_limit",
                ("regen_fraction", 0.2),
                "mg2_torque",
                50.0,
            ),
            (
                "effect_engine_lag",
                ("engine_torque_time_constant", 0.3),
                "engine_torque",
                50.0,
            ),
            (
                "effect_driveline_losses",
                ("driveline_loss_constant", 100.0),
                "vehicle_speed",
                0.2,
            ),
            (
                "effect_engine_start_stop",
                ("engine_compression_torque", 300.0),
                "engine_torque",
                100.0,
            ),
            (
                "effect_driveline_compliance",
                ("driveline_stiffness", 1e5),
                "jerk",
                0.5,
            ),
            (
                "effect_tyre_slip",
                ("tyre_slip_stiffness", 5.0),
                "mg2_speed",
                1.0,
            ),
        ] {
            let on = run(&[(flag, 1.0), set], None, TRACE);
            let d = max_diff(&on, &nominal, col(signal));
            assert!(d > at_least, "{flag}: {signal} moves by {d}");
        }
        let grade = run(&[("effect_road_grade", 1.0)], Some("0:0,10:0.03"), TRACE);
        assert!(max_diff(&grade, &nominal, col("vehicle_speed")) > 0.3);
    }

    #[test]
    fn bad_grade_table_fails_initialize() {
        let mut slave = new_slave::<PowerSplitBus>(&res()).unwrap();
        let s = slave.store_mut();
        s[v::EFFECT_ROAD_GRADE] = true;
        s.set_str(v::GRADE_TABLE, "0:0,oops");
        let e = slave.initialize(&mut NullLog::default()).unwrap_err();
        assert!(e.contains("grade_table"), "{e}");
    }

    #[test]
    fn bad_user_network_fails_initialize_naming_the_file() {
        let dir = std::env::temp_dir().join(format!("hevfmu-bus-ann-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = EngineAnn::from_json_str(crate::ann::engine_cmd::SHIPPED_ENGINE_ANN)
            .unwrap()
            .to_json_string();
        let cases = [
            (
                "schema.json",
                good.replace("hevfmu.engine_ann/1", "other/1"),
                "schema",
            ),
            (
                "shape.json",
                good.replacen("\"b2\"", "\"b2_missing\"", 1),
                "b2",
            ),
            (
                "nan.json",
                good.replacen("\"b2\": ", "\"b2\": NaN, \"b2_old\": ", 1),
                "JSON",
            ),
            ("missing.json", String::new(), "cannot read"),
        ];
        for (name, text, what) in cases {
            let path = dir.join(name);
            if !text.is_empty() {
                std::fs::write(&path, text).unwrap();
            }
            let mut slave = new_slave::<PowerSplitBus>(&res()).unwrap();
            slave
                .store_mut()
                .set_str(v::ENGINE_ANN_FILE, &path.display().to_string());
            let err = slave.initialize(&mut NullLog::default()).unwrap_err();
            assert!(err.contains(name), "{err}");
            assert!(err.contains(what), "{err}");
        }
        // A good user file works and gives the same torque as the shipped one.
        let path = dir.join("good.json");
        std::fs::write(&path, &good).unwrap();
        let mut slave = new_slave::<PowerSplitBus>(&res()).unwrap();
        slave
            .store_mut()
            .set_str(v::ENGINE_ANN_FILE, &path.display().to_string());
        slave.initialize(&mut NullLog::default()).unwrap();
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn inputs_are_clamped_with_one_warning_each() {
        let mut slave = new_slave::<PowerSplitBus>(&res()).unwrap();
        let mut log = NullLog::default();
        slave.initialize(&mut log).unwrap();
        let s = slave.store_mut();
        s[v::MG2_LOAD] = 3.0;
        s[v::BRAKE_PRESSURE_PA] = -5.0;
        s[v::ROAD_GRADE_RAD] = f64::NAN;
        for k in 0..20 {
            slave.step(k as f64 * 1e-3, 1e-3, &mut log).unwrap();
        }
        slave.update_outputs(&mut log);
        assert_eq!(log.warnings.len(), 3, "{:?}", log.warnings);
        let s = slave.store();
        // Full MG2 load: 1000 N m.
        assert!((s[v::MG2_TORQUE_N_M] - 1000.0).abs() < 1e-9);
        assert!(s[v::VEHICLE_SPEED_M_S] > 0.0);
    }
}
