//! The plants' internal step must not allocate (it runs a million times per cycle): count heap
//! allocations made by `step` with a counting global allocator.

use hevfmu::ann::engine_cmd::SHIPPED_ENGINE_ANN;
use hevfmu::components::engine_ann::EngineAnn;
use hevfmu::components::engine_lag::EngineLag;
use hevfmu::components::half_shaft::HalfShaft;
use hevfmu::components::planetary::ShaftCompliance;
use hevfmu::components::starter::StartStop;
use hevfmu::components::vehicle_body::DrivelineLosses;
use hevfmu::components::vehicle_body::GradeProfile;
use hevfmu::plants::parallel_hev::{
    Configuration, Inputs, MotorVariant, ParallelHevPlant, Params, PlantEffects, SlipCurve,
};
use hevfmu::plants::power_split_bus as bus;

/// Every optional effect of the plant on (the instantaneous shift instead of the slipping one).
fn every_effect() -> PlantEffects {
    PlantEffects {
        engine_lag: Some(EngineLag {
            time_constant_s: 0.2,
        }),
        driveline_losses: Some(DrivelineLosses {
            constant_n_m: 10.0,
            fraction: 0.03,
        }),
        extra_rotating_inertia_kg_m2: 1.0,
        ideal_shift: true,
        start_stop: Some(StartStop {
            starter_torque_n_m: 20.0,
            firing_speed_rad_s: 26.0,
            start_fuel_kg: 3e-4,
        }),
        compliance: Some(HalfShaft {
            stiffness_n_m_per_rad: 15_000.0,
            damping_n_m_s_per_rad: 100.0,
        }),
        tyre_slip: Some(SlipCurve {
            stiffness_b: 10.0,
            shape_c: 1.65,
        }),
    }
}
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Mutex;

/// The tests take turns (they are small; this keeps their timing apart).
static TURN: Mutex<()> = Mutex::new(());

struct Counting;
thread_local! {
    // Per thread: the test harness's own threads allocate while a test runs (reporting another
    // test's result), and that must not count against the step under test.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

fn count_one() {
    // try_with: the allocator also runs while thread-locals are torn down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_one();
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_one();
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn parallel_hev_step_does_not_allocate() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    for (cfg, all_effects) in [
        (Configuration::Conventional, false),
        (Configuration::Differential, false),
        (Configuration::InWheel, false),
        (Configuration::Conventional, true),
        (Configuration::InWheel, true),
    ] {
        let mut params = Params::new(cfg, MotorVariant::Kw12);
        params.initial_soc = 0.8;
        if all_effects {
            params.effects = every_effect();
        }
        let mut plant = ParallelHevPlant::new(params).expect("plant");
        let drive = Inputs {
            throttle: 0.4,
            gear_request: 1,
            motor_torque_request_n_m: 60.0,
            brake_torque_request_n_m: 0.0,
            road_grade_rad: 0.01,
            engine_on: true,
        };
        // Warm up (launch, first shift) outside the counted window.
        for _ in 0..2000 {
            plant.step(&drive, 1e-3).unwrap();
        }
        let before = allocations();
        for k in 0..20_000usize {
            // Shifts, regeneration and braking on the way: every branch of the step.
            let u = Inputs {
                gear_request: 1 + ((k / 4000) % 3) as i32,
                motor_torque_request_n_m: if k > 15_000 { -30.0 } else { 60.0 },
                brake_torque_request_n_m: if k > 18_000 { 800.0 } else { 0.0 },
                throttle: if k > 15_000 { 0.0 } else { 0.4 },
                // With the effects: a stop and a cranked restart.
                engine_on: !(all_effects && (9_000..11_000).contains(&k)),
                ..drive
            };
            plant.step(&u, 1e-3).unwrap();
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{cfg:?} (all effects: {all_effects}): step allocated {} times",
            after - before
        );
    }
}

#[test]
fn power_split_bus_step_does_not_allocate() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let nominal = bus::Params::default();
    let mut all = bus::Params::default();
    all.split.shaft_compliance = Some(ShaftCompliance {
        stiffness_n_m_per_rad: 1e5,
        damping_n_m_s_per_rad: 500.0,
    });
    all.effects = bus::BusEffects {
        grade_profile: Some(GradeProfile::parse("0:0,20:0.03,60:-0.02").unwrap()),
        regen_fraction: Some(0.3),
        engine_lag_time_constant_s: Some(0.2),
        driveline_losses: Some(DrivelineLosses {
            constant_n_m: 100.0,
            fraction: 0.03,
        }),
        engine_compression_torque_n_m: Some(300.0),
        tyre_slip: Some(hevfmu::components::slip_curve::SlipCurve {
            stiffness_b: 8.0,
            shape_c: 1.65,
        }),
    };
    for (name, params) in [("nominal", nominal), ("all effects", all)] {
        let ann = EngineAnn::from_json_str(SHIPPED_ENGINE_ANN).unwrap();
        let mut plant = bus::PowerSplitBusPlant::new(params, ann).expect("plant");
        let ev = bus::Inputs {
            mg2_load: 0.4,
            ..Default::default()
        };
        for _ in 0..1000 {
            plant.step(&ev, 1e-3).unwrap();
        }
        let before = allocations();
        for k in 0..20_000usize {
            // EV, cranking, EVT, fuel cut and regenerative braking with the friction brake.
            let u = match k / 4000 {
                0 => ev,
                1 => bus::Inputs {
                    mg1_load: 0.4,
                    mg2_load: 0.3,
                    ..Default::default()
                },
                2 | 3 => bus::Inputs {
                    fuel_rate_command_kg_s: 0.005,
                    mg1_load: -0.35,
                    mg2_load: 0.3,
                    ..Default::default()
                },
                _ => bus::Inputs {
                    mg2_load: -0.4,
                    brake_pressure_pa: 1.5e5,
                    ..Default::default()
                },
            };
            plant.step(&u, 1e-3).unwrap();
            if k % 10 == 9 {
                plant.take_interval_means();
            }
        }
        let after = allocations();
        assert_eq!(
            after - before,
            0,
            "{name}: step allocated {} times",
            after - before
        );
    }
}
