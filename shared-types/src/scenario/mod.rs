//! The scenario file: schema, defaults, `--set` overrides and validation.
//!
//! [`load`] and [`parse`] give a [`Scenario`] that has passed [`validate`], or one
//! [`ScenarioError`] naming the key and what is allowed.

mod overrides;
mod schema;
mod validate;

pub use overrides::apply_override;
pub use schema::*;
pub use validate::validate;

use crate::shape::{Shape, ShapeKind};
use core::fmt;

/// What is wrong with a scenario: the key and what is allowed, on one line.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioError {
    /// Dotted path of the key (`robot.diameter_m`, `robots.2.pose`), or empty for the file.
    pub key: String,
    pub message: String,
}

impl ScenarioError {
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            message: message.into(),
        }
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "`{}`: {}", self.key, self.message)
        }
    }
}

impl std::error::Error for ScenarioError {}

/// An open-field scenario of `n` robots standing at the FPs of an equilateral lattice behind
/// the leader, driving straight for `duration_s` at a control period of `dt_s`, in `mode`
/// ("lockstep" or "realtime").
pub fn open_field(n: usize, duration_s: f64, dt_s: f64, mode: &str) -> String {
    let shape = Shape::new(ShapeKind::Equilateral, n, 0.36);
    let robots: String = shape
        .ideal_m
        .iter()
        .map(|p| format!("[[robots]]\npose = [{:.3}, {:.3}, 0.0]\n", p.x, p.y))
        .collect();
    format!(
        "name = \"bench-open-{n}\"\nseed = 1\nmode = \"{mode}\"\ndt_s = {dt_s}\nduration_s = {duration_s}\n\
         [formation]\nshape = \"equilateral\"\nshapes = [\"equilateral\"]\nspeed_mps = 0.07\ndestination = [30.0, 0.0]\n\
         [leader]\nwaypoints = [[0.0, 0.0], [30.0, 0.0]]\n{robots}"
    )
}

/// Parses scenario text, applies `KEY=VALUE` overrides in order, fills defaults and validates.
pub fn parse(text: &str, overrides: &[String]) -> Result<Scenario, ScenarioError> {
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        ScenarioError::new("", format!("not valid TOML: {}", one_line(&e)))
    })?;
    for o in overrides {
        apply_override(&mut table, o)?;
    }
    let scenario = from_table(table)?;
    validate(&scenario)?;
    Ok(scenario)
}

/// Reads and parses a scenario file.
pub fn load(path: &std::path::Path, overrides: &[String]) -> Result<Scenario, ScenarioError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        ScenarioError::new("", format!("cannot read scenario {}: {e}", path.display()))
    })?;
    parse(&text, overrides)
}

fn from_table(table: toml::Table) -> Result<Scenario, ScenarioError> {
    let value = toml::Value::Table(table);
    serde_path_to_error::deserialize(value).map_err(|e| {
        let key = e.path().to_string();
        let key = if key == "." { String::new() } else { key };
        let mut msg = one_line(e.inner());
        // toml appends " in `path`" to what serde says; the key is named already.
        if let Some(cut) = msg.rfind(" in `").filter(|_| msg.ends_with('`')) {
            msg.truncate(cut);
        }
        ScenarioError::new(key, msg)
    })
}

/// toml's messages may span lines (a snippet of the source); keep the first meaningful one.
fn one_line(e: &dyn fmt::Display) -> String {
    let s = e.to_string();
    let lines: Vec<&str> = s.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    // toml: "TOML parse error at line 3, column 7", a snippet, then the reason last.
    match (lines.first(), lines.last()) {
        (Some(first), Some(last)) if lines.len() > 1 && first.starts_with("TOML parse error") => {
            format!(
                "{}: {}",
                first.trim_start_matches("TOML parse error "),
                last
            )
        }
        _ => lines.join(" "),
    }
}

/// The built-in default scenario (the funnel of `scenarios/funnel.toml`).
pub const BUILTIN_FUNNEL: &str = include_str!("../../../scenarios/funnel.toml");

#[cfg(test)]
mod tests;
