//! Separately excited DC traction machine, paper eqs. 21-23, with a PI armature-current loop.
//!
//! Armature: `L_a dI/dt = V_t - r_a I - E`, `E = K w`, `T_em = K I` (eqs. 21-22). Below base
//! speed `K = K_T`; above it the independent field is weakened so that `K = K_T w_base / |w|`,
//! which keeps the EMF at `K_T w_base` and, at the current limit `I_max = T_peak / K_T`, turns the
//! torque envelope into `min(T_peak, P_rated / |w|)` by the machine's own physics. Between
//! 0.95 w_max and w_max the command envelope fades linearly to zero (the paper's "null torque"
//! speed). The mechanical eq. 23 (inertia, damping) belongs to whatever shaft the plant couples
//! the machine to: here the shaft speed is an input.
//!
//! Current loop: `V_t = E + Kp e + integral(Ki e)`, `Kp = L_a wc`, `Ki = r_a wc`; the PI zero
//! cancels the armature pole `r_a / L_a`, leaving a first-order loop of bandwidth `wc`, and the EMF
//! feed-forward keeps the speed from appearing as a disturbance. `V_t` is limited to +-V_dc (a
//! four-quadrant chopper on the DC link); the integrator stops while the limit is active.
//!
//! Integration. Within a step the loop is linear with constant coefficients: with the error
//! `e = I_ref - I` and `w = x - r_a I` (x the integrator voltage), `dw/dt = -w / tau_a`
//! (`tau_a = L_a / r_a`, the cancelled pole, excited only by initial conditions and by
//! saturation) and `de/dt = -wc e - w / L_a`. So over a step where the voltage stays inside the
//! limit, `e(t) = A exp(-wc t) + B exp(-t / tau_a)` exactly, and the charge `int(I)` and
//! `int(I^2)` are closed-form too: no sub-steps, and the exponentials depend on the step only
//! (cached). The copper loss is `r_a int(I^2)` and the electric energy
//! `E int(I) + r_a int(I^2) + delta(L I^2 / 2)`, which closes the circuit's energy balance.
//! When the voltage could reach the limit within the step (bounded conservatively), the step
//! falls back to sub-steps of at most 0.25 ms with `V_t` held and clamped, the armature ODE
//! integrated exactly in each, with the same energy bookkeeping.
//!
//! Iron and friction losses are a drag torque `c0 sign(w) + c1 w` on the shaft, compensated by the
//! current command so the delivered torque is what was asked for. With copper loss growing with
//! torque and drag small at low speed, efficiency is zero at stall, rises steeply with speed and
//! stays high (within a few points of its best) up to w_max, as in the paper's Fig. 4.
//!
//! Electric power is `V_t I` at the armature terminals (the chopper is taken as lossless; the
//! DC-link converter loss is in the battery model).

use super::step_cache::StepCache;
use serde::{Deserialize, Serialize};

/// Sub-step of the saturated current loop: 0.25 ms keeps wc h below 0.08 for the 50 Hz loop.
const SUBSTEP_S: f64 = 2.5e-4;

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DcMotorParams {
    pub torque_constant_v_s_per_rad: f64,
    pub armature_resistance_ohm: f64,
    pub armature_inductance_h: f64,
    pub peak_torque_n_m: f64,
    pub rated_power_w: f64,
    pub max_speed_rad_s: f64,
    /// Rotor inertia (not in the paper; typical for the size).
    pub inertia_kg_m2: f64,
    /// Current-loop bandwidth `wc`.
    pub current_bandwidth_rad_s: f64,
    /// Coulomb part of the iron/friction drag.
    pub drag_coulomb_n_m: f64,
    /// Viscous part of the iron/friction drag.
    pub drag_viscous_n_m_s: f64,
    /// Fraction of w_max where the torque fade starts.
    pub fade_start_fraction: f64,
    /// Regenerative torque limit as a fraction of the motoring envelope (paper: 20 %).
    pub regen_fraction: f64,
    /// The armature current follows its reference instantly (within the voltage limit): no
    /// current-loop dynamics and no magnetic energy (effect motor_current_dynamics off).
    #[serde(default)]
    pub ideal_current: bool,
}

impl DcMotorParams {
    /// 12 kW, 200 N m, 1500 rpm.
    pub fn kw12() -> Self {
        Self {
            torque_constant_v_s_per_rad: 1.98,
            armature_resistance_ohm: 0.082,
            armature_inductance_h: 2e-3,
            peak_torque_n_m: 200.0,
            rated_power_w: 12_000.0,
            max_speed_rad_s: 1500.0 * std::f64::consts::PI / 30.0,
            inertia_kg_m2: 0.05,
            current_bandwidth_rad_s: 2.0 * std::f64::consts::PI * 50.0,
            // About 2 % of rated power at top speed.
            drag_coulomb_n_m: 0.5,
            drag_viscous_n_m_s: 0.0066,
            fade_start_fraction: 0.95,
            regen_fraction: 0.2,
            ideal_current: false,
        }
    }

    /// 5 kW, 50 N m, 4000 rpm (same K_T, r_a, L_a).
    pub fn kw5() -> Self {
        Self {
            peak_torque_n_m: 50.0,
            rated_power_w: 5_000.0,
            max_speed_rad_s: 4000.0 * std::f64::consts::PI / 30.0,
            inertia_kg_m2: 0.015,
            drag_coulomb_n_m: 0.1,
            drag_viscous_n_m_s: 0.00033,
            ..Self::kw12()
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        for (n, v) in [
            (
                "motor torque_constant_v_s_per_rad",
                self.torque_constant_v_s_per_rad,
            ),
            (
                "motor armature_resistance_ohm",
                self.armature_resistance_ohm,
            ),
            ("motor armature_inductance_h", self.armature_inductance_h),
            ("motor peak_torque_n_m", self.peak_torque_n_m),
            ("motor rated_power_w", self.rated_power_w),
            ("motor max_speed_rad_s", self.max_speed_rad_s),
            (
                "motor current_bandwidth_rad_s",
                self.current_bandwidth_rad_s,
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{n} must be positive, got {v}"));
            }
        }
        for (n, v) in [
            ("motor inertia_kg_m2", self.inertia_kg_m2),
            ("motor drag_coulomb_n_m", self.drag_coulomb_n_m),
            ("motor drag_viscous_n_m_s", self.drag_viscous_n_m_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{n} must be non-negative, got {v}"));
            }
        }
        if !(self.fade_start_fraction > 0.0 && self.fade_start_fraction < 1.0) {
            return Err("motor fade_start_fraction must be in (0, 1)".into());
        }
        if !(0.0..=1.0).contains(&self.regen_fraction) {
            return Err("motor regen_fraction must be in 0..=1".into());
        }
        if self.base_speed_rad_s() >= self.max_speed_rad_s * self.fade_start_fraction {
            return Err("motor base speed (P/T) must lie below the fade start".into());
        }
        Ok(())
    }

    pub fn base_speed_rad_s(&self) -> f64 {
        self.rated_power_w / self.peak_torque_n_m
    }

    pub fn max_current_a(&self) -> f64 {
        self.peak_torque_n_m / self.torque_constant_v_s_per_rad
    }
}

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct DcMotorState {
    pub current_a: f64,
    pub integrator_v: f64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotorOutput {
    /// Shaft torque averaged over the step (electromagnetic minus drag).
    pub torque_n_m: f64,
    pub current_a: f64,
    pub voltage_v: f64,
    /// `V_t I` averaged over the step (positive = drawn from the DC link).
    pub electric_power_w: f64,
    /// Copper + iron/friction, averaged over the step.
    pub losses_w: f64,
    /// Rate of change of the magnetic energy `L I^2 / 2`, averaged over the step.
    pub magnetic_power_w: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DcMotor {
    pub params: DcMotorParams,
    /// Current-loop exponentials for the last (step, tau_a, wc).
    #[serde(skip)]
    loop_factors: StepCache<(f64, f64, f64), LoopFactors>,
}

/// Integrals over one step `h` of the loop's two modes, `beta = exp(-wc t)` and
/// `alpha = exp(-t / tau_a)`.
#[derive(Clone, Copy, Debug)]
struct LoopFactors {
    alpha_h: f64,
    beta_h: f64,
    int_alpha: f64,
    int_beta: f64,
    int_alpha2: f64,
    int_beta2: f64,
    int_alpha_beta: f64,
    /// `wc - 1 / tau_a`; at zero (a loop bandwidth equal to the armature pole) the two modes
    /// coincide and the step uses the sub-steps instead.
    mode_gap: f64,
}

impl LoopFactors {
    fn new(h: f64, tau: f64, wc: f64) -> Self {
        let alpha_h = (-h / tau).exp();
        let beta_h = (-wc * h).exp();
        Self {
            alpha_h,
            beta_h,
            int_alpha: tau * (1.0 - alpha_h),
            int_beta: (1.0 - beta_h) / wc,
            int_alpha2: 0.5 * tau * (1.0 - alpha_h * alpha_h),
            int_beta2: (1.0 - beta_h * beta_h) / (2.0 * wc),
            int_alpha_beta: (1.0 - alpha_h * beta_h) / (wc + 1.0 / tau),
            mode_gap: wc - 1.0 / tau,
        }
    }
}

impl DcMotor {
    pub fn new(params: DcMotorParams) -> Result<Self, String> {
        params.validate()?;
        Ok(Self {
            params,
            loop_factors: StepCache::default(),
        })
    }

    /// Flux constant after field weakening.
    pub fn flux_constant(&self, speed_rad_s: f64) -> f64 {
        let p = &self.params;
        let wb = p.base_speed_rad_s();
        let w = speed_rad_s.abs();
        if w <= wb {
            p.torque_constant_v_s_per_rad
        } else {
            p.torque_constant_v_s_per_rad * wb / w
        }
    }

    /// Motoring envelope `min(T_peak, P / |w|)` with the fade to zero at w_max (electromagnetic:
    /// at the current limit the shaft receives this minus the drag torque).
    pub fn max_torque_n_m(&self, speed_rad_s: f64) -> f64 {
        let p = &self.params;
        let w = speed_rad_s.abs();
        if w.is_nan() {
            return 0.0;
        }
        let env = if w * p.peak_torque_n_m <= p.rated_power_w {
            p.peak_torque_n_m
        } else {
            p.rated_power_w / w
        };
        let fade_start = p.fade_start_fraction * p.max_speed_rad_s;
        let fade = ((p.max_speed_rad_s - w) / (p.max_speed_rad_s - fade_start)).clamp(0.0, 1.0);
        env * fade
    }

    /// Largest regenerative (braking) torque magnitude at this speed.
    pub fn regen_limit_n_m(&self, speed_rad_s: f64) -> f64 {
        self.params.regen_fraction * self.max_torque_n_m(speed_rad_s)
    }

    pub fn drag_torque_n_m(&self, speed_rad_s: f64) -> f64 {
        let p = &self.params;
        if speed_rad_s == 0.0 || speed_rad_s.is_nan() {
            return 0.0;
        }
        p.drag_coulomb_n_m * speed_rad_s.signum() + p.drag_viscous_n_m_s * speed_rad_s
    }

    pub fn inductor_energy_j(&self, state: &DcMotorState) -> f64 {
        if self.params.ideal_current {
            return 0.0;
        }
        0.5 * self.params.armature_inductance_h * state.current_a * state.current_a
    }

    /// Advance the armature circuit over `dt_s` at fixed shaft speed.
    pub fn step(
        &self,
        state: &mut DcMotorState,
        torque_request_n_m: f64,
        speed_rad_s: f64,
        v_dc: f64,
        dt_s: f64,
    ) -> MotorOutput {
        let p = &self.params;
        let w = if speed_rad_s.is_finite() {
            speed_rad_s
        } else {
            0.0
        };
        let req = if torque_request_n_m.is_finite() {
            torque_request_n_m
        } else {
            0.0
        };
        let v_lim = if v_dc.is_finite() { v_dc.max(0.0) } else { 0.0 };
        if dt_s <= 0.0 || !dt_s.is_finite() {
            return MotorOutput {
                current_a: state.current_a,
                ..Default::default()
            };
        }
        let t_max = self.max_torque_n_m(w);
        let t_cmd = req.clamp(-p.regen_fraction * t_max, t_max);
        let k = self.flux_constant(w);
        let drag = self.drag_torque_n_m(w);
        // Only ask for drag compensation when the machine is delivering torque at all.
        let t_em = if t_cmd == 0.0 { 0.0 } else { t_cmd + drag };
        let i_max = p.max_current_a();
        let i_ref = (t_em / k).clamp(-i_max, i_max);
        let emf = k * w;
        if p.ideal_current {
            let r = p.armature_resistance_ohm;
            // The current is the reference, unless the chopper voltage cannot drive it.
            let i = i_ref.clamp((-v_lim - emf) / r, (v_lim - emf) / r);
            let v = emf + r * i;
            state.current_a = i;
            state.integrator_v = r * i;
            return MotorOutput {
                torque_n_m: k * i - drag,
                current_a: i,
                voltage_v: v,
                electric_power_w: v * i,
                losses_w: r * i * i + drag * w,
                magnetic_power_w: 0.0,
            };
        }
        let e_l0 = self.inductor_energy_j(state);
        let (e_el, e_cu, charge, v) = match self.step_closed_form(state, i_ref, emf, v_lim, dt_s) {
            Some(r) => r,
            None => self.step_substeps(state, i_ref, emf, v_lim, dt_s, SUBSTEP_S),
        };
        let e_l1 = self.inductor_energy_j(state);
        let t_avg = k * charge / dt_s - drag;
        MotorOutput {
            torque_n_m: t_avg,
            current_a: state.current_a,
            voltage_v: v,
            electric_power_w: e_el / dt_s,
            losses_w: e_cu / dt_s + drag * w,
            magnetic_power_w: (e_l1 - e_l0) / dt_s,
        }
    }

    /// The exact solution of the unsaturated loop over `h` (see the module notes), or None
    /// when the terminal voltage might reach the limit within the step. Returns the electric
    /// energy, copper loss, charge and the terminal voltage at the end of the step.
    fn step_closed_form(
        &self,
        state: &mut DcMotorState,
        i_ref: f64,
        emf: f64,
        v_lim: f64,
        h: f64,
    ) -> Option<(f64, f64, f64, f64)> {
        let p = &self.params;
        let (r, l, wc) = (
            p.armature_resistance_ohm,
            p.armature_inductance_h,
            p.current_bandwidth_rad_s,
        );
        let tau = l / r;
        let f = self
            .loop_factors
            .get((h, tau, wc), || LoopFactors::new(h, tau, wc));
        if f.mode_gap.abs() <= 1e-9 * wc {
            return None;
        }
        let i0 = state.current_a;
        let w0 = state.integrator_v - r * i0;
        // e(t) = A beta + B alpha.
        let c = w0 / (l * f.mode_gap);
        let (a, b) = (i_ref - i0 + c, -c);
        // V(t) = E + r I_ref + (L wc - r) e + w = v_inf + P beta + Q alpha: within the limit for
        // the whole step if it is with both modes at full amplitude.
        let v_inf = emf + r * i_ref;
        let g = l * wc - r;
        let (pp, qq) = (g * a, g * b + w0);
        if v_inf.abs() + pp.abs() + qq.abs() > v_lim {
            return None;
        }
        let e1 = a * f.beta_h + b * f.alpha_h;
        let i1 = i_ref - e1;
        let int_e = a * f.int_beta + b * f.int_alpha;
        let int_e2 = a * a * f.int_beta2 + 2.0 * a * b * f.int_alpha_beta + b * b * f.int_alpha2;
        let charge = i_ref * h - int_e;
        let e_cu = r * (i_ref * i_ref * h - 2.0 * i_ref * int_e + int_e2);
        let e_el = emf * charge + e_cu + 0.5 * l * (i1 * i1 - i0 * i0);
        state.current_a = i1;
        state.integrator_v = w0 * f.alpha_h + r * i1;
        Some((e_el, e_cu, charge, v_inf + pp * f.beta_h + qq * f.alpha_h))
    }

    /// Sub-steps of at most `max_substep_s` with the terminal voltage held and clamped to the
    /// limit, the integrator stopped while the clamp pushes against it.
    fn step_substeps(
        &self,
        state: &mut DcMotorState,
        i_ref: f64,
        emf: f64,
        v_lim: f64,
        dt_s: f64,
        max_substep_s: f64,
    ) -> (f64, f64, f64, f64) {
        let p = &self.params;
        let (r, l) = (p.armature_resistance_ohm, p.armature_inductance_h);
        let kp = l * p.current_bandwidth_rad_s;
        let ki = r * p.current_bandwidth_rad_s;
        let tau = l / r;
        let n = (dt_s / max_substep_s).ceil().clamp(1.0, 1e7) as usize;
        let h = dt_s / n as f64;
        let decay = (-h / tau).exp();
        let (mut e_el, mut e_cu, mut charge) = (0.0, 0.0, 0.0);
        let mut v = 0.0;
        for _ in 0..n {
            let err = i_ref - state.current_a;
            let v_raw = emf + kp * err + state.integrator_v;
            v = v_raw.clamp(-v_lim, v_lim);
            let pushing_out = (v_raw > v_lim && err > 0.0) || (v_raw < -v_lim && err < 0.0);
            if !pushing_out {
                state.integrator_v += ki * err * h;
            }
            let i0 = state.current_a;
            let i_ss = (v - emf) / r;
            let i1 = i_ss + (i0 - i_ss) * decay;
            let q = i_ss * h + (i0 - i_ss) * tau * (1.0 - decay);
            e_el += v * q;
            e_cu += (v - emf) * q - 0.5 * l * (i1 * i1 - i0 * i0);
            charge += q;
            state.current_a = i1;
        }
        (e_el, e_cu, charge, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settle(m: &DcMotor, req: f64, w: f64, v_dc: f64) -> (DcMotorState, MotorOutput) {
        let mut s = DcMotorState::default();
        let mut o = MotorOutput::default();
        for _ in 0..200 {
            o = m.step(&mut s, req, w, v_dc, 1e-3);
        }
        (s, o)
    }

    #[test]
    fn constant_torque_region_steady_state() {
        let m = DcMotor::new(DcMotorParams::kw12()).unwrap();
        let (_, o) = settle(&m, 100.0, 30.0, 400.0);
        // Drag at 30 rad/s: 0.5 + 0.0066 * 30 = 0.698 N m; I = 100.698 / 1.98 = 50.857 A.
        let i = (100.0 + 0.698) / 1.98;
        assert!((o.torque_n_m - 100.0).abs() < 0.05, "{}", o.torque_n_m);
        assert!((o.current_a - i).abs() < 0.02);
        // V = E + r I = 59.4 + 0.082 * 50.857.
        assert!((o.voltage_v - (59.4 + 0.082 * i)).abs() < 0.01);
        assert!((o.electric_power_w - o.voltage_v * i).abs() < 1.0);
        // Losses: copper r I^2 plus drag power.
        let loss = 0.082 * i * i + 0.698 * 30.0;
        assert!((o.losses_w - loss).abs() < 0.5);
    }

    #[test]
    fn field_weakening_gives_constant_power_envelope() {
        let m = DcMotor::new(DcMotorParams::kw12()).unwrap();
        // Base speed 12000 / 200 = 60 rad/s; at 120 rad/s the envelope is 100 N m.
        assert!((m.max_torque_n_m(120.0) - 100.0).abs() < 1e-9);
        assert_eq!(m.max_torque_n_m(30.0), 200.0);
        let (_, o) = settle(&m, 500.0, 120.0, 400.0);
        // At the current limit I_max = 200 / 1.98 with the halved flux 0.99 V s/rad the
        // electromagnetic torque is 100 N m; the shaft gets that minus drag 0.5 + 0.0066 * 120.
        let drag = 0.5 + 0.0066 * 120.0;
        assert!(
            (o.torque_n_m - (100.0 - drag)).abs() < 0.05,
            "{}",
            o.torque_n_m
        );
        assert!((o.current_a - 200.0 / 1.98).abs() < 0.05, "{}", o.current_a);
        // EMF held at K_T w_base = 118.8 V.
        assert!((o.voltage_v - (118.8 + 0.082 * o.current_a)).abs() < 0.05);
    }

    #[test]
    fn fade_and_regen_limit() {
        let m = DcMotor::new(DcMotorParams::kw5()).unwrap();
        let wmax = 4000.0 * std::f64::consts::PI / 30.0;
        let mid = 0.975 * wmax;
        assert!((m.max_torque_n_m(mid) - 0.5 * 5000.0 / mid).abs() < 1e-9);
        assert_eq!(m.max_torque_n_m(wmax), 0.0);
        assert_eq!(m.max_torque_n_m(1.5 * wmax), 0.0);
        let m12 = DcMotor::new(DcMotorParams::kw12()).unwrap();
        assert!((m12.regen_limit_n_m(30.0) - 40.0).abs() < 1e-12);
        let (_, o) = settle(&m12, -1000.0, 30.0, 400.0);
        assert!((o.torque_n_m + 40.0).abs() < 0.05, "{}", o.torque_n_m);
        // Generating: power flows back into the link.
        assert!(o.electric_power_w < 0.0);
    }

    #[test]
    fn link_voltage_limits_current() {
        let m = DcMotor::new(DcMotorParams::kw12()).unwrap();
        // E = 1.98 * 39 = 77.22 V; with 80 V the current can reach only 2.78 / 0.082 = 33.9 A.
        let (_, o) = settle(&m, 150.0, 39.0, 80.0);
        let i = (80.0 - 77.22) / 0.082;
        assert!((o.current_a - i).abs() < 0.05, "{}", o.current_a);
        assert!((o.voltage_v - 80.0).abs() < 1e-9);
        let drag = 0.5 + 0.0066 * 39.0;
        assert!((o.torque_n_m - (1.98 * i - drag)).abs() < 0.1);
    }

    #[test]
    fn efficiency_worst_at_start_up() {
        let m = DcMotor::new(DcMotorParams::kw12()).unwrap();
        let eff = |w: f64| {
            let (_, o) = settle(&m, m.max_torque_n_m(w), w, 400.0);
            o.torque_n_m * w / o.electric_power_w
        };
        let (e5, e30, e140) = (eff(5.0), eff(30.0), eff(140.0));
        assert!(
            e5 < 0.6 && e30 > e5 + 0.2 && e140 > 0.88,
            "{e5} {e30} {e140}"
        );
    }

    #[test]
    fn closed_form_matches_the_held_voltage_loop_in_the_fine_step_limit() {
        // The sub-stepped loop with the voltage held converges to the continuous loop as its
        // sub-step shrinks; the closed form must land on that limit, from an inconsistent
        // start (integrator not at r I, so both modes are excited) and through a reversal.
        let m = DcMotor::new(DcMotorParams::kw12()).unwrap();
        let (emf, v_lim, dt) = (60.0, 400.0, 1e-3);
        for (i0, x0, i_ref) in [(0.0, 0.0, 80.0), (50.0, 20.0, -30.0), (-20.0, -5.0, 100.0)] {
            let mut a = DcMotorState {
                current_a: i0,
                integrator_v: x0,
            };
            let mut b = a.clone();
            let (el_a, cu_a, q_a, v_a) = m.step_closed_form(&mut a, i_ref, emf, v_lim, dt).unwrap();
            let (el_b, cu_b, q_b, v_b) = m.step_substeps(&mut b, i_ref, emf, v_lim, dt, 1e-8);
            let close = |x: f64, y: f64, what: &str| {
                assert!(
                    (x - y).abs() <= 1e-5 * y.abs().max(1.0),
                    "{what}: closed form {x}, fine steps {y} (start {i0} A {x0} V, ref {i_ref} A)"
                );
            };
            close(a.current_a, b.current_a, "current");
            close(a.integrator_v, b.integrator_v, "integrator");
            close(q_a, q_b, "charge");
            close(el_a, el_b, "electric energy");
            close(cu_a, cu_b, "copper loss");
            close(v_a, v_b, "terminal voltage");
            assert!(cu_a > 0.0);
        }
        // With 80 V the voltage would have to exceed the link: the closed form declines.
        let mut s = DcMotorState::default();
        assert!(m.step_closed_form(&mut s, 150.0, 77.0, 80.0, dt).is_none());
    }

    #[test]
    fn transient_energy_balance_closes() {
        let m = DcMotor::new(DcMotorParams::kw12()).unwrap();
        let mut s = DcMotorState::default();
        let (mut e_el, mut e_mech, mut e_loss) = (0.0, 0.0, 0.0);
        let dt = 1e-3;
        for k in 0..500 {
            let w = 10.0 + 0.2 * k as f64;
            let req = if k < 250 { 180.0 } else { -30.0 };
            let o = m.step(&mut s, req, w, 400.0, dt);
            e_el += o.electric_power_w * dt;
            e_mech += o.torque_n_m * w * dt;
            e_loss += o.losses_w * dt;
        }
        let stored = m.inductor_energy_j(&s);
        assert!((e_el - e_mech - e_loss - stored).abs() < 1e-6 * e_el.abs().max(1.0));
        // The copper term must be close to r I^2 at constant current: checked above; here the
        // transient must not have produced energy from nothing.
        assert!(e_loss > 0.0);
    }
}
