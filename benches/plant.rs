//! Internal steps per second of the ParallelHev and PowerSplitBus plants (criterion). The step
//! function must not allocate; the throughput is what bounds a closed-loop cycle run.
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

fn bench_bus(c: &mut Criterion) {
    use hevfmu::ann::engine_cmd::SHIPPED_ENGINE_ANN;
    use hevfmu::components::engine_ann::EngineAnn;
    use hevfmu::components::planetary::ShaftCompliance;
    use hevfmu::components::vehicle_body::{DrivelineLosses, GradeProfile};
    use hevfmu::plants::power_split_bus as bus;
    let mut group = c.benchmark_group("power_split_bus_internal_step");
    let mut all = bus::Params::default();
    all.split.shaft_compliance = Some(ShaftCompliance {
        stiffness_n_m_per_rad: 1e5,
        damping_n_m_s_per_rad: 500.0,
    });
    all.effects = bus::BusEffects {
        grade_profile: Some(GradeProfile::parse("0:0,200:0.03,600:-0.02").unwrap()),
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
    for (name, params) in [("paper", bus::Params::default()), ("all_effects", all)] {
        let params = bus::Params {
            initial_engine_speed_rad_s: 120.0,
            initial_vehicle_speed_m_s: 5.0,
            ..params
        };
        let ann = EngineAnn::from_json_str(SHIPPED_ENGINE_ANN).expect("ann");
        let mut plant = bus::PowerSplitBusPlant::new(params, ann).expect("plant");
        // EVT drive: engine fuelled, MG1 generating, MG2 assisting.
        let inputs = bus::Inputs {
            fuel_rate_command_kg_s: 0.005,
            mg1_load: -0.35,
            mg2_load: 0.2,
            ..Default::default()
        };
        for _ in 0..2000 {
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

criterion_group!(benches, bench_plant, bench_bus);
criterion_main!(benches);
