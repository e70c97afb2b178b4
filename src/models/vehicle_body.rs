//! `VehicleBody`: longitudinal dynamics shared by both seed vehicles.

use crate::components::vehicle_body::{
    BodyEffects, BodyInputs, BodyParams, BodyState, Compliance, DrivelineLosses, GradeProfile,
    TyreSlip,
};
use crate::fmi2::generated::vehicle_body::{v, INFO};
use crate::fmi2::vars::{ModelInfo, Store};
use crate::model::{clamp_input, Log, Model, Resources, StepError};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct VehicleBody {
    state: BodyState,
    /// The optional effects, built from the (fixed) parameters at initialization.
    #[serde(default)]
    effects: BodyEffects,
    acceleration_m_s2: f64,
    /// The mean acceleration over the last communication step, (v(t) - v(t - h)) / h: the
    /// `acceleration` output once a step was taken. A point value jumps when the vehicle comes
    /// to rest just before or just after the output instant, so a fit of any parameter that
    /// moves the stop by a millisecond would see a 30-sigma step in one sample; the mean moves
    /// continuously with the stop (and is what an averaging accelerometer reports).
    #[serde(default)]
    mean_acceleration_m_s2: Option<f64>,
    jerk_m_s3: f64,
}

/// The rigid-body parameters; an effect that is off contributes nothing (its parameter is
/// treated as 0 and not read).
fn params(s: &Store) -> BodyParams {
    BodyParams {
        mass_kg: s[v::MASS_KG],
        wheel_radius_m: s[v::WHEEL_RADIUS_M],
        rotating_inertia_kg_m2: if s[v::EFFECT_ROTATING_INERTIA] {
            s[v::ROTATING_INERTIA_KG_M2]
        } else {
            0.0
        },
        drag_area_m2: if s[v::EFFECT_AERO_DRAG] {
            s[v::DRAG_AREA_M2]
        } else {
            0.0
        },
        air_density_kg_m3: s[v::AIR_DENSITY_KG_M3],
        rolling_f0: s[v::ROLLING_F0],
        rolling_f1_s_m: if s[v::EFFECT_ROLLING_SPEED_DEPENDENCE] {
            s[v::ROLLING_F1_S_M]
        } else {
            0.0
        },
        gravity_m_s2: s[v::GRAVITY_M_S2],
    }
}

/// The optional effects from their flags and parameters.
fn effects(s: &Store) -> Result<BodyEffects, String> {
    let mut fx = BodyEffects {
        grade_scale: 1.0,
        ..Default::default()
    };
    if s[v::EFFECT_ROAD_GRADE] {
        fx.grade = Some(
            GradeProfile::parse(s.str(v::GRADE_TABLE)).map_err(|e| format!("grade_table: {e}"))?,
        );
        fx.grade_scale = s[v::GRADE_SCALE];
    }
    if s[v::EFFECT_DRIVELINE_LOSSES] {
        fx.losses = Some(DrivelineLosses {
            constant_n_m: s[v::DRIVELINE_LOSS_CONSTANT_N_M],
            fraction: s[v::DRIVELINE_LOSS_FRACTION],
        });
    }
    if s[v::EFFECT_DRIVELINE_COMPLIANCE] {
        fx.compliance = Some(Compliance {
            inertia_kg_m2: s[v::DRIVELINE_INERTIA_KG_M2],
            stiffness_n_m_per_rad: s[v::DRIVELINE_STIFFNESS_N_M_RAD],
            damping_n_m_s_per_rad: s[v::DRIVELINE_DAMPING_N_M_S_RAD],
        });
    }
    if s[v::EFFECT_TYRE_SLIP] {
        fx.tyre = Some(TyreSlip {
            stiffness_b: s[v::TYRE_SLIP_STIFFNESS],
            shape_c: s[v::TYRE_SLIP_SHAPE],
            friction_mu: s[v::ROAD_FRICTION],
        });
    }
    Ok(fx)
}

/// Inputs, clamped to their physical ranges (a warning once per cause); the grade profile at
/// `distance_m` is added to the road_grade input.
fn inputs(s: &Store, fx: &BodyEffects, distance_m: f64, log: &mut dyn Log) -> BodyInputs {
    // The brake torque is a magnitude.
    let brake = clamp_input(
        log,
        "brake_torque",
        s[v::BRAKE_TORQUE_N_M],
        0.0,
        f64::INFINITY,
        "N.m",
    );
    let grade = clamp_input(
        log,
        "road_grade",
        s[v::ROAD_GRADE_RAD] + fx.profile_grade_rad(distance_m),
        -0.5,
        0.5,
        "rad",
    );
    let drive = s[v::DRIVE_TORQUE_N_M];
    BodyInputs {
        drive_torque_n_m: drive,
        brake_torque_n_m: brake,
        road_grade_rad: grade,
        loss_torque_n_m: fx.loss_torque_n_m(drive),
    }
}

impl VehicleBody {
    /// One internal step with the parameters `p` of this communication step.
    fn substep(
        &mut self,
        p: &BodyParams,
        s: &mut Store,
        dt: f64,
        log: &mut dyn Log,
    ) -> Result<(), StepError> {
        let u = inputs(s, &self.effects, self.state.distance_m, log);
        let was_held = self.state.held;
        let a = if self.effects.extended() {
            p.step_extended(&self.effects, &mut self.state, &u, dt)
        } else {
            p.step(&mut self.state, &u, dt)
        };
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
        let p = params(s);
        p.validate()?;
        self.effects = effects(s)?;
        self.effects.validate(&p)?;
        self.state = BodyState {
            speed_m_s: s[v::INITIAL_SPEED_M_S],
            ..Default::default()
        };
        self.jerk_m_s3 = 0.0;
        self.mean_acceleration_m_s2 = None;
        let u = inputs(s, &self.effects, 0.0, log);
        self.acceleration_m_s2 = if self.effects.extended() {
            p.extended_initial(&self.effects, &mut self.state, &u);
            p.extended_acceleration(&self.effects, &self.state, &u)
        } else {
            p.acceleration(&self.state, &u)
        };
        self.update_outputs(s, log);
        Ok(())
    }

    fn max_internal_step_s(&self, s: &Store) -> f64 {
        s[v::INTERNAL_STEP_S]
    }

    fn step_n(
        &mut self,
        s: &mut Store,
        _time_s: f64,
        dt_s: f64,
        n: u64,
        log: &mut dyn Log,
    ) -> Result<(), (u64, StepError)> {
        let speed_before_m_s = self.state.speed_m_s;
        // Parameters change only between communication steps (air_density is tunable).
        let p = params(s);
        for i in 0..n {
            self.substep(&p, s, dt_s, log).map_err(|e| (i, e))?;
        }
        if n > 0 {
            self.mean_acceleration_m_s2 =
                Some((self.state.speed_m_s - speed_before_m_s) / (dt_s * n as f64));
        }
        Ok(())
    }

    fn step(
        &mut self,
        s: &mut Store,
        _t: f64,
        dt: f64,
        log: &mut dyn Log,
    ) -> Result<(), StepError> {
        self.substep(&params(s), s, dt, log)
    }

    fn update_outputs(&mut self, s: &mut Store, log: &mut dyn Log) {
        let p = params(s);
        let fx = &self.effects;
        let u = inputs(s, fx, self.state.distance_m, log);
        let st = &self.state;
        let mut f = p.forces(st.speed_m_s, &u);
        let (a, ext) = if fx.extended() {
            let y = [
                st.speed_m_s,
                st.wheel_speed_rad_s,
                st.driveline_speed_rad_s,
                st.twist_rad,
            ];
            let e = p.extended_forces(fx, &y, &u);
            f.tractive_n = e.tractive_n;
            (p.extended_acceleration(fx, st, &u), e)
        } else {
            let e = crate::components::vehicle_body::ExtendedForces {
                shaft_torque_n_m: u.drive_torque_n_m,
                tractive_n: f.tractive_n,
                slip: 0.0,
                wheel_speed_rad_s: st.speed_m_s / p.wheel_radius_m,
            };
            (p.acceleration(st, &u), e)
        };
        // Friction-like forces at rest only act as far as needed to hold the vehicle.
        let brake_acting = if st.speed_m_s == 0.0 {
            let net = (f.tractive_n - f.grade_n).abs();
            (net - f.rolling_n - f.loss_n).clamp(0.0, f.brake_n)
        } else {
            f.brake_n
        };
        s[v::SPEED_M_S] = st.speed_m_s;
        s[v::ACCELERATION_M_S2] = self.mean_acceleration_m_s2.unwrap_or(a);
        s[v::JERK_M_S3] = self.jerk_m_s3;
        s[v::DISTANCE_M] = st.distance_m;
        s[v::TRACTIVE_FORCE_N] = f.tractive_n;
        s[v::ROLLING_RESISTANCE_FORCE_N] = f.rolling_n;
        s[v::AERO_DRAG_FORCE_N] = f.aero_n;
        s[v::GRADE_FORCE_N] = f.grade_n;
        s[v::BRAKE_FORCE_N] = brake_acting;
        s[v::KINETIC_ENERGY_J] = p.extended_kinetic_energy_j(fx, st);
        s[v::POTENTIAL_ENERGY_J] = p.extended_potential_energy_j(fx, st);
        s[v::DISSIPATED_ENERGY_J] = st.dissipated_j;
        s[v::DRIVE_WORK_J] = st.drive_work_j;
        s[v::HELD] = st.held || (st.speed_m_s == 0.0 && a == 0.0);
        s[v::WHEEL_SPEED_RAD_S] = ext.wheel_speed_rad_s;
        s[v::WHEEL_SLIP] = ext.slip;
        s[v::DRIVELINE_TWIST_RAD] = st.twist_rad;
        s[v::DRIVELINE_SHAFT_TORQUE_N_M] = ext.shaft_torque_n_m;
        s[v::DRIVELINE_LOSS_TORQUE_N_M] = u.loss_torque_n_m;
    }

    fn audit_scenarios() -> Vec<Vec<(&'static str, f64)>> {
        vec![
            vec![
                ("initial_speed", 10.0),
                ("drive_torque", 100.0),
                ("road_grade", 0.01),
            ],
            // Every effect on (the grade table keeps its start value).
            vec![
                ("initial_speed", 10.0),
                ("drive_torque", 300.0),
                ("effect_road_grade", 1.0),
                ("effect_driveline_losses", 1.0),
                ("effect_driveline_compliance", 1.0),
                ("effect_tyre_slip", 1.0),
            ],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::NullLog;

    /// Run 20 s of a drive/brake profile with some variables set; return (speed, acceleration,
    /// jerk, wheel_speed) samples every 0.1 s.
    fn run(set: &[(&str, f64)], grade_table: Option<&str>) -> Vec<[f64; 4]> {
        let mut m = VehicleBody::instantiate(&Resources::default()).unwrap();
        let mut s = Store::with_start_values(&INFO);
        for (name, x) in set {
            s.set_number_by_name(&INFO, name, *x);
        }
        if let Some(t) = grade_table {
            s.set_str(v::GRADE_TABLE, t);
        }
        let mut log = NullLog::default();
        s[v::INITIAL_SPEED_M_S] = 5.0;
        m.initialize(&mut s, &mut log).unwrap();
        let mut out = Vec::new();
        for k in 0..200 {
            let t = k as f64 * 0.1;
            s[v::DRIVE_TORQUE_N_M] = if t < 10.0 { 600.0 } else { 0.0 };
            s[v::BRAKE_TORQUE_N_M] = if t >= 14.0 { 500.0 } else { 0.0 };
            for i in 0..100 {
                m.step(&mut s, t + i as f64 * 1e-3, 1e-3, &mut log).unwrap();
            }
            m.update_outputs(&mut s, &mut log);
            out.push([
                s[v::SPEED_M_S],
                s[v::ACCELERATION_M_S2],
                s[v::JERK_M_S3],
                s[v::WHEEL_SPEED_RAD_S],
            ]);
        }
        out
    }

    fn max_diff(a: &[[f64; 4]], b: &[[f64; 4]], k: usize) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x[k] - y[k]).abs())
            .fold(0.0, f64::max)
    }

    /// One communication step of `h_s` (as the FMI layer makes it: 1 ms sub-steps) from
    /// `speed_m_s` under `brake_n_m`; returns (speed, acceleration output).
    fn brake_one_step(speed_m_s: f64, brake_n_m: f64, h_s: f64) -> (f64, f64) {
        let mut m = VehicleBody::instantiate(&Resources::default()).unwrap();
        let mut s = Store::with_start_values(&INFO);
        let mut log = NullLog::default();
        s[v::INITIAL_SPEED_M_S] = speed_m_s;
        s[v::BRAKE_TORQUE_N_M] = brake_n_m;
        m.initialize(&mut s, &mut log).unwrap();
        m.update_outputs(&mut s, &mut log);
        let n = (h_s / 1e-3).round() as u64;
        m.step_n(&mut s, 0.0, h_s / n as f64, n, &mut log).unwrap();
        m.update_outputs(&mut s, &mut log);
        (s[v::SPEED_M_S], s[v::ACCELERATION_M_S2])
    }

    #[test]
    fn acceleration_is_the_mean_over_the_step_and_continuous_in_when_the_car_stops() {
        // Before any step: the instantaneous value, F/m.
        let mut m = VehicleBody::instantiate(&Resources::default()).unwrap();
        let mut s = Store::with_start_values(&INFO);
        let mut log = NullLog::default();
        s[v::INITIAL_SPEED_M_S] = 10.0;
        s[v::BRAKE_TORQUE_N_M] = 600.0;
        m.initialize(&mut s, &mut log).unwrap();
        m.update_outputs(&mut s, &mut log);
        let a0 = params(&s).acceleration(&m.state, &inputs(&s, &m.effects, 0.0, &mut log));
        assert!(a0 < -1.0);
        assert_eq!(s[v::ACCELERATION_M_S2], a0);
        // Moving all step: (v1 - v0) / h.
        let (v1, a) = brake_one_step(10.0, 600.0, 0.1);
        assert!((a - (v1 - 10.0) / 0.1).abs() < 1e-12);
        // Comes to rest inside the step: -v0 / h, not 0 and not the deceleration.
        let (v1, a) = brake_one_step(0.05, 600.0, 0.1);
        assert_eq!(v1, 0.0);
        assert!((a + 0.05 / 0.1).abs() < 1e-12);
        // The stop moving across the output instant moves the output by a little only:
        // starting speeds that stop just before and just after t = h.
        let decel = -brake_one_step(0.2, 600.0, 0.001).1;
        // The starting speed that comes to rest exactly at t = h, by bisection.
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if brake_one_step(mid, 600.0, 0.1).0 == 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let v_edge = lo;
        let (vb, ab) = brake_one_step(v_edge * (1.0 - 1e-4), 600.0, 0.1);
        let (va, aa) = brake_one_step(v_edge * (1.0 + 1e-4), 600.0, 0.1);
        assert_eq!(vb, 0.0);
        assert!(va > 0.0);
        assert!((aa - ab).abs() < 1e-3 * decel, "{aa} {ab} {decel}");
    }

    #[test]
    fn an_effect_switched_off_is_its_parameter_at_zero() {
        for (flag, param) in [
            ("effect_aero_drag", "drag_area"),
            ("effect_rolling_speed_dependence", "rolling_f1"),
            ("effect_rotating_inertia", "rotating_inertia"),
        ] {
            let off = run(&[(flag, 0.0)], None);
            let zero = run(&[(param, 0.0)], None);
            assert_eq!(off, zero, "{flag}");
            let nominal = run(&[], None);
            assert!(max_diff(&off, &nominal, 0) > 1e-3, "{flag} changes nothing");
        }
    }

    #[test]
    fn every_optional_effect_changes_the_outputs_and_is_nominal_when_off() {
        let nominal = run(&[], None);
        // Flags at their start values with the parameters changed: still nominal.
        let untouched = run(
            &[
                ("driveline_loss_constant", 50.0),
                ("driveline_stiffness", 1000.0),
                ("tyre_slip_stiffness", 3.0),
                ("grade_scale", 2.0),
            ],
            Some("0:0.1"),
        );
        assert_eq!(nominal, untouched);
        let grade = run(
            &[("effect_road_grade", 1.0)],
            Some("0:0,20:0.03,60:0.03,80:0"),
        );
        assert!(max_diff(&grade, &nominal, 0) > 0.3);
        let losses = run(&[("effect_driveline_losses", 1.0)], None);
        assert!(max_diff(&losses, &nominal, 0) > 0.3);
        let compliance = run(&[("effect_driveline_compliance", 1.0)], None);
        // The torsional mode shows in the jerk, much more than in the speed.
        assert!(max_diff(&compliance, &nominal, 2) > 1.0);
        let slip = run(&[("effect_tyre_slip", 1.0), ("road_friction", 0.15)], None);
        assert!(max_diff(&slip, &nominal, 3) > 1.0);
        assert!(max_diff(&slip, &nominal, 0) > 0.1);
    }

    #[test]
    fn bad_effect_parameters_are_refused_at_initialization() {
        let mut m = VehicleBody::instantiate(&Resources::default()).unwrap();
        let mut s = Store::with_start_values(&INFO);
        let mut log = NullLog::default();
        s[v::EFFECT_ROAD_GRADE] = true;
        s.set_str(v::GRADE_TABLE, "0:0,oops");
        let e = m.initialize(&mut s, &mut log).unwrap_err();
        assert!(e.contains("grade_table"), "{e}");
        let mut s = Store::with_start_values(&INFO);
        s[v::EFFECT_TYRE_SLIP] = true;
        s[v::EFFECT_ROTATING_INERTIA] = false;
        let e = m.initialize(&mut s, &mut log).unwrap_err();
        assert!(e.contains("rotating_inertia"), "{e}");
    }
}
