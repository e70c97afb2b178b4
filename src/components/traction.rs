//! Tyre-road traction limits with longitudinal weight transfer (paper eqs. 14-18).
//!
//! Per-axle loads (the paper's eqs. 16-17 are per wheel; the errata fix `2La` to `2Lg`), with the
//! grade and the inertial force both acting at the CG height h:
//! `W_f = m g (c cos(theta) - h sin(theta)) / L - m h a / L`,
//! `W_r = m g (b cos(theta) + h sin(theta)) / L + m h a / L`,
//! c = rear axle to CG (front static share c/L), b = front axle to CG. Aerodynamic lift and the
//! pitch moment of the drag are neglected. Limits: `|F_x| <= mu W` per axle (eqs. 14-15).
//!
//! Eq. 18 picks, per axle, the demanded force or the limit, and the paper iterates with the
//! acceleration until it converges. Every ingredient is linear in the acceleration `a` (the
//! demand at a rolling axle is `F0 - k a`, k being its rotating inertia over r^2; a limited force
//! is `+-mu W(a)`), so each case of eq. 18 is one linear equation: solve all of them and keep the
//! one whose assumptions hold. No iteration, no convergence tolerance.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TractionParams {
    pub wheelbase_m: f64,
    /// b: front axle to CG.
    pub cg_to_front_axle_m: f64,
    /// c: rear axle to CG.
    pub cg_to_rear_axle_m: f64,
    pub cg_height_m: f64,
    /// Tyre peak friction coefficient (Table 1).
    pub friction_coefficient: f64,
}

impl Default for TractionParams {
    fn default() -> Self {
        Self {
            wheelbase_m: 2.44,
            cg_to_front_axle_m: 0.98,
            cg_to_rear_axle_m: 1.46,
            cg_height_m: 0.5,
            friction_coefficient: 0.9,
        }
    }
}

/// How an axle meets the road this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AxleMode {
    /// Wheels roll at v/r; the driveline demands `force_n - inertia_kg * a`.
    Rolling { force_n: f64, inertia_kg: f64 },
    /// Wheels already slip; the tyre transmits `sign * mu * W(a)`.
    Sliding { sign: f64 },
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TractionSolution {
    pub accel_m_s2: f64,
    pub front_force_n: f64,
    pub rear_force_n: f64,
    pub front_normal_n: f64,
    pub rear_normal_n: f64,
    pub front_limit_n: f64,
    pub rear_limit_n: f64,
    /// The axle's force is at the friction limit (wheel spin or lock).
    pub front_limited: bool,
    pub rear_limited: bool,
    /// Sign of the limited force (+1 drive, -1 brake; 0 when not limited).
    pub front_sign: f64,
    pub rear_sign: f64,
}

impl TractionParams {
    pub fn validate(&self) -> Result<(), String> {
        for (n, v) in [
            ("traction wheelbase_m", self.wheelbase_m),
            ("traction cg_to_front_axle_m", self.cg_to_front_axle_m),
            ("traction cg_to_rear_axle_m", self.cg_to_rear_axle_m),
            ("traction cg_height_m", self.cg_height_m),
            ("traction friction_coefficient", self.friction_coefficient),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{n} must be positive, got {v}"));
            }
        }
        let sum = self.cg_to_front_axle_m + self.cg_to_rear_axle_m;
        if (sum - self.wheelbase_m).abs() > 1e-3 * self.wheelbase_m {
            return Err(format!(
                "traction: b + c = {sum} m must equal the wheelbase {} m",
                self.wheelbase_m
            ));
        }
        if self.friction_coefficient > 2.0 {
            return Err("traction friction_coefficient above 2 is not a tyre".into());
        }
        Ok(())
    }

    /// (front, rear) axle normal loads at acceleration `a`; may go negative (wheel lift) and are
    /// clamped only where used as a limit.
    pub fn axle_loads_n(&self, mass_kg: f64, g: f64, grade_rad: f64, accel: f64) -> (f64, f64) {
        Self::axle_loads_with(self.load_coefficients(mass_kg, g, grade_rad), accel)
    }

    /// [`Self::axle_loads_n`] from [`Self::load_coefficients`].
    #[inline]
    pub fn axle_loads_with((wf0, wr0, q): (f64, f64, f64), accel: f64) -> (f64, f64) {
        (wf0 - q * accel, wr0 + q * accel)
    }

    /// `(W_f0, W_r0, q)`: the static axle loads and the load transfer per m/s2, for
    /// [`Self::solve_with_loads`] and [`Self::axle_loads_with`] (a caller asking both for one
    /// body state computes them once).
    pub fn load_coefficients(&self, mass_kg: f64, g: f64, grade_rad: f64) -> (f64, f64, f64) {
        self.load_coefficients_at(mass_kg, g, super::body::grade_sin_cos(grade_rad))
    }

    /// [`Self::load_coefficients`] from the grade's `(sin, cos)`.
    #[inline]
    pub fn load_coefficients_at(
        &self,
        mass_kg: f64,
        g: f64,
        (s, c): (f64, f64),
    ) -> (f64, f64, f64) {
        let l = self.wheelbase_m;
        let wf0 = mass_kg * g * (self.cg_to_rear_axle_m * c - self.cg_height_m * s) / l;
        let wr0 = mass_kg * g * (self.cg_to_front_axle_m * c + self.cg_height_m * s) / l;
        (wf0, wr0, mass_kg * self.cg_height_m / l)
    }

    /// Solve `m a = F_f(a) + F_r(a) - resistance` with eq. 18's case logic in closed form.
    /// `resistance_n` is every other external force on the body, positive backwards.
    pub fn solve(
        &self,
        mass_kg: f64,
        g: f64,
        grade_rad: f64,
        resistance_n: f64,
        front: AxleMode,
        rear: AxleMode,
    ) -> TractionSolution {
        let loads = self.load_coefficients(mass_kg, g, grade_rad);
        self.solve_with_loads(mass_kg, loads, resistance_n, front, rear)
    }

    /// [`Self::solve`] with the body's [`Self::load_coefficients`] given.
    ///
    /// Inlined: nearly every step has both axles rolling within their limits, the first case
    /// of [`Self::solve_cases`], which takes a few lines here with the same arithmetic; the
    /// case logic for everything else stays out of line (its entry cost more than this case).
    #[inline]
    pub fn solve_with_loads(
        &self,
        mass_kg: f64,
        loads: (f64, f64, f64),
        resistance_n: f64,
        front: AxleMode,
        rear: AxleMode,
    ) -> TractionSolution {
        if let (
            AxleMode::Rolling {
                force_n: ff,
                inertia_kg: jf,
            },
            AxleMode::Rolling {
                force_n: fr,
                inertia_kg: jr,
            },
        ) = (front, rear)
        {
            let (wf0, wr0, q) = loads;
            let mu = self.friction_coefficient;
            let (bf, br) = (-jf, -jr);
            let den = mass_kg - bf - br;
            // The general solver's test, NaN included.
            let degenerate = den <= 1e-9 * mass_kg.max(1.0);
            if !degenerate {
                let a = (ff + fr - resistance_n) / den;
                let (wf, wr) = (wf0 - q * a, wr0 + q * a);
                let within = |demand: f64, w: f64| {
                    let lim = mu * w.max(0.0);
                    demand.abs() <= lim * (1.0 + 1e-12) + 1e-9
                };
                if within(ff - jf * a, wf) && within(fr - jr * a, wr) {
                    return solution(mu, loads, a, 0.0, 0.0, ff + bf * a, fr + br * a);
                }
            }
        }
        self.solve_cases(mass_kg, loads, resistance_n, front, rear)
    }

    /// Eq. 18's nine cases (each axle rolling, or limited either way) in turn, and the
    /// fixed point for a wheel that lifts off.
    #[inline(never)]
    fn solve_cases(
        &self,
        mass_kg: f64,
        (wf0, wr0, q): (f64, f64, f64),
        resistance_n: f64,
        front: AxleMode,
        rear: AxleMode,
    ) -> TractionSolution {
        let mu = self.friction_coefficient;
        // Axle force as alpha + beta a for each case: 0 = rolling, +-1 = limited with that sign.
        let coeffs = |mode: AxleMode, case: f64, w0: f64, dw: f64| -> Option<(f64, f64)> {
            match mode {
                AxleMode::Rolling {
                    force_n,
                    inertia_kg,
                } => {
                    if case == 0.0 {
                        Some((force_n, -inertia_kg))
                    } else {
                        Some((case * mu * w0, case * mu * dw))
                    }
                }
                AxleMode::Sliding { sign } => {
                    if case == sign.signum() {
                        Some((case * mu * w0, case * mu * dw))
                    } else {
                        None
                    }
                }
            }
        };
        let consistent = |mode: AxleMode, case: f64, a: f64, w: f64| -> bool {
            let lim = mu * w.max(0.0);
            match mode {
                AxleMode::Rolling {
                    force_n,
                    inertia_kg,
                } => {
                    let demand = force_n - inertia_kg * a;
                    if case == 0.0 {
                        demand.abs() <= lim * (1.0 + 1e-12) + 1e-9
                    } else {
                        case * demand > lim && w >= 0.0
                    }
                }
                AxleMode::Sliding { .. } => w >= 0.0,
            }
        };
        let build = |a: f64, cf: f64, cr: f64, ff: f64, fr: f64| {
            solution(mu, (wf0, wr0, q), a, cf, cr, ff, fr)
        };
        const CASES: [f64; 3] = [0.0, 1.0, -1.0];
        for &cf in &CASES {
            for &cr in &CASES {
                let (Some((af, bf)), Some((ar, br))) =
                    (coeffs(front, cf, wf0, -q), coeffs(rear, cr, wr0, q))
                else {
                    continue;
                };
                let den = mass_kg - bf - br;
                if den <= 1e-9 * mass_kg.max(1.0) {
                    continue;
                }
                let a = (af + ar - resistance_n) / den;
                let (wf, wr) = (wf0 - q * a, wr0 + q * a);
                if consistent(front, cf, a, wf) && consistent(rear, cr, a, wr) {
                    return build(a, cf, cr, af + bf * a, ar + br * a);
                }
            }
        }
        // No case fits (a wheel lifts off the ground): fixed-point on the clamped limits.
        let mut a = 0.0;
        let mut sol = TractionSolution::default();
        for _ in 0..100 {
            let (wf, wr) = (wf0 - q * a, wr0 + q * a);
            let axle = |mode: AxleMode, w: f64| -> (f64, f64) {
                let lim = mu * w.max(0.0);
                match mode {
                    AxleMode::Rolling {
                        force_n,
                        inertia_kg,
                    } => {
                        let d = force_n - inertia_kg * a;
                        if d.abs() <= lim {
                            (d, 0.0)
                        } else {
                            (d.signum() * lim, d.signum())
                        }
                    }
                    AxleMode::Sliding { sign } => (sign.signum() * lim, sign.signum()),
                }
            };
            let ((ff, cf), (fr, cr)) = (axle(front, wf), axle(rear, wr));
            let a_new = (ff + fr - resistance_n) / mass_kg;
            sol = build(a_new, cf, cr, ff, fr);
            if (a_new - a).abs() < 1e-12 {
                break;
            }
            a = 0.5 * (a + a_new);
        }
        sol
    }
}

/// The solution at acceleration `a` with the axle cases `cf`, `cr` (0 = rolling, else the
/// sign of the limited force) and axle forces `ff`, `fr`.
#[inline]
fn solution(
    mu: f64,
    (wf0, wr0, q): (f64, f64, f64),
    a: f64,
    cf: f64,
    cr: f64,
    ff: f64,
    fr: f64,
) -> TractionSolution {
    let (wf, wr) = (wf0 - q * a, wr0 + q * a);
    TractionSolution {
        accel_m_s2: a,
        front_force_n: ff,
        rear_force_n: fr,
        front_normal_n: wf,
        rear_normal_n: wr,
        front_limit_n: mu * wf.max(0.0),
        rear_limit_n: mu * wr.max(0.0),
        front_limited: cf != 0.0,
        rear_limited: cr != 0.0,
        front_sign: cf,
        rear_sign: cr,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.81;
    const M: f64 = 980.0;

    fn rolling(f: f64) -> AxleMode {
        AxleMode::Rolling {
            force_n: f,
            inertia_kg: 0.0,
        }
    }

    #[test]
    fn static_loads_split_c_over_l() {
        let t = TractionParams::default();
        let (wf, wr) = t.axle_loads_n(M, G, 0.0, 0.0);
        assert!((wf - M * G * 1.46 / 2.44).abs() < 1e-9);
        assert!((wr - M * G * 0.98 / 2.44).abs() < 1e-9);
        // 2 m/s^2 moves m h a / L = 980 * 0.5 * 2 / 2.44 = 401.6 N rearwards.
        let (wf2, wr2) = t.axle_loads_n(M, G, 0.0, 2.0);
        assert!((wf - wf2 - 401.639).abs() < 1e-3 && (wr2 - wr - 401.639).abs() < 1e-3);
    }

    #[test]
    fn front_drive_launch_mu_09() {
        let t = TractionParams::default();
        let s = t.solve(M, G, 0.0, 0.0, rolling(20_000.0), rolling(0.0));
        // m a = mu (m g c/L - m h a/L): a = mu g (c/L) / (1 + mu h/L) = 5.2830 / 1.18443.
        let a = 0.9 * G * (1.46 / 2.44) / (1.0 + 0.9 * 0.5 / 2.44);
        assert!((s.accel_m_s2 - a).abs() < 1e-9);
        assert!((a - 4.4604).abs() < 1e-3);
        assert!(s.front_limited && !s.rear_limited);
        assert!((s.front_force_n - s.front_limit_n).abs() < 1e-6);
    }

    #[test]
    fn front_drive_launch_mu_03() {
        let t = TractionParams {
            friction_coefficient: 0.3,
            ..Default::default()
        };
        // A 1st-gear full-throttle launch: 75 N m * 20.79 * 0.95 / 0.2876 = 5151 N at the tyres.
        let s = t.solve(M, G, 0.0, 0.0, rolling(5151.0), rolling(0.0));
        let a = 0.3 * G * (1.46 / 2.44) / (1.0 + 0.3 * 0.5 / 2.44);
        assert!((s.accel_m_s2 - a).abs() < 1e-9);
        assert!((a - 1.6590).abs() < 1e-3);
        assert!(s.front_limited);
        // The same demand on mu = 0.9 is below the limit: a = F / m.
        let t9 = TractionParams::default();
        let s9 = t9.solve(M, G, 0.0, 0.0, rolling(3000.0), rolling(0.0));
        assert!(!s9.front_limited && (s9.accel_m_s2 - 3000.0 / M).abs() < 1e-12);
    }

    #[test]
    fn rear_gains_and_awd_reaches_mu_g() {
        let t = TractionParams::default();
        let s = t.solve(M, G, 0.0, 0.0, rolling(0.0), rolling(20_000.0));
        // Rear limit grows with a: a = mu g (b/L) / (1 - mu h/L).
        let a = 0.9 * G * (0.98 / 2.44) / (1.0 - 0.9 * 0.5 / 2.44);
        assert!((s.accel_m_s2 - a).abs() < 1e-9 && s.rear_limited && !s.front_limited);
        let s = t.solve(M, G, 0.0, 0.0, rolling(20_000.0), rolling(20_000.0));
        assert!((s.accel_m_s2 - 0.9 * G).abs() < 1e-9);
        assert!(s.front_limited && s.rear_limited);
    }

    #[test]
    fn inertia_and_resistance_enter_linearly() {
        let t = TractionParams::default();
        let front = AxleMode::Rolling {
            force_n: 2000.0,
            inertia_kg: 60.0,
        };
        let s = t.solve(M, G, 0.0, 300.0, front, rolling(0.0));
        assert!((s.accel_m_s2 - (2000.0 - 300.0) / (M + 60.0)).abs() < 1e-12);
        // A sliding axle transmits mu W(a) whatever its driveline does.
        let s = t.solve(
            M,
            G,
            0.0,
            0.0,
            AxleMode::Sliding { sign: 1.0 },
            rolling(0.0),
        );
        let a = 0.9 * G * (1.46 / 2.44) / (1.0 + 0.9 * 0.5 / 2.44);
        assert!((s.accel_m_s2 - a).abs() < 1e-9);
    }
}
