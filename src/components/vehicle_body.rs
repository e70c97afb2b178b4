//! Longitudinal dynamics of a vehicle body on a road: the part both seed vehicles share.
//!
//! m_eq dv/dt = T_drive/r - m g sin(theta) - sgn(v) (f0 (1 + f1 |v|) m g cos(theta) + T_brake/r)
//!              - 0.5 rho CdA v |v|,            m_eq = m + J_rot / r^2
//!
//! The friction-like forces (rolling resistance, brakes) act against the motion and never push
//! the vehicle through zero speed: at rest they hold it up to their static capacity.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct BodyParams {
    pub mass_kg: f64,
    pub wheel_radius_m: f64,
    pub rotating_inertia_kg_m2: f64,
    pub drag_area_m2: f64,
    pub air_density_kg_m3: f64,
    pub rolling_f0: f64,
    pub rolling_f1_s_m: f64,
    pub gravity_m_s2: f64,
}

impl Default for BodyParams {
    /// The hybrid car of the parallel-HEV paper (Table 1, +150 kg of motors and battery).
    fn default() -> Self {
        BodyParams {
            mass_kg: 1130.0,
            wheel_radius_m: 0.2876,
            rotating_inertia_kg_m2: 2.0,
            drag_area_m2: 0.33 * 1.8,
            air_density_kg_m3: 1.2,
            rolling_f0: 0.01,
            // Gillespie's f = 0.01 (1 + V_mph/100) in SI: 1 mph = 0.44704 m/s.
            rolling_f1_s_m: 1.0 / 44.704,
            gravity_m_s2: 9.81,
        }
    }
}

impl BodyParams {
    pub fn equivalent_mass_kg(&self) -> f64 {
        self.mass_kg + self.rotating_inertia_kg_m2 / (self.wheel_radius_m * self.wheel_radius_m)
    }
    pub fn validate(&self) -> Result<(), String> {
        let checks = [
            ("mass", self.mass_kg > 0.0),
            ("wheel_radius", self.wheel_radius_m > 0.0),
            ("rotating_inertia", self.rotating_inertia_kg_m2 >= 0.0),
            ("drag_area", self.drag_area_m2 >= 0.0),
            ("air_density", self.air_density_kg_m3 >= 0.0),
            ("rolling_f0", self.rolling_f0 >= 0.0),
            ("rolling_f1", self.rolling_f1_s_m >= 0.0),
            ("gravity", self.gravity_m_s2 > 0.0),
        ];
        for (name, ok) in checks {
            if !ok {
                return Err(format!("parameter {name} is out of its physical range"));
            }
        }
        Ok(())
    }
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct BodyInputs {
    pub drive_torque_n_m: f64,
    /// Magnitude; the brake always opposes motion.
    pub brake_torque_n_m: f64,
    pub road_grade_rad: f64,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct BodyState {
    pub speed_m_s: f64,
    pub distance_m: f64,
    pub height_m: f64,
    pub dissipated_j: f64,
    pub drive_work_j: f64,
    pub held: bool,
}

/// Forces at one instant, signs as they act on the vehicle along the road (forward positive)
/// except the friction-like magnitudes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Forces {
    pub tractive_n: f64,
    /// Magnitude of rolling resistance (static value at rest).
    pub rolling_n: f64,
    /// Signed: positive opposes forward motion.
    pub aero_n: f64,
    /// Signed: positive opposes forward motion (uphill).
    pub grade_n: f64,
    /// Magnitude of the requested brake force.
    pub brake_n: f64,
}

impl BodyParams {
    pub fn forces(&self, speed_m_s: f64, u: &BodyInputs) -> Forces {
        let normal = self.mass_kg * self.gravity_m_s2 * u.road_grade_rad.cos();
        Forces {
            tractive_n: u.drive_torque_n_m / self.wheel_radius_m,
            rolling_n: self.rolling_f0 * (1.0 + self.rolling_f1_s_m * speed_m_s.abs()) * normal,
            aero_n: 0.5 * self.air_density_kg_m3 * self.drag_area_m2 * speed_m_s * speed_m_s.abs(),
            grade_n: self.mass_kg * self.gravity_m_s2 * u.road_grade_rad.sin(),
            brake_n: u.brake_torque_n_m.max(0.0) / self.wheel_radius_m,
        }
    }

    /// Acceleration while moving in direction `dir` (+1/-1); friction-like forces oppose `dir`.
    fn acceleration_moving(&self, v: f64, dir: f64, u: &BodyInputs) -> f64 {
        let f = self.forces(v, u);
        (f.tractive_n - f.grade_n - dir * (f.rolling_n + f.brake_n) - f.aero_n)
            / self.equivalent_mass_kg()
    }

    /// Net force at rest without friction-like forces, and whether they can hold it.
    fn at_rest(&self, u: &BodyInputs) -> (f64, bool) {
        let f = self.forces(0.0, u);
        let net = f.tractive_n - f.grade_n;
        (net, net.abs() <= f.rolling_n + f.brake_n)
    }

    /// Acceleration in the present state (0 while held).
    pub fn acceleration(&self, st: &BodyState, u: &BodyInputs) -> f64 {
        if st.speed_m_s != 0.0 {
            return self.acceleration_moving(st.speed_m_s, st.speed_m_s.signum(), u);
        }
        let (net, holds) = self.at_rest(u);
        if holds {
            0.0
        } else {
            self.acceleration_moving(0.0, net.signum(), u)
        }
    }

    /// Rates of [v, x, h, dissipated, drive work] while moving in `dir`.
    fn rates(&self, v: f64, dir: f64, u: &BodyInputs) -> [f64; 5] {
        let f = self.forces(v, u);
        let a = (f.tractive_n - f.grade_n - dir * (f.rolling_n + f.brake_n) - f.aero_n)
            / self.equivalent_mass_kg();
        let dissipation = (f.rolling_n + f.brake_n) * v.abs() + f.aero_n * v;
        [
            a,
            v,
            v * u.road_grade_rad.sin(),
            dissipation,
            f.tractive_n * v,
        ]
    }

    /// One RK4 step of `dt_s` with inputs held. Returns the acceleration at the end.
    pub fn step(&self, st: &mut BodyState, u: &BodyInputs, dt_s: f64) -> f64 {
        let dir = if st.speed_m_s != 0.0 {
            st.speed_m_s.signum()
        } else {
            let (net, holds) = self.at_rest(u);
            if holds {
                st.held = true;
                return 0.0;
            }
            net.signum()
        };
        st.held = false;
        let v0 = st.speed_m_s;
        let add = |y: [f64; 5], k: [f64; 5], s: f64| -> f64 { y[0] + s * k[0] };
        let y0 = [v0, 0.0, 0.0, 0.0, 0.0];
        let k1 = self.rates(v0, dir, u);
        let k2 = self.rates(add(y0, k1, dt_s / 2.0), dir, u);
        let k3 = self.rates(add(y0, k2, dt_s / 2.0), dir, u);
        let k4 = self.rates(add(y0, k3, dt_s), dir, u);
        let mut inc = [0.0; 5];
        for i in 0..5 {
            inc[i] = dt_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        let v1 = v0 + inc[0];
        if v1 * dir < 0.0 {
            // The friction-like forces brought the vehicle to rest inside this step: keep the
            // part of the step before the zero crossing (linear in time) and stop there.
            let frac = if v0 != v1 { v0 / (v0 - v1) } else { 0.0 };
            st.speed_m_s = 0.0;
            st.distance_m += frac * inc[1];
            st.height_m += frac * inc[2];
            st.dissipated_j += frac * inc[3];
            st.drive_work_j += frac * inc[4];
            // The kinetic energy that the truncated step would still have carried is dissipated
            // by the brakes/rolling resistance that stopped the vehicle.
            let m_eq = self.equivalent_mass_kg();
            let e_before = 0.5 * m_eq * v0 * v0;
            let accounted = frac * (inc[4] - inc[3] - self.mass_kg * self.gravity_m_s2 * inc[2]);
            st.dissipated_j += e_before + accounted;
            let (_, holds) = self.at_rest(u);
            st.held = holds;
            return self.acceleration(st, u);
        }
        st.speed_m_s = v1;
        st.distance_m += inc[1];
        st.height_m += inc[2];
        st.dissipated_j += inc[3];
        st.drive_work_j += inc[4];
        self.acceleration(st, u)
    }

    pub fn kinetic_energy_j(&self, st: &BodyState) -> f64 {
        0.5 * self.equivalent_mass_kg() * st.speed_m_s * st.speed_m_s
    }
    pub fn potential_energy_j(&self, st: &BodyState) -> f64 {
        self.mass_kg * self.gravity_m_s2 * st.height_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat_coast(v0: f64, f1: f64) -> (BodyParams, BodyState) {
        let p = BodyParams {
            rolling_f1_s_m: f1,
            ..BodyParams::default()
        };
        (
            p,
            BodyState {
                speed_m_s: v0,
                ..Default::default()
            },
        )
    }

    /// Coast-down m_eq dv/dt = -(A + C v + B v^2) has the closed form
    /// v(t) = k tan(phi0 - B k t / m_eq) - C/(2B), k = sqrt(4AB - C^2)/(2B).
    fn analytic_speed(p: &BodyParams, v0: f64, t: f64) -> f64 {
        let w = p.mass_kg * p.gravity_m_s2;
        let a = p.rolling_f0 * w;
        let c = p.rolling_f0 * p.rolling_f1_s_m * w;
        let b = 0.5 * p.air_density_kg_m3 * p.drag_area_m2;
        let k = (4.0 * a * b - c * c).sqrt() / (2.0 * b);
        let phi0 = ((v0 + c / (2.0 * b)) / k).atan();
        let m = p.equivalent_mass_kg();
        (k * (phi0 - b * k * t / m).tan() - c / (2.0 * b)).max(0.0)
    }

    #[test]
    fn coast_down_from_20_m_s_matches_the_analytic_solution() {
        for f1 in [0.0, 1.0 / 44.704] {
            let (p, mut st) = flat_coast(20.0, f1);
            let u = BodyInputs::default();
            let dt = 1e-3;
            let mut t = 0.0;
            let mut worst: f64 = 0.0;
            for _ in 0..60_000 {
                p.step(&mut st, &u, dt);
                t += dt;
                if t % 1.0 < dt {
                    worst = worst.max((st.speed_m_s - analytic_speed(&p, 20.0, t)).abs());
                }
            }
            assert!(worst < 1e-6, "f1={f1}: worst speed error {worst} m/s");
        }
    }

    #[test]
    fn coast_down_stops_and_stays_stopped() {
        let (p, mut st) = flat_coast(5.0, 0.0);
        let u = BodyInputs::default();
        for _ in 0..600_000 {
            p.step(&mut st, &u, 1e-3);
        }
        assert_eq!(st.speed_m_s, 0.0);
        assert!(st.held);
        let x = st.distance_m;
        p.step(&mut st, &u, 1e-3);
        assert_eq!(st.distance_m, x);
    }

    #[test]
    fn brake_never_drives_backwards() {
        let p = BodyParams::default();
        let mut st = BodyState {
            speed_m_s: 3.0,
            ..Default::default()
        };
        let u = BodyInputs {
            brake_torque_n_m: 2000.0,
            ..Default::default()
        };
        let mut min_v = f64::MAX;
        for _ in 0..5000 {
            p.step(&mut st, &u, 1e-3);
            min_v = min_v.min(st.speed_m_s);
        }
        assert_eq!(min_v, 0.0);
        assert!(st.held);
    }

    #[test]
    fn hill_hold_when_the_brake_can_and_roll_back_when_it_cannot() {
        let p = BodyParams::default();
        let grade = (0.10f64).atan(); // 10 % slope
        let pull = p.mass_kg * p.gravity_m_s2 * grade.sin(); // ~1103 N
        let static_roll = p.rolling_f0 * p.mass_kg * p.gravity_m_s2 * grade.cos();
        // Enough brake: exact hold.
        let needed_torque = (pull - static_roll) * p.wheel_radius_m;
        let mut st = BodyState::default();
        let u = BodyInputs {
            brake_torque_n_m: needed_torque * 1.01,
            road_grade_rad: grade,
            ..Default::default()
        };
        for _ in 0..10_000 {
            p.step(&mut st, &u, 1e-3);
        }
        assert_eq!(st.speed_m_s, 0.0);
        assert_eq!(st.distance_m, 0.0);
        assert!(st.held);
        // Too little brake: rolls back with the hand-computed acceleration.
        let u = BodyInputs {
            brake_torque_n_m: needed_torque * 0.5,
            road_grade_rad: grade,
            ..Default::default()
        };
        p.step(&mut st, &u, 1e-3);
        assert!(st.speed_m_s < 0.0);
        let expected_a =
            -(pull - static_roll - 0.5 * needed_torque / p.wheel_radius_m) / p.equivalent_mass_kg();
        let a = p.acceleration(&st, &u);
        assert!(
            (a - expected_a).abs() < 0.01 * expected_a.abs(),
            "a={a}, expected {expected_a}"
        );
    }

    #[test]
    fn energy_balance_closes_within_a_tenth_of_a_percent() {
        let p = BodyParams::default();
        let mut st = BodyState::default();
        let dt = 1e-3;
        // Drive up a hill, cruise, brake to a stop, roll down without drive, stop again.
        let phases = [
            (20.0, 900.0, 0.0, 0.03),
            (30.0, 350.0, 0.0, 0.0),
            (15.0, 0.0, 900.0, -0.02),
            (20.0, 0.0, 0.0, -0.04),
            (20.0, 0.0, 1500.0, -0.04),
        ];
        let mut positive_work = 0.0;
        for (dur, drive, brake, grade) in phases {
            let u = BodyInputs {
                drive_torque_n_m: drive,
                brake_torque_n_m: brake,
                road_grade_rad: grade,
            };
            let n = (dur / dt) as usize;
            for _ in 0..n {
                let w0 = st.drive_work_j;
                p.step(&mut st, &u, dt);
                positive_work += (st.drive_work_j - w0).abs();
            }
        }
        let lhs = st.drive_work_j;
        let rhs = p.kinetic_energy_j(&st) + p.potential_energy_j(&st) + st.dissipated_j;
        let residual = (lhs - rhs).abs() / positive_work.max(st.dissipated_j);
        assert!(residual < 1e-3, "energy residual {residual}");
        assert!(st.dissipated_j > 0.0 && st.height_m != 0.0);
    }
}
