//! The measurement chain between a model's output and a logged column: a sensor's affine
//! calibration `logged = gain x true + offset`.
//!
//! A wheel-speed sensor set up with the wrong tyre circumference, an accelerometer with a
//! bias, a current clamp with a wrong shunt value: the vehicle behaves as the model says and
//! only the logged trace is off. Such an error is outside every plant's effect catalogue, yet
//! it is common enough that `diagnose` ranks it beside the catalogue (see
//! [`super::diagnose`], "Sensor calibration"), and `compare` and `diagnose --apply` accept it
//! as a `--set`: `sensor(SIGNAL).gain=G` and `sensor(SIGNAL).offset=B` map the simulated
//! output `SIGNAL` (a compared column, for a system `component.variable`) onto what its
//! sensor would have logged. The map acts after the simulation, on the recorded trace only: a
//! controller in the loop sees what the model computes (the synthetic and measured records
//! this is made for were logged by the test rig, not by the controllers' own sensors).

use super::compare::SimTraces;

/// `name=value` sets of a run.
pub type Sets = Vec<(String, String)>;

/// One sensor's calibration map.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorMap {
    pub signal: String,
    pub gain: f64,
    pub offset: f64,
}

/// The `--set` name of signal `signal`'s sensor gain.
pub fn gain_name(signal: &str) -> String {
    format!("sensor({signal}).gain")
}

/// The `--set` name of signal `signal`'s sensor offset (in the signal's unit).
pub fn offset_name(signal: &str) -> String {
    format!("sensor({signal}).offset")
}

/// The candidate name `diagnose` gives signal `signal`'s sensor calibration.
pub fn candidate_name(signal: &str) -> String {
    format!("sensor({signal})")
}

/// Whether a candidate or parameter name is a sensor calibration's.
pub fn is_sensor(name: &str) -> bool {
    name.starts_with("sensor(")
}

/// `(signal, "gain" | "offset")` of a sensor `--set` name, None for any other name.
fn parse_name(name: &str) -> Option<(&str, &str)> {
    let rest = name.strip_prefix("sensor(")?;
    let (signal, field) = rest.rsplit_once(").")?;
    (!signal.is_empty() && matches!(field, "gain" | "offset")).then_some((signal, field))
}

/// The sets of a run split into the model's own and the sensor maps (in order of first
/// mention; a later set of the same field overrides an earlier one). An error names a sensor
/// set that is malformed or whose value is not a finite number.
pub fn split_sets(sets: &[(String, String)]) -> Result<(Sets, Vec<SensorMap>), String> {
    let mut model = Vec::new();
    let mut maps: Vec<SensorMap> = Vec::new();
    for (k, v) in sets {
        if !is_sensor(k) {
            model.push((k.clone(), v.clone()));
            continue;
        }
        let (signal, field) = parse_name(k).ok_or_else(|| {
            format!(
                "--set {k}={v}: a sensor calibration is set as sensor(SIGNAL).gain=G or \
                 sensor(SIGNAL).offset=B"
            )
        })?;
        let x: f64 = v
            .trim()
            .parse()
            .ok()
            .filter(|x: &f64| x.is_finite())
            .ok_or_else(|| format!("--set {k}={v}: '{v}' is not a finite number"))?;
        let i = match maps.iter().position(|m| m.signal == signal) {
            Some(i) => i,
            None => {
                maps.push(SensorMap {
                    signal: signal.to_string(),
                    gain: 1.0,
                    offset: 0.0,
                });
                maps.len() - 1
            }
        };
        if field == "gain" {
            maps[i].gain = x;
        } else {
            maps[i].offset = x;
        }
    }
    Ok((model, maps))
}

/// Apply `maps` to the recorded traces; an error names a map whose signal was not recorded.
pub fn apply(sim: &mut SimTraces, maps: &[SensorMap]) -> Result<(), String> {
    for m in maps {
        let col = sim
            .columns
            .iter()
            .position(|c| c.0 == m.signal)
            .ok_or_else(|| {
                let names: Vec<&str> = sim.columns.iter().map(|c| c.0.as_str()).collect();
                format!(
                    "--set {}: the simulation records no '{}' (it records {})",
                    gain_name(&m.signal),
                    m.signal,
                    names.join(", ")
                )
            })?;
        for x in sim.columns[col].1.iter_mut() {
            *x = m.gain * *x + m.offset;
        }
    }
    Ok(())
}

/// A sensor set of a system's component `prefix` (`component.`) renamed for the component
/// run alone (`sensor(component.x).gain` -> `sensor(x).gain`); None for any other set.
pub fn for_component(name: &str, prefix: &str) -> Option<String> {
    let (signal, field) = parse_name(name)?;
    let local = signal.strip_prefix(prefix)?;
    Some(format!("sensor({local}).{field}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(k: &str, v: &str) -> (String, String) {
        (k.to_string(), v.to_string())
    }

    #[test]
    fn sensor_sets_are_split_from_the_models_and_merged_per_signal() {
        let sets = [
            s("mass", "1200"),
            s("sensor(speed).gain", "1.03"),
            s("sensor(plant.soc).offset", "-0.01"),
            s("sensor(speed).offset", "0.2"),
            s("sensor(speed).gain", "1.04"),
        ];
        let (model, maps) = split_sets(&sets).unwrap();
        assert_eq!(model, vec![s("mass", "1200")]);
        assert_eq!(
            maps,
            vec![
                SensorMap {
                    signal: "speed".into(),
                    gain: 1.04,
                    offset: 0.2
                },
                SensorMap {
                    signal: "plant.soc".into(),
                    gain: 1.0,
                    offset: -0.01
                },
            ]
        );
    }

    #[test]
    fn malformed_sensor_sets_are_errors_naming_them() {
        for (k, v) in [
            ("sensor(speed).scale", "1"),
            ("sensor().gain", "1"),
            ("sensor(speed)", "1"),
            ("sensor(speed).gain", "NaN"),
            ("sensor(speed).offset", "x"),
        ] {
            let e = split_sets(&[s(k, v)]).unwrap_err();
            assert!(e.contains(k), "{e}");
        }
    }

    #[test]
    fn the_map_acts_on_its_signal_only() {
        let mut sim = SimTraces {
            time: vec![0.0, 1.0],
            columns: vec![
                ("speed".into(), vec![1.0, 2.0]),
                ("acc".into(), vec![3.0, 4.0]),
            ],
        };
        let map = SensorMap {
            signal: "speed".into(),
            gain: 2.0,
            offset: 0.5,
        };
        apply(&mut sim, std::slice::from_ref(&map)).unwrap();
        assert_eq!(sim.columns[0].1, vec![2.5, 4.5]);
        assert_eq!(sim.columns[1].1, vec![3.0, 4.0]);
        let e = apply(
            &mut sim,
            &[SensorMap {
                signal: "soc".into(),
                ..map
            }],
        )
        .unwrap_err();
        assert!(e.contains("'soc'") && e.contains("speed, acc"), "{e}");
    }

    #[test]
    fn a_components_sensor_sets_are_renamed_for_it_alone() {
        assert_eq!(
            for_component("sensor(plant.speed).gain", "plant.").as_deref(),
            Some("sensor(speed).gain")
        );
        assert_eq!(for_component("sensor(driver.x).gain", "plant."), None);
        assert_eq!(for_component("plant.mass", "plant."), None);
    }
}
