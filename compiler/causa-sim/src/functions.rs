//! Native functions that Solver IR programs call by index
//! ([`causa_ir::solve::Op::Call`]): builtins and, later, external functions.
//! A model names them in [`causa_ir::solve::Model::functions`]; a
//! [`FunctionTable`] resolves those names once, before execution.

use crate::SimError;
use causa_ir::solve::FunctionRef;
use std::sync::Arc;

/// A scalar function of scalar arguments.
pub type NativeScalarFn = fn(&[f64]) -> f64;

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
}

impl Registry {
    pub fn new() -> Registry {
        Registry::default()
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
