//! `--set KEY=VALUE`: one override of a scenario file, `KEY` a dotted path into it
//! (`mpc.horizon`, `tasks.0.kp`, `tasks.1.waypoints.2.t`), `VALUE` a TOML value (a bare word is
//! a string: `--set mpc.hierarchy=off`).
//!
//! An override that names a key the format does not have, or gives a value of the wrong type, is
//! refused naming the `--set` argument; [`load`] checks the file before any override, so an error
//! in the file itself still names its line.

use super::file::ScenarioFile;
use std::path::Path;
use toml::{Table, Value};

/// Reads the scenario file at `path` and applies `overrides` ([`load`]); a file that cannot be
/// read is an error naming `--scenario`.
pub fn load_file(path: &Path, overrides: &[String]) -> Result<ScenarioFile, String> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("--scenario {origin}: {e}"))?;
    load(&text, &origin, overrides)
}

/// Parses the file `text` (`origin` names it in errors) and applies `overrides` in order.
pub fn load(text: &str, origin: &str, overrides: &[String]) -> Result<ScenarioFile, String> {
    let file = ScenarioFile::parse(text, origin)?;
    if overrides.is_empty() {
        return Ok(file);
    }
    let mut table: Table = text.parse().map_err(|e| format!("{origin}: {e}"))?;
    let mut current = file;
    for arg in overrides {
        let (key, value) = arg
            .split_once('=')
            .ok_or_else(|| format!("--set {arg}: expected KEY=VALUE"))?;
        set(&mut table, key.trim(), parse_value(value.trim()))
            .map_err(|e| format!("--set {arg}: {e}"))?;
        current = Value::Table(table.clone())
            .try_into()
            .map_err(|e: toml::de::Error| format!("--set {arg}: {}", e.message()))?;
    }
    Ok(current)
}

/// `VALUE` as TOML (`5`, `1e-3`, `[40, 40]`, `"off"`, `true`), else as a string.
fn parse_value(text: &str) -> Value {
    format!("v = {text}")
        .parse::<Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(text.to_string()))
}

/// Sets `key` in `table`, creating missing tables on the way (the format then judges the key).
fn set(table: &mut Table, key: &str, value: Value) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("'{key}' is not a dotted path"));
    }
    let (last, path) = parts.split_last().ok_or("empty key")?;
    let mut node: &mut Value = table
        .entry(path.first().copied().unwrap_or(last).to_string())
        .or_insert_with(|| Value::Table(Table::new()));
    if path.is_empty() {
        *node = value;
        return Ok(());
    }
    for (depth, part) in path.iter().enumerate().skip(1) {
        node = child(node, part, &parts[..=depth].join("."))?;
    }
    match node {
        Value::Table(t) => {
            t.insert(last.to_string(), value);
            Ok(())
        }
        Value::Array(a) => {
            let slot = index(a.len(), last, key)?;
            a[slot] = value;
            Ok(())
        }
        _ => Err(format!("'{}' is not a table or an array", path.join("."))),
    }
}

fn child<'a>(node: &'a mut Value, part: &str, at: &str) -> Result<&'a mut Value, String> {
    match node {
        Value::Table(t) => Ok(t
            .entry(part.to_string())
            .or_insert_with(|| Value::Table(Table::new()))),
        Value::Array(a) => {
            let i = index(a.len(), part, at)?;
            Ok(&mut a[i])
        }
        _ => Err(format!("'{at}': its parent is not a table or an array")),
    }
}

fn index(len: usize, part: &str, at: &str) -> Result<usize, String> {
    let i: usize = part
        .parse()
        .map_err(|_| format!("'{at}': '{part}' is not an index of an array"))?;
    if i >= len {
        return Err(format!("'{at}': index {i} past the {len} entries"));
    }
    Ok(i)
}
