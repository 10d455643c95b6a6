//! Expandable connectors (MLS 9.1.3): a `connect` to an undeclared member
//! of an expandable connector adds that member, with the structure of the
//! other side; connected expandable connectors are augmented with each
//! other's members until they match; declared members that no connection
//! makes present are left out of the flat model.
//!
//! Invariants:
//! - Members are added during the translation pass, before the connection
//!   sets are built (`connect.rs`), so the sets see them as ordinary
//!   connector variables.
//! - A variable outside every expandable connector is never dropped.

use crate::Ctx;
use crate::instantiate::Node;
use causa_base::{Diagnostic, Span, codes};
use std::collections::HashSet;

impl<'a> Ctx<'a> {
    /// Whether `path` (a flat node path) is an expandable connector.
    pub(crate) fn is_expandable(&self, path: &str) -> bool {
        self.expandable.contains(path)
    }

    fn exists(&self, path: &str) -> bool {
        match path.split_once('#') {
            Some((var, _)) => self.nodes.contains_key(var),
            None => self.nodes.contains_key(path),
        }
    }

    /// Called for each connected pair of a `connect`: adds an undeclared
    /// member of an expandable connector from the other side (MLS 9.1.3)
    /// and records connections of two expandable connectors for the
    /// augmentation. `false` when the pair cannot be connected.
    pub(crate) fn expandable_pair(&mut self, a: &str, b: &str, span: Span) -> bool {
        match (self.exists(a), self.exists(b)) {
            (true, true) => {}
            (false, false) => {
                self.diags.push(Diagnostic::error(
                    codes::EF001,
                    format!(
                        "`connect({a}, {b})`: both are undeclared members of expandable connectors (MLS 9.1.3)"
                    ),
                    span,
                ));
                return false;
            }
            (false, true) => self.add_member(a, b),
            (true, false) => self.add_member(b, a),
        }
        if self.is_expandable(a) && self.is_expandable(b) {
            self.exp_links.push((a.to_owned(), b.to_owned()));
        } else if self.is_expandable(a) != self.is_expandable(b) {
            self.diags.push(Diagnostic::error(
                codes::EF001,
                format!(
                    "`connect({a}, {b})`: an expandable connector can only be connected to another one (MLS 9.1.3)"
                ),
                span,
            ));
            return false;
        }
        true
    }

    /// Adds the member `to` of an expandable connector with the structure
    /// of the existing `from`: its variables (without bindings), its
    /// structured and array nodes, and, for an expandable `from`, the
    /// expandable marks (MLS 9.1.3: the new member has the type of the
    /// other side).
    pub(crate) fn add_member(&mut self, to: &str, from: &str) {
        let (from, element) = match from.split_once('#') {
            Some((v, _)) => (v, true),
            None => (from, false),
        };
        if let Some(Node::Var(i)) = self.nodes.get(from) {
            let mut v = self.vars[*i].clone();
            v.name = to.to_owned();
            v.binding = None;
            v.causality = causa_ir::flat::Causality::None;
            if element {
                v.dims.clear();
            }
            let k = self.vars.len();
            self.vars.push(v);
            self.bus_extra.push(k);
            self.nodes.insert(to.to_owned(), Node::Var(k));
            return;
        }
        // Every node below `from`, in the order of its variables.
        let below = |key: &str| {
            key.strip_prefix(from)
                .filter(|r| r.is_empty() || r.starts_with('.') || r.starts_with('['))
                .map(str::to_owned)
        };
        let mut subs: Vec<(String, Option<usize>)> = Vec::new();
        for (key, node) in &self.nodes {
            if let Some(rest) = below(key) {
                let var = match node {
                    Node::Var(i) => Some(*i),
                    _ => None,
                };
                subs.push((rest, var));
            }
        }
        // Variables first, in their order, so the new ranges are dense.
        subs.sort_by_key(|(rest, var)| (var.is_none(), var.unwrap_or(0), rest.clone()));
        let start = self.vars.len();
        let mut mapped = std::collections::HashMap::new();
        for (rest, var) in &subs {
            if let Some(i) = var {
                let mut v = self.vars[*i].clone();
                v.name = format!("{to}{rest}");
                v.binding = None;
                v.causality = causa_ir::flat::Causality::None;
                let k = self.vars.len();
                mapped.insert(*i, k);
                self.vars.push(v);
                self.bus_extra.push(k);
                self.nodes.insert(format!("{to}{rest}"), Node::Var(k));
            }
        }
        for (rest, var) in subs {
            if var.is_some() {
                continue;
            }
            let old = format!("{from}{rest}");
            let new = format!("{to}{rest}");
            let node = match self.nodes.get(&old) {
                Some(Node::Struct {
                    vars,
                    overconstrained,
                }) => {
                    let inside: Vec<usize> = vars
                        .clone()
                        .filter_map(|i| mapped.get(&i).copied())
                        .collect();
                    let lo = inside.iter().copied().min().unwrap_or(start);
                    let hi = inside.iter().copied().max().map_or(lo, |m| m + 1);
                    Node::Struct {
                        vars: lo..hi,
                        overconstrained: *overconstrained,
                    }
                }
                Some(Node::Array { dims }) => Node::Array { dims: dims.clone() },
                _ => continue,
            };
            if let Some(f) = self.oc_functions.get(&old).cloned() {
                self.oc_functions.insert(new.clone(), f);
            }
            if let Some(r) = self.op_vars.get(&old).cloned() {
                self.op_vars.insert(new.clone(), r);
            }
            if self.expandable.contains(&old) {
                self.expandable.insert(new.clone());
                self.exp_links.push((new.clone(), old));
            }
            self.nodes.insert(new, node);
        }
    }

    /// The direct members (names) of the expandable connector `path`.
    fn bus_members(&self, path: &str) -> Vec<String> {
        let mut out: Vec<String> = self
            .nodes
            .keys()
            .filter_map(|k| {
                let rest = k.strip_prefix(path)?.strip_prefix('.')?;
                let name = rest.split(['.', '[']).next()?;
                Some(name.to_owned())
            })
            .collect::<HashSet<_>>()
            .into_iter()
            .collect();
        out.sort();
        out
    }

    /// The augmentation of connected expandable connectors (each gets the
    /// members only the other has, until all match) and the presence of
    /// their members (MLS 9.1.3): a member is present when a connection
    /// to a non-expandable connector reaches it, or through connected
    /// expandable connectors; the others are dropped.
    pub(crate) fn elaborate_expandable(&mut self) {
        if self.expandable.is_empty() {
            return;
        }
        for _ in 0..32 {
            let mut changed = false;
            let links = self.exp_links.clone();
            for (x, y) in &links {
                for (p, q) in [(x, y), (y, x)] {
                    for m in self.bus_members(p) {
                        let there = format!("{q}.{m}");
                        if !self.nodes.contains_key(&there) {
                            self.add_member(&there, &format!("{p}.{m}"));
                            changed = true;
                        }
                    }
                }
            }
            if !changed {
                break;
            }
        }
        // Signals inside an expandable connector.
        let mut inside: Vec<usize> = Vec::new();
        for (i, v) in self.vars.iter().enumerate() {
            // Parameters of a bus (its sizes) are not signals.
            if v.variability <= causa_ir::flat::Variability::Parameter {
                continue;
            }
            let mut cur = v.name.as_str();
            while let Some(k) = cur.rfind(['.', '[']) {
                cur = &cur[..k];
                if self.expandable.contains(cur) {
                    inside.push(i);
                    break;
                }
            }
        }
        if inside.is_empty() {
            return;
        }
        let mut present: HashSet<String> = HashSet::new();
        for c in &self.connections {
            for (e, other) in [(&c.a, &c.b), (&c.b, &c.a)] {
                if self.is_expandable(e) && self.is_expandable(other) {
                    continue;
                }
                let e = e.split_once('#').map_or(e.as_str(), |(v, _)| v);
                present.insert(e.to_owned());
            }
        }
        let is_present = |name: &str, present: &HashSet<String>| {
            let mut cur = name;
            loop {
                if present.contains(cur) {
                    return true;
                }
                match cur.rfind(['.', '[']) {
                    Some(k) => cur = &cur[..k],
                    None => return false,
                }
            }
        };
        // Presence crosses connected expandable connectors.
        let links = self.exp_links.clone();
        for _ in 0..32 {
            let mut changed = false;
            for i in &inside {
                let name = self.vars[*i].name.clone();
                if !is_present(&name, &present) {
                    continue;
                }
                for (x, y) in &links {
                    for (p, q) in [(x, y), (y, x)] {
                        if let Some(rest) = name.strip_prefix(p.as_str())
                            && (rest.starts_with('.') || rest.starts_with('['))
                        {
                            let there = format!("{q}{rest}");
                            if !is_present(&there, &present) {
                                present.insert(there);
                                changed = true;
                            }
                        }
                    }
                }
            }
            if !changed {
                break;
            }
        }
        for i in inside {
            if !is_present(&self.vars[i].name, &present) {
                self.dropped.insert(i);
            }
        }
        // Expressions may only read present members (MLS 9.1.3).
        for (path, span) in std::mem::take(&mut self.bus_reads) {
            if let Some(Node::Var(i)) = self.nodes.get(&path)
                && self.dropped.contains(i)
            {
                self.diags.push(Diagnostic::error(
                    codes::ER001,
                    format!(
                        "`{path}` is a member of an expandable connector that no connection makes present (MLS 9.1.3)"
                    ),
                    span,
                ));
            }
        }
    }
}
