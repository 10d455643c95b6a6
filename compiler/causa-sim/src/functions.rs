//! Native functions that Solver IR programs call by index
//! ([`causa_ir::solve::Op::Call`]): builtins, the external functions of
//! the MSL that `causa-extfun` implements, and the model's compiled
//! Modelica functions (`fninterp.rs`).
//! A model names them in [`causa_ir::solve::Model::functions`]; a
//! [`FunctionTable`] resolves those names once, before execution.

use crate::SimError;
use causa_ir::solve::{self, FunctionRef};
use std::sync::Arc;

/// A scalar function of scalar arguments (a closure, so that external
/// functions can hold their model's external objects).
pub type NativeScalarFn = Arc<dyn Fn(&[f64]) -> f64 + Send + Sync>;

/// A native function and, for forward-mode AD, its partial derivatives.
#[derive(Clone)]
pub struct NativeFn {
    pub name: String,
    pub arity: u32,
    pub f: NativeScalarFn,
    /// `partials[k]` is `∂f/∂args[k]`; empty when the function is not
    /// differentiable (AD then fails with a message naming it).
    pub partials: Vec<NativeScalarFn>,
}

/// Functions available to programs, by name.
#[derive(Clone, Default)]
pub struct Registry {
    functions: Vec<NativeFn>,
    /// The files `ModelicaIO` calls may read and write during the run.
    files: Option<causa_extfun::SharedFiles>,
}

impl Registry {
    pub fn new() -> Registry {
        Registry::default()
    }

    /// Lets the run's external calls use `files` (`Streams.writeRealMatrix`
    /// in a trusted run; DESIGN.md, Trust).
    pub fn with_files(mut self, files: causa_extfun::SharedFiles) -> Registry {
        self.files = Some(files);
        self
    }

    pub fn register(&mut self, function: NativeFn) {
        self.functions.retain(|f| f.name != function.name);
        self.functions.push(function);
    }

    pub fn try_get(&self, name: &str) -> Option<&NativeFn> {
        self.functions.iter().find(|f| f.name == name)
    }

    /// Resolve a model's function references, in order.
    pub fn resolve(&self, refs: &[FunctionRef]) -> Result<FunctionTable, SimError> {
        let mut table = Vec::with_capacity(refs.len());
        for r in refs {
            let Some(f) = self.try_get(&r.name) else {
                return Err(SimError::new(format!("unknown function `{}`", r.name)).at(r.span));
            };
            if f.arity != r.arity {
                return Err(SimError::new(format!(
                    "function `{}` takes {} arguments, the model calls it with {}",
                    r.name, f.arity, r.arity
                ))
                .at(r.span));
            }
            table.push(f.clone());
        }
        Ok(FunctionTable(Arc::from(table)))
    }
}

impl Registry {
    /// Resolves a model's function references, in order: registered
    /// functions first, then the external functions `causa-extfun` runs
    /// natively, bound to the model's external objects (built here from
    /// their constructors' inlined arguments). An external function that
    /// fails (e.g. a table lookup outside a table without extrapolation)
    /// returns NaN, which the simulator reports as a non-finite value.
    pub fn resolve_model(&self, model: &solve::Model) -> Result<FunctionTable, SimError> {
        if model.external_objects.is_empty()
            && model
                .functions
                .iter()
                .all(|r| self.try_get(&r.name).is_some())
        {
            return self.resolve(&model.functions);
        }
        let mut objects = causa_extfun::Objects::new();
        objects.files = self.files.clone();
        for o in &model.external_objects {
            let args: Vec<causa_extfun::Value> = o.arguments.iter().map(ext_value).collect();
            let (object, _) =
                causa_extfun::construct(&o.constructor, &args, &causa_extfun::NoFiles).map_err(
                    |e| {
                        SimError::new(format!("the external object `{}`: {e}", o.constructor))
                            .at(o.span)
                    },
                )?;
            objects.add(object);
        }
        let objects = Arc::new(objects);
        let mut table = Vec::with_capacity(model.functions.len());
        // What a compiled function's body calls besides other compiled
        // functions: registered functions and external functions (without
        // external objects).
        let no_objects = Arc::new(causa_extfun::Objects::new());
        let other = |name: &str, arity: usize| -> Result<NativeFn, String> {
            if let Some(f) = self.try_get(name) {
                return Ok(f.clone());
            }
            match causa_extfun::scalar_arity(name) {
                Some(n) if n == arity => Ok(external_native(name, n, &no_objects)),
                _ => Err(format!("unknown function `{name}`")),
            }
        };
        let mut linker =
            crate::fninterp::Linker::new(&model.compiled_functions, Arc::clone(&objects));
        for r in &model.functions {
            if self.try_get(&r.name).is_some() {
                table.extend(self.resolve(std::slice::from_ref(r))?.0.iter().cloned());
                continue;
            }
            if let Some(f) = linker.callable(&r.name, &other) {
                let f = f.map_err(|e| SimError::new(e).at(r.span))?;
                if f.arity != r.arity {
                    return Err(SimError::new(format!(
                        "the compiled function `{}` takes {} arguments, the model calls it with {}",
                        r.name, f.arity, r.arity
                    ))
                    .at(r.span));
                }
                table.push(f);
                continue;
            }
            match causa_extfun::scalar_arity(&r.name) {
                Some(n) if n == r.arity as usize => {
                    table.push(external_native(&r.name, n, &objects))
                }
                Some(n) => {
                    return Err(SimError::new(format!(
                        "the external function `{}` takes {n} arguments, the model calls it with {}",
                        r.name, r.arity
                    ))
                    .at(r.span));
                }
                None => {
                    return Err(SimError::new(format!("unknown function `{}`", r.name)).at(r.span));
                }
            }
        }
        Ok(FunctionTable(Arc::from(table)))
    }
}

fn ext_value(v: &solve::ExtValue) -> causa_extfun::Value {
    match v {
        solve::ExtValue::Real(x) => causa_extfun::Value::Real(*x),
        solve::ExtValue::Integer(i) => causa_extfun::Value::Integer(*i),
        solve::ExtValue::Boolean(b) => causa_extfun::Value::Boolean(*b),
        solve::ExtValue::String(s) => causa_extfun::Value::String(s.clone()),
        solve::ExtValue::Array { dims, data } => causa_extfun::Value::Array {
            dims: dims.clone(),
            data: data.clone(),
        },
    }
}

/// An external function of `causa-extfun` with its partial derivatives.
fn external_native(name: &str, arity: usize, objects: &Arc<causa_extfun::Objects>) -> NativeFn {
    let value = {
        let (name, objects) = (name.to_owned(), Arc::clone(objects));
        Arc::new(move |a: &[f64]| causa_extfun::scalar(&name, &objects, a).unwrap_or(f64::NAN))
    };
    let partials = (0..arity)
        .map(|k| {
            let (name, objects) = (name.to_owned(), Arc::clone(objects));
            Arc::new(move |a: &[f64]| {
                causa_extfun::scalar_with_partials(&name, &objects, a)
                    .map(|(_, g)| g[k])
                    .unwrap_or(f64::NAN)
            }) as NativeScalarFn
        })
        .collect();
    NativeFn {
        name: name.to_owned(),
        arity: arity as u32,
        f: value,
        partials,
    }
}

/// The functions of one model, indexed as the programs call them. Cheap to
/// clone; the JIT keeps one alive as long as its code.
#[derive(Clone, Default)]
pub struct FunctionTable(pub(crate) Arc<[NativeFn]>);

impl FunctionTable {
    pub fn len(&self) -> usize {
        self.0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    pub fn get(&self, index: usize) -> &NativeFn {
        &self.0[index]
    }

    /// Append functions (used by AD to add partial derivatives) and return
    /// the index of the first one.
    pub(crate) fn extended(&self, extra: Vec<NativeFn>) -> FunctionTable {
        let mut all: Vec<NativeFn> = self.0.to_vec();
        all.extend(extra);
        FunctionTable(Arc::from(all))
    }
}
