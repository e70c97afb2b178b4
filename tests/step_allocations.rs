//! The plants' internal step must not allocate (it runs a million times per cycle): count heap
//! allocations made by `step` with a counting global allocator.

use hevfmu::components::engine_lag::EngineLag;
use hevfmu::components::half_shaft::HalfShaft;
use hevfmu::components::starter::StartStop;
use hevfmu::components::vehicle_body::DrivelineLosses;
use hevfmu::plants::parallel_hev::{
    Configuration, Inputs, MotorVariant, ParallelHevPlant, Params, PlantEffects,
};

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
    }
}
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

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
        let before = ALLOCATIONS.load(Ordering::SeqCst);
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
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "{cfg:?} (all effects: {all_effects}): step allocated {} times",
            after - before
        );
    }
}
