//! Replays the plant commands of a recorded closed-loop run (`hevfmu simulate` CSV of hev12_iw)
//! into the in-wheel ParallelHev plant in-process, for profilers that cannot read the line
//! tables of an FMU's dlopen-ed library.
use hevfmu::plants::parallel_hev::{Configuration, Inputs, MotorVariant, ParallelHevPlant, Params};
fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: plant_replay RESULTS.csv");
    let text = std::fs::read_to_string(path).expect("read");
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).expect(n);
    let (ct, cg, cm, cb, ce) = (
        col("pms.throttle"),
        col("pms.gear_request"),
        col("pms.motor_torque_request"),
        col("pms.brake_torque_request"),
        col("pms.engine_on"),
    );
    let mut plant = ParallelHevPlant::new(Params::new(Configuration::InWheel, MotorVariant::Kw12))
        .expect("plant");
    for l in lines.skip(1) {
        let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap_or(0.0)).collect();
        let inputs = Inputs {
            throttle: f[ct],
            gear_request: f[cg] as i32,
            motor_torque_request_n_m: f[cm],
            brake_torque_request_n_m: f[cb],
            road_grade_rad: 0.0,
            engine_on: f[ce] != 0.0,
        };
        // As the FMU steps it: one call of ten internal steps per communication step.
        plant
            .step_repeated(&inputs, 1e-3, 10, |_, _| {})
            .expect("step");
    }
    let o = plant.outputs();
    println!(
        "{} m {} ml soc {}",
        o.distance_m, o.fuel_used_ml, o.battery_soc
    );
}
