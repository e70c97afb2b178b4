//! Measurement files: fmpy-style CSV (`time` first, then one column per FMU variable, named as in
//! the modelDescription, or `component.variable` for a system), values in SI units.
//!
//! * Empty cells and `NaN` are gaps: excluded from metrics and never interpolated across more than
//!   [`MAX_INTERPOLATION_GAP_S`].
//! * A non-monotonic time, a bad number or a short (or long) row is an error naming the file, the
//!   line (1-based, the header is line 1) and the column (1-based, with its name).
//! * Columns are classified by the caller (`classify`): inputs are replayed, outputs compared;
//!   unknown columns and columns that are neither are dropped with a warning naming them.
//! * A header may declare a unit (`speed [km/h]`, `speed (km/h)`, `time [ms]`): a unit of
//!   [`UNIT_FACTORS`] (or of the time's s, ms, min, h) is converted to SI on reading; any other
//!   is kept in [`Column::si_unit`] for the caller to check against the model's.

use std::path::Path;

/// Input samples further apart than this (because of gaps in between) are held, not interpolated.
pub const MAX_INTERPOLATION_GAP_S: f64 = 1.0;

/// Common non-SI units a logger writes, by the SI unit the models declare: a column in
/// `logged` reads `factor` times the SI value (`measured = factor x SI`). A header that
/// declares one (`speed [km/h]`) is converted on reading; compare names a column that looks
/// logged in one without saying so.
pub const UNIT_FACTORS: &[(&str, f64, &str)] = &[
    ("m/s", 3.6, "km/h"),
    ("m/s", 3600.0 / 1609.344, "mph"),
    ("rad/s", 30.0 / std::f64::consts::PI, "rpm"),
    ("rad/s", 180.0 / std::f64::consts::PI, "deg/s"),
    ("rad", 180.0 / std::f64::consts::PI, "deg"),
    ("m/s2", 1.0 / 9.80665, "g (standard gravity)"),
    ("m", 1e-3, "km"),
    ("N", 1e-3, "kN"),
    ("N.m", 1e-3, "kN.m"),
    ("W", 1e-3, "kW"),
    ("J", 1e-3, "kJ"),
    ("J", 1.0 / 3600.0, "Wh"),
    ("J", 1.0 / 3.6e6, "kWh"),
    ("kg", 1e3, "g"),
    ("kg/s", 1e3, "g/s"),
    ("kg/s", 3600.0, "kg/h"),
    ("ml", 1e-3, "l"),
    ("Pa", 1e-3, "kPa"),
    ("Pa", 1e-5, "bar"),
    ("1", 100.0, "%"),
    ("s", 1e3, "ms"),
];

/// Units a header may declare for the time column, with their length in s (compare also
/// tells a time column logged in one of them without saying so).
pub const TIME_UNITS: [(&str, f64); 4] = [("s", 1.0), ("ms", 1e-3), ("min", 60.0), ("h", 3600.0)];

/// A header cell's variable name and the unit it declares, if any: `speed [km/h]` or
/// `speed (km/h)` (a space before the bracket, so a name like `der(x)` stays whole).
pub fn split_unit(cell: &str) -> (&str, Option<&str>) {
    for (open, close) in [(" [", ']'), (" (", ')')] {
        if let Some(body) = cell.strip_suffix(close) {
            if let Some(k) = body.rfind(open) {
                let unit = body[k + open.len()..].trim();
                let name = body[..k].trim_end();
                if !unit.is_empty() && !name.is_empty() {
                    return (name, Some(unit));
                }
            }
        }
    }
    (cell, None)
}

/// What a column names, as the model sees it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum VarClass {
    /// Not a variable of the model.
    Unknown,
    /// An input (causality input): replayed.
    Input,
    /// An output or a calculated local: compared.
    Output,
    /// Anything else (a parameter, ...): ignored; the text says what it is.
    Other(String),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    Input,
    Compared,
}

#[derive(Clone, Debug)]
pub struct Column {
    pub name: String,
    pub role: Role,
    /// One value per time sample; NaN marks a gap.
    pub values: Vec<f64>,
    /// The SI unit its header declared (`speed [km/h]`: m/s, the values converted), for the
    /// caller to check against the model's, and the unit as the header wrote it; None: the
    /// header declared none.
    pub si_unit: Option<(String, String)>,
}

#[derive(Clone, Debug)]
pub struct Measurements {
    pub file: String,
    pub time: Vec<f64>,
    pub columns: Vec<Column>,
    pub warnings: Vec<String>,
}

impl Measurements {
    pub fn inputs(&self) -> impl Iterator<Item = &Column> {
        self.columns.iter().filter(|c| c.role == Role::Input)
    }
    pub fn compared(&self) -> impl Iterator<Item = &Column> {
        self.columns.iter().filter(|c| c.role == Role::Compared)
    }
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name)
    }
}

/// Read `path`; see [`parse`].
pub fn read(path: &Path, classify: &dyn Fn(&str) -> VarClass) -> Result<Measurements, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    parse(&text, &path.display().to_string(), classify)
}

fn unquote(s: &str) -> &str {
    let s = s.trim();
    s.strip_prefix('"')
        .and_then(|x| x.strip_suffix('"'))
        .unwrap_or(s)
        .trim()
}

/// The lines of `text`, numbered from 1, without their line ends. A spreadsheet's "CSV
/// UTF-8" export starts with a byte-order mark; it is no part of the first column's name.
fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
}

/// Neither blank nor a `#` comment.
fn is_header_or_row(line: &str) -> bool {
    !line.trim().is_empty() && !line.starts_with('#')
}

/// The separator of a header line and its cells, unquoted. fmpy writes commas; a spreadsheet
/// set to a decimal comma exports semicolons, and some loggers write tabs: the first of them
/// outside quotes (a quoted name may hold a comma) is the file's.
fn header_cells(header: &str) -> (char, Vec<&str>) {
    let mut quoted = false;
    let sep = header
        .chars()
        .find(|&c| {
            if c == '"' {
                quoted = !quoted;
            }
            !quoted && matches!(c, ',' | ';' | '\t')
        })
        .unwrap_or(',');
    (sep, header.split(sep).map(unquote).collect())
}

/// The column names of the record at `path` as [`parse`] reads them (after comment lines and
/// a byte-order mark, separator detected, unquoted, a declared unit dropped); empty when the
/// file cannot be read.
pub fn header_names(path: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return vec![];
    };
    let Some((_, header)) = numbered_lines(&text).find(|(_, l)| is_header_or_row(l)) else {
        return vec![];
    };
    header_cells(header)
        .1
        .into_iter()
        .map(|c| split_unit(c).0.to_string())
        .collect()
}

/// Parse CSV `text` (from `file`, for messages).
pub fn parse(
    text: &str,
    file: &str,
    classify: &dyn Fn(&str) -> VarClass,
) -> Result<Measurements, String> {
    let mut lines = numbered_lines(text);
    let (header_line, header) = lines
        .by_ref()
        .find(|(_, l)| is_header_or_row(l))
        .ok_or_else(|| format!("{file}: empty file (expected a header starting with 'time')"))?;
    let (sep, mut cells) = header_cells(header);
    // Some loggers end every line with the separator: an unnamed last column. A row that has
    // a cell under it must leave it empty (checked row by row below); a row without one (its
    // separator left off) reads as any other.
    let trailing_sep = cells.len() >= 2 && cells.last() == Some(&"");
    if trailing_sep {
        cells.pop();
    }
    let mut warnings = Vec::new();
    if sep != ',' {
        warnings.push(format!(
            "{file}: columns separated by {} (the header has no comma){}",
            if sep == ';' { "';'" } else { "tabs" },
            if sep == ';' {
                "; a decimal comma in a number is read as a point"
            } else {
                ""
            }
        ));
    }
    let (names, declared): (Vec<String>, Vec<Option<&str>>) = cells
        .iter()
        .map(|c| {
            let (n, u) = split_unit(c);
            (n.to_string(), u)
        })
        .unzip();
    // Seconds per unit of the time column, as its header declares.
    let time_factor = match declared[0] {
        None => 1.0,
        Some(u) => TIME_UNITS
            .iter()
            .find(|(t, _)| *t == u)
            .map(|(_, f)| *f)
            .ok_or_else(|| {
                format!(
                    "{file}: line {header_line}, column 1: unknown time unit '{u}' (s, ms, min or h)"
                )
            })?,
    };
    if !names[0].eq_ignore_ascii_case("time") {
        return Err(format!(
            "{file}: line {header_line}, column 1: the first column must be 'time', found '{}'",
            names[0]
        ));
    }
    for (i, n) in names.iter().enumerate().skip(1) {
        if n.is_empty() {
            return Err(format!(
                "{file}: line {header_line}, column {}: empty column name",
                i + 1
            ));
        }
        if let Some(j) = names[..i].iter().position(|m| m == n) {
            return Err(format!(
                "{file}: line {header_line}, column {}: '{n}' repeats column {}",
                i + 1,
                j + 1
            ));
        }
    }
    // Which columns to keep, and their roles.
    let mut keep: Vec<Option<Role>> = vec![None];
    let mut unknown = Vec::new();
    let mut other: Vec<(String, Vec<String>)> = Vec::new();
    for n in &names[1..] {
        keep.push(match classify(n) {
            VarClass::Input => Some(Role::Input),
            VarClass::Output => Some(Role::Compared),
            VarClass::Unknown => {
                unknown.push(n.clone());
                None
            }
            VarClass::Other(what) => {
                match other.iter_mut().find(|(w, _)| *w == what) {
                    Some((_, cols)) => cols.push(n.clone()),
                    None => other.push((what, vec![n.clone()])),
                }
                None
            }
        });
    }
    // One line per kind: a system's log can hold dozens of connected inputs.
    for (what, cols) in &other {
        warnings.push(if cols.len() == 1 {
            format!(
                "{file}: column '{}' is {what}, not an input the record drives nor an output it measures; ignored",
                cols[0]
            )
        } else {
            format!(
                "{file}: {} columns are each {what}, not an input the record drives nor an output it measures; ignored: {}",
                cols.len(),
                cols.join(", ")
            )
        });
    }
    if !unknown.is_empty() {
        // A name that differs from a variable's only in case (a spreadsheet's capitalised
        // header) is named with the variable it would be.
        let near: Vec<String> = unknown
            .iter()
            .filter_map(|n| {
                let lower = n.to_lowercase();
                (lower != *n && classify(&lower) != VarClass::Unknown)
                    .then(|| format!("'{n}' is '{lower}'?"))
            })
            .collect();
        warnings.insert(
            usize::from(sep != ','),
            format!(
                "{file}: unknown column{} (not a variable of the model), ignored: {}{}",
                if unknown.len() > 1 { "s" } else { "" },
                unknown.join(", "),
                if near.is_empty() {
                    String::new()
                } else {
                    format!(" (names are case-sensitive: {})", near.join(", "))
                }
            ),
        );
    }
    let mut time = Vec::new();
    let mut data: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for (line_no, line) in lines {
        if !is_header_or_row(line) {
            continue;
        }
        let mut cells: Vec<&str> = line.split(sep).collect();
        if trailing_sep && cells.len() == names.len() + 1 {
            if !cells[names.len()].trim().is_empty() {
                return Err(format!(
                    "{file}: line {line_no}, column {}: a value under the header's unnamed \
                     last column",
                    names.len() + 1
                ));
            }
            cells.pop();
        }
        if cells.len() < names.len() {
            return Err(format!(
                "{file}: line {line_no}, column {} ({}): short row, {} of {} cells",
                cells.len() + 1,
                names[cells.len()],
                cells.len(),
                names.len()
            ));
        }
        if cells.len() > names.len() {
            return Err(format!(
                "{file}: line {line_no}, column {}: long row, {} cells for {} columns",
                names.len() + 1,
                cells.len(),
                names.len()
            ));
        }
        for (c, cell) in cells.iter().enumerate() {
            let logged = unquote(cell);
            // A decimal comma, and with it the points between the thousands: 1.234,5.
            let decimal_point;
            let s = if sep == ';' && logged.contains(',') {
                decimal_point = logged.replace('.', "").replacen(',', ".", 1);
                decimal_point.as_str()
            } else {
                logged
            };
            let x = if s.is_empty() || s.eq_ignore_ascii_case("nan") {
                f64::NAN
            } else if s.eq_ignore_ascii_case("true") {
                // fmpy's write_csv writes a Boolean variable as Python does: True / False.
                1.0
            } else if s.eq_ignore_ascii_case("false") {
                0.0
            } else {
                match s.parse::<f64>() {
                    Ok(x) if x.is_finite() => x,
                    Ok(_) => {
                        return Err(format!(
                            "{file}: line {line_no}, column {} ({}): '{logged}' is not finite \
                             (beyond the range of a double)",
                            c + 1,
                            names[c]
                        ))
                    }
                    Err(_) => {
                        return Err(format!(
                            "{file}: line {line_no}, column {} ({}): '{logged}' is not a number",
                            c + 1,
                            names[c]
                        ))
                    }
                }
            };
            if c == 0 {
                if x.is_nan() {
                    return Err(format!(
                        "{file}: line {line_no}, column 1 (time): the time is missing"
                    ));
                }
                if let Some(&prev) = time.last() {
                    if x <= prev {
                        return Err(format!(
                            "{file}: line {line_no}, column 1 (time): time {x} s does not increase \
                             (previous row: {prev} s)"
                        ));
                    }
                }
                time.push(x);
            } else if keep[c].is_some() {
                data[c].push(x);
            }
        }
    }
    if time.len() < 2 {
        return Err(format!("{file}: fewer than two data rows"));
    }
    let mut converted = Vec::new();
    if time_factor != 1.0 {
        time.iter_mut().for_each(|t| *t *= time_factor);
        converted.push(format!("{} to s", cells[0]));
    }
    let mut columns = Vec::new();
    for (c, role) in keep.iter().enumerate() {
        if let Some(role) = role {
            let mut values = std::mem::take(&mut data[c]);
            let si_unit = declared[c].map(|u| {
                match UNIT_FACTORS.iter().find(|(_, _, logged)| *logged == u) {
                    Some((si, f, _)) => {
                        values.iter_mut().for_each(|x| *x /= f);
                        converted.push(format!("{} to {si}", cells[c]));
                        (si.to_string(), u.to_string())
                    }
                    None => (u.to_string(), u.to_string()),
                }
            });
            columns.push(Column {
                name: names[c].clone(),
                role: *role,
                values,
                si_unit,
            });
        }
    }
    if !converted.is_empty() {
        warnings.push(format!(
            "{file}: converted to SI as the header declares: {}",
            converted.join(", ")
        ));
    }
    for col in &columns {
        let gaps = col.values.iter().filter(|x| x.is_nan()).count();
        if gaps == col.values.len() {
            warnings.push(format!("{file}: column '{}' has no values", col.name));
        }
    }
    Ok(Measurements {
        file: file.to_string(),
        time,
        columns,
        warnings,
    })
}

/// A measured signal replayed as an input: piecewise linear between valid samples, held (last
/// valid value, or the first one before it) where the valid neighbours are separated by a gap
/// longer than [`MAX_INTERPOLATION_GAP_S`].
pub struct Replay<'a> {
    time: &'a [f64],
    values: &'a [f64],
    /// Indices of the valid samples.
    valid: Vec<usize>,
    /// The last answer's position in `valid`: a run asks at increasing times, so the next
    /// answer is almost always there or one further (a binary search per input and step cost
    /// a tenth of a lone plant's run).
    hint: std::cell::Cell<usize>,
}

impl<'a> Replay<'a> {
    pub fn new(time: &'a [f64], values: &'a [f64]) -> Replay<'a> {
        let valid = (0..values.len())
            .filter(|&i| values[i].is_finite())
            .collect();
        Replay {
            time,
            values,
            valid,
            hint: std::cell::Cell::new(0),
        }
    }

    /// Number of valid samples with time <= t (what `partition_point` gives), starting from
    /// the hint.
    fn count_at_or_before(&self, t: f64) -> usize {
        let v = &self.valid;
        let le = |k: usize| self.time[v[k]] <= t;
        let h = self.hint.get().min(v.len());
        // The answer k satisfies: every index below k is <= t, index k (if any) is > t.
        let fits = |k: usize| (k == 0 || le(k - 1)) && (k == v.len() || !le(k));
        let k = if fits(h) {
            h
        } else if h < v.len() && fits(h + 1) {
            h + 1
        } else {
            v.partition_point(|&i| self.time[i] <= t)
        };
        self.hint.set(k);
        k
    }

    /// Value at `t` and whether it is held across a gap (None: no valid sample at all).
    pub fn at(&self, t: f64) -> Option<(f64, bool)> {
        let v = &self.valid;
        if v.is_empty() {
            return None;
        }
        // First valid sample with time > t.
        let k = self.count_at_or_before(t);
        if k == 0 {
            return Some((self.values[v[0]], false));
        }
        let a = v[k - 1];
        if k == v.len() {
            return Some((self.values[a], false));
        }
        let b = v[k];
        let (ta, tb) = (self.time[a], self.time[b]);
        let contiguous = b == a + 1;
        if !contiguous && tb - ta > MAX_INTERPOLATION_GAP_S {
            return Some((self.values[a], true));
        }
        let w = if tb > ta { (t - ta) / (tb - ta) } else { 0.0 };
        Some((
            self.values[a] + w * (self.values[b] - self.values[a]),
            false,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn classify(n: &str) -> VarClass {
        match n {
            "drive_torque" | "brake_torque" => VarClass::Input,
            "speed" | "distance" => VarClass::Output,
            "mass" | "gravity" => VarClass::Other("a parameter".into()),
            _ => VarClass::Unknown,
        }
    }

    fn p(text: &str) -> Result<Measurements, String> {
        parse(text, "m.csv", &classify)
    }

    #[test]
    fn reads_columns_roles_and_gaps() {
        let m = p(
            "time,drive_torque,speed,foo,mass,bar\n0,1,0,9,1,1\n0.1,2,,9,1,1\n0.2,3,NaN,9,1,1\n",
        )
        .unwrap();
        assert_eq!(m.time, vec![0.0, 0.1, 0.2]);
        assert_eq!(m.columns.len(), 2);
        assert_eq!(m.columns[0].role, Role::Input);
        assert_eq!(m.columns[1].role, Role::Compared);
        assert!(m.columns[1].values[1].is_nan() && m.columns[1].values[2].is_nan());
        assert!(m.warnings[0].contains("foo, bar"), "{:?}", m.warnings);
        assert!(m
            .warnings
            .iter()
            .any(|w| w.contains("'mass' is a parameter")));
    }

    #[test]
    fn a_unit_in_the_header_is_read_and_converted_to_si() {
        let m = p(
            "time [ms],speed [km/h],distance (m),drive_torque [kN.m]\n0,36,1,0.2\n100,72,2,0.5\n",
        )
        .unwrap();
        assert_eq!(m.time, vec![0.0, 0.1]);
        let v = &m.column("speed").unwrap();
        assert!((v.values[0] - 10.0).abs() < 1e-12 && (v.values[1] - 20.0).abs() < 1e-12);
        assert_eq!(v.si_unit.as_ref().unwrap().0, "m/s");
        let d = m.column("distance").unwrap();
        assert_eq!(d.values, vec![1.0, 2.0]);
        assert_eq!(d.si_unit, Some(("m".into(), "m".into())));
        let t = m.column("drive_torque").unwrap();
        assert!((t.values[1] - 500.0).abs() < 1e-9, "{:?}", t.values);
        assert_eq!(t.si_unit, Some(("N.m".into(), "kN.m".into())));
        assert!(
            m.warnings.iter().any(|w| w.contains("converted to SI as the header declares: time [ms] to s, speed [km/h] to m/s, drive_torque [kN.m] to N.m")),
            "{:?}",
            m.warnings
        );
        // A unit the reader does not know is kept for the caller to check; a name with
        // brackets but no space before them is a name.
        let m = p("time (s),speed [furlong/fortnight],der(speed)\n0,1,1\n1,2,2\n").unwrap();
        assert_eq!(m.time, vec![0.0, 1.0]);
        assert_eq!(
            m.column("speed").unwrap().si_unit.as_ref().unwrap().1,
            "furlong/fortnight"
        );
        assert!(
            m.warnings.iter().any(|w| w.contains("der(speed)")),
            "{:?}",
            m.warnings
        );
        assert_eq!(split_unit("der(x)"), ("der(x)", None));
        assert_eq!(split_unit("speed [ ]"), ("speed [ ]", None));
        // An unknown time unit, and a column named twice (once with its unit), are errors.
        let e = p("time [days],speed\n0,1\n1,2\n").unwrap_err();
        assert!(
            e.contains("m.csv: line 1, column 1: unknown time unit 'days'"),
            "{e}"
        );
        let e = p("time,speed,speed [km/h]\n0,1,1\n1,2,2\n").unwrap_err();
        assert!(e.contains("column 3: 'speed' repeats column 2"), "{e}");
    }

    #[test]
    fn quoted_header_and_crlf() {
        let m = p("\"time\",\"speed\"\r\n0,1\r\n1,2\r\n").unwrap();
        assert_eq!(m.column("speed").unwrap().values, vec![1.0, 2.0]);
    }

    #[test]
    fn ignored_columns_of_one_kind_share_a_warning() {
        let m = p("time,mass,speed,gravity\n0,1,0,9.8\n1,1,1,9.8\n").unwrap();
        assert_eq!(m.warnings.len(), 1, "{:?}", m.warnings);
        assert!(
            m.warnings[0].starts_with("m.csv: 2 columns are each a parameter")
                && m.warnings[0].ends_with("ignored: mass, gravity"),
            "{:?}",
            m.warnings
        );
    }

    #[test]
    fn booleans_as_fmpy_writes_them_read_as_one_and_zero() {
        let m = p("\"time\",\"distance\",\"speed\"\n0,True,0.0\n0.1,False,0.5\n0.2,true,0.4\n")
            .unwrap();
        assert_eq!(m.column("distance").unwrap().values, vec![1.0, 0.0, 1.0]);
        let e = p("time,distance\n0,Truth\n").unwrap_err();
        assert!(e.contains("'Truth' is not a number"), "{e}");
    }

    #[test]
    fn semicolons_tabs_and_a_trailing_separator() {
        // A spreadsheet with a decimal comma: ';' between cells, ',' in the numbers.
        let m = p("time;speed;distance\n0;1,5;0\n0,1;2,25;0,2\n").unwrap();
        assert_eq!(m.time, vec![0.0, 0.1]);
        assert_eq!(m.column("speed").unwrap().values, vec![1.5, 2.25]);
        assert!(
            m.warnings[0].contains("separated by ';'") && m.warnings[0].contains("decimal comma"),
            "{:?}",
            m.warnings
        );
        let m = p("time\tspeed\n0\t1.5\n0.1\t2\n").unwrap();
        assert_eq!(m.column("speed").unwrap().values, vec![1.5, 2.0]);
        assert!(
            m.warnings[0].contains("separated by tabs"),
            "{:?}",
            m.warnings
        );
        // A separator at the end of every line is no column; a value under it is an error,
        // and the column numbers of other errors are unchanged.
        let m = p("time,speed,\n0,1,\n0.1,2,\n").unwrap();
        assert_eq!(m.column("speed").unwrap().values, vec![1.0, 2.0]);
        assert!(m.warnings.is_empty(), "{:?}", m.warnings);
        let e = p("time,speed,\n0,1,\n0.1,2,7\n").unwrap_err();
        assert!(e.contains("m.csv: line 3, column 3: a value under"), "{e}");
        let e = p("time,speed,\n0,1,\n0.1,x,\n").unwrap_err();
        assert!(
            e.contains("line 3, column 2 (speed): 'x' is not a number"),
            "{e}"
        );
        // Thousands points beside a decimal comma; an error quotes the cell as logged.
        let m = p("time;speed\n0;1.234,5\n1;2\n").unwrap();
        assert_eq!(m.column("speed").unwrap().values, vec![1234.5, 2.0]);
        let e = p("time;speed\n0;1,2,3\n1;2\n").unwrap_err();
        assert!(
            e.contains("column 2 (speed): '1,2,3' is not a number"),
            "{e}"
        );
        // A quoted name may hold a comma: the separator is the first outside quotes.
        let m = p("time;\"speed, km\";distance\n0;1;2\n1;2;3\n").unwrap();
        assert_eq!(m.column("distance").unwrap().values, vec![2.0, 3.0]);
        assert!(
            m.warnings
                .iter()
                .any(|w| w.contains("'speed, km'") || w.contains("speed, km")),
            "{:?}",
            m.warnings
        );
        // A lone time column with a trailing separator.
        let m = p("time,\n0,\n1,\n").unwrap();
        assert_eq!(m.time, vec![0.0, 1.0]);
        // Without a trailing separator an empty name stays an error.
        let e = p("time,,speed\n0,1,1\n1,2,2\n").unwrap_err();
        assert!(e.contains("column 2: empty column name"), "{e}");
    }

    #[test]
    fn header_names_are_read_as_the_parser_reads_them() {
        let d = std::env::temp_dir().join(format!("hevfmu-header-{}", std::process::id()));
        std::fs::write(
            &d,
            "\u{feff}# fmpy\n\"time\";\"plant.speed [km/h]\";\"pms.gear\"\n0;1;2\n",
        )
        .unwrap();
        assert_eq!(header_names(&d), vec!["time", "plant.speed", "pms.gear"]);
        let _ = std::fs::remove_file(&d);
        assert!(header_names(&d).is_empty());
    }

    #[test]
    fn a_name_in_the_wrong_case_is_named_with_the_variable() {
        let m = p("time,Speed,DRIVE_torque,foo\n0,1,1,1\n1,2,2,2\n").unwrap();
        assert!(
            m.warnings[0].ends_with(
                "ignored: Speed, DRIVE_torque, foo (names are case-sensitive: 'Speed' is \
                 'speed'?, 'DRIVE_torque' is 'drive_torque'?)"
            ),
            "{:?}",
            m.warnings
        );
    }

    #[test]
    fn a_byte_order_mark_is_no_part_of_the_first_name() {
        let m = p("\u{feff}time,speed\r\n0,1\r\n1,2\r\n").unwrap();
        assert_eq!(m.time, vec![0.0, 1.0]);
        assert_eq!(m.column("speed").unwrap().values, vec![1.0, 2.0]);
    }

    #[test]
    fn header_errors_name_the_header_line_after_comments() {
        let e = p("# logged 2026-12-24\n\nt,speed\n0,1\n1,2\n").unwrap_err();
        assert!(e.contains("m.csv: line 3, column 1"), "{e}");
        let e = p("# logger v2\ntime,speed,speed\n0,1,1\n1,1,1\n").unwrap_err();
        assert!(e.contains("m.csv: line 2, column 3"), "{e}");
    }

    #[test]
    fn non_monotonic_time_names_line_and_column() {
        let e = p("time,speed\n0,1\n1,2\n1,3\n").unwrap_err();
        assert!(e.contains("m.csv: line 4, column 1 (time)"), "{e}");
        assert!(e.contains("does not increase"), "{e}");
    }

    #[test]
    fn bad_number_names_line_and_column() {
        let e = p("time,drive_torque,speed\n0,1,2\n1,x1,2\n").unwrap_err();
        assert!(e.contains("m.csv: line 3, column 2 (drive_torque)"), "{e}");
        assert!(e.contains("'x1' is not a number"), "{e}");
        let e = p("time,speed\n0,inf\n1,2\n").unwrap_err();
        assert!(e.contains("line 2, column 2 (speed)"), "{e}");
        let e = p("time,speed\n0,1e400\n1,2\n").unwrap_err();
        assert!(
            e.contains("line 2, column 2 (speed): '1e400' is not finite"),
            "{e}"
        );
    }

    #[test]
    fn short_and_long_rows_name_line_and_column() {
        let e = p("time,drive_torque,speed\n0,1,2\n1,2\n").unwrap_err();
        assert!(
            e.contains("m.csv: line 3, column 3 (speed): short row"),
            "{e}"
        );
        let e = p("time,speed\n0,1\n1,2,3\n").unwrap_err();
        assert!(e.contains("m.csv: line 3, column 3: long row"), "{e}");
    }

    #[test]
    fn missing_time_and_header_errors() {
        let e = p("time,speed\n0,1\n,2\n").unwrap_err();
        assert!(e.contains("line 3, column 1 (time)"), "{e}");
        let e = p("t,speed\n0,1\n").unwrap_err();
        assert!(e.contains("line 1, column 1"), "{e}");
        let e = p("time,speed,speed\n0,1,1\n1,1,1\n").unwrap_err();
        assert!(e.contains("line 1, column 3"), "{e}");
    }

    #[test]
    fn replay_interpolates_and_holds_across_long_gaps() {
        let t = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0];
        let x = [0.0, 1.0, f64::NAN, f64::NAN, f64::NAN, 5.0, 6.0];
        let r = Replay::new(&t, &x);
        assert_eq!(r.at(0.25), Some((0.5, false)));
        // 0.5 .. 2.5 is a 2 s gap: held at the last valid value.
        assert_eq!(r.at(1.7), Some((1.0, true)));
        assert_eq!(r.at(2.75), Some((5.5, false)));
        assert_eq!(r.at(-1.0), Some((0.0, false)));
        assert_eq!(r.at(9.0), Some((6.0, false)));
        // A short gap (0.5 .. 1.5 is 1 s) is interpolated.
        let y = [0.0, 1.0, f64::NAN, 3.0, 4.0, 5.0, 6.0];
        let r = Replay::new(&t, &y);
        assert_eq!(r.at(1.0), Some((2.0, false)));
        let none = [f64::NAN; 7];
        assert_eq!(Replay::new(&t, &none).at(1.0), None);
    }

    #[test]
    fn replay_hint_gives_the_binary_search_answer_in_any_query_order() {
        let t: Vec<f64> = (0..50).map(|k| 0.1 * k as f64).collect();
        let x: Vec<f64> = (0..50)
            .map(|k| if k % 7 == 3 { f64::NAN } else { (k * k) as f64 })
            .collect();
        let r = Replay::new(&t, &x);
        let fresh = |q: f64| Replay::new(&t, &x).at(q);
        // Stepping forward on and between the samples, then jumps both ways.
        let mut queries: Vec<f64> = (0..120).map(|k| -0.2 + 0.045 * k as f64).collect();
        queries.extend([4.0, 0.05, 0.3, 6.0, -1.0, 2.45, 2.5, 2.5, 0.0]);
        for q in queries {
            assert_eq!(r.at(q), fresh(q), "at {q}");
        }
    }
}
