//! Document symbols: the classes of a file, nested as written, with their
//! components and enumeration literals (MLS 4.4, 4.9.5).

use causa_base::Span;
use causa_ir::ast;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SymbolKind {
    Package,
    Model,
    Class,
    Block,
    Connector,
    Record,
    Type,
    Function,
    Operator,
    Enumeration,
    EnumLiteral,
    Component,
    Parameter,
    Constant,
}

/// One entry of the outline.
#[derive(Clone, Debug, PartialEq)]
pub struct DocumentSymbol {
    pub name: String,
    /// The type of a component, the class keyword of a class.
    pub detail: String,
    pub kind: SymbolKind,
    /// The whole declaration.
    pub span: Span,
    /// The name inside it.
    pub name_span: Span,
    pub children: Vec<DocumentSymbol>,
}

pub fn class_symbol_kind(class: &ast::ClassDef) -> SymbolKind {
    if matches!(class.body, ast::ClassBody::Enumeration(_)) {
        return SymbolKind::Enumeration;
    }
    match class.kind {
        ast::ClassKind::Package => SymbolKind::Package,
        ast::ClassKind::Model => SymbolKind::Model,
        ast::ClassKind::Class => SymbolKind::Class,
        ast::ClassKind::Block => SymbolKind::Block,
        ast::ClassKind::Connector | ast::ClassKind::ExpandableConnector => SymbolKind::Connector,
        ast::ClassKind::Record | ast::ClassKind::OperatorRecord => SymbolKind::Record,
        ast::ClassKind::Type => SymbolKind::Type,
        ast::ClassKind::Function | ast::ClassKind::OperatorFunction => SymbolKind::Function,
        ast::ClassKind::Operator => SymbolKind::Operator,
    }
}

/// The outline of one file, in source order.
pub fn document_symbols(def: &ast::StoredDefinition) -> Vec<DocumentSymbol> {
    def.classes.iter().map(|c| class_symbol(&c.class)).collect()
}

fn class_symbol(class: &ast::ClassDef) -> DocumentSymbol {
    let mut children = Vec::new();
    match &class.body {
        ast::ClassBody::Long(long) => {
            for element in all_elements(&long.composition) {
                element_symbols(element, &mut children);
            }
        }
        ast::ClassBody::Enumeration(e) => {
            for literal in e.literals.iter().flatten() {
                children.push(DocumentSymbol {
                    name: literal.name.name.clone(),
                    detail: String::new(),
                    kind: SymbolKind::EnumLiteral,
                    span: literal.span,
                    name_span: literal.name.span,
                    children: Vec::new(),
                });
            }
        }
        ast::ClassBody::Short(_) | ast::ClassBody::Der(_) => {}
    }
    DocumentSymbol {
        name: class.name.name.clone(),
        detail: class.kind.keyword().to_owned(),
        kind: class_symbol_kind(class),
        span: class.span,
        name_span: class.name.span,
        children,
    }
}

fn element_symbols(element: &ast::Element, out: &mut Vec<DocumentSymbol>) {
    match element {
        ast::Element::Class(c) => {
            let mut symbol = class_symbol(&c.class);
            symbol.span = c.span;
            out.push(symbol);
        }
        ast::Element::Component(c) => {
            let kind = match c.clause.prefix.variability {
                Some(ast::Variability::Parameter) => SymbolKind::Parameter,
                Some(ast::Variability::Constant) => SymbolKind::Constant,
                _ => SymbolKind::Component,
            };
            for decl in &c.clause.components {
                out.push(DocumentSymbol {
                    name: decl.name.name.clone(),
                    detail: c.clause.type_name.to_dotted(),
                    kind,
                    span: decl.span,
                    name_span: decl.name.span,
                    children: Vec::new(),
                });
            }
        }
        ast::Element::Import(_) | ast::Element::Extends(_) => {}
    }
}

/// Every element of a composition: before the first section, then in the
/// public and protected sections, in source order.
pub fn all_elements(composition: &ast::Composition) -> impl Iterator<Item = &ast::Element> {
    composition
        .elements
        .iter()
        .chain(
            composition
                .sections
                .iter()
                .flat_map(|section| match section {
                    ast::Section::Public { elements, .. }
                    | ast::Section::Protected { elements, .. } => elements.as_slice(),
                    ast::Section::Equation { .. } | ast::Section::Algorithm { .. } => &[],
                }),
        )
}

/// Symbols whose name contains `query` (case-insensitively), flattened,
/// with the dotted name of their container.
pub fn flatten_matching<'a>(
    symbols: &'a [DocumentSymbol],
    query: &str,
    container: Option<&str>,
    out: &mut Vec<(&'a DocumentSymbol, Option<String>)>,
) {
    let query = query.to_lowercase();
    for symbol in symbols {
        if symbol.name.to_lowercase().contains(&query) {
            out.push((symbol, container.map(str::to_owned)));
        }
        let inner = match container {
            Some(c) => format!("{c}.{}", symbol.name),
            None => symbol.name.clone(),
        };
        flatten_matching(&symbol.children, &query, Some(&inner), out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ide::fixture;

    fn outline(symbols: &[DocumentSymbol], depth: usize, out: &mut String) {
        for s in symbols {
            out.push_str(&format!(
                "{}{} {:?} {}\n",
                "  ".repeat(depth),
                s.name,
                s.kind,
                s.detail
            ));
            outline(&s.children, depth + 1, out);
        }
    }

    #[test]
    fn symbols_are_nested_as_written() {
        let (host, file, _) = fixture::open(
            "package P\n  type E = enumeration(a, b);\n  model M \"doc\"\n    parameter Real k = 1;\n    Real x, y;\n  protected\n    constant Integer n = 2;\n  equation\n    der(x) = -k*x;\n  end M;\nend P;\n",
        );
        let analysis = host.analysis().file(file);
        let mut out = String::new();
        outline(&document_symbols(&analysis.ast), 0, &mut out);
        assert_eq!(
            out,
            "P Package package\n  E Enumeration type\n    a EnumLiteral \n    b EnumLiteral \n  M Model model\n    k Parameter Real\n    x Component Real\n    y Component Real\n    n Constant Integer\n"
        );
        let m = &document_symbols(&analysis.ast)[0].children[1];
        let text = host.db().text(file);
        assert_eq!(&text[m.name_span.range()], "M");
        assert!(text[m.span.range()].starts_with("model M"));
        assert!(
            text[m.span.range()].ends_with("end M"),
            "{:?}",
            &text[m.span.range()]
        );
    }

    #[test]
    fn broken_files_still_have_an_outline() {
        let (host, file, _) = fixture::open("model M\n  Real x\n  Real y;\nend M;\n");
        let analysis = host.analysis().file(file);
        let symbols = document_symbols(&analysis.ast);
        assert_eq!(symbols.len(), 1);
        assert_eq!(symbols[0].name, "M");
    }
}
