//! Small hand-written SVG line charts for self-contained HTML reports: axes with round ticks,
//! polylines broken at gaps (NaN), shaded time windows and horizontal reference lines.

use std::fmt::Write as _;

pub struct Line<'a> {
    pub label: &'a str,
    pub color: &'a str,
    pub x: &'a [f64],
    pub y: &'a [f64],
}

pub struct Chart<'a> {
    pub title: &'a str,
    pub y_label: &'a str,
    pub width: u32,
    pub height: u32,
    pub lines: Vec<Line<'a>>,
    /// Shaded x intervals.
    pub shade: &'a [(f64, f64)],
    /// Dashed horizontal lines at these y values.
    pub hlines: Vec<f64>,
}

pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Round tick positions covering [lo, hi].
fn ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / n as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * span {
        out.push(if t.abs() < 1e-12 * span { 0.0 } else { t });
        t += step;
    }
    out
}

fn fmt_tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else {
        let s = format!("{v:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    }
}

/// Keep at most ~2 points per horizontal pixel (the first, min, max and last of each bucket), so
/// peaks survive decimation.
fn decimate(x: &[f64], y: &[f64], x0: f64, x1: f64, px: usize) -> Vec<(f64, f64)> {
    if x.len() <= 4 * px {
        return x.iter().copied().zip(y.iter().copied()).collect();
    }
    let mut out = Vec::with_capacity(4 * px);
    let bucket = |xv: f64| (((xv - x0) / (x1 - x0).max(1e-12)) * px as f64) as i64;
    let mut i = 0;
    while i < x.len() {
        let b = bucket(x[i]);
        let start = i;
        let (mut imin, mut imax) = (i, i);
        let mut gap = false;
        while i < x.len() && bucket(x[i]) == b {
            if !y[i].is_finite() {
                gap = true;
            } else {
                if !y[imin].is_finite() || y[i] < y[imin] {
                    imin = i;
                }
                if !y[imax].is_finite() || y[i] > y[imax] {
                    imax = i;
                }
            }
            i += 1;
        }
        let mut idx = vec![start, imin, imax, i - 1];
        idx.sort_unstable();
        idx.dedup();
        for k in idx {
            out.push((x[k], y[k]));
        }
        if gap {
            out.push((x[i - 1], f64::NAN));
        }
    }
    out
}

impl Chart<'_> {
    pub fn render(&self) -> String {
        let (w, h) = (self.width as f64, self.height as f64);
        let (ml, mr, mt, mb) = (70.0, 16.0, 28.0, 40.0);
        let (pw, ph) = (w - ml - mr, h - mt - mb);
        let mut xb = (f64::MAX, f64::MIN);
        let mut yb = (f64::MAX, f64::MIN);
        for l in &self.lines {
            for (x, y) in l.x.iter().zip(l.y) {
                if x.is_finite() && y.is_finite() {
                    xb = (xb.0.min(*x), xb.1.max(*x));
                    yb = (yb.0.min(*y), yb.1.max(*y));
                }
            }
        }
        for &y in &self.hlines {
            yb = (yb.0.min(y), yb.1.max(y));
        }
        if xb.0 > xb.1 {
            xb = (0.0, 1.0);
        }
        if yb.0 > yb.1 {
            yb = (0.0, 1.0);
        }
        if yb.1 - yb.0 < 1e-12 {
            yb = (yb.0 - 0.5, yb.1 + 0.5);
        }
        if xb.1 - xb.0 < 1e-12 {
            xb.1 = xb.0 + 1.0;
        }
        let pad = 0.05 * (yb.1 - yb.0);
        let yb = (yb.0 - pad, yb.1 + pad);
        let sx = |x: f64| ml + (x - xb.0) / (xb.1 - xb.0) * pw;
        let sy = |y: f64| mt + (yb.1 - y) / (yb.1 - yb.0) * ph;
        let mut s = String::new();
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
        );
        let _ = write!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
        let _ = write!(
            s,
            r#"<text x="{}" y="18" text-anchor="middle" font-size="14" font-weight="bold">{}</text>"#,
            ml + pw / 2.0,
            escape(self.title)
        );
        for &(a, b) in self.shade {
            let (a, b) = (a.max(xb.0), b.min(xb.1));
            if b >= a {
                let _ = write!(
                    s,
                    r##"<rect x="{:.1}" y="{mt}" width="{:.1}" height="{ph}" fill="#ffb3b3" fill-opacity="0.55"/>"##,
                    sx(a),
                    (sx(b) - sx(a)).max(1.5)
                );
            }
        }
        for t in ticks(yb.0, yb.1, 6) {
            let y = sy(t);
            let _ = write!(
                s,
                r##"<line x1="{ml}" x2="{}" y1="{y:.1}" y2="{y:.1}" stroke="#e4e4e4"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
                ml + pw,
                ml - 6.0,
                y + 4.0,
                fmt_tick(t)
            );
        }
        for t in ticks(xb.0, xb.1, 10) {
            let x = sx(t);
            let _ = write!(
                s,
                r##"<line x1="{x:.1}" x2="{x:.1}" y1="{mt}" y2="{}" stroke="#e4e4e4"/><text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"##,
                mt + ph,
                mt + ph + 16.0,
                fmt_tick(t)
            );
        }
        let _ = write!(
            s,
            r##"<rect x="{ml}" y="{mt}" width="{pw}" height="{ph}" fill="none" stroke="#444"/>"##
        );
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">time [s]</text>"#,
            ml + pw / 2.0,
            h - 6.0
        );
        let _ = write!(
            s,
            r#"<text transform="translate(14,{}) rotate(-90)" text-anchor="middle">{}</text>"#,
            mt + ph / 2.0,
            escape(self.y_label)
        );
        for &y in &self.hlines {
            let _ = write!(
                s,
                r##"<line x1="{ml}" x2="{}" y1="{:.1}" y2="{:.1}" stroke="#b00" stroke-dasharray="5,4"/>"##,
                ml + pw,
                sy(y),
                sy(y)
            );
        }
        for l in &self.lines {
            let pts = decimate(l.x, l.y, xb.0, xb.1, pw as usize);
            let mut seg = String::new();
            let flush = |seg: &mut String, s: &mut String| {
                if !seg.is_empty() {
                    let _ = write!(
                        s,
                        r#"<polyline fill="none" stroke="{}" stroke-width="1.5" points="{}"/>"#,
                        l.color,
                        seg.trim_end()
                    );
                    seg.clear();
                }
            };
            for (x, y) in pts {
                if x.is_finite() && y.is_finite() {
                    let _ = write!(seg, "{:.1},{:.1} ", sx(x), sy(y));
                } else {
                    flush(&mut seg, &mut s);
                }
            }
            flush(&mut seg, &mut s);
        }
        // Legend.
        let mut lx = ml + 10.0;
        for l in self.lines.iter().filter(|l| !l.label.is_empty()) {
            let _ = write!(
                s,
                r#"<line x1="{lx}" x2="{}" y1="{}" y2="{}" stroke="{}" stroke-width="3"/><text x="{}" y="{}">{}</text>"#,
                lx + 18.0,
                mt + 14.0,
                mt + 14.0,
                l.color,
                lx + 22.0,
                mt + 18.0,
                escape(l.label)
            );
            lx += 30.0 + 7.0 * l.label.len() as f64;
        }
        s.push_str("</svg>");
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover() {
        assert_eq!(ticks(0.0, 10.0, 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let t = ticks(-0.3, 0.7, 5);
        assert!(t.contains(&0.0) && t.len() >= 4);
    }

    #[test]
    fn decimation_keeps_peaks_and_breaks_at_gaps() {
        let x: Vec<f64> = (0..10_000).map(|i| i as f64).collect();
        let mut y = vec![0.0; 10_000];
        y[5000] = 7.0;
        y[7000] = f64::NAN;
        let d = decimate(&x, &y, 0.0, 9999.0, 100);
        assert!(d.len() < 1000);
        assert!(d.iter().any(|p| p.1 == 7.0));
        assert!(d.iter().any(|p| p.1.is_nan()));
    }

    #[test]
    fn svg_is_well_formed_and_escaped() {
        let x = [0.0, 1.0, 2.0];
        let y = [1.0, f64::NAN, 3.0];
        let c = Chart {
            title: "a<b",
            y_label: "m/s",
            width: 600,
            height: 200,
            lines: vec![Line {
                label: "measured",
                color: "#1f77b4",
                x: &x,
                y: &y,
            }],
            shade: &[(0.5, 1.5)],
            hlines: vec![0.5],
        };
        let s = c.render();
        assert!(s.starts_with("<svg") && s.ends_with("</svg>"));
        assert!(s.contains("a&lt;b"));
        assert!(roxmltree::Document::parse(&s).is_ok());
        assert_eq!(s.matches("<polyline").count(), 2);
    }
}
