//! Dry single-plate clutch with the paper's 1 s gear-shift sequence and an automated launch.
//!
//! Capacity, paper eq. 13 (uniform wear): `T_CL = (2/3) mu F_n n (Ro^3 - Ri^3) / (Ro^2 - Ri^2)`.
//! The paper takes F_n from a graphical method it does not reproduce, so the defaults are chosen:
//! mu = 0.27 (organic facing), two faces, Ro = 95 mm, Ri = 67.5 mm (a 190 mm disc, usual for a
//! 1.0 L car) and F_n = 2500 N, giving 110.7 N m, 1.37 x the engine's 81 N m peak.
//!
//! Shift: 0.3 s disengage (capacity ramps full -> 0), 0.2 s synchronise (capacity 0, the gearbox
//! changes ratio at the start), 0.5 s re-engage (capacity ramps 0 -> full).
//!
//! Launch: while the clutch disc turns slower than idle (vehicle nearly stopped) the capacity is
//! `full * ((w_e - w_idle) / dw)^2` (0 at or below idle), so the driver's throttle raises engine
//! speed and with it the clutch torque, the engine is never pulled below idle, and the clutch
//! opens by itself when the car stops. Once the disc is above idle the launch factor rises to 1
//! at a limited rate so the hand-over to a closed clutch has no torque step.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ClutchParams {
    pub friction_coefficient: f64,
    pub faces: f64,
    pub outer_radius_m: f64,
    pub inner_radius_m: f64,
    pub normal_force_n: f64,
    pub disengage_time_s: f64,
    pub synchronise_time_s: f64,
    pub engage_time_s: f64,
    /// `dw` of the launch law: engine speed above idle at which launch capacity is full. 2000 rpm
    /// puts a full-throttle launch at roughly 2500-3000 rpm.
    pub launch_speed_span_rad_s: f64,
    /// Rate (1/s) at which the launch factor may rise once the disc is above idle.
    pub launch_engage_rate_per_s: f64,
}

impl Default for ClutchParams {
    fn default() -> Self {
        Self {
            friction_coefficient: 0.27,
            faces: 2.0,
            outer_radius_m: 0.095,
            inner_radius_m: 0.0675,
            normal_force_n: 2500.0,
            disengage_time_s: 0.3,
            synchronise_time_s: 0.2,
            engage_time_s: 0.5,
            launch_speed_span_rad_s: 2000.0 * std::f64::consts::PI / 30.0,
            launch_engage_rate_per_s: 2.0,
        }
    }
}

impl ClutchParams {
    pub fn validate(&self) -> Result<(), String> {
        for (n, v) in [
            ("clutch friction_coefficient", self.friction_coefficient),
            ("clutch faces", self.faces),
            ("clutch outer_radius_m", self.outer_radius_m),
            ("clutch normal_force_n", self.normal_force_n),
            ("clutch disengage_time_s", self.disengage_time_s),
            ("clutch synchronise_time_s", self.synchronise_time_s),
            ("clutch engage_time_s", self.engage_time_s),
            (
                "clutch launch_speed_span_rad_s",
                self.launch_speed_span_rad_s,
            ),
            (
                "clutch launch_engage_rate_per_s",
                self.launch_engage_rate_per_s,
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{n} must be positive, got {v}"));
            }
        }
        if !(self.inner_radius_m >= 0.0 && self.inner_radius_m < self.outer_radius_m) {
            return Err(format!(
                "clutch inner_radius_m must be in [0, outer_radius_m), got {}",
                self.inner_radius_m
            ));
        }
        Ok(())
    }

    /// Paper eq. 13.
    pub fn capacity_n_m(&self) -> f64 {
        let (ro, ri) = (self.outer_radius_m, self.inner_radius_m);
        2.0 / 3.0
            * self.friction_coefficient
            * self.normal_force_n
            * self.faces
            * (ro.powi(3) - ri.powi(3))
            / (ro * ro - ri * ri)
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ClutchPhase {
    #[default]
    Engaged,
    Disengaging,
    Synchronising,
    Engaging,
    /// Automated launch/stop control is slipping or holding the clutch partly open.
    Launch,
    /// Fully open outside a shift (engine off, or stopped at idle).
    Open,
}

impl ClutchPhase {
    /// Stable integer code for outputs.
    pub fn code(self) -> i32 {
        match self {
            ClutchPhase::Engaged => 0,
            ClutchPhase::Disengaging => 1,
            ClutchPhase::Synchronising => 2,
            ClutchPhase::Engaging => 3,
            ClutchPhase::Launch => 4,
            ClutchPhase::Open => 5,
        }
    }

    fn is_shifting(self) -> bool {
        matches!(
            self,
            ClutchPhase::Disengaging | ClutchPhase::Synchronising | ClutchPhase::Engaging
        )
    }
}

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct ClutchState {
    pub phase: ClutchPhase,
    pub phase_time_s: f64,
    /// Gear actually engaged (0 = neutral).
    pub gear: usize,
    pub target_gear: usize,
    pub launch_factor: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClutchOutput {
    pub capacity_n_m: f64,
    pub phase: ClutchPhase,
    pub gear: usize,
    /// The ratio changed during this step (the plant synchronises the gearbox input then).
    pub gear_changed: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Clutch {
    pub params: ClutchParams,
}

impl Clutch {
    pub fn new(params: ClutchParams) -> Result<Self, String> {
        params.validate()?;
        Ok(Self { params })
    }

    // The speeds and flags are independent plant signals; bundling them would only rename them.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &self,
        state: &mut ClutchState,
        gear_request: usize,
        engine_on: bool,
        engine_speed_rad_s: f64,
        disc_speed_rad_s: f64,
        idle_speed_rad_s: f64,
        dt_s: f64,
    ) -> ClutchOutput {
        let p = &self.params;
        let request = gear_request.min(5);
        let mut gear_changed = false;

        // Shift state machine.
        if request != state.gear && !state.phase.is_shifting() {
            state.phase = ClutchPhase::Disengaging;
            state.phase_time_s = 0.0;
        } else if state.phase == ClutchPhase::Engaging && request != state.gear {
            // Reverse the ramp from where it is, so the capacity stays continuous.
            let f = (state.phase_time_s / p.engage_time_s).clamp(0.0, 1.0);
            state.phase = ClutchPhase::Disengaging;
            state.phase_time_s = (1.0 - f) * p.disengage_time_s;
        }
        if state.phase.is_shifting() {
            state.target_gear = request;
        }
        let mut shift_factor = 1.0;
        match state.phase {
            ClutchPhase::Disengaging => {
                state.phase_time_s += dt_s;
                if state.phase_time_s >= p.disengage_time_s {
                    state.phase = ClutchPhase::Synchronising;
                    state.phase_time_s = 0.0;
                    state.gear = state.target_gear;
                    gear_changed = true;
                    shift_factor = 0.0;
                } else {
                    shift_factor = 1.0 - state.phase_time_s / p.disengage_time_s;
                }
            }
            ClutchPhase::Synchronising => {
                if state.gear != state.target_gear {
                    state.gear = state.target_gear;
                    gear_changed = true;
                }
                state.phase_time_s += dt_s;
                shift_factor = 0.0;
                if state.phase_time_s >= p.synchronise_time_s {
                    state.phase = ClutchPhase::Engaging;
                    state.phase_time_s = 0.0;
                }
            }
            ClutchPhase::Engaging => {
                state.phase_time_s += dt_s;
                shift_factor = (state.phase_time_s / p.engage_time_s).min(1.0);
                if state.phase_time_s >= p.engage_time_s {
                    state.phase = ClutchPhase::Engaged;
                    state.phase_time_s = 0.0;
                }
            }
            _ => {}
        }

        // Launch control.
        let target = if disc_speed_rad_s.abs() < idle_speed_rad_s {
            let x = ((engine_speed_rad_s - idle_speed_rad_s) / p.launch_speed_span_rad_s)
                .clamp(0.0, 1.0);
            x * x
        } else {
            1.0
        };
        let lf = if state.launch_factor.is_finite() {
            state.launch_factor
        } else {
            0.0
        };
        state.launch_factor = target
            .min(lf + p.launch_engage_rate_per_s * dt_s)
            .clamp(0.0, 1.0);
        if !engine_on {
            state.launch_factor = 0.0;
        }

        if !state.phase.is_shifting() {
            state.phase = if !engine_on || state.launch_factor == 0.0 {
                ClutchPhase::Open
            } else if state.launch_factor < 1.0 {
                ClutchPhase::Launch
            } else {
                ClutchPhase::Engaged
            };
        }
        let factor = if engine_on {
            shift_factor.min(state.launch_factor)
        } else {
            0.0
        };
        ClutchOutput {
            capacity_n_m: p.capacity_n_m() * factor,
            phase: state.phase,
            gear: state.gear,
            gear_changed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const IDLE: f64 = 83.7758;

    #[test]
    fn capacity_by_eq_13() {
        let p = ClutchParams::default();
        // (Ro^3 - Ri^3)/(Ro^2 - Ri^2) = 5.49828e-4 / 4.46875e-3 = 0.123038 m.
        let expect = 2.0 / 3.0 * 0.27 * 2500.0 * 2.0 * 0.123038;
        assert!((p.capacity_n_m() - expect).abs() < 1e-3);
        let margin = p.capacity_n_m() / 81.0;
        assert!((1.3..1.4).contains(&margin), "{margin}");
    }

    #[test]
    fn shift_sequence_timing() {
        let c = Clutch::new(ClutchParams::default()).unwrap();
        let full = c.params.capacity_n_m();
        let mut s = ClutchState {
            gear: 1,
            target_gear: 1,
            launch_factor: 1.0,
            ..Default::default()
        };
        let dt = 1e-3;
        let mut t = 0.0;
        let mut changed_at = None;
        let mut samples = Vec::new();
        for _ in 0..1200 {
            let o = c.step(&mut s, 2, true, 300.0, 300.0, IDLE, dt);
            t += dt;
            if o.gear_changed {
                changed_at = Some(t);
            }
            samples.push((t, o.capacity_n_m, o.phase, o.gear));
        }
        let at = |time: f64| samples[(time / dt).round() as usize - 1];
        assert!((at(0.15).1 - 0.5 * full).abs() < 0.01 * full);
        assert_eq!(at(0.15).3, 1);
        assert!((changed_at.unwrap() - 0.3).abs() < 1.5e-3);
        assert_eq!(at(0.4).1, 0.0);
        assert_eq!(at(0.4).2, ClutchPhase::Synchronising);
        assert_eq!(at(0.4).3, 2);
        assert!((at(0.75).1 - 0.5 * full).abs() < 0.01 * full);
        assert_eq!(at(1.1).2, ClutchPhase::Engaged);
        assert_eq!(at(1.1).1, full);
    }

    #[test]
    fn launch_law_and_engine_off() {
        let c = Clutch::new(ClutchParams::default()).unwrap();
        let full = c.params.capacity_n_m();
        let mut s = ClutchState {
            gear: 1,
            target_gear: 1,
            ..Default::default()
        };
        // Stopped at idle: open, the car does not creep and the engine is not loaded.
        let o = c.step(&mut s, 1, true, IDLE, 0.0, IDLE, 1e-3);
        assert_eq!(o.capacity_n_m, 0.0);
        assert_eq!(o.phase, ClutchPhase::Open);
        // Engine half the span above idle: (1/2)^2 of full, once the rate limit has let it rise.
        let w = IDLE + 0.5 * c.params.launch_speed_span_rad_s;
        let mut o = o;
        for _ in 0..1000 {
            o = c.step(&mut s, 1, true, w, 10.0, IDLE, 1e-3);
        }
        assert!((o.capacity_n_m - 0.25 * full).abs() < 1e-9);
        assert_eq!(o.phase, ClutchPhase::Launch);
        let o = c.step(&mut s, 1, false, w, 10.0, IDLE, 1e-3);
        assert_eq!(o.capacity_n_m, 0.0);
        assert_eq!(o.phase, ClutchPhase::Open);
    }
}
