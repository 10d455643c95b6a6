//! Re-running a simulated model with changed parameter values without
//! compiling it again: the lowered model of the previous run gets the new
//! values and goes straight to `causa_sim::simulate` (the results view's
//! "Re-run with these parameters", through the server's `modelica/simulate`).
//!
//! The lowered model holds evaluated numbers, so a parameter that another
//! parameter's binding or a start value is computed from cannot change this
//! way: that is refused, naming the dependent, and the caller compiles again.

use crate::simulate::{PhaseTime, SimulationRun};
use causa_sim::functions::Registry;
use std::time::Instant;

/// Runs `previous`'s model again with `changes` (parameter name → value).
pub fn rerun(previous: &SimulationRun, changes: &[(String, f64)]) -> Result<SimulationRun, String> {
    rerun_cancellable(previous, changes, None)
}

/// Like [`rerun`]; the run stops with an error once `cancel` is set.
pub fn rerun_cancellable(
    previous: &SimulationRun,
    changes: &[(String, f64)],
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
) -> Result<SimulationRun, String> {
    let (Some(model), Some(config)) = (&previous.model, &previous.config) else {
        return Err("the previous run did not get as far as simulating".to_owned());
    };
    let config = &causa_sim::SimConfig {
        cancel,
        ..config.clone()
    };
    let mut model = model.clone();
    for (name, value) in changes {
        if !value.is_finite() {
            return Err(format!(
                "parameter `{name}`: {value} is not a finite number"
            ));
        }
        let Some(p) = model.parameters.iter_mut().find(|p| &p.name == name) else {
            return Err(format!("no parameter named `{name}`"));
        };
        if let Some(dependent) = dependent_of(previous, name) {
            return Err(format!(
                "`{dependent}` is computed from `{name}`; simulate the model again to change it"
            ));
        }
        p.start = *value;
    }
    let mut run = SimulationRun {
        sizes: previous.sizes.clone(),
        config: Some(config.clone()),
        dae: previous.dae.clone(),
        ..SimulationRun::default()
    };
    run.parameters = model
        .parameters
        .iter()
        .map(|p| (p.name.clone(), p.start))
        .collect();
    let t = Instant::now();
    let outcome = causa_sim::simulate(&model, &Registry::new(), config);
    let ok = outcome.is_ok();
    match outcome {
        Ok((result, stats)) => {
            run.diagnostics
                .extend(crate::simulate::note_diagnostics(&stats));
            run.result = Some(result);
            run.stats = Some(stats);
        }
        Err(e) => return Err(e.to_string()),
    }
    run.phases.push(PhaseTime {
        phase: "simulate",
        ok,
        seconds: t.elapsed().as_secs_f64(),
    });
    run.model = Some(model);
    Ok(run)
}

/// A variable whose binding or start expression names `param`.
fn dependent_of(run: &SimulationRun, param: &str) -> Option<String> {
    let dae = run.dae.as_ref()?;
    dae.variables
        .iter()
        .filter(|v| v.name != param)
        .find(|v| {
            [&v.binding, &v.start]
                .into_iter()
                .flatten()
                .any(|e| mentions(&e.to_string(), param))
        })
        .map(|v| v.name.clone())
}

/// Whether `text` (a printed expression) names `name` as a whole name.
fn mentions(text: &str, name: &str) -> bool {
    let ident = |c: char| c.is_alphanumeric() || c == '_' || c == '.' || c == '\'';
    text.match_indices(name).any(|(i, _)| {
        let before = text[..i].chars().next_back();
        let after = text[i + name.len()..].chars().next();
        !before.is_some_and(ident) && !after.is_some_and(|c| ident(c) || c == '[')
    })
}

#[cfg(test)]
mod tests {
    use super::mentions;

    #[test]
    fn whole_names_only() {
        assert!(mentions("2 * a", "a"));
        assert!(mentions("a.b + 1", "a.b"));
        assert!(!mentions("ab + 1", "a"));
        assert!(!mentions("x.a", "a"));
        assert!(!mentions("a.b", "a"));
        assert!(!mentions("a[2]", "a"));
    }
}
