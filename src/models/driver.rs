//! `Driver`: follows a drive cycle with a feed-forward of the parallel-HEV paper's eqs. 5-8 plus a
//! PI speed loop, and turns the wheel torque demand into accelerator and brake demands.
//!
//! Discrete time: the controller samples at `t0 + k * sample_time` (t0 = the time of the first
//! step); between samples its outputs are held. A communication step that ends on or after a
//! sample instant runs that sample with the (held) input of the step.
//!
//! Per sample at time t, with v the measured speed, v_c the cycle speed and T_la the look-ahead:
//! ```text
//! a_req = (v_c(t + T_la) - v) / T_la                               eq. 5 with dt = T_la
//! T_ff  = (M a_req + J_rot a_req / r^2 + R_x(v) + D_A(v)) r         eq. 8
//! e     = v_c(t) - v
//! T     = clamp(T_ff + Kp e + I, -T_brake_max, T_drive_max)
//! I    += Ki e Ts    unless T is saturated and e pushes further into the saturation
//! ```
//! R_x and D_A come from `components::body` (eqs. 1-2). R_x acts only when the vehicle moves or
//! is asked to move: at rest with a zero cycle speed ahead the static friction holds the car and
//! the demand is zero; there the integrator is reset too.

use crate::components::body::BodyParams;
use crate::components::drive_cycle::DriveCycle;
use crate::fmi2::generated::driver::{v, INFO, N_BOOLEAN, N_INTEGER, N_REAL};
use crate::fmi2::vars::{ModelInfo, Store};
use crate::model::{Log, Model, Resources, SampleClock, StepError};
use serde::{Deserialize, Serialize};

/// Below this speed [m/s] the vehicle counts as stopped.
pub const STOP_SPEED_M_S: f64 = 0.05;

const BUILTIN: [(&str, &str); 3] = [
    ("udds", "udds.csv"),
    ("hwfet", "hwfet.csv"),
    ("udds_city", "udds_city.csv"),
];

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Driver {
    /// The shipped cycles, read from the resources at instantiation.
    builtin: Vec<(String, DriveCycle)>,
    /// The cycle chosen by the `cycle` parameter at initialization.
    cycle: Option<DriveCycle>,
    /// Model time after the last step.
    time_s: f64,
    /// Time of sample 0 (set by the first step), and the index of the next sample.
    clock: SampleClock,
    integral_n_m: f64,
    held: Held,
    cycle_end_reported: bool,
}

/// The outputs of the last sample.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
struct Held {
    torque_n_m: f64,
    feedforward_n_m: f64,
    a_req_m_s2: f64,
    error_m_s: f64,
}

/// Vehicle parameters of eq. 8, mapped onto the road-load component.
struct Params {
    body: BodyParams,
    rotating_inertia_kg_m2: f64,
    look_ahead_s: f64,
    kp: f64,
    ki: f64,
    max_drive_n_m: f64,
    max_brake_n_m: f64,
    sample_time_s: f64,
}

fn params(s: &Store) -> Params {
    Params {
        body: BodyParams {
            mass_kg: s[v::MASS_KG],
            // The road-load component takes Cd and A apart; the product is what matters.
            drag_coefficient: s[v::DRAG_AREA_M2],
            frontal_area_m2: 1.0,
            air_density_kg_per_m3: s[v::AIR_DENSITY_KG_M3],
            rolling_f0: s[v::ROLLING_F0],
            rolling_f1_s_per_m: s[v::ROLLING_F1_S_M],
            tyre_radius_m: s[v::WHEEL_RADIUS_M],
            gravity_m_per_s2: s[v::GRAVITY_M_S2],
        },
        rotating_inertia_kg_m2: s[v::ROTATING_INERTIA_KG_M2],
        look_ahead_s: s[v::LOOK_AHEAD_TIME_S],
        kp: s[v::KP_N_M_S_M],
        ki: s[v::KI_N_M_M],
        max_drive_n_m: s[v::MAX_DRIVE_TORQUE_N_M],
        max_brake_n_m: s[v::MAX_BRAKE_TORQUE_N_M],
        sample_time_s: s[v::SAMPLE_TIME_S],
    }
}

impl Params {
    fn validate(&self) -> Result<(), String> {
        self.body.validate()?;
        for (n, x) in [
            ("look_ahead_time", self.look_ahead_s),
            ("max_drive_torque", self.max_drive_n_m),
            ("max_brake_torque", self.max_brake_n_m),
            ("sample_time", self.sample_time_s),
        ] {
            if !(x.is_finite() && x > 0.0) {
                return Err(format!("parameter {n} must be positive, got {x}"));
            }
        }
        for (n, x) in [
            ("rotating_inertia", self.rotating_inertia_kg_m2),
            ("kp", self.kp),
            ("ki", self.ki),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(format!("parameter {n} must be non-negative, got {x}"));
            }
        }
        Ok(())
    }

    /// Eq. 8: wheel torque that gives acceleration `a_req` at speed `v`; `moving` switches the
    /// rolling resistance on.
    fn feedforward_n_m(&self, speed_m_s: f64, a_req_m_s2: f64, moving: bool) -> f64 {
        let b = &self.body;
        let r = b.tyre_radius_m;
        let inertial = (b.mass_kg + self.rotating_inertia_kg_m2 / (r * r)) * a_req_m_s2;
        let rolling = if moving {
            b.rolling_resistance_n(speed_m_s, 0.0)
        } else {
            0.0
        };
        (inertial + rolling + b.aero_drag_n(speed_m_s)) * r
    }
}

impl Driver {
    /// The cycle chosen at initialization (a placeholder before: initialization always sets
    /// it or fails).
    fn cycle(&self) -> &DriveCycle {
        self.cycle.as_ref().unwrap_or(&self.builtin[0].1)
    }

    /// Choose the cycle named by the `cycle` parameter.
    fn select_cycle(&self, name: &str) -> Result<DriveCycle, String> {
        let key = name.trim();
        if let Some((_, c)) = self.builtin.iter().find(|(n, _)| n == key) {
            return Ok(c.clone());
        }
        if key.is_empty() {
            return Err("parameter cycle is empty (udds, hwfet or the path of a CSV file)".into());
        }
        let text = std::fs::read_to_string(key).map_err(|e| {
            format!("parameter cycle: '{key}' is none of udds, hwfet, udds_city and cannot be read as a file: {e}")
        })?;
        DriveCycle::parse(&text, key).map_err(|e| format!("parameter cycle: {e}"))
    }

    /// One controller sample at time `t`.
    fn sample(&mut self, s: &Store, t: f64) {
        let p = params(s);
        let speed = s[v::VEHICLE_SPEED_M_S];
        let c = self.cycle();
        let v_now = c.speed_m_s(t);
        let v_ahead = c.speed_m_s(t + p.look_ahead_s);
        let error = v_now - speed;
        let stopped = speed.abs() < STOP_SPEED_M_S && v_now <= 0.0 && v_ahead <= 0.0;
        if stopped {
            self.integral_n_m = 0.0;
            self.held = Held {
                torque_n_m: 0.0,
                feedforward_n_m: 0.0,
                a_req_m_s2: 0.0,
                error_m_s: error,
            };
            return;
        }
        let a_req = (v_ahead - speed) / p.look_ahead_s;
        let moving = speed > STOP_SPEED_M_S || v_ahead > 0.0;
        let ff = p.feedforward_n_m(speed, a_req, moving);
        let (lo, hi) = (-p.max_brake_n_m, p.max_drive_n_m);
        let raw = ff + p.kp * error + self.integral_n_m;
        // Conditional integration: no integration further into an active saturation.
        let winding_up = (raw >= hi && error > 0.0) || (raw <= lo && error < 0.0);
        if !winding_up {
            self.integral_n_m += p.ki * error * p.sample_time_s;
        }
        // The integrator alone never needs more than the full range.
        self.integral_n_m = self.integral_n_m.clamp(lo - hi, hi - lo);
        let torque = (ff + p.kp * error + self.integral_n_m).clamp(lo, hi);
        self.held = Held {
            torque_n_m: torque,
            feedforward_n_m: ff,
            a_req_m_s2: a_req,
            error_m_s: error,
        };
    }
}

impl Model for Driver {
    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn resource_files() -> Vec<(&'static str, &'static [u8])> {
        vec![
            ("udds.csv", include_bytes!("../../data/cycles/udds.csv")),
            ("hwfet.csv", include_bytes!("../../data/cycles/hwfet.csv")),
            (
                "udds_city.csv",
                include_bytes!("../../data/cycles/udds_city.csv"),
            ),
        ]
    }

    fn documentation() -> &'static str {
        include_str!("../../modelDescription/Driver.html")
    }

    fn instantiate(resources: &Resources) -> Result<Self, String> {
        let mut builtin = Vec::new();
        for (name, file) in BUILTIN {
            let text = resources.text(file)?;
            builtin.push((
                name.to_string(),
                DriveCycle::parse(&text, &resources.describe(file))?,
            ));
        }
        Ok(Driver {
            builtin,
            cycle: None,
            time_s: 0.0,
            clock: SampleClock::default(),
            integral_n_m: 0.0,
            held: Held::default(),
            cycle_end_reported: false,
        })
    }

    fn initialize(&mut self, s: &mut Store, log: &mut dyn Log) -> Result<(), String> {
        params(s).validate()?;
        let name = s.str(v::CYCLE).to_string();
        self.cycle = Some(self.select_cycle(&name)?);
        self.time_s = 0.0;
        self.clock.reset();
        self.integral_n_m = 0.0;
        self.cycle_end_reported = false;
        // Sample 0, taken at t = 0 (the first step re-takes it if the experiment starts later).
        self.sample(s, 0.0);
        self.update_outputs(s, log);
        Ok(())
    }

    fn max_internal_step_s(&self, s: &Store) -> f64 {
        s[v::SAMPLE_TIME_S]
    }

    fn step(
        &mut self,
        s: &mut Store,
        time_s: f64,
        dt_s: f64,
        log: &mut dyn Log,
    ) -> Result<(), StepError> {
        let ts = s[v::SAMPLE_TIME_S];
        if self.clock.start(time_s) && time_s != 0.0 {
            self.integral_n_m = 0.0;
            self.sample(s, time_s);
        }
        let t_end = time_s + dt_s;
        while let Some(tk) = self.clock.next_due(t_end, ts) {
            self.sample(s, tk);
        }
        self.time_s = t_end;
        if !self.cycle_end_reported && t_end >= self.cycle().duration_s() {
            self.cycle_end_reported = true;
            log.event(&format!(
                "end of cycle {} reached at t = {t_end} s",
                self.cycle().name
            ));
        }
        if !self.held.torque_n_m.is_finite() {
            return Err(StepError::Error(format!(
                "wheel torque demand became {}",
                self.held.torque_n_m
            )));
        }
        Ok(())
    }

    fn update_outputs(&mut self, s: &mut Store, _log: &mut dyn Log) {
        let p = params(s);
        // One size test for the writes below instead of a bounds check per output.
        s.assert_sizes(N_REAL, N_INTEGER, N_BOOLEAN);
        let c = self.cycle();
        let vc = c.speed_m_s(self.time_s);
        let (duration, distance) = (c.duration_s(), c.distance_m());
        let h = self.held.clone();
        s[v::CYCLE_SPEED_M_S] = vc;
        s[v::WHEEL_TORQUE_DEMAND_N_M] = h.torque_n_m;
        s[v::ACCELERATOR] = (h.torque_n_m.max(0.0) / p.max_drive_n_m).min(1.0);
        s[v::BRAKE] = ((-h.torque_n_m).max(0.0) / p.max_brake_n_m).min(1.0);
        s[v::REQUESTED_ACCELERATION_M_S2] = h.a_req_m_s2;
        s[v::FEEDFORWARD_TORQUE_N_M] = h.feedforward_n_m;
        s[v::SPEED_ERROR_M_S] = h.error_m_s;
        s[v::CYCLE_DURATION_S] = duration;
        s[v::CYCLE_DISTANCE_M] = distance;
    }

    fn audit_scenarios() -> Vec<Vec<(&'static str, f64)>> {
        // 200 samples of 10 ms: the UDDS starts moving at 20 s, so look far ahead to get a
        // non-zero demand.
        vec![vec![("vehicle_speed", 1.0), ("look_ahead_time", 5.0)]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::components::vehicle_body::{BodyInputs, BodyParams as PlantParams, BodyState};
    use crate::model::NullLog;

    fn new_driver() -> (Driver, Store) {
        let res = Resources::embedded(&Driver::resource_files());
        (
            Driver::instantiate(&res).unwrap(),
            Store::with_start_values(&INFO),
        )
    }

    fn write_tmp(name: &str, text: &str) -> String {
        let dir = std::env::temp_dir().join(format!("hevfmu-driver-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    }

    #[test]
    fn feedforward_equals_hand_computed_eq8() {
        // Cycle v_c(t) = t: at t = 10 s with v = 10 m/s and a 1 s look-ahead, a_req = 1 m/s2.
        let path = write_tmp("ramp.csv", "time_s,speed_mps\n0,0\n100,100\n");
        let (mut d, mut s) = new_driver();
        let mut log = NullLog::default();
        s.set_str(v::CYCLE, &path);
        s[v::KP_N_M_S_M] = 0.0;
        s[v::KI_N_M_M] = 0.0;
        s[v::VEHICLE_SPEED_M_S] = 10.0;
        d.initialize(&mut s, &mut log).unwrap();
        d.step(&mut s, 0.0, 10.0, &mut log).unwrap();
        d.update_outputs(&mut s, &mut log);
        // Hand: M a = 1130; J a / r^2 = 2 / 0.2876^2 = 24.17977;
        // R_x = 0.01 (1 + 10/44.704) 1130 9.81 = 135.65011; D_A = 0.5 1.2 0.594 10^2 = 35.64;
        // T = (1130 + 24.17977 + 135.65011 + 35.64) 0.2876 = 381.20514 N.m.
        assert!((s[v::REQUESTED_ACCELERATION_M_S2] - 1.0).abs() < 1e-9);
        assert!((s[v::FEEDFORWARD_TORQUE_N_M] - 381.20514).abs() < 1e-4);
        assert!((s[v::WHEEL_TORQUE_DEMAND_N_M] - 381.20514).abs() < 1e-4);
        assert!((s[v::ACCELERATOR] - 381.20514 / 2000.0).abs() < 1e-7);
        assert_eq!(s[v::BRAKE], 0.0);
        assert!((s[v::CYCLE_SPEED_M_S] - 10.0).abs() < 1e-12);
        assert_eq!(s[v::CYCLE_DURATION_S], 100.0);
        assert!((s[v::CYCLE_DISTANCE_M] - 5000.0).abs() < 1e-9);
    }

    #[test]
    fn braking_demand_normalised_by_max_brake() {
        // Cycle at 10 m/s then a stop: with v = 20 m/s the demand is negative.
        let (mut d, mut s) = new_driver();
        let mut log = NullLog::default();
        d.initialize(&mut s, &mut log).unwrap();
        s[v::KP_N_M_S_M] = 0.0;
        s[v::KI_N_M_M] = 0.0;
        let p = params(&s);
        let t = 50.0;
        s[v::VEHICLE_SPEED_M_S] = 20.0;
        d.sample(&s, t);
        d.update_outputs(&mut s, &mut log);
        let c = d.cycle();
        let a = c.speed_m_s(t + 1.0) - 20.0;
        let ff = p.feedforward_n_m(20.0, a, true);
        assert!(ff < 0.0);
        let expect = ff.max(-3000.0);
        assert!((s[v::WHEEL_TORQUE_DEMAND_N_M] - expect).abs() < 1e-9);
        assert!((s[v::BRAKE] - (-expect / 3000.0)).abs() < 1e-12);
        assert_eq!(s[v::ACCELERATOR], 0.0);
    }

    #[test]
    fn samples_are_held_between_sample_instants() {
        let (mut d, mut s) = new_driver();
        let mut log = NullLog::default();
        s[v::SAMPLE_TIME_S] = 0.1;
        s[v::LOOK_AHEAD_TIME_S] = 5.0;
        s[v::VEHICLE_SPEED_M_S] = 1.0;
        d.initialize(&mut s, &mut log).unwrap();
        // Steps of 0.04 s: the samples at 0.1 and 0.2 fire in the steps ending at 0.12 and 0.2.
        let mut t = 0.0;
        let mut next = Vec::new();
        for _ in 0..5 {
            d.step(&mut s, t, 0.04, &mut log).unwrap();
            t += 0.04;
            next.push(d.clock.next_index());
        }
        // Sample 0 was the initialization; `next_index()` is the index of the next one due.
        assert_eq!(next, vec![1, 1, 2, 2, 3]);
    }

    #[test]
    fn integrator_does_not_wind_up_in_saturation() {
        let (mut d, mut s) = new_driver();
        let mut log = NullLog::default();
        s[v::KI_N_M_M] = 1000.0;
        d.initialize(&mut s, &mut log).unwrap();
        // Vehicle stuck at 0 while the UDDS asks for speed (t = 50 s: about 10 m/s).
        s[v::VEHICLE_SPEED_M_S] = 0.0;
        for k in 0..1000 {
            d.sample(&s, 50.0 + k as f64 * 0.01);
        }
        assert_eq!(d.held.torque_n_m, 2000.0);
        let stuck_integral = d.integral_n_m;
        // Once the vehicle is faster than the cycle the demand leaves saturation at once.
        s[v::VEHICLE_SPEED_M_S] = d.cycle().speed_m_s(60.0) + 2.0;
        d.sample(&s, 60.0);
        assert!(d.held.torque_n_m < 2000.0, "{:?}", d.held);
        assert!(stuck_integral <= 4000.0);
    }

    #[test]
    fn zero_demand_at_rest_on_a_stopped_cycle() {
        let (mut d, mut s) = new_driver();
        let mut log = NullLog::default();
        d.initialize(&mut s, &mut log).unwrap();
        assert_eq!(s[v::WHEEL_TORQUE_DEMAND_N_M], 0.0);
        assert_eq!(s[v::ACCELERATOR], 0.0);
        assert_eq!(s[v::BRAKE], 0.0);
        assert_eq!(s[v::CYCLE_DURATION_S], 1369.0);
    }

    #[test]
    fn bad_user_csv_fails_initialize_naming_file_line_and_column() {
        let path = write_tmp("bad.csv", "time_s,speed_mps\n0,0\n1,1\n2,x1\n");
        let (mut d, mut s) = new_driver();
        s.set_str(v::CYCLE, &path);
        let e = d.initialize(&mut s, &mut NullLog::default()).unwrap_err();
        assert!(
            e.contains(&path) && e.contains("line 4") && e.contains("column 2"),
            "{e}"
        );
        s.set_str(v::CYCLE, "/nonexistent/cycle.csv");
        let e = d.initialize(&mut s, &mut NullLog::default()).unwrap_err();
        assert!(e.contains("/nonexistent/cycle.csv"), "{e}");
    }

    #[test]
    fn hwfet_is_selectable() {
        let (mut d, mut s) = new_driver();
        s.set_str(v::CYCLE, "hwfet");
        d.initialize(&mut s, &mut NullLog::default()).unwrap();
        assert_eq!(s[v::CYCLE_DURATION_S], 765.0);
    }

    #[test]
    fn serialized_state_continues_identically() {
        use crate::fmi2::instance::new_slave;
        let res = Resources::embedded(&Driver::resource_files());
        let mut log = NullLog::default();
        let mut a = new_slave::<Driver>(&res).unwrap();
        a.store_mut().real[v::VEHICLE_SPEED_M_S.0] = 3.0;
        a.initialize(&mut log).unwrap();
        for k in 0..2500 {
            a.step(k as f64 * 0.01, 0.01, &mut log).unwrap();
        }
        let bytes = a.serialize().unwrap();
        let mut b = new_slave::<Driver>(&res).unwrap();
        b.deserialize(&bytes).unwrap();
        for k in 2500..2600 {
            a.step(k as f64 * 0.01, 0.01, &mut log).unwrap();
            b.step(k as f64 * 0.01, 0.01, &mut log).unwrap();
        }
        a.update_outputs(&mut log);
        b.update_outputs(&mut log);
        assert_eq!(a.store().real, b.store().real);
        assert!(a.store().real[v::WHEEL_TORQUE_DEMAND_N_M.0] != 0.0);
    }

    /// Closed loop with the vehicle-body component: the default driver follows the UDDS.
    #[test]
    fn follows_udds_closed_loop() {
        let (mut d, mut s) = new_driver();
        let mut log = NullLog::default();
        d.initialize(&mut s, &mut log).unwrap();
        let plant = PlantParams::default();
        let mut st = BodyState::default();
        let h = 0.01;
        let mut worst: f64 = 0.0;
        let mut sq = 0.0;
        let n = (1369.0 / h) as usize;
        for k in 0..n {
            let t = k as f64 * h;
            s[v::VEHICLE_SPEED_M_S] = st.speed_m_s;
            d.step(&mut s, t, h, &mut log).unwrap();
            d.update_outputs(&mut s, &mut log);
            let tq = s[v::WHEEL_TORQUE_DEMAND_N_M];
            let u = BodyInputs {
                drive_torque_n_m: tq.max(0.0),
                brake_torque_n_m: (-tq).max(0.0),
                road_grade_rad: 0.0,
                ..Default::default()
            };
            for _ in 0..10 {
                plant.step(&mut st, &u, h / 10.0);
            }
            let e = d.cycle().speed_m_s(t + h) - st.speed_m_s;
            worst = worst.max(e.abs());
            sq += e * e;
        }
        let rms = (sq / n as f64).sqrt();
        assert!(rms < 0.1, "rms speed error {rms} m/s");
        assert!(worst < 0.6, "worst speed error {worst} m/s");
        assert!((st.distance_m - s[v::CYCLE_DISTANCE_M]).abs() < 30.0);
    }
}
