//! Engine torque lag (effect `engine_lag`): the intake manifold fills and empties through the
//! throttle, so the cylinder charge, and with it the combustion torque, follows the map through a
//! first-order lag `tau dT_c/dt = T_map - T_c`. Only the combustion part lags: the motoring
//! friction `T_ct(w)` is mechanical and acts at once, and a fuel cut or a switch-off ends the
//! combustion at once (no fuel, no torque). Fuel follows the lagged torque (stoichiometric
//! mixture: the injected fuel follows the air that actually arrives).
//!
//! The lag is stepped with the exact discretisation for an input held over the step,
//! `T_c += (1 - exp(-h / tau)) (T_map - T_c)`, so the step response does not depend on the
//! internal step.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct EngineLag {
    /// Manifold filling time constant; 0.1-0.3 s for a port-injected SI engine.
    pub time_constant_s: f64,
}

impl EngineLag {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.time_constant_s.is_finite() && self.time_constant_s > 0.0) {
            return Err(format!(
                "engine_lag_time_constant must be positive, got {}",
                self.time_constant_s
            ));
        }
        Ok(())
    }

    /// Advance the lagged combustion torque `lagged` over `h_s` towards `target_n_m`.
    pub fn step(&self, lagged_n_m: &mut f64, target_n_m: f64, h_s: f64) -> f64 {
        let k = -(-h_s / self.time_constant_s).exp_m1();
        *lagged_n_m += k * (target_n_m - *lagged_n_m);
        *lagged_n_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_response_reaches_63_percent_at_tau() {
        let lag = EngineLag {
            time_constant_s: 0.2,
        };
        let mut x = 0.0;
        let h = 1e-3;
        let mut at_tau = 0.0;
        for k in 1..=1000 {
            lag.step(&mut x, 50.0, h);
            if k == 200 {
                at_tau = x;
            }
        }
        // 50 (1 - e^-1) = 31.606 N m at t = tau, exact for the held-input discretisation.
        assert!(
            (at_tau - 50.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-9,
            "{at_tau}"
        );
        // 5 tau: within 0.7 % of the target.
        assert!((x - 50.0 * (1.0 - (-5.0f64).exp())).abs() < 1e-9);
        // Independent of the step: one 0.2 s step lands on the same value.
        let mut y = 0.0;
        lag.step(&mut y, 50.0, 0.2);
        assert!((y - at_tau).abs() < 1e-9);
    }

    #[test]
    fn rejects_a_non_positive_time_constant() {
        assert!(EngineLag {
            time_constant_s: 0.0
        }
        .validate()
        .is_err());
        assert!(EngineLag {
            time_constant_s: 0.15
        }
        .validate()
        .is_ok());
    }
}
