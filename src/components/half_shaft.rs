//! Half-shaft compliance (effect `driveline_compliance`): the driveline (differential, gearbox and,
//! with the clutch locked, the engine; inertia `J_d` referred to the wheels, speed `w_d`) drives
//! the wheels (speed `w_w`) through a torsional spring `k` and damper `c`,
//! `T_s = k theta + c (w_d - w_w)`, `d theta / dt = w_d - w_w`, `J_d dw_d/dt = T_in - T_s`.
//! The torsional mode is the driveline shuffle behind tip-in jerk: with the vehicle's much larger
//! inertia on the other side its frequency is close to `sqrt(k / J_d)` (about 2.5 Hz in first
//! gear, 13 Hz in fifth, with the default 15 kN m/rad).
//!
//! Integration: implicit midpoint over the internal step `h` (A-stable, so the light driveline of
//! an open clutch, `sqrt(k / J_d)` of several thousand rad/s, stays stable at 1 ms). With the
//! step's mean shaft torque `T_s`, `w_d1 = w_d0 + h (T_in - T_s) / J_d` and
//! `theta_1 = theta_0 + h (w_d,avg - w_w,avg)`, the mean torque is linear in the wheel's angular
//! acceleration `alpha_w` over the step: `T_s = s0 - s1 alpha_w`, so the plant can solve the
//! wheel side in closed form together with its other loads. The discrete energy balance is exact:
//! `T_in w_d,avg h = dE_kin,d + dE_spring + c u^2 h + T_s w_w,avg h`, `u = w_d,avg - w_w,avg`.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct HalfShaft {
    /// Both half-shafts of the axle together, at the wheels.
    pub stiffness_n_m_per_rad: f64,
    pub damping_n_m_s_per_rad: f64,
}

/// Mean shaft torque over a step as `s0 - s1 alpha_w`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShaftTorque {
    pub s0_n_m: f64,
    /// N m per rad/s2 of wheel acceleration.
    pub s1_kg_m2: f64,
}

impl ShaftTorque {
    pub fn at(&self, wheel_accel_rad_s2: f64) -> f64 {
        self.s0_n_m - self.s1_kg_m2 * wheel_accel_rad_s2
    }
}

impl HalfShaft {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.stiffness_n_m_per_rad.is_finite() && self.stiffness_n_m_per_rad > 0.0) {
            return Err(format!(
                "driveline_stiffness must be positive, got {}",
                self.stiffness_n_m_per_rad
            ));
        }
        if !(self.damping_n_m_s_per_rad.is_finite() && self.damping_n_m_s_per_rad >= 0.0) {
            return Err(format!(
                "driveline_damping must be non-negative, got {}",
                self.damping_n_m_s_per_rad
            ));
        }
        Ok(())
    }

    /// Mean shaft torque over the step for twist `theta0`, driveline speed `wd0` and inertia
    /// `jd` under input torque `t_in`, wheel speed `ww0` at the start of the step.
    pub fn torque(
        &self,
        theta0_rad: f64,
        wd0_rad_s: f64,
        jd_kg_m2: f64,
        t_in_n_m: f64,
        ww0_rad_s: f64,
        h_s: f64,
    ) -> ShaftTorque {
        let k = self.stiffness_n_m_per_rad;
        let beta = 0.5 * k * h_s + self.damping_n_m_s_per_rad;
        let gamma = 0.5 * h_s / jd_kg_m2;
        let den = 1.0 + beta * gamma;
        ShaftTorque {
            s0_n_m: (k * theta0_rad + beta * (wd0_rad_s + gamma * t_in_n_m - ww0_rad_s)) / den,
            s1_kg_m2: beta * 0.5 * h_s / den,
        }
    }

    /// Advance driveline speed and twist over the step with the mean shaft torque `t_s` and the
    /// wheel's start and end speeds; returns the damper's dissipated energy.
    // The driveline and wheel speeds are independent states; bundling them would only rename them.
    #[allow(clippy::too_many_arguments)]
    pub fn advance(
        &self,
        theta_rad: &mut f64,
        wd_rad_s: &mut f64,
        jd_kg_m2: f64,
        t_in_n_m: f64,
        t_s_n_m: f64,
        ww0_rad_s: f64,
        ww1_rad_s: f64,
        h_s: f64,
    ) -> f64 {
        let wd0 = *wd_rad_s;
        let wd1 = wd0 + h_s * (t_in_n_m - t_s_n_m) / jd_kg_m2;
        let u = 0.5 * (wd0 + wd1) - 0.5 * (ww0_rad_s + ww1_rad_s);
        *theta_rad += h_s * u;
        *wd_rad_s = wd1;
        self.damping_n_m_s_per_rad * u * u * h_s
    }

    pub fn spring_energy_j(&self, theta_rad: f64) -> f64 {
        0.5 * self.stiffness_n_m_per_rad * theta_rad * theta_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Driveline on a shaft whose wheel end is held (w_w = 0): a free torsional oscillator.
    fn ring(k: f64, c: f64, jd: f64, secs: f64, h: f64) -> Vec<f64> {
        let s = HalfShaft {
            stiffness_n_m_per_rad: k,
            damping_n_m_s_per_rad: c,
        };
        let (mut th, mut wd) = (0.0, 0.0);
        let t_in = 100.0;
        let mut out = Vec::new();
        for _ in 0..(secs / h).round() as usize {
            let ts = s.torque(th, wd, jd, t_in, 0.0, h).at(0.0);
            s.advance(&mut th, &mut wd, jd, t_in, ts, 0.0, 0.0, h);
            out.push(th);
        }
        out
    }

    #[test]
    fn undamped_step_oscillates_at_sqrt_k_over_j() {
        // k = 15000 N m/rad, J = 60 kg m2 (first gear): w = 15.81 rad/s, period 0.3974 s; a
        // 100 N m step swings the twist between 0 and 2 T / k about T / k.
        let (k, jd, h) = (15_000.0, 60.0, 1e-3);
        let th = ring(k, 0.0, jd, 2.0, h);
        let period = 2.0 * std::f64::consts::PI / (k / jd).sqrt();
        // Upward crossings of the mean T/k.
        let mean = 100.0 / k;
        let ups: Vec<f64> = (1..th.len())
            .filter(|&i| th[i - 1] < mean && th[i] >= mean)
            .map(|i| i as f64 * h)
            .collect();
        assert!(ups.len() >= 4);
        let measured = (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64;
        assert!(
            (measured / period - 1.0).abs() < 5e-3,
            "{measured} vs {period}"
        );
        let peak = th.iter().cloned().fold(0.0, f64::max);
        assert!((peak - 2.0 * mean).abs() < 0.01 * mean, "{peak}");
    }

    #[test]
    fn damping_decays_at_c_over_2j() {
        // Envelope decays as exp(-c t / (2 J)): c = 120, J = 60: 1 / s; after 2 s e^-2.
        let (k, c, jd, h) = (15_000.0, 120.0, 60.0, 1e-3);
        let th = ring(k, c, jd, 3.0, h);
        let mean = 100.0 / k;
        let amp = |t0: f64, t1: f64| {
            th[(t0 / h) as usize..(t1 / h) as usize]
                .iter()
                .map(|x| (x - mean).abs())
                .fold(0.0, f64::max)
        };
        let ratio = amp(2.0, 2.4) / amp(0.0, 0.4);
        let expect = (-2.0f64).exp();
        assert!((ratio / expect - 1.0).abs() < 0.05, "{ratio} vs {expect}");
    }

    #[test]
    fn stiff_light_driveline_stays_bounded_at_1_ms() {
        // Open clutch in neutral: J = 0.022 kg m2, k = 1e5: sqrt(k/J) = 2132 rad/s, h w = 2.1 --
        // beyond any explicit scheme's limit; the implicit midpoint stays bounded and the damper
        // settles the twist at T / k.
        let th = ring(1e5, 50.0, 0.022, 1.0, 1e-3);
        assert!(th
            .iter()
            .all(|x| x.is_finite() && x.abs() < 3.0 * 100.0 / 1e5));
        assert!((th[th.len() - 1] - 100.0 / 1e5).abs() < 1e-6);
    }

    #[test]
    fn energy_balance_is_exact() {
        let s = HalfShaft {
            stiffness_n_m_per_rad: 20_000.0,
            damping_n_m_s_per_rad: 80.0,
        };
        let (jd, h) = (5.0, 1e-3);
        let (mut th, mut wd) = (0.0, 10.0);
        let (mut work_in, mut dissipated, mut to_wheel) = (0.0, 0.0, 0.0);
        let e0 = 0.5 * jd * wd * wd;
        let mut ww = 10.0;
        for k in 0..3000 {
            let t_in = if k < 1000 { 150.0 } else { -40.0 };
            let alpha = 2.0; // wheel accelerating at a prescribed rate
            let ts = s.torque(th, wd, jd, t_in, ww, h).at(alpha);
            let wd0 = wd;
            let ww1 = ww + alpha * h;
            dissipated += s.advance(&mut th, &mut wd, jd, t_in, ts, ww, ww1, h);
            work_in += t_in * 0.5 * (wd0 + wd) * h;
            to_wheel += ts * 0.5 * (ww + ww1) * h;
            ww = ww1;
        }
        let stored = 0.5 * jd * wd * wd - e0 + s.spring_energy_j(th);
        let residual = work_in - stored - dissipated - to_wheel;
        assert!(residual.abs() < 1e-7 * work_in.abs(), "{residual}");
        assert!(dissipated > 0.0);
    }
}
