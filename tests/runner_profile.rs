//! The runner's profile (what `hevfmu bench` reports): the share outside fmi2DoStep, and the
//! runner's own share outside every FMU call, without changing what the run computes.
mod common;

use common::system_ssd;
use hevfmu::runner::master::{Options, RunStats, System};

fn run(ssd: &std::path::Path, profile: bool, profile_calls: bool) -> (RunStats, Vec<u8>) {
    let opts = Options {
        stop_time: Some(20.0),
        progress: false,
        profile,
        profile_calls,
        ..Options::default()
    };
    let mut sys = System::load(ssd, &opts).unwrap();
    let mut csv = Vec::new();
    let stats = sys.run(&opts, &mut csv).unwrap();
    (stats, csv)
}

#[test]
fn timing_the_calls_splits_the_exchange_and_changes_no_result() {
    let dir = std::env::temp_dir().join(format!("hevfmu-profile-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let ssd = system_ssd(&dir, "hev12_iw");
    let (plain, csv_plain) = run(&ssd, false, false);
    let (steps_only, csv_steps) = run(&ssd, true, false);
    let (calls, csv_calls) = run(&ssd, true, true);
    assert_eq!(plain.steps, 2000);
    assert!(csv_plain == csv_steps && csv_plain == csv_calls);

    assert_eq!(plain.fmu_step_ticks + plain.fmu_call_ticks, 0);
    assert!(steps_only.fmu_step_ticks > 0);
    assert_eq!(
        steps_only.fmu_call_ticks, 0,
        "calls are timed only on request"
    );
    assert_eq!(steps_only.runner_own_share(), steps_only.runner_share());

    assert!(calls.fmu_call_ticks > 0);
    let (share, own) = (calls.runner_share(), calls.runner_own_share());
    assert!(
        0.0 < own && own < share && share < 1.0,
        "outside fmi2DoStep {share}, own {own}"
    );
    // By hand: what is not inside a step or a call is the runner's.
    let by_hand =
        1.0 - (calls.fmu_step_ticks + calls.fmu_call_ticks) as f64 / calls.run_ticks as f64;
    assert_eq!(own, by_hand);
    let _ = std::fs::remove_dir_all(&dir);
}
