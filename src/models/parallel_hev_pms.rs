//! `ParallelHevPms`: the rule-based power management of the parallel HEV (Eckert et al.,
//! sections 2 and 5, results section).
//!
//! The engine drives the front wheels through the 5-speed gearbox, the electric motors the rear
//! wheels, either two in-wheel motors or one motor through a differential. Rules, per step:
//! - propulsion (demand > 0, or 0 while moving): the motors alone while the demand is within
//!   their envelope at the wheels; above it the motors give their envelope and the engine the
//!   rest (eq. 9). The engine's wheel share becomes an engine torque by eq. 12 and a throttle by
//!   inverting the throttle map `T = T_ct + u (T_wot - T_ct)` at the engine speed;
//! - braking (demand < 0 while moving): the motors regenerate up to `regen_fraction` of their
//!   torque curve, the friction brakes give the rest; at rest the friction brakes hold;
//! - SoC latch: the battery stops propelling when SoC <= soc_min and resumes only when regen has
//!   brought it back to soc_min + soc_resume_delta (regen stays allowed while latched: it is
//!   how the SoC recovers);
//! - gears from the vehicle speed with upshift thresholds and downshifts `downshift_offset`
//!   below them; gear 1 at standstill when the engine propels; neutral while the engine is off;
//! - conventional configuration: never uses the motors, the engine idles at stops.
//!
//! Motor torques are shaft torques: eq. 10-11's division by the motor efficiency belongs to the
//! motor model (the DC motor component compensates its own losses), not to the request.

use crate::components::dc_motor::{DcMotor, DcMotorParams};
use crate::components::engine_map::EngineMap;
use crate::components::gearbox::GearboxParams;
use crate::fmi2::generated::parallel_hev_pms::{v, INFO, N_BOOLEAN, N_INTEGER, N_REAL};
use crate::fmi2::vars::{ModelInfo, Store};
use crate::model::{Log, Model, Resources, StepError};
use serde::{Deserialize, Serialize};

/// Below this speed [m/s] the vehicle counts as standing.
pub const STOP_SPEED_M_S: f64 = 0.05;
/// Slack on the SoC resume threshold (0.40 + 0.03 is 0.43000000000000005 in binary).
const SOC_TOL: f64 = 1e-9;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Configuration {
    Conventional,
    Differential,
    InWheel,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    Stop = 0,
    Ev = 1,
    EngineOnly = 2,
    Hybrid = 3,
    RegenBraking = 4,
    FrictionBraking = 5,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Stop => "stop",
            Mode::Ev => "EV",
            Mode::EngineOnly => "engine only",
            Mode::Hybrid => "hybrid",
            Mode::RegenBraking => "regenerative braking",
            Mode::FrictionBraking => "friction braking",
        }
    }
}

/// Discrete state: the scheduled gear (1..=5, what the speed schedule says) and the SoC latch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PmsState {
    pub scheduled_gear: usize,
    pub battery_disabled: bool,
}

#[derive(Clone, Debug)]
pub struct Params {
    pub configuration: Configuration,
    pub motor: DcMotor,
    pub wheel_radius_m: f64,
    pub gearbox: GearboxParams,
    /// Upshift speeds n -> n+1 for n = 1..4, m/s.
    pub upshift_m_s: [f64; 4],
    pub downshift_offset_m_s: f64,
    pub soc_min: f64,
    pub soc_resume_delta: f64,
}

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inputs {
    pub wheel_torque_demand_n_m: f64,
    pub speed_m_s: f64,
    pub soc: f64,
    pub engine_speed_rad_s: f64,
    pub gear: i32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    pub throttle: f64,
    pub gear_request: usize,
    pub motor_torque_n_m: f64,
    pub brake_torque_n_m: f64,
    pub engine_on: bool,
    pub mode: Mode,
    pub engine_torque_n_m: f64,
    pub motor_wheel_limit_n_m: f64,
    pub regen_wheel_limit_n_m: f64,
    pub battery_enabled: bool,
    pub state: PmsState,
}

const KMH_PER_M_S: f64 = 3.6;

fn read_params(s: &Store) -> Result<Params, String> {
    let configuration = match s[v::CONFIGURATION] {
        0 => Configuration::Conventional,
        1 => Configuration::Differential,
        2 => Configuration::InWheel,
        c => {
            return Err(format!(
                "parameter configuration must be 0 (conventional), 1 (differential) or 2 (in_wheel), got {c}"
            ))
        }
    };
    let mut motor = match s[v::MOTOR_VARIANT] {
        5 => DcMotorParams::kw5(),
        12 => DcMotorParams::kw12(),
        m => {
            return Err(format!(
                "parameter motor_variant must be 5 or 12 (kW), got {m}"
            ))
        }
    };
    motor.regen_fraction = s[v::REGEN_FRACTION];
    let motor = DcMotor::new(motor).map_err(|e| format!("parameter regen_fraction: {e}"))?;
    let gearbox = GearboxParams {
        differential_ratio: s[v::DIFFERENTIAL_RATIO],
        efficiency: s[v::ETA_TD],
        ..GearboxParams::default()
    };
    gearbox.validate()?;
    let up = [
        s[v::UPSHIFT_1_2_KM_H],
        s[v::UPSHIFT_2_3_KM_H],
        s[v::UPSHIFT_3_4_KM_H],
        s[v::UPSHIFT_4_5_KM_H],
    ];
    for i in 1..4 {
        if up[i] <= up[i - 1] {
            return Err(format!(
                "upshift speeds must increase: upshift_{}_{} = {} km/h <= upshift_{}_{} = {} km/h",
                i + 1,
                i + 2,
                up[i],
                i,
                i + 1,
                up[i - 1]
            ));
        }
    }
    let offset = s[v::DOWNSHIFT_OFFSET_KM_H];
    if !(offset >= 0.0 && offset < up[0]) {
        return Err(format!(
            "parameter downshift_offset ({offset} km/h) must be >= 0 and below upshift_1_2 ({} km/h)",
            up[0]
        ));
    }
    let r = s[v::WHEEL_RADIUS_M];
    if !(r.is_finite() && r > 0.0) {
        return Err(format!("parameter wheel_radius must be positive, got {r}"));
    }
    let soc_min = s[v::SOC_MIN];
    let delta = s[v::SOC_RESUME_DELTA];
    let soc_ok = (0.0..1.0).contains(&soc_min) && delta > 0.0 && soc_min + delta <= 1.0;
    if !soc_ok {
        return Err(format!(
            "parameters soc_min ({soc_min}) and soc_resume_delta ({delta}) need 0 <= soc_min, delta > 0 and soc_min + delta <= 1"
        ));
    }
    Ok(Params {
        configuration,
        motor,
        wheel_radius_m: r,
        gearbox,
        upshift_m_s: up.map(|x| x / KMH_PER_M_S),
        downshift_offset_m_s: offset / KMH_PER_M_S,
        soc_min,
        soc_resume_delta: delta,
    })
}

fn read_inputs(s: &Store) -> Inputs {
    Inputs {
        wheel_torque_demand_n_m: s[v::WHEEL_TORQUE_DEMAND_N_M],
        speed_m_s: s[v::VEHICLE_SPEED_M_S],
        soc: s[v::BATTERY_SOC],
        engine_speed_rad_s: s[v::ENGINE_SPEED_RAD_S],
        gear: s[v::GEAR],
    }
}

/// Throttle that makes the engine give `torque` at `speed`: the inverse of
/// `T = T_ct + u (T_wot - T_ct)`, clamped to 0..=1.
pub fn throttle_for(map: &EngineMap, speed_rad_s: f64, torque_n_m: f64) -> f64 {
    let tc = map.closed_throttle_torque_n_m(speed_rad_s);
    let span = map.wot_torque_n_m(speed_rad_s) - tc;
    if span <= 0.0 {
        return if torque_n_m > tc { 1.0 } else { 0.0 };
    }
    ((torque_n_m - tc) / span).clamp(0.0, 1.0)
}

impl Params {
    /// Gear the speed schedule gives, starting from gear `g`: up while at or above the upshift
    /// speed, down while below the upshift speed minus the offset. One call reaches the fixed
    /// point, so repeating it with the same speed changes nothing.
    pub fn schedule(&self, g: usize, speed_m_s: f64) -> usize {
        let mut g = g.clamp(1, 5);
        while g < 5 && speed_m_s >= self.upshift_m_s[g - 1] {
            g += 1;
        }
        while g > 1 && speed_m_s < self.upshift_m_s[g - 2] - self.downshift_offset_m_s {
            g -= 1;
        }
        g
    }

    /// (motoring envelope, regenerative limit) of the rear motors at the wheels, all motors
    /// together. In-wheel: 2 T(w_wheel). Differential: T(N_d w_wheel) N_d eta_td motoring,
    /// regen T_regen(N_d w_wheel) N_d / eta_td (power flows from the wheels to the motor).
    pub fn motor_wheel_limits_n_m(&self, speed_m_s: f64) -> (f64, f64) {
        let w = speed_m_s / self.wheel_radius_m;
        let m = &self.motor;
        let nd = self.gearbox.differential_ratio;
        let eta = self.gearbox.efficiency;
        match self.configuration {
            Configuration::Conventional => (0.0, 0.0),
            Configuration::InWheel => (2.0 * m.max_torque_n_m(w), 2.0 * m.regen_limit_n_m(w)),
            Configuration::Differential => (
                m.max_torque_n_m(w * nd) * nd * eta,
                m.regen_limit_n_m(w * nd) * nd / eta,
            ),
        }
    }

    /// Shaft torque per motor for a rear wheel torque `t_w` (eqs. 10-11 without the motor
    /// efficiency; the loss direction follows the power flow).
    pub fn motor_torque_for_wheel_n_m(&self, t_w: f64) -> f64 {
        let nd = self.gearbox.differential_ratio;
        let eta = self.gearbox.efficiency;
        match self.configuration {
            Configuration::Conventional => 0.0,
            Configuration::InWheel => t_w / 2.0,
            Configuration::Differential if t_w >= 0.0 => t_w / (nd * eta),
            Configuration::Differential => t_w * eta / nd,
        }
    }

    /// The rules. Pure: the new discrete state is part of the decision.
    pub fn decide(&self, map: &EngineMap, st: &PmsState, u: &Inputs) -> Decision {
        let ev_capable = self.configuration != Configuration::Conventional;
        let mut disabled = st.battery_disabled;
        if !disabled && u.soc <= self.soc_min {
            disabled = true;
        } else if disabled && u.soc >= self.soc_min + self.soc_resume_delta - SOC_TOL {
            disabled = false;
        }
        let battery_enabled = ev_capable && !disabled;
        let scheduled = self.schedule(st.scheduled_gear, u.speed_m_s);
        let state = PmsState {
            scheduled_gear: scheduled,
            battery_disabled: disabled,
        };
        let (drive_limit, regen_limit) = self.motor_wheel_limits_n_m(u.speed_m_s);
        let drive_limit = if battery_enabled { drive_limit } else { 0.0 };
        let demand = u.wheel_torque_demand_n_m;
        let stopped = u.speed_m_s.abs() < STOP_SPEED_M_S;
        let mut d = Decision {
            throttle: 0.0,
            gear_request: 0,
            motor_torque_n_m: 0.0,
            brake_torque_n_m: 0.0,
            engine_on: false,
            mode: Mode::Stop,
            engine_torque_n_m: 0.0,
            motor_wheel_limit_n_m: drive_limit,
            regen_wheel_limit_n_m: regen_limit,
            battery_enabled,
            state,
        };
        if demand > 0.0 || (demand == 0.0 && !stopped) {
            let motor_w = demand.min(drive_limit);
            let engine_w = demand - motor_w;
            d.motor_torque_n_m = self.motor_torque_for_wheel_n_m(motor_w);
            if engine_w > 0.0 || !ev_capable {
                d.engine_on = true;
                d.gear_request = scheduled;
                d.mode = if motor_w > 0.0 {
                    Mode::Hybrid
                } else {
                    Mode::EngineOnly
                };
                // The engaged gear, or the one being engaged (launch, shift).
                let g = if (1..=5).contains(&u.gear) {
                    u.gear as usize
                } else {
                    scheduled
                };
                let n = self.gearbox.overall_ratio(g) * self.gearbox.efficiency;
                d.engine_torque_n_m = engine_w / n;
                d.throttle = throttle_for(map, u.engine_speed_rad_s, d.engine_torque_n_m);
            } else {
                d.mode = Mode::Ev;
            }
        } else if stopped {
            // Standing: the friction brakes hold whatever the driver asks.
            d.brake_torque_n_m = -demand;
            d.engine_on = !ev_capable;
        } else {
            let regen_w = if ev_capable {
                (-demand).min(regen_limit)
            } else {
                0.0
            };
            d.motor_torque_n_m = self.motor_torque_for_wheel_n_m(-regen_w);
            d.brake_torque_n_m = -demand - regen_w;
            d.mode = if regen_w > 0.0 {
                Mode::RegenBraking
            } else {
                Mode::FrictionBraking
            };
            // An engine-only vehicle (conventional, or latched battery) keeps its engine running
            // while it rolls; a hybrid with a usable battery switches it off.
            d.engine_on = !battery_enabled;
            if d.engine_on {
                d.gear_request = scheduled;
            }
        }
        d
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ParallelHevPms {
    map: EngineMap,
    state: PmsState,
    last_mode: Option<Mode>,
    /// The decision of the last sample: a sampled controller holds its outputs between samples
    /// (no direct feedthrough when the host sets new inputs).
    held: Option<Decision>,
    /// The parameters as read at initialization (none is tunable, so they cannot change
    /// afterwards); absent after deserialization, when they are read from the store again.
    #[serde(skip)]
    params: Option<Params>,
}

impl ParallelHevPms {
    /// The rules applied to the present inputs (the parameters were validated at
    /// initialization; they are fixed afterwards).
    fn decide(&self, s: &Store) -> Result<Decision, String> {
        let inputs = read_inputs(s);
        match &self.params {
            Some(p) => Ok(p.decide(&self.map, &self.state, &inputs)),
            None => Ok(read_params(s)?.decide(&self.map, &self.state, &inputs)),
        }
    }
}

impl Model for ParallelHevPms {
    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn documentation() -> &'static str {
        include_str!("../../modelDescription/ParallelHevPms.html")
    }

    fn instantiate(_resources: &Resources) -> Result<Self, String> {
        Ok(ParallelHevPms {
            map: EngineMap::geo_metro_1l()?,
            state: PmsState {
                scheduled_gear: 1,
                battery_disabled: false,
            },
            last_mode: None,
            held: None,
            params: None,
        })
    }

    fn initialize(&mut self, s: &mut Store, log: &mut dyn Log) -> Result<(), String> {
        let p = read_params(s)?;
        let u = read_inputs(s);
        self.state = PmsState {
            scheduled_gear: p.schedule(1, u.speed_m_s),
            battery_disabled: u.soc <= p.soc_min,
        };
        self.last_mode = None;
        self.params = Some(p);
        self.held = Some(self.decide(s)?);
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
        let d = self.decide(s).map_err(StepError::Error)?;
        let t = time_s + dt_s;
        if d.state.scheduled_gear != self.state.scheduled_gear {
            log.event(&format!(
                "t = {t} s: gear schedule {} -> {}",
                self.state.scheduled_gear, d.state.scheduled_gear
            ));
        }
        if d.state.battery_disabled != self.state.battery_disabled {
            log.event(&if d.state.battery_disabled {
                format!("t = {t} s: battery disabled (SoC at the lower limit)")
            } else {
                format!("t = {t} s: battery enabled again (SoC recovered by regeneration)")
            });
        }
        if self.last_mode != Some(d.mode) {
            log.event(&format!("t = {t} s: mode {}", d.mode.name()));
            self.last_mode = Some(d.mode);
        }
        self.state = d.state.clone();
        self.held = Some(d);
        Ok(())
    }

    fn update_outputs(&mut self, s: &mut Store, _log: &mut dyn Log) {
        let Some(d) = self.held.clone() else {
            return;
        };
        // One size test for the writes below instead of a bounds check per output.
        s.assert_sizes(N_REAL, N_INTEGER, N_BOOLEAN);
        s[v::THROTTLE] = d.throttle;
        s[v::GEAR_REQUEST] = d.gear_request as i32;
        s[v::MOTOR_TORQUE_REQUEST_N_M] = d.motor_torque_n_m;
        s[v::BRAKE_TORQUE_REQUEST_N_M] = d.brake_torque_n_m;
        s[v::ENGINE_ON] = d.engine_on;
        s[v::MODE] = d.mode as i32;
        s[v::ENGINE_TORQUE_REQUEST_N_M] = d.engine_torque_n_m;
        s[v::MOTOR_WHEEL_TORQUE_LIMIT_N_M] = d.motor_wheel_limit_n_m;
        s[v::REGEN_WHEEL_TORQUE_LIMIT_N_M] = d.regen_wheel_limit_n_m;
        s[v::BATTERY_ENABLED] = d.battery_enabled;
    }

    fn audit_scenarios() -> Vec<Vec<(&'static str, f64)>> {
        vec![vec![
            ("wheel_torque_demand", 800.0),
            ("vehicle_speed", 5.0),
            ("battery_soc", 0.8),
            ("engine_speed", 200.0),
            ("gear", 1.0),
        ]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::NullLog;

    fn store(cfg: i32, variant: i32) -> Store {
        let mut s = Store::with_start_values(&INFO);
        s[v::CONFIGURATION] = cfg;
        s[v::MOTOR_VARIANT] = variant;
        s
    }

    fn fresh() -> ParallelHevPms {
        ParallelHevPms::instantiate(&Resources::default()).unwrap()
    }

    fn inputs(demand: f64, speed: f64, soc: f64) -> Inputs {
        Inputs {
            wheel_torque_demand_n_m: demand,
            speed_m_s: speed,
            soc,
            engine_speed_rad_s: 200.0,
            gear: 1,
        }
    }

    fn st() -> PmsState {
        PmsState {
            scheduled_gear: 1,
            battery_disabled: false,
        }
    }

    #[test]
    fn envelope_matches_hand_calculation() {
        // In-wheel, 12 kW, 10 m/s: w_wheel = 10/0.2876 = 34.77 rad/s < base speed 60 rad/s,
        // so 200 N.m per motor, 400 N.m at the wheels; regen 0.2 x 400 = 80 N.m.
        let p = read_params(&store(2, 12)).unwrap();
        let (d, r) = p.motor_wheel_limits_n_m(10.0);
        assert!((d - 400.0).abs() < 1e-9 && (r - 80.0).abs() < 1e-9);
        // In-wheel, 5 kW, 10 m/s: 2 x 50 = 100 N.m.
        let p5 = read_params(&store(2, 5)).unwrap();
        assert!((p5.motor_wheel_limits_n_m(10.0).0 - 100.0).abs() < 1e-9);
        // Differential, 12 kW, 5 m/s: w_m = 5/0.2876 x 4.87 = 84.666 rad/s above base speed:
        // T = 12000/84.666 = 141.733 N.m; at the wheels x 4.87 x 0.95 = 655.728 N.m.
        let pd = read_params(&store(1, 12)).unwrap();
        let (d, r) = pd.motor_wheel_limits_n_m(5.0);
        assert!((d - 655.728).abs() < 1e-3, "{d}");
        // Regen: 0.2 x 141.733 x 4.87 / 0.95 = 145.313 N.m.
        assert!((r - 0.2 * 141.73306 * 4.87 / 0.95).abs() < 1e-3, "{r}");
        // Differential, 12 kW, 10 m/s: w_m = 169.3 rad/s beyond 1500 rpm: null torque.
        assert_eq!(pd.motor_wheel_limits_n_m(10.0).0, 0.0);
        // Differential, 5 kW, 10 m/s: 5000/169.33 x 4.87 x 0.95 = 136.61 N.m.
        let pd5 = read_params(&store(1, 5)).unwrap();
        assert!((pd5.motor_wheel_limits_n_m(10.0).0 - 136.61).abs() < 1e-2);
    }

    #[test]
    fn ev_below_envelope_hybrid_above_differential() {
        let m = fresh();
        let p = read_params(&store(1, 12)).unwrap();
        // 5 m/s = 18 km/h: gear 1. Envelope 655.728 N.m.
        let d = p.decide(&m.map, &st(), &inputs(600.0, 5.0, 0.8));
        assert_eq!(d.mode, Mode::Ev);
        assert!(!d.engine_on);
        assert_eq!(d.throttle, 0.0);
        assert_eq!(d.gear_request, 0);
        // 600 / (4.87 x 0.95) = 129.6877 N.m at the motor shaft.
        assert!((d.motor_torque_n_m - 129.6877).abs() < 1e-3);
        let d = p.decide(&m.map, &st(), &inputs(700.0, 5.0, 0.8));
        assert_eq!(d.mode, Mode::Hybrid);
        assert!(d.engine_on);
        assert_eq!(d.gear_request, 1);
        assert!((d.motor_torque_n_m - 141.733).abs() < 1e-3);
        // Engine share 700 - 655.728 = 44.272 N.m at the wheels over 4.27 x 4.87 x 0.95.
        let te = 44.272 / (4.27 * 4.87 * 0.95);
        assert!(
            (d.engine_torque_n_m - te).abs() < 1e-4,
            "{}",
            d.engine_torque_n_m
        );
        // The throttle reproduces that torque through the map at 200 rad/s.
        assert!(d.throttle > 0.0 && d.throttle < 1.0);
        assert!((m.map.torque_n_m(200.0, d.throttle) - te).abs() < 1e-9);
        assert_eq!(d.brake_torque_n_m, 0.0);
    }

    #[test]
    fn ev_below_envelope_hybrid_above_in_wheel() {
        let m = fresh();
        let p = read_params(&store(2, 12)).unwrap();
        let d = p.decide(&m.map, &st(), &inputs(399.0, 10.0, 0.8));
        assert_eq!(d.mode, Mode::Ev);
        assert!((d.motor_torque_n_m - 199.5).abs() < 1e-9);
        let d = p.decide(&m.map, &st(), &inputs(500.0, 10.0, 0.8));
        assert_eq!(d.mode, Mode::Hybrid);
        assert!((d.motor_torque_n_m - 200.0).abs() < 1e-9);
        // 10 m/s = 36 km/h: gear 3 from the schedule (>= 35 km/h); the engaged gear is 1 here.
        assert_eq!(d.gear_request, 3);
        assert!((d.engine_torque_n_m - 100.0 / (4.27 * 4.87 * 0.95)).abs() < 1e-9);
        // Huge demand: full throttle.
        let d = p.decide(&m.map, &st(), &inputs(5000.0, 10.0, 0.8));
        assert_eq!(d.throttle, 1.0);
    }

    #[test]
    fn conventional_never_uses_motors() {
        let m = fresh();
        let p = read_params(&store(0, 12)).unwrap();
        let d = p.decide(&m.map, &st(), &inputs(100.0, 5.0, 0.8));
        assert_eq!(d.mode, Mode::EngineOnly);
        assert_eq!(d.motor_torque_n_m, 0.0);
        assert!(d.engine_on && !d.battery_enabled);
        let d = p.decide(&m.map, &st(), &inputs(-300.0, 5.0, 0.8));
        assert_eq!(d.mode, Mode::FrictionBraking);
        assert_eq!(d.motor_torque_n_m, 0.0);
        assert!((d.brake_torque_n_m - 300.0).abs() < 1e-12);
        // The engine idles at a stop, in neutral.
        let d = p.decide(&m.map, &st(), &inputs(0.0, 0.0, 0.8));
        assert_eq!(d.mode, Mode::Stop);
        assert!(d.engine_on);
        assert_eq!(d.gear_request, 0);
        // Launch: gear 1.
        let d = p.decide(&m.map, &st(), &inputs(300.0, 0.0, 0.8));
        assert_eq!(d.gear_request, 1);
    }

    #[test]
    fn stopped_hybrid_switches_engine_off() {
        let m = fresh();
        let p = read_params(&store(1, 5)).unwrap();
        let d = p.decide(&m.map, &st(), &inputs(-50.0, 0.0, 0.8));
        assert_eq!(d.mode, Mode::Stop);
        assert!(!d.engine_on);
        assert_eq!(d.gear_request, 0);
        assert_eq!(d.brake_torque_n_m, 50.0);
        // Latched battery, standing: still off.
        let latched = PmsState {
            scheduled_gear: 1,
            battery_disabled: true,
        };
        let d = p.decide(&m.map, &latched, &inputs(0.0, 0.0, 0.41));
        assert!(!d.engine_on);
        // Latched, launching: the engine propels in gear 1.
        let d = p.decide(&m.map, &latched, &inputs(100.0, 0.0, 0.41));
        assert!(d.engine_on);
        assert_eq!(d.mode, Mode::EngineOnly);
        assert_eq!(d.gear_request, 1);
    }

    #[test]
    fn regen_split_twenty_percent_then_friction() {
        let m = fresh();
        // In-wheel 12 kW at 10 m/s: regen limit 80 N.m at the wheels (40 N.m per motor).
        let p = read_params(&store(2, 12)).unwrap();
        let d = p.decide(&m.map, &st(), &inputs(-50.0, 10.0, 0.8));
        assert_eq!(d.mode, Mode::RegenBraking);
        assert!((d.motor_torque_n_m + 25.0).abs() < 1e-9);
        assert_eq!(d.brake_torque_n_m, 0.0);
        assert!(!d.engine_on);
        let d = p.decide(&m.map, &st(), &inputs(-300.0, 10.0, 0.8));
        assert_eq!(d.mode, Mode::RegenBraking);
        assert!((d.motor_torque_n_m + 40.0).abs() < 1e-9);
        assert!((d.brake_torque_n_m - 220.0).abs() < 1e-9);
        // Differential 12 kW at 5 m/s: 145.313 N.m at the wheels, 0.2 x 141.733 at the motor.
        let pd = read_params(&store(1, 12)).unwrap();
        let d = pd.decide(&m.map, &st(), &inputs(-300.0, 5.0, 0.8));
        assert!((d.motor_torque_n_m + 0.2 * 141.73306).abs() < 1e-4);
        assert!((d.brake_torque_n_m - (300.0 - 145.3133)).abs() < 1e-3);
        // Beyond the motor's speed range nothing is regenerated: friction only.
        let d = pd.decide(&m.map, &st(), &inputs(-300.0, 10.0, 0.8));
        assert_eq!(d.mode, Mode::FrictionBraking);
        assert_eq!(d.brake_torque_n_m, 300.0);
    }

    #[test]
    fn soc_latch_disables_at_min_and_resumes_after_regen() {
        let mut m = fresh();
        let mut s = store(2, 12);
        let mut log = NullLog::default();
        s[v::BATTERY_SOC] = 0.5;
        s[v::VEHICLE_SPEED_M_S] = 10.0;
        s[v::WHEEL_TORQUE_DEMAND_N_M] = 100.0;
        s[v::ENGINE_SPEED_RAD_S] = 250.0;
        s[v::GEAR] = 3;
        m.initialize(&mut s, &mut log).unwrap();
        assert_eq!(s[v::MODE], Mode::Ev as i32);
        let mut t = 0.0;
        let mut run = |m: &mut ParallelHevPms, s: &mut Store, soc: f64, demand: f64| {
            s[v::BATTERY_SOC] = soc;
            s[v::WHEEL_TORQUE_DEMAND_N_M] = demand;
            m.step(s, t, 0.01, &mut log).unwrap();
            m.update_outputs(s, &mut log);
            t += 0.01;
        };
        run(&mut m, &mut s, 0.4005, 100.0);
        assert!(s[v::BATTERY_ENABLED]);
        run(&mut m, &mut s, 0.40, 100.0);
        assert!(!s[v::BATTERY_ENABLED]);
        assert_eq!(s[v::MODE], Mode::EngineOnly as i32);
        assert_eq!(s[v::MOTOR_TORQUE_REQUEST_N_M], 0.0);
        assert!(s[v::ENGINE_ON]);
        // Regeneration continues while latched: that is how the SoC recovers.
        run(&mut m, &mut s, 0.41, -50.0);
        assert_eq!(s[v::MODE], Mode::RegenBraking as i32);
        assert!(s[v::MOTOR_TORQUE_REQUEST_N_M] < 0.0);
        run(&mut m, &mut s, 0.4299, 100.0);
        assert!(!s[v::BATTERY_ENABLED]);
        assert_eq!(s[v::MODE], Mode::EngineOnly as i32);

        // The latch is part of the FMU state: it survives serialize/deserialize.
        let bytes = {
            let mut live =
                crate::fmi2::instance::new_slave::<ParallelHevPms>(&Resources::default()).unwrap();
            *live.store_mut() = s.clone();
            live.store_mut().real[v::BATTERY_SOC.0] = 0.40;
            live.initialize(&mut NullLog::default()).unwrap();
            live.store_mut().real[v::BATTERY_SOC.0] = 0.42;
            live.step(0.0, 0.01, &mut NullLog::default()).unwrap();
            live.update_outputs(&mut NullLog::default());
            assert!(!live.store().boolean[v::BATTERY_ENABLED.0]);
            live.serialize().unwrap()
        };
        let mut restored =
            crate::fmi2::instance::new_slave::<ParallelHevPms>(&Resources::default()).unwrap();
        restored.deserialize(&bytes).unwrap();
        restored.update_outputs(&mut NullLog::default());
        assert!(!restored.store().boolean[v::BATTERY_ENABLED.0]);
        restored.store_mut().real[v::BATTERY_SOC.0] = 0.43;
        restored.step(0.01, 0.01, &mut NullLog::default()).unwrap();
        restored.update_outputs(&mut NullLog::default());
        assert!(restored.store().boolean[v::BATTERY_ENABLED.0]);

        run(&mut m, &mut s, 0.43, 100.0);
        assert!(s[v::BATTERY_ENABLED]);
        assert_eq!(s[v::MODE], Mode::Ev as i32);
    }

    #[test]
    fn gear_hysteresis_up_at_threshold_down_five_below() {
        let p = read_params(&store(2, 12)).unwrap();
        let k = |kmh: f64| kmh / 3.6;
        assert_eq!(p.schedule(1, k(19.99)), 1);
        assert_eq!(p.schedule(1, k(20.0)), 2);
        assert_eq!(p.schedule(2, k(16.0)), 2);
        assert_eq!(p.schedule(2, k(15.0)), 2);
        assert_eq!(p.schedule(2, k(14.99)), 1);
        assert_eq!(p.schedule(3, k(30.5)), 3);
        assert_eq!(p.schedule(3, k(29.9)), 2);
        assert_eq!(p.schedule(4, k(64.9)), 4);
        assert_eq!(p.schedule(4, k(65.0)), 5);
        assert_eq!(p.schedule(5, k(60.01)), 5);
        assert_eq!(p.schedule(5, k(59.99)), 4);
        // From standstill to 70 km/h in one go, and back.
        assert_eq!(p.schedule(1, k(70.0)), 5);
        assert_eq!(p.schedule(5, 0.0), 1);
        // Through the model: the state keeps the gear while the speed is in the band.
        let mut m = fresh();
        let mut s = store(0, 12);
        let mut log = NullLog::default();
        s[v::WHEEL_TORQUE_DEMAND_N_M] = 100.0;
        m.initialize(&mut s, &mut log).unwrap();
        let mut t = 0.0;
        for (kmh, expect) in [
            (10.0, 1),
            (20.0, 2),
            (17.0, 2),
            (15.5, 2),
            (14.0, 1),
            (19.0, 1),
        ] {
            s[v::VEHICLE_SPEED_M_S] = k(kmh);
            m.step(&mut s, t, 0.01, &mut log).unwrap();
            m.update_outputs(&mut s, &mut log);
            t += 0.01;
            assert_eq!(s[v::GEAR_REQUEST], expect, "{kmh} km/h");
        }
    }

    #[test]
    fn bad_parameters_are_refused() {
        let mut m = fresh();
        let mut log = NullLog::default();
        let mut s = store(3, 12);
        assert!(m
            .initialize(&mut s, &mut log)
            .unwrap_err()
            .contains("configuration"));
        let mut s = store(1, 7);
        assert!(m
            .initialize(&mut s, &mut log)
            .unwrap_err()
            .contains("motor_variant"));
        let mut s = store(1, 12);
        s[v::UPSHIFT_3_4_KM_H] = 30.0;
        assert!(m
            .initialize(&mut s, &mut log)
            .unwrap_err()
            .contains("upshift"));
    }
}
