//! `--set KEY=VALUE`: a dotted key path (array elements by index) and a TOML value.

use super::ScenarioError;
use toml::Value;

/// Sets `KEY=VALUE` in the scenario table. The value is read as TOML (`0.18`, `"line"`,
/// `[1.0, 2.0]`); a bare word that is not TOML is taken as a string (`formation.shape=line`).
pub fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), ScenarioError> {
    let Some((key, raw)) = assignment.split_once('=') else {
        return Err(ScenarioError::new(
            "",
            format!("--set `{assignment}`: expected KEY=VALUE, e.g. formation.speed_mps=0.09"),
        ));
    };
    let key = key.trim();
    let value = parse_value(raw.trim());
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(ScenarioError::new(key, "--set: empty part in the key path"));
    }
    let mut root = Value::Table(std::mem::take(table));
    let result = set_path(&mut root, &parts, value, key);
    if let Value::Table(t) = root {
        *table = t;
    }
    result
}

fn set_path(
    root: &mut Value,
    parts: &[&str],
    value: Value,
    key: &str,
) -> Result<(), ScenarioError> {
    let mut node = root;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        let walked = parts[..i].join(".");
        node = match node {
            Value::Table(t) => {
                if last {
                    t.insert(part.to_string(), value);
                    return Ok(());
                }
                t.entry(part.to_string())
                    .or_insert_with(|| Value::Table(toml::Table::new()))
            }
            Value::Array(a) => {
                let idx: usize = part.parse().map_err(|_| {
                    ScenarioError::new(
                        key,
                        format!("--set: `{walked}` is a list; `{part}` is not an index"),
                    )
                })?;
                let len = a.len();
                let slot = a.get_mut(idx).ok_or_else(|| {
                    ScenarioError::new(
                        key,
                        format!("--set: `{walked}` has {len} entries; index {idx} is out of range"),
                    )
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => {
                return Err(ScenarioError::new(
                    key,
                    format!("--set: `{walked}` is a value, not a table or a list"),
                ))
            }
        };
    }
    Ok(())
}

fn parse_value(raw: &str) -> Value {
    let doc = format!("v = {raw}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").unwrap_or(Value::String(raw.to_string())),
        Err(_) => Value::String(raw.to_string()),
    }
}
