//! The plants' internal step must not allocate (it runs a million times per cycle): count heap
//! allocations made by `step` with a counting global allocator.

use hevfmu::ann::engine_cmd::SHIPPED_ENGINE_ANN;
use hevfmu::components::engine_ann::EngineAnn;
use hevfmu::components::planetary::ShaftCompliance;
use hevfmu::components::vehicle_body::{DrivelineLosses, GradeProfile};
use hevfmu::plants::parallel_hev::{Configuration, Inputs, MotorVariant, ParallelHevPlant, Params};
use hevfmu::plants::power_split_bus as bus;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// The counter is global: the tests take turns so that one's setup is not counted in another's
/// window.
static TURN: Mutex<()> = Mutex::new(());

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn parallel_hev_step_does_not_allocate() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    for cfg in [
        Configuration::Conventional,
        Configuration::Differential,
        Configuration::InWheel,
    ] {
        let mut params = Params::new(cfg, MotorVariant::Kw12);
        params.initial_soc = 0.8;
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
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for k in 0..20_000usize {
            // Shifts, regeneration and braking on the way: every branch of the step.
            let u = Inputs {
                gear_request: 1 + ((k / 4000) % 3) as i32,
                motor_torque_request_n_m: if k > 15_000 { -30.0 } else { 60.0 },
                brake_torque_request_n_m: if k > 18_000 { 800.0 } else { 0.0 },
                throttle: if k > 15_000 { 0.0 } else { 0.4 },
                ..drive
            };
            plant.step(&u, 1e-3).unwrap();
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "{cfg:?}: step allocated {} times",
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
        let before = ALLOCATIONS.load(Ordering::SeqCst);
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
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "{name}: step allocated {} times",
            after - before
        );
    }
}
