//! Friction brakes, plus the stick-slip rule shared by every friction element in the plant.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BrakeParams {
    /// Share of the total wheel brake torque applied at the front axle; 0.7 is a typical fixed
    /// proportioning for a front-heavy small car (the paper does not model friction brakes).
    pub front_share: f64,
}

impl Default for BrakeParams {
    fn default() -> Self {
        Self { front_share: 0.7 }
    }
}

impl BrakeParams {
    pub fn validate(&self) -> Result<(), String> {
        if !(0.0..=1.0).contains(&self.front_share) {
            return Err(format!(
                "brake front_share must be in 0..=1, got {}",
                self.front_share
            ));
        }
        Ok(())
    }

    /// (front, rear) brake capacities in N m for a total request; negative requests mean none.
    pub fn split(&self, total_request_n_m: f64) -> (f64, f64) {
        let t = if total_request_n_m.is_nan() {
            0.0
        } else {
            total_request_n_m.max(0.0)
        };
        (t * self.front_share, t * (1.0 - self.front_share))
    }
}

/// Torque a friction element of `capacity_n_m` applies to a body of inertia `inertia_kg_m2`
/// spinning at `speed_rad_s` while everything else applies `other_torque_n_m`, over `dt_s`.
///
/// Sliding, it opposes the motion with its full capacity, except that it never drives the body
/// through zero speed within the step: it then applies just what stops the body. At rest it holds
/// the body against the other torques as far as its capacity allows (static friction).
pub fn friction_torque(
    capacity_n_m: f64,
    speed_rad_s: f64,
    other_torque_n_m: f64,
    inertia_kg_m2: f64,
    dt_s: f64,
) -> f64 {
    let cap = capacity_n_m.max(0.0);
    if cap == 0.0 || inertia_kg_m2 <= 0.0 || dt_s <= 0.0 {
        return 0.0;
    }
    let stopping = -inertia_kg_m2 * speed_rad_s / dt_s - other_torque_n_m;
    if speed_rad_s == 0.0 {
        return stopping.clamp(-cap, cap);
    }
    let sliding = -cap * speed_rad_s.signum();
    let next = speed_rad_s + (other_torque_n_m + sliding) / inertia_kg_m2 * dt_s;
    if next * speed_rad_s <= 0.0 {
        stopping.clamp(-cap, cap)
    } else {
        sliding
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_front_rear() {
        let b = BrakeParams::default();
        let (f, r) = b.split(1000.0);
        assert!((f - 700.0).abs() < 1e-9 && (r - 300.0).abs() < 1e-9);
        assert_eq!(b.split(-5.0), (0.0, 0.0));
    }

    #[test]
    fn opposes_motion_and_stops_at_zero() {
        // J = 10, w = 5: full 100 N m would give w' = 5 - 10 * 0.01 = 4.9, still positive.
        assert_eq!(friction_torque(100.0, 5.0, 0.0, 10.0, 0.01), -100.0);
        assert_eq!(friction_torque(100.0, -5.0, 0.0, 10.0, 0.01), 100.0);
        // w = 0.05: full torque would reverse it; stopping needs -10 * 0.05 / 0.01 = -50 N m.
        let t = friction_torque(100.0, 0.05, 0.0, 10.0, 0.01);
        assert!((t + 50.0).abs() < 1e-9);
        let w_next = 0.05 + t / 10.0 * 0.01;
        assert!(w_next.abs() < 1e-12);
    }

    #[test]
    fn holds_at_rest_within_capacity() {
        assert_eq!(friction_torque(100.0, 0.0, 60.0, 10.0, 0.01), -60.0);
        // Beyond capacity the body breaks away with net 150 - 100 = 50 N m.
        assert_eq!(friction_torque(100.0, 0.0, 150.0, 10.0, 0.01), -100.0);
        assert_eq!(friction_torque(0.0, 3.0, 150.0, 10.0, 0.01), 0.0);
    }
}
