//! 1.0 L spark-ignition engine (1991 Geo Metro map, see `data/engines/README.md`).
//!
//! Torque model: the throttle `u` in 0..=1 blends linearly between the closed-throttle (motoring)
//! torque and the wide-open-throttle torque at the present speed,
//! `T(w, u) = T_ct(w) + u (T_wot(w) - T_ct(w))`. The map only has full-load and motoring curves, so
//! this is the simplest interpolation that hits both of them exactly.
//!
//! Fuel: BSFC is bilinear in (speed, torque). `bsfc [g/kWh] * P [W] / 3.6e6` is a rate in g/s (the
//! project brief wrote kg/s: a unit slip), so the kg/s rate carries another 1/1000. Below the
//! smallest mapped torque a Willans line runs from the mapped rate there to zero at the motoring
//! torque, because BSFC diverges as brake power goes to zero while the real fuel flow does not.
//!
//! Fuel volume follows the paper's eqs. 19-20 with the units spelled out:
//! `C_l [ml] = bsfc [g/kWh] * P_e [kW] * dt [s] / 3600 / rho_f [g/ml]`, summed over the steps.
//!
//! Below the lowest mapped speed (104.5 rad/s, about 1000 rpm) the curves are held constant (the
//! tables clamp), which also lets a fired engine at rest pull itself up to idle: an ideal starter.

use super::interp::{Grid2d, Table1d};
use serde::{Deserialize, Serialize};

/// Parse a CSV with a header line into rows of `ncols` numbers; errors name line and column.
fn parse_csv(text: &str, what: &str, ncols: usize) -> Result<Vec<(usize, Vec<f64>)>, String> {
    let mut rows = Vec::new();
    let mut header_seen = false;
    // A spreadsheet's "CSV UTF-8" export starts with a byte-order mark.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (idx, raw) in text.lines().enumerate() {
        let line_no = idx + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        if !header_seen {
            header_seen = true;
            let cols = line.split(',').count();
            if cols != ncols {
                return Err(format!(
                    "{what}: line {line_no}: header has {cols} columns, expected {ncols}"
                ));
            }
            continue;
        }
        let mut vals = Vec::with_capacity(ncols);
        for (c, field) in line.split(',').enumerate() {
            let col_no = c + 1;
            if col_no > ncols {
                return Err(format!(
                    "{what}: line {line_no}, column {col_no}: unexpected extra column"
                ));
            }
            let v: f64 = field.trim().parse().map_err(|_| {
                format!(
                    "{what}: line {line_no}, column {col_no}: '{}' is not a number",
                    field.trim()
                )
            })?;
            if !v.is_finite() {
                return Err(format!(
                    "{what}: line {line_no}, column {col_no}: value is not finite"
                ));
            }
            vals.push(v);
        }
        if vals.len() != ncols {
            return Err(format!(
                "{what}: line {line_no}: {} columns, expected {ncols}",
                vals.len()
            ));
        }
        rows.push((line_no, vals));
    }
    if rows.len() < 2 {
        return Err(format!("{what}: need at least 2 data rows"));
    }
    Ok(rows)
}

/// Static engine maps: full-load and motoring curves, BSFC grid.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EngineMap {
    wot_torque: Table1d,
    closed_throttle_torque: Table1d,
    bsfc: Grid2d,
}

impl EngineMap {
    /// `full_load_text`: `speed_rad_s,max_torque_nm,closed_throttle_torque_nm`;
    /// `bsfc_text`: long-format grid `speed_rad_s,torque_nm,bsfc_g_per_kwh`, every speed having
    /// the same torque points.
    pub fn from_csv(full_load_text: &str, bsfc_text: &str) -> Result<Self, String> {
        let fl = parse_csv(full_load_text, "full-load CSV", 3)?;
        let mut w = Vec::with_capacity(fl.len());
        let mut tw = Vec::with_capacity(fl.len());
        let mut tc = Vec::with_capacity(fl.len());
        for (line_no, r) in &fl {
            if let Some(&last) = w.last() {
                if r[0] <= last {
                    return Err(format!(
                        "full-load CSV: line {line_no}, column 1: speed {} not above previous {}",
                        r[0], last
                    ));
                }
            }
            if r[1] < r[2] {
                return Err(format!(
                    "full-load CSV: line {line_no}, column 2: full-load torque below motoring torque"
                ));
            }
            w.push(r[0]);
            tw.push(r[1]);
            tc.push(r[2]);
        }
        let wot_torque = Table1d::new(w.clone(), tw).map_err(|e| format!("full-load CSV: {e}"))?;
        let closed_throttle_torque =
            Table1d::new(w, tc).map_err(|e| format!("full-load CSV: {e}"))?;

        let rows = parse_csv(bsfc_text, "BSFC CSV", 3)?;
        let mut speeds: Vec<f64> = Vec::new();
        let mut torques: Vec<f64> = Vec::new();
        let mut z = Vec::with_capacity(rows.len());
        let mut first_block_done = false;
        let mut col = 0usize;
        for (line_no, r) in &rows {
            let new_speed = speeds.last().is_none_or(|&s| r[0] != s);
            if new_speed {
                if let Some(&s) = speeds.last() {
                    if r[0] < s {
                        return Err(format!(
                            "BSFC CSV: line {line_no}, column 1: speed {} below previous {}",
                            r[0], s
                        ));
                    }
                    if !first_block_done {
                        first_block_done = true;
                    }
                    if col != torques.len() {
                        return Err(format!(
                            "BSFC CSV: line {line_no}, column 2: previous speed block has {col} torque points, expected {}",
                            torques.len()
                        ));
                    }
                }
                speeds.push(r[0]);
                col = 0;
            }
            if !first_block_done {
                if let Some(&t) = torques.last() {
                    if r[1] <= t {
                        return Err(format!(
                            "BSFC CSV: line {line_no}, column 2: torque {} not above previous {}",
                            r[1], t
                        ));
                    }
                }
                torques.push(r[1]);
            } else if col >= torques.len() || r[1] != torques[col] {
                return Err(format!(
                    "BSFC CSV: line {line_no}, column 2: torque {} does not match the grid's torque axis",
                    r[1]
                ));
            }
            if r[2] <= 0.0 {
                return Err(format!(
                    "BSFC CSV: line {line_no}, column 3: BSFC must be positive"
                ));
            }
            z.push(r[2]);
            col += 1;
        }
        if col != torques.len() {
            return Err(format!(
                "BSFC CSV: last speed block has {col} torque points, expected {}",
                torques.len()
            ));
        }
        let bsfc = Grid2d::new(speeds, torques, z).map_err(|e| format!("BSFC CSV: {e}"))?;
        Ok(Self {
            wot_torque,
            closed_throttle_torque,
            bsfc,
        })
    }

    /// The Geo Metro 1.0 L map shipped in `data/engines/`.
    pub fn geo_metro_1l() -> Result<Self, String> {
        Self::from_csv(
            include_str!("../../data/engines/si_1l_full_load.csv"),
            include_str!("../../data/engines/si_1l_bsfc.csv"),
        )
    }

    pub fn wot_torque_n_m(&self, speed_rad_s: f64) -> f64 {
        self.wot_torque.eval(speed_rad_s)
    }

    pub fn closed_throttle_torque_n_m(&self, speed_rad_s: f64) -> f64 {
        self.closed_throttle_torque.eval(speed_rad_s)
    }

    /// `T_ct + u (T_wot - T_ct)`, `u` clamped to 0..=1.
    pub fn torque_n_m(&self, speed_rad_s: f64, throttle: f64) -> f64 {
        let u = clamp01(throttle);
        // Both curves come from the full-load CSV's one speed column.
        let (twot, tc) = self
            .wot_torque
            .eval_pair(&self.closed_throttle_torque, speed_rad_s);
        tc + u * (twot - tc)
    }

    pub fn bsfc_g_per_kwh(&self, speed_rad_s: f64, torque_n_m: f64) -> f64 {
        self.bsfc.eval(speed_rad_s, torque_n_m)
    }

    /// Fuel mass flow of a firing engine, kg/s (never negative).
    pub fn fuel_rate_kg_s(&self, speed_rad_s: f64, torque_n_m: f64) -> f64 {
        let w = speed_rad_s.max(0.0);
        let t_min = self.bsfc.y()[0];
        let rate_at = |t: f64| self.bsfc_g_per_kwh(w, t) * t * w / 3.6e6 / 1000.0;
        if torque_n_m >= t_min {
            return rate_at(torque_n_m).max(0.0);
        }
        let tc = self.closed_throttle_torque_n_m(w);
        let span = t_min - tc;
        if span <= 0.0 {
            return 0.0;
        }
        (rate_at(t_min) * (torque_n_m - tc) / span).max(0.0)
    }

    /// Top of the map; the rev limiter cuts in here.
    pub fn max_speed_rad_s(&self) -> f64 {
        self.wot_torque.x_max()
    }

    pub fn peak_torque_n_m(&self) -> f64 {
        self.wot_torque.y().iter().cloned().fold(f64::MIN, f64::max)
    }
}

fn clamp01(x: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(0.0, 1.0)
    }
}

/// Engine parameters; defaults are the paper's 1.0 L car plus documented control choices.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EngineParams {
    /// Paper Table 1.
    pub inertia_kg_m2: f64,
    /// 800 rpm.
    pub idle_speed_rad_s: f64,
    /// Proportional gain of the idle governor, throttle per rad/s of speed deficit. With the
    /// ~70 N m throttle authority near idle and the engine inertia, 0.02 and 0.05 give a critically
    /// damped loop at about 5 rad/s.
    pub governor_kp_per_rad_s: f64,
    /// Integral gain, throttle per rad of accumulated deficit.
    pub governor_ki_per_rad: f64,
    /// The governor never opens the throttle beyond this.
    pub governor_max_throttle: f64,
    /// Overrun fuel cut-off engages above idle + this with the throttle closed, and releases at
    /// half of it (hysteresis avoids chattering).
    pub fuel_cut_margin_rad_s: f64,
    /// The rev limiter tapers the throttle to zero over this band below the map's top speed.
    pub rev_limit_band_rad_s: f64,
    /// Gasoline 749 g/l.
    pub fuel_density_kg_per_l: f64,
    /// Gasoline 42.6 kJ/g.
    pub fuel_lhv_j_per_kg: f64,
}

impl Default for EngineParams {
    fn default() -> Self {
        Self {
            inertia_kg_m2: 0.1367,
            idle_speed_rad_s: 800.0 * std::f64::consts::PI / 30.0,
            governor_kp_per_rad_s: 0.02,
            governor_ki_per_rad: 0.05,
            governor_max_throttle: 0.6,
            fuel_cut_margin_rad_s: 300.0 * std::f64::consts::PI / 30.0,
            rev_limit_band_rad_s: 15.0,
            fuel_density_kg_per_l: 0.749,
            fuel_lhv_j_per_kg: 42.6e6,
        }
    }
}

impl EngineParams {
    pub fn validate(&self) -> Result<(), String> {
        let pos = [
            ("engine inertia_kg_m2", self.inertia_kg_m2),
            ("engine idle_speed_rad_s", self.idle_speed_rad_s),
            ("engine rev_limit_band_rad_s", self.rev_limit_band_rad_s),
            ("engine fuel_density_kg_per_l", self.fuel_density_kg_per_l),
            ("engine fuel_lhv_j_per_kg", self.fuel_lhv_j_per_kg),
        ];
        for (n, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{n} must be positive and finite, got {v}"));
            }
        }
        let nonneg = [
            ("engine governor_kp_per_rad_s", self.governor_kp_per_rad_s),
            ("engine governor_ki_per_rad", self.governor_ki_per_rad),
            ("engine fuel_cut_margin_rad_s", self.fuel_cut_margin_rad_s),
        ];
        for (n, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{n} must be non-negative and finite, got {v}"));
            }
        }
        if !(0.0..=1.0).contains(&self.governor_max_throttle) {
            return Err(format!(
                "engine governor_max_throttle must be in 0..=1, got {}",
                self.governor_max_throttle
            ));
        }
        Ok(())
    }
}

/// Everything about the engine that changes while it runs.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct EngineState {
    pub speed_rad_s: f64,
    pub governor_integral_rad: f64,
    pub fuel_cut_active: bool,
    pub fuel_mass_kg: f64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EngineOutput {
    pub torque_n_m: f64,
    pub fuel_rate_kg_s: f64,
    /// Throttle actually applied after governor, fuel cut and rev limiter.
    pub effective_throttle: f64,
    pub fuel_cut: bool,
    pub firing: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Engine {
    pub params: EngineParams,
    pub map: EngineMap,
}

impl Engine {
    pub fn new(params: EngineParams, map: EngineMap) -> Result<Self, String> {
        params.validate()?;
        if params.idle_speed_rad_s >= map.max_speed_rad_s() {
            return Err("engine idle speed must be below the map's top speed".into());
        }
        Ok(Self { params, map })
    }

    /// Torque and fuel at `state.speed_rad_s` for one step of `dt_s`; advances the governor
    /// integrator, the fuel-cut latch and the fuel mass. The caller integrates the speed.
    pub fn step(
        &self,
        state: &mut EngineState,
        throttle: f64,
        engine_on: bool,
        dt_s: f64,
    ) -> EngineOutput {
        let p = &self.params;
        let w = state.speed_rad_s;
        if !engine_on {
            state.governor_integral_rad = 0.0;
            state.fuel_cut_active = false;
            // Friction only opposes rotation; at rest there is nothing to oppose.
            let t = if w > 0.0 {
                self.map.closed_throttle_torque_n_m(w)
            } else {
                0.0
            };
            return EngineOutput {
                torque_n_m: t,
                ..Default::default()
            };
        }
        let u_driver = clamp01(throttle);
        let closed = u_driver <= 1e-3;
        let cut_on = p.idle_speed_rad_s + p.fuel_cut_margin_rad_s;
        let cut_off = p.idle_speed_rad_s + 0.5 * p.fuel_cut_margin_rad_s;
        state.fuel_cut_active = closed && (w > cut_on || (state.fuel_cut_active && w > cut_off));

        // Idle governor with conditional integration (integrate only while not saturated, or when
        // the error would pull the output back), so it cannot wind up during overrun or launch.
        let err = p.idle_speed_rad_s - w;
        let raw =
            p.governor_kp_per_rad_s * err + p.governor_ki_per_rad * state.governor_integral_rad;
        let saturated_high = raw >= p.governor_max_throttle && err > 0.0;
        let saturated_low = raw <= 0.0 && err < 0.0;
        if !(saturated_high || saturated_low || state.fuel_cut_active) {
            state.governor_integral_rad += err * dt_s;
        }
        if state.fuel_cut_active || state.governor_integral_rad < 0.0 {
            state.governor_integral_rad = state.governor_integral_rad.max(0.0);
        }
        if p.governor_ki_per_rad > 0.0 {
            let cap = p.governor_max_throttle / p.governor_ki_per_rad;
            state.governor_integral_rad = state.governor_integral_rad.min(cap);
        }
        let u_gov = (p.governor_kp_per_rad_s * err
            + p.governor_ki_per_rad * state.governor_integral_rad)
            .clamp(0.0, p.governor_max_throttle);

        let w_max = self.map.max_speed_rad_s();
        let limiter = ((w_max - w) / p.rev_limit_band_rad_s).clamp(0.0, 1.0);
        let mut u = u_driver.max(u_gov) * limiter;
        if state.fuel_cut_active {
            u = 0.0;
        }
        let torque = self.map.torque_n_m(w, u);
        let fuel = if state.fuel_cut_active {
            0.0
        } else {
            self.map.fuel_rate_kg_s(w, torque)
        };
        state.fuel_mass_kg += fuel * dt_s;
        EngineOutput {
            torque_n_m: torque,
            fuel_rate_kg_s: fuel,
            effective_throttle: u,
            fuel_cut: state.fuel_cut_active,
            firing: !state.fuel_cut_active,
        }
    }

    /// Paper eqs. 19-20: accumulated fuel as a volume in millilitres.
    pub fn fuel_volume_ml(&self, state: &EngineState) -> f64 {
        state.fuel_mass_kg / self.params.fuel_density_kg_per_l * 1000.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn engine() -> Engine {
        Engine::new(EngineParams::default(), EngineMap::geo_metro_1l().unwrap()).unwrap()
    }

    /// Free engine (no load), explicit Euler; returns the final state.
    fn run_free(e: &Engine, s: &mut EngineState, throttle: f64, on: bool, secs: f64) -> f64 {
        let dt = 1e-3;
        let mut max_w: f64 = 0.0;
        for _ in 0..(secs / dt) as usize {
            let o = e.step(s, throttle, on, dt);
            s.speed_rad_s = (s.speed_rad_s + o.torque_n_m / e.params.inertia_kg_m2 * dt).max(0.0);
            max_w = max_w.max(s.speed_rad_s);
        }
        max_w
    }

    #[test]
    fn map_values_and_throttle_blend() {
        let m = EngineMap::geo_metro_1l().unwrap();
        assert_eq!(m.wot_torque_n_m(364.1), 80.9);
        assert_eq!(m.closed_throttle_torque_n_m(364.1), -40.978);
        // Halfway between the 292.5 and 364.1 rows.
        let w = 0.5 * (292.5 + 364.1);
        let wot = 0.5 * (78.5 + 80.9);
        let ct = 0.5 * (-31.096 - 40.978);
        assert!((m.torque_n_m(w, 0.25) - (ct + 0.25 * (wot - ct))).abs() < 1e-9);
        assert_eq!(m.max_speed_rad_s(), 596.9);
        assert_eq!(m.peak_torque_n_m(), 80.9);
    }

    #[test]
    fn fuel_rate_on_grid_and_willans_line() {
        let m = EngineMap::geo_metro_1l().unwrap();
        // Grid point 220.9 rad/s, 27.2 N m has 350.1 g/kWh: 350.1 g/kWh * 6.00848 kW / 3600 s/h.
        let expect = 350.1 * (27.2 * 220.9 / 1000.0) / 3600.0 / 1000.0;
        assert!((m.fuel_rate_kg_s(220.9, 27.2) - expect).abs() < 1e-12);
        // Halfway between the motoring torque and the lowest mapped torque: half the rate there.
        let tc = m.closed_throttle_torque_n_m(220.9);
        let half = m.fuel_rate_kg_s(220.9, 0.5 * (tc + 6.8));
        assert!((half - 0.5 * m.fuel_rate_kg_s(220.9, 6.8)).abs() < 1e-12);
        assert_eq!(m.fuel_rate_kg_s(220.9, tc), 0.0);
        assert_eq!(m.fuel_rate_kg_s(220.9, tc - 5.0), 0.0);
    }

    #[test]
    fn csv_errors_name_line_and_column() {
        let fl = "speed_rad_s,max_torque_nm,closed_throttle_torque_nm\n100,60,-9\n200,abc,-14\n";
        let bs = include_str!("../../data/engines/si_1l_bsfc.csv");
        let e = EngineMap::from_csv(fl, bs).unwrap_err();
        assert!(e.contains("line 3") && e.contains("column 2"), "{e}");
        let good_fl = include_str!("../../data/engines/si_1l_full_load.csv");
        let bad_bs = bs.replacen("104.5,40.6,332.2", "104.5,40.6,x", 1);
        let e = EngineMap::from_csv(good_fl, &bad_bs).unwrap_err();
        assert!(e.contains("line 7") && e.contains("column 3"), "{e}");
        // A missing grid point is caught, not silently interpolated around.
        let holey = bs.replacen("104.5,40.6,332.2\n", "", 1);
        assert!(EngineMap::from_csv(good_fl, &holey).is_err());
    }

    #[test]
    fn governor_holds_idle_after_overrun() {
        let e = engine();
        let mut s = EngineState {
            speed_rad_s: 200.0,
            ..Default::default()
        };
        let o = e.step(&mut s.clone(), 0.0, true, 1e-3);
        assert!(o.fuel_cut && o.fuel_rate_kg_s == 0.0);
        assert_eq!(o.torque_n_m, e.map.closed_throttle_torque_n_m(200.0));
        run_free(&e, &mut s, 0.0, true, 8.0);
        let idle = e.params.idle_speed_rad_s;
        assert!(
            (s.speed_rad_s - idle).abs() < 0.01 * idle,
            "{}",
            s.speed_rad_s
        );
        let o = e.step(&mut s, 0.0, true, 1e-3);
        // Holding idle needs torque equal to the friction there, so the throttle is open.
        assert!(o.fuel_rate_kg_s > 0.0 && o.effective_throttle > 0.05);
        assert!(o.torque_n_m.abs() < 1.0);
    }

    #[test]
    fn rev_limiter_and_engine_off() {
        let e = engine();
        let mut s = EngineState {
            speed_rad_s: 100.0,
            ..Default::default()
        };
        let max_w = run_free(&e, &mut s, 1.0, true, 5.0);
        assert!(max_w <= e.map.max_speed_rad_s() + 0.5, "{max_w}");
        assert!(max_w > e.map.max_speed_rad_s() - e.params.rev_limit_band_rad_s);
        let fuel_before = s.fuel_mass_kg;
        run_free(&e, &mut s, 1.0, false, 10.0);
        assert_eq!(s.speed_rad_s, 0.0);
        assert_eq!(s.fuel_mass_kg, fuel_before);
    }

    #[test]
    fn fuel_volume_uses_density() {
        let e = engine();
        let s = EngineState {
            fuel_mass_kg: 0.749,
            ..Default::default()
        };
        assert!((e.fuel_volume_ml(&s) - 1000.0).abs() < 1e-9);
    }
}
