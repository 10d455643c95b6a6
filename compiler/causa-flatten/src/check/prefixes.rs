//! Type prefixes of components (MLS 4.4.2.2, 4.6, 9.3).

use super::classes::{causality_word, connector_word};
use crate::Ctx;
use crate::lookup::{ClassRef, CompMember, InstRef, Member};
use crate::modify::Clash;
use causa_base::{Diagnostic, Span, codes};
use causa_ir::ast::{self, ClassKind};
use causa_ir::flat;

impl<'a> Ctx<'a> {
    /// The prefixes of the component `c` of `parent`, whose type is
    /// `class` (`prim` when it is a predefined type).
    pub(crate) fn check_component_prefixes(
        &mut self,
        parent: &InstRef<'a>,
        c: &CompMember<'a>,
        class: &ClassRef<'a>,
        prim: Option<&flat::Type>,
    ) {
        let p = &c.clause.prefix;
        let span = c.clause.span;
        if let Some(cp) = p.connector {
            let in_connector = [c.owner.def.kind, parent.def.kind]
                .iter()
                .any(|k| matches!(k, ClassKind::Connector | ClassKind::ExpandableConnector));
            // `flow` outside connectors is allowed (and means nothing);
            // `stream` is not (MLS 15.1).
            if !in_connector && cp == ast::ConnectorPrefix::Stream {
                self.diags.push(Diagnostic::error(
                    codes::EI007,
                    format!(
                        "`{}` is only allowed in a connector, not in the {} `{}` (MLS 15.1)",
                        connector_word(cp),
                        parent.def.kind.keyword(),
                        parent.qname
                    ),
                    span,
                ));
            }
            if let Some(ty) = prim
                && *ty != flat::Type::Real
            {
                self.diags.push(Diagnostic::error(
                    codes::EI007,
                    format!(
                        "a `{}` component must be a subtype of Real, `{}` is not (MLS 4.4.2.2)",
                        connector_word(cp),
                        c.name
                    ),
                    span,
                ));
            }
        }
        if prim.is_some() {
            self.check_primitive_connector(parent, c);
        }
        let Some(def) = class.def() else { return };
        let kind = def.kind;
        let has_type_prefix = p.connector.is_some() || p.variability.is_some();
        let forbidden = match kind {
            ClassKind::Model | ClassKind::Block | ClassKind::Package => {
                has_type_prefix || p.causality.is_some()
            }
            // A functional input argument is `input F f` (MLS 12.4.2).
            ClassKind::Function | ClassKind::OperatorFunction => has_type_prefix,
            _ => false,
        };
        if forbidden {
            self.diags.push(Diagnostic::error(
                codes::EI007,
                format!(
                    "type prefixes are only allowed on components of types, records and connectors, \
                     not on `{}` of the {} `{}` (MLS 4.4.2.2)",
                    c.name,
                    kind.keyword(),
                    class.qname
                ),
                span,
            ));
        }
        if matches!(kind, ClassKind::Connector | ClassKind::ExpandableConnector)
            && let Some(v @ (ast::Variability::Constant | ast::Variability::Parameter)) =
                p.variability
        {
            let word = if v == ast::Variability::Constant {
                "constant"
            } else {
                "parameter"
            };
            self.diags.push(Diagnostic::error(
                codes::EI007,
                format!(
                    "the connector component `{}` cannot be declared `{word}` (MLS 9.3)",
                    c.name
                ),
                span,
            ));
        }
    }

    /// A connector of a predefined type (`connector C = Real`) is one
    /// potential variable; without `input` or `output` it has no flow to
    /// balance it (MLS 9.3.1).
    fn check_primitive_connector(&mut self, parent: &InstRef<'a>, c: &CompMember<'a>) {
        let p = &c.clause.prefix;
        if p.connector.is_some()
            || p.variability.is_some()
            || c.causality().is_some()
            || [parent.def.kind, c.owner.def.kind].contains(&ClassKind::ExpandableConnector)
        {
            return;
        }
        let Some(tc) = self.lookup_class_name_quiet(&c.clause.type_name, &c.type_scope) else {
            return;
        };
        if !tc.def().is_some_and(|d| d.kind == ClassKind::Connector) {
            return;
        }
        if self.short_causality(c).is_some() {
            return;
        }
        self.diags.push(Diagnostic::error(
            codes::EF001,
            format!(
                "`{}` of the connector `{}` is one potential variable without a flow; a connector of a predefined type needs `input` or `output` (MLS 9.3.1)",
                c.name, tc.qname
            ),
            c.clause.type_name.span,
        ));
    }

    /// The prefixes of a structured component against those of its
    /// elements (MLS 4.4.2.2): `flow`/`stream` and `input`/`output` are
    /// not applied to a component one of whose elements has a prefix of
    /// the same category. `causality` is the component's own (written or
    /// from a short class definition). Also: every connector variable of a
    /// public connector of a block has a direction (MLS 4.6).
    pub(crate) fn check_struct_prefixes(
        &mut self,
        parent: &InstRef<'a>,
        c: &CompMember<'a>,
        inst: &InstRef<'a>,
        causality: Option<ast::Causality>,
    ) {
        let connector = c.clause.prefix.connector;
        let block_port = parent.def.kind == ClassKind::Block
            && !c.protected
            && inst.def.kind == ClassKind::Connector
            && causality.is_none();
        if connector.is_none() && causality.is_none() && !block_port {
            return;
        }
        let members = self.members(inst);
        for m in &members.list {
            let Member::Component(e) = m else { continue };
            let e_causality = e
                .clause
                .prefix
                .causality
                .or_else(|| self.short_causality(e));
            if let (Some(outer), Some(inner)) = (connector, e.clause.prefix.connector) {
                self.diags.push(Diagnostic::error(
                    codes::EI007,
                    format!(
                        "`{}` cannot be applied to `{}`: its element `{}` is already `{}` (MLS 4.4.2.2)",
                        connector_word(outer),
                        c.name,
                        e.name,
                        connector_word(inner)
                    ),
                    c.clause.span,
                ));
                return;
            }
            if let (Some(outer), Some(inner)) = (causality, e_causality) {
                self.diags.push(Diagnostic::error(
                    codes::EI007,
                    format!(
                        "`{}` cannot be applied to `{}`: its element `{}` is already `{}` (MLS 4.4.2.2)",
                        causality_word(outer),
                        c.name,
                        e.name,
                        causality_word(inner)
                    ),
                    c.clause.span,
                ));
                return;
            }
            if block_port
                && e_causality.is_none()
                && !matches!(
                    e.clause.prefix.variability,
                    Some(ast::Variability::Constant | ast::Variability::Parameter)
                )
            {
                self.diags.push(Diagnostic::error(
                    codes::EI006,
                    format!(
                        "the connector `{}` of the block `{}` has `{}` without `input` or `output` (MLS 4.6)",
                        c.name, parent.qname, e.name
                    ),
                    c.decl.span,
                ));
                return;
            }
        }
    }
}

impl Ctx<'_> {
    /// A modifier of `name` that overrides a `final` one or gives it two
    /// values in one modification (MLS 7.2.6).
    pub(crate) fn check_clash(&mut self, name: &str, m: &crate::modify::Mod<'_>, at: Span) {
        let Some((span, clash)) = m.clash else { return };
        let message = match clash {
            Clash::Final => format!("`{name}` is final and cannot be modified again (MLS 7.2.6)"),
            Clash::Duplicate => {
                format!("`{name}` is modified twice in one modification (MLS 7.2.6)")
            }
        };
        self.diags
            .push(Diagnostic::error(codes::EI009, message, span.unwrap_or(at)));
    }
}
