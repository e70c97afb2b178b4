//! Reports for people: one self-contained HTML file per command (inline SVG plots, no external
//! resources).

pub mod diagnose;
pub mod svg;

use crate::analysis::compare::Outcome;
use std::fmt::Write as _;
use svg::{escape, Chart, Line};

pub(crate) const STYLE: &str = "body{font-family:sans-serif;margin:24px;max-width:1150px;color:#222}\
h1{font-size:22px}h2{font-size:18px;margin-top:28px;border-bottom:1px solid #ccc}\
h3{font-size:15px}table{border-collapse:collapse;margin:8px 0;font-size:13px}\
td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#f0f0f0}\
td.l,th.l{text-align:left}.warn{background:#fff4d6;border:1px solid #e0c060;padding:6px 10px;\
margin:4px 0;font-size:13px}.bad{color:#b00;font-weight:bold}.ok{color:#080}\
.note{font-size:12px;color:#555}details{margin:6px 0}summary{cursor:pointer;padding:3px 0}svg{display:block;margin:6px 0}";

pub(crate) fn num(x: f64) -> String {
    if !x.is_finite() {
        return "-".into();
    }
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        format!("{x:.3e}")
    } else {
        format!("{x:.4}")
    }
}

fn opt(x: Option<f64>) -> String {
    x.map(num).unwrap_or_else(|| "-".into())
}

fn pct(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.2} %")).unwrap_or_else(|| "-".into())
}

/// The compare report.
pub fn compare_html(o: &Outcome) -> String {
    let r = &o.report;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>compare: {}</title>\
         <style>{STYLE}</style></head><body>",
        escape(&r.model)
    );
    let _ = write!(
        h,
        "<h1>{} against {}</h1><p>{} {}{}, {} samples from {} s to {} s; inputs replayed: {}; \
         parameters set: {}.</p>",
        escape(&r.model),
        escape(&r.measurements),
        if r.model_kind == "fmu" {
            "FMU"
        } else {
            "System"
        },
        escape(&r.model),
        match &r.master {
            Some(m) => format!(
                " ({} master, communication step {} s)",
                m.algorithm.label(),
                num(m.step_s)
            ),
            None => String::new(),
        },
        r.samples,
        num(r.start_s),
        num(r.stop_s),
        if r.inputs.is_empty() {
            "none".to_string()
        } else {
            escape(&r.inputs.join(", "))
        },
        if r.parameters.is_empty() {
            "none".to_string()
        } else {
            escape(
                &r.parameters
                    .iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            )
        }
    );
    for w in &r.warnings {
        let _ = write!(h, "<div class=\"warn\">warning: {}</div>", escape(w));
    }
    // Summary table.
    h.push_str(
        "<h2>Metrics per signal</h2><table><tr><th class=\"l\">signal</th><th>unit</th>\
        <th>n</th><th>RMSE</th><th>NRMSE</th><th>max error</th><th>at [s]</th><th>bias</th>\
        <th>R&sup2;</th><th>lag [s]</th><th>noise &sigma;</th><th>failing windows</th>\
        <th>affine map</th><th>RMSE after it</th></tr>",
    );
    for s in &r.signals {
        let m = &s.metrics;
        let nw = s.windows.len();
        let _ = write!(
            h,
            "<tr><td class=\"l\"><a href=\"#sig-{}\">{}</a></td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td class=\"{}\">{}</td><td>{}</td><td>{}</td></tr>",
            escape(&s.name),
            escape(&s.name),
            escape(s.unit.as_deref().unwrap_or("")),
            m.n,
            num(m.rmse),
            m.nrmse
                .map(|x| format!("{:.2} %", 100.0 * x))
                .unwrap_or_else(|| "-".into()),
            num(m.max_error),
            num(m.max_error_time_s),
            num(m.bias),
            opt(m.r2),
            opt(m.lag_s),
            num(s.noise_sigma),
            if nw > 0 { "bad" } else { "ok" },
            nw,
            s.calibration
                .as_ref()
                .map(|c| format!("{:.4} &times; {:+.4}", c.gain, c.offset))
                .unwrap_or_else(|| "-".into()),
            s.calibration
                .as_ref()
                .map(|c| num(c.rms_after))
                .unwrap_or_else(|| "-".into()),
        );
    }
    h.push_str(
        "</table><p class=\"note\">Residual = simulated &minus; measured; bias is its mean. \
        NRMSE = RMSE / range of the measurement. Lag &gt; 0: the measurement is delayed behind the \
        model. Noise &sigma;: MAD of the residual's first differences &times; 1.4826 / &radic;2. \
        Affine map: measured &asymp; gain &times; simulated + offset (least squares; not for \
        accumulated totals), what a sensor's scale or offset leaves: an RMSE after it near the \
        noise where the plain RMSE is far above it points at a sensor's calibration.</p>",
    );
    if !r.totals.is_empty() {
        h.push_str(
            "<h2>Fuel and energy</h2><table><tr><th class=\"l\">signal</th><th>unit</th>\
            <th>measured change</th><th>simulated change</th><th>error</th></tr>",
        );
        for t in &r.totals {
            let _ = write!(
                h,
                "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                escape(&t.signal),
                escape(t.unit.as_deref().unwrap_or("")),
                num(t.measured),
                num(t.simulated),
                pct(t.error_percent)
            );
        }
        h.push_str("</table>");
    }
    let j: Vec<_> = r
        .signals
        .iter()
        .filter_map(|s| Some((&s.name, s.j2951.as_ref()?)))
        .collect();
    if !j.is_empty() {
        h.push_str(
            "<h2>SAE J2951 drive quality</h2><table><tr><th class=\"l\">signal</th>\
            <th>ER</th><th>DR</th><th>EER</th><th>IWR</th><th>ASCR</th><th>RMSSE [km/h]</th>\
            <th>cycle energy meas. [J]</th><th>sim. [J]</th><th>distance meas. [m]</th>\
            <th>sim. [m]</th></tr>",
        );
        for (n, f) in &j {
            let _ = write!(
                h,
                "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
                 <td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                escape(n),
                pct(f.er_percent),
                pct(f.dr_percent),
                pct(f.eer_percent),
                pct(f.iwr_percent),
                pct(f.ascr_percent),
                num(f.rmsse_km_h),
                num(f.cycle_energy_target_j),
                num(f.cycle_energy_driven_j),
                num(f.distance_target_m),
                num(f.distance_driven_m)
            );
        }
        h.push_str("</table>");
        if let Some(rl) = &r.road_load {
            let _ = write!(
                h,
                "<p class=\"note\">Measured trace = target, simulated = driven. Road load \
                 F = {} + {}&middot;v + {}&middot;v&sup2; N, inertia {} &times; {} kg.</p>",
                num(rl.f0_n),
                num(rl.f1_n_s_m),
                num(rl.f2_n_s2_m2),
                rl.inertia_factor,
                num(rl.mass_kg)
            );
        }
    }
    // Windows.
    h.push_str("<h2>Failing windows</h2>");
    let any = r.signals.iter().any(|s| !s.windows.is_empty());
    if !any {
        h.push_str(
            "<p class=\"ok\">No window where the residual exceeds what the noise explains.</p>",
        );
    } else {
        let total: usize = r.signals.iter().map(|s| s.windows.len()).sum();
        for s in r.signals.iter().filter(|s| !s.windows.is_empty()) {
            let _ = write!(
                h,
                "<details{}><summary><b>{}</b>: {} window{}, {:.1} s in all</summary>",
                if total <= 12 { " open" } else { "" },
                escape(&s.name),
                s.windows.len(),
                if s.windows.len() > 1 { "s" } else { "" },
                s.windows.iter().map(|w| w.t1 - w.t0).sum::<f64>()
            );
            h.push_str(
                "<table><tr><th>from [s]</th><th>to [s]</th><th>peak |residual|</th>\
                 <th>mean residual</th><th class=\"l\">mode</th><th class=\"l\">events</th></tr>",
            );
            for w in &s.windows {
                let mut ev: Vec<String> = Vec::new();
                for e in w.annotation.events.iter().take(8) {
                    let detail = if e.detail.is_empty() {
                        String::new()
                    } else {
                        format!(" ({})", e.detail)
                    };
                    ev.push(escape(&format!("{} at {:.1} s{detail}", e.kind, e.time_s)));
                }
                if w.annotation.events.len() > 8 {
                    ev.push(format!("&hellip; {} more", w.annotation.events.len() - 8));
                }
                let _ = write!(
                    h,
                    "<tr><td>{:.2}</td><td>{:.2}</td><td>{}</td><td>{}</td>\
                     <td class=\"l\">{}</td><td class=\"l\">{}</td></tr>",
                    w.t0,
                    w.t1,
                    num(w.peak_abs_residual),
                    num(w.mean_residual),
                    escape(&w.annotation.mode),
                    ev.join("<br>")
                );
            }
            h.push_str("</table></details>");
        }
        h.push_str(
            "<p class=\"note\">A window: the residual, smoothed over 1 s, beyond the threshold \
             (k &times; noise &sigma;, at least a small fraction of the measured range) for \
             longer than the minimum duration. Mode and events come from the simulated traces \
             (events up to 1 s before the window count).</p>",
        );
    }
    // Plots.
    h.push_str("<h2>Traces</h2>");
    for (s, (name, meas, sim)) in r.signals.iter().zip(&o.signals) {
        let unit = s.unit.as_deref().unwrap_or("");
        let shade: Vec<(f64, f64)> = s.windows.iter().map(|w| (w.t0, w.t1)).collect();
        let res: Vec<f64> = sim.iter().zip(meas).map(|(a, b)| a - b).collect();
        let y_label = if unit.is_empty() {
            name.clone()
        } else {
            format!("{name} [{unit}]")
        };
        let _ = write!(h, "<h3 id=\"sig-{}\">{}</h3>", escape(name), escape(name));
        let c = Chart {
            title: &format!("{name}: measured and simulated"),
            y_label: &y_label,
            width: 1100,
            height: 300,
            lines: vec![
                Line {
                    label: "measured",
                    color: "#1f77b4",
                    x: &o.time,
                    y: meas,
                },
                Line {
                    label: "simulated",
                    color: "#d62728",
                    x: &o.time,
                    y: sim,
                },
            ],
            shade: &shade,
            hlines: vec![],
        };
        h.push_str(&c.render());
        let c = Chart {
            title: &format!(
                "residual (simulated - measured), failing windows shaded, threshold +-{}",
                num(s.threshold)
            ),
            y_label: &if unit.is_empty() {
                "residual".to_string()
            } else {
                format!("residual [{unit}]")
            },
            width: 1100,
            height: 220,
            lines: vec![Line {
                label: "",
                color: "#444",
                x: &o.time,
                y: &res,
            }],
            shade: &shade,
            hlines: vec![s.threshold, -s.threshold],
        };
        h.push_str(&c.render());
    }
    h.push_str("</body></html>\n");
    h
}
