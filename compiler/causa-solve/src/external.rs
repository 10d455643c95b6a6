//! Calls of external functions in DAE expressions (MLS 12.9): a call of
//! an external (C) function by name, whose arguments are scalars or
//! external objects (a constructor call with literal arguments, as
//! `causa-dae` leaves them, MLS 12.9.7), becomes [`Op::Call`] of a
//! [`solve::FunctionRef`] with the object passed as the constant
//! `index + 1` into [`solve::Model::external_objects`]. Which names exist
//! is for the simulator's registry to say.

use causa_base::Span;
use causa_ir::flat::Expr;
use causa_ir::solve::{self, ExtValue};
use std::cell::RefCell;

/// The functions and objects the programs of one model call.
#[derive(Default)]
pub(crate) struct Externals {
    inner: RefCell<(Vec<solve::FunctionRef>, Vec<solve::ExternalObject>)>,
}

impl Externals {
    /// The index of function `name` of `arity` arguments.
    pub(crate) fn function(&self, name: &str, arity: usize, span: Option<Span>) -> u32 {
        let mut g = self.inner.borrow_mut();
        if let Some(k) =
            g.0.iter()
                .position(|f| f.name == name && f.arity as usize == arity)
        {
            return k as u32;
        }
        g.0.push(solve::FunctionRef {
            name: name.to_owned(),
            arity: arity as u32,
            span,
        });
        (g.0.len() - 1) as u32
    }

    /// The handle (index + 1) of the object a constructor call builds, or
    /// `None` when `e` is not one.
    pub(crate) fn try_object(&self, e: &Expr, span: Option<Span>) -> Result<Option<f64>, String> {
        let Expr::Call {
            function,
            builtin: false,
            arguments,
            ..
        } = e
        else {
            return Ok(None);
        };
        if !is_constructor_name(function) {
            return Ok(None);
        }
        let arguments = arguments
            .iter()
            .map(ExtValue::from_literal)
            .collect::<Result<Vec<_>, _>>()?;
        let object = solve::ExternalObject {
            constructor: function.clone(),
            arguments,
            span,
        };
        let mut g = self.inner.borrow_mut();
        let k =
            match g.1.iter().position(|o| {
                o.constructor == object.constructor && o.arguments == object.arguments
            }) {
                Some(k) => k,
                None => {
                    g.1.push(object);
                    g.1.len() - 1
                }
            };
        Ok(Some(k as f64 + 1.0))
    }

    pub(crate) fn take(&self) -> (Vec<solve::FunctionRef>, Vec<solve::ExternalObject>) {
        std::mem::take(&mut *self.inner.borrow_mut())
    }
}

/// External-object constructors are the `…_init…` functions of
/// `ModelicaStandardTables` (the only external objects that exist natively).
fn is_constructor_name(name: &str) -> bool {
    name.starts_with("ModelicaStandardTables_") && name.contains("_init")
}
