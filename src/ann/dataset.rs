//! Engine cycle/part datasets: one row per sample, CSV columns
//! `cycle,part,time_s,engine_speed_rad_s,fuel_rate_kg_s,engine_torque_n_m,segment`.

use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// Engine operating segment of a sample, as labelled by the data generator (or a human).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Segment {
    /// From the crank command (MG1 spinning a dead engine) until the engine has settled after
    /// combustion onset.
    Start,
    /// Fuelled operation above idle.
    Normal,
    /// From the fuel cut-off until standstill.
    Stop,
    /// Engine at rest.
    Off,
}

impl Segment {
    /// CSV spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Segment::Start => "start",
            Segment::Normal => "normal",
            Segment::Stop => "stop",
            Segment::Off => "off",
        }
    }

    /// Parses the CSV spelling.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "start" => Some(Segment::Start),
            "normal" => Some(Segment::Normal),
            "stop" => Some(Segment::Stop),
            "off" => Some(Segment::Off),
            _ => None,
        }
    }
}

/// One measured (or generated) engine sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Drive cycle number, 1-based.
    pub cycle: u32,
    /// Part within the cycle, 1-based.
    pub part: u32,
    /// Time since the start of the part.
    pub time_s: f64,
    /// Engine (carrier) speed.
    pub engine_speed_rad_s: f64,
    /// Fuel mass flow.
    pub fuel_rate_kg_s: f64,
    /// Engine brake torque.
    pub engine_torque_n_m: f64,
    /// Operating segment.
    pub segment: Segment,
}

/// Header line written and expected by the CSV functions.
pub const DATASET_HEADER: &str =
    "cycle,part,time_s,engine_speed_rad_s,fuel_rate_kg_s,engine_torque_n_m,segment";

/// Parses a dataset CSV. The header must list exactly the seven columns (any order); blank lines are
/// skipped. Errors name the 1-based line and the column.
pub fn read_dataset_csv(text: &str) -> Result<Vec<Sample>, String> {
    let mut lines = text.lines().enumerate();
    let header = loop {
        match lines.next() {
            None => return Err("dataset CSV: empty input (no header line)".into()),
            Some((_, l)) if l.trim().is_empty() => continue,
            Some((n, l)) => break (n + 1, l),
        }
    };
    let want: Vec<&str> = DATASET_HEADER.split(',').collect();
    let cols: Vec<&str> = header.1.split(',').map(|c| c.trim()).collect();
    let mut idx = [usize::MAX; 7];
    for (k, name) in want.iter().enumerate() {
        match cols.iter().position(|c| c == name) {
            Some(p) => idx[k] = p,
            None => {
                return Err(format!(
                "dataset CSV line {}: header lacks column `{name}` (expected `{DATASET_HEADER}`)",
                header.0
            ))
            }
        }
    }
    let mut out = Vec::new();
    let mut fields: Vec<&str> = Vec::with_capacity(cols.len());
    for (n, line) in lines {
        let line_no = n + 1;
        if line.trim().is_empty() {
            continue;
        }
        fields.clear();
        fields.extend(line.split(',').map(|c| c.trim()));
        if fields.len() != cols.len() {
            return Err(format!(
                "dataset CSV line {line_no}: {} fields, header has {}",
                fields.len(),
                cols.len()
            ));
        }
        let int = |k: usize| -> Result<u32, String> {
            let s = fields[idx[k]];
            s.parse::<u32>().map_err(|_| {
                format!(
                    "dataset CSV line {line_no}, column {} (`{}`): `{s}` is not a non-negative integer",
                    idx[k] + 1,
                    want[k]
                )
            })
        };
        let num = |k: usize| -> Result<f64, String> {
            let s = fields[idx[k]];
            match s.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(format!(
                    "dataset CSV line {line_no}, column {} (`{}`): `{s}` is not a finite number",
                    idx[k] + 1,
                    want[k]
                )),
            }
        };
        let seg_s = fields[idx[6]];
        let segment = Segment::parse(seg_s).ok_or_else(|| {
            format!(
                "dataset CSV line {line_no}, column {} (`segment`): `{seg_s}` is not one of start|normal|stop|off",
                idx[6] + 1
            )
        })?;
        out.push(Sample {
            cycle: int(0)?,
            part: int(1)?,
            time_s: num(2)?,
            engine_speed_rad_s: num(3)?,
            fuel_rate_kg_s: num(4)?,
            engine_torque_n_m: num(5)?,
            segment,
        });
    }
    Ok(out)
}

/// Writes a dataset in the format [`read_dataset_csv`] reads (round-trip exact: Rust's shortest
/// float formatting).
pub fn write_dataset_csv(samples: &[Sample]) -> String {
    let mut s = String::with_capacity(64 * (samples.len() + 1));
    s.push_str(DATASET_HEADER);
    s.push('\n');
    for x in samples {
        // Writing to a String cannot fail.
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            x.cycle,
            x.part,
            x.time_s,
            x.engine_speed_rad_s,
            x.fuel_rate_kg_s,
            x.engine_torque_n_m,
            x.segment.as_str()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact() {
        let v = vec![
            Sample {
                cycle: 1,
                part: 2,
                time_s: 0.1,
                engine_speed_rad_s: 123.456789,
                fuel_rate_kg_s: 1.0 / 3.0 * 1e-3,
                engine_torque_n_m: -57.25,
                segment: Segment::Stop,
            },
            Sample {
                cycle: 6,
                part: 10,
                time_s: 59.98,
                engine_speed_rad_s: 0.0,
                fuel_rate_kg_s: 0.0,
                engine_torque_n_m: 1.5e-3,
                segment: Segment::Off,
            },
        ];
        assert_eq!(read_dataset_csv(&write_dataset_csv(&v)).unwrap(), v);
    }

    #[test]
    fn columns_may_be_reordered() {
        let t = "segment,part,cycle,time_s,fuel_rate_kg_s,engine_speed_rad_s,engine_torque_n_m\n\
                 start,3,2,1.5,0.001,40.0,-60.0\n";
        let v = read_dataset_csv(t).unwrap();
        assert_eq!((v[0].cycle, v[0].part), (2, 3));
        assert_eq!(v[0].engine_speed_rad_s, 40.0);
        assert_eq!(v[0].segment, Segment::Start);
    }

    #[test]
    fn errors_name_line_and_column() {
        let h = DATASET_HEADER;
        let e = read_dataset_csv(&format!(
            "{h}\n1,1,0,10,0.001,5,normal\n1,1,0.1,abc,0.001,5,normal\n"
        ))
        .unwrap_err();
        assert!(
            e.contains("line 3") && e.contains("column 4") && e.contains("engine_speed_rad_s"),
            "{e}"
        );
        let e = read_dataset_csv(&format!("{h}\n1,1,0,10,0.001,5,idle\n")).unwrap_err();
        assert!(e.contains("line 2") && e.contains("column 7"), "{e}");
        let e = read_dataset_csv(&format!("{h}\n1,1,0,10,0.001\n")).unwrap_err();
        assert!(e.contains("line 2"), "{e}");
        let e = read_dataset_csv(&format!("{h}\n-1,1,0,10,0.001,5,off\n")).unwrap_err();
        assert!(e.contains("column 1") && e.contains("cycle"), "{e}");
        let e = read_dataset_csv(&format!("{h}\n1,1,0,10,NaN,5,off\n")).unwrap_err();
        assert!(e.contains("column 5"), "{e}");
        let e = read_dataset_csv("cycle,part,time_s\n").unwrap_err();
        assert!(
            e.contains("line 1") && e.contains("engine_speed_rad_s"),
            "{e}"
        );
        assert!(read_dataset_csv("").is_err());
    }
}
