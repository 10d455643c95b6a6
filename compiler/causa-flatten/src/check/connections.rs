//! Restrictions on what `connect` may join (MLS 9.3): the variability and
//! causality of connected variables, the values of connected constants
//! and parameters, and at most one source of a signal in a connection set.

use crate::Ctx;
use causa_base::{Diagnostic, Span, codes};
use causa_ir::{ast, flat};
use std::collections::HashMap;

/// A connection-set element: a variable, the subscript of an element of
/// a primitive array connector, and whether it is an outside connector.
pub(crate) type End = (usize, Option<String>, bool);

impl Ctx<'_> {
    /// Whether variable `i` belongs to an expandable connector (its
    /// members take their causality from what they are connected to,
    /// MLS 9.1.3).
    fn in_expandable(&self, i: usize) -> bool {
        if self.bus_extra.contains(&i) {
            return true;
        }
        let name = &self.vars[i].name;
        self.expandable.iter().any(|p| {
            name.strip_prefix(p.as_str())
                .is_some_and(|r| r.starts_with('.') || r.starts_with('['))
        })
    }

    /// Checks one connected pair of variables, each given as its index,
    /// the subscript of an element of a primitive array connector and
    /// whether it is an outside connector; false when the pair is in
    /// error and must not join a connection set.
    pub(crate) fn check_connected_pair(
        &mut self,
        (ia, sa, oa): (usize, &Option<String>, bool),
        (ib, sb, ob): (usize, &Option<String>, bool),
        span: Span,
    ) -> bool {
        let (va, vb) = (&self.vars[ia], &self.vars[ib]);
        if std::mem::discriminant(&va.ty) != std::mem::discriminant(&vb.ty)
            || va.connector != vb.connector
        {
            // Reported by the caller.
            return true;
        }
        use flat::Variability::{Constant, Parameter};
        let fixed = |v: flat::Variability| match v {
            Constant => Some("constant"),
            Parameter => Some("parameter"),
            _ => None,
        };
        let (fa, fb) = (fixed(va.variability), fixed(vb.variability));
        if fa != fb {
            let what = |f: Option<&'static str>| f.unwrap_or("time-varying");
            self.diags.push(Diagnostic::error(
                codes::EF001,
                format!(
                    "`connect`: `{}` is {} but `{}` is {}; connected constants and parameters need the same variability (MLS 9.3)",
                    va.name,
                    what(fa),
                    vb.name,
                    what(fb)
                ),
                span,
            ));
            return false;
        }
        if fa.is_some() {
            // Connected constants and parameters must be equal (MLS 9.3):
            // told here when both bindings are literals.
            let literal = |v: &flat::Variable| match &v.binding {
                Some(flat::Expr::Real(x)) => Some(*x),
                Some(flat::Expr::Integer(n)) => Some(*n as f64),
                _ => None,
            };
            if let (Some(x), Some(y)) = (literal(va), literal(vb))
                && x != y
            {
                self.diags.push(Diagnostic::error(
                    codes::EF001,
                    format!(
                        "`connect`: `{}` = {x} and `{}` = {y} are connected but differ (MLS 9.3)",
                        va.name, vb.name
                    ),
                    span,
                ));
                return false;
            }
            return true;
        }
        if self.in_expandable(ia) || self.in_expandable(ib) {
            return true;
        }
        let (ca, cb) = (
            self.causal_vars.get(&ia).copied(),
            self.causal_vars.get(&ib).copied(),
        );
        let (na, nb) = (self.vars[ia].name.clone(), self.vars[ib].name.clone());
        if ca.is_some() != cb.is_some() {
            let (causal, other) = if ca.is_some() { (na, nb) } else { (nb, na) };
            self.diags.push(Diagnostic::error(
                codes::EF001,
                format!(
                    "`connect`: `{causal}` is an input or output but `{other}` is neither (MLS 9.3)"
                ),
                span,
            ));
            return false;
        }
        if ca.is_some() {
            self.checked
                .signal_links
                .push(((ia, sa.clone(), oa), (ib, sb.clone(), ob), span));
        }
        true
    }

    /// A connection set has at most one source of its signal: an inside
    /// output or a public outside input (MLS 9.3).
    pub(crate) fn check_signal_sources(&mut self) {
        let links = std::mem::take(&mut self.checked.signal_links);
        if links.is_empty() {
            return;
        }
        let mut index: HashMap<End, usize> = HashMap::new();
        let mut parent: Vec<usize> = Vec::new();
        fn find(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        let mut elems: Vec<End> = Vec::new();
        let mut node = |e: &End, parent: &mut Vec<usize>, elems: &mut Vec<End>| {
            *index.entry(e.clone()).or_insert_with(|| {
                parent.push(parent.len());
                elems.push(e.clone());
                parent.len() - 1
            })
        };
        let mut first_span: HashMap<usize, Span> = HashMap::new();
        for (a, b, span) in &links {
            let span = *span;
            let x = node(a, &mut parent, &mut elems);
            let y = node(b, &mut parent, &mut elems);
            first_span.entry(x).or_insert(span);
            first_span.entry(y).or_insert(span);
            let (rx, ry) = (find(&mut parent, x), find(&mut parent, y));
            parent[rx] = ry;
        }
        let mut sources: HashMap<usize, Vec<usize>> = HashMap::new();
        for (k, &(v, _, outside)) in elems.iter().enumerate() {
            // A protected outside input is fed by the public one it is
            // connected to, so it is no source.
            let source = match self.causal_vars.get(&v) {
                Some(ast::Causality::Output) => !outside,
                Some(ast::Causality::Input) => outside && !self.vars[v].protected,
                None => false,
            };
            if source {
                let r = find(&mut parent, k);
                sources.entry(r).or_default().push(k);
            }
        }
        let mut bad: Vec<(Span, String)> = sources
            .values()
            .filter(|s| s.len() > 1)
            .filter_map(|s| {
                let names: Vec<String> = s
                    .iter()
                    .map(|&k| format!("`{}`", self.vars[elems[k].0].name))
                    .collect();
                let span = first_span.get(&s[1]).copied()?;
                Some((span, names.join(", ")))
            })
            .collect();
        bad.sort_by_key(|(s, _)| s.start);
        for (span, names) in bad {
            self.diags.push(Diagnostic::error(
                codes::EF001,
                format!(
                    "a connection set has more than one source of its signal ({names}: inside outputs or outside inputs, MLS 9.3)"
                ),
                span,
            ));
        }
    }
}
