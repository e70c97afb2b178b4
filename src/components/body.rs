//! Road loads on the vehicle body: rolling resistance, aerodynamic drag, grade.
//!
//! Rolling resistance, paper eq. 1 in SI: `R_x = f0 (1 + f1 |v|) W cos(theta)` with f0 = 0.01 and
//! f1 = 1/44.704 s/m. The printed `0.62 V / 100` is Gillespie's `V_mph / 100` with V in km/h (see
//! the errata); in m/s that is `v / 0.44704 / 100 = v / 44.704`.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BodyParams {
    /// 980 kg conventional car (Table 1); the hybrids weigh 1130 kg (paper section 6).
    pub mass_kg: f64,
    pub drag_coefficient: f64,
    pub frontal_area_m2: f64,
    /// Not given in the paper; ISA sea level.
    pub air_density_kg_per_m3: f64,
    pub rolling_f0: f64,
    pub rolling_f1_s_per_m: f64,
    /// 175/70R13, Table 1.
    pub tyre_radius_m: f64,
    pub gravity_m_per_s2: f64,
}

pub const CONVENTIONAL_MASS_KG: f64 = 980.0;
pub const HYBRID_MASS_KG: f64 = 1130.0;

/// `(sin, cos)` of a road grade. A level road, the usual case, skips the libm call (three per
/// plant step); `sin(+-0) = +-0` and `cos(0) = 1` exactly, so nothing changes.
#[inline]
pub fn grade_sin_cos(grade_rad: f64) -> (f64, f64) {
    if grade_rad == 0.0 {
        (grade_rad, 1.0)
    } else {
        sin_cos_of_grade(grade_rad)
    }
}

/// Out of line: LLVM treats an inlined `sin` as free of side effects and hoisted it above the
/// level-road test, so the plant called libm's `sin` every step anyway; a call to a function
/// it cannot speculate stays behind the branch.
#[inline(never)]
fn sin_cos_of_grade(grade_rad: f64) -> (f64, f64) {
    grade_rad.sin_cos()
}

impl Default for BodyParams {
    fn default() -> Self {
        Self {
            mass_kg: CONVENTIONAL_MASS_KG,
            drag_coefficient: 0.33,
            frontal_area_m2: 1.8,
            air_density_kg_per_m3: 1.225,
            rolling_f0: 0.01,
            rolling_f1_s_per_m: 1.0 / 44.704,
            tyre_radius_m: 0.2876,
            gravity_m_per_s2: 9.81,
        }
    }
}

impl BodyParams {
    pub fn validate(&self) -> Result<(), String> {
        for (n, v) in [
            ("body mass_kg", self.mass_kg),
            ("body tyre_radius_m", self.tyre_radius_m),
            ("body gravity_m_per_s2", self.gravity_m_per_s2),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{n} must be positive, got {v}"));
            }
        }
        for (n, v) in [
            ("body drag_coefficient", self.drag_coefficient),
            ("body frontal_area_m2", self.frontal_area_m2),
            ("body air_density_kg_per_m3", self.air_density_kg_per_m3),
            ("body rolling_f0", self.rolling_f0),
            ("body rolling_f1_s_per_m", self.rolling_f1_s_per_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{n} must be non-negative, got {v}"));
            }
        }
        Ok(())
    }

    /// Magnitude of the rolling resistance at speed `v` (it acts against the motion, and at rest
    /// as static resistance up to this value).
    pub fn rolling_resistance_n(&self, speed_m_s: f64, grade_rad: f64) -> f64 {
        self.rolling_resistance_at_cos_n(speed_m_s, grade_sin_cos(grade_rad).1)
    }

    /// [`Self::rolling_resistance_n`] from the grade's cosine (a caller that has it already).
    #[inline]
    pub fn rolling_resistance_at_cos_n(&self, speed_m_s: f64, grade_cos: f64) -> f64 {
        self.rolling_f0
            * (1.0 + self.rolling_f1_s_per_m * speed_m_s.abs())
            * self.mass_kg
            * self.gravity_m_per_s2
            * grade_cos.max(0.0)
    }

    /// Signed drag, positive when resisting forward motion.
    pub fn aero_drag_n(&self, speed_m_s: f64) -> f64 {
        0.5 * self.air_density_kg_per_m3
            * self.drag_coefficient
            * self.frontal_area_m2
            * speed_m_s
            * speed_m_s.abs()
    }

    /// Downhill-pulling weight component, positive on an uphill grade.
    pub fn grade_force_n(&self, grade_rad: f64) -> f64 {
        self.grade_force_at_sin_n(grade_sin_cos(grade_rad).0)
    }

    /// [`Self::grade_force_n`] from the grade's sine.
    #[inline]
    pub fn grade_force_at_sin_n(&self, grade_sin: f64) -> f64 {
        self.mass_kg * self.gravity_m_per_s2 * grade_sin
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rolling_resistance_matches_gillespie_mph_form() {
        let b = BodyParams::default();
        // 100 km/h = 62.137 mph: f_r = 0.01 (1 + 0.62137) = 0.0162137; W = 980 * 9.81.
        let v = 100.0 / 3.6;
        let expect = 0.01 * (1.0 + 62.137 / 100.0) * 980.0 * 9.81;
        assert!((b.rolling_resistance_n(v, 0.0) - expect).abs() < 0.05);
        assert!((b.rolling_resistance_n(0.0, 0.0) - 96.138).abs() < 1e-9);
    }

    #[test]
    fn aero_and_grade() {
        let b = BodyParams::default();
        // 0.5 * 1.225 * 0.33 * 1.8 * 20^2 = 145.53 N.
        assert!((b.aero_drag_n(20.0) - 145.53).abs() < 0.01);
        assert!((b.aero_drag_n(-20.0) + 145.53).abs() < 0.01);
        // 5 % grade: atan(0.05), sin = 0.04994.
        let g = b.grade_force_n(0.05f64.atan());
        assert!((g - 980.0 * 9.81 * 0.049938).abs() < 0.05);
    }
}
