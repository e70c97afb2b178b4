//! Five-speed manual gearbox and final drive of the paper's 1.0 L car (Table 1).
//!
//! The paper gives no driveline efficiency (its eqs. 3, 6, 7, 11, 12 carry `eta_td` but Table 1 has
//! no value); 0.95 is used here as a typical figure for a manual gearbox plus final drive. The loss
//! follows the power flow: with power going to the wheels `T_out = T_in N eta`, with the wheels
//! driving the input `T_out = T_in N / eta`, so the mesh always dissipates.

use serde::{Deserialize, Serialize};

/// Output torque of a lossy ratio `ratio` with efficiency `eta`, given input torque and speed.
/// Power flows input -> output when `torque_in * speed_in >= 0`; at rest the input is taken as
/// the driver (launch), which is the only case where no power flows at all.
pub fn transmit(torque_in_n_m: f64, speed_in_rad_s: f64, ratio: f64, eta: f64) -> f64 {
    if torque_in_n_m * speed_in_rad_s >= 0.0 {
        torque_in_n_m * ratio * eta
    } else {
        torque_in_n_m * ratio / eta
    }
}

/// Power lost in a `transmit` mesh, W (never negative).
pub fn mesh_loss_w(torque_in_n_m: f64, speed_in_rad_s: f64, ratio: f64, eta: f64) -> f64 {
    if ratio == 0.0 {
        return 0.0;
    }
    let t_out = transmit(torque_in_n_m, speed_in_rad_s, ratio, eta);
    (torque_in_n_m * speed_in_rad_s - t_out * speed_in_rad_s / ratio).max(0.0)
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GearboxParams {
    /// 1st..5th, paper Table 1.
    pub ratios: [f64; 5],
    /// Gearbox inertia per engaged gear, on the engine (input) side, Table 1 (x 1e-4 kg m2).
    pub gear_inertias_kg_m2: [f64; 5],
    pub differential_ratio: f64,
    /// On the differential's input side (spins at wheel speed x `differential_ratio`).
    pub differential_inertia_kg_m2: f64,
    /// All four wheels and tyres together, Table 1.
    pub wheels_inertia_kg_m2: f64,
    /// `eta_td`; not given by the paper, 0.95 assumed.
    pub efficiency: f64,
}

impl Default for GearboxParams {
    fn default() -> Self {
        Self {
            ratios: [4.27, 2.35, 1.48, 1.05, 0.80],
            gear_inertias_kg_m2: [17e-4, 22e-4, 29e-4, 39e-4, 54e-4],
            differential_ratio: 4.87,
            differential_inertia_kg_m2: 9.22e-4,
            wheels_inertia_kg_m2: 2.0,
            efficiency: 0.95,
        }
    }
}

impl GearboxParams {
    pub fn validate(&self) -> Result<(), String> {
        for (i, r) in self.ratios.iter().enumerate() {
            if !(r.is_finite() && *r > 0.0) {
                return Err(format!("gear {} ratio must be positive, got {r}", i + 1));
            }
        }
        for (i, j) in self.gear_inertias_kg_m2.iter().enumerate() {
            if !(j.is_finite() && *j >= 0.0) {
                return Err(format!(
                    "gear {} inertia must be non-negative, got {j}",
                    i + 1
                ));
            }
        }
        if !(self.differential_ratio.is_finite() && self.differential_ratio > 0.0) {
            return Err(format!(
                "differential_ratio must be positive, got {}",
                self.differential_ratio
            ));
        }
        for (n, v) in [
            (
                "differential_inertia_kg_m2",
                self.differential_inertia_kg_m2,
            ),
            ("wheels_inertia_kg_m2", self.wheels_inertia_kg_m2),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{n} must be non-negative, got {v}"));
            }
        }
        if !(self.efficiency > 0.0 && self.efficiency <= 1.0) {
            return Err(format!(
                "driveline efficiency must be in (0, 1], got {}",
                self.efficiency
            ));
        }
        Ok(())
    }

    /// Gearbox ratio N_t; 0 in neutral (gear 0) or for a gear that does not exist.
    pub fn ratio(&self, gear: usize) -> f64 {
        if (1..=5).contains(&gear) {
            self.ratios[gear - 1]
        } else {
            0.0
        }
    }

    /// N_t N_d from the gearbox input to the wheels; 0 in neutral.
    pub fn overall_ratio(&self, gear: usize) -> f64 {
        self.ratio(gear) * self.differential_ratio
    }

    /// I_t of the engaged gear; in neutral the input shaft's inertia is neglected (Table 1 has
    /// no value for it).
    pub fn gear_inertia_kg_m2(&self, gear: usize) -> f64 {
        if (1..=5).contains(&gear) {
            self.gear_inertias_kg_m2[gear - 1]
        } else {
            0.0
        }
    }

    /// Paper eq. 3: `(I_e + I_t)(N_t N_d)^2 + I_d N_d^2 + I_w`, inertia seen at the wheels with
    /// the clutch closed.
    pub fn reflected_inertia_kg_m2(&self, gear: usize, engine_inertia_kg_m2: f64) -> f64 {
        let n = self.overall_ratio(gear);
        (engine_inertia_kg_m2 + self.gear_inertia_kg_m2(gear)) * n * n
            + self.differential_inertia_kg_m2 * self.differential_ratio.powi(2)
            + self.wheels_inertia_kg_m2
    }

    /// Torque at the wheels for torque `torque_in_n_m` entering the gearbox at `speed_in_rad_s`.
    pub fn wheel_torque_n_m(&self, gear: usize, torque_in_n_m: f64, speed_in_rad_s: f64) -> f64 {
        transmit(
            torque_in_n_m,
            speed_in_rad_s,
            self.overall_ratio(gear),
            self.efficiency,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reflected_inertia_first_gear_by_hand() {
        let g = GearboxParams::default();
        // (0.1367 + 0.0017) * (4.27 * 4.87)^2 = 0.1384 * 432.428 = 59.848; diff 9.22e-4 * 23.717.
        let expect = 0.1384 * 432.4278 + 9.22e-4 * 23.7169 + 2.0;
        assert!((g.reflected_inertia_kg_m2(1, 0.1367) - expect).abs() < 1e-3);
        assert!((expect - 61.870).abs() < 1e-2);
        // Neutral: only differential and wheels remain.
        assert!((g.reflected_inertia_kg_m2(0, 0.1367) - (9.22e-4 * 23.7169 + 2.0)).abs() < 1e-6);
    }

    #[test]
    fn efficiency_follows_power_flow() {
        let g = GearboxParams::default();
        let n = 4.27 * 4.87;
        // Engine drives: 100 N m becomes 100 * 20.795 * 0.95 at the wheels.
        assert!((g.wheel_torque_n_m(1, 100.0, 200.0) - 100.0 * n * 0.95).abs() < 1e-9);
        // Overrun: the wheels must supply more than the ideal torque to motor the engine.
        assert!((g.wheel_torque_n_m(1, -30.0, 200.0) + 30.0 * n / 0.95).abs() < 1e-9);
        let l_drive = mesh_loss_w(100.0, 200.0, n, 0.95);
        let l_over = mesh_loss_w(-30.0, 200.0, n, 0.95);
        assert!((l_drive - 0.05 * 20000.0).abs() < 1e-6);
        assert!((l_over - 6000.0 * (1.0 / 0.95 - 1.0)).abs() < 1e-6);
        assert_eq!(g.wheel_torque_n_m(0, 100.0, 200.0), 0.0);
        assert_eq!(g.ratio(6), 0.0);
    }

    #[test]
    fn validation_rejects_nonsense() {
        let g = GearboxParams {
            efficiency: 1.2,
            ..Default::default()
        };
        assert!(g.validate().is_err());
        let g = GearboxParams {
            ratios: [4.27, 2.35, -1.0, 1.05, 0.8],
            ..Default::default()
        };
        assert!(g.validate().is_err());
        assert!(GearboxParams::default().validate().is_ok());
    }
}
