//! The optional effects of the parallel-HEV plant against hand calculations, and the energy
//! audit with each of them on.

use super::tests::{hybrid_params, run_drive, Driver};
use super::*;
use crate::components::engine_lag::EngineLag;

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
fn energy_audit_closes_with_each_effect() {
    let hybrid = hybrid_params();
    let cases: Vec<(&str, PlantEffects)> = vec![(
        "engine_lag",
        PlantEffects {
            engine_lag: Some(EngineLag {
                time_constant_s: 0.25,
            }),
        },
    )];
    for (name, fx) in cases {
        let (rel, e) = audit(with_effects(hybrid.clone(), fx));
        assert!(
            rel.abs() < 1e-4,
            "{name}: residual {rel} of the flow: {e:#?}"
        );
    }
}
