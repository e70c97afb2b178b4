//! `PowerSplitController`: the rule-based ("original") control strategy of the dual-planetary
//! power-split hybrid bus, plus the paper's anti-jerk torque changing rate limitation (TCRL,
//! section 5.3).
//!
//! Discrete time: the controller samples its inputs at `t0 + k * sample_time` (t0 = the time of
//! the first step) and holds its outputs in between, like `Driver`.
//!
//! # Conventions
//! Source torques are motor torques (positive accelerates the shaft forwards), the convention of
//! `components::planetary`: MG1 cranking the engine is `T_g > 0`, MG1 reacting a driving engine
//! is `T_g < 0`, regeneration is `T_m < 0`. In quasi-steady operation the carrier balance is
//! `T_e + (1 + k1) T_g = tau_c` (`tau_c` the speed loop's net carrier torque) and the ring
//! receives `(1 + k2) T_m - k1 T_g`; the wheel demand `T_w` is met by
//! `T_m = (T_w / i0 + k1 T_g) / (1 + k2)` ("MG2 fills the rest").
//!
//! # Mode rules (one transition per sample)
//! - 0 stop: `v <= 0.05 m/s` and no drive demand: everything off, the mechanical brakes hold with
//!   `max(-T_w, hold_brake_torque)`.
//! - 1 EV: MG2 alone while `T_w <= ev_max_wheel_torque`, `v <= ev_max_speed`,
//!   `SoC > soc_engine_on` and `T_w` within MG2's envelope at the wheels.
//! - 2 engine start: otherwise, from EV/stop. MG1 cranks the carrier (speed loop towards
//!   `idle_speed`, MG1 torque within `[0, crank_torque]`); no fuel below `start_fuel_speed`, then
//!   the fuel that holds zero brake torque; complete at 95 % of `idle_speed`, into EVT-S or EVT-E.
//! - 3 EVT-S (`T_w >= evts_wheel_torque`): engine at `evts_load_fraction` of full load, speed
//!   target `evts_engine_speed`.
//! - 4 EVT-E (below `evte_wheel_torque`, hysteresis): engine at `evte_engine_torque` less
//!   `evte_soc_gain (SoC - soc_target)` (charge sustaining, within zero and full load), speed
//!   target `evte_engine_speed`. In 3 and 4 MG1 runs a PI loop on the engine speed,
//!   `T_g = (-T_e + tau_c) / (1 + k1)`, `tau_c = Kp e + I` (conditional integration), and MG2
//!   fills the rest.
//! - 5 regenerative braking (`T_w < -regen_entry_wheel_torque` while moving, until `T_w` exceeds
//!   `+regen_entry_wheel_torque`): fuel cut; MG2 generates up to its envelope (none at
//!   `SoC >= soc_regen_max`), the brake pressure takes the rest; a still turning engine is pulled
//!   down by MG1 with `mg1_stop_torque`. Smaller decelerating demands are served by MG2 in EV and
//!   EVT: without this band the driver's trim around zero during a cruise toggled braking and
//!   stopped and restarted the engine every second.
//! - 6 engine stop: the demand fell (`T_w < engine_stop_wheel_torque`, `v < engine_stop_speed`,
//!   `SoC >= soc_engine_off`) or the bus stopped: fuel cut, MG1 pulls the engine down, MG2 serves
//!   the demand; at `engine_speed <= engine_stopped_speed` on to EV/stop/start. An engine that is
//!   still turning in 5 or 6 and is needed again (the EV conditions fail) goes back to 2.
//!
//! Standing (modes 0 and 6) the brakes also hold against what the machines still apply at the
//! wheels.
//!
//! The original strategy switches the requested torques in one sample at every transition, which
//! is what produces the jerk peaks of the paper's Table 3.
//!
//! # TCRL
//! With `c_i` the coefficients of eqs. 17-19 (`components::planetary`), a request change
//! `dT_i` within one sample has the relative torque changing rate `U_i = c_i dT_i / Ts`, and by
//! eq. 16 the ring jerk is bounded by `sum |U_i| / LHS`. The corridor is computed online per
//! sample: the budget `U_tot = target_jerk i0 / R_t LHS` is shared in proportion to the
//! requested `|U_i|` (equal shares when nothing changes), `rate_i = w_i U_tot / c_i` [N m/s], and
//! each command moves by at most `rate_i Ts` towards its request. Proportional sharing scales all
//! three changes by one factor, so the linear relations between the sources (carrier balance,
//! "MG2 fills the rest") hold along the ramp and the three arrive together. TCRL is active while
//! `|jerk| > jerk_threshold` (or, with `tcrl_predictive`, the jerk bound of the requested changes
//! exceeds it) and for `tcrl_hold_time` after. The brake pressure is not limited and is computed
//! from the unlimited MG2 request, so a ramping MG2 is not back-filled by the brakes.

use crate::components::diesel_mve::DieselMve;
use crate::components::mg_table::MgTable;
use crate::components::planetary::{PowerSplit, PowerSplitParams, TorqueRates};
use crate::fmi2::generated::power_split_controller::{v, INFO};
use crate::fmi2::vars::{ModelInfo, Store};
use crate::model::{Log, Model, Resources, SampleClock, StepError};
use serde::{Deserialize, Serialize};

/// Below this speed [m/s] the bus counts as standing.
pub const STOP_SPEED_M_S: f64 = 0.05;
/// The engine start is complete at this fraction of the idle speed.
pub const START_COMPLETE_FRACTION: f64 = 0.95;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    Stop = 0,
    Ev = 1,
    EngineStart = 2,
    EvtS = 3,
    EvtE = 4,
    RegenBraking = 5,
    EngineStop = 6,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Stop => "stop",
            Mode::Ev => "EV",
            Mode::EngineStart => "engine start",
            Mode::EvtS => "EVT-S",
            Mode::EvtE => "EVT-E",
            Mode::RegenBraking => "regenerative braking",
            Mode::EngineStop => "engine stop",
        }
    }
    fn speed_loop(self) -> bool {
        matches!(self, Mode::EngineStart | Mode::EvtS | Mode::EvtE)
    }
}

/// The three source torques (engine, MG1, MG2), N m, or per-source values of another quantity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sources {
    pub engine: f64,
    pub mg1: f64,
    pub mg2: f64,
}

impl Sources {
    fn get(&self, i: usize) -> f64 {
        [self.engine, self.mg1, self.mg2][i]
    }
    fn from_fn(f: impl Fn(usize) -> f64) -> Sources {
        Sources {
            engine: f(0),
            mg1: f(1),
            mg2: f(2),
        }
    }
}

#[derive(Clone, Debug)]
pub struct Params {
    pub sample_time_s: f64,
    pub split: PowerSplit,
    pub brake_gain_n_m_pa: f64,
    pub hold_brake_torque_n_m: f64,
    pub soc_engine_on: f64,
    pub soc_engine_off: f64,
    pub soc_regen_max: f64,
    pub ev_max_wheel_torque_n_m: f64,
    pub ev_max_speed_m_s: f64,
    pub engine_stop_wheel_torque_n_m: f64,
    pub engine_stop_speed_m_s: f64,
    pub evts_wheel_torque_n_m: f64,
    pub evte_wheel_torque_n_m: f64,
    pub evts_engine_speed_rad_s: f64,
    pub evts_load_fraction: f64,
    pub evte_engine_speed_rad_s: f64,
    pub evte_engine_torque_n_m: f64,
    pub soc_target: f64,
    pub evte_soc_gain_n_m: f64,
    pub idle_speed_rad_s: f64,
    pub start_fuel_speed_rad_s: f64,
    pub crank_torque_n_m: f64,
    pub mg1_stop_torque_n_m: f64,
    pub engine_stopped_speed_rad_s: f64,
    pub regen_entry_wheel_torque_n_m: f64,
    pub speed_kp: f64,
    pub speed_ki: f64,
    pub tcrl_enabled: bool,
    pub jerk_threshold_m_s3: f64,
    pub tcrl_target_jerk_m_s3: f64,
    pub tcrl_hold_time_s: f64,
    pub tcrl_predictive: bool,
}

impl Params {
    fn k1(&self) -> f64 {
        self.split.params.k1
    }
    fn k2(&self) -> f64 {
        self.split.params.k2
    }
    fn i0(&self) -> f64 {
        self.split.params.final_drive_ratio
    }
    /// |c_i| of eqs. 17-19 for (engine, MG1, MG2): |U_i| per N m/s.
    pub fn relative_rate_coefficients(&self) -> Sources {
        let u = self.split.relative_torque_rates(&TorqueRates {
            engine_n_m_s: 1.0,
            mg1_n_m_s: 1.0,
            mg2_n_m_s: 1.0,
            brake_n_m_s: 0.0,
        });
        Sources {
            engine: u.u3.abs(),
            mg1: u.u1.abs(),
            mg2: u.u2.abs(),
        }
    }
    /// Relative torque changing rate budget `sum |U_i|` for the target jerk.
    pub fn tcrl_budget(&self) -> f64 {
        self.tcrl_target_jerk_m_s3 * self.i0() / self.split.params.wheel_radius_m
            * self.split.jerk_lhs_coefficient()
    }
}

fn read_params(s: &Store, engine: &DieselMve) -> Result<Params, String> {
    let split = PowerSplit::new(PowerSplitParams {
        mass_kg: s[v::MASS_KG],
        wheel_radius_m: s[v::WHEEL_RADIUS_M],
        final_drive_ratio: s[v::FINAL_DRIVE_RATIO],
        k1: s[v::K1],
        k2: s[v::K2],
        ..PowerSplitParams::default()
    })?;
    let p = Params {
        sample_time_s: s[v::SAMPLE_TIME_S],
        split,
        brake_gain_n_m_pa: s[v::BRAKE_GAIN_N_M_PA],
        hold_brake_torque_n_m: s[v::HOLD_BRAKE_TORQUE_N_M],
        soc_engine_on: s[v::SOC_ENGINE_ON],
        soc_engine_off: s[v::SOC_ENGINE_OFF],
        soc_regen_max: s[v::SOC_REGEN_MAX],
        ev_max_wheel_torque_n_m: s[v::EV_MAX_WHEEL_TORQUE_N_M],
        ev_max_speed_m_s: s[v::EV_MAX_SPEED_M_S],
        engine_stop_wheel_torque_n_m: s[v::ENGINE_STOP_WHEEL_TORQUE_N_M],
        engine_stop_speed_m_s: s[v::ENGINE_STOP_SPEED_M_S],
        evts_wheel_torque_n_m: s[v::EVTS_WHEEL_TORQUE_N_M],
        evte_wheel_torque_n_m: s[v::EVTE_WHEEL_TORQUE_N_M],
        evts_engine_speed_rad_s: s[v::EVTS_ENGINE_SPEED_RAD_S],
        evts_load_fraction: s[v::EVTS_LOAD_FRACTION],
        evte_engine_speed_rad_s: s[v::EVTE_ENGINE_SPEED_RAD_S],
        evte_engine_torque_n_m: s[v::EVTE_ENGINE_TORQUE_N_M],
        soc_target: s[v::SOC_TARGET],
        evte_soc_gain_n_m: s[v::EVTE_SOC_GAIN_N_M],
        idle_speed_rad_s: s[v::IDLE_SPEED_RAD_S],
        start_fuel_speed_rad_s: s[v::START_FUEL_SPEED_RAD_S],
        crank_torque_n_m: s[v::CRANK_TORQUE_N_M],
        mg1_stop_torque_n_m: s[v::MG1_STOP_TORQUE_N_M],
        engine_stopped_speed_rad_s: s[v::ENGINE_STOPPED_SPEED_RAD_S],
        regen_entry_wheel_torque_n_m: s[v::REGEN_ENTRY_WHEEL_TORQUE_N_M],
        speed_kp: s[v::SPEED_KP_N_M_S_RAD],
        speed_ki: s[v::SPEED_KI_N_M_RAD],
        tcrl_enabled: s[v::TCRL_ENABLED],
        jerk_threshold_m_s3: s[v::JERK_THRESHOLD_M_S3],
        tcrl_target_jerk_m_s3: s[v::TCRL_TARGET_JERK_M_S3],
        tcrl_hold_time_s: s[v::TCRL_HOLD_TIME_S],
        tcrl_predictive: s[v::TCRL_PREDICTIVE],
    };
    let positive = [
        ("sample_time", p.sample_time_s),
        ("brake_gain", p.brake_gain_n_m_pa),
        ("tcrl_target_jerk", p.tcrl_target_jerk_m_s3),
        ("idle_speed", p.idle_speed_rad_s),
    ];
    for (n, x) in positive {
        if !(x.is_finite() && x > 0.0) {
            return Err(format!("parameter {n} must be positive, got {x}"));
        }
    }
    let nonneg = [
        ("hold_brake_torque", p.hold_brake_torque_n_m),
        ("crank_torque", p.crank_torque_n_m),
        ("mg1_stop_torque", p.mg1_stop_torque_n_m),
        ("engine_stopped_speed", p.engine_stopped_speed_rad_s),
        ("regen_entry_wheel_torque", p.regen_entry_wheel_torque_n_m),
        ("speed_kp", p.speed_kp),
        ("speed_ki", p.speed_ki),
        ("jerk_threshold", p.jerk_threshold_m_s3),
        ("tcrl_hold_time", p.tcrl_hold_time_s),
        ("evte_engine_torque", p.evte_engine_torque_n_m),
        ("evte_soc_gain", p.evte_soc_gain_n_m),
    ];
    for (n, x) in nonneg {
        if !(x.is_finite() && x >= 0.0) {
            return Err(format!("parameter {n} must be >= 0, got {x}"));
        }
    }
    let ordered = |lo: (&str, f64), hi: (&str, f64)| {
        if lo.1 <= hi.1 {
            Ok(())
        } else {
            Err(format!(
                "parameter {} ({}) must not exceed {} ({})",
                lo.0, lo.1, hi.0, hi.1
            ))
        }
    };
    ordered(
        ("soc_engine_on", p.soc_engine_on),
        ("soc_engine_off", p.soc_engine_off),
    )?;
    ordered(
        ("engine_stop_wheel_torque", p.engine_stop_wheel_torque_n_m),
        ("ev_max_wheel_torque", p.ev_max_wheel_torque_n_m),
    )?;
    ordered(
        ("engine_stop_speed", p.engine_stop_speed_m_s),
        ("ev_max_speed", p.ev_max_speed_m_s),
    )?;
    ordered(
        ("evte_wheel_torque", p.evte_wheel_torque_n_m),
        ("evts_wheel_torque", p.evts_wheel_torque_n_m),
    )?;
    let e = &engine.params;
    ordered(
        ("the diesel's firing speed", e.firing_speed_rad_s),
        ("start_fuel_speed", p.start_fuel_speed_rad_s),
    )?;
    ordered(
        ("start_fuel_speed", p.start_fuel_speed_rad_s),
        (
            "95 % of idle_speed",
            START_COMPLETE_FRACTION * p.idle_speed_rad_s,
        ),
    )?;
    for (n, w) in [
        ("evts_engine_speed", p.evts_engine_speed_rad_s),
        ("evte_engine_speed", p.evte_engine_speed_rad_s),
    ] {
        ordered(("idle_speed", p.idle_speed_rad_s), (n, w))?;
        ordered((n, w), ("the diesel's maximum speed", e.max_speed_rad_s))?;
    }
    Ok(p)
}

/// Sampled inputs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inputs {
    pub wheel_torque_demand_n_m: f64,
    pub vehicle_speed_m_s: f64,
    pub engine_speed_rad_s: f64,
    pub mg1_speed_rad_s: f64,
    pub mg2_speed_rad_s: f64,
    pub soc: f64,
    pub jerk_m_s3: f64,
}

fn read_inputs(s: &Store) -> Inputs {
    let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
    Inputs {
        wheel_torque_demand_n_m: finite(s[v::WHEEL_TORQUE_DEMAND_N_M]),
        vehicle_speed_m_s: finite(s[v::VEHICLE_SPEED_M_S]),
        engine_speed_rad_s: finite(s[v::ENGINE_SPEED_RAD_S]),
        mg1_speed_rad_s: finite(s[v::MG1_SPEED_RAD_S]),
        mg2_speed_rad_s: finite(s[v::MG2_SPEED_RAD_S]),
        soc: finite(s[v::BATTERY_SOC]),
        jerk_m_s3: finite(s[v::JERK_M_S3]),
    }
}

/// State carried from sample to sample (part of the FMU state).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CtlState {
    pub mode: Mode,
    /// Integral part of the engine speed loop's carrier torque [N m].
    pub integral_n_m: f64,
    /// Source torque commands of the last sample (after rate limiting).
    pub command: Sources,
    /// TCRL stays active up to this time (None: never activated).
    pub tcrl_until_s: Option<f64>,
    /// Friction brake torque commanded at the last sample [N m].
    #[serde(default)]
    pub brake_n_m: f64,
}

impl Default for CtlState {
    fn default() -> Self {
        CtlState {
            mode: Mode::Stop,
            integral_n_m: 0.0,
            command: Sources::default(),
            tcrl_until_s: None,
            brake_n_m: 0.0,
        }
    }
}

/// Outputs of one sample (held until the next).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Outputs {
    pub fuel_rate_kg_s: f64,
    pub mg1_load: f64,
    pub mg2_load: f64,
    pub brake_pressure_pa: f64,
    pub mode: i32,
    pub tcrl_active: bool,
    pub demand: Sources,
    pub command: Sources,
    pub rate_limit_n_m_s: Sources,
    pub predicted_jerk_m_s3: f64,
    pub engine_speed_target_rad_s: f64,
}

/// Load signal that makes a table machine give `torque` at `speed`.
pub fn load_for(mg: &MgTable, speed_rad_s: f64, torque_n_m: f64) -> f64 {
    let env = if torque_n_m >= 0.0 {
        mg.max_torque_n_m(speed_rad_s)
    } else {
        -mg.min_torque_n_m(speed_rad_s)
    };
    if env <= 0.0 {
        return 0.0;
    }
    (torque_n_m / env).clamp(-1.0, 1.0)
}

/// The pure control law: parameters and the machines' tables.
pub struct Controller<'a> {
    pub p: &'a Params,
    pub engine: &'a DieselMve,
    pub mg1: &'a MgTable,
    pub mg2: &'a MgTable,
}

impl Controller<'_> {
    /// MG2's motoring envelope at the wheels.
    pub fn mg2_wheel_envelope_n_m(&self, u: &Inputs) -> f64 {
        self.mg2.max_torque_n_m(u.mg2_speed_rad_s) * (1.0 + self.p.k2()) * self.p.i0()
    }

    /// EVT-E's engine torque request before the full-load limit: the efficient point, less
    /// what keeps the state of charge at its target. At a fixed torque every EVT-E stretch
    /// charges the battery with what the demand leaves (on the city cycle the SoC climbed from
    /// 0.60 to 0.89); with the proportional correction the SoC settles near the target, a
    /// little above it where the cycle's regeneration must be spent. The SoC moves by parts per
    /// million per sample, so the correction adds no jerk.
    pub fn evte_engine_torque_n_m(&self, soc: f64) -> f64 {
        let p = self.p;
        (p.evte_engine_torque_n_m - p.evte_soc_gain_n_m * (soc - p.soc_target)).max(0.0)
    }

    fn engine_needed(&self, u: &Inputs) -> bool {
        let p = self.p;
        let d = u.wheel_torque_demand_n_m;
        d > p.ev_max_wheel_torque_n_m
            || u.vehicle_speed_m_s > p.ev_max_speed_m_s
            || u.soc <= p.soc_engine_on
            || d > self.mg2_wheel_envelope_n_m(u)
    }

    fn engine_may_stop(&self, u: &Inputs) -> bool {
        let p = self.p;
        u.wheel_torque_demand_n_m < p.engine_stop_wheel_torque_n_m
            && u.vehicle_speed_m_s < p.engine_stop_speed_m_s
            && u.soc >= p.soc_engine_off
    }

    /// The mode of this sample from the mode of the last one.
    pub fn next_mode(&self, m: Mode, u: &Inputs) -> Mode {
        let p = self.p;
        let d = u.wheel_torque_demand_n_m;
        let moving = u.vehicle_speed_m_s > STOP_SPEED_M_S;
        // Hysteresis: braking starts below -regen_entry_wheel_torque and lasts until the demand
        // exceeds +regen_entry_wheel_torque (the driver's trim around a gentle deceleration must
        // not toggle the engine).
        let entry = p.regen_entry_wheel_torque_n_m;
        let braking = moving && (d < -entry || (m == Mode::RegenBraking && d < entry));
        let standing = !moving && d <= 0.0;
        let turning = u.engine_speed_rad_s > p.engine_stopped_speed_rad_s;
        let engine_off = || {
            if braking {
                Mode::RegenBraking
            } else if standing {
                Mode::Stop
            } else if self.engine_needed(u) {
                Mode::EngineStart
            } else {
                Mode::Ev
            }
        };
        let evt = |current: Mode| {
            if d >= p.evts_wheel_torque_n_m {
                Mode::EvtS
            } else if d < p.evte_wheel_torque_n_m {
                Mode::EvtE
            } else {
                current
            }
        };
        match m {
            Mode::Stop | Mode::Ev => engine_off(),
            Mode::RegenBraking | Mode::EngineStop => {
                if braking {
                    Mode::RegenBraking
                } else if turning && !standing && self.engine_needed(u) {
                    // The engine is still spinning down and is wanted again: bring it back to
                    // idle rather than stopping it only to crank it a second later.
                    Mode::EngineStart
                } else if turning {
                    Mode::EngineStop
                } else {
                    engine_off()
                }
            }
            Mode::EngineStart => {
                if braking {
                    Mode::RegenBraking
                } else if standing {
                    Mode::EngineStop
                } else if u.engine_speed_rad_s >= START_COMPLETE_FRACTION * p.idle_speed_rad_s {
                    evt(Mode::EvtE)
                } else {
                    Mode::EngineStart
                }
            }
            Mode::EvtS | Mode::EvtE => {
                if braking {
                    Mode::RegenBraking
                } else if standing || self.engine_may_stop(u) {
                    Mode::EngineStop
                } else {
                    evt(m)
                }
            }
        }
    }

    /// Mode for a controller that starts (initialization) with these inputs.
    pub fn initial_mode(&self, u: &Inputs) -> Mode {
        let p = self.p;
        if u.engine_speed_rad_s >= START_COMPLETE_FRACTION * p.idle_speed_rad_s {
            self.next_mode(Mode::EngineStart, u)
        } else if u.engine_speed_rad_s > p.engine_stopped_speed_rad_s {
            self.next_mode(Mode::EngineStop, u)
        } else {
            self.next_mode(Mode::Stop, u)
        }
    }

    fn mg1_clamp(&self, u: &Inputs, t: f64) -> f64 {
        t.clamp(
            self.mg1.min_torque_n_m(u.mg1_speed_rad_s),
            self.mg1.max_torque_n_m(u.mg1_speed_rad_s),
        )
    }

    /// MG2 torque that gives the ring torque `ring_n_m` together with MG1's reaction, clamped to
    /// MG2's envelope, and the unclamped value.
    fn mg2_fill(&self, u: &Inputs, ring_n_m: f64, mg1: f64) -> (f64, f64) {
        let t = (ring_n_m + self.p.k1() * mg1) / (1.0 + self.p.k2());
        let w = u.mg2_speed_rad_s;
        (
            t.clamp(self.mg2.min_torque_n_m(w), self.mg2.max_torque_n_m(w)),
            t,
        )
    }

    /// One sample at time `t_s`: the new state and the outputs.
    pub fn sample(&self, st: &CtlState, u: &Inputs, t_s: f64) -> (CtlState, Outputs) {
        let p = self.p;
        let (k1, k2, i0) = (p.k1(), p.k2(), p.i0());
        let mode = self.next_mode(st.mode, u);
        let d = u.wheel_torque_demand_n_m;
        let we = u.engine_speed_rad_s;
        let turning = we > p.engine_stopped_speed_rad_s;
        let standing = u.vehicle_speed_m_s <= STOP_SPEED_M_S && d <= 0.0;
        let drive_ring = d.max(0.0) / i0;
        // EV and EVT serve the small decelerating demands below the regen entry with MG2 (none
        // when the pack is full: the bus coasts).
        let served_ring = if u.soc < p.soc_regen_max {
            d / i0
        } else {
            drive_ring
        };
        let stop_mg1 = if turning {
            self.mg1_clamp(u, -p.mg1_stop_torque_n_m)
        } else {
            0.0
        };
        let mut integral = if mode.speed_loop() && st.mode.speed_loop() {
            st.integral_n_m
        } else {
            0.0
        };
        // Requests of the mode rules.
        let mut req = Sources::default();
        let mut brake_n_m = 0.0;
        let mut target = 0.0;
        // Speed loop: (error, unsaturated carrier torque) when it runs.
        let mut loop_out: Option<(f64, f64)> = None;
        match mode {
            Mode::Stop => {
                brake_n_m = (-d).max(p.hold_brake_torque_n_m);
            }
            Mode::Ev => {
                req.mg2 = self.mg2_fill(u, served_ring, 0.0).0;
            }
            Mode::EngineStart | Mode::EvtS | Mode::EvtE => {
                let (te, w_t) = match mode {
                    Mode::EngineStart => (0.0, p.idle_speed_rad_s),
                    Mode::EvtS => (
                        p.evts_load_fraction * self.engine.max_brake_torque_n_m(we),
                        p.evts_engine_speed_rad_s,
                    ),
                    _ => (
                        self.evte_engine_torque_n_m(u.soc)
                            .min(self.engine.max_brake_torque_n_m(we))
                            .max(0.0),
                        p.evte_engine_speed_rad_s,
                    ),
                };
                target = w_t;
                let e = w_t - we;
                let tau = p.speed_kp * e + integral;
                loop_out = Some((e, tau));
                let tau_used = if mode == Mode::EngineStart {
                    tau.clamp(0.0, (1.0 + k1) * p.crank_torque_n_m)
                } else {
                    tau
                };
                req.engine = te;
                req.mg1 = self.mg1_clamp(u, (-te + tau_used) / (1.0 + k1));
                req.mg2 = self.mg2_fill(u, served_ring, req.mg1).0;
            }
            Mode::RegenBraking => {
                req.mg1 = stop_mg1;
                let w = u.mg2_speed_rad_s;
                let (min2, max2) = (self.mg2.min_torque_n_m(w), self.mg2.max_torque_n_m(w));
                let (_, t) = self.mg2_fill(u, d / i0, req.mg1);
                let lower = if u.soc < p.soc_regen_max {
                    min2
                } else {
                    (k1 * req.mg1 / (1.0 + k2)).clamp(min2, 0.0)
                };
                req.mg2 = t.max(lower).min(max2);
                let electric_wheel = i0 * ((1.0 + k2) * req.mg2 - k1 * req.mg1);
                brake_n_m = (electric_wheel - d).max(0.0);
            }
            Mode::EngineStop => {
                req.mg1 = stop_mg1;
                req.mg2 = self.mg2_fill(u, drive_ring, req.mg1).0;
                if standing {
                    brake_n_m = (-d).max(p.hold_brake_torque_n_m);
                }
            }
        }

        // TCRL: corridor from the relative torque changing rates of the requested changes.
        let ts = p.sample_time_s;
        let c = p.relative_rate_coefficients();
        let prev = st.command;
        let du = Sources::from_fn(|i| (req.get(i) - prev.get(i)).abs() / ts * c.get(i));
        let sum_u = du.engine + du.mg1 + du.mg2;
        let lhs = p.split.jerk_lhs_coefficient();
        // Eq. 16's fourth term: the friction brake's torque rate acts on the vehicle directly,
        // j = -dT_b/dt / (m R_t). The paper neglects it; with a rigid driveline the hold brake
        // applied at the end of a stop is what dominates it here.
        let brake_jerk_per_n_m_s = 1.0 / (p.split.params.mass_kg * p.split.params.wheel_radius_m);
        let brake_rate = (brake_n_m - st.brake_n_m).abs() / ts;
        let predicted = p.split.vehicle_jerk_m_s3(sum_u / lhs) + brake_rate * brake_jerk_per_n_m_s;
        let budget = p.tcrl_budget();
        let rate_limit = Sources::from_fn(|i| {
            let share = if sum_u > 0.0 {
                du.get(i) / sum_u
            } else {
                1.0 / 3.0
            };
            share * budget / c.get(i)
        });
        let triggered = p.tcrl_enabled
            && (u.jerk_m_s3.abs() > p.jerk_threshold_m_s3
                || (p.tcrl_predictive && predicted > p.jerk_threshold_m_s3));
        let mut tcrl_until = st.tcrl_until_s;
        if triggered {
            tcrl_until = Some(t_s + p.tcrl_hold_time_s);
        }
        let tol = 1e-9 * t_s.abs().max(1.0);
        let active =
            p.tcrl_enabled && (triggered || tcrl_until.map(|h| t_s < h - tol).unwrap_or(false));
        let cmd = if active {
            Sources::from_fn(|i| {
                let step = rate_limit.get(i) * ts;
                prev.get(i) + (req.get(i) - prev.get(i)).clamp(-step, step)
            })
        } else {
            req
        };

        if active {
            let step = p.tcrl_target_jerk_m_s3 / brake_jerk_per_n_m_s * ts;
            brake_n_m = st.brake_n_m + (brake_n_m - st.brake_n_m).clamp(-step, step);
        }
        // Standing: the brakes also hold against what the machines still apply at the wheels
        // (a regenerative torque being ramped out by TCRL would otherwise reverse the bus).
        if standing && matches!(mode, Mode::Stop | Mode::EngineStop) {
            brake_n_m += (i0 * ((1.0 + k2) * cmd.mg2 - k1 * cmd.mg1)).abs();
        }

        // Speed loop integrator: conditional integration against the realized carrier torque.
        if let Some((e, tau)) = loop_out {
            let realized = cmd.engine + (1.0 + k1) * cmd.mg1;
            let excess = tau - realized;
            let saturated = excess.abs() > 1e-9 * tau.abs().max(1.0);
            if !(saturated && e * excess > 0.0) {
                integral += p.speed_ki * e * ts;
            }
        } else {
            integral = 0.0;
        }

        let fuel = match mode {
            Mode::EngineStart if we >= p.start_fuel_speed_rad_s => self
                .engine
                .fuel_for_brake_torque_kg_s(we, cmd.engine.max(0.0)),
            Mode::EngineStart => 0.0,
            Mode::EvtS | Mode::EvtE => self.engine.fuel_for_brake_torque_kg_s(we, cmd.engine),
            _ if cmd.engine > 0.0 => self.engine.fuel_for_brake_torque_kg_s(we, cmd.engine),
            _ => 0.0,
        };
        let out = Outputs {
            fuel_rate_kg_s: fuel,
            mg1_load: load_for(self.mg1, u.mg1_speed_rad_s, cmd.mg1),
            mg2_load: load_for(self.mg2, u.mg2_speed_rad_s, cmd.mg2),
            brake_pressure_pa: brake_n_m / p.brake_gain_n_m_pa,
            mode: mode as i32,
            tcrl_active: active,
            demand: req,
            command: cmd,
            rate_limit_n_m_s: rate_limit,
            predicted_jerk_m_s3: predicted,
            engine_speed_target_rad_s: target,
        };
        let state = CtlState {
            mode,
            integral_n_m: integral,
            command: cmd,
            tcrl_until_s: tcrl_until,
            brake_n_m,
        };
        (state, out)
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PowerSplitController {
    engine: DieselMve,
    mg1: MgTable,
    mg2: MgTable,
    state: CtlState,
    held: Outputs,
    /// Time of sample 0 (set by the first step) and the index of the next sample.
    clock: SampleClock,
}

impl PowerSplitController {
    fn take_sample(&mut self, s: &Store, t_s: f64, log: &mut dyn Log) -> Result<(), String> {
        let p = read_params(s, &self.engine)?;
        let u = read_inputs(s);
        let c = Controller {
            p: &p,
            engine: &self.engine,
            mg1: &self.mg1,
            mg2: &self.mg2,
        };
        let (st, out) = c.sample(&self.state, &u, t_s);
        if st.mode != self.state.mode {
            log.event(&format!(
                "t = {t_s} s: mode {} -> {}",
                self.state.mode.name(),
                st.mode.name()
            ));
        }
        if out.tcrl_active != self.held.tcrl_active {
            log.event(&if out.tcrl_active {
                format!(
                    "t = {t_s} s: TCRL active (jerk {} m/s3, predicted {} m/s3)",
                    u.jerk_m_s3, out.predicted_jerk_m_s3
                )
            } else {
                format!("t = {t_s} s: TCRL released")
            });
        }
        self.state = st;
        self.held = out;
        Ok(())
    }
}

impl Model for PowerSplitController {
    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn documentation() -> &'static str {
        include_str!("../../modelDescription/PowerSplitController.html")
    }

    fn instantiate(_resources: &Resources) -> Result<Self, String> {
        Ok(PowerSplitController {
            engine: DieselMve::bus_default()?,
            mg1: MgTable::bus_mg1(),
            mg2: MgTable::bus_mg2(),
            state: CtlState::default(),
            held: Outputs::default(),
            clock: SampleClock::default(),
        })
    }

    fn initialize(&mut self, s: &mut Store, log: &mut dyn Log) -> Result<(), String> {
        let p = read_params(s, &self.engine)?;
        let u = read_inputs(s);
        let mode = Controller {
            p: &p,
            engine: &self.engine,
            mg1: &self.mg1,
            mg2: &self.mg2,
        }
        .initial_mode(&u);
        self.state = CtlState {
            mode,
            ..CtlState::default()
        };
        self.held = Outputs::default();
        self.clock.reset();
        // Sample 0, taken at t = 0 (the first step re-takes it if the experiment starts later).
        self.take_sample(s, 0.0, log)?;
        self.update_outputs(s, log);
        Ok(())
    }

    fn max_internal_step_s(&self, s: &Store) -> f64 {
        s[v::SAMPLE_TIME_S]
    }

    fn step(
        &mut self,
        s: &mut Store,
        time_s: f64,
        dt_s: f64,
        log: &mut dyn Log,
    ) -> Result<(), StepError> {
        let ts = s[v::SAMPLE_TIME_S];
        if self.clock.start(time_s) && time_s != 0.0 {
            self.take_sample(s, time_s, log).map_err(StepError::Error)?;
        }
        while let Some(tk) = self.clock.next_due(time_s + dt_s, ts) {
            self.take_sample(s, tk, log).map_err(StepError::Error)?;
        }
        Ok(())
    }

    fn update_outputs(&mut self, s: &mut Store, _log: &mut dyn Log) {
        let o = self.held;
        s[v::FUEL_RATE_COMMAND_KG_S] = o.fuel_rate_kg_s;
        s[v::MG1_LOAD] = o.mg1_load;
        s[v::MG2_LOAD] = o.mg2_load;
        s[v::BRAKE_PRESSURE_PA] = o.brake_pressure_pa;
        s[v::MODE] = o.mode;
        s[v::TCRL_ACTIVE] = o.tcrl_active;
        s[v::ENGINE_TORQUE_DEMAND_N_M] = o.demand.engine;
        s[v::MG1_TORQUE_DEMAND_N_M] = o.demand.mg1;
        s[v::MG2_TORQUE_DEMAND_N_M] = o.demand.mg2;
        s[v::ENGINE_TORQUE_COMMAND_N_M] = o.command.engine;
        s[v::MG1_TORQUE_COMMAND_N_M] = o.command.mg1;
        s[v::MG2_TORQUE_COMMAND_N_M] = o.command.mg2;
        s[v::ENGINE_RATE_LIMIT_N_M_S] = o.rate_limit_n_m_s.engine;
        s[v::MG1_RATE_LIMIT_N_M_S] = o.rate_limit_n_m_s.mg1;
        s[v::MG2_RATE_LIMIT_N_M_S] = o.rate_limit_n_m_s.mg2;
        s[v::PREDICTED_JERK_M_S3] = o.predicted_jerk_m_s3;
        s[v::ENGINE_SPEED_TARGET_RAD_S] = o.engine_speed_target_rad_s;
    }

    fn audit_scenarios() -> Vec<Vec<(&'static str, f64)>> {
        vec![
            vec![
                ("wheel_torque_demand", 8000.0),
                ("vehicle_speed", 5.0),
                ("engine_speed", 150.0),
                ("mg1_speed", 400.0),
                ("mg2_speed", 149.0),
                ("battery_soc", 0.6),
                ("jerk", 6.0),
                ("tcrl_enabled", 1.0),
            ],
            vec![("wheel_torque_demand", -3000.0), ("vehicle_speed", 5.0)],
        ]
    }
}

#[cfg(test)]
#[path = "power_split_controller_tests.rs"]
mod tests;
