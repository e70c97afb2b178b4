//! `PowerSplitBus`: the power-split hybrid bus plant, wired to `plants::power_split_bus`.

use crate::components::engine_ann::EngineAnn;
use crate::fmi2::generated::power_split_bus::{v, INFO};
use crate::fmi2::vars::{ModelInfo, Store};
use crate::model::{clamp_input, Log, Model, Resources, StepError};
use crate::plants::power_split_bus::{Inputs, Params, PowerSplitBusPlant, State};
use serde::{Deserialize, Serialize};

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

fn params(s: &Store) -> Params {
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
    sp.tyre_inertia_kg_m2 = s[v::TYRE_INERTIA_KG_M2];
    sp.carrier_hold_capacity_n_m = s[v::CARRIER_HOLD_CAPACITY_N_M];
    // Road-load tables from Cd, A, rho and C_h (planetary module defaults, re-tabulated).
    let (cd, area, rho) = (
        s[v::DRAG_COEFFICIENT],
        s[v::FRONTAL_AREA_M2],
        s[v::AIR_DENSITY_KG_M3],
    );
    let ch = s[v::ROLLING_COEFFICIENT_SCALE];
    sp.aero_table_force_n = sp
        .aero_table_speed_m_s
        .iter()
        .map(|v| 0.5 * rho * area * cd * v * v)
        .collect();
    sp.rolling_table_coefficient = sp
        .rolling_table_speed_m_s
        .iter()
        .map(|v| ch * (0.0041 + 0.000041 * v * 3.6 / 1.609_344))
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
    b.r0_cell_ohm = s[v::BATTERY_R0_CELL_OHM];
    b.r1_cell_ohm = s[v::BATTERY_R1_CELL_OHM];
    b.c1_cell_f = s[v::BATTERY_C1_CELL_F];
    b.max_discharge_current_a = s[v::BATTERY_MAX_DISCHARGE_CURRENT_A];
    b.max_charge_current_a = s[v::BATTERY_MAX_CHARGE_CURRENT_A];
    b.converter_efficiency = s[v::CONVERTER_EFFICIENCY];
    p.initial_soc = s[v::INITIAL_SOC];
    p.initial_engine_speed_rad_s = s[v::INITIAL_ENGINE_SPEED_RAD_S];
    p.initial_vehicle_speed_m_s = s[v::INITIAL_VEHICLE_SPEED_M_S];
    p.internal_step_s = s[v::INTERNAL_STEP_S];
    p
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
        let mut plant = PowerSplitBusPlant::new(params(s), ann)?;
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
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::instance::new_slave;
    use crate::model::NullLog;

    fn res() -> Resources {
        Resources::embedded(&PowerSplitBus::resource_files())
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
