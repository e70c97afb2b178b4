//! Table lookups shared by the component models.
//!
//! Both tables clamp at their edges: the published maps end where the measurements end, and
//! extrapolating a map (for instance an engine's torque curve) outside its range invents data.
//! Callers that need a different edge behaviour must handle it before calling `eval`.

use serde::{Deserialize, Serialize};
use std::cell::Cell;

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

/// The segment of an ascending axis (at least two points) that a scan from its start picks for
/// `x`: the first `i` with `x <= xs[i + 1]`, at most `n - 2`, and 0 below the start or for NaN.
/// The walk starts from `hint`, the segment the last look-up on this axis found, and leaves
/// the new one there: a plant's speeds and torques move little between look-ups, so most take
/// two comparisons instead of a walk from 0. Any hint gives the scan's segment, so the
/// interpolated values are the scan's to the bit.
#[inline]
pub fn scan_segment(xs: &[f64], x: f64, hint: &Cell<u32>) -> usize {
    let n = xs.len();
    let mut i = (hint.get() as usize).min(n - 2);
    while i > 0 && (x <= xs[i] || x.is_nan()) {
        i -= 1;
    }
    while i + 2 < n && x > xs[i + 1] {
        i += 1;
    }
    hint.set(i as u32);
    i
}

/// What [`scan_segment`] must agree with: the walk from the start of the axis (the tests'
/// reference).
#[cfg(test)]
pub fn scan_from_start(xs: &[f64], x: f64) -> usize {
    let mut i = 0;
    while i + 2 < xs.len() && x > xs[i + 1] {
        i += 1;
    }
    i
}

/// Index `i` of the segment [axis[i], axis[i+1]] holding `x`, and the fraction along it, clamped.
/// `index` (built from this axis, or empty) turns the search into a direct look-up.
#[inline]
fn locate(axis: &[f64], index: &AxisIndex, x: f64) -> (usize, f64) {
    let n = axis.len();
    // NaN compares false everywhere; mapping it to the lower edge keeps outputs finite.
    if x.is_nan() || x <= axis[0] {
        return (0, 0.0);
    }
    if x >= axis[n - 1] {
        return (n - 2, 1.0);
    }
    let i = index.segment(axis, x);
    let t = (x - axis[i]) / (axis[i + 1] - axis[i]);
    (i, t)
}

/// Uniform buckets over an axis, each naming the segment that holds its lower edge. The
/// bucket width is the narrowest segment (capped in count), so `x`'s bucket gives its segment
/// directly or one or two segments short of it; a short scan from there finds the same segment
/// the binary search would, in a few instructions instead of a search over the axis.
#[derive(Clone, Debug, Default)]
struct AxisIndex {
    x0: f64,
    buckets_per_unit: f64,
    segment_at: Vec<u32>,
    /// The segment found last: a plant's speeds and torques move little between its steps,
    /// so the next look-up mostly lands in the same segment and needs two comparisons only.
    /// (A hint, not state: any value gives the same segment, just found slower.)
    last: std::cell::Cell<u32>,
}

/// Derived from the axis (or absent after deserialization): tables are equal when their data is.
impl PartialEq for AxisIndex {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl AxisIndex {
    const MAX_BUCKETS: usize = 4096;

    fn new(axis: &[f64]) -> Self {
        let n = axis.len();
        let span = axis[n - 1] - axis[0];
        let narrowest = axis
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        let count = ((span / narrowest).ceil() as usize).clamp(1, Self::MAX_BUCKETS);
        let segment_at = (0..count)
            .map(|b| {
                let edge = axis[0] + span * b as f64 / count as f64;
                let k = axis.partition_point(|&a| a <= edge);
                k.saturating_sub(1).min(n - 2) as u32
            })
            .collect();
        Self {
            x0: axis[0],
            buckets_per_unit: count as f64 / span,
            segment_at,
            last: std::cell::Cell::new(0),
        }
    }

    /// The `i` with `axis[i] <= x < axis[i + 1]`, for `axis[0] < x < axis[n - 1]`.
    #[inline]
    fn segment(&self, axis: &[f64], x: f64) -> usize {
        if self.segment_at.is_empty() {
            // A table deserialized without its index: search.
            return axis.partition_point(|&a| a <= x) - 1;
        }
        let hint = self.last.get() as usize;
        // `hint + 1 < len` always holds (it was a segment of this axis), but the bounds checks
        // keep a stale hint from a replaced axis harmless.
        if let (Some(&lo), Some(&hi)) = (axis.get(hint), axis.get(hint + 1)) {
            if lo <= x && x < hi {
                return hint;
            }
        }
        let b = (((x - self.x0) * self.buckets_per_unit) as usize).min(self.segment_at.len() - 1);
        let mut i = self.segment_at[b] as usize;
        // Rounding of the bucket edges may put the guess one segment off either way.
        while axis[i + 1] <= x {
            i += 1;
        }
        while axis[i] > x {
            i -= 1;
        }
        self.last.set(i as u32);
        i
    }
}

/// 1-D piecewise-linear table y(x).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Table1d {
    x: Vec<f64>,
    y: Vec<f64>,
    #[serde(skip)]
    x_index: AxisIndex,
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
        let x_index = AxisIndex::new(&x);
        Ok(Self { x, y, x_index })
    }

    pub fn eval(&self, x: f64) -> f64 {
        let (i, t) = locate(&self.x, &self.x_index, x);
        self.y[i] + t * (self.y[i + 1] - self.y[i])
    }

    /// `(self.eval(x), other.eval(x))` with one look-up, for a table `other` on the same x axis
    /// (checked by length only; the caller built both from one axis).
    pub fn eval_pair(&self, other: &Table1d, x: f64) -> (f64, f64) {
        debug_assert_eq!(self.x, other.x);
        if other.y.len() != self.y.len() {
            return (self.eval(x), other.eval(x));
        }
        let (i, t) = locate(&self.x, &self.x_index, x);
        (
            self.y[i] + t * (self.y[i + 1] - self.y[i]),
            other.y[i] + t * (other.y[i + 1] - other.y[i]),
        )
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
    #[serde(skip)]
    x_index: AxisIndex,
    #[serde(skip)]
    y_index: AxisIndex,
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
        let (x_index, y_index) = (AxisIndex::new(&x), AxisIndex::new(&y));
        Ok(Self {
            x,
            y,
            z,
            x_index,
            y_index,
        })
    }

    fn at(&self, i: usize, j: usize) -> f64 {
        self.z[i * self.y.len() + j]
    }

    pub fn eval(&self, x: f64, y: f64) -> f64 {
        let (i, tx) = locate(&self.x, &self.x_index, x);
        let (j, ty) = locate(&self.y, &self.y_index, y);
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
    fn scan_segment_is_the_scan_from_the_start_on_even_and_uneven_axes() {
        let even: Vec<f64> = (0..=30).map(|v| v as f64).collect();
        let uneven = [0.0, 0.1, 0.3, 2.0, 2.5, 9.0, 40.0];
        let two = [0.0, 4.0];
        for xs in [&even[..], &uneven[..], &two[..]] {
            let mut xs_probe: Vec<f64> = (-40..=900).map(|k| k as f64 * 0.05).collect();
            xs_probe.extend_from_slice(xs);
            xs_probe.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.0]);
            // Whatever the last look-up left (in order, backwards, far beyond the axis).
            for hint0 in [0, 3, 1000] {
                let hint = Cell::new(hint0);
                for &x in xs_probe.iter().chain(xs_probe.iter().rev()) {
                    assert_eq!(
                        scan_segment(xs, x, &hint),
                        scan_from_start(xs, x),
                        "axis {xs:?}, x = {x}"
                    );
                }
            }
        }
        // By hand: on a breakpoint the lower segment, beyond the end the last one.
        let h = Cell::new(0);
        assert_eq!(scan_segment(&uneven, 2.0, &h), 2);
        assert_eq!(scan_segment(&uneven, 2.0001, &h), 3);
        assert_eq!(h.get(), 3);
        assert_eq!(scan_segment(&uneven, 100.0, &h), 5);
        assert_eq!(scan_segment(&uneven, f64::NAN, &h), 0);
    }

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
    fn indexed_look_up_finds_the_searched_segment() {
        // Uneven axes (one narrow segment among wide ones, and a long uniform one): every
        // point, including each breakpoint and its neighbours, lands where the binary search
        // puts it; a deserialized table (no index) gives the same values.
        let axes = [
            vec![0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
            vec![
                104.5, 149.2, 220.9, 292.5, 364.2, 435.9, 507.6, 579.2, 650.9,
            ],
            vec![-3.0, -2.999, 0.0, 1e-9, 7.0, 1000.0],
            (0..1371).map(|k| k as f64).collect(),
        ];
        for axis in axes {
            let index = AxisIndex::new(&axis);
            let searched = |x: f64| axis.partition_point(|&a| a <= x) - 1;
            let (lo, hi) = (axis[0], axis[axis.len() - 1]);
            let mut probes: Vec<f64> = (0..5000)
                .map(|k| lo + (hi - lo) * k as f64 / 4999.0)
                .collect();
            for &a in &axis {
                probes.extend([a, a.next_down(), a.next_up()]);
            }
            for x in probes.into_iter().filter(|&x| x > lo && x < hi) {
                assert_eq!(index.segment(&axis, x), searched(x), "x = {x}");
            }
            let ys: Vec<f64> = axis.iter().map(|a| a * a).collect();
            let t = Table1d::new(axis.clone(), ys).unwrap();
            let bare: Table1d = serde_json::from_str(&serde_json::to_string(&t).unwrap()).unwrap();
            for k in 0..=100 {
                let x = lo + (hi - lo) * k as f64 / 100.0;
                assert_eq!(t.eval(x).to_bits(), bare.eval(x).to_bits());
            }
        }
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
