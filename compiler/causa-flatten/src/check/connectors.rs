//! Restrictions on connector classes (MLS 9.3.1).

use crate::Ctx;
use crate::lookup::{InstRef, Member};
use causa_base::{Diagnostic, Span, codes};
use causa_ir::{ast, flat};
use std::ops::Range;

impl<'a> Ctx<'a> {
    /// A connector has as many flow variables as potential variables:
    /// non-causal, non-flow, non-stream variables that are neither
    /// parameters nor constants, counted as scalars (MLS 9.3.1). A
    /// connector with an overconstrained record inside is not counted
    /// here (its `equalityConstraint` residue stands for the record).
    pub(crate) fn check_connector_balance(
        &mut self,
        path: &str,
        inst: &InstRef<'a>,
        vars: Range<usize>,
        span: Span,
    ) {
        let inner = format!("{path}.");
        if self
            .oc_functions
            .keys()
            .any(|k| k == path || k.starts_with(&inner))
        {
            return;
        }
        // Structured members with `flow` or `stream`: their variables
        // have the prefix too (MLS 4.4.2.2).
        let mut prefixed: Vec<(String, ast::ConnectorPrefix)> = Vec::new();
        let members = self.members(&Self::root_of(inst));
        for m in &members.list {
            let Member::Component(c) = m else { continue };
            if let Some(cp) = c.clause.prefix.connector {
                prefixed.push((format!("{path}.{}", c.name), cp));
            }
            if self.has_equality_constraint(c, 0) {
                return;
            }
        }
        let qname = inst.qname.clone();
        let mut flows = 0u64;
        let mut potentials = 0u64;
        let mut streams = 0u64;
        for i in vars {
            let v = &self.vars[i];
            let via = prefixed
                .iter()
                .find(|(p, _)| {
                    v.name
                        .strip_prefix(p.as_str())
                        .is_some_and(|r| r.starts_with('.') || r.starts_with('['))
                })
                .map(|(_, cp)| *cp);
            let size: u64 = v
                .dims
                .iter()
                .map(|d| match d {
                    flat::Dim::Fixed(n) => *n,
                    _ => 1,
                })
                .product();
            let kind = match via {
                Some(ast::ConnectorPrefix::Flow) => Some(flat::ConnectorKind::Flow),
                Some(ast::ConnectorPrefix::Stream) => Some(flat::ConnectorKind::Stream),
                None => v.connector,
            };
            match kind {
                Some(flat::ConnectorKind::Flow) => flows += size,
                Some(flat::ConnectorKind::Stream) => streams += size,
                None => {
                    if !self.causal_vars.contains_key(&i)
                        && matches!(
                            v.variability,
                            flat::Variability::Continuous | flat::Variability::Discrete
                        )
                    {
                        potentials += size;
                    }
                }
            }
        }
        if streams > 0 && flows != 1 {
            self.diags.push(Diagnostic::error(
                codes::EF001,
                format!(
                    "the stream connector `{qname}` has {flows} scalar flow variables; a connector with stream variables needs exactly one (MLS 15.1)"
                ),
                span,
            ));
            return;
        }
        if flows != potentials {
            self.diags.push(Diagnostic::error(
                codes::EF001,
                format!(
                    "the connector `{qname}` has {potentials} potential and {flows} flow variables; \
                     a connector needs as many of each (MLS 9.3.1)"
                ),
                span,
            ));
        }
    }

    /// Whether the type of `c`, or of a component inside it, defines
    /// `equalityConstraint` (an overconstrained type or record, MLS 9.4).
    fn has_equality_constraint(&mut self, c: &crate::lookup::CompMember<'a>, depth: usize) -> bool {
        if depth > 4 {
            return false;
        }
        let Some(class) = self.lookup_class_name_quiet(&c.clause.type_name, &c.type_scope) else {
            return false;
        };
        let Some(def) = class.def() else { return false };
        let direct = crate::lookup::elements(def).any(|(e, _)| {
            matches!(e, ast::Element::Class(ce) if ce.class.name.name == "equalityConstraint")
        });
        if direct {
            return true;
        }
        if !matches!(
            def.kind,
            ast::ClassKind::Record | ast::ClassKind::Connector | ast::ClassKind::Type
        ) {
            return false;
        }
        let Some(inst) = self.package_inst(&class) else {
            return false;
        };
        let members = self.members(&inst);
        members.list.iter().any(|m| match m {
            Member::Component(e) => self.has_equality_constraint(e, depth + 1),
            Member::Class(ce) => ce.def.name.name == "equalityConstraint",
        })
    }
}

impl<'a> Ctx<'a> {
    /// A `connect` argument that is a component of the class itself is a
    /// connector: its type is a connector class (MLS 9.1). False (with a
    /// diagnostic) when it is not.
    pub(crate) fn check_connect_argument(
        &mut self,
        r: &'a ast::ComponentRef,
        sc: &crate::eval::Scope<'a>,
    ) -> bool {
        if r.global {
            return true;
        }
        if r.parts.len() > 2 {
            return self.check_connect_form(r, sc);
        }
        if r.parts.len() != 1 {
            return true;
        }
        let name = &r.parts[0].name.name;
        let n = self.diags.len();
        let found = self.lookup_first(&sc.inst, name);
        self.diags.truncate(n);
        let Some(crate::lookup::Found::Component { member, .. }) = found else {
            return true;
        };
        let Some(class) =
            self.lookup_class_name_quiet(&member.clause.type_name, &member.type_scope)
        else {
            return true;
        };
        let connector = class.def().is_some_and(|d| {
            matches!(
                d.kind,
                ast::ClassKind::Connector | ast::ClassKind::ExpandableConnector
            )
        });
        if !connector {
            self.diags.push(Diagnostic::error(
                codes::EF001,
                format!("`connect` needs connectors, and `{name}` is not one (MLS 9.1)"),
                r.span,
            ));
        }
        connector
    }

    /// A `connect` argument is `c1.c2…cn` (a connector of the class and
    /// connectors inside it) or `m.c` (a connector of a component `m`,
    /// MLS 9.1): two components that are not connectors before the first
    /// connector are an error. False (with a diagnostic) then.
    fn check_connect_form(
        &mut self,
        r: &'a ast::ComponentRef,
        sc: &crate::eval::Scope<'a>,
    ) -> bool {
        let n = self.diags.len();
        let found = self.lookup_first(&sc.inst, &r.parts[0].name.name);
        let first = match found {
            Some(crate::lookup::Found::Component { member, .. }) => Some(member),
            _ => None,
        };
        let first_class = first
            .as_ref()
            .and_then(|m| self.lookup_class_name_quiet(&m.clause.type_name, &m.type_scope));
        let is_connector = |c: &crate::lookup::ClassRef<'a>| {
            c.def().is_some_and(|d| {
                matches!(
                    d.kind,
                    ast::ClassKind::Connector | ast::ClassKind::ExpandableConnector
                )
            })
        };
        let mut bad = false;
        if let Some(class) = first_class
            && !is_connector(&class)
            && let Some(inst) = self.package_inst(&class)
            && let Some(Member::Component(second)) = self.members(&inst).get(&r.parts[1].name.name)
        {
            let second = second.clone();
            if let Some(c2) =
                self.lookup_class_name_quiet(&second.clause.type_name, &second.type_scope)
                && c2.def().is_some_and(|d| {
                    matches!(
                        d.kind,
                        ast::ClassKind::Model | ast::ClassKind::Block | ast::ClassKind::Class
                    )
                })
            {
                bad = true;
            }
        }
        self.diags.truncate(n);
        if bad {
            self.diags.push(Diagnostic::error(
                codes::EF001,
                "a `connect` argument is `c1.c2…` (a connector of the class) or `m.c` (a connector of one of its components), not a connector two components down (MLS 9.1)",
                r.span,
            ));
        }
        !bad
    }
}
