//! A drive cycle: speed over time, piecewise linear between the samples of a CSV file.
//!
//! File format: a header line `time_s,speed_mps`, then one `time,speed` row per line. Empty lines
//! and lines starting with `#` are skipped. Times must be finite and strictly increasing, speeds
//! finite and non-negative. Before the first sample the first speed is held, after the last
//! sample the last speed (the table clamps, see `interp.rs`).
//!
//! Errors name the file, the 1-based line and, for a bad field, the 1-based column.

use super::interp::Table1d;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DriveCycle {
    /// Where the cycle came from (for messages).
    pub name: String,
    speed: Table1d,
    /// Trapezoidal integral of the speed over the whole cycle.
    distance_m: f64,
}

const HEADER: [&str; 2] = ["time_s", "speed_mps"];

impl DriveCycle {
    /// Parse CSV text; `what` names the source in error messages (file name or path).
    pub fn parse(text: &str, what: &str) -> Result<DriveCycle, String> {
        let mut header_seen = false;
        let mut t: Vec<f64> = Vec::new();
        let mut v: Vec<f64> = Vec::new();
        let mut last_line = 0;
        // A spreadsheet's "CSV UTF-8" export starts with a byte-order mark.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        for (idx, raw) in text.lines().enumerate() {
            let line_no = idx + 1;
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(|f| f.trim()).collect();
            if !header_seen {
                header_seen = true;
                if fields != HEADER {
                    return Err(format!(
                        "{what}: line {line_no}: header must be 'time_s,speed_mps', got '{line}'"
                    ));
                }
                continue;
            }
            if fields.len() != 2 {
                let col = fields.len().min(2) + 1;
                return Err(format!(
                    "{what}: line {line_no}, column {col}: expected 2 columns (time_s,speed_mps), got {}",
                    fields.len()
                ));
            }
            let mut row = [0.0; 2];
            for (c, field) in fields.iter().enumerate() {
                let col = c + 1;
                let x: f64 = field.parse().map_err(|_| {
                    format!(
                        "{what}: line {line_no}, column {col} ({}): '{field}' is not a number",
                        HEADER[c]
                    )
                })?;
                if !x.is_finite() {
                    return Err(format!(
                        "{what}: line {line_no}, column {col} ({}): value {field} is not finite",
                        HEADER[c]
                    ));
                }
                row[c] = x;
            }
            if let Some(&prev) = t.last() {
                if row[0] <= prev {
                    return Err(format!(
                        "{what}: line {line_no}, column 1 (time_s): time {} is not after the previous time {prev} (line {last_line})",
                        row[0]
                    ));
                }
            }
            if row[1] < 0.0 {
                return Err(format!(
                    "{what}: line {line_no}, column 2 (speed_mps): speed {} is negative",
                    row[1]
                ));
            }
            t.push(row[0]);
            v.push(row[1]);
            last_line = line_no;
        }
        if !header_seen {
            return Err(format!(
                "{what}: the file is empty (expected a 'time_s,speed_mps' header)"
            ));
        }
        if t.len() < 2 {
            return Err(format!(
                "{what}: need at least 2 data rows, got {}",
                t.len()
            ));
        }
        let distance_m = t
            .windows(2)
            .zip(v.windows(2))
            .map(|(tw, vw)| 0.5 * (vw[0] + vw[1]) * (tw[1] - tw[0]))
            .sum();
        let speed = Table1d::new(t, v).map_err(|e| format!("{what}: {e}"))?;
        Ok(DriveCycle {
            name: what.to_string(),
            speed,
            distance_m,
        })
    }

    /// Cycle speed at `time_s`, linear between samples, held outside.
    pub fn speed_m_s(&self, time_s: f64) -> f64 {
        self.speed.eval(time_s)
    }

    /// Time of the last sample (the cycle is taken to start at its first sample's time,
    /// normally 0).
    pub fn duration_s(&self) -> f64 {
        self.speed.x_max()
    }

    pub fn start_s(&self) -> f64 {
        self.speed.x_min()
    }

    pub fn distance_m(&self) -> f64 {
        self.distance_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_byte_order_mark_before_the_header_is_accepted() {
        let c = DriveCycle::parse("\u{feff}time_s,speed_mps\r\n0,0\r\n10,5\r\n", "c.csv").unwrap();
        assert_eq!(c.speed_m_s(5.0), 2.5);
    }

    #[test]
    fn interpolates_linearly_and_holds_outside() {
        let c = DriveCycle::parse("time_s,speed_mps\n0,0\n10,5\n20,5\n30,0\n", "t.csv").unwrap();
        assert_eq!(c.speed_m_s(0.0), 0.0);
        assert!((c.speed_m_s(2.5) - 1.25).abs() < 1e-12);
        assert!((c.speed_m_s(15.0) - 5.0).abs() < 1e-12);
        assert!((c.speed_m_s(27.0) - 1.5).abs() < 1e-12);
        assert_eq!(c.speed_m_s(-1.0), 0.0);
        assert_eq!(c.speed_m_s(99.0), 0.0);
        assert_eq!(c.duration_s(), 30.0);
        // 0.5*5*10 + 5*10 + 0.5*5*10 = 100 m.
        assert!((c.distance_m() - 100.0).abs() < 1e-12);
    }

    #[test]
    fn shipped_cycles_match_their_readme() {
        let u = DriveCycle::parse(include_str!("../../data/cycles/udds.csv"), "udds.csv").unwrap();
        assert_eq!(u.duration_s(), 1369.0);
        assert!(
            (u.distance_m() / 1000.0 - 11.99).abs() < 0.01,
            "{}",
            u.distance_m()
        );
        let h =
            DriveCycle::parse(include_str!("../../data/cycles/hwfet.csv"), "hwfet.csv").unwrap();
        assert_eq!(h.duration_s(), 765.0);
        assert!(
            (h.distance_m() / 1000.0 - 16.5).abs() < 0.05,
            "{}",
            h.distance_m()
        );
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let e = DriveCycle::parse("time_s,speed_mps\n0,0\n1,abc\n", "my.csv").unwrap_err();
        assert!(
            e.contains("my.csv") && e.contains("line 3") && e.contains("column 2"),
            "{e}"
        );
        let e = DriveCycle::parse("time_s,speed_mps\n0,0\n\nx,1\n", "my.csv").unwrap_err();
        assert!(e.contains("line 4") && e.contains("column 1"), "{e}");
        let e = DriveCycle::parse("time_s,speed_mps\n0,0\n0,1\n", "my.csv").unwrap_err();
        assert!(e.contains("line 3") && e.contains("column 1"), "{e}");
        let e = DriveCycle::parse("time_s,speed_mps\n0,0\n1,-2\n", "my.csv").unwrap_err();
        assert!(e.contains("line 3") && e.contains("column 2"), "{e}");
        let e = DriveCycle::parse("time_s,speed_mps\n0,0\n1,2,3\n", "my.csv").unwrap_err();
        assert!(e.contains("line 3") && e.contains("column 3"), "{e}");
        let e = DriveCycle::parse("t,v\n0,0\n", "my.csv").unwrap_err();
        assert!(e.contains("line 1") && e.contains("header"), "{e}");
        let e = DriveCycle::parse("time_s,speed_mps\n0,0\n", "my.csv").unwrap_err();
        assert!(e.contains("2 data rows"), "{e}");
        let e = DriveCycle::parse("", "my.csv").unwrap_err();
        assert!(e.contains("empty"), "{e}");
    }
}
