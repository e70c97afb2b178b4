//! Tests of `PowerSplitController` (hand calculations with the Table 1 bus: k1 = 2.63,
//! k2 = 2.11, i0 = 4.88, R_t = 0.51 m; ring speed per vehicle speed i0/R_t = 9.568627).

use super::*;
use crate::model::NullLog;

const K1: f64 = 2.63;
const K2: f64 = 2.11;
const I0: f64 = 4.88;
const RT: f64 = 0.51;
/// Wheel torque per MG2 torque, (1 + k2) i0.
const MG2_TO_WHEEL: f64 = (1.0 + K2) * I0;

fn fresh() -> PowerSplitController {
    PowerSplitController::instantiate(&Resources::default()).unwrap()
}

fn store() -> Store {
    Store::with_start_values(&INFO)
}

/// Inputs with kinematically consistent machine speeds (eqs. 6-7).
fn inputs(demand: f64, speed: f64, engine_speed: f64, soc: f64) -> Inputs {
    let wr = speed * I0 / RT;
    Inputs {
        wheel_torque_demand_n_m: demand,
        vehicle_speed_m_s: speed,
        engine_speed_rad_s: engine_speed,
        mg1_speed_rad_s: (1.0 + K1) * engine_speed - K1 * wr,
        mg2_speed_rad_s: (1.0 + K2) * wr,
        soc,
        jerk_m_s3: 0.0,
    }
}

fn set_inputs(s: &mut Store, u: &Inputs) {
    s[v::WHEEL_TORQUE_DEMAND_N_M] = u.wheel_torque_demand_n_m;
    s[v::VEHICLE_SPEED_M_S] = u.vehicle_speed_m_s;
    s[v::ENGINE_SPEED_RAD_S] = u.engine_speed_rad_s;
    s[v::MG1_SPEED_RAD_S] = u.mg1_speed_rad_s;
    s[v::MG2_SPEED_RAD_S] = u.mg2_speed_rad_s;
    s[v::BATTERY_SOC] = u.soc;
    s[v::JERK_M_S3] = u.jerk_m_s3;
}

/// Runs `f` with a controller built from the store's parameters.
fn with_controller<R>(s: &Store, f: impl FnOnce(&Controller) -> R) -> R {
    let m = fresh();
    let p = read_params(s, &m.engine).unwrap();
    let c = Controller {
        p: &p,
        engine: &m.engine,
        mg1: &m.mg1,
        mg2: &m.mg2,
    };
    f(&c)
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

/// One sample of the model at `t` (the step that ends on the sample instant).
fn sample_at(m: &mut PowerSplitController, s: &mut Store, t: f64) {
    let mut log = NullLog::default();
    m.step(s, t - 0.01, 0.01, &mut log).unwrap();
    m.update_outputs(s, &mut log);
}

#[test]
fn relative_rate_coefficients_match_eqs_17_to_19() {
    let s = store();
    with_controller(&s, |c| {
        let (ie, ig) = (1.35 + 0.0015, 0.33 + 0.0015);
        let k = c.p.relative_rate_coefficients();
        assert!(close(k.mg1, 1.0 / (K1 * ig), 1e-12));
        let c2 = (1.0 + K2) * ((1.0 + 1.0 / K1).powi(2) / ie + 1.0 / (K1 * K1 * ig));
        assert!(close(k.mg2, c2, 1e-12));
        assert!(close(k.engine, (1.0 + 1.0 / K1) / ie, 1e-12));
        // Rounded hand values: 1.14699, 5.74008, 1.02126.
        assert!(close(k.mg1, 1.14699, 1e-5) && close(k.mg2, 5.74008, 1e-5));
        assert!(close(k.engine, 1.02126, 1e-5));
        // A change that keeps both balances (carrier: dT_g = -dT_e/(1+k1); ring:
        // dT_m = k1 dT_g/(1+k2)) has sum U_i = 0 in eq. 16 (signed U1 = -c1 dT_g).
        let dte = 1000.0;
        let dtg = -dte / (1.0 + K1);
        let dtm = K1 * dtg / (1.0 + K2);
        let sum = -k.mg1 * dtg + k.mg2 * dtm + k.engine * dte;
        assert!(sum.abs() < 1e-9, "{sum}");
    });
}

/// EVT-E's engine torque from its efficient point by the SoC feedback (defaults: 700 N.m at
/// the 0.6 target, 20000 N.m per unit of SoC), by hand; then through a sample of the model,
/// where the full-load limit applies.
#[test]
fn evte_engine_torque_falls_above_the_soc_target_and_rises_below_it() {
    let mut s = store();
    with_controller(&s, |c| {
        assert!(close(c.evte_engine_torque_n_m(0.6), 700.0, 1e-12));
        assert!(close(c.evte_engine_torque_n_m(0.61), 500.0, 1e-9));
        assert!(close(c.evte_engine_torque_n_m(0.58), 1100.0, 1e-9));
        assert_eq!(c.evte_engine_torque_n_m(0.7), 0.0);
    });
    let evte_demand = |s: &mut Store, soc: f64| {
        let mut m = fresh();
        set_inputs(s, &inputs(4000.0, 12.0, 136.0, soc));
        m.initialize(s, &mut NullLog::default()).unwrap();
        for k in 1..=5 {
            sample_at(&mut m, s, 0.01 * k as f64);
        }
        assert_eq!(s[v::MODE], Mode::EvtE as i32);
        s[v::ENGINE_TORQUE_DEMAND_N_M]
    };
    assert!(close(evte_demand(&mut s, 0.61), 500.0, 1e-9));
    // Below the target the request is capped by the diesel's full load at 136 rad/s.
    let m = fresh();
    let full = m.engine.max_brake_torque_n_m(136.0);
    assert!(full < 700.0 + 20000.0 * 0.2);
    assert!(close(evte_demand(&mut s, 0.4), full, 1e-9));
    // Without the feedback, the efficient point at any SoC.
    s[v::EVTE_SOC_GAIN_N_M] = 0.0;
    with_controller(&s, |c| {
        assert_eq!(c.evte_engine_torque_n_m(0.9), 700.0);
        assert_eq!(c.evte_engine_torque_n_m(0.3), 700.0);
    });
    assert!(close(evte_demand(&mut s, 0.8), 700.0, 1e-9));
}

#[test]
fn mode_selection_at_known_demand_speed_soc() {
    let s = store();
    with_controller(&s, |c| {
        let m = |mode, d, v, we, soc| c.next_mode(mode, &inputs(d, v, we, soc));
        use Mode::*;
        // Engine off.
        assert_eq!(m(Stop, 3000.0, 3.0, 0.0, 0.6), Ev);
        assert_eq!(m(Stop, 5000.0, 3.0, 0.0, 0.6), Ev);
        assert_eq!(m(Ev, 5001.0, 3.0, 0.0, 0.6), EngineStart);
        assert_eq!(m(Ev, 1000.0, 10.5, 0.0, 0.6), EngineStart);
        assert_eq!(m(Ev, 1000.0, 3.0, 0.0, 0.40), EngineStart);
        assert_eq!(m(Ev, 1000.0, 3.0, 0.0, 0.41), Ev);
        assert_eq!(m(Ev, 0.0, 5.0, 0.0, 0.6), Ev); // coasting
        assert_eq!(m(Ev, -2000.0, 5.0, 0.0, 0.6), RegenBraking);
        assert_eq!(m(Ev, 0.0, 0.0, 0.0, 0.6), Stop);
        assert_eq!(m(RegenBraking, -100.0, 0.04, 0.0, 0.6), Stop);
        // Braking hysteresis: in below -1000 N.m, out above +1000 N.m (regen_entry_wheel_torque).
        assert_eq!(m(Ev, -999.0, 5.0, 0.0, 0.6), Ev);
        assert_eq!(m(RegenBraking, 100.0, 3.0, 0.0, 0.6), RegenBraking);
        assert_eq!(m(RegenBraking, 1001.0, 3.0, 0.0, 0.6), Ev);
        // Start: complete at 95 % of 68.07 rad/s = 64.67 rad/s, then EVT-S/E by demand.
        assert_eq!(m(EngineStart, 6000.0, 2.0, 64.0, 0.6), EngineStart);
        assert_eq!(m(EngineStart, 6000.0, 2.0, 64.7, 0.6), EvtE);
        assert_eq!(m(EngineStart, 9500.0, 2.0, 64.7, 0.6), EvtS);
        assert_eq!(m(EngineStart, -1001.0, 2.0, 30.0, 0.6), RegenBraking);
        assert_eq!(m(EngineStart, -10.0, 2.0, 30.0, 0.6), EngineStart);
        // Running: EVT-S at >= 9000 N.m, back to EVT-E below 7000 N.m.
        assert_eq!(m(EvtE, 9000.0, 5.0, 136.0, 0.6), EvtS);
        assert_eq!(m(EvtS, 8000.0, 5.0, 188.0, 0.6), EvtS);
        assert_eq!(m(EvtE, 8000.0, 5.0, 136.0, 0.6), EvtE);
        assert_eq!(m(EvtS, 6999.0, 5.0, 188.0, 0.6), EvtE);
        // Engine stop below 2500 N.m and 8 m/s, SoC >= 0.45; otherwise it keeps running.
        assert_eq!(m(EvtE, 2000.0, 5.0, 136.0, 0.6), EngineStop);
        assert_eq!(m(EvtE, 2000.0, 5.0, 136.0, 0.44), EvtE);
        assert_eq!(m(EvtE, 2000.0, 9.0, 136.0, 0.6), EvtE);
        assert_eq!(m(EvtE, 3000.0, 5.0, 136.0, 0.6), EvtE);
        assert_eq!(m(EvtS, -1001.0, 5.0, 188.0, 0.6), RegenBraking);
        assert_eq!(m(EvtS, -500.0, 9.0, 188.0, 0.6), EvtE);
        assert_eq!(m(EvtE, 0.0, 0.0, 136.0, 0.6), EngineStop);
        // Stopping engine: until at or below 0.5 rad/s.
        assert_eq!(m(EngineStop, 100.0, 5.0, 40.0, 0.6), EngineStop);
        assert_eq!(m(EngineStop, 100.0, 5.0, 0.5, 0.6), Ev);
        assert_eq!(m(EngineStop, 6000.0, 5.0, 0.0, 0.6), EngineStart);
        assert_eq!(m(RegenBraking, 1001.0, 5.0, 40.0, 0.6), EngineStop);
        // A spinning-down engine that is wanted again is brought back, not stopped first.
        assert_eq!(m(RegenBraking, 1001.0, 11.0, 40.0, 0.6), EngineStart);
        assert_eq!(m(EngineStop, 6000.0, 5.0, 40.0, 0.6), EngineStart);
        assert_eq!(m(EngineStop, 0.0, 0.0, 40.0, 0.6), EngineStop);
        // Initialization from a running engine.
        assert_eq!(c.initial_mode(&inputs(6000.0, 5.0, 136.0, 0.6)), EvtE);
        assert_eq!(c.initial_mode(&inputs(6000.0, 5.0, 20.0, 0.6)), EngineStart);
        assert_eq!(c.initial_mode(&inputs(100.0, 5.0, 20.0, 0.6)), EngineStop);
        assert_eq!(c.initial_mode(&inputs(0.0, 0.0, 0.0, 0.6)), Stop);
    });
    // MG2's envelope: at 8 m/s, w_m = 8 x 9.568627 x 3.11 = 238.07 rad/s is beyond the
    // 170 kW / 1000 N.m corner (170 rad/s): 170e3/238.07 = 714.08 N.m, x 15.1768 = 10837.5 N.m
    // at the wheels. With the torque threshold out of the way the envelope decides.
    let mut s = store();
    s[v::EV_MAX_WHEEL_TORQUE_N_M] = 20000.0;
    with_controller(&s, |c| {
        let u = inputs(10000.0, 8.0, 0.0, 0.6);
        let env = c.mg2_wheel_envelope_n_m(&u);
        assert!(close(env, 170e3 / u.mg2_speed_rad_s * MG2_TO_WHEEL, 1e-9));
        assert!(close(env, 10837.5, 1e-4), "{env}");
        assert_eq!(c.next_mode(Mode::Ev, &u), Mode::Ev);
        assert_eq!(
            c.next_mode(Mode::Ev, &inputs(11000.0, 8.0, 0.0, 0.6)),
            Mode::EngineStart
        );
    });
}

#[test]
fn ev_request_and_load_signal() {
    let s = store();
    with_controller(&s, |c| {
        let (st, o) = c.sample(&CtlState::default(), &inputs(3000.0, 3.0, 0.0, 0.6), 0.0);
        assert_eq!(st.mode, Mode::Ev);
        // 3000 / 15.1768 = 197.670 N.m; MG2 at 89.3 rad/s has its 1000 N.m peak.
        assert!(close(o.command.mg2, 3000.0 / MG2_TO_WHEEL, 1e-12));
        assert!(close(o.mg2_load, 3000.0 / MG2_TO_WHEEL / 1000.0, 1e-9));
        assert_eq!(
            (o.command.engine, o.command.mg1, o.fuel_rate_kg_s),
            (0.0, 0.0, 0.0)
        );
        assert_eq!((o.mg1_load, o.brake_pressure_pa), (0.0, 0.0));
        assert!(!o.tcrl_active);
        // Standing without a drive demand: the brakes hold with at least 3000 N.m.
        let (st, o) = c.sample(&st, &inputs(0.0, 0.0, 0.0, 0.6), 0.01);
        assert_eq!(st.mode, Mode::Stop);
        assert!(close(o.brake_pressure_pa, 3000.0 / 0.05, 1e-12));
        let (_, o) = c.sample(&st, &inputs(-8000.0, 0.0, 0.0, 0.6), 0.02);
        assert!(close(o.brake_pressure_pa, 8000.0 / 0.05, 1e-12));
        assert_eq!(o.command.mg2, 0.0);
    });
}

#[test]
fn engine_start_cranks_then_fuels_above_firing_speed() {
    let mut m = fresh();
    let mut s = store();
    let mut log = NullLog::default();
    let mut u = inputs(6000.0, 2.0, 0.0, 0.6);
    set_inputs(&mut s, &u);
    m.initialize(&mut s, &mut log).unwrap();
    // 6000 N.m > 5000 N.m: start. The speed loop asks 30 x 68.07 = 2042 N.m at the carrier,
    // beyond the crank limit 3.63 x 200 = 726 N.m: MG1 cranks with 200 N.m.
    assert_eq!(s[v::MODE], Mode::EngineStart as i32);
    assert_eq!(s[v::FUEL_RATE_COMMAND_KG_S], 0.0);
    assert!(close(s[v::MG1_TORQUE_COMMAND_N_M], 200.0, 1e-12));
    // MG1 at -2.63 x 19.137 = -50.3 rad/s has its 400 N.m peak: load 0.5.
    assert!(close(s[v::MG1_LOAD], 0.5, 1e-9));
    // MG2 adds MG1's ring reaction: (6000/4.88 + 2.63 x 200) / 3.11 = 564.47 N.m.
    let tm = (6000.0 / I0 + K1 * 200.0) / (1.0 + K2);
    assert!(close(s[v::MG2_TORQUE_COMMAND_N_M], tm, 1e-12));
    assert!(close(tm, 564.472, 1e-5));
    assert_eq!(s[v::ENGINE_SPEED_TARGET_RAD_S], 68.07);
    // Cranking below the firing speed (35 rad/s) and below start_fuel_speed (40): no fuel.
    for (k, we) in [30.0, 39.9].into_iter().enumerate() {
        u = inputs(6000.0, 2.0, we, 0.6);
        set_inputs(&mut s, &u);
        sample_at(&mut m, &mut s, 0.01 * (k + 1) as f64);
        assert_eq!(s[v::MODE], Mode::EngineStart as i32);
        assert_eq!(s[v::FUEL_RATE_COMMAND_KG_S], 0.0, "{we}");
        assert!(s[v::MG1_TORQUE_COMMAND_N_M] > 0.0);
    }
    // Above it: the fuel that holds zero brake torque (overcomes friction).
    u = inputs(6000.0, 2.0, 45.0, 0.6);
    set_inputs(&mut s, &u);
    sample_at(&mut m, &mut s, 0.03);
    let f45 = m.engine.fuel_for_brake_torque_kg_s(45.0, 0.0);
    assert!(f45 > 0.0);
    assert_eq!(s[v::FUEL_RATE_COMMAND_KG_S], f45);
    assert!(m.engine.steady_brake_torque_n_m(45.0, f45).abs() < 1e-6);
    // At 95 % of idle the start is complete: EVT-E (6000 < 9000 N.m) with 700 N.m at 1300 rpm.
    u = inputs(6000.0, 2.0, 65.0, 0.6);
    set_inputs(&mut s, &u);
    sample_at(&mut m, &mut s, 0.04);
    assert_eq!(s[v::MODE], Mode::EvtE as i32);
    assert_eq!(s[v::ENGINE_TORQUE_COMMAND_N_M], 700.0);
    assert_eq!(s[v::ENGINE_SPEED_TARGET_RAD_S], 136.1);
    let f = s[v::FUEL_RATE_COMMAND_KG_S];
    assert!(close(
        f,
        m.engine.fuel_for_brake_torque_kg_s(65.0, 700.0),
        1e-12
    ));
    assert!(close(
        m.engine.steady_brake_torque_n_m(65.0, f),
        700.0,
        1e-6
    ));
    // MG1 reacts the engine and the speed loop accelerates it: T_g = (-700 + tau_c)/3.63 with
    // tau_c >= 30 x (136.1 - 65) = 2133 N.m (plus the integral kept from the start), so MG1
    // motors here; MG2 fills the rest of the ring torque.
    let tg = s[v::MG1_TORQUE_COMMAND_N_M];
    assert!(tg >= (-700.0 + 30.0 * (136.1 - 65.0)) / (1.0 + K1), "{tg}");
    let ring = (1.0 + K2) * s[v::MG2_TORQUE_COMMAND_N_M] - K1 * tg;
    assert!(close(ring, 6000.0 / I0, 1e-9));
}

#[test]
fn regen_split_between_mg2_and_brake_pressure() {
    let s = store();
    with_controller(&s, |c| {
        let st = CtlState::default();
        // 10 m/s: w_m = 297.59 rad/s, MG2's generating limit 170e3/297.59 = 571.25 N.m,
        // 8669.9 N.m at the wheels.
        let u = inputs(-20000.0, 10.0, 0.0, 0.6);
        let lim = 170e3 / u.mg2_speed_rad_s;
        assert!(close(lim, 571.25, 1e-4));
        let (st1, o) = c.sample(&st, &u, 0.0);
        assert_eq!(st1.mode, Mode::RegenBraking);
        assert!(close(o.command.mg2, -lim, 1e-9));
        assert!(o.mg2_load == -1.0 || close(o.mg2_load, -1.0, 1e-9));
        let brake = 20000.0 - lim * MG2_TO_WHEEL;
        assert!(close(brake, 11330.1, 1e-4), "{brake}");
        assert!(close(o.brake_pressure_pa, brake / 0.05, 1e-9));
        assert_eq!(
            (o.fuel_rate_kg_s, o.command.engine, o.command.mg1),
            (0.0, 0.0, 0.0)
        );
        // Within the envelope MG2 alone: -5000 / 15.1768 = -329.45 N.m, no pressure.
        let (_, o) = c.sample(&st, &inputs(-5000.0, 10.0, 0.0, 0.6), 0.0);
        assert!(close(o.command.mg2, -5000.0 / MG2_TO_WHEEL, 1e-12));
        assert_eq!(o.brake_pressure_pa, 0.0);
        // Full battery: the brakes take everything.
        let (_, o) = c.sample(&st, &inputs(-20000.0, 10.0, 0.0, 0.96), 0.0);
        assert_eq!(o.command.mg2, 0.0);
        assert!(close(o.brake_pressure_pa, 20000.0 / 0.05, 1e-12));
        // Engine still turning (100 rad/s): fuel cut, MG1 pulls it down with 100 N.m and MG2
        // compensates MG1's ring reaction: (-5000/4.88 - 263)/3.11 = -414.02 N.m.
        let running = CtlState {
            mode: Mode::EvtE,
            ..CtlState::default()
        };
        let (st2, o) = c.sample(&running, &inputs(-5000.0, 10.0, 100.0, 0.6), 0.0);
        assert_eq!(st2.mode, Mode::RegenBraking);
        assert_eq!(o.fuel_rate_kg_s, 0.0);
        assert_eq!(o.command.mg1, -100.0);
        assert!(close(
            o.command.mg2,
            (-5000.0 / I0 - K1 * 100.0) / (1.0 + K2),
            1e-12
        ));
        assert!(close(o.command.mg2, -414.02, 1e-5));
        assert!(o.brake_pressure_pa.abs() < 1e-6);
    });
}

/// EV launch step 0 -> 4500 N.m at 1 m/s; returns the MG2 commands and rate limits per sample.
fn launch_step(tcrl: bool) -> (Vec<f64>, Vec<f64>, Vec<bool>) {
    let mut m = fresh();
    let mut s = store();
    let mut log = NullLog::default();
    s[v::TCRL_ENABLED] = tcrl;
    set_inputs(&mut s, &inputs(0.0, 1.0, 0.0, 0.6));
    m.initialize(&mut s, &mut log).unwrap();
    let (mut cmd, mut lim, mut act) = (vec![], vec![], vec![]);
    for k in 1..=100 {
        let d = if k >= 10 { 4500.0 } else { 0.0 };
        set_inputs(&mut s, &inputs(d, 1.0, 0.0, 0.6));
        sample_at(&mut m, &mut s, 0.01 * k as f64);
        assert_eq!(s[v::MODE], Mode::Ev as i32);
        cmd.push(s[v::MG2_TORQUE_COMMAND_N_M]);
        lim.push(s[v::MG2_RATE_LIMIT_N_M_S]);
        act.push(s[v::TCRL_ACTIVE]);
        assert_eq!(s[v::MG2_TORQUE_DEMAND_N_M], d / MG2_TO_WHEEL);
    }
    (cmd, lim, act)
}

#[test]
fn tcrl_limits_source_torque_rates_to_the_corridor() {
    let s = store();
    let (budget, c2) = with_controller(&s, |c| {
        (c.p.tcrl_budget(), c.p.relative_rate_coefficients().mg2)
    });
    // Budget 2 m/s3 x i0/R_t x LHS; only MG2 moves, so it gets all of it.
    let lhs = PowerSplit::bus_default().jerk_lhs_coefficient();
    assert!(close(budget, 2.0 * I0 / RT * lhs, 1e-12));
    let corridor = budget / c2;
    // About 845 N.m/s: LHS = 253.5, c2 = 5.740.
    assert!(close(lhs, 253.5, 2e-3), "{lhs}");
    assert!(close(corridor, 845.0, 2e-3), "{corridor}");
    let request = 4500.0 / MG2_TO_WHEEL;
    let (cmd, lim, act) = launch_step(true);
    let mut prev = 0.0;
    for (k, (&c, &l)) in cmd.iter().zip(&lim).enumerate() {
        let rate = (c - prev) / 0.01;
        assert!(
            rate.abs() <= l * (1.0 + 1e-9) + 1e-9,
            "sample {k}: {rate} > {l}"
        );
        if k >= 9 && c < request {
            assert!(close(l, corridor, 1e-9), "sample {k}: corridor {l}");
            assert!(close(rate, corridor, 1e-9));
            assert!(act[k]);
        }
        prev = c;
    }
    // 296.5 N.m at 845 N.m/s: reached after 36 samples, then held.
    let reached = cmd.iter().position(|&c| c == request).unwrap();
    assert_eq!(
        reached,
        9 + (request / (corridor * 0.01)).ceil() as usize - 1
    );
    assert!(cmd[99] == request);
    // The jerk bound of the ramp: R_t/i0 sum|U|/LHS = 2 m/s3 exactly.
    // Without TCRL the whole step happens in one sample: 100 x faster than the corridor.
    let (cmd, _, act) = launch_step(false);
    assert_eq!(cmd[8], 0.0);
    assert_eq!(cmd[9], request);
    assert!(request / 0.01 > 30.0 * corridor);
    assert!(act.iter().all(|a| !a));
}

#[test]
fn predicted_jerk_of_a_step_and_of_the_ramp() {
    let mut s = store();
    s[v::TCRL_ENABLED] = true;
    with_controller(&s, |c| {
        let st = CtlState {
            mode: Mode::Ev,
            ..CtlState::default()
        };
        let (_, o) = c.sample(&st, &inputs(4500.0, 1.0, 0.0, 0.6), 0.0);
        // Step of 296.5 N.m in 10 ms: 29650 N.m/s x 5.740 / 253.5 x 0.51/4.88 = 70.1 m/s3.
        let dm = 4500.0 / MG2_TO_WHEEL / 0.01;
        let lhs = c.p.split.jerk_lhs_coefficient();
        let j = dm * c.p.relative_rate_coefficients().mg2 / lhs * RT / I0;
        assert!(close(o.predicted_jerk_m_s3, j, 1e-9));
        assert!(close(j, 70.1, 2e-3), "{j}");
        assert!(o.tcrl_active);
        // The limited change gives exactly the target jerk on the bound.
        let applied = o.command.mg2 / 0.01;
        let jr = applied * c.p.relative_rate_coefficients().mg2 / lhs * RT / I0;
        assert!(close(jr, 2.0, 1e-9), "{jr}");
    });
}

#[test]
fn measured_jerk_above_threshold_activates_tcrl_for_the_hold_time() {
    let mut m = fresh();
    let mut s = store();
    let mut log = NullLog::default();
    s[v::TCRL_ENABLED] = true;
    s[v::TCRL_PREDICTIVE] = false;
    s[v::TCRL_HOLD_TIME_S] = 0.5;
    let mut u = inputs(3000.0, 3.0, 0.0, 0.6);
    set_inputs(&mut s, &u);
    m.initialize(&mut s, &mut log).unwrap();
    // Without prediction the launch step is not limited (the paper reacts on measured jerk).
    assert!(!s[v::TCRL_ACTIVE]);
    assert_eq!(s[v::MG2_TORQUE_COMMAND_N_M], 3000.0 / MG2_TO_WHEEL);
    let mut t = 0.0;
    let mut next = |m: &mut PowerSplitController, s: &mut Store, u: &Inputs| {
        t += 0.01;
        set_inputs(s, u);
        sample_at(m, s, t);
        t
    };
    u.jerk_m_s3 = 4.9;
    next(&mut m, &mut s, &u);
    assert!(!s[v::TCRL_ACTIVE]);
    u.jerk_m_s3 = -5.5;
    let t_on = next(&mut m, &mut s, &u);
    assert!(s[v::TCRL_ACTIVE]);
    // Active for 0.5 s after the trigger, and it limits a demand step meanwhile.
    u.jerk_m_s3 = 0.0;
    u.wheel_torque_demand_n_m = 4500.0;
    let mut last_on = t_on;
    let mut prev = s[v::MG2_TORQUE_COMMAND_N_M];
    let mut limited = 0;
    loop {
        let tk = next(&mut m, &mut s, &u);
        if !s[v::TCRL_ACTIVE] {
            break;
        }
        last_on = tk;
        let c = s[v::MG2_TORQUE_COMMAND_N_M];
        assert!((c - prev) / 0.01 <= s[v::MG2_RATE_LIMIT_N_M_S] * (1.0 + 1e-9));
        if c < 4500.0 / MG2_TO_WHEEL {
            limited += 1;
        }
        prev = c;
    }
    assert!(close(last_on - t_on, 0.49, 1e-6), "{}", last_on - t_on);
    // 98.8 N.m at 845 N.m/s: 12 limited samples.
    assert_eq!(limited, 11);
    assert_eq!(s[v::MG2_TORQUE_COMMAND_N_M], 4500.0 / MG2_TO_WHEEL);
    // Released and not triggered again: a later step happens at once.
    u.wheel_torque_demand_n_m = 3000.0;
    next(&mut m, &mut s, &u);
    assert!(!s[v::TCRL_ACTIVE]);
    assert_eq!(s[v::MG2_TORQUE_COMMAND_N_M], 3000.0 / MG2_TO_WHEEL);
    // Disabled: a measured jerk does nothing.
    let mut s2 = store();
    set_inputs(&mut s2, &inputs(3000.0, 3.0, 0.0, 0.6));
    s2[v::JERK_M_S3] = 50.0;
    let mut m2 = fresh();
    m2.initialize(&mut s2, &mut log).unwrap();
    sample_at(&mut m2, &mut s2, 0.01);
    assert!(!s2[v::TCRL_ACTIVE]);
}

/// A scripted input sequence exercising start, EVT, TCRL and RB (no plant).
fn scripted_inputs(k: usize) -> Inputs {
    let t = k as f64 * 0.01;
    let v = 2.0 + 0.3 * t;
    let we = (60.0 * t).min(140.0);
    let d = if k < 150 { 9500.0 } else { -6000.0 };
    let mut u = inputs(d, v, we, 0.6);
    u.jerk_m_s3 = if k.is_multiple_of(37) { 6.0 } else { 1.0 };
    u
}

#[test]
fn serialized_state_continues_identically() {
    use crate::fmi2::instance::new_slave;
    let res = Resources::default();
    let mut live = new_slave::<PowerSplitController>(&res).unwrap();
    let mut log = NullLog::default();
    live.store_mut().boolean[v::TCRL_ENABLED.0] = true;
    set_inputs(live.store_mut(), &scripted_inputs(0));
    live.initialize(&mut log).unwrap();
    let run = |sl: &mut Box<dyn crate::fmi2::instance::SlaveOps>, k: usize| {
        set_inputs(sl.store_mut(), &scripted_inputs(k));
        sl.step((k - 1) as f64 * 0.01, 0.01, &mut NullLog::default())
            .unwrap();
        sl.update_outputs(&mut NullLog::default());
    };
    for k in 1..=120 {
        run(&mut live, k);
    }
    // Mid-run: EVT with a running speed-loop integrator and TCRL ramps.
    let st = live.store();
    assert!(
        st.integer[v::MODE.0] == Mode::EvtS as i32 || st.integer[v::MODE.0] == Mode::EvtE as i32
    );
    let bytes = live.serialize().unwrap();
    let mut restored = new_slave::<PowerSplitController>(&res).unwrap();
    restored.deserialize(&bytes).unwrap();
    let mut saw_rb = false;
    for k in 121..=260 {
        run(&mut live, k);
        run(&mut restored, k);
        let (a, b) = (live.store(), restored.store());
        assert_eq!(a.real, b.real, "sample {k}");
        assert_eq!(a.integer, b.integer, "sample {k}");
        assert_eq!(a.boolean, b.boolean, "sample {k}");
        saw_rb |= a.integer[v::MODE.0] == Mode::RegenBraking as i32;
    }
    assert!(saw_rb);
}

#[test]
fn samples_are_held_between_sample_instants() {
    let mut m = fresh();
    let mut s = store();
    let mut log = NullLog::default();
    s[v::TCRL_ENABLED] = true;
    set_inputs(&mut s, &inputs(0.0, 1.0, 0.0, 0.6));
    m.initialize(&mut s, &mut log).unwrap();
    set_inputs(&mut s, &inputs(4500.0, 1.0, 0.0, 0.6));
    // Two half steps: the sample at 0.01 s is taken at the end of the second one only.
    m.step(&mut s, 0.0, 0.005, &mut log).unwrap();
    m.update_outputs(&mut s, &mut log);
    assert_eq!(s[v::MG2_TORQUE_COMMAND_N_M], 0.0);
    m.step(&mut s, 0.005, 0.005, &mut log).unwrap();
    m.update_outputs(&mut s, &mut log);
    let one = s[v::MG2_TORQUE_COMMAND_N_M];
    assert!(one > 0.0);
    // A 0.05 s step runs five samples.
    m.step(&mut s, 0.01, 0.05, &mut log).unwrap();
    m.update_outputs(&mut s, &mut log);
    assert!(close(s[v::MG2_TORQUE_COMMAND_N_M], 6.0 * one, 1e-9));
}

#[test]
fn bad_parameters_are_refused() {
    let mut log = NullLog::default();
    type Edit = fn(&mut Store);
    let cases: [(&str, Edit); 5] = [
        ("soc_engine_on", |s| s[v::SOC_ENGINE_ON] = 0.5),
        ("evte_wheel_torque", |s| {
            s[v::EVTE_WHEEL_TORQUE_N_M] = 9500.0
        }),
        ("start_fuel_speed", |s| s[v::START_FUEL_SPEED_RAD_S] = 20.0),
        ("brake_gain", |s| s[v::BRAKE_GAIN_N_M_PA] = 0.0),
        ("evts_engine_speed", |s| {
            s[v::EVTS_ENGINE_SPEED_RAD_S] = 250.0
        }),
    ];
    for (name, f) in cases {
        let mut s = store();
        f(&mut s);
        let e = fresh().initialize(&mut s, &mut log).unwrap_err();
        assert!(e.contains(name), "{name}: {e}");
    }
}

/// Closed loop with a plant assembled from the bus components (power split, MG tables, the
/// mean-value diesel's combustion lag), a scripted wheel torque demand (EV launch, EVT-S,
/// EVT-E, braking to a stop) and the jerk measured by differencing the acceleration per sample.
/// Returns (time, speed, jerk, mode) per controller sample.
fn closed_loop(tcrl: bool) -> Vec<(f64, f64, f64, i32)> {
    use crate::components::diesel_mve::DieselMveState;
    use crate::components::planetary::{PowerSplitInputs, PowerSplitState};
    let split = PowerSplit::bus_default();
    let mut m = fresh();
    let (engine, mg1, mg2) = (m.engine.clone(), m.mg1.clone(), m.mg2.clone());
    let mut s = store();
    s[v::TCRL_ENABLED] = tcrl;
    let mut log = NullLog::default();
    let mut x = PowerSplitState::default();
    let mut est = DieselMveState::default();
    let demand = |t: f64, v: f64| match t {
        t if t < 1.0 => 0.0,
        t if t < 6.0 => 4000.0,
        t if t < 12.0 => 12000.0,
        t if t < 16.0 => 6000.0,
        _ if v > STOP_SPEED_M_S => -9000.0,
        _ => 0.0,
    };
    let measure = |x: &PowerSplitState, t: f64, jerk: f64, s: &mut Store| {
        let v = split.vehicle_speed_m_s(x);
        s[v::WHEEL_TORQUE_DEMAND_N_M] = demand(t, v);
        s[v::VEHICLE_SPEED_M_S] = v;
        s[v::ENGINE_SPEED_RAD_S] = x.engine_speed_rad_s;
        s[v::MG1_SPEED_RAD_S] = split.mg1_speed_rad_s(x);
        s[v::MG2_SPEED_RAD_S] = split.mg2_speed_rad_s(x);
        s[v::BATTERY_SOC] = 0.6;
        s[v::JERK_M_S3] = jerk;
    };
    measure(&x, 0.0, 0.0, &mut s);
    m.initialize(&mut s, &mut log).unwrap();
    let h = 0.001;
    let (mut a_prev, mut jerk) = (0.0, 0.0);
    let mut trace = Vec::new();
    for k in 0..3200 {
        let t = k as f64 * 0.01;
        let mut acc = 0.0;
        for _ in 0..10 {
            est.engine_speed_rad_s = x.engine_speed_rad_s;
            let u = PowerSplitInputs {
                engine_torque_n_m: engine.brake_torque_n_m(&est),
                mg1_torque_n_m: mg1.torque_n_m(split.mg1_speed_rad_s(&x), s[v::MG1_LOAD]),
                mg2_torque_n_m: mg2.torque_n_m(split.mg2_speed_rad_s(&x), s[v::MG2_LOAD]),
                brake_torque_n_m: 0.05 * s[v::BRAKE_PRESSURE_PA],
                ..Default::default()
            };
            engine.step(&mut est, s[v::FUEL_RATE_COMMAND_KG_S], 0.0, h);
            acc = split.step(&mut x, &u, h).ring_rad_s2 * RT / I0;
        }
        if k > 0 {
            jerk = (acc - a_prev) / 0.01;
        }
        a_prev = acc;
        let t1 = t + 0.01;
        measure(&x, t1, jerk, &mut s);
        m.step(&mut s, t, 0.01, &mut log).unwrap();
        m.update_outputs(&mut s, &mut log);
        trace.push((t1, split.vehicle_speed_m_s(&x), jerk, s[v::MODE]));
    }
    trace
}

#[test]
fn closed_loop_tcrl_cuts_the_jerk_peaks_without_changing_the_speed() {
    let orig = closed_loop(false);
    let tcrl = closed_loop(true);
    let peak = |tr: &[(f64, f64, f64, i32)]| tr.iter().map(|r| r.2.abs()).fold(0.0, f64::max);
    let (p0, p1) = (peak(&orig), peak(&tcrl));
    let dv = orig
        .iter()
        .zip(&tcrl)
        .map(|(a, b)| (a.1 - b.1).abs())
        .fold(0.0, f64::max);
    let vmax = orig.iter().map(|r| r.1).fold(0.0, f64::max);
    let mut modes: Vec<i32> = orig.iter().map(|r| r.3).collect();
    modes.dedup();
    eprintln!("peak jerk original {p0:.2} m/s3, TCRL {p1:.2} m/s3; max speed difference {dv:.3} m/s of {vmax:.2}; modes {modes:?}");
    let n_peaks = |tr: &[(f64, f64, f64, i32)]| tr.iter().filter(|r| r.2.abs() > 5.0).count();
    eprintln!(
        "samples above 5 m/s3: original {}, TCRL {}",
        n_peaks(&orig),
        n_peaks(&tcrl)
    );
    let window = |tr: &[(f64, f64, f64, i32)], a: f64, b: f64| {
        tr.iter()
            .filter(|r| r.0 > a && r.0 < b)
            .map(|r| r.2.abs())
            .fold(0.0, f64::max)
    };
    // The original strategy's EV launch step: far above 5 m/s3; with TCRL within it.
    assert!(window(&orig, 0.5, 1.5) > 5.0);
    assert!(window(&tcrl, 0.5, 1.5) < 5.0);
    // Engine start and EVT-S entry, EVT-S -> EVT-E: reduced at least threefold.
    assert!(window(&tcrl, 5.5, 9.0) < window(&orig, 5.5, 9.0) / 3.0);
    assert!(window(&tcrl, 11.5, 12.5) < 5.0 && window(&orig, 11.5, 12.5) > 5.0);
    assert!(p0 > 5.0 && p1 < p0 / 3.0);
    // Open-loop demand: the ramps' delays accumulate (no driver closes the speed loop), yet the
    // speed traces stay within 10 % of the top speed.
    assert!(dv < 0.1 * vmax, "{dv}");
}
