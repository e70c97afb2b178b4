//! Replays the controller commands of a recorded bus run (`hevfmu simulate` CSV of bus_tcrl or
//! bus_original) into the PowerSplitBus plant in-process, for profilers that cannot read the
//! line tables of an FMU's dlopen-ed library:
//! `cargo run --profile profiling --example bus_replay RESULTS.csv`.
use hevfmu::components::engine_ann::EngineAnn;
use hevfmu::plants::power_split_bus::{Inputs, Params, PowerSplitBusPlant};
fn main() {
    let path = std::env::args()
        .nth(1)
        .expect("usage: bus_replay RESULTS.csv");
    let text = std::fs::read_to_string(path).expect("read");
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).expect(n);
    let (cf, c1, c2, cb) = (
        col("ctl.fuel_rate_command"),
        col("ctl.mg1_load"),
        col("ctl.mg2_load"),
        col("ctl.brake_pressure"),
    );
    let ann = EngineAnn::from_json_str(include_str!("../data/engine_ann.json")).expect("network");
    let mut plant = PowerSplitBusPlant::new(Params::default(), ann).expect("plant");
    for l in lines.skip(1) {
        let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap_or(0.0)).collect();
        let u = Inputs {
            fuel_rate_command_kg_s: f[cf],
            mg1_load: f[c1],
            mg2_load: f[c2],
            brake_pressure_pa: f[cb],
            road_grade_rad: 0.0,
        };
        // As the FMU steps it: ten internal steps per 10 ms communication step.
        for _ in 0..10 {
            plant.step(&u, 1e-3).expect("step");
        }
    }
    let o = plant.outputs();
    println!(
        "engine {} rad/s mg1 {} rad/s ring {} rad/s",
        o.engine_speed_rad_s, o.mg1_speed_rad_s, o.ring_speed_rad_s
    );
}
