//! Look-up-table motor-generator, as the paper's MG1/MG2 models: speed and a load signal in
//! [-1, 1] give the shaft torque; electrical power follows from an efficiency map.
//!
//! * Torque: `T = u T_max(|w|)` for `u >= 0` (motoring side of the envelope), `T = |u| T_min(|w|)`
//!   for `u < 0` (generating side, `T_min <= 0`), with both envelopes tabulated over speed and
//!   additionally capped at `max_power_w / |w|` so linear interpolation between table points can
//!   never exceed the power rating. Torque responds without delay: the paper argues that the
//!   motors' small inertia and precise current control make their dynamics negligible next to the
//!   engine's.
//! * Electrical power (positive = drawn from the DC bus): motoring (`T w > 0`)
//!   `P_el = P_mech / eta`, generating `P_el = P_mech * eta`, with `eta(|w|, |T|)` from a bilinear
//!   table. The default tables are computed from a loss model (copper `k_c T^2`, iron
//!   `k_i |w|^1.5`, windage `k_w |w|^3`, constant inverter loss) evaluated on a grid; `eta` is
//!   floored at `min_efficiency` because an efficiency map cannot express stall losses (at
//!   `w = 0` there is no mechanical power to divide) - a known limit of map-based models.
//!
//! Sizing for the 12 t bus (documented defaults):
//! * MG1 (generator on PG1's sun): must react the engine torque, `|T_g| = T_e / (1 + k1)`, i.e.
//!   332 N m at the diesel's 1205 N m peak; 400 N m peak, 100 kW, 800 rad/s (the sun reaches
//!   `(1 + k1) w_e` = 800 rad/s at 2100 rpm with the bus at rest).
//! * MG2 (traction on PG2's sun): 1000 N m peak and 170 kW; through `(1 + k2) i0 / R_t` that is
//!   29.8 kN at the wheels (2.4 m/s2 on 12 t) and 170 kW holds 45 km/h on a 4 % grade; 700 rad/s
//!   covers 85 km/h (`w_m = (1 + k2) i0 v / R_t`).

use super::interp::scan_segment;
use serde::{Deserialize, Serialize};
use std::cell::Cell;

/// Parameters and tables of one machine.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MgTableParams {
    /// Display name.
    pub name: String,
    /// Rotor inertia (for the driveline; Table 1: 0.33 kg m2 for both machines).
    pub inertia_kg_m2: f64,
    /// Continuous power rating used as the envelope cap.
    pub max_power_w: f64,
    /// Maximum speed; the envelope is zero above it.
    pub max_speed_rad_s: f64,
    /// Envelope speeds (ascending, starting at 0).
    pub envelope_speed_rad_s: Vec<f64>,
    /// Motoring torque limit per envelope speed (>= 0).
    pub max_torque_n_m: Vec<f64>,
    /// Generating torque limit per envelope speed (<= 0).
    pub min_torque_n_m: Vec<f64>,
    /// Efficiency map speeds (ascending, from 0).
    pub efficiency_speed_rad_s: Vec<f64>,
    /// Efficiency map torque magnitudes (ascending, from 0).
    pub efficiency_torque_n_m: Vec<f64>,
    /// `efficiency[i][j]` at speed i, torque j, in (0, 1].
    pub efficiency: Vec<Vec<f64>>,
    /// Lower bound applied to the interpolated efficiency.
    pub min_efficiency: f64,
}

/// Loss model used to fill the default efficiency tables.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct LossModel {
    /// Copper loss coefficient (W per (N m)^2).
    pub copper_w_per_n_m2: f64,
    /// Iron loss coefficient (W per (rad/s)^1.5).
    pub iron_w_per_rad_s_1p5: f64,
    /// Windage and friction coefficient (W per (rad/s)^3).
    pub windage_w_per_rad_s3: f64,
    /// Constant inverter/auxiliary loss (W).
    pub constant_w: f64,
}

impl LossModel {
    /// Loss power at a speed and torque.
    pub fn loss_w(&self, speed_rad_s: f64, torque_n_m: f64) -> f64 {
        let w = speed_rad_s.abs();
        self.copper_w_per_n_m2 * torque_n_m * torque_n_m
            + self.iron_w_per_rad_s_1p5 * w.powf(1.5)
            + self.windage_w_per_rad_s3 * w * w * w
            + self.constant_w
    }
}

/// Builds a parameter set with a torque/power envelope and a loss-model efficiency map.
pub fn envelope_params(
    name: &str,
    peak_torque_n_m: f64,
    max_power_w: f64,
    max_speed_rad_s: f64,
    losses: LossModel,
) -> MgTableParams {
    let n = 41;
    let speeds: Vec<f64> = (0..n)
        .map(|k| max_speed_rad_s * k as f64 / (n - 1) as f64)
        .collect();
    let tmax: Vec<f64> = speeds
        .iter()
        .map(|&w| peak_torque_n_m.min(max_power_w / w.max(1e-9)))
        .collect();
    let tmin = tmax.iter().map(|t| -t).collect();
    let ne = 21;
    let es: Vec<f64> = (0..ne)
        .map(|k| max_speed_rad_s * k as f64 / (ne - 1) as f64)
        .collect();
    let et: Vec<f64> = (0..ne)
        .map(|k| peak_torque_n_m * k as f64 / (ne - 1) as f64)
        .collect();
    let eff = es
        .iter()
        .map(|&w| {
            et.iter()
                .map(|&t| {
                    let p = w * t;
                    if p <= 0.0 {
                        0.0
                    } else {
                        p / (p + losses.loss_w(w, t))
                    }
                })
                .collect()
        })
        .collect();
    MgTableParams {
        name: name.into(),
        inertia_kg_m2: 0.33,
        max_power_w,
        max_speed_rad_s,
        envelope_speed_rad_s: speeds,
        max_torque_n_m: tmax,
        min_torque_n_m: tmin,
        efficiency_speed_rad_s: es,
        efficiency_torque_n_m: et,
        efficiency: eff,
        min_efficiency: 0.6,
    }
}

/// Output of one evaluation.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct MgOutput {
    /// Shaft torque (motor convention).
    pub torque_n_m: f64,
    /// `T w`.
    pub mechanical_power_w: f64,
    /// DC-side power, positive when drawn.
    pub electrical_power_w: f64,
    /// Efficiency used.
    pub efficiency: f64,
}

/// A validated look-up-table machine.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MgTable {
    /// Parameters (validated).
    pub params: MgTableParams,
    #[serde(skip)]
    segments: Segments,
}

/// The segments the last look-ups on each axis found: hints for [`scan_segment`], not state
/// (any value gives the same result).
#[derive(Clone, Debug, Default)]
struct Segments {
    envelope: Cell<u32>,
    speed: Cell<u32>,
    torque: Cell<u32>,
}

fn interp(xs: &[f64], ys: &[f64], x: f64, hint: &Cell<u32>) -> f64 {
    let n = xs.len();
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[n - 1] {
        return ys[n - 1];
    }
    let i = scan_segment(xs, x, hint);
    ys[i] + (x - xs[i]) / (xs[i + 1] - xs[i]) * (ys[i + 1] - ys[i])
}

fn locate(xs: &[f64], x: f64, hint: &Cell<u32>) -> (usize, f64) {
    let n = xs.len();
    if x <= xs[0] {
        return (0, 0.0);
    }
    if x >= xs[n - 1] {
        return (n - 2, 1.0);
    }
    let i = scan_segment(xs, x, hint);
    (i, (x - xs[i]) / (xs[i + 1] - xs[i]))
}

fn check_axis(name: &str, xs: &[f64]) -> Result<(), String> {
    if xs.len() < 2 {
        return Err(format!("MG table: `{name}` needs at least 2 entries"));
    }
    if xs[0] != 0.0 {
        return Err(format!("MG table: `{name}` must start at 0"));
    }
    for (k, w) in xs.windows(2).enumerate() {
        if w[1] <= w[0] || !w[1].is_finite() {
            return Err(format!(
                "MG table: `{name}` must ascend and be finite (entry {})",
                k + 1
            ));
        }
    }
    Ok(())
}

impl MgTable {
    /// Validates tables (shapes, monotone axes, signs, efficiencies in [0, 1]).
    pub fn new(params: MgTableParams) -> Result<Self, String> {
        let p = &params;
        for (n, v) in [
            ("max_power_w", p.max_power_w),
            ("max_speed_rad_s", p.max_speed_rad_s),
            ("inertia_kg_m2", p.inertia_kg_m2),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("MG table `{}`: `{n}` must be > 0, got {v}", p.name));
            }
        }
        if !(p.min_efficiency > 0.0 && p.min_efficiency <= 1.0) {
            return Err(format!(
                "MG table `{}`: `min_efficiency` must be in (0, 1]",
                p.name
            ));
        }
        check_axis("envelope_speed_rad_s", &p.envelope_speed_rad_s)?;
        check_axis("efficiency_speed_rad_s", &p.efficiency_speed_rad_s)?;
        check_axis("efficiency_torque_n_m", &p.efficiency_torque_n_m)?;
        let ns = p.envelope_speed_rad_s.len();
        if p.max_torque_n_m.len() != ns || p.min_torque_n_m.len() != ns {
            return Err(format!(
                "MG table `{}`: `max_torque_n_m` and `min_torque_n_m` need {ns} entries (one per envelope speed)",
                p.name
            ));
        }
        if let Some(k) = p
            .max_torque_n_m
            .iter()
            .position(|t| !(t.is_finite() && *t >= 0.0))
        {
            return Err(format!(
                "MG table `{}`: `max_torque_n_m[{k}]` must be finite and >= 0",
                p.name
            ));
        }
        if let Some(k) = p
            .min_torque_n_m
            .iter()
            .position(|t| !(t.is_finite() && *t <= 0.0))
        {
            return Err(format!(
                "MG table `{}`: `min_torque_n_m[{k}]` must be finite and <= 0",
                p.name
            ));
        }
        if p.efficiency.len() != p.efficiency_speed_rad_s.len() {
            return Err(format!(
                "MG table `{}`: `efficiency` needs one row per efficiency speed",
                p.name
            ));
        }
        for (i, row) in p.efficiency.iter().enumerate() {
            if row.len() != p.efficiency_torque_n_m.len() {
                return Err(format!(
                    "MG table `{}`: `efficiency[{i}]` needs one entry per efficiency torque",
                    p.name
                ));
            }
            if let Some(j) = row
                .iter()
                .position(|e| !(e.is_finite() && (0.0..=1.0).contains(e)))
            {
                return Err(format!(
                    "MG table `{}`: `efficiency[{i}][{j}]` must be in [0, 1]",
                    p.name
                ));
            }
        }
        Ok(Self {
            params,
            segments: Segments::default(),
        })
    }

    /// MG1 of the bus (see module docs).
    pub fn bus_mg1() -> Self {
        let losses = LossModel {
            copper_w_per_n_m2: 0.03,
            iron_w_per_rad_s_1p5: 0.3,
            windage_w_per_rad_s3: 3e-6,
            constant_w: 300.0,
        };
        Self {
            params: envelope_params("MG1", 400.0, 100e3, 800.0, losses),
            segments: Segments::default(),
        }
    }

    /// MG2 of the bus (see module docs).
    pub fn bus_mg2() -> Self {
        let losses = LossModel {
            copper_w_per_n_m2: 0.012,
            iron_w_per_rad_s_1p5: 0.6,
            windage_w_per_rad_s3: 5e-6,
            constant_w: 500.0,
        };
        Self {
            params: envelope_params("MG2", 1000.0, 170e3, 700.0, losses),
            segments: Segments::default(),
        }
    }

    /// Motoring torque limit at a speed (either direction of rotation).
    pub fn max_torque_n_m(&self, speed_rad_s: f64) -> f64 {
        let p = &self.params;
        let w = speed_rad_s.abs();
        if w > p.max_speed_rad_s {
            return 0.0;
        }
        interp(
            &p.envelope_speed_rad_s,
            &p.max_torque_n_m,
            w,
            &self.segments.envelope,
        )
        .min(p.max_power_w / w.max(1e-9))
    }

    /// Generating torque limit (<= 0) at a speed.
    pub fn min_torque_n_m(&self, speed_rad_s: f64) -> f64 {
        let p = &self.params;
        let w = speed_rad_s.abs();
        if w > p.max_speed_rad_s {
            return 0.0;
        }
        interp(
            &p.envelope_speed_rad_s,
            &p.min_torque_n_m,
            w,
            &self.segments.envelope,
        )
        .max(-p.max_power_w / w.max(1e-9))
    }

    /// Torque for a load signal (clamped to [-1, 1]; NaN counts as 0).
    pub fn torque_n_m(&self, speed_rad_s: f64, load: f64) -> f64 {
        let u = if load.is_nan() {
            0.0
        } else {
            load.clamp(-1.0, 1.0)
        };
        if u >= 0.0 {
            u * self.max_torque_n_m(speed_rad_s)
        } else {
            -u * self.min_torque_n_m(speed_rad_s)
        }
    }

    /// Efficiency at a speed and torque (magnitudes), bilinear, floored at `min_efficiency`.
    pub fn efficiency(&self, speed_rad_s: f64, torque_n_m: f64) -> f64 {
        let p = &self.params;
        let (i, fi) = locate(
            &p.efficiency_speed_rad_s,
            speed_rad_s.abs(),
            &self.segments.speed,
        );
        let (j, fj) = locate(
            &p.efficiency_torque_n_m,
            torque_n_m.abs(),
            &self.segments.torque,
        );
        let e = &p.efficiency;
        let v = (1.0 - fi) * ((1.0 - fj) * e[i][j] + fj * e[i][j + 1])
            + fi * ((1.0 - fj) * e[i + 1][j] + fj * e[i + 1][j + 1]);
        v.max(p.min_efficiency)
    }

    /// DC-side electrical power for a shaft operating point (positive = drawn from the bus).
    pub fn electrical_power_w(&self, speed_rad_s: f64, torque_n_m: f64) -> f64 {
        let pm = speed_rad_s * torque_n_m;
        let eta = self.efficiency(speed_rad_s, torque_n_m);
        if pm >= 0.0 {
            pm / eta
        } else {
            pm * eta
        }
    }

    /// Torque and powers for a speed and load signal. Allocation-free.
    pub fn operate(&self, speed_rad_s: f64, load: f64) -> MgOutput {
        let t = self.torque_n_m(speed_rad_s, load);
        let eta = self.efficiency(speed_rad_s, t);
        let pm = t * speed_rad_s;
        MgOutput {
            torque_n_m: t,
            mechanical_power_w: pm,
            electrical_power_w: if pm >= 0.0 { pm / eta } else { pm * eta },
            efficiency: eta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locate_finds_the_segment_and_its_fraction() {
        let xs = [0.0, 10.0, 30.0, 60.0, 100.0];
        let h = Cell::new(0);
        // On a breakpoint the lower segment, at its end (fraction 1).
        for (x, i, f) in [
            (-5.0, 0, 0.0),
            (0.0, 0, 0.0),
            (5.0, 0, 0.5),
            (10.0, 0, 1.0),
            (20.0, 1, 0.5),
            (30.0, 1, 1.0),
            (45.0, 2, 0.5),
            (90.0, 3, 0.75),
            (100.0, 3, 1.0),
            (250.0, 3, 1.0),
        ] {
            assert_eq!(locate(&xs, x, &h), (i, f), "x = {x}");
        }
        assert_eq!(locate(&[0.0, 4.0], 1.0, &h), (0, 0.25));
        let (i, f) = locate(&xs, f64::NAN, &h);
        assert!(i == 0 && f.is_nan());
        // The segment is where a scan from the start stops, breakpoints included.
        for k in 1..1000 {
            let x = k as f64 * 0.1;
            let i = crate::components::interp::scan_from_start(&xs, x);
            assert_eq!(scan_segment(&xs, x, &h), i, "x = {x}");
        }
    }

    #[test]
    fn envelopes_respect_torque_and_power_ratings() {
        for (mg, tpk, pmax) in [
            (MgTable::bus_mg1(), 400.0, 100e3),
            (MgTable::bus_mg2(), 1000.0, 170e3),
        ] {
            assert_eq!(mg.torque_n_m(10.0, 1.0), tpk);
            assert_eq!(mg.torque_n_m(10.0, -1.0), -tpk);
            assert_eq!(
                mg.torque_n_m(-10.0, 0.5),
                0.5 * tpk,
                "envelope is symmetric in speed"
            );
            let mut w = 1.0;
            while w < mg.params.max_speed_rad_s {
                assert!(mg.max_torque_n_m(w) * w <= pmax * (1.0 + 1e-12));
                assert!(-mg.min_torque_n_m(w) * w <= pmax * (1.0 + 1e-12));
                w += 3.7;
            }
            // Above base speed the machine reaches its rated power.
            let wb = 1.5 * pmax / tpk;
            assert!((mg.max_torque_n_m(wb) * wb - pmax).abs() < 1e-6 * pmax);
            assert_eq!(mg.torque_n_m(mg.params.max_speed_rad_s * 1.01, 1.0), 0.0);
            assert_eq!(
                mg.torque_n_m(100.0, 7.0),
                mg.torque_n_m(100.0, 1.0),
                "load is clamped"
            );
            assert_eq!(mg.torque_n_m(100.0, f64::NAN), 0.0);
        }
    }

    #[test]
    fn electrical_power_through_efficiency() {
        let mg = MgTable::bus_mg2();
        let m = mg.operate(300.0, 0.6);
        assert!(m.mechanical_power_w > 0.0 && m.electrical_power_w > m.mechanical_power_w);
        assert!((m.electrical_power_w - m.mechanical_power_w / m.efficiency).abs() < 1e-9);
        let g = mg.operate(300.0, -0.6);
        assert!(
            g.electrical_power_w < 0.0 && g.electrical_power_w.abs() < g.mechanical_power_w.abs()
        );
        assert!((g.electrical_power_w - g.mechanical_power_w * g.efficiency).abs() < 1e-9);
        // The table reproduces the loss model at a grid point: w = 350, T = 500 (grid of 21 x 21).
        let l = LossModel {
            copper_w_per_n_m2: 0.012,
            iron_w_per_rad_s_1p5: 0.6,
            windage_w_per_rad_s3: 5e-6,
            constant_w: 500.0,
        };
        let p = 350.0 * 500.0;
        assert!((mg.efficiency(350.0, 500.0) - p / (p + l.loss_w(350.0, 500.0))).abs() < 1e-12);
        // Plausible peak efficiency of a traction machine.
        let eta = mg.efficiency(350.0, 400.0);
        assert!(eta > 0.93 && eta < 0.97, "{eta}");
        let mg1 = MgTable::bus_mg1();
        let eta = mg1.efficiency(400.0, 250.0);
        assert!(eta > 0.93 && eta < 0.97, "{eta}");
        assert_eq!(mg.efficiency(0.0, 0.0), mg.params.min_efficiency);
    }

    #[test]
    fn invalid_tables_are_rejected() {
        let mut p = MgTable::bus_mg1().params;
        p.min_torque_n_m[3] = 5.0;
        assert!(MgTable::new(p).unwrap_err().contains("min_torque_n_m[3]"));
        let mut p = MgTable::bus_mg1().params;
        p.efficiency[2].pop();
        assert!(MgTable::new(p).unwrap_err().contains("efficiency[2]"));
        let mut p = MgTable::bus_mg1().params;
        p.envelope_speed_rad_s.swap(1, 2);
        assert!(MgTable::new(p)
            .unwrap_err()
            .contains("envelope_speed_rad_s"));
        assert!(MgTable::new(MgTable::bus_mg2().params).is_ok());
    }
}
