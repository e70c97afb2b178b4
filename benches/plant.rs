//! Internal steps per second of the ParallelHev plant (criterion). The step function must not
//! allocate; the throughput is what bounds a closed-loop cycle run.
use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use hevfmu::plants::parallel_hev::{Configuration, Inputs, MotorVariant, ParallelHevPlant, Params};

fn bench_plant(c: &mut Criterion) {
    let mut group = c.benchmark_group("parallel_hev_internal_step");
    for (name, cfg) in [
        ("conventional", Configuration::Conventional),
        ("in_wheel_12kw", Configuration::InWheel),
    ] {
        let mut params = Params::new(cfg, MotorVariant::Kw12);
        params.initial_soc = 0.8;
        let mut plant = ParallelHevPlant::new(params).expect("plant");
        let inputs = Inputs {
            throttle: 0.3,
            gear_request: 2,
            motor_torque_request_n_m: 40.0,
            brake_torque_request_n_m: 0.0,
            road_grade_rad: 0.0,
            engine_on: true,
        };
        // Get off the line first so the bench measures driving, not the launch.
        for _ in 0..5000 {
            plant.step(&inputs, 1e-3).expect("step");
        }
        group.throughput(Throughput::Elements(1000));
        group.bench_function(name, |b| {
            b.iter(|| {
                for _ in 0..1000 {
                    plant.step(black_box(&inputs), 1e-3).expect("step");
                }
                black_box(plant.outputs().vehicle_speed_m_s)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_plant);
criterion_main!(benches);
