//! Longitudinal tyre slip on the rising branch of a slip curve (effect `tyre_slip` of both
//! hybrid plants): the quasi-static slip at which a rolling tyre transmits its force, and the
//! wheel speed it makes the driven machines turn at.

use serde::{Deserialize, Serialize};

/// Effect tyre_slip: the slip curve `F = mu W sin(C atan(B s))` (the friction coefficient is
/// the traction model's, so the curve peaks at the friction limit) with the slip
/// `s = (w r - v) / max(|v|, |w r|)`.
///
/// A rolling axle turns at `w r = v / (1 - s)` under drive and `v (1 + s)` under braking, with
/// the slip held over an internal step; after each step the slip relaxes toward the steady slip
/// of the step's tyre force with the axle's own time constant `J v / (g r^2 k)`
/// ([`SlipCurve::relaxed_slip`]: some milliseconds at speed, against the 1 ms step). The
/// inertia of the slip's own change is left out of the step's dynamics; the kinetic energy it
/// moves is booked with the slip loss, so the ledger still closes.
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

    /// The force the curve transmits at slip `s` on normal load `normal_n`, friction `mu`.
    pub fn force_n(&self, s: f64, normal_n: f64, mu: f64) -> f64 {
        mu * normal_n * (self.shape_c * (self.stiffness_b * s).atan()).sin()
    }

    /// The slip after `h` seconds, from `s_old` toward the steady slip `s_steady` of the axle's
    /// force. An axle of inertia `inertia_kg_m2` (wheel-referred: everything that turns with
    /// the wheels) reaches a new slip by changing its speed against the tyre force: with the
    /// curve's slope `k` (the secant between the two slips) and `ds/dt = g r w' / v`
    /// (`g = (1 - |s|)^2` when the axle drives, 1 when it brakes), `J w' = -r k ds` relaxes the
    /// slip with the time constant `tau = J |v| / (g r^2 k)`. The exponential over the step is
    /// exact for that linear relaxation and stable for any step: taking the steady slip of the
    /// previous step's force at once, as the quasi-static slip did, is a fixed-point iteration
    /// that oscillates from step to step when tau exceeds about half a step (a clutch
    /// slipping at near zero speed flipped the front tyre force, and the slip with it, every
    /// millisecond). A flat secant (slips beyond the peak region) keeps the slip; an unloaded
    /// or stationary axle, whose tau is zero, takes the steady slip.
    #[allow(clippy::too_many_arguments)]
    pub fn relaxed_slip(
        &self,
        s_old: f64,
        s_steady: f64,
        normal_n: f64,
        mu: f64,
        inertia_kg_m2: f64,
        radius_m: f64,
        speed_m_s: f64,
        h: f64,
    ) -> f64 {
        let ds = s_steady - s_old;
        let limit = mu * normal_n;
        if ds == 0.0 || limit.is_nan() || limit <= 0.0 {
            return s_steady;
        }
        let k =
            ((self.force_n(s_steady, normal_n, mu) - self.force_n(s_old, normal_n, mu)) / ds).abs();
        let g = if s_steady * speed_m_s > 0.0 {
            (1.0 - s_steady.abs()).powi(2)
        } else {
            1.0
        };
        let tau = inertia_kg_m2 * speed_m_s.abs() / (g * radius_m * radius_m * k);
        if tau.is_nan() || tau <= 0.0 {
            return s_steady;
        }
        s_steady - ds * (-h / tau).exp()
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
