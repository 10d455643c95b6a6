//! The structure pass: instantiate the model's components recursively
//! (MLS 5.6 instantiation), evaluating conditions (MLS 4.4.5) and array
//! sizes (MLS 4.5, 10.1), binding `outer` to `inner` (MLS 5.4), and
//! creating one flat variable per primitive component.

use crate::connect::{Connection, Graph};
use crate::eval::{Scope, Value};
use crate::lookup::{ClassBody, ClassRef, CompMember, Found, InstRef, Member, Prim, ScopeKind};
use crate::modify::{Binding, Mod};
use crate::{Arena, ClassLibrary, Config};
use causa_base::{Diagnostic, Span, codes};
use causa_ir::{ast, flat};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::ops::Range;

/// Attributes of the primitive types that a modifier may set (MLS 4.9).
pub(crate) const ATTRIBUTES: &[&str] = &[
    "start",
    "fixed",
    "nominal",
    "min",
    "max",
    "unit",
    "displayUnit",
    "quantity",
    "stateSelect",
    "unbounded",
];

pub(crate) enum Node {
    /// An instance of a structured class (model, block, connector, record).
    Struct {
        /// The variables of the instance, contiguous in `Ctx::vars`.
        vars: Range<usize>,
        overconstrained: bool,
    },
    /// An array of structured instances: elements are `name[i,j]`.
    Array {
        dims: Vec<usize>,
    },
    Var(usize),
    /// An `outer` element, bound to its `inner` (MLS 5.4).
    Alias(String),
}

pub(crate) struct PendingVar<'a> {
    pub var: usize,
    pub binding: Option<Binding<'a>>,
    pub attributes: Vec<(String, Binding<'a>)>,
}

/// Prefixes that propagate from a structured component to its elements.
#[derive(Clone, Copy, Default)]
pub(crate) struct Inherited {
    variability: Option<ast::Variability>,
    causality: Option<ast::Causality>,
    /// `flow`/`stream` of an enclosing record component: it applies to
    /// the record's primitive elements (`flow Complex i`, MLS 9.3).
    connector: Option<ast::ConnectorPrefix>,
    top_level: bool,
}

pub(crate) struct Ctx<'a> {
    pub library: &'a dyn ClassLibrary,
    pub arena: &'a Arena,
    pub diags: Vec<Diagnostic>,
    pub depth: usize,
    pub eval_depth: usize,
    pub packages: HashMap<String, InstRef<'a>>,
    pub loaded: HashMap<String, Option<ClassRef<'a>>>,
    pub eval_cache: HashMap<String, Option<Value>>,
    /// Results of compile-time function calls by function and arguments.
    pub fn_cache: HashMap<String, Option<Vec<Value>>>,
    /// Nesting of compile-time function calls and the statements executed
    /// by the outermost one (`interp.rs`).
    pub fn_depth: usize,
    pub fn_steps: usize,
    /// Why the last compile-time external call failed (a missing MAT
    /// file or matrix), for the diagnostic of what needed its value.
    pub ext_error: Option<String>,
    /// The external failures behind cached failed calls, by cache key.
    pub fn_errors: HashMap<String, String>,
    pub nodes: HashMap<String, Node>,
    pub vars: Vec<flat::Variable>,
    pub pending_vars: Vec<PendingVar<'a>>,
    pub pending_sections: Vec<(InstRef<'a>, &'a ast::Section)>,
    pub outers: Vec<(String, String, Span)>,
    /// The top-level instance.
    pub top: Option<InstRef<'a>>,
    /// `inner` declarations added at the top level for `outer` ones
    /// without a match (MLS 5.4), instantiated after the tree.
    pub auto_inners: Vec<(CompMember<'a>, Span)>,
    /// Expandable connector instances (MLS 9.1.3, `expandable.rs`).
    pub expandable: HashSet<String>,
    /// Flat paths of connector instances (and of arrays of them), to tell
    /// outside connectors from inside ones (MLS 9.1.2).
    pub connector_paths: HashSet<String>,
    /// Connected pairs of expandable connectors.
    pub exp_links: Vec<(String, String)>,
    /// Variables added to expandable connectors by augmentation.
    pub bus_extra: Vec<usize>,
    /// Variables of expandable connectors that are not present.
    pub dropped: HashSet<usize>,
    /// Variables read by expressions while expandable connectors exist.
    pub bus_reads: Vec<(String, Span)>,
    /// The names of the added `inner` elements and their classes.
    pub added_inners: HashMap<String, String>,
    pub inners: HashMap<String, (CompMember<'a>, InstRef<'a>)>,
    /// The path of each `inner outer` element and the path of the enclosing
    /// `inner` its outer part stands for: local references to the element
    /// go there, while the elements below it see its inner part (MLS 5.4).
    pub outer_parts: HashMap<String, String>,
    pub disabled: HashSet<String>,
    pub stream_flow: HashMap<String, String>,
    pub equations: Vec<flat::Equation>,
    pub initial_equations: Vec<flat::Equation>,
    pub algorithms: Vec<flat::Algorithm>,
    pub initial_algorithms: Vec<flat::Algorithm>,
    pub functions: BTreeMap<String, Option<flat::Function>>,
    pub types: BTreeMap<String, flat::TypeDef>,
    pub constants: BTreeMap<String, Option<flat::Variable>>,
    pub connections: Vec<Connection>,
    pub graph: Graph,
    pub insts: usize,
    /// Set when a loop body indexes an array of components with the loop
    /// iterator, so the loop must be unrolled.
    pub need_unroll: bool,
    /// The `equalityConstraint` function of each overconstrained record
    /// instance (MLS 9.4).
    pub oc_functions: HashMap<String, ClassRef<'a>>,
    /// Record components with a binding: the path, the binding, the
    /// record's variables and whether it is a parameter or constant.
    pub record_bindings: Vec<(String, Binding<'a>, Range<usize>, bool)>,
    /// Instances (and arrays of them) of operator records: the path and
    /// the operator record's qualified name (`operators.rs`, MLS 14).
    pub op_vars: HashMap<String, String>,
    /// A class name (an alias included) and the operator record it is.
    pub op_bases: HashMap<String, Option<String>>,
    /// Operator records by qualified name.
    pub op_classes: HashMap<String, ClassRef<'a>>,
    /// Function signatures for operator matching, by qualified name.
    pub sigs: HashMap<String, Option<std::rc::Rc<crate::operators::Sig>>>,
    /// Iterators made for element-wise operator applications.
    pub op_iters: usize,
    /// Class definitions already checked (`check/`).
    pub checked: crate::check::Checked<'a>,
    /// The paths of protected components (MLS 4.1), for access checks.
    pub protected: HashSet<String>,
    /// The variables declared `input` or `output` (also through a short
    /// class or an enclosing component), for the connector balance.
    pub causal_vars: HashMap<usize, ast::Causality>,
    /// Conditional components that are present: they may only be
    /// modified or connected (MLS 4.4.5).
    pub conditional: HashSet<String>,
}

fn join(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_owned()
    } else {
        format!("{prefix}.{name}")
    }
}

fn index_suffix(idx: &[usize]) -> String {
    let parts: Vec<String> = idx.iter().map(usize::to_string).collect();
    format!("[{}]", parts.join(","))
}

/// Every index tuple of an array of the given dimensions, in row-major order.
pub(crate) fn index_tuples(dims: &[usize]) -> Vec<Vec<usize>> {
    let mut out = vec![Vec::new()];
    for &d in dims {
        let mut next = Vec::with_capacity(out.len() * d);
        for t in &out {
            for i in 1..=d {
                let mut t = t.clone();
                t.push(i);
                next.push(t);
            }
        }
        out = next;
    }
    out
}

/// The text of a description string list.
pub(crate) fn description(strings: &[ast::StringLit]) -> Option<String> {
    if strings.is_empty() {
        None
    } else {
        Some(strings.iter().map(|s| s.raw.as_str()).collect())
    }
}

enum TypeClass<'a> {
    Prim(flat::Type),
    Struct(ClassRef<'a>),
}

impl<'a> Ctx<'a> {
    pub(crate) fn new(library: &'a dyn ClassLibrary, arena: &'a Arena) -> Ctx<'a> {
        Ctx {
            library,
            arena,
            diags: Vec::new(),
            depth: 0,
            eval_depth: 0,
            packages: HashMap::new(),
            loaded: HashMap::new(),
            eval_cache: HashMap::new(),
            fn_cache: HashMap::new(),
            fn_depth: 0,
            ext_error: None,
            fn_errors: HashMap::new(),
            fn_steps: 0,
            nodes: HashMap::new(),
            vars: Vec::new(),
            pending_vars: Vec::new(),
            pending_sections: Vec::new(),
            outers: Vec::new(),
            top: None,
            auto_inners: Vec::new(),
            added_inners: HashMap::new(),
            expandable: HashSet::new(),
            connector_paths: HashSet::new(),
            exp_links: Vec::new(),
            bus_extra: Vec::new(),
            dropped: HashSet::new(),
            bus_reads: Vec::new(),
            inners: HashMap::new(),
            outer_parts: HashMap::new(),
            disabled: HashSet::new(),
            stream_flow: HashMap::new(),
            equations: Vec::new(),
            initial_equations: Vec::new(),
            algorithms: Vec::new(),
            initial_algorithms: Vec::new(),
            functions: BTreeMap::new(),
            types: BTreeMap::new(),
            constants: BTreeMap::new(),
            connections: Vec::new(),
            graph: Graph::default(),
            insts: 0,
            need_unroll: false,
            oc_functions: HashMap::new(),
            record_bindings: Vec::new(),
            op_vars: HashMap::new(),
            op_bases: HashMap::new(),
            op_classes: HashMap::new(),
            sigs: HashMap::new(),
            op_iters: 0,
            checked: crate::check::Checked::default(),
            protected: HashSet::new(),
            causal_vars: HashMap::new(),
            conditional: HashSet::new(),
        }
    }

    /// The class `name` by its qualified name, from the top level.
    pub(crate) fn find_top_class(&mut self, name: &str) -> Option<ClassRef<'a>> {
        let parts: Vec<&str> = name.split('.').collect();
        let mut found = self.lookup_global(parts[0]);
        for p in &parts[1..] {
            found = match found {
                Some(Found::Class(c)) => self.class_member(&c, p),
                _ => None,
            };
        }
        match found {
            Some(Found::Class(c)) => Some(c),
            _ => None,
        }
    }

    /// See [`crate::unbound_inputs`].
    pub(crate) fn unbound_top_inputs(&mut self, name: &str) -> Option<Vec<String>> {
        let class = self.find_top_class(name)?;
        let span = class.def()?.span;
        let class = self.resolve_short(class, span)?;
        let top = self.new_inst(&class, Some(String::new()), ScopeKind::Instance)?;
        let mut out = Vec::new();
        self.unbound_inputs_of(&top, "", 0, &mut out);
        Some(out)
    }

    /// The unbound inputs among the public members of `inst`, and inside
    /// its (non-expandable) connectors: the members of a top-level
    /// connector are top-level too (MLS 4.7).
    fn unbound_inputs_of(
        &mut self,
        inst: &InstRef<'a>,
        prefix: &str,
        depth: usize,
        out: &mut Vec<String>,
    ) {
        if depth > 8 {
            return;
        }
        let members = self.members(inst);
        for m in &members.list {
            let Member::Component(c) = m else { continue };
            if c.protected {
                continue;
            }
            if let Some(cond) = c.condition
                && self
                    .eval(cond, &Scope::new(&c.owner))
                    .and_then(|v| v.as_bool())
                    == Some(false)
            {
                continue;
            }
            let path = join(prefix, &c.name);
            let causality = c
                .clause
                .prefix
                .causality
                .or_else(|| self.short_causality(c));
            if causality == Some(ast::Causality::Input) {
                let mods = self.effective_mod(c);
                if mods.binding.is_none() || mods.broken {
                    out.push(path);
                }
                continue;
            }
            let Some((class, _)) = self.type_dims(c) else {
                continue;
            };
            if class
                .def()
                .is_some_and(|d| d.kind == ast::ClassKind::Connector)
                && let Some((sub, _)) = self.component_inst(c, inst, &[])
            {
                self.unbound_inputs_of(&sub, &path, depth + 1, out);
            }
        }
    }

    pub(crate) fn flatten_model(&mut self, name: &str, config: &Config) -> Option<flat::Model> {
        let parts: Vec<&str> = name.split('.').collect();
        let mut found = self.lookup_global(parts[0]);
        for p in &parts[1..] {
            found = match found {
                Some(Found::Class(c)) => self.class_member(&c, p),
                _ => None,
            };
        }
        let Some(Found::Class(class)) = found else {
            self.diags.push(Diagnostic::new(
                codes::ER004,
                causa_base::Severity::Error,
                format!("cannot find model `{name}`"),
                None,
            ));
            return None;
        };
        let def = class.def()?;
        let span = def.span;
        let class = self.resolve_short(class, span)?;
        let def = class.def()?;
        if def.partial {
            self.diags.push(Diagnostic::error(
                codes::EI004,
                format!("`{name}` is partial and cannot be flattened (MLS 4.7)"),
                def.name.span,
            ));
        }
        if matches!(def.kind, ast::ClassKind::Package | ast::ClassKind::Function) {
            self.diags.push(Diagnostic::error(
                codes::EI001,
                format!(
                    "not supported yet: flattening a {} (`{name}`); give a model",
                    def.kind.keyword()
                ),
                def.name.span,
            ));
            return None;
        }
        let top = self.new_inst(&class, Some(String::new()), ScopeKind::Instance)?;
        self.top = Some(top.clone());
        let inherited = Inherited {
            top_level: true,
            ..Inherited::default()
        };
        self.instantiate_members(&top, inherited);
        self.bind_outers();
        self.translate_pending();
        self.run_subtype_checks();
        self.check_binding_cycles();
        self.check_discrete_bindings();
        let equations = std::mem::take(&mut self.equations);
        self.check_if_equation_counts(&equations);
        self.equations = equations;
        self.elaborate_expandable();
        self.finish_connections();
        self.check_signal_sources();
        if !self.dropped.is_empty() {
            // Members of expandable connectors that are not present
            // (MLS 9.1.3).
            let dropped = std::mem::take(&mut self.dropped);
            let mut k = 0;
            self.vars.retain(|_| {
                k += 1;
                !dropped.contains(&(k - 1))
            });
        }
        let annotation = match &def.body {
            ast::ClassBody::Long(l) => l
                .composition
                .annotation
                .as_ref()
                .and_then(|a| crate::expr::selected_annotation(a, &["experiment"])),
            _ => None,
        };
        let desc = match &def.body {
            ast::ClassBody::Long(l) => description(&l.description),
            ast::ClassBody::Short(s) => description(&s.description.strings),
            _ => None,
        };
        let model = flat::Model {
            name: name.to_owned(),
            description: desc,
            types: std::mem::take(&mut self.types).into_values().collect(),
            functions: std::mem::take(&mut self.functions)
                .into_values()
                .flatten()
                .collect(),
            constants: std::mem::take(&mut self.constants)
                .into_values()
                .flatten()
                .collect(),
            variables: std::mem::take(&mut self.vars),
            equations: std::mem::take(&mut self.equations),
            initial_equations: std::mem::take(&mut self.initial_equations),
            algorithms: std::mem::take(&mut self.algorithms),
            initial_algorithms: std::mem::take(&mut self.initial_algorithms),
            annotation,
            span,
        };
        if config.check_balance && !self.diags.iter().any(Diagnostic::is_error) {
            crate::connect::check_balance(&model, &mut self.diags);
        }
        Some(model)
    }

    /// Instantiates the components of `inst` and queues its equations.
    pub(crate) fn instantiate_members(&mut self, inst: &InstRef<'a>, inh: Inherited) {
        self.insts += 1;
        if self.depth > 60 || self.insts > 200_000 {
            self.diags.push(Diagnostic::error(
                codes::EI003,
                format!("instance tree of `{}` is too deep or too large", inst.qname),
                inst.def.name.span,
            ));
            return;
        }
        self.depth += 1;
        let members = self.members(inst);
        self.check_modifiers(inst, &members);
        self.check_instance_class(inst, &members);
        let prefix = inst.prefix.clone().unwrap_or_default();
        for m in &members.list {
            if let Member::Component(c) = m
                && c.prefixes.inner
            {
                self.inners
                    .insert(join(&prefix, &c.name), (c.clone(), inst.clone()));
            }
        }
        for m in &members.list {
            if let Member::Component(c) = m {
                self.instantiate_component(inst, c, inh);
            }
        }
        let parts = std::iter::once(inst.clone()).chain(members.parts.iter().cloned());
        for part in parts {
            if let ast::ClassBody::Long(l) = &part.def.body {
                for s in &l.composition.sections {
                    if matches!(
                        s,
                        ast::Section::Equation { .. } | ast::Section::Algorithm { .. }
                    ) {
                        self.pending_sections.push((part.clone(), s));
                    }
                }
            }
        }
        self.depth -= 1;
    }

    /// Modifiers must name elements of the class (MLS 7.2).
    fn check_modifiers(&mut self, inst: &InstRef<'a>, members: &crate::lookup::Members<'a>) {
        for (name, m) in &inst.mods.subs {
            if let Some(Member::Component(c)) = members.get(name)
                && c.protected
            {
                self.diags.push(Diagnostic::error(
                    codes::ER005,
                    format!(
                        "`{name}` is protected in `{}` and cannot be modified from outside (MLS 4.1)",
                        inst.qname
                    ),
                    m.span.unwrap_or(inst.def.name.span),
                ));
            }
            if members.get(name).is_none() {
                let span = m.span.unwrap_or(inst.def.name.span);
                let mut d = Diagnostic::error(
                    codes::ER002,
                    format!(
                        "modifier of non-existent element `{name}` in `{}`",
                        inst.qname
                    ),
                    span,
                );
                if let Some(best) =
                    crate::did_you_mean(name, members.map.keys().map(String::as_str))
                {
                    d = d.with_hint(format!("did you mean `{best}`?"));
                }
                self.diags.push(d);
            }
        }
    }

    /// The type of a component, short classes followed, with the array
    /// dimensions the type adds.
    pub(crate) fn type_dims(&mut self, m: &CompMember<'a>) -> Option<(ClassRef<'a>, Vec<usize>)> {
        let class = self.lookup_class_name_quiet(&m.clause.type_name, &m.type_scope)?;
        let mut class = class;
        let mut dims = Vec::new();
        for _ in 0..64 {
            let Some(def) = class.def() else { break };
            let ast::ClassBody::Short(s) = &def.body else {
                // `type Orientation extends QuaternionBase; ... end` with
                // `type QuaternionBase = Real[4]`: a type whose only base is
                // a (possibly array) type of a primitive is that type
                // (MLS 4.9, 7.1).
                match self.type_base(&class) {
                    Some(next) => {
                        class = next;
                        continue;
                    }
                    None => break,
                }
            };
            // A top-level short class (in a standalone file) has the
            // global scope as its enclosing scope (MLS 5.3.1).
            let scope = match &class.scope {
                Some(s) => s.clone(),
                None => self.new_inst(&class, None, ScopeKind::Package)?,
            };
            if let Some(subs) = &s.subscripts {
                let sc = Scope::new(&scope);
                for sub in subs {
                    match sub {
                        ast::Subscript::Expr(e) => dims.push(self.eval_dim(e, &sc)?),
                        ast::Subscript::Colon { .. } => return None,
                    }
                }
            }
            let base = self.lookup_class_name_quiet(&s.base, &scope)?;
            let own = s
                .modification
                .as_ref()
                .map(|cm| Mod::from_class_mod(cm, &scope))
                .unwrap_or_default();
            let mods = Mod::merge(&class.mods, &Mod::merge(&own, &base.mods));
            let qname = if mods.is_empty() {
                base.qname.clone()
            } else {
                class.qname.clone()
            };
            class = ClassRef {
                mods,
                qname,
                ..base
            };
        }
        Some((class, dims))
    }

    /// The base of a long `type` definition that has exactly one
    /// `extends` and no components, when that base is a primitive type or
    /// a short type definition, with the modifiers merged (outer first).
    fn type_base(&mut self, class: &ClassRef<'a>) -> Option<ClassRef<'a>> {
        let def = class.def()?;
        if def.kind != ast::ClassKind::Type {
            return None;
        }
        let mut base = None;
        for (e, _) in crate::lookup::elements(def) {
            match e {
                ast::Element::Extends(ext) if base.is_none() => base = Some(ext),
                ast::Element::Extends(_) | ast::Element::Component(_) => return None,
                _ => {}
            }
        }
        let ext = base?;
        let inst = self.new_inst(class, None, ScopeKind::Package)?;
        let found = self.lookup_class_name_quiet(&ext.base, &inst)?;
        let primitive_like = match found.body {
            ClassBody::Builtin(_) => true,
            ClassBody::Ast(d) => matches!(d.body, ast::ClassBody::Short(_)),
        };
        if !primitive_like {
            return None;
        }
        let own = ext
            .modification
            .as_ref()
            .map(|cm| Mod::from_class_mod(cm, &inst))
            .unwrap_or_default();
        let mods = Mod::merge(&class.mods, &Mod::merge(&own, &found.mods));
        Some(ClassRef {
            mods,
            qname: class.qname.clone(),
            ..found
        })
    }

    pub(crate) fn lookup_class_name_quiet(
        &mut self,
        name: &ast::Name,
        scope: &InstRef<'a>,
    ) -> Option<ClassRef<'a>> {
        let n = self.diags.len();
        let r = self.lookup_class_name(name, scope, false);
        self.diags.truncate(n);
        r
    }

    /// What a class is as the type of a component.
    fn classify(&mut self, class: &ClassRef<'a>) -> TypeClass<'a> {
        match class.body {
            ClassBody::Builtin(p) => TypeClass::Prim(match p {
                Prim::Real => flat::Type::Real,
                Prim::Integer => flat::Type::Integer,
                Prim::Boolean => flat::Type::Boolean,
                Prim::String => flat::Type::String,
                Prim::Clock => flat::Type::Clock,
                Prim::StateSelect => flat::Type::Enumeration("StateSelect".into()),
                Prim::AssertionLevel => flat::Type::Enumeration("AssertionLevel".into()),
                Prim::ExternalObject => flat::Type::ExternalObject(class.qname.clone()),
            }),
            ClassBody::Ast(def) => {
                if let ast::ClassBody::Enumeration(e) = &def.body {
                    self.register_enum(&class.qname, e, def.span);
                    return TypeClass::Prim(flat::Type::Enumeration(class.qname.clone()));
                }
                // `type T extends Real(...)` and external objects.
                for (e, _) in crate::lookup::elements(def) {
                    if let ast::Element::Extends(ext) = e
                        && let [p] = ext.base.parts.as_slice()
                    {
                        match p.name.as_str() {
                            "ExternalObject" => {
                                return TypeClass::Prim(flat::Type::ExternalObject(
                                    class.qname.clone(),
                                ));
                            }
                            "Real" | "Integer" | "Boolean" | "String" => {
                                let t = match p.name.as_str() {
                                    "Real" => flat::Type::Real,
                                    "Integer" => flat::Type::Integer,
                                    "Boolean" => flat::Type::Boolean,
                                    _ => flat::Type::String,
                                };
                                return TypeClass::Prim(t);
                            }
                            _ => {}
                        }
                    }
                }
                TypeClass::Struct(class.clone())
            }
        }
    }

    pub(crate) fn register_enum(&mut self, qname: &str, e: &ast::EnumerationClass, span: Span) {
        if self.types.contains_key(qname) {
            return;
        }
        self.check_enum_literals(e);
        let literals = e
            .literals
            .iter()
            .flatten()
            .map(|l| l.name.name.clone())
            .collect();
        self.types.insert(
            qname.to_owned(),
            flat::TypeDef::Enumeration {
                name: qname.to_owned(),
                literals,
                span,
            },
        );
    }

    /// The instance of a structured component (element `idx` of an array)
    /// for lookup and evaluation, without instantiating it.
    pub(crate) fn component_inst(
        &mut self,
        m: &CompMember<'a>,
        root: &InstRef<'a>,
        idx: &[usize],
    ) -> Option<(InstRef<'a>, ClassRef<'a>)> {
        let (class, _) = self.type_dims(m)?;
        class.def()?;
        let mods = Mod::merge(&m.modifier, &class.mods).indexed(idx);
        let mut name = m.name.clone();
        if !idx.is_empty() {
            name.push_str(&index_suffix(idx));
        }
        let prefix = root.prefix.as_ref().map(|p| join(p, &name));
        let kind = if prefix.is_some() {
            ScopeKind::Instance
        } else {
            ScopeKind::Package
        };
        let c = ClassRef {
            mods,
            ..class.clone()
        };
        Some((self.new_inst(&c, prefix, kind)?, class))
    }

    /// The `inner` element an `outer` one stands for (MLS 5.4).
    pub(crate) fn find_inner(
        &mut self,
        m: &CompMember<'a>,
        root: &InstRef<'a>,
    ) -> Option<(CompMember<'a>, InstRef<'a>)> {
        let mut prefix = root.prefix.clone()?;
        if prefix.is_empty() && self.added_inners.contains_key(&m.name) {
            // An `outer` of the top model is the `inner` added for it.
            return self.inners.get(&m.name).cloned();
        }
        loop {
            // The enclosing instances of `prefix`, innermost first.
            let parent = match prefix.rfind('.') {
                Some(i) => prefix[..i].to_owned(),
                None if prefix.is_empty() => return None,
                None => String::new(),
            };
            if let Some(found) = self.inners.get(&join(&parent, &m.name)) {
                return Some(found.clone());
            }
            prefix = parent;
        }
    }

    fn instantiate_component(&mut self, parent: &InstRef<'a>, c: &CompMember<'a>, inh: Inherited) {
        let prefix = join(parent.prefix.as_deref().unwrap_or(""), &c.name);
        if c.prefixes.outer && !c.prefixes.inner {
            let reported = match self.find_inner(c, parent) {
                None => self.add_inner(c, parent),
                Some((inner, root)) => {
                    self.check_added_inner(c, &inner, &root) || self.check_outer(c, &inner)
                }
            };
            if !reported {
                self.outers.push((prefix, c.name.clone(), c.decl.span));
            }
            return;
        }
        if c.prefixes.outer
            && let Some((inner, root)) = self.find_inner(c, parent)
            && let Some(root_prefix) = &root.prefix
        {
            self.outer_parts
                .insert(prefix.clone(), join(root_prefix, &inner.name));
        }
        let owner_scope = Scope::new(&c.owner);
        if let Some(cond) = c.condition {
            match self.eval(cond, &owner_scope).and_then(|v| v.as_bool()) {
                Some(true) => {
                    self.conditional.insert(prefix.clone());
                }
                Some(false) => {
                    self.disabled.insert(prefix);
                    return;
                }
                None => {
                    self.diags.push(Diagnostic::error(
                        codes::EI002,
                        format!(
                            "cannot evaluate the condition of `{}` (MLS 4.4.5 needs a parameter expression)",
                            c.name
                        ),
                        cond.span,
                    ));
                    return;
                }
            }
        }
        let Some(class) = self.lookup_class_name(&c.clause.type_name, &c.type_scope, false) else {
            return;
        };
        let _ = class;
        let Some((class, type_dims)) = self.type_dims(c) else {
            self.diags.push(Diagnostic::error(
                codes::EI002,
                format!("cannot evaluate the array size of the type of `{}`", c.name),
                c.clause.type_name.span,
            ));
            return;
        };
        let mut dims = Vec::new();
        let mut colon = false;
        for s in c.subscripts() {
            match s {
                ast::Subscript::Expr(e) => match self.eval_dim(e, &owner_scope) {
                    Some(n) => dims.push(n),
                    None => {
                        self.diags.push(Diagnostic::error(
                            codes::EI002,
                            format!("cannot evaluate the array size of `{}` (MLS 10.1)", c.name),
                            e.span,
                        ));
                        return;
                    }
                },
                ast::Subscript::Colon { span } => {
                    colon = true;
                    let _ = span;
                }
            }
        }
        if colon {
            self.ext_error = None;
            match self.member_dims(c, parent) {
                Some(d) => dims = d,
                None => {
                    let why = self
                        .ext_error
                        .take()
                        .map(|e| format!(": {e}"))
                        .unwrap_or_default();
                    self.diags.push(Diagnostic::error(
                        codes::EI002,
                        format!(
                            "cannot deduce the size of `{}` from its binding{why}",
                            c.name
                        ),
                        c.decl.span,
                    ));
                    return;
                }
            }
        } else {
            dims.extend(type_dims);
        }
        let mods = Mod::merge(&c.modifier, &class.mods);
        self.check_clash(&c.name, &mods, c.decl.span);
        if c.protected {
            self.protected.insert(prefix.clone());
        }
        let variability = c.variability().or(inh.variability);
        let causality = c.causality().or(inh.causality).or_else(|| {
            // `connector RealInput = input Real` (MLS 4.5.1 type prefixes).
            self.short_causality(c)
        });
        match self.classify(&class) {
            TypeClass::Prim(ty) => {
                self.check_component_prefixes(parent, c, &class, Some(&ty));
                self.check_binding_variability(
                    c,
                    c.variability(),
                    mods.binding.as_ref().filter(|_| !mods.broken),
                );
                let variability = match variability {
                    Some(ast::Variability::Constant) => flat::Variability::Constant,
                    Some(ast::Variability::Parameter) => flat::Variability::Parameter,
                    Some(ast::Variability::Discrete) => flat::Variability::Discrete,
                    None if ty != flat::Type::Real => flat::Variability::Discrete,
                    None => flat::Variability::Continuous,
                };
                let causality_declared = causality;
                let causality = match causality {
                    Some(ast::Causality::Input) if inh.top_level => flat::Causality::Input,
                    Some(ast::Causality::Output) if inh.top_level => flat::Causality::Output,
                    _ => flat::Causality::None,
                };
                let connector = match c.clause.prefix.connector.or(inh.connector) {
                    Some(ast::ConnectorPrefix::Flow) => Some(flat::ConnectorKind::Flow),
                    Some(ast::ConnectorPrefix::Stream) => Some(flat::ConnectorKind::Stream),
                    None => None,
                };
                let mut attributes = Vec::new();
                for (name, m) in &mods.subs {
                    if !ATTRIBUTES.contains(&name.as_str()) {
                        let mut d = Diagnostic::error(
                            codes::ER002,
                            format!(
                                "modifier of non-existent attribute `{name}` of `{}`",
                                c.name
                            ),
                            m.span.unwrap_or(c.decl.span),
                        );
                        if let Some(best) = crate::did_you_mean(name, ATTRIBUTES.iter().copied()) {
                            d = d.with_hint(format!("did you mean `{best}`?"));
                        }
                        self.diags.push(d);
                        continue;
                    }
                    self.check_clash(name, m, c.decl.span);
                    if let Some(b) = &m.binding {
                        attributes.push((name.clone(), b.clone()));
                    }
                }
                let index = self.vars.len();
                if let Some(causality) = causality_declared {
                    self.causal_vars.insert(index, causality);
                }
                self.vars.push(flat::Variable {
                    name: prefix.clone(),
                    ty,
                    dims: dims.iter().map(|&d| flat::Dim::Fixed(d as u64)).collect(),
                    variability,
                    causality,
                    connector,
                    is_final: mods.is_final || c.prefixes.is_final,
                    evaluate: crate::expr::evaluate_annotation(&c.decl.description),
                    protected: c.protected,
                    binding: None,
                    attributes: Vec::new(),
                    description: description(&c.decl.description.strings),
                    span: c.decl.span,
                });
                self.pending_vars.push(PendingVar {
                    var: index,
                    binding: mods.binding.clone().filter(|_| !mods.broken),
                    attributes,
                });
                self.nodes
                    .insert(prefix, crate::instantiate::Node::Var(index));
            }
            TypeClass::Struct(class) => {
                self.check_component_prefixes(parent, c, &class, None);
                let own_causality = c.causality().or_else(|| self.short_causality(c));
                let def = class.def().expect("structured classes have a definition");
                if def.partial {
                    self.diags.push(Diagnostic::error(
                        codes::EI004,
                        format!(
                            "component `{}` has the partial class `{}` as type (MLS 4.7)",
                            c.name, class.qname
                        ),
                        c.clause.type_name.span,
                    ));
                    return;
                }
                let child_inh = Inherited {
                    variability,
                    causality,
                    connector: c.clause.prefix.connector.or(inh.connector),
                    top_level: false,
                };
                if !dims.is_empty() {
                    self.nodes
                        .insert(prefix.clone(), Node::Array { dims: dims.clone() });
                }
                let op_record = self.op_record(&class);
                if let Some(r) = &op_record
                    && !dims.is_empty()
                {
                    self.op_vars.insert(prefix.clone(), r.clone());
                }
                for idx in index_tuples(&dims) {
                    let path = if idx.is_empty() {
                        prefix.clone()
                    } else {
                        format!("{prefix}{}", index_suffix(&idx))
                    };
                    let cref = ClassRef {
                        mods: mods.indexed(&idx),
                        ..class.clone()
                    };
                    let Some(inst) = self.new_inst(&cref, Some(path.clone()), ScopeKind::Instance)
                    else {
                        return;
                    };
                    if idx.iter().all(|&i| i == 1) {
                        self.check_struct_prefixes(parent, c, &inst, own_causality);
                    }
                    let start = self.vars.len();
                    let connector = matches!(
                        def.kind,
                        ast::ClassKind::Connector | ast::ClassKind::ExpandableConnector
                    );
                    if connector {
                        self.connector_paths.insert(path.clone());
                        self.connector_paths.insert(prefix.clone());
                    }
                    let expandable = def.kind == ast::ClassKind::ExpandableConnector;
                    if expandable {
                        self.expandable.insert(path.clone());
                    }
                    let flow_in_bus = if !expandable {
                        None
                    } else {
                        self.members(&inst).list.iter().find_map(|m| match m {
                            Member::Component(f)
                                if f.clause.prefix.connector
                                    == Some(ast::ConnectorPrefix::Flow) =>
                            {
                                Some(f.decl.span)
                            }
                            _ => None,
                        })
                    };
                    if let Some(at) = flow_in_bus {
                        self.diags.push(Diagnostic::error(
                            codes::EF001,
                            format!(
                                "the expandable connector `{}` declares a `flow` component (MLS 9.1.3)",
                                class.qname
                            ),
                            at,
                        ));
                    }
                    self.instantiate_members(&inst, child_inh);
                    let members = self.members(&inst);
                    let overconstrained = members
                        .get("equalityConstraint")
                        .is_some_and(|m| matches!(m, Member::Class(_)));
                    if overconstrained
                        && let Some(Found::Class(f)) = self.inst_member(&inst, "equalityConstraint")
                    {
                        self.oc_functions.insert(path.clone(), f);
                    }
                    let end = self.vars.len();
                    if connector {
                        self.link_streams(&path, start..end);
                    }
                    // The balance is the class's: a component with a
                    // prefix of its own is checked for that prefix instead
                    // (`flow C c` makes every variable of `c` a flow).
                    if def.kind == ast::ClassKind::Connector
                        && variability.is_none()
                        && causality.is_none()
                        && child_inh.connector.is_none()
                        && !overconstrained
                        && idx.iter().all(|&i| i == 1)
                    {
                        self.check_connector_balance(&path, &inst, start..end, c.decl.span);
                    }
                    // `R r = f(...)` for a record: the binding gives the
                    // fields their values (MLS 4.4.3, 12.6).
                    if matches!(
                        def.kind,
                        ast::ClassKind::Record | ast::ClassKind::OperatorRecord
                    ) && let Some(b) = cref.mods.binding.clone().filter(|_| !cref.mods.broken)
                    {
                        let parameter = matches!(
                            variability,
                            Some(ast::Variability::Parameter | ast::Variability::Constant)
                        );
                        self.record_bindings
                            .push((path.clone(), b, start..end, parameter));
                    }
                    if let Some(r) = &op_record {
                        self.op_vars.insert(path.clone(), r.clone());
                    }
                    self.nodes.insert(
                        path,
                        Node::Struct {
                            vars: start..end,
                            overconstrained,
                        },
                    );
                }
            }
        }
    }

    pub(crate) fn short_causality(&mut self, c: &CompMember<'a>) -> Option<ast::Causality> {
        let mut class = self.lookup_class_name_quiet(&c.clause.type_name, &c.type_scope)?;
        for _ in 0..16 {
            let def = class.def()?;
            let ast::ClassBody::Short(s) = &def.body else {
                return None;
            };
            if s.base_prefix.is_some() {
                return s.base_prefix;
            }
            let scope = class.scope.clone()?;
            class = self.lookup_class_name_quiet(&s.base, &scope)?;
        }
        None
    }

    /// Each stream variable's flow partner in its connector (MLS 15.1).
    fn link_streams(&mut self, path: &str, vars: Range<usize>) {
        let direct = |name: &str| {
            name.strip_prefix(path)
                .and_then(|r| r.strip_prefix('.'))
                .is_some_and(|r| !r.contains('.'))
        };
        let flow = self.vars[vars.clone()]
            .iter()
            .find(|v| v.connector == Some(flat::ConnectorKind::Flow) && direct(&v.name))
            .map(|v| v.name.clone());
        if let Some(flow) = flow {
            for v in &self.vars[vars] {
                if v.connector == Some(flat::ConnectorKind::Stream) && direct(&v.name) {
                    self.stream_flow.insert(v.name.clone(), flow.clone());
                }
            }
        }
    }

    /// An `outer` element without a matching `inner` in the enclosing
    /// instances: an `inner` of its class is added at the top of the model
    /// with a diagnostic, unless the class is partial, another such
    /// `outer` has a different class, or the top model has a component of
    /// that name (MLS 5.4). The added element is known to lookup at once
    /// (`find_inner`) and instantiated by `bind_outers`.
    /// Whether an error was reported.
    fn add_inner(&mut self, c: &CompMember<'a>, parent: &InstRef<'a>) -> bool {
        let Some(top) = self.top.clone() else {
            return false;
        };
        let name = c.name.clone();
        let top_member = self.members(&top).get(&name).is_some();
        let in_top = parent.prefix.as_deref() == Some("");
        if top_member && !in_top {
            return false;
        }
        let Some((class, _)) = self.type_dims(c) else {
            return false;
        };
        if class.def().is_some_and(|d| d.partial) {
            self.diags.push(Diagnostic::error(
                codes::EI005,
                format!(
                    "`outer {name}` has no matching `inner`, and its class `{}` is partial, so none can be added (MLS 5.4)",
                    class.qname
                ),
                c.decl.span,
            ));
            return true;
        }
        let mut inner = c.clone();
        inner.prefixes.outer = false;
        inner.prefixes.inner = true;
        self.diags.push(Diagnostic::warning(
            codes::EI005,
            format!(
                "`outer {name}` has no matching `inner`; `inner {} {name}` is added at the top of the model (MLS 5.4)",
                class.qname
            ),
            c.decl.span,
        ));
        self.inners.insert(name.clone(), (inner.clone(), top));
        self.auto_inners.push((inner, c.decl.span));
        self.added_inners.insert(name, class.qname);
        false
    }

    /// Another `outer` of the name of an added `inner` must have the same
    /// class (MLS 5.4); whether an error was reported.
    fn check_added_inner(
        &mut self,
        c: &CompMember<'a>,
        inner: &CompMember<'a>,
        root: &InstRef<'a>,
    ) -> bool {
        if root.prefix.as_deref() != Some("") {
            return false;
        }
        let Some(added) = self.added_inners.get(&inner.name).cloned() else {
            return false;
        };
        let Some((class, _)) = self.type_dims(c) else {
            return false;
        };
        if class.qname == added {
            return false;
        }
        self.diags.push(Diagnostic::error(
            codes::EI005,
            format!(
                "`outer {}` of class `{}` has no matching `inner`, and the `inner` added for another `outer` of that name has class `{added}` (MLS 5.4)",
                c.name, class.qname
            ),
            c.decl.span,
        ));
        true
    }

    fn bind_outers(&mut self) {
        // The added `inner` elements, which may hold `outer` ones in turn.
        while !self.auto_inners.is_empty() {
            let Some(top) = self.top.clone() else { break };
            let inherited = Inherited {
                top_level: true,
                ..Inherited::default()
            };
            for (m, _) in std::mem::take(&mut self.auto_inners) {
                self.instantiate_component(&top, &m, inherited);
            }
        }
        for (prefix, name, span) in std::mem::take(&mut self.outers) {
            if prefix == name && self.inners.contains_key(&name) {
                // A top-level `outer` that became the added `inner`.
                continue;
            }
            let mut cur = prefix.as_str();
            let mut target = None;
            while let Some(i) = cur.rfind('.') {
                let parent = &cur[..i];
                let parent = match parent.rfind('.') {
                    Some(j) => &parent[..j],
                    None => "",
                };
                let candidate = join(parent, &name);
                if self.inners.contains_key(&candidate) {
                    target = Some(candidate);
                    break;
                }
                cur = &cur[..i];
            }
            match target {
                Some(t) => {
                    self.nodes.insert(prefix, Node::Alias(t));
                }
                None => self.diags.push(Diagnostic::error(
                    codes::EI005,
                    format!("`outer {name}` has no matching `inner` declaration in an enclosing instance (MLS 5.4)"),
                    span,
                )),
            }
        }
    }

    /// Translates the queued bindings, attributes and sections.
    fn translate_pending(&mut self) {
        for (path, b, vars, parameter) in std::mem::take(&mut self.record_bindings) {
            let Ok(e) = self.binding_expr(&b) else {
                continue;
            };
            for i in vars.clone() {
                let suffix = self.vars[i].name[path.len()..]
                    .trim_start_matches('.')
                    .to_owned();
                self.vars[i].binding = parameter.then(|| crate::expr::member_path(&e, &suffix));
            }
            // Pending field bindings (record defaults) are replaced.
            for p in &mut self.pending_vars {
                if vars.contains(&p.var) {
                    p.binding = None;
                }
            }
            if !parameter {
                self.equations.push(flat::Equation {
                    kind: flat::EquationKind::Simple {
                        lhs: flat::Expr::var(path.clone()),
                        rhs: e,
                    },
                    span: b.expr.span,
                });
            }
        }
        for p in std::mem::take(&mut self.pending_vars) {
            if let Some(b) = &p.binding
                && let Ok(e) = self.binding_expr(b)
            {
                self.check_binding_type(p.var, &e, &Scope::new(&b.scope), b.expr.span);
                self.vars[p.var].binding = Some(e);
            }
            for (name, b) in &p.attributes {
                if let Ok(e) = self.binding_expr(b) {
                    self.vars[p.var].attributes.push((name.clone(), e));
                }
            }
        }
        for (scope, section) in std::mem::take(&mut self.pending_sections) {
            self.check_section(&scope, section, false);
            let sc = Scope::new(&scope);
            match section {
                ast::Section::Equation {
                    initial, equations, ..
                } => {
                    let mut out = Vec::new();
                    for e in equations {
                        self.equation(e, &sc, &mut out);
                    }
                    if *initial {
                        self.initial_equations.extend(out);
                    } else {
                        self.equations.extend(out);
                    }
                }
                ast::Section::Algorithm {
                    initial,
                    statements,
                    span,
                } => {
                    let stmts = self.statements(statements, &sc);
                    let alg = flat::Algorithm {
                        statements: stmts,
                        span: *span,
                    };
                    if *initial {
                        self.initial_algorithms.push(alg);
                    } else {
                        self.algorithms.push(alg);
                    }
                }
                _ => {}
            }
        }
    }

    /// A modifier binding as a flat expression, element `index` selected.
    pub(crate) fn binding_expr(&mut self, b: &Binding<'a>) -> Result<flat::Expr, ()> {
        let sc = Scope::new(&b.scope);
        if b.index.is_empty() {
            return self.expr(b.expr, &sc);
        }
        // Prefer the evaluated element for a literal array binding.
        if let ast::ExprKind::Array(_) | ast::ExprKind::Matrix(_) = &b.expr.kind
            && let Some(e) = pick_element(b.expr, &b.index)
        {
            return self.expr(e, &sc);
        }
        let e = self.expr(b.expr, &sc)?;
        Ok(crate::expr::subscript(
            e,
            b.index
                .iter()
                .map(|&i| flat::Subscript::Expr(flat::Expr::Integer(i as i64)))
                .collect(),
        ))
    }
}

fn pick_element<'e>(e: &'e ast::Expr, idx: &[usize]) -> Option<&'e ast::Expr> {
    let Some((&first, rest)) = idx.split_first() else {
        return Some(e);
    };
    match &e.kind {
        ast::ExprKind::Array(items) => pick_element(items.get(first.checked_sub(1)?)?, rest),
        ast::ExprKind::Matrix(rows) => {
            let row = rows.get(first.checked_sub(1)?)?;
            let (&second, rest) = rest.split_first()?;
            pick_element(row.get(second.checked_sub(1)?)?, rest)
        }
        _ => None,
    }
}
