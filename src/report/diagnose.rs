//! The diagnose report: verdict, candidate ranking with fitted parameters and intervals, the
//! nominal model's traces and residuals (failing windows shaded), and before/after with --apply.

use super::svg::{escape, Chart, Line};
use super::{num, STYLE};
use crate::analysis::compare::Outcome;
use crate::analysis::diagnose::DiagnoseOutcome;
use std::fmt::Write as _;

fn pct(x: Option<f64>) -> String {
    x.map(|v| format!("{:.2} %", 100.0 * v))
        .unwrap_or_else(|| "-".into())
}

fn traces(h: &mut String, o: &Outcome, after: Option<&Outcome>) {
    for (s, (name, meas, sim)) in o.report.signals.iter().zip(&o.signals) {
        let unit = s.unit.as_deref().unwrap_or("");
        let shade: Vec<(f64, f64)> = s.windows.iter().map(|w| (w.t0, w.t1)).collect();
        let res: Vec<f64> = sim.iter().zip(meas).map(|(a, b)| a - b).collect();
        let fixed = after.and_then(|a| a.signals.iter().find(|x| &x.0 == name));
        let res_after: Vec<f64> = fixed
            .map(|f| f.2.iter().zip(meas).map(|(a, b)| a - b).collect())
            .unwrap_or_default();
        let y = if unit.is_empty() {
            name.clone()
        } else {
            format!("{name} [{unit}]")
        };
        let _ = write!(h, "<h3>{}</h3>", escape(name));
        let mut lines = vec![
            Line {
                label: "measured",
                color: "#1f77b4",
                x: &o.time,
                y: meas,
            },
            Line {
                label: "nominal model",
                color: "#d62728",
                x: &o.time,
                y: sim,
            },
        ];
        if let Some(f) = fixed {
            lines.push(Line {
                label: "with the top candidate",
                color: "#2ca02c",
                x: &o.time,
                y: &f.2,
            });
        }
        h.push_str(
            &Chart {
                title: &format!("{name}: measured and simulated (failing windows shaded)"),
                y_label: &y,
                width: 1100,
                height: 300,
                lines,
                shade: &shade,
                hlines: vec![],
            }
            .render(),
        );
        let mut lines = vec![Line {
            label: "nominal",
            color: "#444",
            x: &o.time,
            y: &res,
        }];
        if fixed.is_some() {
            lines.push(Line {
                label: "after",
                color: "#2ca02c",
                x: &o.time,
                y: &res_after,
            });
        }
        h.push_str(
            &Chart {
                title: &format!(
                    "residual (simulated - measured), threshold +-{}",
                    num(s.threshold)
                ),
                y_label: "residual",
                width: 1100,
                height: 220,
                lines,
                shade: &shade,
                hlines: vec![s.threshold, -s.threshold],
            }
            .render(),
        );
    }
}

/// The diagnose report as one self-contained HTML file.
pub fn diagnose_html(d: &DiagnoseOutcome) -> String {
    let r = &d.diagnosis;
    let b = &d.baseline.report;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>diagnose: {}</title>\
         <style>{STYLE}</style></head><body><h1>Diagnosis of {} against {}</h1>",
        escape(&b.model),
        escape(&b.model),
        escape(&b.measurements)
    );
    let verdict = match (r.verdict.as_str(), r.ranking.first()) {
        ("none", _) | (_, None) => "<p class=\"ok\">Verdict: <b>none</b>: no candidate explains \
            the residual significantly and materially better than the nominal model on the \
            held-out data.</p>"
            .to_string(),
        (v, Some(top)) => format!(
            "<p class=\"bad\">Verdict: <b>{}</b>: {} explains {:.1} % of the held-out residual \
             (p = {:.2e}).</p>",
            escape(v),
            escape(&top.candidate),
            100.0 * top.explained_fraction,
            top.p_value
        ),
    };
    h.push_str(&verdict);
    if let Some(sc) = &d.diagnosis.second_cause {
        let _ = write!(
            h,
            "<p class=\"bad\">{}</p>",
            escape(&crate::analysis::diagnose::describe_second_cause(sc))
        );
    }
    if let Some(basis) = crate::analysis::diagnose::verdict_basis(d) {
        let _ = write!(
            h,
            "<p class=\"note\">The verdict was {}.</p>",
            escape(&basis)
        );
    }
    for w in &d.warnings {
        let _ = write!(h, "<div class=\"warn\">warning: {}</div>", escape(w));
    }
    let _ = write!(
        h,
        "<p class=\"note\">Fitted signals (noise &sigma;): {}. Training: even tenths of the \
         record, held out: odd tenths. Loss: {}.{}</p>",
        escape(
            &d.fitted_signals
                .iter()
                .map(|(n, s)| format!("{n} ({})", num(*s)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        match d.huber_threshold_sigma {
            Some(c) => format!(
                "Huber, squares within {} noise &sigma; and linear beyond (a closed loop's \
                 gear shift or engine start a few steps off does not steer the fit)",
                num(c)
            ),
            None => "least squares".to_string(),
        },
        match &d.stops_left_out {
            Some(x) if x.samples_left_out > 0 => format!(
                " Left out of fits and tests: the {} of {} samples within {} s of a standstill \
                 ({} below {} m/s; <code>--exclude-stops off</code> keeps them).",
                x.samples_left_out,
                x.samples,
                num(x.window_s),
                escape(&x.speed_signal),
                num(crate::analysis::diagnose::STOP_SPEED_M_S)
            ),
            _ => String::new(),
        }
    );
    h.push_str("<h2>Candidate ranking</h2>");
    if let Some(basis) = crate::analysis::diagnose::explained_basis(d) {
        let _ = write!(h, "<p class=\"note\">{}.</p>", escape(&capitalise(&basis)));
    }
    h.push_str(
        "<table><tr><th>#</th><th class=\"l\">candidate</th>\
         <th class=\"l\">kind</th><th>explained (held out)</th><th>p-value</th>\
         <th>removed RMS [&sigma;]</th><th class=\"l\">parameters: value [95 % interval] (nominal)</th>\
         <th class=\"l\">acts in [s]</th><th class=\"l\">fitted alongside: mismatches, sensor lags</th></tr>",
    );
    for (i, c) in r.ranking.iter().enumerate() {
        let det = d.details.iter().find(|x| x.candidate == c.candidate);
        let params: Vec<String> = c
            .parameters
            .iter()
            .map(|(k, e)| {
                format!(
                    "{k} = {} [{}, {}] {} ({})",
                    num(e.value),
                    num(e.ci_low),
                    num(e.ci_high),
                    e.unit,
                    det.and_then(|x| x.nominal.get(k))
                        .map(|v| num(*v))
                        .unwrap_or_default()
                )
            })
            .collect();
        // What the fit also moved: the other parameters' mismatches (only those beyond 0.05 %)
        // and the sensor lags.
        let alongside: Vec<String> = det
            .map(|x| {
                x.mismatches
                    .iter()
                    .filter(|(_, e)| e.abs() >= 5e-4)
                    .map(|(k, e)| format!("{k} {:+.2} %", 100.0 * e))
                    .chain(
                        x.sensor_lags_s
                            .iter()
                            .map(|(k, l)| format!("lag {k} {:.0} ms", 1e3 * l)),
                    )
                    .collect()
            })
            .unwrap_or_default();
        let win: Vec<String> = c
            .windows
            .iter()
            .take(6)
            .map(|w| format!("{:.0}&ndash;{:.0}", w[0], w[1]))
            .collect();
        let _ = write!(
            h,
            "<tr><td>{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td><td>{:.2e}</td>\
             <td>{}</td><td class=\"l\">{}</td><td class=\"l\">{}{}</td><td class=\"l\">{}</td></tr>",
            i + 1,
            escape(&c.candidate),
            escape(&c.kind),
            pct(Some(c.explained_fraction)),
            c.p_value,
            det.map(|x| num(x.removed_rms_sigma)).unwrap_or_default(),
            escape(&params.join("; ")),
            win.join(", "),
            if c.windows.len() > 6 { ", &hellip;" } else { "" },
            escape(&alongside.join(", "))
        );
    }
    h.push_str(
        "</table><p class=\"note\">Each candidate's parameters are fitted (Levenberg-Marquardt, \
         finite-difference sensitivities) on the training blocks; explained = 1 &minus; held-out \
         SSR with the candidate / held-out SSR of the nominal model; p from an F-test on the \
         held-out sums of squares with effective degrees of freedom (AR(1) autocorrelation), \
         against the nominal model with the other parameters' small mismatches (within \
         &plusmn;2 %) and the sensor lags fitted, as every candidate has them; \
         intervals from the Jacobian and the residual variance inflated by N/N<sub>eff</sub>. \
         A finding needs p &lt; 0.01 / candidates, explained &ge; 50 % and a removed RMS of at \
         least one noise &sigma;.</p>",
    );
    if !r.not_acting.is_empty() {
        let _ = write!(
            h,
            "<p class=\"note\">Not ranked: {} move no fitted signal of this record, switched on \
             or anywhere in their ranges, so no test can find them here.</p>",
            r.not_acting
                .iter()
                .map(|n| format!("<b>{}</b>", escape(n)))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if let Some(top) = r.ranking.first() {
        // Aliases have their own warning above: no record of these signals separates them.
        let tied: Vec<&String> = r
            .indistinguishable_from_top
            .iter()
            .filter(|n| !r.aliases_of_top.contains(n))
            .collect();
        if !tied.is_empty() {
            let others: Vec<String> = tied
                .iter()
                .map(|&n| {
                    let z = d
                        .details
                        .iter()
                        .find(|x| &x.candidate == n)
                        .and_then(|x| x.vuong_z_vs_top)
                        .map(|z| format!(" (z = {z:.2})"))
                        .unwrap_or_default();
                    format!("<b>{}</b>{z}", escape(n))
                })
                .collect();
            let _ = write!(
                h,
                "<p class=\"warn\">The held-out data cannot tell <b>{}</b> from {}: each is \
                 significant and material on its own, and their held-out sums of squares differ \
                 by less than {} standard errors (Vuong's test on the paired samples). They may \
                 be the same physics under two names, or the record lacks the operating points \
                 that would separate them; a measurement that sees one without the other \
                 decides.</p>",
                escape(&top.candidate),
                others.join(", "),
                crate::analysis::diagnose::VUONG_Z
            );
        }
    }
    if let Some(a) = &r.apply {
        let _ = write!(
            h,
            "<h2>After applying {}</h2><p>Rerun with {}; by hand: <code>{}</code></p>\
             <table><tr><th class=\"l\">signal</th><th>RMSE before</th><th>RMSE after</th>\
             <th>NRMSE before</th><th>NRMSE after</th><th>reduction</th><th>noise &sigma;</th>\
             <th title=\"the model's trace seen through the fitted first-order sensor lag: what \
             the sensor's own dynamics leave\">RMSE after, through the fitted sensor lag</th></tr>",
            escape(&a.candidate),
            escape(
                &a.sets
                    .iter()
                    .map(|(k, v)| format!("{k}={v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            escape(&a.compare_command)
        );
        if let Some(m) = &a.mismatches_refined {
            let _ = write!(
                h,
                "<p class=\"note\">{}</p>",
                escape(&crate::analysis::diagnose::describe_refinement(m))
            );
        }
        for s in &a.signals {
            let _ = write!(
                h,
                "<tr><td class=\"l\">{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
                 <td>{:.1} %</td><td>{}</td><td>{}</td></tr>",
                escape(&s.signal),
                num(s.rmse_before),
                num(s.rmse_after),
                pct(s.nrmse_before),
                pct(s.nrmse_after),
                s.reduction_percent,
                num(s.noise_sigma),
                match (s.sensor_lag_s, s.rmse_after_through_lag) {
                    (Some(l), Some(x)) => format!("{} ({:.3} s)", num(x), l),
                    _ => "&ndash;".to_string(),
                }
            );
        }
        h.push_str("</table>");
        if !a.windows.is_empty() {
            h.push_str(
                "<h3>Per failing window of the nominal model</h3><table><tr>\
                 <th class=\"l\">signal</th><th>from [s]</th><th>to [s]</th>\
                 <th>RMS before</th><th>RMS after</th></tr>",
            );
            for w in a.windows.iter().take(60) {
                let _ = write!(
                    h,
                    "<tr><td class=\"l\">{}</td><td>{:.1}</td><td>{:.1}</td><td>{}</td><td>{}</td></tr>",
                    escape(&w.signal),
                    w.t0,
                    w.t1,
                    num(w.rms_before),
                    num(w.rms_after)
                );
            }
            h.push_str("</table>");
        }
    }
    h.push_str("<h2>Traces of the nominal model</h2>");
    traces(&mut h, &d.baseline, d.after.as_ref());
    h.push_str("</body></html>\n");
    h
}

/// The sentence's first letter in upper case.
fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}
