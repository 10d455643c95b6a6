//! The result payload: one simulation's series plus what a viewer needs to
//! label them (the kind, unit and description of every signal, and the
//! parameters with their values). `causa simulate -o RESULT.json` writes it,
//! `causa simulate --html` reads the same data, and the results webview
//! (`webview/`, schema in `webview/README.md`) renders it. The server will
//! hand the same payload to the editor, so it is built here, once.
//!
//! Units and descriptions come from the flat model (the DAE keeps
//! descriptions but not units); a scalar `a[2]` takes the attributes of the
//! array `a`.

use crate::simulate::{SimResult, SimulationRun};
use causa_ir::{dae, flat};
use serde::Serialize;
use serde::ser::{SerializeMap, Serializer};
use std::collections::HashMap;

/// The payload schema tag; bump it on an incompatible change.
pub const SCHEMA: &str = "causa-result/1";

/// What a signal is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    State,
    /// `der(x)` of a state.
    Derivative,
    Algebraic,
    Discrete,
    Parameter,
    Constant,
    /// Removed by alias elimination; `alias_of` names its representative.
    Alias,
    /// A name the model does not describe (e.g. an internal signal).
    Other,
}

/// One signal of the result.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VariableInfo {
    pub name: String,
    pub kind: Kind,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// For aliases: the representative and whether the sign flips.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alias_of: Option<String>,
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub negated: bool,
}

/// One parameter and the value the run used.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParameterInfo {
    pub name: String,
    #[serde(serialize_with = "finite_or_null")]
    pub value: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unit: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
}

/// The time span and tolerance of the run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Experiment {
    pub start: f64,
    pub stop: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub interval: Option<f64>,
    pub tolerance: f64,
}

/// The whole payload (`webview/README.md`).
#[derive(Serialize)]
pub struct Payload<'a> {
    pub schema: &'static str,
    pub model: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub experiment: Option<Experiment>,
    #[serde(serialize_with = "finite_vec")]
    pub time: &'a [f64],
    /// Signal name → its values at `time` (non-finite values as `null`),
    /// in the result's column order.
    #[serde(serialize_with = "columns")]
    pub signals: &'a SimResult,
    pub variables: Vec<VariableInfo>,
    pub parameters: Vec<ParameterInfo>,
    /// Times of the events (state and time events), in order.
    pub events: &'a [f64],
}

/// Builds the payload of `result` (the run's result, or a narrowed copy).
pub fn payload<'a>(
    run: &'a SimulationRun,
    result: &'a SimResult,
    model: &'a str,
    flat: Option<&flat::Model>,
) -> Payload<'a> {
    let index = FlatIndex::new(flat);
    Payload {
        schema: SCHEMA,
        model,
        experiment: run.config.as_ref().map(|c| Experiment {
            start: c.start,
            stop: c.stop,
            interval: c.interval,
            tolerance: c.tolerance,
        }),
        time: &result.time,
        signals: result,
        variables: describe(run, &result.names, &index),
        parameters: parameters_with(run, &index),
        events: run.stats.as_ref().map_or(&[], |s| &s.event_times),
    }
}

/// The kind, unit and description of each of `names`.
pub fn variables(
    run: &SimulationRun,
    names: &[String],
    flat: Option<&flat::Model>,
) -> Vec<VariableInfo> {
    describe(run, names, &FlatIndex::new(flat))
}

/// The parameters of the run with the values it used.
pub fn parameters(run: &SimulationRun, flat: Option<&flat::Model>) -> Vec<ParameterInfo> {
    parameters_with(run, &FlatIndex::new(flat))
}

struct FlatIndex<'a> {
    vars: HashMap<&'a str, &'a flat::Variable>,
}

impl<'a> FlatIndex<'a> {
    fn new(flat: Option<&'a flat::Model>) -> FlatIndex<'a> {
        let vars = flat
            .map(|m| m.variables.iter().map(|v| (v.name.as_str(), v)).collect())
            .unwrap_or_default();
        FlatIndex { vars }
    }

    /// The flat variable of a scalar name: itself, or the array it is an
    /// element of (`a[2]` → `a`, `b[1].c[2]` → `b[1].c`).
    fn get(&self, name: &str) -> Option<&'a flat::Variable> {
        if let Some(v) = self.vars.get(name) {
            return Some(v);
        }
        let mut base = name;
        while let Some(cut) = base.rfind('[') {
            base = &base[..cut];
            if let Some(v) = self.vars.get(base) {
                return Some(v);
            }
        }
        None
    }

    fn unit(&self, name: &str) -> Option<String> {
        self.get(name)?
            .attributes
            .iter()
            .find_map(|(k, e)| match (k.as_str(), e) {
                ("unit", flat::Expr::String(s)) if !s.is_empty() => Some(s.clone()),
                _ => None,
            })
    }

    fn description(&self, name: &str) -> Option<String> {
        self.get(name)?
            .description
            .clone()
            .filter(|d| !d.is_empty())
    }
}

fn describe(run: &SimulationRun, names: &[String], index: &FlatIndex) -> Vec<VariableInfo> {
    let dae = run.dae.as_ref();
    let roles: HashMap<&str, &dae::Variable> = dae
        .map(|d| d.variables.iter().map(|v| (v.name.as_str(), v)).collect())
        .unwrap_or_default();
    let aliases: HashMap<&str, &dae::Alias> = dae
        .map(|d| d.aliases.iter().map(|a| (a.name.as_str(), a)).collect())
        .unwrap_or_default();
    names
        .iter()
        .map(|name| {
            let mut info = VariableInfo {
                name: name.clone(),
                kind: Kind::Other,
                unit: index.unit(name),
                description: index.description(name),
                alias_of: None,
                negated: false,
            };
            if let Some(v) = roles.get(name.as_str()) {
                info.kind = match v.role {
                    dae::Role::State => Kind::State,
                    dae::Role::Algebraic => Kind::Algebraic,
                    dae::Role::Discrete => Kind::Discrete,
                    dae::Role::Parameter => Kind::Parameter,
                    dae::Role::Constant => Kind::Constant,
                };
                if info.description.is_none() {
                    info.description = v.description.clone().filter(|d| !d.is_empty());
                }
            } else if let Some(a) = aliases.get(name.as_str()) {
                info.kind = Kind::Alias;
                info.alias_of = Some(a.target.clone());
                info.negated = a.negated;
            } else if name.starts_with("der(") && name.ends_with(')') {
                info.kind = Kind::Derivative;
            }
            info
        })
        .collect()
}

fn parameters_with(run: &SimulationRun, index: &FlatIndex) -> Vec<ParameterInfo> {
    let dae_descriptions: HashMap<&str, &str> = run
        .dae
        .as_ref()
        .map(|d| {
            d.variables
                .iter()
                .filter_map(|v| Some((v.name.as_str(), v.description.as_deref()?)))
                .collect()
        })
        .unwrap_or_default();
    run.parameters
        .iter()
        .map(|(name, value)| ParameterInfo {
            name: name.clone(),
            value: *value,
            unit: index.unit(name),
            description: index.description(name).or_else(|| {
                dae_descriptions
                    .get(name.as_str())
                    .filter(|d| !d.is_empty())
                    .map(|d| (*d).to_owned())
            }),
        })
        .collect()
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn finite_or_null<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    finite(*v).serialize(s)
}

fn finite_vec<S: Serializer>(v: &&[f64], s: S) -> Result<S::Ok, S::Error> {
    s.collect_seq(v.iter().map(|x| finite(*x)))
}

struct Column<'a> {
    result: &'a SimResult,
    j: usize,
}

impl Serialize for Column<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq((0..self.result.len()).map(|k| finite(self.result.value(k, self.j))))
    }
}

fn columns<S: Serializer>(result: &&SimResult, s: S) -> Result<S::Ok, S::Error> {
    let mut map = s.serialize_map(Some(result.names.len()))?;
    for (j, name) in result.names.iter().enumerate() {
        map.serialize_entry(name, &Column { result, j })?;
    }
    map.end()
}
