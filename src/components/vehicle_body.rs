//! Longitudinal dynamics of a vehicle body on a road: the part both seed vehicles share.
//!
//! m_eq dv/dt = T_drive/r - m g sin(theta) - sgn(v) (f0 (1 + f1 |v|) m g cos(theta) + T_brake/r)
//!              - 0.5 rho CdA v |v|,            m_eq = m + J_rot / r^2
//!
//! The friction-like forces (rolling resistance, brakes) act against the motion and never push
//! the vehicle through zero speed: at rest they hold it up to their static capacity.
//!
//! Optional effects ([`BodyEffects`]) extend this rigid model: a road-grade profile over
//! distance, torque-dependent driveline losses (a friction-like torque at the wheels), a compliant
//! half-shaft with its own driveline inertia, and a tyre slip curve with a wheel-speed degree of
//! freedom. With none of the compliance/slip effects the rigid RK4 above is used unchanged; with
//! either of them [`BodyParams::step_extended`] integrates the extra states (see its docs).

use super::body::grade_sin_cos;
use super::interp::scan_segment;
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
    /// Magnitude of the driveline loss torque at the wheels (friction-like, opposes motion).
    pub loss_torque_n_m: f64,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct BodyState {
    pub speed_m_s: f64,
    pub distance_m: f64,
    pub height_m: f64,
    pub dissipated_j: f64,
    pub drive_work_j: f64,
    pub held: bool,
    /// Wheel speed (tyre-slip effect only).
    #[serde(default)]
    pub wheel_speed_rad_s: f64,
    /// Speed of the driveline inertia, wheel-referred (compliance effect only).
    #[serde(default)]
    pub driveline_speed_rad_s: f64,
    /// Half-shaft twist, driveline minus wheel angle (compliance effect only).
    #[serde(default)]
    pub twist_rad: f64,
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
    /// Magnitude of the driveline loss force (friction-like).
    pub loss_n: f64,
}

/// sin and cos of the road grade of a step's held inputs, worked out once per step: every RK4
/// stage needs both, and on a hilly route libm's `sincos` at each of them was a third of a
/// diagnosis's time. A level road calls no libm (see [`grade_sin_cos`]).
#[derive(Clone, Copy, Debug)]
struct Slope {
    sin: f64,
    cos: f64,
}

impl Slope {
    fn of(u: &BodyInputs) -> Slope {
        let (sin, cos) = grade_sin_cos(u.road_grade_rad);
        Slope { sin, cos }
    }
}

impl BodyParams {
    pub fn forces(&self, speed_m_s: f64, u: &BodyInputs) -> Forces {
        self.forces_on(speed_m_s, u, Slope::of(u))
    }

    fn forces_on(&self, speed_m_s: f64, u: &BodyInputs, g: Slope) -> Forces {
        let (sin, cos) = (g.sin, g.cos);
        let normal = self.mass_kg * self.gravity_m_s2 * cos;
        Forces {
            tractive_n: u.drive_torque_n_m / self.wheel_radius_m,
            rolling_n: self.rolling_f0 * (1.0 + self.rolling_f1_s_m * speed_m_s.abs()) * normal,
            aero_n: 0.5 * self.air_density_kg_m3 * self.drag_area_m2 * speed_m_s * speed_m_s.abs(),
            grade_n: self.mass_kg * self.gravity_m_s2 * sin,
            brake_n: u.brake_torque_n_m.max(0.0) / self.wheel_radius_m,
            loss_n: u.loss_torque_n_m.max(0.0) / self.wheel_radius_m,
        }
    }

    /// Acceleration while moving in direction `dir` (+1/-1); friction-like forces oppose `dir`.
    fn acceleration_moving(&self, v: f64, dir: f64, u: &BodyInputs, g: Slope) -> f64 {
        let f = self.forces_on(v, u, g);
        (f.tractive_n - f.grade_n - dir * (f.rolling_n + f.brake_n + f.loss_n) - f.aero_n)
            / self.equivalent_mass_kg()
    }

    /// Net force at rest without friction-like forces, and whether they can hold it.
    fn at_rest(&self, u: &BodyInputs, g: Slope) -> (f64, bool) {
        let f = self.forces_on(0.0, u, g);
        let net = f.tractive_n - f.grade_n;
        (net, net.abs() <= f.rolling_n + f.brake_n + f.loss_n)
    }

    /// Acceleration in the present state (0 while held).
    pub fn acceleration(&self, st: &BodyState, u: &BodyInputs) -> f64 {
        self.acceleration_on(st, u, Slope::of(u))
    }

    fn acceleration_on(&self, st: &BodyState, u: &BodyInputs, g: Slope) -> f64 {
        if st.speed_m_s != 0.0 {
            return self.acceleration_moving(st.speed_m_s, st.speed_m_s.signum(), u, g);
        }
        let (net, holds) = self.at_rest(u, g);
        if holds {
            0.0
        } else {
            self.acceleration_moving(0.0, net.signum(), u, g)
        }
    }

    /// Rates of [v, x, h, dissipated, drive work] while moving in `dir`.
    fn rates(&self, v: f64, dir: f64, u: &BodyInputs, g: Slope) -> [f64; 5] {
        let f = self.forces_on(v, u, g);
        let a = (f.tractive_n - f.grade_n - dir * (f.rolling_n + f.brake_n + f.loss_n) - f.aero_n)
            / self.equivalent_mass_kg();
        let dissipation = (f.rolling_n + f.brake_n + f.loss_n) * v.abs() + f.aero_n * v;
        [a, v, v * g.sin, dissipation, f.tractive_n * v]
    }

    /// One RK4 step of `dt_s` with inputs held. Returns the acceleration at the end.
    pub fn step(&self, st: &mut BodyState, u: &BodyInputs, dt_s: f64) -> f64 {
        let g = Slope::of(u);
        let dir = if st.speed_m_s != 0.0 {
            st.speed_m_s.signum()
        } else {
            let (net, holds) = self.at_rest(u, g);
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
        let k1 = self.rates(v0, dir, u, g);
        let k2 = self.rates(add(y0, k1, dt_s / 2.0), dir, u, g);
        let k3 = self.rates(add(y0, k2, dt_s / 2.0), dir, u, g);
        let k4 = self.rates(add(y0, k3, dt_s), dir, u, g);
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
            let (_, holds) = self.at_rest(u, g);
            st.held = holds;
            return self.acceleration_on(st, u, g);
        }
        st.speed_m_s = v1;
        st.distance_m += inc[1];
        st.height_m += inc[2];
        st.dissipated_j += inc[3];
        st.drive_work_j += inc[4];
        self.acceleration_on(st, u, g)
    }

    pub fn kinetic_energy_j(&self, st: &BodyState) -> f64 {
        0.5 * self.equivalent_mass_kg() * st.speed_m_s * st.speed_m_s
    }
    pub fn potential_energy_j(&self, st: &BodyState) -> f64 {
        self.mass_kg * self.gravity_m_s2 * st.height_m
    }
}

/// Road grade over the distance travelled: piecewise linear between the points, constant
/// beyond the ends. Text form (parameter `grade_table`): `distance_m:grade_rad,...`.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct GradeProfile {
    pub distance_m: Vec<f64>,
    pub grade_rad: Vec<f64>,
    /// The segment found last (for [`scan_segment`]): the distance moves little between
    /// look-ups (every plant sub-step makes one), so the next mostly lands in the same segment.
    #[serde(skip)]
    last: SegmentHint,
}

/// A look-up hint, not state: any value finds the same segment, just slower, so profiles are
/// equal when their points are.
#[derive(Clone, Debug, Default)]
struct SegmentHint(std::cell::Cell<u32>);

impl PartialEq for SegmentHint {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl GradeProfile {
    /// Parse `d0:g0,d1:g1,...` (distances strictly increasing, |grade| <= 0.5 rad). An empty
    /// text is a flat road.
    pub fn parse(text: &str) -> Result<GradeProfile, String> {
        let mut p = GradeProfile::default();
        for (k, item) in text.split(',').enumerate() {
            let item = item.trim();
            if item.is_empty() {
                continue;
            }
            let (d, g) = item.split_once(':').ok_or(format!(
                "point {} `{item}` is not distance_m:grade_rad",
                k + 1
            ))?;
            let num = |t: &str, what: &str| -> Result<f64, String> {
                t.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or(format!(
                        "point {} `{item}`: bad {what} `{}`",
                        k + 1,
                        t.trim()
                    ))
            };
            let (d, g) = (num(d, "distance")?, num(g, "grade")?);
            if g.abs() > 0.5 {
                return Err(format!("point {} `{item}`: grade beyond +-0.5 rad", k + 1));
            }
            if let Some(&last) = p.distance_m.last() {
                if d <= last {
                    return Err(format!(
                        "point {} `{item}`: distances must increase strictly",
                        k + 1
                    ));
                }
            }
            p.distance_m.push(d);
            p.grade_rad.push(g);
        }
        Ok(p)
    }

    pub fn eval(&self, distance_m: f64) -> f64 {
        let (x, y) = (&self.distance_m, &self.grade_rad);
        match x.len() {
            0 => 0.0,
            1 => y[0],
            n => {
                if distance_m <= x[0] {
                    return y[0];
                }
                if distance_m >= x[n - 1] {
                    return y[n - 1];
                }
                let i = scan_segment(x, distance_m, &self.last.0);
                let f = (distance_m - x[i]) / (x[i + 1] - x[i]);
                y[i] + f * (y[i + 1] - y[i])
            }
        }
    }
}

/// Torque-dependent mesh and bearing losses: `T_loss = c0 + c1 |T_drive|` at the wheels, a
/// friction-like torque opposing the rotation (it reduces the drive when driving, adds to the
/// braking when coasting or regenerating, and holds at rest like a brake).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct DrivelineLosses {
    pub constant_n_m: f64,
    pub fraction: f64,
}

impl DrivelineLosses {
    pub fn torque_n_m(&self, drive_torque_n_m: f64) -> f64 {
        self.constant_n_m + self.fraction * drive_torque_n_m.abs()
    }
}

/// Half-shaft compliance: the drive torque acts on a driveline inertia `J_d` (wheel-referred)
/// that drives the wheels through a torsional spring `k` and damper `c`.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Compliance {
    pub inertia_kg_m2: f64,
    pub stiffness_n_m_per_rad: f64,
    pub damping_n_m_s_per_rad: f64,
}

/// Longitudinal tyre slip curve `F = mu W sin(C atan(B s))` with the slip
/// `s = (w r - v) / max(|v|, |w r|, v_floor)` (drive slip in 0..1, brake slip in -1..0).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct TyreSlip {
    pub stiffness_b: f64,
    pub shape_c: f64,
    pub friction_mu: f64,
}

/// Speed below which the slip is normalised by this floor instead of the speed (keeps the slip
/// finite at standstill).
pub const SLIP_SPEED_FLOOR_M_S: f64 = 1.0;
/// With compliance or tyre slip, a vehicle slower than this whose brakes and rolling resistance
/// can hold it is set at rest (the stiff tyre would otherwise creep at a few mm/s).
pub const HOLD_SPEED_M_S: f64 = 0.01;

impl TyreSlip {
    pub fn slip(speed_m_s: f64, wheel_speed_rad_s: f64, radius_m: f64) -> f64 {
        let vw = wheel_speed_rad_s * radius_m;
        let den = speed_m_s.abs().max(vw.abs()).max(SLIP_SPEED_FLOOR_M_S);
        (vw - speed_m_s) / den
    }
    pub fn force_n(&self, slip: f64, normal_n: f64) -> f64 {
        self.friction_mu * normal_n * (self.shape_c * (self.stiffness_b * slip).atan()).sin()
    }
    /// The slip that transmits `force_n` on the rising branch of the curve (None beyond the
    /// peak `mu W`).
    pub fn steady_slip(&self, force_n: f64, normal_n: f64) -> Option<f64> {
        let ratio = force_n / (self.friction_mu * normal_n);
        if ratio.abs() > 1.0 {
            return None;
        }
        Some((ratio.asin() / self.shape_c).tan() / self.stiffness_b)
    }
}

/// Which of the optional effects are on, with their parameters (None = off).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct BodyEffects {
    /// Road grade profile (already multiplied by its scale), added to the road_grade input.
    pub grade: Option<GradeProfile>,
    pub grade_scale: f64,
    pub losses: Option<DrivelineLosses>,
    pub compliance: Option<Compliance>,
    pub tyre: Option<TyreSlip>,
}

impl BodyEffects {
    /// Whether the extra degrees of freedom are needed.
    pub fn extended(&self) -> bool {
        self.compliance.is_some() || self.tyre.is_some()
    }
    /// Grade from the profile at a distance (0 without the effect).
    pub fn profile_grade_rad(&self, distance_m: f64) -> f64 {
        match &self.grade {
            Some(g) => self.grade_scale * g.eval(distance_m),
            None => 0.0,
        }
    }
    pub fn loss_torque_n_m(&self, drive_torque_n_m: f64) -> f64 {
        self.losses
            .map(|l| l.torque_n_m(drive_torque_n_m))
            .unwrap_or(0.0)
    }
    pub fn validate(&self, p: &BodyParams) -> Result<(), String> {
        if let Some(l) = self.losses {
            if !(l.constant_n_m >= 0.0 && l.fraction >= 0.0 && l.fraction < 1.0) {
                return Err(
                    "driveline_loss_constant must be >= 0 and driveline_loss_fraction in [0, 1)"
                        .into(),
                );
            }
        }
        if let Some(c) = self.compliance {
            if !(c.inertia_kg_m2 > 0.0
                && c.stiffness_n_m_per_rad > 0.0
                && c.damping_n_m_s_per_rad >= 0.0)
            {
                return Err("driveline_inertia and driveline_stiffness must be positive, driveline_damping non-negative".into());
            }
        }
        if let Some(t) = self.tyre {
            if !(t.stiffness_b > 0.0 && t.shape_c > 0.0 && t.friction_mu > 0.0) {
                return Err(
                    "tyre_slip_stiffness, tyre_slip_shape and road_friction must be positive"
                        .into(),
                );
            }
            if p.rotating_inertia_kg_m2 <= 0.0 {
                return Err("effect_tyre_slip needs a wheel inertia: switch effect_rotating_inertia on with rotating_inertia > 0".into());
            }
        }
        Ok(())
    }
}

/// A friction element's torque (or force) over one sub-step: sliding at full capacity against
/// the motion, or a fixed value (holding at rest, stopping inside the step, breaking away).
#[derive(Clone, Copy, Debug)]
enum Fric {
    Sliding(f64),
    Fixed(f64),
}

impl Fric {
    fn decide(cap: f64, speed: f64, other: f64, inertia: f64, h: f64) -> Fric {
        let f = friction_torque(cap, speed, other, inertia, h);
        if speed != 0.0 && f == -cap * speed.signum() {
            Fric::Sliding(speed.signum())
        } else {
            Fric::Fixed(f)
        }
    }
    /// Value for a capacity `cap` at the present stage.
    fn value(self, cap: f64) -> f64 {
        match self {
            Fric::Sliding(dir) => -dir * cap,
            Fric::Fixed(f) => f,
        }
    }
    /// After the sub-step: a held or stopping element leaves the body at rest.
    fn settle(self, cap: f64, before: f64, after: &mut f64) {
        match self {
            Fric::Fixed(f) if f.abs() < cap && (before == 0.0 || before * *after <= 0.0) => {
                *after = 0.0
            }
            Fric::Sliding(dir) if *after * dir < 0.0 => *after = 0.0,
            _ => {}
        }
    }
}

/// Everything that acts at one instant in the extended model.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExtendedForces {
    /// Half-shaft torque (the drive torque itself without compliance).
    pub shaft_torque_n_m: f64,
    /// Force at the contact patch (tyre force with slip; shaft torque / r without).
    pub tractive_n: f64,
    pub slip: f64,
    pub wheel_speed_rad_s: f64,
}

use crate::components::brake::friction_torque;

/// y = [v, w_wheel, w_driveline, twist, x, h, dissipated, drive work].
type Y = [f64; 8];

impl BodyParams {
    fn wheel_speed(&self, fx: &BodyEffects, st_v: f64, ww: f64) -> f64 {
        if fx.tyre.is_some() {
            ww
        } else {
            st_v / self.wheel_radius_m
        }
    }

    /// Instantaneous forces of the extended model at state `y`.
    pub fn extended_forces(&self, fx: &BodyEffects, y: &[f64], u: &BodyInputs) -> ExtendedForces {
        self.extended_forces_on(fx, y, u, Slope::of(u))
    }

    fn extended_forces_on(
        &self,
        fx: &BodyEffects,
        y: &[f64],
        u: &BodyInputs,
        g: Slope,
    ) -> ExtendedForces {
        let r = self.wheel_radius_m;
        let w_wheel = self.wheel_speed(fx, y[0], y[1]);
        let shaft = match fx.compliance {
            Some(c) => c.stiffness_n_m_per_rad * y[3] + c.damping_n_m_s_per_rad * (y[2] - w_wheel),
            None => u.drive_torque_n_m,
        };
        match fx.tyre {
            Some(t) => {
                let slip = TyreSlip::slip(y[0], y[1], r);
                let normal = self.mass_kg * self.gravity_m_s2 * g.cos;
                ExtendedForces {
                    shaft_torque_n_m: shaft,
                    tractive_n: t.force_n(slip, normal),
                    slip,
                    wheel_speed_rad_s: w_wheel,
                }
            }
            None => ExtendedForces {
                shaft_torque_n_m: shaft,
                tractive_n: shaft / r,
                slip: 0.0,
                wheel_speed_rad_s: w_wheel,
            },
        }
    }

    /// Rates of the extended state with the friction decisions (vehicle, wheel) held; `held`
    /// freezes the wheel and the vehicle (the driveline inertia still moves).
    fn extended_rates(
        &self,
        fx: &BodyEffects,
        y: &Y,
        u: &BodyInputs,
        (veh, wheel): (Fric, Fric),
        held: bool,
        g: Slope,
    ) -> Y {
        let r = self.wheel_radius_m;
        let f = self.forces_on(y[0], u, g);
        let e = self.extended_forces_on(fx, y, u, g);
        let wheel_cap = u.brake_torque_n_m.max(0.0) + u.loss_torque_n_m.max(0.0);
        let mut d = [0.0; 8];
        let w_wheel = e.wheel_speed_rad_s;
        if let Some(c) = fx.compliance {
            d[2] = (u.drive_torque_n_m - e.shaft_torque_n_m) / c.inertia_kg_m2;
            d[3] = y[2] - w_wheel;
            d[6] += c.damping_n_m_s_per_rad * d[3] * d[3];
            d[7] = u.drive_torque_n_m * y[2];
        } else {
            d[7] = u.drive_torque_n_m * w_wheel;
        }
        if held {
            return d;
        }
        match fx.tyre {
            Some(_) => {
                let f_roll = veh.value(f.rolling_n);
                let t_wheel = wheel.value(wheel_cap);
                d[0] = (e.tractive_n - f.grade_n - f.aero_n + f_roll) / self.mass_kg;
                d[1] =
                    (e.shaft_torque_n_m - e.tractive_n * r + t_wheel) / self.rotating_inertia_kg_m2;
                d[6] += -f_roll * y[0] - t_wheel * y[1] + e.tractive_n * (y[1] * r - y[0]);
            }
            None => {
                let f_fric = veh.value(f.rolling_n + wheel_cap / r);
                d[0] = (e.tractive_n - f.grade_n - f.aero_n + f_fric) / self.equivalent_mass_kg();
                d[1] = d[0] / r;
                d[6] += -f_fric * y[0];
            }
        }
        d[4] = y[0];
        d[5] = y[0] * g.sin;
        d[6] += f.aero_n * y[0];
        d
    }

    fn pack(st: &BodyState) -> Y {
        [
            st.speed_m_s,
            st.wheel_speed_rad_s,
            st.driveline_speed_rad_s,
            st.twist_rad,
            st.distance_m,
            st.height_m,
            st.dissipated_j,
            st.drive_work_j,
        ]
    }

    /// Whether the wheel and the vehicle are (nearly) at rest and held by the friction
    /// elements against the shaft torque and the grade.
    fn extended_holds(&self, fx: &BodyEffects, y: &Y, u: &BodyInputs, g: Slope) -> bool {
        let r = self.wheel_radius_m;
        let ww = self.wheel_speed(fx, y[0], y[1]);
        if y[0].abs() >= HOLD_SPEED_M_S || (ww * r).abs() >= HOLD_SPEED_M_S {
            return false;
        }
        let f = self.forces_on(0.0, u, g);
        let mut at_rest = *y;
        at_rest[0] = 0.0;
        at_rest[1] = 0.0;
        let shaft = self.extended_forces_on(fx, &at_rest, u, g).shaft_torque_n_m;
        let net = shaft / r - f.grade_n;
        net.abs() <= f.rolling_n + f.brake_n + f.loss_n
    }

    /// Friction decisions for a sub-step of `h` from state `y`.
    fn extended_decide(
        &self,
        fx: &BodyEffects,
        y: &Y,
        u: &BodyInputs,
        h: f64,
        g: Slope,
    ) -> (Fric, Fric) {
        let r = self.wheel_radius_m;
        let f = self.forces_on(y[0], u, g);
        let e = self.extended_forces_on(fx, y, u, g);
        let wheel_cap = u.brake_torque_n_m.max(0.0) + u.loss_torque_n_m.max(0.0);
        match fx.tyre {
            Some(_) => {
                let veh = Fric::decide(
                    f.rolling_n,
                    y[0],
                    e.tractive_n - f.grade_n - f.aero_n,
                    self.mass_kg,
                    h,
                );
                let wheel = Fric::decide(
                    wheel_cap,
                    y[1],
                    e.shaft_torque_n_m - e.tractive_n * r,
                    self.rotating_inertia_kg_m2,
                    h,
                );
                (veh, wheel)
            }
            None => (
                Fric::decide(
                    f.rolling_n + wheel_cap / r,
                    y[0],
                    e.tractive_n - f.grade_n - f.aero_n,
                    self.equivalent_mass_kg(),
                    h,
                ),
                Fric::Fixed(0.0),
            ),
        }
    }

    /// Fastest eigenvalue magnitude of the extra states (for the sub-step count).
    fn extended_stiffness(&self, fx: &BodyEffects, u: &BodyInputs, v: f64, ww: f64) -> f64 {
        let r = self.wheel_radius_m;
        let mut lam = 0.0;
        let j2 = match fx.tyre {
            Some(t) => {
                let normal = self.mass_kg * self.gravity_m_s2;
                let den = v.abs().max((ww * r).abs()).max(SLIP_SPEED_FLOOR_M_S);
                let slope = t.friction_mu * normal * t.stiffness_b * t.shape_c / den;
                lam += slope * (r * r / self.rotating_inertia_kg_m2 + 1.0 / self.mass_kg);
                self.rotating_inertia_kg_m2
            }
            None => self.equivalent_mass_kg() * r * r,
        };
        if let Some(c) = fx.compliance {
            let inv = 1.0 / c.inertia_kg_m2 + 1.0 / j2;
            lam += (c.stiffness_n_m_per_rad * inv).sqrt() + c.damping_n_m_s_per_rad * inv;
        }
        let _ = u;
        lam
    }

    /// Initial extra states for a vehicle at `speed`: wheel rolling without slip, driveline
    /// turning with it, the half-shaft pre-twisted to carry the drive torque in steady motion.
    pub fn extended_initial(&self, fx: &BodyEffects, st: &mut BodyState, u: &BodyInputs) {
        let r = self.wheel_radius_m;
        st.wheel_speed_rad_s = st.speed_m_s / r;
        st.driveline_speed_rad_s = st.speed_m_s / r;
        st.twist_rad = 0.0;
        if let Some(c) = fx.compliance {
            let f = self.forces(st.speed_m_s, u);
            let dir = if st.speed_m_s != 0.0 {
                st.speed_m_s.signum()
            } else {
                u.drive_torque_n_m.signum()
            };
            let resist = (f.grade_n + f.aero_n + dir * f.rolling_n) * r;
            let j2 = self.equivalent_mass_kg() * r * r;
            let jd = c.inertia_kg_m2;
            let shaft = (j2 * u.drive_torque_n_m + jd * resist) / (jd + j2);
            st.twist_rad = shaft / c.stiffness_n_m_per_rad;
        }
    }

    /// Acceleration of the vehicle in the extended model at the present state.
    pub fn extended_acceleration(&self, fx: &BodyEffects, st: &BodyState, u: &BodyInputs) -> f64 {
        self.extended_acceleration_on(fx, st, u, Slope::of(u))
    }

    fn extended_acceleration_on(
        &self,
        fx: &BodyEffects,
        st: &BodyState,
        u: &BodyInputs,
        g: Slope,
    ) -> f64 {
        let y = Self::pack(st);
        if st.held || self.extended_holds(fx, &y, u, g) && y[0] == 0.0 {
            return 0.0;
        }
        let (veh, wheel) = self.extended_decide(fx, &y, u, 1e-6, g);
        self.extended_rates(fx, &y, u, (veh, wheel), false, g)[0]
    }

    /// One internal step of the extended model (compliance and/or tyre slip), inputs held.
    ///
    /// States: vehicle speed, wheel speed (tyre slip), driveline speed and half-shaft twist
    /// (compliance). The step is split into sub-steps short enough for the fastest eigenvalue
    /// (tyre slip stiffness, torsional mode) to lie well inside the RK4 stability region
    /// (|lambda h| <= 1.5). The friction elements (rolling resistance on the vehicle, brakes and
    /// driveline losses on the wheel) are decided at the start of each sub-step with the
    /// stick-slip rule of [`friction_torque`] and held over it; a held or stopping element
    /// leaves its body at rest at the end. Returns the acceleration at the end of the step.
    pub fn step_extended(
        &self,
        fx: &BodyEffects,
        st: &mut BodyState,
        u: &BodyInputs,
        dt_s: f64,
    ) -> f64 {
        let r = self.wheel_radius_m;
        let g = Slope::of(u);
        let lam = self.extended_stiffness(fx, u, st.speed_m_s, st.wheel_speed_rad_s);
        let n = ((lam * dt_s / 1.5).ceil()).clamp(1.0, 10_000.0) as usize;
        let h = dt_s / n as f64;
        let wheel_cap = u.brake_torque_n_m.max(0.0) + u.loss_torque_n_m.max(0.0);
        let mut y = Self::pack(st);
        let mut held = false;
        for _ in 0..n {
            held = self.extended_holds(fx, &y, u, g);
            if held && (y[0] != 0.0 || (fx.tyre.is_some() && y[1] != 0.0)) {
                // Book the little kinetic energy left as friction work.
                let jw = if fx.tyre.is_some() {
                    self.rotating_inertia_kg_m2
                } else {
                    0.0
                };
                let m = if fx.tyre.is_some() {
                    self.mass_kg
                } else {
                    self.equivalent_mass_kg()
                };
                y[6] += 0.5 * m * y[0] * y[0] + 0.5 * jw * y[1] * y[1];
                y[0] = 0.0;
                y[1] = 0.0;
            }
            let (veh, wheel) = if held {
                (Fric::Fixed(0.0), Fric::Fixed(0.0))
            } else {
                self.extended_decide(fx, &y, u, h, g)
            };
            let k1 = self.extended_rates(fx, &y, u, (veh, wheel), held, g);
            let mid = |k: &Y, s: f64| -> Y {
                let mut z = y;
                for i in 0..8 {
                    z[i] += s * k[i];
                }
                z
            };
            let k2 = self.extended_rates(fx, &mid(&k1, h / 2.0), u, (veh, wheel), held, g);
            let k3 = self.extended_rates(fx, &mid(&k2, h / 2.0), u, (veh, wheel), held, g);
            let k4 = self.extended_rates(fx, &mid(&k3, h), u, (veh, wheel), held, g);
            let y0 = y;
            for i in 0..8 {
                y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
            if !held {
                let f = self.forces_on(y0[0], u, g);
                match fx.tyre {
                    Some(_) => {
                        veh.settle(f.rolling_n, y0[0], &mut y[0]);
                        wheel.settle(wheel_cap, y0[1], &mut y[1]);
                    }
                    None => {
                        veh.settle(f.rolling_n + wheel_cap / r, y0[0], &mut y[0]);
                        y[1] = y[0] / r;
                    }
                }
            }
        }
        st.speed_m_s = y[0];
        st.wheel_speed_rad_s = if fx.tyre.is_some() { y[1] } else { y[0] / r };
        st.driveline_speed_rad_s = y[2];
        st.twist_rad = y[3];
        st.distance_m = y[4];
        st.height_m = y[5];
        st.dissipated_j = y[6];
        st.drive_work_j = y[7];
        st.held = held && y[0] == 0.0;
        self.extended_acceleration_on(fx, st, u, g)
    }

    /// Kinetic energy of the extended model: vehicle, wheel and driveline inertia.
    pub fn extended_kinetic_energy_j(&self, fx: &BodyEffects, st: &BodyState) -> f64 {
        let mut e = match fx.tyre {
            Some(_) => {
                0.5 * self.mass_kg * st.speed_m_s * st.speed_m_s
                    + 0.5 * self.rotating_inertia_kg_m2 * st.wheel_speed_rad_s.powi(2)
            }
            None => self.kinetic_energy_j(st),
        };
        if let Some(c) = fx.compliance {
            e += 0.5 * c.inertia_kg_m2 * st.driveline_speed_rad_s.powi(2);
        }
        e
    }

    /// Potential energy: height plus the elastic energy of the twisted half-shaft.
    pub fn extended_potential_energy_j(&self, fx: &BodyEffects, st: &BodyState) -> f64 {
        let spring = fx
            .compliance
            .map(|c| 0.5 * c.stiffness_n_m_per_rad * st.twist_rad * st.twist_rad)
            .unwrap_or(0.0);
        self.potential_energy_j(st) + spring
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
                ..Default::default()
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

    /// A body with only what a test asks for: no drag, no rolling resistance.
    fn bare() -> BodyParams {
        BodyParams {
            drag_area_m2: 0.0,
            rolling_f0: 0.0,
            rolling_f1_s_m: 0.0,
            ..BodyParams::default()
        }
    }

    #[test]
    fn the_grade_tables_segment_hint_finds_the_segment_a_search_finds() {
        let text = "0:0,150:0.03,400:-0.02,700:0.04,1000:0,1400:-0.03,2000:0.02,4000:0";
        let hinted = GradeProfile::parse(text).unwrap();
        // Forward, backward, jumps across segments, the knots themselves and the ends: each
        // value from the hinted table equals a fresh table's (no hint yet: a scan from the start).
        let mut d: Vec<f64> = (0..600).map(|k| k as f64 * 7.3 - 50.0).collect();
        d.extend((0..300).rev().map(|k| k as f64 * 13.1));
        d.extend([
            150.0, 149.999, 400.0, 3999.0, 4000.0, 5000.0, 0.0, 1400.0, 1000.0,
        ]);
        for &x in &d {
            let fresh = GradeProfile::parse(text).unwrap().eval(x);
            assert_eq!(hinted.eval(x).to_bits(), fresh.to_bits(), "at {x} m");
        }
    }

    #[test]
    fn grade_table_interpolates_in_distance() {
        let g = GradeProfile::parse("0:0, 100:0.05,200:-0.02").unwrap();
        assert_eq!(g.eval(-5.0), 0.0);
        assert!((g.eval(50.0) - 0.025).abs() < 1e-15);
        // 150 m: halfway between 0.05 and -0.02.
        assert!((g.eval(150.0) - 0.015).abs() < 1e-15);
        assert_eq!(g.eval(1e6), -0.02);
        assert_eq!(GradeProfile::parse("").unwrap().eval(10.0), 0.0);
        assert!(GradeProfile::parse("0:0,0:0.1")
            .unwrap_err()
            .contains("increase"));
        assert!(GradeProfile::parse("0:0.7").unwrap_err().contains("0.5"));
        assert!(GradeProfile::parse("10")
            .unwrap_err()
            .contains("distance_m:grade_rad"));
        assert!(GradeProfile::parse("0:x").unwrap_err().contains("grade"));
        let fx = BodyEffects {
            grade: Some(g),
            grade_scale: 2.0,
            ..Default::default()
        };
        assert!((fx.profile_grade_rad(50.0) - 0.05).abs() < 1e-15);
    }

    #[test]
    fn driveline_losses_lower_the_steady_speed_by_the_hand_computed_amount() {
        // Flat, constant drive T: steady when T - c0 - c1 T = r (f0 m g + 0.5 rho CdA v^2).
        let p = BodyParams {
            rolling_f1_s_m: 0.0,
            ..BodyParams::default()
        };
        let t = 200.0;
        let (c0, c1) = (12.0, 0.06);
        let v_ss = |t_net: f64| -> f64 {
            let f = t_net / p.wheel_radius_m - p.rolling_f0 * p.mass_kg * p.gravity_m_s2;
            (f / (0.5 * p.air_density_kg_m3 * p.drag_area_m2)).sqrt()
        };
        let run = |loss: f64| -> f64 {
            let u = BodyInputs {
                drive_torque_n_m: t,
                loss_torque_n_m: loss,
                ..Default::default()
            };
            let mut st = BodyState {
                speed_m_s: 20.0,
                ..Default::default()
            };
            for _ in 0..200_000 {
                p.step(&mut st, &u, 1e-2);
            }
            st.speed_m_s
        };
        let losses = DrivelineLosses {
            constant_n_m: c0,
            fraction: c1,
        };
        let v_nominal = run(0.0);
        let v_lossy = run(losses.torque_n_m(t));
        assert!(
            (v_nominal - v_ss(t)).abs() < 1e-6,
            "{v_nominal} vs {}",
            v_ss(t)
        );
        let expected = v_ss(t - c0 - c1 * t);
        assert!((v_lossy - expected).abs() < 1e-6, "{v_lossy} vs {expected}");
        // About 2 m/s slower at these values.
        assert!(v_nominal - v_lossy > 1.5, "{v_nominal} {v_lossy}");
    }

    #[test]
    fn driveline_losses_brake_a_coasting_car_and_hold_it() {
        let p = bare();
        let u = BodyInputs {
            loss_torque_n_m: 20.0,
            ..Default::default()
        };
        let mut st = BodyState {
            speed_m_s: 1.0,
            ..Default::default()
        };
        let a = p.step(&mut st, &u, 1e-3);
        assert!((a + 20.0 / p.wheel_radius_m / p.equivalent_mass_kg()).abs() < 1e-9);
        for _ in 0..100_000 {
            p.step(&mut st, &u, 1e-3);
        }
        assert_eq!(st.speed_m_s, 0.0);
        assert!(st.held);
    }

    fn compliance() -> BodyEffects {
        BodyEffects {
            compliance: Some(Compliance {
                inertia_kg_m2: 5.0,
                stiffness_n_m_per_rad: 5000.0,
                damping_n_m_s_per_rad: 0.0,
            }),
            ..Default::default()
        }
    }

    #[test]
    fn torque_step_with_compliance_oscillates_at_the_natural_frequency() {
        let p = bare();
        let fx = compliance();
        let c = fx.compliance.unwrap();
        let mut st = BodyState {
            speed_m_s: 10.0,
            ..Default::default()
        };
        p.extended_initial(&fx, &mut st, &BodyInputs::default());
        assert_eq!(st.twist_rad, 0.0);
        let t = 300.0;
        let u = BodyInputs {
            drive_torque_n_m: t,
            ..Default::default()
        };
        // Hand: J2 = m r^2 + J_rot = 1130 0.2876^2 + 2 = 95.466 kg m2;
        // w = sqrt(k (1/J1 + 1/J2)) = sqrt(5000 (0.2 + 0.010475)) = 32.44 rad/s (5.16 Hz).
        let j2 = p.mass_kg * p.wheel_radius_m.powi(2) + p.rotating_inertia_kg_m2;
        let w = (c.stiffness_n_m_per_rad * (1.0 / c.inertia_kg_m2 + 1.0 / j2)).sqrt();
        // The twist oscillates about the steady value T J2 / ((J1 + J2) k).
        let mean = t * j2 / ((c.inertia_kg_m2 + j2) * c.stiffness_n_m_per_rad);
        let dt = 1e-3;
        let mut crossings = Vec::new();
        let mut prev = st.twist_rad - mean;
        let mut max_twist: f64 = 0.0;
        let mut max_jerk_accel = (f64::MAX, f64::MIN);
        for i in 1..=3000 {
            let a = p.step_extended(&fx, &mut st, &u, dt);
            max_jerk_accel = (max_jerk_accel.0.min(a), max_jerk_accel.1.max(a));
            let x = st.twist_rad - mean;
            max_twist = max_twist.max(st.twist_rad);
            if prev < 0.0 && x >= 0.0 {
                // Linear interpolation of the crossing time.
                crossings.push((i as f64 - x / (x - prev)) * dt);
            }
            prev = x;
        }
        let n = crossings.len();
        assert!(n >= 10, "{n} crossings");
        let period = (crossings[n - 1] - crossings[0]) / (n - 1) as f64;
        let w_sim = 2.0 * std::f64::consts::PI / period;
        assert!((w_sim / w - 1.0).abs() < 1e-3, "w {w_sim} vs {w}");
        // Undamped step response overshoots to twice the mean twist.
        assert!(
            (max_twist / (2.0 * mean) - 1.0).abs() < 1e-3,
            "{max_twist} {mean}"
        );
        // The vehicle acceleration oscillates between 0 and twice the rigid value.
        let a_rigid = t
            / p.wheel_radius_m
            / (p.equivalent_mass_kg() + c.inertia_kg_m2 / p.wheel_radius_m.powi(2));
        assert!(
            max_jerk_accel.0.abs() < 0.01 * a_rigid
                && (max_jerk_accel.1 / (2.0 * a_rigid) - 1.0).abs() < 0.01
        );
    }

    #[test]
    fn damping_decays_the_oscillation_and_energy_closes() {
        let p = BodyParams::default();
        let mut fx = compliance();
        fx.compliance.as_mut().unwrap().damping_n_m_s_per_rad = 40.0;
        let mut st = BodyState::default();
        p.extended_initial(&fx, &mut st, &BodyInputs::default());
        let phases = [(5.0, 400.0, 0.0), (5.0, -100.0, 0.0), (10.0, 0.0, 800.0)];
        let mut work = 0.0;
        for (dur, drive, brake) in phases {
            let u = BodyInputs {
                drive_torque_n_m: drive,
                brake_torque_n_m: brake,
                ..Default::default()
            };
            for _ in 0..(dur / 1e-3) as usize {
                let w0 = st.drive_work_j;
                p.step_extended(&fx, &mut st, &u, 1e-3);
                work += (st.drive_work_j - w0).abs();
            }
        }
        assert!(st.held && st.speed_m_s == 0.0);
        // After 10 s at rest the shaft is unwound to the held drive torque (0).
        assert!(st.twist_rad.abs() < 1e-4, "{}", st.twist_rad);
        let balance = st.drive_work_j
            - p.extended_kinetic_energy_j(&fx, &st)
            - p.extended_potential_energy_j(&fx, &st)
            - st.dissipated_j;
        assert!(
            balance.abs() < 2e-3 * work,
            "residual {balance} J of {work} J"
        );
    }

    fn tyre() -> BodyEffects {
        BodyEffects {
            tyre: Some(TyreSlip {
                stiffness_b: 10.0,
                shape_c: 1.65,
                friction_mu: 0.9,
            }),
            ..Default::default()
        }
    }

    #[test]
    fn steady_slip_carries_the_grade_force_on_the_slip_curve() {
        // On a 6 % grade the drive torque T = m g sin(theta) r holds a constant speed; the tyre
        // then transmits F = m g sin(theta) at the slip s = tan(asin(F / (mu W)) / C) / B and
        // the wheel turns at v / (1 - s).
        let p = bare();
        let fx = tyre();
        let t = fx.tyre.unwrap();
        let grade = 0.06f64.atan();
        let f = p.mass_kg * p.gravity_m_s2 * grade.sin();
        let normal = p.mass_kg * p.gravity_m_s2 * grade.cos();
        let u = BodyInputs {
            drive_torque_n_m: f * p.wheel_radius_m,
            road_grade_rad: grade,
            ..Default::default()
        };
        let mut st = BodyState {
            speed_m_s: 15.0,
            ..Default::default()
        };
        p.extended_initial(&fx, &mut st, &u);
        for _ in 0..5000 {
            p.step_extended(&fx, &mut st, &u, 1e-3);
        }
        let s_hand = t.steady_slip(f, normal).unwrap();
        // ~ 0.0038 at these values.
        assert!(s_hand > 0.003 && s_hand < 0.005, "{s_hand}");
        let s = TyreSlip::slip(st.speed_m_s, st.wheel_speed_rad_s, p.wheel_radius_m);
        assert!((s / s_hand - 1.0).abs() < 1e-4, "slip {s} vs {s_hand}");
        let vw = st.wheel_speed_rad_s * p.wheel_radius_m;
        assert!((vw - st.speed_m_s / (1.0 - s_hand)).abs() < 1e-4);
        // The car lost a little speed while the slip built up, then held it.
        assert!(
            st.speed_m_s < 15.0 && st.speed_m_s > 14.9,
            "{}",
            st.speed_m_s
        );
    }

    #[test]
    fn tyre_force_saturates_and_hard_braking_locks_the_wheel() {
        let p = bare();
        let fx = tyre();
        let mu = fx.tyre.unwrap().friction_mu;
        // Too much drive for the road: the wheel spins up, the force stays below mu W.
        let u = BodyInputs {
            drive_torque_n_m: 5000.0,
            ..Default::default()
        };
        let mut st = BodyState {
            speed_m_s: 5.0,
            ..Default::default()
        };
        p.extended_initial(&fx, &mut st, &u);
        let mut a_max: f64 = 0.0;
        for _ in 0..1000 {
            a_max = a_max.max(p.step_extended(&fx, &mut st, &u, 1e-3));
        }
        let s = TyreSlip::slip(st.speed_m_s, st.wheel_speed_rad_s, p.wheel_radius_m);
        assert!(s > 0.3, "spinning: slip {s}");
        assert!(a_max <= mu * p.gravity_m_s2 * (1.0 + 1e-9), "{a_max}");
        // Braking far beyond the tyre's grip: the wheel locks (slip -1), the car still stops.
        let u = BodyInputs {
            brake_torque_n_m: 8000.0,
            ..Default::default()
        };
        let mut st = BodyState {
            speed_m_s: 20.0,
            ..Default::default()
        };
        p.extended_initial(&fx, &mut st, &u);
        for _ in 0..200 {
            p.step_extended(&fx, &mut st, &u, 1e-3);
        }
        assert_eq!(st.wheel_speed_rad_s, 0.0);
        let s = TyreSlip::slip(st.speed_m_s, st.wheel_speed_rad_s, p.wheel_radius_m);
        assert_eq!(s, -1.0);
        // Locked-wheel deceleration: mu W sin(C atan(-B)) / m.
        let a = p.extended_acceleration(&fx, &st, &u);
        let t = fx.tyre.unwrap();
        let a_hand = t.force_n(-1.0, p.mass_kg * p.gravity_m_s2) / p.mass_kg;
        assert!((a - a_hand).abs() < 1e-9, "{a} vs {a_hand}");
        for _ in 0..10_000 {
            p.step_extended(&fx, &mut st, &u, 1e-3);
        }
        assert_eq!(st.speed_m_s, 0.0);
        assert!(st.held);
    }
}
