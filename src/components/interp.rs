//! Table lookups shared by the component models.
//!
//! Both tables clamp at their edges: the published maps end where the measurements end, and
//! extrapolating a map (for instance an engine's torque curve) outside its range invents data.
//! Callers that need a different edge behaviour must handle it before calling `eval`.

use serde::{Deserialize, Serialize};

fn check_axis(name: &str, axis: &[f64]) -> Result<(), String> {
    if axis.len() < 2 {
        return Err(format!(
            "{name} axis needs at least 2 points, got {}",
            axis.len()
        ));
    }
    for (i, v) in axis.iter().enumerate() {
        if !v.is_finite() {
            return Err(format!("{name} axis point {i} is not finite ({v})"));
        }
    }
    for i in 1..axis.len() {
        if axis[i] <= axis[i - 1] {
            return Err(format!(
                "{name} axis must be strictly increasing: point {i} ({}) <= point {} ({})",
                axis[i],
                i - 1,
                axis[i - 1]
            ));
        }
    }
    Ok(())
}

/// Index `i` of the segment [axis[i], axis[i+1]] holding `x`, and the fraction along it, clamped.
fn locate(axis: &[f64], x: f64) -> (usize, f64) {
    let n = axis.len();
    // NaN compares false everywhere; mapping it to the lower edge keeps outputs finite.
    if x.is_nan() || x <= axis[0] {
        return (0, 0.0);
    }
    if x >= axis[n - 1] {
        return (n - 2, 1.0);
    }
    // First index with axis[k] > x; the segment starts one before it.
    let k = axis.partition_point(|&a| a <= x);
    let i = k - 1;
    let t = (x - axis[i]) / (axis[i + 1] - axis[i]);
    (i, t)
}

/// 1-D piecewise-linear table y(x).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Table1d {
    x: Vec<f64>,
    y: Vec<f64>,
}

impl Table1d {
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Result<Self, String> {
        check_axis("x", &x)?;
        if y.len() != x.len() {
            return Err(format!(
                "table has {} x points but {} y values",
                x.len(),
                y.len()
            ));
        }
        if let Some((i, v)) = y.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(format!("y value {i} is not finite ({v})"));
        }
        Ok(Self { x, y })
    }

    pub fn eval(&self, x: f64) -> f64 {
        let (i, t) = locate(&self.x, x);
        self.y[i] + t * (self.y[i + 1] - self.y[i])
    }

    pub fn x_min(&self) -> f64 {
        self.x[0]
    }

    pub fn x_max(&self) -> f64 {
        self.x[self.x.len() - 1]
    }

    pub fn x(&self) -> &[f64] {
        &self.x
    }

    pub fn y(&self) -> &[f64] {
        &self.y
    }
}

/// 2-D bilinear grid z(x, y); `z` is stored row-major with x as the slow index.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Grid2d {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

impl Grid2d {
    pub fn new(x: Vec<f64>, y: Vec<f64>, z: Vec<f64>) -> Result<Self, String> {
        check_axis("x", &x)?;
        check_axis("y", &y)?;
        if z.len() != x.len() * y.len() {
            return Err(format!(
                "grid needs {} x {} = {} values, got {}",
                x.len(),
                y.len(),
                x.len() * y.len(),
                z.len()
            ));
        }
        if let Some((i, v)) = z.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(format!(
                "grid value at x index {}, y index {} is not finite ({v})",
                i / y.len(),
                i % y.len()
            ));
        }
        Ok(Self { x, y, z })
    }

    fn at(&self, i: usize, j: usize) -> f64 {
        self.z[i * self.y.len() + j]
    }

    pub fn eval(&self, x: f64, y: f64) -> f64 {
        let (i, tx) = locate(&self.x, x);
        let (j, ty) = locate(&self.y, y);
        let z0 = self.at(i, j) + ty * (self.at(i, j + 1) - self.at(i, j));
        let z1 = self.at(i + 1, j) + ty * (self.at(i + 1, j + 1) - self.at(i + 1, j));
        z0 + tx * (z1 - z0)
    }

    pub fn x(&self) -> &[f64] {
        &self.x
    }

    pub fn y(&self) -> &[f64] {
        &self.y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_interpolation_and_clamping() {
        let t = Table1d::new(vec![0.0, 1.0, 3.0], vec![10.0, 20.0, 0.0]).unwrap();
        assert_eq!(t.eval(0.5), 15.0);
        // Second segment slope is -10 per unit: 20 - 10 * 1.5.
        assert_eq!(t.eval(2.5), 5.0);
        assert_eq!(t.eval(1.0), 20.0);
        assert_eq!(t.eval(-5.0), 10.0);
        assert_eq!(t.eval(99.0), 0.0);
        assert_eq!(t.eval(f64::NAN), 10.0);
    }

    #[test]
    fn rejects_bad_axes() {
        assert!(Table1d::new(vec![0.0, 0.0], vec![1.0, 2.0]).is_err());
        assert!(Table1d::new(vec![1.0, 0.0], vec![1.0, 2.0]).is_err());
        assert!(Table1d::new(vec![0.0], vec![1.0]).is_err());
        assert!(Table1d::new(vec![0.0, 1.0], vec![1.0]).is_err());
        assert!(Table1d::new(vec![0.0, f64::NAN], vec![1.0, 2.0]).is_err());
        assert!(Grid2d::new(vec![0.0, 1.0], vec![0.0, 1.0], vec![0.0; 3]).is_err());
    }

    #[test]
    fn bilinear_matches_hand_value() {
        // z = x + 10 y + x y is reproduced exactly by bilinear interpolation on any cell.
        let xs = vec![0.0, 2.0, 4.0];
        let ys = vec![0.0, 1.0];
        let mut z = Vec::new();
        for &x in &xs {
            for &y in &ys {
                z.push(x + 10.0 * y + x * y);
            }
        }
        let g = Grid2d::new(xs, ys, z).unwrap();
        let f = |x: f64, y: f64| x + 10.0 * y + x * y;
        assert!((g.eval(1.0, 0.5) - f(1.0, 0.5)).abs() < 1e-12);
        assert!((g.eval(3.0, 0.25) - f(3.0, 0.25)).abs() < 1e-12);
        // Clamped: beyond the grid the edge value is held.
        assert!((g.eval(10.0, 5.0) - f(4.0, 1.0)).abs() < 1e-12);
        assert!((g.eval(-1.0, -1.0) - f(0.0, 0.0)).abs() < 1e-12);
    }
}
