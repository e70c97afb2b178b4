//! The papers' studies, computed by co-simulating the shipped systems.

pub mod bus_jerk;
pub mod parallel_hev;

use std::collections::HashMap;
use std::path::Path;

/// A results CSV read back: column name -> values.
pub struct Table {
    pub columns: Vec<String>,
    pub data: Vec<Vec<f64>>,
    index: HashMap<String, usize>,
}

impl Table {
    pub fn read(path: &Path) -> Result<Table, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
        let mut lines = text.lines();
        let header = lines
            .next()
            .ok_or_else(|| format!("{}: empty", path.display()))?;
        let columns: Vec<String> = header.split(',').map(|s| s.trim().to_string()).collect();
        let mut data = vec![Vec::new(); columns.len()];
        for (n, line) in lines.enumerate() {
            for (c, cell) in line.split(',').enumerate() {
                let x: f64 = cell.trim().parse().map_err(|_| {
                    format!(
                        "{}: line {}, column {}: '{cell}' is not a number",
                        path.display(),
                        n + 2,
                        c + 1
                    )
                })?;
                if c < data.len() {
                    data[c].push(x);
                }
            }
        }
        let index = columns
            .iter()
            .enumerate()
            .map(|(i, c)| (c.clone(), i))
            .collect();
        Ok(Table {
            columns,
            data,
            index,
        })
    }
    pub fn col(&self, name: &str) -> Result<&[f64], String> {
        self.index
            .get(name)
            .map(|&i| self.data[i].as_slice())
            .ok_or_else(|| format!("results have no column {name}"))
    }
    pub fn last(&self, name: &str) -> Result<f64, String> {
        self.col(name)?
            .last()
            .copied()
            .ok_or_else(|| format!("column {name} is empty"))
    }
}

/// Points (x, y) decimated to at most `n` for plotting.
pub fn decimate(x: &[f64], y: &[f64], n: usize) -> Vec<(f64, f64)> {
    let stride = (x.len() / n.max(1)).max(1);
    x.iter()
        .zip(y)
        .step_by(stride)
        .map(|(a, b)| (*a, *b))
        .collect()
}
