//! SSP 1.0 `SystemStructure.ssd` and `.ssv` parameter sets (the subset a flat co-simulation of
//! FMUs needs: components, connectors, connections, parameter bindings, default experiment).

use std::path::Path;

pub const NS_SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
pub const NS_SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i64),
    Boolean(bool),
    String(String),
}

#[derive(Clone, Debug)]
pub struct Parameter {
    /// `component.variable` for system-level sets, `variable` for component-level sets.
    pub name: String,
    pub value: Value,
}

#[derive(Clone, Debug)]
pub struct ComponentDecl {
    pub name: String,
    /// Path of the FMU inside the SSP (or relative to the .ssd file).
    pub source: String,
    pub connectors: Vec<(String, String)>,
    pub parameters: Vec<Parameter>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Connection {
    pub start_element: String,
    pub start_connector: String,
    pub end_element: String,
    pub end_connector: String,
}

#[derive(Clone, Debug)]
pub struct SystemDecl {
    pub name: String,
    pub components: Vec<ComponentDecl>,
    pub connections: Vec<Connection>,
    /// System-level parameters, named `component.variable`.
    pub parameters: Vec<Parameter>,
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
}

fn pos_of(doc: &roxmltree::Document, node: roxmltree::Node) -> String {
    let p = doc.text_pos_at(node.range().start);
    format!("line {}, column {}", p.row, p.col)
}

fn attr<'a>(
    doc: &roxmltree::Document,
    file: &str,
    node: roxmltree::Node<'a, 'a>,
    name: &str,
) -> Result<&'a str, String> {
    node.attribute(name).ok_or_else(|| {
        format!(
            "{file}: {} at {} has no attribute '{name}'",
            node.tag_name().name(),
            pos_of(doc, node)
        )
    })
}

fn is(node: &roxmltree::Node, ns: &str, name: &str) -> bool {
    node.is_element() && node.tag_name().name() == name && node.tag_name().namespace() == Some(ns)
}

/// Parse an `.ssv` text (a `ssv:ParameterSet`).
pub fn parse_ssv(text: &str, file: &str) -> Result<Vec<Parameter>, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("{file}: {e}"))?;
    let root = doc.root_element();
    if !is(&root, NS_SSV, "ParameterSet") {
        return Err(format!("{file}: the root element must be ssv:ParameterSet"));
    }
    parameter_set(&doc, file, root)
}

fn parameter_set<'a>(
    doc: &roxmltree::Document,
    file: &str,
    set: roxmltree::Node<'a, 'a>,
) -> Result<Vec<Parameter>, String> {
    let mut out = Vec::new();
    for params in set.children().filter(|n| is(n, NS_SSV, "Parameters")) {
        for p in params.children().filter(|n| is(n, NS_SSV, "Parameter")) {
            let name = attr(doc, file, p, "name")?.to_string();
            let Some(v) = p.children().find(|n| n.is_element()) else {
                return Err(format!(
                    "{file}: parameter {name} at {} has no value",
                    pos_of(doc, p)
                ));
            };
            let raw = attr(doc, file, v, "value")?;
            let bad = || {
                format!(
                    "{file}: parameter {name} at {}: bad value '{raw}'",
                    pos_of(doc, v)
                )
            };
            let value = match v.tag_name().name() {
                "Real" => Value::Real(raw.trim().parse().map_err(|_| bad())?),
                "Integer" | "Enumeration" => Value::Integer(raw.trim().parse().map_err(|_| bad())?),
                "Boolean" => Value::Boolean(match raw.trim() {
                    "true" | "1" => true,
                    "false" | "0" => false,
                    _ => return Err(bad()),
                }),
                "String" => Value::String(raw.to_string()),
                other => {
                    return Err(format!(
                        "{file}: parameter {name}: unsupported type {other}"
                    ))
                }
            };
            out.push(Parameter { name, value });
        }
    }
    Ok(out)
}

/// Parameter bindings of an element: inline sets and `.ssv` files read through `read`.
fn bindings<'a>(
    doc: &roxmltree::Document,
    file: &str,
    element: roxmltree::Node<'a, 'a>,
    read: &dyn Fn(&str) -> Result<String, String>,
) -> Result<Vec<Parameter>, String> {
    let mut out = Vec::new();
    for pb in element
        .children()
        .filter(|n| is(n, NS_SSD, "ParameterBindings"))
    {
        for b in pb.children().filter(|n| is(n, NS_SSD, "ParameterBinding")) {
            let prefix = b.attribute("prefix").unwrap_or("");
            let mut params = Vec::new();
            if let Some(src) = b.attribute("source") {
                let text = read(src)?;
                params.extend(parse_ssv(&text, src)?);
            }
            for pv in b.children().filter(|n| is(n, NS_SSD, "ParameterValues")) {
                for set in pv.children().filter(|n| is(n, NS_SSV, "ParameterSet")) {
                    params.extend(parameter_set(doc, file, set)?);
                }
            }
            for mut p in params {
                if !prefix.is_empty() {
                    p.name = match p.name.strip_prefix(prefix) {
                        Some(rest) => rest.to_string(),
                        None => continue,
                    };
                }
                out.push(p);
            }
        }
    }
    Ok(out)
}

/// Parse `SystemStructure.ssd`; `read` resolves a resource path (e.g. an .ssv) to its text.
pub fn parse_ssd(
    text: &str,
    file: &str,
    read: &dyn Fn(&str) -> Result<String, String>,
) -> Result<SystemDecl, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("{file}: {e}"))?;
    let root = doc.root_element();
    if !is(&root, NS_SSD, "SystemStructureDescription") {
        return Err(format!(
            "{file}: the root element must be ssd:SystemStructureDescription (namespace {NS_SSD})"
        ));
    }
    let system = root
        .children()
        .find(|n| is(n, NS_SSD, "System"))
        .ok_or_else(|| format!("{file}: no ssd:System"))?;
    let mut decl = SystemDecl {
        name: attr(&doc, file, system, "name")?.to_string(),
        components: Vec::new(),
        connections: Vec::new(),
        parameters: bindings(&doc, file, system, read)?,
        start_time: None,
        stop_time: None,
    };
    if let Some(elements) = system.children().find(|n| is(n, NS_SSD, "Elements")) {
        for c in elements.children().filter(|n| n.is_element()) {
            if is(&c, NS_SSD, "System") {
                return Err(format!(
                    "{file}: nested systems (at {}) are not supported; flatten the system",
                    pos_of(&doc, c)
                ));
            }
            if !is(&c, NS_SSD, "Component") {
                continue;
            }
            let ty = c
                .attribute("type")
                .unwrap_or("application/x-fmu-sharedlibrary");
            if ty != "application/x-fmu-sharedlibrary" {
                return Err(format!(
                    "{file}: component at {} has type {ty}; only FMUs are supported",
                    pos_of(&doc, c)
                ));
            }
            let mut connectors = Vec::new();
            for cs in c.children().filter(|n| is(n, NS_SSD, "Connectors")) {
                for k in cs.children().filter(|n| is(n, NS_SSD, "Connector")) {
                    connectors.push((
                        attr(&doc, file, k, "name")?.to_string(),
                        attr(&doc, file, k, "kind")?.to_string(),
                    ));
                }
            }
            decl.components.push(ComponentDecl {
                name: attr(&doc, file, c, "name")?.to_string(),
                source: attr(&doc, file, c, "source")?.to_string(),
                connectors,
                parameters: bindings(&doc, file, c, read)?,
            });
        }
    }
    if let Some(conns) = system.children().find(|n| is(n, NS_SSD, "Connections")) {
        for c in conns.children().filter(|n| is(n, NS_SSD, "Connection")) {
            let conn = Connection {
                start_element: c.attribute("startElement").unwrap_or("").to_string(),
                start_connector: attr(&doc, file, c, "startConnector")?.to_string(),
                end_element: c.attribute("endElement").unwrap_or("").to_string(),
                end_connector: attr(&doc, file, c, "endConnector")?.to_string(),
            };
            for el in [&conn.start_element, &conn.end_element] {
                if !decl.components.iter().any(|k| &k.name == el) {
                    return Err(format!(
                        "{file}: connection at {} names element '{el}', which is not a component of the system",
                        pos_of(&doc, c)
                    ));
                }
            }
            decl.connections.push(conn);
        }
    }
    if let Some(de) = root.children().find(|n| is(n, NS_SSD, "DefaultExperiment")) {
        let num = |name: &str| -> Result<Option<f64>, String> {
            de.attribute(name)
                .map(|s| {
                    s.trim().parse().map_err(|_| {
                        format!("{file}: DefaultExperiment {name}='{s}' is not a number")
                    })
                })
                .transpose()
        };
        decl.start_time = num("startTime")?;
        decl.stop_time = num("stopTime")?;
    }
    Ok(decl)
}

/// Read a resource next to a bare `.ssd` file.
pub fn reader_for_dir(dir: &Path) -> impl Fn(&str) -> Result<String, String> + '_ {
    move |rel: &str| {
        let p = crate::runner::archive::safe_relative(rel)
            .map(|r| dir.join(r))
            .ok_or_else(|| format!("resource path '{rel}' escapes the system folder"))?;
        std::fs::read_to_string(&p).map_err(|e| format!("cannot read {}: {e}", p.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SSD: &str = r#"<?xml version="1.0"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="s">
  <ssd:System name="s">
    <ssd:ParameterBindings><ssd:ParameterBinding source="resources/p.ssv"/></ssd:ParameterBindings>
    <ssd:Elements>
      <ssd:Component name="a" source="resources/A.fmu">
        <ssd:Connectors><ssd:Connector name="y" kind="output"/></ssd:Connectors>
        <ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
          <ssv:ParameterSet version="1.0" name="x"><ssv:Parameters>
            <ssv:Parameter name="k"><ssv:Integer value="3"/></ssv:Parameter>
          </ssv:Parameters></ssv:ParameterSet>
        </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>
      </ssd:Component>
      <ssd:Component name="b" source="resources/B.fmu"/>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0" stopTime="12.5"/>
</ssd:SystemStructureDescription>"#;

    const SSV: &str = r#"<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="p">
  <ssv:Parameters>
    <ssv:Parameter name="a.m"><ssv:Real value="980"/></ssv:Parameter>
    <ssv:Parameter name="b.on"><ssv:Boolean value="true"/></ssv:Parameter>
  </ssv:Parameters></ssv:ParameterSet>"#;

    #[test]
    fn parses_components_connections_parameters_and_experiment() {
        let read = |p: &str| {
            assert_eq!(p, "resources/p.ssv");
            Ok(SSV.to_string())
        };
        let s = parse_ssd(SSD, "t.ssd", &read).unwrap();
        assert_eq!(s.components.len(), 2);
        assert_eq!(s.components[0].parameters[0].value, Value::Integer(3));
        assert_eq!(s.connections[0].end_connector, "u");
        assert_eq!(s.parameters[0].name, "a.m");
        assert_eq!(s.parameters[0].value, Value::Real(980.0));
        assert_eq!(s.parameters[1].value, Value::Boolean(true));
        assert_eq!(s.stop_time, Some(12.5));
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let bad = SSD.replace("endElement=\"b\"", "endElement=\"zz\"");
        let e = parse_ssd(&bad, "t.ssd", &|_| Ok(SSV.to_string())).unwrap_err();
        assert!(
            e.contains("t.ssd") && e.contains("line 18, column 7") && e.contains("zz"),
            "{e}"
        );
        let bad_ssv = SSV.replace("980", "nine");
        let e = parse_ssd(SSD, "t.ssd", &|_| Ok(bad_ssv.clone())).unwrap_err();
        assert!(e.contains("resources/p.ssv") && e.contains("line 3"), "{e}");
        assert!(parse_ssd("<x/>", "t.ssd", &|_| Ok(String::new())).is_err());
    }
}
