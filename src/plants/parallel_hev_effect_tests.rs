//! The optional effects of the parallel-HEV plant against hand calculations, and the energy
//! audit with each of them on.

use super::tests::{electric_launch, hybrid_params, run_drive, Driver};
use super::*;
use crate::components::engine_lag::EngineLag;
use crate::components::half_shaft::HalfShaft;
use crate::components::starter::StartStop;
use crate::components::vehicle_body::DrivelineLosses;

/// Drive the 260 s test profile to `t_end` with the test driver; returns the plant and driver.
fn drive_to(params: Params, t_end: f64) -> (ParallelHevPlant, Driver) {
    let mut plant = ParallelHevPlant::new(params).unwrap();
    let mut d = Driver {
        integral: 0.0,
        gear: 0,
    };
    let dt = 0.01;
    for k in 0..(t_end / dt).round() as usize {
        let inp = d.inputs(&plant, k as f64 * dt, dt);
        plant.step(&inp, dt).unwrap();
    }
    (plant, d)
}

fn with_effects(mut p: Params, fx: PlantEffects) -> Params {
    p.effects = fx;
    p
}

/// Audit residual relative to the energy that flowed, after the full drive.
fn audit(params: Params) -> (f64, EnergyAudit) {
    let (plant, _) = run_drive(params, 260.0, 0.01);
    let e = plant.outputs().energy;
    let scale = e.engine_shaft_work_j.abs() + e.battery_chemical_j.abs();
    (e.residual_j() / scale, e)
}

#[test]
fn engine_lag_reaches_63_percent_of_a_tip_in_at_tau() {
    let tau = 0.2;
    let params = with_effects(
        Params::default(),
        PlantEffects {
            engine_lag: Some(EngineLag {
                time_constant_s: tau,
            }),
            ..Default::default()
        },
    );
    // Cruising at 50 km/h in 4th with the clutch locked; then the throttle steps to 0.8.
    let (mut plant, d) = drive_to(params, 40.0);
    assert_eq!(plant.gear(), 4);
    assert!(plant.outputs().clutch_locked);
    let map = EngineMap::geo_metro_1l().unwrap();
    let w0 = plant.outputs().engine_speed_rad_s;
    let x0 = plant.outputs().engine_torque_n_m - map.closed_throttle_torque_n_m(w0);
    let inp = Inputs {
        throttle: 0.8,
        gear_request: d.gear,
        engine_on: true,
        ..Default::default()
    };
    plant.step(&inp, 1e-3).unwrap();
    let first = plant.outputs().engine_torque_n_m;
    for _ in 1..(tau / 1e-3).round() as usize {
        plant.step(&inp, 1e-3).unwrap();
    }
    let o = plant.outputs();
    let w = o.engine_speed_rad_s;
    // The car barely speeds up in 0.2 s (w within 2 %): the hand calculation at the final speed.
    assert!((w / w0 - 1.0).abs() < 0.02, "{w0} -> {w}");
    let tct = map.closed_throttle_torque_n_m(w);
    let target = map.torque_n_m(w, 0.8) - tct;
    let expect = tct + x0 + (1.0 - (-1.0f64).exp()) * (target - x0);
    assert!(
        (o.engine_torque_n_m - expect).abs() < 0.02 * (target - x0),
        "{} vs {expect}",
        o.engine_torque_n_m
    );
    // The first millisecond moved the torque by about h / tau of the step, not all of it.
    assert!(first - (tct + x0) < 0.01 * (target - x0) + 0.5, "{first}");
    // Fuel follows the lagged torque (evaluated at the start-of-step speed, within 0.1 rad/s).
    let f = map.fuel_rate_kg_s(w, o.engine_torque_n_m);
    assert!(
        (o.fuel_rate_kg_s / f - 1.0).abs() < 1e-3,
        "{} {f}",
        o.fuel_rate_kg_s
    );
    assert!(f < map.fuel_rate_kg_s(w, map.torque_n_m(w, 0.8)) * 0.9);

    // Without the effect the torque is the map's at once.
    let (mut nominal, d) = drive_to(Params::default(), 40.0);
    let inp = Inputs {
        gear_request: d.gear,
        ..inp
    };
    nominal.step(&inp, 1e-3).unwrap();
    let o = nominal.outputs();
    let wn = nominal.state().engine.speed_rad_s;
    // The torque was computed at the start-of-step speed; the step moved it by < 0.1 rad/s.
    assert!((o.engine_torque_n_m - map.torque_n_m(wn, 0.8)).abs() < 0.05);
}

#[test]
fn driveline_losses_take_c0_plus_c1_t_from_the_wheel_torque() {
    // The electric launch of the plant's tests (neutral, engine off, 2 x 150 N m in-wheel),
    // with losses: the front axle has no drive torque and loses c0 / 2, the rear c0 / 2 + c1 300.
    let losses = DrivelineLosses {
        constant_n_m: 12.0,
        fraction: 0.04,
    };
    let mut plant = electric_launch(PlantEffects {
        driveline_losses: Some(losses),
        ..Default::default()
    });
    let o = plant.outputs();
    let loss = 12.0 + 0.04 * 2.0 * o.motor_torque_n_m[0];
    assert!((o.driveline_loss_torque_n_m - loss).abs() < 1e-9);
    let j = 1.0 + 9.22e-4 * 4.87 * 4.87 + 1.0 + 0.1;
    let r = 0.2876;
    let v = o.vehicle_speed_m_s;
    let resist = 0.01 * (1.0 + v / 44.704) * 1130.0 * 9.81 + 0.5 * 1.225 * 0.33 * 1.8 * v * v;
    let drive = 2.0 * o.motor_torque_n_m[0];
    let a = ((drive - loss) / r - resist) / (1130.0 + j / (r * r));
    assert!(
        (o.acceleration_m_s2 - a).abs() < 1e-3 * a,
        "{} vs {a}",
        o.acceleration_m_s2
    );
    // The loss is booked as driveline loss, and the ledger still closes (to the 0.2 J of the
    // motors' current step at the start-of-step speed, which the nominal launch has too).
    let e = &o.energy;
    assert!(e.driveline_loss_j > 0.0 && e.brake_loss_j == 0.0);
    assert!(e.residual_j().abs() < 1e-3 * e.battery_chemical_j, "{e:#?}");
    // Coasting: the constant part brakes the car, c0 / r more than the road loads.
    plant.step(&Inputs::default(), 1.0).unwrap();
    let o = plant.outputs();
    // The motors' drag (-0.5 N m each) is not compensated at a zero request.
    let drive = 2.0 * o.motor_torque_n_m[0];
    assert!(drive < 0.0 && drive > -2.0);
    assert!((o.driveline_loss_torque_n_m - 12.0 - 0.04 * drive.abs()).abs() < 1e-9);
    let v = o.vehicle_speed_m_s;
    let resist = 0.01 * (1.0 + v / 44.704) * 1130.0 * 9.81 + 0.5 * 1.225 * 0.33 * 1.8 * v * v;
    let a = ((drive - o.driveline_loss_torque_n_m) / r - resist) / (1130.0 + j / (r * r));
    assert!(
        (o.acceleration_m_s2 - a).abs() < 1e-3 * a.abs(),
        "{} vs {a}",
        o.acceleration_m_s2
    );
}

#[test]
fn extra_rotating_inertia_adds_j_over_r2_to_the_mass() {
    // Electric launch as above, 3 kg m2 extra at the wheels.
    let o = electric_launch(PlantEffects {
        extra_rotating_inertia_kg_m2: 3.0,
        ..Default::default()
    })
    .outputs();
    let j = 1.0 + 9.22e-4 * 4.87 * 4.87 + 1.0 + 0.1 + 3.0;
    let r = 0.2876;
    let v = o.vehicle_speed_m_s;
    let resist = 0.01 * (1.0 + v / 44.704) * 1130.0 * 9.81 + 0.5 * 1.225 * 0.33 * 1.8 * v * v;
    let a = (2.0 * o.motor_torque_n_m[0] / r - resist) / (1130.0 + j / (r * r));
    assert!(
        (o.acceleration_m_s2 - a).abs() < 1e-3 * a,
        "{} vs {a}",
        o.acceleration_m_s2
    );
    // 3 kg m2 at r = 0.2876 m is 36 kg more to accelerate: 3 % less acceleration.
    let a_nominal = (2.0 * o.motor_torque_n_m[0] / r - resist) / (1130.0 + (j - 3.0) / (r * r));
    assert!(a < 0.975 * a_nominal);
    // The kinetic energy carries the extra inertia.
    let ke = 0.5 * 1130.0 * v * v + 0.5 * j * (v / r).powi(2);
    assert!((o.energy.kinetic_j - ke).abs() < 1e-9 * ke);
}

/// Full throttle in 1st to 4500 rpm with the clutch locked (conventional car).
fn at_shift_point(params: Params) -> ParallelHevPlant {
    let mut plant = ParallelHevPlant::new(params).unwrap();
    let inp = Inputs {
        throttle: 1.0,
        gear_request: 1,
        engine_on: true,
        ..Default::default()
    };
    let shift_speed = 4500.0 * std::f64::consts::PI / 30.0;
    while plant.outputs().engine_speed_rad_s < shift_speed || !plant.outputs().clutch_locked {
        plant.step(&inp, 1e-3).unwrap();
        assert!(plant.state().time_s < 20.0);
    }
    plant
}

#[test]
fn without_clutch_slip_the_shift_is_instantaneous() {
    let params = Params {
        effects: PlantEffects {
            ideal_shift: true,
            ..Default::default()
        },
        ..Params::default()
    };
    let mut plant = at_shift_point(params.clone());
    let gb = &params.gearbox;
    let (n1, n2) = (gb.overall_ratio(1), gb.overall_ratio(2));
    let r = params.body.tyre_radius_m;
    let o0 = plant.outputs();
    let (we0, wf0) = (o0.engine_speed_rad_s, o0.front_wheel_speed_rad_s);
    let loss0 = o0.energy.clutch_loss_j;
    let inp = Inputs {
        throttle: 1.0,
        gear_request: 2,
        engine_on: true,
        ..Default::default()
    };
    plant.step(&inp, 1e-3).unwrap();
    let o = plant.outputs();
    assert_eq!(o.gear, 2);
    assert!(o.clutch_locked && o.clutch_phase == ClutchPhase::Engaged.code());
    assert!((o.engine_speed_rad_s - n2 * o.front_wheel_speed_rad_s).abs() < 1e-9);
    // The lock-up is a plastic coupling of the engine (n2^2 I_e at the wheels, at we0 / n2) to
    // the car (m r^2 plus the wheel-side inertias, at wf0): it dissipates
    // 0.5 J1 J2 / (J1 + J2) (we0 / n2 - wf0)^2; the synchroniser adds a little for the gears.
    let ie = params.engine.inertia_kg_m2;
    let j1 = n2 * n2 * ie;
    let j2 = params.body.mass_kg * r * r
        + gb.wheels_inertia_kg_m2
        + gb.differential_inertia_kg_m2 * gb.differential_ratio.powi(2)
        + gb.gear_inertia_kg_m2(2) * n2 * n2;
    let hand = 0.5 * j1 * j2 / (j1 + j2) * (we0 / n2 - wf0).powi(2);
    let lost = o.energy.clutch_loss_j - loss0;
    assert!(lost >= hand && lost < 1.02 * hand, "{lost} vs {hand}");
    assert!(we0 / n1 - wf0 < 1e-9, "was locked in 1st");
    // No torque interruption: the car keeps accelerating through the shift.
    let mut min_accel = f64::MAX;
    for _ in 0..1000 {
        plant.step(&inp, 1e-3).unwrap();
        min_accel = min_accel.min(plant.outputs().acceleration_m_s2);
    }
    assert!(min_accel > 0.5, "{min_accel}");
    // With the slipping shift (the paper's) the car coasts for a good part of that second.
    let mut nominal = at_shift_point(Params::default());
    let mut min_nominal = f64::MAX;
    for _ in 0..1000 {
        nominal.step(&inp, 1e-3).unwrap();
        min_nominal = min_nominal.min(nominal.outputs().acceleration_m_s2);
    }
    assert!(min_nominal < 0.0, "{min_nominal}");
    assert!(plant.outputs().vehicle_speed_m_s > nominal.outputs().vehicle_speed_m_s + 0.3);
}

fn start_stop() -> StartStop {
    StartStop {
        starter_torque_n_m: 20.0,
        firing_speed_rad_s: 26.18,
        start_fuel_kg: 3e-4,
    }
}

#[test]
fn start_stop_cranks_for_the_hand_computed_time_then_enriches() {
    let params = Params {
        initial_engine_running: false,
        effects: PlantEffects {
            start_stop: Some(start_stop()),
            ..Default::default()
        },
        ..Params::default()
    };
    let mut plant = ParallelHevPlant::new(params).unwrap();
    let inp = Inputs {
        gear_request: 0,
        engine_on: true,
        ..Default::default()
    };
    // Cranking against the motoring friction held below the map's lowest speed (9.399 N m):
    // (20 - 9.399) / 0.1367 = 77.55 rad/s2, so 26.18 rad/s after 0.3376 s.
    let alpha = (20.0 - 9.399) / 0.1367;
    let t_fire = 26.18 / alpha;
    let mut fired_at = None;
    let map = EngineMap::geo_metro_1l().unwrap();
    let mut extra_seen = 0.0f64;
    for k in 1..=3000 {
        plant.step(&inp, 1e-3).unwrap();
        let o = plant.outputs();
        let t = k as f64 * 1e-3;
        if k == 200 {
            assert!(
                (o.engine_speed_rad_s - alpha * t).abs() < 0.1,
                "{}",
                o.engine_speed_rad_s
            );
            assert_eq!(o.starter_torque_n_m, 20.0);
            assert_eq!(o.fuel_used_ml, 0.0);
            assert_eq!(o.clutch_phase, ClutchPhase::Open.code());
        }
        if fired_at.is_none() && o.starter_torque_n_m == 0.0 {
            fired_at = Some(t);
        }
        if let Some(tf) = fired_at {
            if t > tf + 0.01 && t < tf + 0.9 {
                // The enrichment rides on the map's fuel rate: 0.3 g over 1 s.
                let w = plant.state().engine.speed_rad_s;
                let extra = o.fuel_rate_kg_s - map.fuel_rate_kg_s(w, o.engine_torque_n_m);
                extra_seen = extra_seen.max(extra);
            }
        }
    }
    let tf = fired_at.expect("never fired");
    assert!((tf - t_fire).abs() < 2e-3, "{tf} vs {t_fire}");
    assert!((extra_seen - 3e-4).abs() < 2e-5, "{extra_seen}");
    let o = plant.outputs();
    let idle = plant.params().engine.idle_speed_rad_s;
    assert!((o.engine_speed_rad_s - idle).abs() < 0.05 * idle);
    // Starter work: 20 N m over the 26.18 rad / 2 * t_fire of crank angle.
    let crank_angle = 0.5 * 26.18 * t_fire;
    let e = &o.energy;
    assert!((e.starter_work_j - 20.0 * crank_angle).abs() < 0.01 * 20.0 * crank_angle);
    assert!(e.residual_j().abs() < 1e-6 * e.fuel_energy_j, "{e:#?}");

    // The ideal starter of the nominal model: fires at once, never cranks.
    let mut ideal = ParallelHevPlant::new(Params {
        initial_engine_running: false,
        ..Params::default()
    })
    .unwrap();
    ideal.step(&inp, 0.1).unwrap();
    let o = ideal.outputs();
    assert!(o.fuel_rate_kg_s > 0.0 && o.starter_torque_n_m == 0.0);
    // It runs up under its own torque, three times faster than the starter cranks.
    assert!(
        o.engine_speed_rad_s > 3.0 * alpha * 0.1,
        "{}",
        o.engine_speed_rad_s
    );
}

#[test]
fn start_stop_audit_closes_through_stops_and_flying_restarts() {
    let params = Params {
        effects: PlantEffects {
            start_stop: Some(start_stop()),
            ..Default::default()
        },
        ..hybrid_params()
    };
    let mut plant = ParallelHevPlant::new(params).unwrap();
    let mut d = Driver {
        integral: 0.0,
        gear: 0,
    };
    let dt = 0.01;
    let mut cranked = 0.0;
    for k in 0..26_000 {
        let t = k as f64 * dt;
        let mut inp = d.inputs(&plant, t, dt);
        // Off while braking and standing, restarted while the motors launch the car.
        inp.engine_on = !(150.0..205.0).contains(&t);
        plant.step(&inp, dt).unwrap();
        if plant.outputs().starter_torque_n_m > 0.0 {
            cranked += dt;
        }
    }
    let e = plant.outputs().energy;
    let scale = e.engine_shaft_work_j.abs() + e.battery_chemical_j.abs();
    assert!(e.residual_j().abs() < 1e-4 * scale, "{e:#?}");
    assert!(e.starter_work_j > 0.0);
    // One restart from rest (the engine ran down while off): cranked about 0.34 s.
    assert!((0.3..0.4).contains(&cranked), "{cranked}");
}

fn shafts(k: f64, c: f64) -> Option<HalfShaft> {
    Some(HalfShaft {
        stiffness_n_m_per_rad: k,
        damping_n_m_s_per_rad: c,
    })
}

/// Tip-in in 4th at 50 km/h with compliant half-shafts: the twist after a throttle step.
fn tip_in(k: f64, c: f64) -> (ParallelHevPlant, Vec<f64>) {
    let params = Params {
        effects: PlantEffects {
            compliance: shafts(k, c),
            ..Default::default()
        },
        ..Params::default()
    };
    let (mut plant, d) = drive_to(params, 40.0);
    assert_eq!(plant.gear(), 4);
    let hold = Inputs {
        throttle: 0.3,
        gear_request: d.gear,
        engine_on: true,
        ..Default::default()
    };
    plant.step(&hold, 2.0).unwrap();
    let step = Inputs {
        throttle: 0.45,
        ..hold
    };
    let mut twist = Vec::new();
    for _ in 0..1500 {
        plant.step(&step, 1e-3).unwrap();
        assert!(plant.outputs().clutch_locked);
        twist.push(plant.outputs().front_shaft_twist_rad);
    }
    (plant, twist)
}

#[test]
fn compliant_shafts_shuffle_at_the_two_inertia_frequency() {
    let (k, h) = (15_000.0, 1e-3);
    let (plant, twist) = tip_in(k, 0.0);
    // Two inertias on the shaft: the driveline with the engine in 4th and the car with its
    // wheels, all at the wheels: w = sqrt(k (1 / J_d + 1 / J_v)).
    let p = plant.params();
    let gb = &p.gearbox;
    let n4 = gb.overall_ratio(4);
    let jd = (p.engine.inertia_kg_m2 + gb.gear_inertia_kg_m2(4)) * n4 * n4
        + gb.differential_inertia_kg_m2 * gb.differential_ratio.powi(2);
    let r = p.body.tyre_radius_m;
    let jv = p.body.mass_kg * r * r + gb.wheels_inertia_kg_m2;
    let w = (k * (1.0 / jd + 1.0 / jv)).sqrt();
    let period = 2.0 * std::f64::consts::PI / w;
    // Oscillation about the slowly drifting static twist: take crossings of the local mean
    // (a moving average over one hand-computed period).
    let m = (period / h).round() as usize;
    let mean = |i: usize| twist[i - m / 2..i + m / 2].iter().sum::<f64>() / m as f64;
    let ups: Vec<f64> = (m..twist.len() - m)
        .filter(|&i| twist[i - 1] < mean(i - 1) && twist[i] >= mean(i))
        .map(|i| i as f64 * h)
        .collect();
    assert!(ups.len() >= 5, "{ups:?}");
    let measured = (ups[ups.len() - 1] - ups[0]) / (ups.len() - 1) as f64;
    assert!(
        (measured / period - 1.0).abs() < 0.02,
        "{measured} vs {period}"
    );
}

#[test]
fn shaft_damping_decays_the_shuffle() {
    // Decay rate (c / 2) (1 / J_d + 1 / J_v), about 5.7 / s in 4th with c = 40 N m s/rad, plus
    // the engine's own damping: its torque falls with speed at part throttle (-dT/dw at the
    // engine, n^2 eta at the wheels), acting on the driveline side.
    let (k, c, h) = (15_000.0, 40.0, 1e-3);
    let (plant, twist) = tip_in(k, c);
    let p = plant.params();
    let gb = &p.gearbox;
    let n4 = gb.overall_ratio(4);
    let jd = (p.engine.inertia_kg_m2 + gb.gear_inertia_kg_m2(4)) * n4 * n4
        + gb.differential_inertia_kg_m2 * gb.differential_ratio.powi(2);
    let r = p.body.tyre_radius_m;
    let jv = p.body.mass_kg * r * r + gb.wheels_inertia_kg_m2;
    let map = EngineMap::geo_metro_1l().unwrap();
    let we = plant.outputs().engine_speed_rad_s;
    let c_engine =
        -(map.torque_n_m(we + 1.0, 0.45) - map.torque_n_m(we - 1.0, 0.45)) / 2.0 * n4 * n4 * 0.95;
    assert!(c_engine > 0.0 && c_engine < 0.1 * c, "{c_engine}");
    let rate = 0.5 * c * (1.0 / jd + 1.0 / jv) + 0.5 * c_engine / jd * jv / (jd + jv);
    let period = 2.0 * std::f64::consts::PI / (k * (1.0 / jd + 1.0 / jv)).sqrt();
    let m = (period / h).round() as usize;
    let swing = |t0: f64| {
        let i0 = (t0 / h) as usize;
        let w = &twist[i0..i0 + m];
        w.iter().cloned().fold(f64::MIN, f64::max) - w.iter().cloned().fold(f64::MAX, f64::min)
    };
    // Least-squares slope of ln(swing) over 0.05 .. 0.45 s.
    let pts: Vec<(f64, f64)> = (1..=9)
        .map(|i| {
            let t = 0.05 * i as f64;
            (t, swing(t).ln())
        })
        .collect();
    let n = pts.len() as f64;
    let (st, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (t, y)| (a + t, b + y));
    let (tm, ym) = (st / n, sy / n);
    let slope = pts.iter().map(|(t, y)| (t - tm) * (y - ym)).sum::<f64>()
        / pts.iter().map(|(t, _)| (t - tm).powi(2)).sum::<f64>();
    // Within 10 %: the road loads and the motoring torque's own speed dependence add a little.
    assert!(
        (-slope / rate - 1.0).abs() < 0.1,
        "decay {} vs {rate}",
        -slope
    );
}

#[test]
fn energy_audit_closes_with_each_effect() {
    let hybrid = hybrid_params();
    let cases: Vec<(&str, PlantEffects)> = vec![
        (
            "engine_lag",
            PlantEffects {
                engine_lag: Some(EngineLag {
                    time_constant_s: 0.25,
                }),
                ..Default::default()
            },
        ),
        (
            "driveline_losses",
            PlantEffects {
                driveline_losses: Some(DrivelineLosses {
                    constant_n_m: 15.0,
                    fraction: 0.05,
                }),
                ..Default::default()
            },
        ),
        (
            "rotating_inertia",
            PlantEffects {
                extra_rotating_inertia_kg_m2: 4.0,
                ..Default::default()
            },
        ),
        (
            "clutch_slip off",
            PlantEffects {
                ideal_shift: true,
                ..Default::default()
            },
        ),
        (
            "driveline_compliance",
            PlantEffects {
                compliance: shafts(15_000.0, 100.0),
                ..Default::default()
            },
        ),
        (
            "driveline_compliance stiff undamped",
            PlantEffects {
                compliance: shafts(1e5, 0.0),
                ..Default::default()
            },
        ),
        (
            "driveline_compliance soft",
            PlantEffects {
                compliance: shafts(1000.0, 20.0),
                ..Default::default()
            },
        ),
        (
            "tyre_slip",
            PlantEffects {
                tyre_slip: Some(slip_curve(10.0, 1.65)),
                ..Default::default()
            },
        ),
        (
            "tyre_slip soft, with compliance",
            PlantEffects {
                tyre_slip: Some(slip_curve(3.0, 1.3)),
                compliance: shafts(15_000.0, 100.0),
                ..Default::default()
            },
        ),
    ];
    for (name, fx) in cases {
        let (rel, e) = audit(with_effects(hybrid.clone(), fx));
        assert!(
            rel.abs() < 1e-4,
            "{name}: residual {rel} of the flow: {e:#?}"
        );
    }
}

fn slip_curve(b: f64, c: f64) -> SlipCurve {
    SlipCurve {
        stiffness_b: b,
        shape_c: c,
    }
}

#[test]
fn slip_curve_inverts_the_magic_formula() {
    let c = slip_curve(10.0, 1.65);
    // F = mu W sin(C atan(B s)) at s = 0.02: 0.9 * 4000 * sin(1.65 atan(0.2)).
    let f = 0.9 * 4000.0 * (1.65 * 0.2f64.atan()).sin();
    assert!((c.steady_slip(f, 4000.0, 0.9) - 0.02).abs() < 1e-12);
    assert!((c.steady_slip(-f, 4000.0, 0.9) + 0.02).abs() < 1e-12);
    // At or beyond the peak: the peak slip tan(pi / (2 C)) / B.
    let peak = (std::f64::consts::PI / 3.3).tan() / 10.0;
    assert!((c.steady_slip(5000.0, 4000.0, 0.9) - peak).abs() < 1e-12);
    assert_eq!(
        c.steady_slip(100.0, 0.0, 0.9),
        0.0,
        "an unloaded axle has no slip"
    );
    assert!(slip_curve(10.0, 1.0).validate().is_err());
    assert!(slip_curve(0.0, 1.65).validate().is_err());
    assert!(slip_curve(10.0, 1.65).validate().is_ok());
}

#[test]
fn tyre_slip_turns_the_driven_wheels_ahead_of_the_car_at_the_curve_slip() {
    // The electric launch (2 x 150 N m in-wheel at the rear, front wheels free): the rear tyres
    // carry the drive at the curve's slip, the motors turn with the slipping wheels, the front
    // tyres brake a little (they only spin their own inertia up).
    let curve = slip_curve(10.0, 1.65);
    let plain = electric_launch(PlantEffects::default());
    let plant = electric_launch(PlantEffects {
        tyre_slip: Some(curve),
        ..Default::default()
    });
    let o = plant.outputs();
    let p = &plant.params;
    let r = p.body.tyre_radius_m;
    let v = o.vehicle_speed_m_s;
    let (_, w_rear) = p.traction.axle_loads_n(
        p.body.mass_kg,
        p.body.gravity_m_per_s2,
        0.0,
        o.acceleration_m_s2,
    );
    let mu = p.traction.friction_coefficient;
    let f = o.rear_tractive_force_n;
    let s = ((f / (mu * w_rear)).asin() / 1.65).tan() / 10.0;
    // The slip follows the previous internal step's force (1 ms behind a slowly varying force).
    assert!(s > 0.005 && s < 0.05, "slip {s}");
    assert!(
        (o.rear_tyre_slip / s - 1.0).abs() < 1e-3,
        "{} vs {s}",
        o.rear_tyre_slip
    );
    let w = v / (r * (1.0 - o.rear_tyre_slip));
    assert!((o.rear_wheel_speed_rad_s / w - 1.0).abs() < 1e-12);
    assert!((o.motor_speed_rad_s[0] / w - 1.0).abs() < 1e-12);
    assert!(o.front_tyre_slip < 0.0 && o.front_tyre_slip > -1e-3);
    assert!(o.front_wheel_speed_rad_s < v / r);
    // Slipping costs drive: the car is a little slower than without slip for the same torque,
    // by about the slip's share of the rear wheels' inertia and the slip loss.
    let pv = plain.outputs().vehicle_speed_m_s;
    assert!(v < pv && v > 0.999 * pv, "{v} vs {pv}");
    // The slip power F v s / (1 - s) is lost and the ledger still closes.
    let e = &o.energy;
    let t = 0.5;
    let expect = 0.5 * f * v * s / (1.0 - s) * t;
    assert!(
        e.tyre_slip_loss_j > 0.5 * expect && e.tyre_slip_loss_j < 1.5 * expect,
        "{} vs about {expect}",
        e.tyre_slip_loss_j
    );
    assert!(e.residual_j().abs() < 1e-3 * e.battery_chemical_j, "{e:#?}");
}

#[test]
fn tyre_slip_raises_the_engine_speed_by_the_front_slip_in_gear() {
    // Engine-only drive on the test profile with a soft curve: with the clutch locked the engine
    // turns at n w_front = n v / (r (1 - s_front)).
    let fx = PlantEffects {
        tyre_slip: Some(slip_curve(3.0, 1.65)),
        ..Default::default()
    };
    let (plant, _) = drive_to(with_effects(Params::default(), fx), 40.0);
    let o = plant.outputs();
    assert!(o.clutch_locked && o.gear == 4);
    let r = plant.params.body.tyre_radius_m;
    let n = plant.params.gearbox.overall_ratio(4);
    let v = o.vehicle_speed_m_s;
    assert!(
        o.front_tyre_slip > 0.0,
        "cruising drives: {}",
        o.front_tyre_slip
    );
    let expect = n * v / (r * (1.0 - o.front_tyre_slip));
    assert!((o.engine_speed_rad_s / expect - 1.0).abs() < 1e-12);
    assert!((o.front_wheel_speed_rad_s * r / v - 1.0 / (1.0 - o.front_tyre_slip)).abs() < 1e-12);
}

/// Internal steps where the front slip moved back and forth by more than `threshold` in the
/// two steps before (a period-2 oscillation), over the 260 s test profile of the hybrid stepped
/// at 1 ms, so that every internal step is seen; steps next to a clutch lock-up (which takes
/// the slips out by design) are not counted. The count and the largest swing counted.
fn front_slip_flips(curve: SlipCurve, threshold: f64) -> (usize, f64) {
    let params = with_effects(
        hybrid_params(),
        PlantEffects {
            tyre_slip: Some(curve),
            ..Default::default()
        },
    );
    let mut plant = ParallelHevPlant::new(params).unwrap();
    let mut d = Driver {
        integral: 0.0,
        gear: 0,
    };
    let dt = 1e-3;
    let (mut s1, mut s2) = (0.0, 0.0);
    let (mut l1, mut l2) = (false, false);
    let (mut flips, mut largest) = (0, 0.0f64);
    for k in 0..260_000 {
        let inp = d.inputs(&plant, k as f64 * dt, dt);
        plant.step(&inp, dt).unwrap();
        let o = plant.outputs();
        let (s, l) = (o.front_tyre_slip, o.clutch_locked);
        let (d1, d0) = (s - s1, s1 - s2);
        let swing = d1.abs().min(d0.abs());
        if d1 * d0 < 0.0 && swing > threshold && l == l1 && l1 == l2 {
            flips += 1;
            largest = largest.max(swing);
        }
        (s2, s1, l2, l1) = (s1, s, l1, l);
    }
    (flips, largest)
}

#[test]
fn tyre_slip_relaxes_without_chattering_through_clutch_engagements_on_a_soft_curve() {
    // A soft, flat curve (B 4.5, C 1.3) on the hybrid's test profile. Taking the steady slip
    // of the previous step's force at once, and setting it after the clutch's lock-up test,
    // made the front slip swing back and forth every millisecond while a clutch slipped near
    // zero speed (the clutch torque's sign followed the wheel speed the slip set, the tyre
    // force followed the clutch torque): 4313 such steps here, swings up to 0.84. Relaxed with
    // the axle's time constant, and set before the lock-up test, 111 steps are left, all
    // below 0.01 (a clutch opening at a shift with the engine's torque near its capacity).
    let (flips, largest) = front_slip_flips(slip_curve(4.5, 1.3), 0.02);
    assert_eq!(flips, 0, "largest back-and-forth {largest}");
    let (small, largest) = front_slip_flips(slip_curve(4.5, 1.3), 2e-3);
    assert!(
        small < 400 && largest < 0.02,
        "{small} swings, up to {largest}"
    );
}

#[test]
fn relaxed_slip_follows_the_axle_time_constant() {
    let c = slip_curve(10.0, 1.65);
    let (w, mu, j, r, v, h) = (4000.0, 0.9, 2.0, 0.3, 10.0, 1e-3);
    let (s0, s1) = (0.01, 0.02);
    // By hand: the secant slope of F = mu W sin(C atan(B s)) between the two slips, the
    // drive factor (1 - s)^2, tau = J v / (g r^2 k).
    let f = |s: f64| mu * w * (1.65 * (10.0 * s).atan()).sin();
    let k = (f(s1) - f(s0)) / (s1 - s0);
    let tau = j * v / ((1.0 - s1) * (1.0 - s1) * r * r * k);
    let expect = s1 - (s1 - s0) * (-h / tau).exp();
    let got = c.relaxed_slip(s0, s1, w, mu, j, r, v, h);
    assert!((got - expect).abs() < 1e-15, "{got} vs {expect}");
    assert!(got > s0 && got < s1);
    // Braking (slip against the speed): no drive factor.
    let tau_b = j * v / (r * r * k);
    let expect_b = -s1 + (s1 - s0) * (-h / tau_b).exp();
    assert!((c.relaxed_slip(-s0, -s1, w, mu, j, r, v, h) - expect_b).abs() < 1e-15);
    // A stationary or unloaded axle takes the steady slip; so does an unchanged one.
    assert_eq!(c.relaxed_slip(s0, s1, w, mu, j, r, 0.0, h), s1);
    assert_eq!(c.relaxed_slip(s0, s1, 0.0, mu, j, r, v, h), s1);
    assert_eq!(c.relaxed_slip(s1, s1, w, mu, j, r, v, h), s1);
    // A long step settles; a heavy axle barely moves.
    assert!((c.relaxed_slip(s0, s1, w, mu, j, r, v, 10.0) - s1).abs() < 1e-12);
    assert!((c.relaxed_slip(s0, s1, w, mu, 1e6, r, v, h) - s0).abs() < 1e-6);
}
