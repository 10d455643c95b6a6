//! A modest name resolver over the AST, for hover, definition, completion
//! and signature help (MLS 5.3, simplified): the enclosing classes (their
//! components, nested classes, imports and, a few levels deep, the classes
//! they extend), the file's top-level classes, the `within` package, other
//! open files, then the library top-level names through
//! [`AnalysisHost::try_locate_class`]. Library files are loaded lazily, the
//! first time a name leads into them.
//!
//! FIXME: the flattener's semantic lookup (modifiers, redeclarations,
//! replaceable classes, full inheritance) replaces this once `causa-flatten`
//! exposes it to the IDE.

use crate::{AnalysisHost, FileAnalysis};
use causa_base::{FileId, Span};
use causa_ir::ast;
use std::sync::Arc;
use tree_sitter::Node;

/// How deep `extends` chains and member lookups go before giving up.
const MAX_DEPTH: usize = 8;

/// A class in some file: the path of class names from the file's top level.
#[derive(Clone)]
pub struct ClassRef {
    pub file: FileId,
    pub analysis: Arc<FileAnalysis>,
    pub path: Vec<String>,
}

impl std::fmt::Debug for ClassRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ClassRef({:?}, {})", self.file, self.path.join("."))
    }
}

impl ClassRef {
    pub fn class(&self) -> Option<&ast::ClassDef> {
        class_at(&self.analysis.ast, &self.path)
    }

    fn child(&self, name: &str) -> ClassRef {
        let mut path = self.path.clone();
        path.push(name.to_owned());
        ClassRef {
            file: self.file,
            analysis: Arc::clone(&self.analysis),
            path,
        }
    }
}

/// What a name denotes.
#[derive(Clone, Debug)]
pub enum Definition {
    Class(ClassRef),
    /// A component declared in `owner`.
    Component {
        owner: ClassRef,
        name: String,
    },
    EnumLiteral {
        owner: ClassRef,
        name: String,
    },
}

impl Definition {
    pub fn file(&self) -> FileId {
        match self {
            Definition::Class(c) => c.file,
            Definition::Component { owner, .. } | Definition::EnumLiteral { owner, .. } => {
                owner.file
            }
        }
    }

    /// The whole declaration and its name.
    pub fn spans(&self) -> Option<(Span, Span)> {
        match self {
            Definition::Class(c) => c.class().map(|class| (class.span, class.name.span)),
            Definition::Component { owner, name } => {
                let (element, decl) = find_component(owner.class()?, name)?;
                let _ = element;
                Some((decl.span, decl.name.span))
            }
            Definition::EnumLiteral { owner, name } => {
                let ast::ClassBody::Enumeration(e) = &owner.class()?.body else {
                    return None;
                };
                let literal = e.literals.iter().flatten().find(|l| l.name.name == *name)?;
                Some((literal.span, literal.name.span))
            }
        }
    }
}

/// The class at `path` in a file.
pub fn class_at<'a>(def: &'a ast::StoredDefinition, path: &[String]) -> Option<&'a ast::ClassDef> {
    let (first, rest) = path.split_first()?;
    let mut class = &def
        .classes
        .iter()
        .find(|c| c.class.name.name == *first)?
        .class;
    for name in rest {
        class = nested_classes(class).find(|c| c.name.name == *name)?;
    }
    Some(class)
}

pub fn elements(class: &ast::ClassDef) -> impl Iterator<Item = &ast::Element> {
    let composition = match &class.body {
        ast::ClassBody::Long(long) => Some(&long.composition),
        _ => None,
    };
    composition
        .into_iter()
        .flat_map(super::symbols::all_elements)
}

pub fn nested_classes(class: &ast::ClassDef) -> impl Iterator<Item = &ast::ClassDef> {
    elements(class).filter_map(|e| match e {
        ast::Element::Class(c) => Some(&*c.class),
        _ => None,
    })
}

pub fn find_component<'a>(
    class: &'a ast::ClassDef,
    name: &str,
) -> Option<(&'a ast::ComponentElement, &'a ast::ComponentDecl)> {
    elements(class).find_map(|e| match e {
        ast::Element::Component(c) => c
            .clause
            .components
            .iter()
            .find(|d| d.name.name == name)
            .map(|d| (c, d)),
        _ => None,
    })
}

/// The names of the classes enclosing `offset`, outermost first.
pub fn enclosing_path(def: &ast::StoredDefinition, offset: usize) -> Vec<String> {
    let mut path = Vec::new();
    let Some(mut class) = def
        .classes
        .iter()
        .map(|c| &c.class)
        .find(|c| c.span.contains(offset))
    else {
        return path;
    };
    loop {
        path.push(class.name.name.clone());
        match nested_classes(class).find(|c| c.span.contains(offset)) {
            Some(inner) => class = inner,
            None => return path,
        }
    }
}

/// The dotted name under the cursor.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NameAtCursor {
    /// The parts up to and including the one under the cursor.
    pub parts: Vec<String>,
    pub global: bool,
    /// The part under the cursor.
    pub span: Span,
}

fn is_ident(node: &Node<'_>) -> bool {
    matches!(node.kind(), "identifier" | "quoted_identifier")
}

/// The identifier at `offset` (or just before it) and the dotted name it
/// ends, from the syntax tree.
pub fn name_at(analysis: &FileAnalysis, text: &str, offset: usize) -> Option<NameAtCursor> {
    let root = analysis.parse().root();
    let mut node = root.descendant_for_byte_range(offset, offset)?;
    if !is_ident(&node) && offset > 0 {
        node = root.descendant_for_byte_range(offset - 1, offset - 1)?;
    }
    if !is_ident(&node) {
        return None;
    }
    let mut parts = Vec::new();
    let mut global = false;
    match node.parent() {
        Some(parent) if matches!(parent.kind(), "name" | "component_reference") => {
            let mut cursor = parent.walk();
            for (i, child) in parent.children(&mut cursor).enumerate() {
                if i == 0 && child.kind() == "." {
                    global = true;
                }
                if is_ident(&child) && child.start_byte() <= node.start_byte() {
                    parts.push(text[child.byte_range()].to_owned());
                }
            }
            if parent.kind() == "name"
                && let Some(spec) = parent.parent()
                && spec.kind() == "type_specifier"
                && spec.child(0).is_some_and(|c| c.kind() == ".")
            {
                global = true;
            }
        }
        _ => parts.push(text[node.byte_range()].to_owned()),
    }
    Some(NameAtCursor {
        parts,
        global,
        span: Span::new(analysis.file, node.byte_range()),
    })
}

/// Name lookup with the session at hand (library files load on demand).
pub struct Resolver<'h> {
    host: &'h mut AnalysisHost,
    depth: usize,
}

impl<'h> Resolver<'h> {
    pub fn new(host: &'h mut AnalysisHost) -> Resolver<'h> {
        Resolver { host, depth: 0 }
    }

    pub fn host(&mut self) -> &mut AnalysisHost {
        self.host
    }

    /// The class `qualified` (`A.B.C`) from the library roots, or from the
    /// top-level classes of other files in the session.
    pub fn load_qualified(&mut self, qualified: &str) -> Option<ClassRef> {
        let parts: Vec<String> = qualified.split('.').map(str::to_owned).collect();
        if let Some(source) = self.host.try_locate_class(qualified)
            && let Ok(file) = self.host.load_library_file(&source.file)
        {
            let analysis = self.host.analysis().file(file);
            let mut path = vec![source.file.place.simple_name().to_owned()];
            path.extend(source.nested.iter().cloned());
            let class = ClassRef {
                file,
                analysis,
                path,
            };
            if class.class().is_some() {
                return Some(class);
            }
        }
        // Files outside the library roots (open editors, loose files).
        let db = self.host.db();
        let files: Vec<FileId> = db
            .files()
            .filter(|&f| db.file(f).place().is_none())
            .collect();
        for file in files {
            let path = self.host.db().path(file);
            if path.extension().is_none_or(|ext| ext != "mo") {
                continue;
            }
            let analysis = self.host.analysis().file(file);
            if class_at(&analysis.ast, &parts).is_some() {
                return Some(ClassRef {
                    file,
                    analysis,
                    path: parts,
                });
            }
        }
        None
    }

    /// The qualified name of a class, from its file's library place or
    /// `within` clause.
    pub fn qualified_name(&self, class: &ClassRef) -> String {
        let prefix = match self.host.db().file(class.file).place() {
            Some(place) => place
                .class_name()
                .rsplit_once('.')
                .map(|(p, _)| p.to_owned()),
            None => class.analysis.ast.within_name().filter(|w| !w.is_empty()),
        };
        let own = class.path.join(".");
        match prefix {
            Some(p) => format!("{p}.{own}"),
            None => own,
        }
    }

    /// Looks `name` up from inside the class at `scope` (MLS 5.3.1): the
    /// class and its enclosing classes, the file's top level, the `within`
    /// packages, then the global scope.
    pub fn lookup(
        &mut self,
        file: FileId,
        analysis: &Arc<FileAnalysis>,
        scope: &[String],
        name: &str,
    ) -> Option<Definition> {
        for depth in (1..=scope.len()).rev() {
            let class = ClassRef {
                file,
                analysis: Arc::clone(analysis),
                path: scope[..depth].to_vec(),
            };
            if let Some(found) = self.member(&class, name, true) {
                return Some(found);
            }
        }
        if analysis
            .ast
            .classes
            .iter()
            .any(|c| c.class.name.name == name)
        {
            return Some(Definition::Class(ClassRef {
                file,
                analysis: Arc::clone(analysis),
                path: vec![name.to_owned()],
            }));
        }
        let within = match self.host.db().file(file).place() {
            Some(place) => place
                .class_name()
                .rsplit_once('.')
                .map(|(p, _)| p.to_owned()),
            None => analysis.ast.within_name().filter(|w| !w.is_empty()),
        };
        if let Some(within) = within {
            let mut package = within.as_str();
            loop {
                if let Some(found) = self.qualified_member(package, name) {
                    return Some(found);
                }
                match package.rsplit_once('.') {
                    Some((outer, _)) => package = outer,
                    None => break,
                }
            }
        }
        self.load_qualified(name).map(Definition::Class)
    }

    fn qualified_member(&mut self, package: &str, name: &str) -> Option<Definition> {
        let class = self.load_qualified(package)?;
        self.member(&class, name, false).or_else(|| {
            self.load_qualified(&format!("{package}.{name}"))
                .map(Definition::Class)
        })
    }

    /// `name` as a member of `class`: its components, nested classes and
    /// enumeration literals, what it inherits, and (for lookup from inside
    /// it) its imports. Nested classes stored in their own library files
    /// are loaded.
    pub fn member(
        &mut self,
        class: &ClassRef,
        name: &str,
        with_imports: bool,
    ) -> Option<Definition> {
        if self.depth > MAX_DEPTH {
            return None;
        }
        self.depth += 1;
        let found = self.member_inner(class, name, with_imports);
        self.depth -= 1;
        found
    }

    fn member_inner(
        &mut self,
        class: &ClassRef,
        name: &str,
        with_imports: bool,
    ) -> Option<Definition> {
        // Borrowed from a local handle, not cloned: classes can be huge.
        let analysis = Arc::clone(&class.analysis);
        let def = class_at(&analysis.ast, &class.path)?;
        if let ast::ClassBody::Enumeration(e) = &def.body
            && e.literals.iter().flatten().any(|l| l.name.name == name)
        {
            return Some(Definition::EnumLiteral {
                owner: class.clone(),
                name: name.to_owned(),
            });
        }
        if find_component(def, name).is_some() {
            return Some(Definition::Component {
                owner: class.clone(),
                name: name.to_owned(),
            });
        }
        if nested_classes(def).any(|c| c.name.name == name) {
            return Some(Definition::Class(class.child(name)));
        }
        if with_imports {
            for element in elements(def) {
                let ast::Element::Import(import) = element else {
                    continue;
                };
                let target = match &import.kind {
                    ast::ImportKind::Qualified(n)
                        if n.parts.last().is_some_and(|p| p.name == name) =>
                    {
                        Some(n.to_dotted())
                    }
                    ast::ImportKind::Renaming { alias, name: n } if alias.name == name => {
                        Some(n.to_dotted())
                    }
                    ast::ImportKind::Multiple { name: n, imports }
                        if imports.iter().any(|i| i.name == name) =>
                    {
                        Some(format!("{}.{name}", n.to_dotted()))
                    }
                    ast::ImportKind::Unqualified(n) => {
                        if let Some(found) = self.qualified_member(&n.to_dotted(), name) {
                            return Some(found);
                        }
                        None
                    }
                    _ => None,
                };
                if let Some(target) = target {
                    let target = target.trim_start_matches('.');
                    return match target.rsplit_once('.') {
                        Some((package, last)) => self.qualified_member(package, last),
                        None => self.load_qualified(target).map(Definition::Class),
                    };
                }
            }
        }
        // Inherited members (MLS 7.1), and members of a short class's base.
        let bases: Vec<ast::Name> = match &def.body {
            ast::ClassBody::Short(short) => vec![short.base.clone()],
            _ => elements(def)
                .filter_map(|e| match e {
                    ast::Element::Extends(x) => Some(x.base.clone()),
                    _ => None,
                })
                .collect(),
        };
        for base in bases {
            if let Some(base) = self.resolve_class_name(class, &base)
                && let Some(found) = self.member(&base, name, false)
            {
                return Some(found);
            }
        }
        // A class of a directory package stored in a file of its own.
        if self.host.db().file(class.file).place().is_some() {
            let qualified = format!("{}.{name}", self.qualified_name(class));
            if let Some(found) = self.load_qualified(&qualified) {
                return Some(Definition::Class(found));
            }
        }
        None
    }

    /// A class name written inside `scope` (a type, a base class).
    pub fn resolve_class_name(&mut self, scope: &ClassRef, name: &ast::Name) -> Option<ClassRef> {
        let parts: Vec<String> = name.parts.iter().map(|p| p.name.clone()).collect();
        match self.resolve_parts(
            scope.file,
            &scope.analysis,
            &scope.path,
            &parts,
            name.global,
        )? {
            Definition::Class(c) => Some(c),
            _ => None,
        }
    }

    /// Resolves `a.b.c` from inside the class at `scope`.
    pub fn resolve_parts(
        &mut self,
        file: FileId,
        analysis: &Arc<FileAnalysis>,
        scope: &[String],
        parts: &[String],
        global: bool,
    ) -> Option<Definition> {
        let (first, rest) = parts.split_first()?;
        if self.depth > MAX_DEPTH {
            return None;
        }
        self.depth += 1;
        let mut current = if global {
            self.load_qualified(first).map(Definition::Class)
        } else {
            self.lookup(file, analysis, scope, first)
        };
        for part in rest {
            current = match current? {
                Definition::Class(class) => self.member(&class, part, false),
                Definition::Component { owner, name } => self
                    .type_of(&owner, &name)
                    .and_then(|ty| self.member(&ty, part, false)),
                Definition::EnumLiteral { .. } => None,
            };
        }
        self.depth -= 1;
        current
    }

    /// The class of a component declared in `owner`.
    pub fn type_of(&mut self, owner: &ClassRef, component: &str) -> Option<ClassRef> {
        let type_name = find_component(owner.class()?, component)?
            .0
            .clause
            .type_name
            .clone();
        self.resolve_class_name(owner, &type_name)
    }

    /// What the name under the cursor denotes. A name in a modifier
    /// (`A a(k = 1)`, `extends B(k = 1)`, `type T = Real(unit = "V")`) or a
    /// named argument (`f(u = 1)`) denotes an element of the modified class
    /// or of the called function (MLS 7.2, 12.4.1), not a name in scope.
    pub fn definition_at(
        &mut self,
        file: FileId,
        offset: usize,
    ) -> Option<(NameAtCursor, Definition)> {
        let analysis = self.host.analysis().file(file);
        let text = self.host.db().text(file).clone();
        let name = name_at(&analysis, &text, offset)?;
        let scope = enclosing_path(&analysis.ast, offset);
        let ctx = Ctx {
            file,
            analysis: &analysis,
            text: &text,
            scope: &scope,
        };
        if let Some(node) = ident_node(&analysis, name.span)
            && let Some(found) = self.element_named_at(&ctx, node)
        {
            return found.map(|d| (name, d));
        }
        let found = self.resolve_parts(file, &analysis, &scope, &name.parts, name.global);
        found.map(|d| (name, d))
    }

    /// For an identifier inside a modifier's or named argument's name:
    /// `Some(what it denotes)`; `None` when the identifier is elsewhere.
    fn element_named_at(&mut self, ctx: &Ctx<'_>, ident: Node<'_>) -> Option<Option<Definition>> {
        let parent = ident.parent()?;
        if parent.kind() == "named_argument" {
            if parent.child_by_field_name("name") != Some(ident) {
                return None;
            }
            let call = parent.parent()?.parent()?;
            if call.kind() != "function_call" {
                return Some(None);
            }
            let function = call.child_by_field_name("function")?;
            let Some(Definition::Class(class)) = self.resolve_node_name(ctx, function) else {
                return Some(None);
            };
            let name = &ctx.text[ident.byte_range()];
            return Some(self.member(&class, name, false));
        }
        let em = parent.parent()?;
        if parent.kind() != "name" || em.kind() != "element_modification" {
            return None;
        }
        // The parts of the modifier's name up to the identifier.
        let mut parts = Vec::new();
        let mut cursor = parent.walk();
        for child in parent.children(&mut cursor) {
            if is_ident(&child) && child.start_byte() <= ident.start_byte() {
                parts.push(ctx.text[child.byte_range()].to_owned());
            }
        }
        let Some(owner) = self.modified_class(ctx, em) else {
            return Some(None);
        };
        Some(self.members_path(owner, &parts))
    }

    /// `a.b.c` as members of `class`, through component types.
    fn members_path(&mut self, class: ClassRef, parts: &[String]) -> Option<Definition> {
        let mut current = Definition::Class(class);
        for part in parts {
            current = match current {
                Definition::Class(class) => self.member(&class, part, false)?,
                Definition::Component { owner, name } => {
                    let ty = self.type_of(&owner, &name)?;
                    self.member(&ty, part, false)?
                }
                Definition::EnumLiteral { .. } => return None,
            };
        }
        Some(current)
    }

    /// The class whose elements the modifier `em` (an
    /// `element_modification`) modifies. `None` inside annotations and
    /// where the class is not found.
    fn modified_class(&mut self, ctx: &Ctx<'_>, em: Node<'_>) -> Option<ClassRef> {
        if self.depth > MAX_DEPTH {
            return None;
        }
        let modification = em.parent()?;
        let holder = modification.parent()?;
        fn type_of_holder(holder: Node<'_>) -> Option<Node<'_>> {
            holder.child_by_field_name("type")
        }
        match (modification.kind(), holder.kind()) {
            ("class_or_inheritance_modification", "extends_clause")
            | ("class_modification", "short_class_specifier" | "constraining_clause") => {
                let ty = type_of_holder(holder)?;
                match self.resolve_node_name(ctx, ty)? {
                    Definition::Class(class) => Some(class),
                    _ => None,
                }
            }
            ("class_modification", "modification") => {
                let outer = holder.parent()?;
                match outer.kind() {
                    "declaration" => {
                        let clause = outer.parent()?.parent()?;
                        let ty = type_of_holder(clause)?;
                        match self.resolve_node_name(ctx, ty)? {
                            Definition::Class(class) => Some(class),
                            _ => None,
                        }
                    }
                    "element_modification" => {
                        let owner = {
                            self.depth += 1;
                            let owner = self.modified_class(ctx, outer);
                            self.depth -= 1;
                            owner?
                        };
                        let name = outer.child_by_field_name("name")?;
                        let parts = ident_parts(ctx.text, name);
                        match self.members_path(owner, &parts)? {
                            Definition::Class(class) => Some(class),
                            Definition::Component { owner, name } => self.type_of(&owner, &name),
                            Definition::EnumLiteral { .. } => None,
                        }
                    }
                    _ => None,
                }
            }
            _ => None,
        }
    }

    /// What a `type_specifier`, `name` or `component_reference` node
    /// denotes, looked up from the cursor's scope.
    fn resolve_node_name(&mut self, ctx: &Ctx<'_>, node: Node<'_>) -> Option<Definition> {
        let name = if node.kind() == "type_specifier" {
            node.child_by_field_name("name")?
        } else {
            node
        };
        let parts = ident_parts(ctx.text, name);
        let global = node.child(0).is_some_and(|c| c.kind() == ".")
            || name.child(0).is_some_and(|c| c.kind() == ".");
        self.resolve_parts(ctx.file, ctx.analysis, ctx.scope, &parts, global)
    }
}

/// Where a name is being resolved.
struct Ctx<'a> {
    file: FileId,
    analysis: &'a Arc<FileAnalysis>,
    text: &'a str,
    scope: &'a [String],
}

/// The identifiers directly under a `name` or `component_reference`.
fn ident_parts(text: &str, name: Node<'_>) -> Vec<String> {
    let mut cursor = name.walk();
    name.children(&mut cursor)
        .filter(is_ident)
        .map(|c| text[c.byte_range()].to_owned())
        .collect()
}

/// The identifier node covering exactly `span`.
fn ident_node(analysis: &FileAnalysis, span: Span) -> Option<Node<'_>> {
    let range = span.range();
    let node = analysis
        .parse()
        .root()
        .descendant_for_byte_range(range.start, range.end)?;
    (is_ident(&node) && node.byte_range() == range).then_some(node)
}

impl Definition {
    /// Identity of what a name denotes: its file and the span of its name
    /// in the declaration. Two names denote the same thing when their keys
    /// are equal.
    pub fn key(&self) -> Option<(FileId, std::ops::Range<usize>)> {
        let (_, focus) = self.spans()?;
        Some((focus.file, focus.range()))
    }
}

/// The declaration the name at `offset` refers to.
pub fn goto_definition(
    host: &mut AnalysisHost,
    file: FileId,
    offset: usize,
) -> Option<super::NavigationTarget> {
    let (name, definition) = Resolver::new(host).definition_at(file, offset)?;
    let (full_span, focus_span) = definition.spans()?;
    Some(super::NavigationTarget {
        file: definition.file(),
        full_span,
        focus_span,
        name: name.parts.last().cloned().unwrap_or_default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ide::fixture;

    /// The text of the definition's name and the file it is in.
    fn goto(text: &str) -> Option<(String, String)> {
        let (mut host, file, offset) = fixture::open(text);
        let target = goto_definition(&mut host, file, offset)?;
        let path = host.db().path(target.file).display().to_string();
        let name_text = host.db().text(target.file)[target.focus_span.range()].to_owned();
        Some((name_text, path))
    }

    #[test]
    fn local_components_and_classes() {
        let (name, path) = goto(
            "model M\n  parameter Real k = 1;\n  Real x;\nequation\n  der(x) = -k$0*x;\nend M;",
        )
        .expect("found");
        assert_eq!(name, "k");
        assert!(path.ends_with("test.mo"));
        let (name, _) =
            goto("package P\n  model A Real y; end A;\n  model B\n    A$0 a;\n  end B;\nend P;")
                .expect("found");
        assert_eq!(name, "A");
    }

    #[test]
    fn members_through_component_types() {
        let text = "package P\n  model A Real y; end A;\n  model B\n    A a;\n  equation\n    a.y$0 = 1;\n  end B;\nend P;";
        let (name, path) = goto(text).expect("found");
        assert_eq!(name, "y");
        assert!(path.ends_with("test.mo"));
    }

    #[test]
    fn library_classes_load_lazily() {
        let (name, path) = goto("model M\n  MiniLib.Sub.A$0 a;\nend M;").expect("found");
        assert_eq!(name, "A");
        assert!(path.ends_with("MiniLib/Sub/A.mo"), "{path}");
        // A nested class in package.mo, and a constant in it.
        let (name, path) =
            goto("model M\n  Real r = MiniLib.Constants.pi$0;\nend M;").expect("found");
        assert_eq!(name, "pi");
        assert!(path.ends_with("MiniLib/package.mo"), "{path}");
    }

    #[test]
    fn imports_and_inherited_members() {
        let (name, path) =
            goto("model M\n  import MiniLib.Sub.B;\n  B b;\nequation\n  b.k$0 = 1;\nend M;")
                .expect("found");
        // `k` is declared in A, which B extends.
        assert_eq!(name, "k");
        assert!(path.ends_with("MiniLib/Sub/A.mo"), "{path}");
        let (name, _) =
            goto("model M\n  import S = MiniLib.Single;\n  S.Inner$0 i;\nend M;").expect("found");
        assert_eq!(name, "Inner");
        let (name, _) =
            goto("model M\n  import MiniLib.Single.*;\n  Inner$0 i;\nend M;").expect("found");
        assert_eq!(name, "Inner");
    }

    #[test]
    fn unknown_names_resolve_to_nothing() {
        assert_eq!(goto("model M\n  Nowhere$0 x;\nend M;"), None);
        assert_eq!(
            goto("model M\n  Real x;\nequation\n  x = y$0;\nend M;"),
            None
        );
    }
}
