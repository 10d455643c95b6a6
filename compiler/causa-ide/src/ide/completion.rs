//! Completion: after `a.b.` the members of what `a.b` denotes (components,
//! nested classes, enumeration literals, and the classes stored in a library
//! package's directory); elsewhere the names in scope (components and
//! classes of the enclosing classes, imports, the file's classes, library
//! top-level packages), built-in types and functions with documentation,
//! keywords and snippets.

use super::builtins;
use super::resolve::{self, ClassRef, Definition, Resolver};
use crate::{AnalysisHost, EntryKind};
use causa_base::FileId;
use causa_ir::ast;
use std::collections::HashSet;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompletionKind {
    Keyword,
    Snippet,
    Function,
    Class,
    Package,
    Type,
    Component,
    EnumLiteral,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CompletionItem {
    pub label: String,
    pub kind: CompletionKind,
    pub detail: Option<String>,
    /// Markdown.
    pub documentation: Option<String>,
    /// Text to insert instead of the label; a snippet when `is_snippet`
    /// (`$1`, `${1:name}`, `$0` placeholders).
    pub insert_text: Option<String>,
    pub is_snippet: bool,
}

impl CompletionItem {
    fn new(label: impl Into<String>, kind: CompletionKind) -> CompletionItem {
        CompletionItem {
            label: label.into(),
            kind,
            detail: None,
            documentation: None,
            insert_text: None,
            is_snippet: false,
        }
    }

    fn detail(mut self, detail: impl Into<String>) -> CompletionItem {
        self.detail = Some(detail.into());
        self
    }
}

pub const SNIPPETS: &[(&str, &str, &str)] = &[
    (
        "model",
        "model ${1:Name} \"${2:description}\"\n  $0\nequation\nend $1;",
        "A model with an equation section",
    ),
    (
        "when",
        "when ${1:condition} then\n  $0\nend when;",
        "A when-equation (MLS 8.3.5)",
    ),
    (
        "for",
        "for ${1:i} in ${2:1:n} loop\n  $0\nend for;",
        "A for-equation or -statement (MLS 8.3.3)",
    ),
    (
        "connect",
        "connect(${1:a}, ${2:b});$0",
        "A connect-equation (MLS 9.1)",
    ),
    (
        "function",
        "function ${1:name}\n  input Real ${2:u};\n  output Real ${3:y};\nalgorithm\n  $3 := $0;\nend $1;",
        "A function with one input and one output",
    ),
    (
        "if",
        "if ${1:condition} then\n  $0\nend if;",
        "An if-equation or -statement",
    ),
];

fn is_ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The dotted qualifier before the word being typed: `Modelica.Blocks` in
/// `Modelica.Blocks.Con|`.
fn qualifier_before(text: &str, offset: usize) -> Option<Vec<String>> {
    let before = &text[..offset];
    let word_start = before.trim_end_matches(is_ident_char).len();
    let head = before[..word_start].strip_suffix('.')?;
    let qualifier_start = head
        .trim_end_matches(|c: char| is_ident_char(c) || c == '.')
        .len();
    let qualifier = &head[qualifier_start..];
    let parts: Vec<String> = qualifier.split('.').map(str::to_owned).collect();
    (!parts.is_empty() && parts.iter().all(|p| !p.is_empty())).then_some(parts)
}

pub fn completions(host: &mut AnalysisHost, file: FileId, offset: usize) -> Vec<CompletionItem> {
    let text = host.db().text(file).clone();
    let offset = floor_boundary(&text, offset);
    let analysis = host.analysis().file(file);
    let scope = resolve::enclosing_path(&analysis.ast, offset);
    let mut resolver = Resolver::new(host);
    let mut out = Vec::new();
    if let Some(parts) = qualifier_before(&text, offset) {
        match resolver.resolve_parts(file, &analysis, &scope, &parts, false) {
            Some(Definition::Class(class)) => class_members(&mut resolver, &class, &mut out),
            Some(Definition::Component { owner, name }) => {
                if let Some(ty) = resolver.type_of(&owner, &name) {
                    class_members(&mut resolver, &ty, &mut out);
                }
            }
            _ => {}
        }
        return dedup(out);
    }
    // Names in scope, innermost first.
    for depth in (1..=scope.len()).rev() {
        let class = ClassRef {
            file,
            analysis: analysis.clone(),
            path: scope[..depth].to_vec(),
        };
        class_members(&mut resolver, &class, &mut out);
        if let Some(def) = class.class() {
            for element in resolve::elements(def) {
                if let ast::Element::Import(import) = element {
                    import_names(import, &mut out);
                }
            }
        }
    }
    for class in &analysis.ast.classes {
        out.push(class_item(&class.class));
    }
    let loader_roots = resolver.host().roots().clone();
    for package in loader_roots.top_level_packages(resolver.host().loader()) {
        out.push(CompletionItem::new(package.name, CompletionKind::Package).detail("library"));
    }
    for (name, doc) in builtins::TYPES {
        let mut item = CompletionItem::new(*name, CompletionKind::Type).detail("predefined type");
        item.documentation = Some((*doc).to_owned());
        out.push(item);
    }
    for (name, signature, doc) in builtins::FUNCTIONS {
        let mut item = CompletionItem::new(*name, CompletionKind::Function).detail(*signature);
        item.documentation = Some((*doc).to_owned());
        out.push(item);
    }
    for keyword in builtins::KEYWORDS {
        out.push(CompletionItem::new(*keyword, CompletionKind::Keyword));
    }
    for (label, body, doc) in SNIPPETS {
        let mut item = CompletionItem::new(*label, CompletionKind::Snippet).detail(*doc);
        item.insert_text = Some((*body).to_owned());
        item.is_snippet = true;
        out.push(item);
    }
    dedup(out)
}

fn floor_boundary(text: &str, offset: usize) -> usize {
    let mut i = offset.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// Keeps the first item of each label and kind (inner scopes come first).
fn dedup(items: Vec<CompletionItem>) -> Vec<CompletionItem> {
    let mut seen = HashSet::new();
    items
        .into_iter()
        .filter(|item| seen.insert((item.label.clone(), item.kind == CompletionKind::Snippet)))
        .collect()
}

fn class_item(class: &ast::ClassDef) -> CompletionItem {
    let kind = match class.kind {
        ast::ClassKind::Package => CompletionKind::Package,
        ast::ClassKind::Function | ast::ClassKind::OperatorFunction => CompletionKind::Function,
        ast::ClassKind::Type => CompletionKind::Type,
        _ => CompletionKind::Class,
    };
    let mut item = CompletionItem::new(class.name.name.clone(), kind).detail(class.kind.keyword());
    let description = match &class.body {
        ast::ClassBody::Long(long) => long
            .description
            .iter()
            .map(ast::StringLit::value)
            .collect::<String>(),
        ast::ClassBody::Short(s) => s
            .description
            .strings
            .iter()
            .map(ast::StringLit::value)
            .collect(),
        ast::ClassBody::Enumeration(e) => e
            .description
            .strings
            .iter()
            .map(ast::StringLit::value)
            .collect(),
        ast::ClassBody::Der(d) => d
            .description
            .strings
            .iter()
            .map(ast::StringLit::value)
            .collect(),
    };
    if !description.is_empty() {
        item.documentation = Some(description);
    }
    item
}

fn import_names(import: &ast::Import, out: &mut Vec<CompletionItem>) {
    let names: Vec<String> = match &import.kind {
        ast::ImportKind::Qualified(n) => {
            n.parts.last().map(|p| p.name.clone()).into_iter().collect()
        }
        ast::ImportKind::Renaming { alias, .. } => vec![alias.name.clone()],
        ast::ImportKind::Multiple { imports, .. } => {
            imports.iter().map(|i| i.name.clone()).collect()
        }
        ast::ImportKind::Unqualified(_) => Vec::new(),
    };
    for name in names {
        out.push(CompletionItem::new(name, CompletionKind::Class).detail("import"));
    }
}

/// Components, nested classes and literals of `class` (and of what it
/// extends), plus the classes stored in its library directory.
fn class_members(resolver: &mut Resolver<'_>, class: &ClassRef, out: &mut Vec<CompletionItem>) {
    class_members_depth(resolver, class, out, 0);
}

fn class_members_depth(
    resolver: &mut Resolver<'_>,
    class: &ClassRef,
    out: &mut Vec<CompletionItem>,
    depth: usize,
) {
    let analysis = std::sync::Arc::clone(&class.analysis);
    let Some(def) = resolve::class_at(&analysis.ast, &class.path) else {
        return;
    };
    if let ast::ClassBody::Enumeration(e) = &def.body {
        for literal in e.literals.iter().flatten() {
            out.push(CompletionItem::new(
                literal.name.name.clone(),
                CompletionKind::EnumLiteral,
            ));
        }
    }
    let mut bases = Vec::new();
    for element in resolve::elements(def) {
        match element {
            ast::Element::Component(c) => {
                for decl in &c.clause.components {
                    let mut item =
                        CompletionItem::new(decl.name.name.clone(), CompletionKind::Component)
                            .detail(c.clause.type_name.to_dotted());
                    let description: String = decl
                        .description
                        .strings
                        .iter()
                        .map(ast::StringLit::value)
                        .collect();
                    if !description.is_empty() {
                        item.documentation = Some(description);
                    }
                    out.push(item);
                }
            }
            ast::Element::Class(c) => out.push(class_item(&c.class)),
            ast::Element::Extends(x) => bases.push(x.base.clone()),
            ast::Element::Import(_) => {}
        }
    }
    if let ast::ClassBody::Short(short) = &def.body {
        bases.push(short.base.clone());
    }
    if depth < 4 {
        for base in bases {
            if let Some(base) = resolver.resolve_class_name(class, &base) {
                class_members_depth(resolver, &base, out, depth + 1);
            }
        }
    }
    // Classes stored as files of a package directory (MLS 13.4.1).
    if resolver.host().db().file(class.file).place().is_some()
        && resolver
            .host()
            .db()
            .path(class.file)
            .ends_with("package.mo")
        && class.path.len() == 1
        && let Some(dir) = resolver
            .host()
            .db()
            .path(class.file)
            .parent()
            .map(ToOwned::to_owned)
        && let Ok(entries) = resolver.host().loader().list_dir(&dir)
    {
        let mut names: Vec<String> = entries
            .into_iter()
            .filter_map(|entry| match entry.kind {
                EntryKind::File => entry
                    .name
                    .strip_suffix(".mo")
                    .filter(|n| *n != "package")
                    .map(str::to_owned),
                EntryKind::Dir => resolver
                    .host()
                    .loader()
                    .is_file(&dir.join(&entry.name).join("package.mo"))
                    .then_some(entry.name),
            })
            .collect();
        names.sort();
        for name in names {
            out.push(CompletionItem::new(name, CompletionKind::Class).detail("library class"));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ide::fixture;

    fn labels(text: &str) -> Vec<(String, CompletionKind)> {
        let (mut host, file, offset) = fixture::open(text);
        completions(&mut host, file, offset)
            .into_iter()
            .map(|i| (i.label, i.kind))
            .collect()
    }

    fn has(items: &[(String, CompletionKind)], label: &str, kind: CompletionKind) -> bool {
        items.iter().any(|(l, k)| l == label && *k == kind)
    }

    #[test]
    fn scope_builtins_keywords_and_snippets() {
        let items = labels(
            "package P\n  model A end A;\n  model M\n    parameter Real k = 1;\n  equation\n    $0\n  end M;\nend P;",
        );
        assert!(has(&items, "k", CompletionKind::Component));
        assert!(has(&items, "A", CompletionKind::Class));
        assert!(has(&items, "MiniLib", CompletionKind::Package));
        assert!(has(&items, "sin", CompletionKind::Function));
        assert!(has(&items, "Real", CompletionKind::Type));
        assert!(has(&items, "equation", CompletionKind::Keyword));
        assert!(has(&items, "connect", CompletionKind::Snippet));
        assert!(has(&items, "when", CompletionKind::Snippet));
        // Inner scope first.
        let k = items.iter().position(|(l, _)| l == "k").expect("k");
        let sin = items.iter().position(|(l, _)| l == "sin").expect("sin");
        assert!(k < sin);
    }

    #[test]
    fn members_after_a_dot() {
        let items = labels("model M\n  MiniLib.$0\nend M;");
        let names: Vec<&str> = items.iter().map(|(l, _)| l.as_str()).collect();
        // Nested in package.mo, and stored as files and directories.
        for expected in ["Constants", "Sub", "Single", "Extra"] {
            assert!(names.contains(&expected), "{expected} in {names:?}");
        }
        let items = labels("model M\n  Real r = MiniLib.Constants.p$0;\nend M;");
        assert!(has(&items, "pi", CompletionKind::Component), "{items:?}");
        let items = labels(
            "package P\n  model A Real y \"out\"; end A;\n  model B\n    A a;\n  equation\n    a.$0\n  end B;\nend P;",
        );
        assert_eq!(items, [("y".to_owned(), CompletionKind::Component)]);
        // Through extends.
        let items = labels("model M\n  MiniLib.Sub.B b;\nequation\n  b.$0\nend M;");
        assert!(has(&items, "k", CompletionKind::Component), "{items:?}");
    }
}
