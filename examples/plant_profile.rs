//! Steps the in-wheel ParallelHev plant for a while (for profilers: callgrind, perf).
use hevfmu::plants::parallel_hev::{Configuration, Inputs, MotorVariant, ParallelHevPlant, Params};
fn main() {
    let mut params = Params::new(Configuration::InWheel, MotorVariant::Kw12);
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
    for _ in 0..200_000 {
        plant.step(&inputs, 1e-3).expect("step");
    }
    println!("{}", plant.outputs().vehicle_speed_m_s);
}
