//! 20 Ah lithium-ion pack (paper section 2) as a Thevenin equivalent circuit, with the DC-link
//! boost converter that feeds the traction motors.
//!
//! Why 20 cells in series and a 400 V link: the paper's DC machines have K_T = 1.98 V s/rad, so
//! their EMF reaches 119 V (12 kW machine) and 198 V (5 kW machine) at base speed; no 20 Ah pack
//! of the ~1 kWh the paper's depletion times imply can supply that directly. A 20s NMC pack (72 V
//! nominal, 60-84 V, 1.44 kWh) behind a boost converter to a 400 V link (97 % efficient) gives
//! the machines the voltage they need with a pack of realistic size.
//!
//! Circuit: `V_t = OCV(SoC) - V_1 - R0 I`, `C1 dV_1/dt = I - V_1 / R1`; positive current
//! discharges. SoC by paper eq. 24, `dSoC/dt = -I / (3600 Ah)`, with a coulombic efficiency on
//! charge. Each step holds I constant and integrates V_1 exactly, so the step-average terminal
//! voltage is linear in I and the current for a requested terminal power P solves the quadratic
//! `(E' - R' I) I = P` with `E' = OCV - k V_1`, `R' = R0 + R1 (1 - k)`,
//! `k = tau (1 - exp(-dt/tau)) / dt` (k -> 1 for small dt: the familiar `(E - R0 I) I = P`).
//! That makes the energy audit exact: chemical = terminal + ohmic + polarisation + coulombic
//! + change of the energy stored in C1.
//!
//! Power limits come from the current limits and from the cell voltage window (3.0-4.2 V).

use super::interp::Table1d;
use super::step_cache::StepCache;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BatteryParams {
    pub capacity_ah: f64,
    pub cells_in_series: f64,
    /// OCV curve of one NMC cell: SoC points (0..1) ...
    pub ocv_soc: Vec<f64>,
    /// ... and cell voltages.
    pub ocv_cell_v: Vec<f64>,
    pub r0_cell_ohm: f64,
    pub r1_cell_ohm: f64,
    pub c1_cell_f: f64,
    pub coulombic_efficiency: f64,
    /// A power-type 20 Ah cell: 20C discharge pulses, 10C charge.
    pub max_discharge_current_a: f64,
    pub max_charge_current_a: f64,
    pub min_cell_voltage_v: f64,
    pub max_cell_voltage_v: f64,
    pub converter_efficiency: f64,
    pub dc_link_voltage_v: f64,
}

impl Default for BatteryParams {
    fn default() -> Self {
        Self {
            capacity_ah: 20.0,
            cells_in_series: 20.0,
            ocv_soc: vec![0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
            ocv_cell_v: vec![
                3.00, 3.35, 3.48, 3.58, 3.64, 3.69, 3.74, 3.81, 3.89, 3.97, 4.07, 4.20,
            ],
            r0_cell_ohm: 2.0e-3,
            r1_cell_ohm: 1.0e-3,
            c1_cell_f: 20_000.0,
            coulombic_efficiency: 0.99,
            max_discharge_current_a: 400.0,
            max_charge_current_a: 200.0,
            min_cell_voltage_v: 3.0,
            max_cell_voltage_v: 4.2,
            converter_efficiency: 0.97,
            dc_link_voltage_v: 400.0,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct BatteryState {
    pub soc: f64,
    /// Voltage across the RC pair (pack level).
    pub polarisation_v: f64,
}

impl Default for BatteryState {
    fn default() -> Self {
        Self {
            soc: 1.0,
            polarisation_v: 0.0,
        }
    }
}

/// One step's result; powers are step averages.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BatteryOutput {
    pub current_a: f64,
    pub terminal_voltage_v: f64,
    pub soc: f64,
    pub terminal_power_w: f64,
    /// `OCV I` (discharge) or `eta_c OCV I` (charge).
    pub chemical_power_w: f64,
    pub ohmic_loss_w: f64,
    pub polarisation_loss_w: f64,
    pub coulombic_loss_w: f64,
    /// Rate of change of the energy stored in C1.
    pub capacitor_power_w: f64,
    /// The requested power could not be delivered.
    pub limited: bool,
}

/// The Thevenin view of one step (see [`Battery::step_view`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepView {
    /// Step-averaged source voltage E' and resistance R', RC factor k, open-circuit voltage.
    pub e: f64,
    pub r: f64,
    pub k: f64,
    pub ocv: f64,
    /// The RC decay `exp(-dt / tau)` over the step (with `k`, from the same cached factors).
    pub decay: f64,
    /// Current window: largest charge and discharge currents, A.
    pub i_chg: f64,
    pub i_dis: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Battery {
    pub params: BatteryParams,
    ocv: Table1d,
    /// (k, exp(-dt / tau)) for the last (dt, tau).
    #[serde(skip)]
    rc_factors: StepCache<(f64, f64), (f64, f64)>,
    /// Pack OCV at the last SoC (a plant asks for the power limits and then steps, at one SoC).
    #[serde(skip)]
    ocv_at_soc: StepCache<f64, f64>,
}

impl Battery {
    pub fn new(params: BatteryParams) -> Result<Self, String> {
        let ocv = Table1d::new(params.ocv_soc.clone(), params.ocv_cell_v.clone())
            .map_err(|e| format!("battery OCV table: {e}"))?;
        for (n, v) in [
            ("battery capacity_ah", params.capacity_ah),
            ("battery cells_in_series", params.cells_in_series),
            ("battery c1_cell_f", params.c1_cell_f),
            (
                "battery max_discharge_current_a",
                params.max_discharge_current_a,
            ),
            ("battery max_charge_current_a", params.max_charge_current_a),
            ("battery dc_link_voltage_v", params.dc_link_voltage_v),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{n} must be positive, got {v}"));
            }
        }
        // Zero resistances are an ideal source (effect battery_resistance off).
        for (n, v) in [
            ("battery r0_cell_ohm", params.r0_cell_ohm),
            ("battery r1_cell_ohm", params.r1_cell_ohm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{n} must be non-negative, got {v}"));
            }
        }
        for (n, v) in [
            ("battery coulombic_efficiency", params.coulombic_efficiency),
            ("battery converter_efficiency", params.converter_efficiency),
        ] {
            if !(v > 0.0 && v <= 1.0) {
                return Err(format!("{n} must be in (0, 1], got {v}"));
            }
        }
        if !(params.min_cell_voltage_v > 0.0
            && params.min_cell_voltage_v < params.max_cell_voltage_v)
        {
            return Err("battery cell voltage window must satisfy 0 < min < max".into());
        }
        if params.ocv_soc[0] > 0.0 || params.ocv_soc[params.ocv_soc.len() - 1] < 1.0 {
            return Err("battery OCV table must cover SoC 0..1".into());
        }
        Ok(Self {
            params,
            ocv,
            rc_factors: StepCache::default(),
            ocv_at_soc: StepCache::default(),
        })
    }

    fn n(&self) -> f64 {
        self.params.cells_in_series
    }

    pub fn ocv_pack_v(&self, soc: f64) -> f64 {
        self.ocv.eval(soc) * self.n()
    }

    pub fn r0_pack_ohm(&self) -> f64 {
        self.params.r0_cell_ohm * self.n()
    }

    pub fn r1_pack_ohm(&self) -> f64 {
        self.params.r1_cell_ohm * self.n()
    }

    pub fn c1_pack_f(&self) -> f64 {
        self.params.c1_cell_f / self.n()
    }

    pub fn capacitor_energy_j(&self, state: &BatteryState) -> f64 {
        0.5 * self.c1_pack_f() * state.polarisation_v * state.polarisation_v
    }

    /// `k` and the RC decay `exp(-dt / tau)` over a step (they depend on the step only).
    fn rc_factors(&self, dt_s: f64) -> (f64, f64) {
        let tau = self.r1_pack_ohm() * self.c1_pack_f();
        self.rc_factors.get((dt_s, tau), || {
            let x = dt_s / tau;
            // k = (1 - e^-x) / x, evaluated without cancellation for tiny x.
            let k = if x < 1e-6 {
                1.0 - 0.5 * x
            } else {
                -(-x).exp_m1() / x
            };
            (k, (-dt_s / tau).exp())
        })
    }

    /// (E', R', k, OCV) of the step-averaged terminal voltage `E' - R' I`, and the RC decay.
    fn thevenin(&self, state: &BatteryState, dt_s: f64) -> (f64, f64, f64, f64, f64) {
        let (k, decay) = self.rc_factors(dt_s);
        let ocv = self
            .ocv_at_soc
            .get(state.soc, || self.ocv_pack_v(state.soc));
        let e = ocv - k * state.polarisation_v;
        let r = self.r0_pack_ohm() + self.r1_pack_ohm() * (1.0 - k);
        (e, r, k, ocv, decay)
    }

    /// Current window [-charge, +discharge] from current and cell-voltage limits.
    fn current_window(&self, e: f64, r: f64) -> (f64, f64) {
        let p = &self.params;
        let v_min = p.min_cell_voltage_v * self.n();
        let v_max = p.max_cell_voltage_v * self.n();
        let i_dis = p.max_discharge_current_a.min(((e - v_min) / r).max(0.0));
        let i_chg = p.max_charge_current_a.min(((v_max - e) / r).max(0.0));
        // Terminal power peaks at I = E'/(2R'); more current would only deliver less.
        (i_chg, i_dis.min((e / (2.0 * r)).max(0.0)))
    }

    /// Terminal power limits (max discharge >= 0, max charge >= 0) for a step of `dt_s`.
    pub fn power_limits_w(&self, state: &BatteryState, dt_s: f64) -> (f64, f64) {
        Self::power_limits_from(&self.step_view(state, dt_s))
    }

    /// The step-averaged Thevenin source and current window of the next step of `dt_s` from
    /// `state`: a plant that asks for the power limits and then steps the same state needs them
    /// once ([`Self::power_limits_from`], [`Self::step_power_with`]).
    pub fn step_view(&self, state: &BatteryState, dt_s: f64) -> StepView {
        let (e, r, k, ocv, decay) = self.thevenin(state, dt_s);
        let (i_chg, i_dis) = self.current_window(e, r);
        StepView {
            e,
            r,
            k,
            ocv,
            decay,
            i_chg,
            i_dis,
        }
    }

    /// [`Self::power_limits_w`] from the step's [`StepView`].
    pub fn power_limits_from(v: &StepView) -> (f64, f64) {
        let (e, r, i_chg, i_dis) = (v.e, v.r, v.i_chg, v.i_dis);
        ((e - r * i_dis) * i_dis, (e + r * i_chg) * i_chg)
    }

    /// Terminal power needed for a DC-link power (converter loss on the way).
    pub fn terminal_power_for_link_w(&self, link_power_w: f64) -> f64 {
        let eta = self.params.converter_efficiency;
        if link_power_w >= 0.0 {
            link_power_w / eta
        } else {
            link_power_w * eta
        }
    }

    /// Link power available for a terminal power.
    pub fn link_power_for_terminal_w(&self, terminal_power_w: f64) -> f64 {
        let eta = self.params.converter_efficiency;
        if terminal_power_w >= 0.0 {
            terminal_power_w * eta
        } else {
            terminal_power_w / eta
        }
    }

    /// Deliver `terminal_power_w` (positive = discharge) for `dt_s`.
    pub fn step_power(
        &self,
        state: &mut BatteryState,
        terminal_power_w: f64,
        dt_s: f64,
    ) -> BatteryOutput {
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return BatteryOutput {
                soc: state.soc,
                terminal_voltage_v: self.ocv_pack_v(state.soc) - state.polarisation_v,
                ..Default::default()
            };
        }
        let view = self.step_view(state, dt_s);
        self.step_power_with(state, &view, terminal_power_w, dt_s)
    }

    /// [`Self::step_power`] with the [`StepView`] of this `state` and `dt_s` given (`dt_s`
    /// positive and finite).
    pub fn step_power_with(
        &self,
        state: &mut BatteryState,
        view: &StepView,
        terminal_power_w: f64,
        dt_s: f64,
    ) -> BatteryOutput {
        let p_req = if terminal_power_w.is_finite() {
            terminal_power_w
        } else {
            0.0
        };
        let (e, r, k, ocv) = (view.e, view.r, view.k, view.ocv);
        let disc = e * e - 4.0 * r * p_req;
        let mut i = if disc >= 0.0 {
            // 2P / (E + sqrt(.)) is the small root without cancellation.
            2.0 * p_req / (e + disc.sqrt())
        } else {
            e / (2.0 * r)
        };
        let (i_chg, i_dis) = (view.i_chg, view.i_dis);
        let i_clamped = i.clamp(-i_chg, i_dis);
        let limited = disc < 0.0 || i_clamped != i;
        i = i_clamped;

        let eta_c = self.params.coulombic_efficiency;
        let e_c0 = self.capacitor_energy_j(state);
        let v0 = state.polarisation_v;
        let decay = view.decay;
        state.polarisation_v = v0 * decay + self.r1_pack_ohm() * i * (1.0 - decay);
        let e_c1 = self.capacitor_energy_j(state);
        // Step average of V_1 is k V_0 + R1 (1 - k) I.
        let v1_avg = k * v0 + self.r1_pack_ohm() * (1.0 - k) * i;
        let q_ah = i * dt_s / 3600.0;
        let (chem, coul) = if i >= 0.0 {
            (ocv * i, 0.0)
        } else {
            (eta_c * ocv * i, (1.0 - eta_c) * ocv * -i)
        };
        let dsoc = if i >= 0.0 { -q_ah } else { -eta_c * q_ah } / self.params.capacity_ah;
        state.soc = (state.soc + dsoc).clamp(0.0, 1.0);
        let cap_power = (e_c1 - e_c0) / dt_s;
        let v_t = e - r * i;
        BatteryOutput {
            current_a: i,
            terminal_voltage_v: v_t,
            soc: state.soc,
            terminal_power_w: v_t * i,
            chemical_power_w: chem,
            ohmic_loss_w: self.r0_pack_ohm() * i * i,
            polarisation_loss_w: i * v1_avg - cap_power,
            coulombic_loss_w: coul,
            capacitor_power_w: cap_power,
            limited,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pack() -> Battery {
        Battery::new(BatteryParams::default()).unwrap()
    }

    #[test]
    fn pack_voltage_and_energy() {
        let b = pack();
        assert!((b.ocv_pack_v(1.0) - 84.0).abs() < 1e-9);
        assert!((b.ocv_pack_v(0.0) - 60.0).abs() < 1e-9);
        assert!((b.ocv_pack_v(0.55) - 20.0 * 0.5 * (3.74 + 3.81)).abs() < 1e-9);
        assert!((b.r0_pack_ohm() - 0.04).abs() < 1e-12);
    }

    #[test]
    fn coulomb_counting_eq_24() {
        let b = pack();
        let mut s = BatteryState {
            soc: 0.8,
            polarisation_v: 0.0,
        };
        // 20 A for 360 s is 2 Ah, a tenth of 20 Ah. Ask for the power that gives ~20 A.
        for _ in 0..3600 {
            let e = b.ocv_pack_v(s.soc) - s.polarisation_v - 0.04 * 20.0;
            let o = b.step_power(&mut s, e * 20.0, 0.1);
            assert!((o.current_a - 20.0).abs() < 0.2, "{}", o.current_a);
        }
        assert!((s.soc - 0.7).abs() < 1e-3, "{}", s.soc);
        // Charging at the same current for the same time returns only 99 % of it.
        let mut s = BatteryState {
            soc: 0.5,
            polarisation_v: 0.0,
        };
        let mut charge_ah = 0.0;
        for _ in 0..3600 {
            let o = b.step_power(&mut s, -1500.0, 0.1);
            charge_ah += -o.current_a * 0.1 / 3600.0;
        }
        assert!((s.soc - (0.5 + 0.99 * charge_ah / 20.0)).abs() < 1e-9);
    }

    #[test]
    fn quadratic_current_for_power() {
        let b = pack();
        let mut s = BatteryState {
            soc: 0.5,
            polarisation_v: 0.0,
        };
        // E = 74.8 V, R0 = 0.04 ohm: I = (74.8 - sqrt(74.8^2 - 4 * 0.04 * 10000)) / 0.08 = 144.9 A.
        let o = b.step_power(&mut s, 10_000.0, 1e-6);
        let i = (74.8 - (74.8f64 * 74.8 - 1600.0).sqrt()) / 0.08;
        assert!((o.current_a - i).abs() < 1e-3, "{}", o.current_a);
        assert!((i - 144.9).abs() < 0.1);
        assert!((o.terminal_power_w - 10_000.0).abs() < 1e-6);
        assert!(!o.limited);
    }

    #[test]
    fn voltage_window_limits_power() {
        let b = pack();
        // SoC 0.05: OCV 67 V, floor 60 V: I <= 7 / 0.04 = 175 A, P <= 60 * 175 = 10.5 kW.
        let s = BatteryState {
            soc: 0.05,
            polarisation_v: 0.0,
        };
        let (p_dis, _) = b.power_limits_w(&s, 1e-6);
        assert!((p_dis - 60.0 * 175.0).abs() < 1.0, "{p_dis}");
        let mut s2 = s.clone();
        let o = b.step_power(&mut s2, 20_000.0, 1e-3);
        assert!(o.limited && o.terminal_voltage_v >= 60.0 - 1e-6);
        // Full pack: the 4.2 V ceiling leaves no room to charge.
        let full = BatteryState::default();
        assert_eq!(b.power_limits_w(&full, 1e-3).1, 0.0);
    }

    #[test]
    fn polarisation_relaxes_with_r1_c1() {
        let b = pack();
        let mut s = BatteryState {
            soc: 0.6,
            polarisation_v: 2.0,
        };
        // tau = R1 C1 = 0.02 ohm * 1000 F = 20 s.
        for _ in 0..200 {
            b.step_power(&mut s, 0.0, 0.1);
        }
        assert!((s.polarisation_v - 2.0 * (-1.0f64).exp()).abs() < 1e-9);
    }

    #[test]
    fn energy_identity_and_converter() {
        let b = pack();
        let mut s = BatteryState {
            soc: 0.7,
            polarisation_v: 0.0,
        };
        let (mut chem, mut term, mut loss) = (0.0, 0.0, 0.0);
        let c0 = b.capacitor_energy_j(&s);
        for k in 0..20_000 {
            let p = if (k / 2000) % 2 == 0 {
                15_000.0
            } else {
                -6_000.0
            };
            let o = b.step_power(&mut s, p, 1e-3);
            chem += o.chemical_power_w * 1e-3;
            term += o.terminal_power_w * 1e-3;
            loss += (o.ohmic_loss_w + o.polarisation_loss_w + o.coulombic_loss_w) * 1e-3;
            assert!(o.polarisation_loss_w >= -1e-9);
        }
        let stored = b.capacitor_energy_j(&s) - c0;
        assert!((chem - term - loss - stored).abs() < 1e-6 * chem.abs());
        assert!((b.terminal_power_for_link_w(9700.0) - 10_000.0).abs() < 1e-9);
        assert!((b.terminal_power_for_link_w(-10_000.0) + 9700.0).abs() < 1e-9);
    }
}
