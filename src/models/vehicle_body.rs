//! `VehicleBody`: longitudinal dynamics shared by both seed vehicles.

use crate::components::vehicle_body::{BodyInputs, BodyParams, BodyState};
use crate::fmi2::generated::vehicle_body::{v, INFO};
use crate::fmi2::vars::{ModelInfo, Store};
use crate::model::{Log, Model, Resources, StepError};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct VehicleBody {
    state: BodyState,
    acceleration_m_s2: f64,
    jerk_m_s3: f64,
}

fn params(s: &Store) -> BodyParams {
    BodyParams {
        mass_kg: s[v::MASS_KG],
        wheel_radius_m: s[v::WHEEL_RADIUS_M],
        rotating_inertia_kg_m2: s[v::ROTATING_INERTIA_KG_M2],
        drag_area_m2: s[v::DRAG_AREA_M2],
        air_density_kg_m3: s[v::AIR_DENSITY_KG_M3],
        rolling_f0: s[v::ROLLING_F0],
        rolling_f1_s_m: s[v::ROLLING_F1_S_M],
        gravity_m_s2: s[v::GRAVITY_M_S2],
    }
}

/// Inputs, clamped to their physical ranges (a warning once per cause).
fn inputs(s: &Store, log: &mut dyn Log) -> BodyInputs {
    let mut brake = s[v::BRAKE_TORQUE_N_M];
    if brake < 0.0 {
        log.warn_once(
            "brake_torque<0",
            &format!("brake_torque {brake} N.m < 0 clamped to 0 (it is a magnitude)"),
        );
        brake = 0.0;
    }
    let mut grade = s[v::ROAD_GRADE_RAD];
    if grade.abs() > 0.5 {
        log.warn_once(
            "road_grade",
            &format!("road_grade {grade} rad clamped to +-0.5 rad (the validity range)"),
        );
        grade = grade.clamp(-0.5, 0.5);
    }
    BodyInputs {
        drive_torque_n_m: s[v::DRIVE_TORQUE_N_M],
        brake_torque_n_m: brake,
        road_grade_rad: grade,
    }
}

impl Model for VehicleBody {
    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn documentation() -> &'static str {
        include_str!("../../modelDescription/VehicleBody.html")
    }

    fn instantiate(_resources: &Resources) -> Result<Self, String> {
        Ok(VehicleBody::default())
    }

    fn initialize(&mut self, s: &mut Store, log: &mut dyn Log) -> Result<(), String> {
        params(s).validate()?;
        self.state = BodyState {
            speed_m_s: s[v::INITIAL_SPEED_M_S],
            ..Default::default()
        };
        self.jerk_m_s3 = 0.0;
        self.acceleration_m_s2 = params(s).acceleration(&self.state, &inputs(s, log));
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
        let p = params(s);
        let u = inputs(s, log);
        let was_held = self.state.held;
        let a = p.step(&mut self.state, &u, dt);
        if self.state.held != was_held {
            log.event(if self.state.held {
                "vehicle at rest, held"
            } else {
                "vehicle starts moving"
            });
        }
        let raw_jerk = (a - self.acceleration_m_s2) / dt;
        let tau = s[v::JERK_FILTER_TIME_S];
        self.jerk_m_s3 += dt / (tau + dt) * (raw_jerk - self.jerk_m_s3);
        self.acceleration_m_s2 = a;
        if !self.state.speed_m_s.is_finite() {
            return Err(StepError::Discard(format!(
                "speed became {}",
                self.state.speed_m_s
            )));
        }
        Ok(())
    }

    fn update_outputs(&mut self, s: &mut Store, log: &mut dyn Log) {
        let p = params(s);
        let u = inputs(s, log);
        let st = &self.state;
        let f = p.forces(st.speed_m_s, &u);
        let a = p.acceleration(st, &u);
        // Friction-like forces at rest only act as far as needed to hold the vehicle.
        let brake_acting = if st.speed_m_s == 0.0 {
            let net = (f.tractive_n - f.grade_n).abs();
            (net - f.rolling_n).clamp(0.0, f.brake_n)
        } else {
            f.brake_n
        };
        s[v::SPEED_M_S] = st.speed_m_s;
        s[v::ACCELERATION_M_S2] = a;
        s[v::JERK_M_S3] = self.jerk_m_s3;
        s[v::DISTANCE_M] = st.distance_m;
        s[v::TRACTIVE_FORCE_N] = f.tractive_n;
        s[v::ROLLING_RESISTANCE_FORCE_N] = f.rolling_n;
        s[v::AERO_DRAG_FORCE_N] = f.aero_n;
        s[v::GRADE_FORCE_N] = f.grade_n;
        s[v::BRAKE_FORCE_N] = brake_acting;
        s[v::KINETIC_ENERGY_J] = p.kinetic_energy_j(st);
        s[v::POTENTIAL_ENERGY_J] = p.potential_energy_j(st);
        s[v::DISSIPATED_ENERGY_J] = st.dissipated_j;
        s[v::DRIVE_WORK_J] = st.drive_work_j;
        s[v::HELD] = st.held || (st.speed_m_s == 0.0 && a == 0.0);
    }

    fn audit_scenarios() -> Vec<Vec<(&'static str, f64)>> {
        vec![vec![
            ("initial_speed", 10.0),
            ("drive_torque", 100.0),
            ("road_grade", 0.01),
        ]]
    }
}
