//! Engine start and stop transients (effect `engine_start_stop`).
//!
//! Without the effect a switched-on engine fires at any speed, even at rest (the map clamps below
//! its lowest speed), so it pulls itself up to idle: an ideal starter. With it:
//! - Cranking: below `firing_speed` the engine does not fire; the starter applies
//!   `starter_torque` to the crankshaft against the motoring friction, so cranking from rest
//!   takes about `I_e w_fire / (T_st - T_f)`. The clutch stays open until the engine has fired.
//! - Firing: from `firing_speed` on the engine burns fuel and the idle governor takes it to idle;
//!   the start enrichment (wall wetting, catalyst heating) injects `start_fuel` extra fuel mass,
//!   spread evenly over [`START_ENRICHMENT_S`], that produces no torque.
//! - Stall: a fired engine pulled below half the firing speed stops firing (and is cranked again
//!   while it is still switched on).
//! - Shut-down: switching off cuts fuel and the engine runs down under its motoring friction
//!   (the same in the nominal model; the run-down is friction-driven in both).
//!
//! The starter's shaft work is an energy source of its own in the plant's audit (the 12 V
//! system is not modelled).

use serde::{Deserialize, Serialize};

/// Duration over which the start enrichment fuel is injected after firing.
pub const START_ENRICHMENT_S: f64 = 1.0;

#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct StartStop {
    /// Starter torque at the crankshaft (a 0.8-1.2 kW starter through its pinion: 15-40 N m).
    pub starter_torque_n_m: f64,
    /// Speed from which the engine fires (150-400 rpm).
    pub firing_speed_rad_s: f64,
    /// Extra fuel injected per start.
    pub start_fuel_kg: f64,
}

#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct StartState {
    /// The engine fires (has been started and not stalled or switched off since).
    pub fired: bool,
    /// Start enrichment still to be injected, as time left.
    pub enrichment_left_s: f64,
}

/// What the start/stop logic does to the engine over one step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StartStep {
    /// The engine burns fuel (the engine model runs as switched on).
    pub firing: bool,
    /// Starter torque on the crankshaft.
    pub starter_torque_n_m: f64,
    /// Start enrichment fuel rate, on top of the map's.
    pub extra_fuel_kg_s: f64,
}

impl StartStop {
    pub fn validate(&self) -> Result<(), String> {
        for (n, v) in [
            ("starter_torque", self.starter_torque_n_m),
            ("firing_speed", self.firing_speed_rad_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{n} must be positive, got {v}"));
            }
        }
        if !(self.start_fuel_kg.is_finite() && self.start_fuel_kg >= 0.0) {
            return Err(format!(
                "start_fuel must be non-negative, got {}",
                self.start_fuel_kg
            ));
        }
        Ok(())
    }

    /// Update the latch for an engine at `speed_rad_s` whose switch is `engine_on`, and say
    /// what acts on it over the next `h_s`.
    pub fn step(
        &self,
        st: &mut StartState,
        engine_on: bool,
        speed_rad_s: f64,
        h_s: f64,
    ) -> StartStep {
        if !engine_on {
            *st = StartState::default();
            return StartStep::default();
        }
        if st.fired && speed_rad_s < 0.5 * self.firing_speed_rad_s {
            st.fired = false;
            st.enrichment_left_s = 0.0;
        }
        if !st.fired && speed_rad_s >= self.firing_speed_rad_s {
            st.fired = true;
            st.enrichment_left_s = START_ENRICHMENT_S;
        }
        let mut out = StartStep {
            firing: st.fired,
            ..Default::default()
        };
        if !st.fired {
            out.starter_torque_n_m = self.starter_torque_n_m;
        } else if st.enrichment_left_s > 0.0 {
            // The last step injects only the remainder, so every start gets exactly start_fuel.
            let dt = st.enrichment_left_s.min(h_s);
            out.extra_fuel_kg_s = self.start_fuel_kg / START_ENRICHMENT_S * dt / h_s;
            st.enrichment_left_s -= dt;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ss() -> StartStop {
        StartStop {
            starter_torque_n_m: 20.0,
            firing_speed_rad_s: 25.0,
            start_fuel_kg: 3e-4,
        }
    }

    #[test]
    fn cranks_fires_enriches_and_stops() {
        let s = ss();
        let mut st = StartState::default();
        // Cranking from rest: starter torque, no firing, no fuel.
        let o = s.step(&mut st, true, 0.0, 1e-3);
        assert!(!o.firing && o.starter_torque_n_m == 20.0 && o.extra_fuel_kg_s == 0.0);
        // At the firing speed: fires, starter off, enrichment on for exactly start_fuel.
        let mut fuel = 0.0;
        let h = 1e-3;
        let o = s.step(&mut st, true, 25.0, h);
        assert!(o.firing && o.starter_torque_n_m == 0.0);
        fuel += o.extra_fuel_kg_s * h;
        for _ in 0..2000 {
            fuel += s.step(&mut st, true, 80.0, h).extra_fuel_kg_s * h;
        }
        assert!((fuel - 3e-4).abs() < 1e-12, "{fuel}");
        // Pulled down below half the firing speed: stalls and is cranked again.
        let o = s.step(&mut st, true, 12.0, h);
        assert!(!o.firing && o.starter_torque_n_m == 20.0);
        // Switched off: nothing acts, the latch resets.
        let o = s.step(&mut st, false, 12.0, h);
        assert_eq!(o, StartStep::default());
        assert!(!st.fired);
    }

    #[test]
    fn validation() {
        assert!(ss().validate().is_ok());
        let bad = StartStop {
            firing_speed_rad_s: 0.0,
            ..ss()
        };
        assert!(bad.validate().is_err());
    }
}
