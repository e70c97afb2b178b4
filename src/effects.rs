//! The effect catalogue: physical effects a plant FMU can switch on with a Boolean parameter
//! `effect_<name>`, declared in its modelDescription under
//! `VendorAnnotations/Tool[@name="hevfmu"]/Effects` (with the presets in
//! `Effects/Presets/Preset`, since FMI 2.0 lets a Tool element hold one element only; checked at build time by `build.rs`, which
//! also generates `ModelInfo::effects` and `ModelInfo::presets`).
//!
//! This module reads the same declaration back from any modelDescription text (a model of this
//! library or an FMU built elsewhere) and resolves each effect's parameters to their unit,
//! range and start value: `hevfmu effects [--fmu X.fmu] [--json]`.

use serde::Serialize;
use std::io::Read;
use std::path::Path;

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct EffectParameter {
    pub name: String,
    pub unit: Option<String>,
    pub start: Option<f64>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: String,
}

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Effect {
    pub name: String,
    pub flag: String,
    /// Start value of the flag: whether the nominal model has the effect.
    pub nominal: bool,
    pub parameters: Vec<EffectParameter>,
    /// Parameters whose change is this effect by another name (the model uses their sum).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub same_physics_as: Vec<String>,
    pub signals: Vec<String>,
    pub description: String,
    /// Causes outside the catalogue that leave the same trace in the signals.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub resembles: String,
}

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Preset {
    pub name: String,
    pub effects: Vec<String>,
}

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Catalogue {
    pub model: String,
    pub guid: String,
    pub effects: Vec<Effect>,
    pub presets: Vec<Preset>,
}

impl Catalogue {
    pub fn effect(&self, name: &str) -> Option<&Effect> {
        self.effects.iter().find(|e| e.name == name)
    }
}

/// The catalogue declared in a modelDescription text (empty when it declares none). Names that
/// do not resolve to variables are errors.
pub fn parse_model_description(xml: &str) -> Result<Catalogue, String> {
    let doc = roxmltree::Document::parse(xml).map_err(|e| format!("modelDescription: {e}"))?;
    let root = doc.root_element();
    let model = root.attribute("modelName").unwrap_or("").to_string();
    let guid = root.attribute("guid").unwrap_or("").to_string();
    let vars: Vec<roxmltree::Node> = root
        .descendants()
        .filter(|n| n.has_tag_name("ScalarVariable"))
        .collect();
    let var = |name: &str| vars.iter().find(|v| v.attribute("name") == Some(name));
    let num = |n: Option<roxmltree::Node>, a: &str| -> Option<f64> {
        n.and_then(|t| t.attribute(a)).and_then(|x| x.parse().ok())
    };
    let words = |n: roxmltree::Node, a: &str| -> Vec<String> {
        n.attribute(a)
            .unwrap_or("")
            .split_whitespace()
            .map(str::to_string)
            .collect()
    };
    let mut cat = Catalogue {
        model,
        guid,
        effects: Vec::new(),
        presets: Vec::new(),
    };
    let tool = root
        .children()
        .filter(|n| n.has_tag_name("VendorAnnotations"))
        .flat_map(|n| n.children())
        .find(|n| n.has_tag_name("Tool") && n.attribute("name") == Some("hevfmu"));
    let Some(tool) = tool else {
        return Ok(cat);
    };
    for e in tool.descendants().filter(|n| n.has_tag_name("Effect")) {
        let name = e
            .attribute("name")
            .ok_or("Effect without name")?
            .to_string();
        let flag = e.attribute("flag").unwrap_or("").to_string();
        let fv = var(&flag).ok_or(format!("effect {name}: flag {flag} is not a variable"))?;
        let ft = type_node(fv);
        if ft.map(|t| t.tag_name().name()) != Some("Boolean") {
            return Err(format!("effect {name}: flag {flag} is not a Boolean"));
        }
        let nominal = matches!(ft.and_then(|t| t.attribute("start")), Some("true" | "1"));
        let mut parameters = Vec::new();
        for p in words(e, "parameters") {
            let pv = var(&p).ok_or(format!("effect {name}: parameter {p} is not a variable"))?;
            let t = type_node(pv);
            parameters.push(EffectParameter {
                unit: t.and_then(|t| t.attribute("unit")).map(str::to_string),
                start: num(t, "start"),
                min: num(t, "min"),
                max: num(t, "max"),
                description: pv.attribute("description").unwrap_or("").to_string(),
                name: p,
            });
        }
        let signals = words(e, "signals");
        for s in &signals {
            var(s).ok_or(format!("effect {name}: signal {s} is not a variable"))?;
        }
        let same_physics_as = words(e, "same_physics_as");
        for q in &same_physics_as {
            var(q).ok_or(format!(
                "effect {name}: same_physics_as {q} is not a variable"
            ))?;
        }
        cat.effects.push(Effect {
            same_physics_as,
            description: e.attribute("description").unwrap_or("").to_string(),
            resembles: e.attribute("resembles").unwrap_or("").to_string(),
            name,
            flag,
            nominal,
            parameters,
            signals,
        });
    }
    for p in tool.descendants().filter(|n| n.has_tag_name("Preset")) {
        cat.presets.push(Preset {
            name: p.attribute("name").unwrap_or("").to_string(),
            effects: words(p, "effects"),
        });
    }
    Ok(cat)
}

/// The catalogues of the models of this library that declare effects.
pub fn library() -> Vec<Catalogue> {
    crate::models::REGISTRY
        .iter()
        .map(|e| (e.info)())
        .filter(|i| !i.effects.is_empty())
        .map(|i| {
            parse_model_description(i.model_description_xml)
                .expect("build.rs checked the catalogue")
        })
        .collect()
}

/// The catalogue declared in an FMU's modelDescription.xml.
pub fn from_fmu(path: &Path) -> Result<Catalogue, String> {
    let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut text = String::new();
    zip.by_name("modelDescription.xml")
        .map_err(|e| format!("{}: modelDescription.xml: {e}", path.display()))?
        .read_to_string(&mut text)
        .map_err(|e| format!("{}: modelDescription.xml: {e}", path.display()))?;
    parse_model_description(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn type_node<'a, 'i>(v: &roxmltree::Node<'a, 'i>) -> Option<roxmltree::Node<'a, 'i>> {
    v.children().find(|c| c.is_element())
}

fn fmt_num(x: Option<f64>) -> String {
    x.map(|v| format!("{v}")).unwrap_or_else(|| "-".into())
}

/// Human-readable listing.
pub fn render_text(cats: &[Catalogue]) -> String {
    let mut out = String::new();
    for c in cats {
        out.push_str(&format!("{}  {}\n", c.model, c.guid));
        if c.effects.is_empty() {
            out.push_str("  (no effects declared)\n");
        }
        for e in &c.effects {
            out.push_str(&format!(
                "  {:<26} {:<5} flag {}\n      {}\n      signals: {}\n",
                e.name,
                if e.nominal { "on" } else { "off" },
                e.flag,
                e.description,
                e.signals.join(" ")
            ));
            for p in &e.parameters {
                out.push_str(&format!(
                    "      {:<26} start {:<12} range [{}, {}] {}\n",
                    p.name,
                    fmt_num(p.start),
                    fmt_num(p.min),
                    fmt_num(p.max),
                    p.unit.as_deref().unwrap_or("")
                ));
            }
            if !e.same_physics_as.is_empty() {
                out.push_str(&format!(
                    "      same physics as: {} (diagnose names the effect first on a tie)\n",
                    e.same_physics_as.join(" ")
                ));
            }
            if !e.resembles.is_empty() {
                out.push_str(&format!(
                    "      looks like (outside the catalogue): {}\n",
                    e.resembles
                ));
            }
        }
        for p in &c.presets {
            out.push_str(&format!("  preset {}: {}\n", p.name, p.effects.join(" ")));
        }
    }
    if !cats.is_empty() {
        out.push_str(
            "beside these, diagnose ranks each fitted signal's sensor calibration, sensor(SIGNAL): \
             measured = gain x model + offset (--set 'sensor(SIGNAL).gain=G', .offset=B)\n",
        );
    }
    out
}

/// `hevfmu effects [--fmu X.fmu] [--json]`.
pub fn run(fmu: Option<&Path>, json: bool) -> Result<(), String> {
    let cats = match fmu {
        Some(p) => vec![from_fmu(p)?],
        None => library(),
    };
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&cats).map_err(|e| e.to_string())?
        );
    } else {
        print!("{}", render_text(&cats));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::vars::{Causality, Kind, Start, Variability};

    #[test]
    fn generated_tables_match_the_parsed_catalogue() {
        for e in crate::models::REGISTRY {
            let info = (e.info)();
            let cat = parse_model_description(info.model_description_xml).unwrap();
            assert_eq!(cat.effects.len(), info.effects.len(), "{}", info.model_name);
            for (g, p) in info.effects.iter().zip(&cat.effects) {
                assert_eq!(g.name, p.name);
                assert_eq!(g.flag, p.flag);
                let names: Vec<&str> = p.parameters.iter().map(|x| x.name.as_str()).collect();
                assert_eq!(g.parameters, names.as_slice());
                assert_eq!(g.signals, p.signals.as_slice());
                let flag = info.variable_by_name(g.flag).unwrap();
                assert_eq!(flag.kind, Kind::Boolean);
                assert_eq!(flag.causality, Causality::Parameter);
                assert_eq!(flag.variability, Variability::Fixed);
                for q in &p.parameters {
                    assert!(
                        q.min.unwrap() <= q.start.unwrap() && q.start.unwrap() <= q.max.unwrap()
                    );
                }
            }
            assert_eq!(cat.presets.len(), info.presets.len());
        }
    }

    /// The paper preset is the nominal model: exactly the effects whose flag starts true.
    #[test]
    fn paper_preset_is_the_nominal_model() {
        for name in ["VehicleBody", "ParallelHev"] {
            let info = (crate::models::find_by_name(name).unwrap().info)();
            let paper = info.preset("paper").unwrap();
            for e in info.effects {
                let on = matches!(
                    info.variable_by_name(e.flag).unwrap().start,
                    Start::Boolean(true)
                );
                assert_eq!(paper.effects.contains(&e.name), on, "{name}: {}", e.name);
            }
        }
        let vb = library();
        let vb = vb.iter().find(|c| c.model == "VehicleBody").unwrap();
        let names: Vec<&str> = vb.effects.iter().map(|e| e.name.as_str()).collect();
        for n in [
            "aero_drag",
            "rolling_speed_dependence",
            "rotating_inertia",
            "road_grade",
            "driveline_losses",
            "driveline_compliance",
            "tyre_slip",
        ] {
            assert!(names.contains(&n), "{n}");
        }
        let text = render_text(std::slice::from_ref(vb));
        assert!(text.contains("driveline_stiffness") && text.contains("N.m/rad"));
        assert!(text.contains("looks like (outside the catalogue): a drive-torque signal"));
        assert!(text.contains("sensor(SIGNAL).gain=G"));
        let lib = library();
        for e in lib.iter().flat_map(|c| &c.effects) {
            assert!(!e.resembles.trim().is_empty(), "{}: no look-alikes", e.name);
        }
        let phev = lib.iter().find(|c| c.model == "ParallelHev").unwrap();
        let ri = phev
            .effects
            .iter()
            .find(|e| e.name == "rotating_inertia")
            .unwrap();
        assert_eq!(ri.same_physics_as, ["wheels_inertia"]);
        assert!(render_text(std::slice::from_ref(phev)).contains("same physics as: wheels_inertia"));
    }

    #[test]
    fn unresolved_names_are_errors() {
        let xml = r#"<fmiModelDescription modelName="X" guid="g"><VendorAnnotations><Tool name="hevfmu"><Effects>
            <Effect name="a" flag="effect_a" parameters="nope" signals="" description=""/></Effects></Tool></VendorAnnotations>
            <ModelVariables><ScalarVariable name="effect_a"><Boolean start="false"/></ScalarVariable></ModelVariables></fmiModelDescription>"#;
        let e = parse_model_description(xml).unwrap_err();
        assert!(e.contains("nope"), "{e}");
        let none =
            parse_model_description(r#"<fmiModelDescription modelName="Y" guid="g"/>"#).unwrap();
        assert!(none.effects.is_empty());
    }
}
