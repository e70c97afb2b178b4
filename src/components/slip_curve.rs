//! Longitudinal tyre slip on the rising branch of a slip curve (effect `tyre_slip` of both
//! hybrid plants): the quasi-static slip at which a rolling tyre transmits its force, and the
//! wheel speed it makes the driven machines turn at.

use serde::{Deserialize, Serialize};

/// Effect tyre_slip: the slip curve `F = mu W sin(C atan(B s))` (the friction coefficient is
/// the traction model's, so the curve peaks at the friction limit) with the slip
/// `s = (w r - v) / max(|v|, |w r|)`.
///
/// Quasi-static: a rolling axle turns at the slip that transmits its tyre force of the previous
/// internal step, `w r = v / (1 - s)` under drive and `v (1 + s)` under braking, with the slip
/// held over the step (the inertia of the slip's own change is neglected; the kinetic energy
/// it moves when the slip changes is booked with the slip loss, so the ledger still closes). A
/// wheel-speed degree of freedom like the lone body's would need an implicit integrator: the
/// slip settles in about `J v / (r^2 mu W B C)`, well under a millisecond for the rear wheels.
/// At standstill the quasi-static slip speed goes to zero with the speed (the curve's floor of
/// 1 m/s below which a real tyre creeps is not modelled). Beyond the peak the ParallelHev's axle
/// slides at the friction limit, as without the effect; the bus's driven axle, rigidly geared
/// to its machines, stays at the peak slip and flags `traction_limited`.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct SlipCurve {
    pub stiffness_b: f64,
    pub shape_c: f64,
}

/// The largest slip a rolling axle is given (the peak of a flat curve can lie far out; the
/// wheel speed `v / (1 - s)` must stay finite).
pub const MAX_ROLLING_SLIP: f64 = 0.5;

impl SlipCurve {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.stiffness_b.is_finite() && self.stiffness_b > 0.0) {
            return Err(format!(
                "tyre_slip_stiffness must be positive, got {}",
                self.stiffness_b
            ));
        }
        // C <= 1 never reaches the peak: every force below mu W would need an unbounded slip.
        if !(self.shape_c > 1.0 && self.shape_c <= 2.0) {
            return Err(format!(
                "tyre_slip_shape must be in (1, 2], got {}",
                self.shape_c
            ));
        }
        Ok(())
    }

    /// Slip at the curve's peak `mu W`.
    pub fn peak_slip(&self) -> f64 {
        ((std::f64::consts::FRAC_PI_2 / self.shape_c).tan() / self.stiffness_b)
            .min(MAX_ROLLING_SLIP)
    }

    /// The slip (sign of the force) at which the curve transmits `force_n` on normal load
    /// `normal_n` with friction `mu`; the peak slip at or beyond the peak force.
    pub fn steady_slip(&self, force_n: f64, normal_n: f64, mu: f64) -> f64 {
        let limit = mu * normal_n;
        // (NaN compares false: an unusable load gives no slip.)
        if limit.is_nan() || limit <= 0.0 || force_n == 0.0 {
            return 0.0;
        }
        let ratio = force_n / limit;
        let peak = self.peak_slip();
        if ratio.abs() >= 1.0 {
            return peak.copysign(force_n);
        }
        ((ratio.asin() / self.shape_c).tan() / self.stiffness_b).clamp(-peak, peak)
    }
}

/// Effect tyre_slip: wheel speed over `v / r` of an axle rolling at slip `s`: `1 / (1 - |s|)`
/// when it drives (`s v > 0`: the wheel runs ahead), `1 - |s|` when it brakes.
#[inline]
pub fn slip_factor(s: f64, v: f64) -> f64 {
    if s * v > 0.0 {
        1.0 / (1.0 - s.abs())
    } else {
        1.0 - s.abs()
    }
}
