//! Code actions (quick fixes), inlay hints and code lenses.
//!
//! - Quick fixes read a diagnostic's code and text: "did you mean `x`?"
//!   hints of unknown names (the flattener's `ER001`/`ER002`) replace the
//!   misspelled identifier; a mismatched `end` name (`EP003`) is replaced
//!   by the class name; classes left without `end Name;` get one.
//! - Inlay hints: the input names before positional arguments of calls to
//!   functions and record constructors (MLS 12.4.1), and the unit of a
//!   declaration whose type carries one (`SI.Voltage v` shows `[V]`).
//! - Code lenses: "Simulate" and "Generate code…" on classes with an
//!   `experiment` annotation (MLS 18.4); the client runs them.

use super::resolve::{self, Definition, Resolver};
use crate::AnalysisHost;
use causa_base::FileId;
use causa_ir::ast;
use causa_syntax::Parse;
use std::ops::Range;
use tree_sitter::Node;

/// One quick fix: a title and the edits to this file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fix {
    pub title: String,
    pub edits: Vec<(Range<usize>, String)>,
    /// The fix the editor may apply without asking (`isPreferred`).
    pub preferred: bool,
}

/// The fix for a diagnostic with `code` and `message` at `range`, if one
/// is known.
pub fn fix_for_diagnostic(
    text: &str,
    range: Range<usize>,
    code: &str,
    message: &str,
) -> Option<Fix> {
    if range.end > text.len() || !text.is_char_boundary(range.start) || range.start > range.end {
        return None;
    }
    if code == "EP003" {
        // "`end N` closes class `M`": the end name becomes `M`.
        let class = backticked(message).nth(1)?;
        return Some(Fix {
            title: format!("Change the end name to `{class}`"),
            edits: vec![(range, class.to_owned())],
            preferred: true,
        });
    }
    let suggestion = message
        .split("did you mean `")
        .nth(1)
        .and_then(|rest| rest.split('`').next())?;
    // The misspelled identifier inside the range: the one closest to the
    // suggestion.
    let slice = &text[range.clone()];
    let target = identifiers(slice)
        .filter(|(_, word)| *word != suggestion)
        .min_by_key(|(_, word)| edit_distance(word, suggestion))?;
    let at = range.start + target.0.start..range.start + target.0.end;
    Some(Fix {
        title: format!("Change `{}` to `{suggestion}`", target.1),
        edits: vec![(at, suggestion.to_owned())],
        preferred: true,
    })
}

fn backticked(message: &str) -> impl Iterator<Item = &str> {
    message.split('`').skip(1).step_by(2)
}

fn identifiers(text: &str) -> impl Iterator<Item = (Range<usize>, &str)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in text
        .char_indices()
        .chain(std::iter::once((text.len(), ' ')))
    {
        let word = c.is_ascii_alphanumeric() || c == '_';
        match (start, word) {
            (None, true) => start = Some(i),
            (Some(s), false) => {
                if !text[s..].starts_with(|c: char| c.is_ascii_digit()) {
                    out.push((s..i, &text[s..i]));
                }
                start = None;
            }
            _ => {}
        }
    }
    out.into_iter()
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

const CLASS_KEYWORDS: &[&str] = &[
    "model",
    "block",
    "class",
    "connector",
    "record",
    "package",
    "function",
    "type",
    "operator",
];

/// Fixes for classes that have no `end Name;`: from the tokens, since a
/// missing `end` leaves the tree in error. A class left open inside one
/// that is closed gets its `end` before the outer `end`; classes open at
/// the end of the file get theirs appended, innermost first.
pub fn missing_end_fixes(parse: &Parse, text: &str) -> Vec<Fix> {
    let root = parse.root();
    if !root.has_error() {
        return Vec::new();
    }
    let leaves = leaves(root);
    let word = |i: usize| leaves.get(i).map(|n: &Node<'_>| &text[n.byte_range()]);
    let mut open: Vec<String> = Vec::new();
    let mut fixes = Vec::new();
    let mut i = 0;
    while i < leaves.len() {
        let kind = leaves[i].kind();
        if kind == "end" {
            if let Some(name) = word(i + 1).filter(|_| is_name(&leaves[i + 1]))
                && let Some(at) = open.iter().rposition(|o| o == name)
            {
                let unclosed: Vec<String> = open.drain(at..).skip(1).rev().collect();
                if !unclosed.is_empty() {
                    let line_start = text[..leaves[i].start_byte()]
                        .rfind('\n')
                        .map_or(0, |n| n + 1);
                    let indent = &text[line_start..leaves[i].start_byte()];
                    let insert: String = unclosed
                        .iter()
                        .map(|n| format!("{indent}  end {n};\n"))
                        .collect();
                    fixes.push(end_fix(&unclosed, line_start, insert));
                }
            }
            i += 2;
            continue;
        }
        let is_class_keyword = CLASS_KEYWORDS.contains(&kind)
            && !(kind == "operator" && matches!(word(i + 1), Some("record" | "function")))
            && !(i > 0 && matches!(leaves[i - 1].kind(), "(" | ","));
        if is_class_keyword {
            let mut j = i + 1;
            if word(j) == Some("extends") {
                j += 1;
            }
            if let Some(name) = word(j).filter(|_| is_name(&leaves[j]))
                && word(j + 1) != Some("=")
            {
                open.push(name.to_owned());
            }
            i = j + 1;
            continue;
        }
        i += 1;
    }
    if !open.is_empty() {
        let unclosed: Vec<String> = open.into_iter().rev().collect();
        let mut insert = String::new();
        if !text.is_empty() && !text.ends_with('\n') {
            insert.push('\n');
        }
        for name in &unclosed {
            insert.push_str(&format!("end {name};\n"));
        }
        fixes.push(end_fix(&unclosed, text.len(), insert));
    }
    fixes
}

fn end_fix(names: &[String], at: usize, insert: String) -> Fix {
    let list: Vec<String> = names.iter().map(|n| format!("`end {n};`")).collect();
    Fix {
        title: format!("Add missing {}", list.join(" and ")),
        edits: vec![(at..at, insert)],
        preferred: false,
    }
}

fn is_name(node: &Node<'_>) -> bool {
    matches!(node.kind(), "identifier" | "quoted_identifier")
}

/// The tokens of the tree in order (missing tokens left out).
fn leaves(root: Node<'_>) -> Vec<Node<'_>> {
    let mut out = Vec::new();
    let mut cursor = root.walk();
    'walk: loop {
        let node = cursor.node();
        if node.child_count() == 0 || matches!(node.kind(), "string" | "comment") {
            if !node.is_missing() && !node.is_extra() {
                out.push(node);
            }
        } else if cursor.goto_first_child() {
            continue;
        }
        while !cursor.goto_next_sibling() {
            if !cursor.goto_parent() {
                break 'walk;
            }
        }
    }
    out
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InlayKind {
    /// An input name before a positional argument.
    Parameter,
    /// A unit after a declaration's name.
    Unit,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InlayHint {
    pub offset: usize,
    pub label: String,
    pub kind: InlayKind,
}

/// How many calls and declarations one request resolves at most.
const MAX_HINT_SITES: usize = 2_000;

/// Inlay hints for the nodes that start inside `range`.
pub fn inlay_hints(host: &mut AnalysisHost, file: FileId, range: Range<usize>) -> Vec<InlayHint> {
    let analysis = host.analysis().file(file);
    let text = host.db().text(file).clone();
    let mut sites = Vec::new();
    let mut cursor = analysis.parse().root().walk();
    'walk: loop {
        let node = cursor.node();
        let overlaps = node.start_byte() <= range.end && node.end_byte() >= range.start;
        if overlaps {
            if matches!(node.kind(), "function_call" | "declaration")
                && node.start_byte() >= range.start
            {
                sites.push(node);
                if sites.len() >= MAX_HINT_SITES {
                    break;
                }
            }
            if cursor.goto_first_child() {
                continue;
            }
        }
        while !cursor.goto_next_sibling() {
            if !cursor.goto_parent() {
                break 'walk;
            }
        }
    }
    let mut out = Vec::new();
    for node in sites {
        if node.kind() == "function_call" {
            call_hints(host, file, &text, node, &mut out);
        } else {
            unit_hint(host, file, node, &mut out);
        }
    }
    out.sort_by_key(|h| h.offset);
    out
}

fn call_hints(
    host: &mut AnalysisHost,
    file: FileId,
    text: &str,
    call: Node<'_>,
    out: &mut Vec<InlayHint>,
) {
    let (Some(function), Some(args)) = (
        call.child_by_field_name("function"),
        call.child_by_field_name("arguments"),
    ) else {
        return;
    };
    let mut cursor = args.walk();
    let positional: Vec<Node<'_>> = args
        .children_by_field_name("argument", &mut cursor)
        .take_while(|a| a.kind() != "named_argument")
        .collect();
    if positional.is_empty() {
        return;
    }
    let Some((_, Definition::Class(class))) =
        Resolver::new(host).definition_at(file, function.end_byte())
    else {
        return;
    };
    let Some(def) = class.class() else { return };
    let inputs = input_names(def);
    if inputs.len() < 2 && def.kind != ast::ClassKind::Record {
        return; // `f(x)`: the name adds nothing.
    }
    for (arg, name) in positional.iter().zip(&inputs) {
        let arg_text = &text[arg.byte_range()];
        if arg_text == name || arg_text.ends_with(&format!(".{name}")) {
            continue;
        }
        out.push(InlayHint {
            offset: arg.start_byte(),
            label: format!("{name}:"),
            kind: InlayKind::Parameter,
        });
    }
}

/// The inputs of a function, or the fields of a record, in order.
fn input_names(def: &ast::ClassDef) -> Vec<String> {
    let record = matches!(
        def.kind,
        ast::ClassKind::Record | ast::ClassKind::OperatorRecord
    );
    let function = matches!(
        def.kind,
        ast::ClassKind::Function | ast::ClassKind::OperatorFunction
    );
    let mut out = Vec::new();
    let ast::ClassBody::Long(long) = &def.body else {
        return out;
    };
    // Public elements only (MLS 12.6: the record constructor's inputs).
    let public = std::iter::once(&long.composition.elements).chain(
        long.composition.sections.iter().filter_map(|s| match s {
            ast::Section::Public { elements, .. } => Some(elements),
            _ => None,
        }),
    );
    for element in public.flatten() {
        let ast::Element::Component(c) = element else {
            continue;
        };
        let take = if function {
            c.clause.prefix.causality == Some(ast::Causality::Input)
        } else {
            record && c.clause.prefix.variability != Some(ast::Variability::Constant)
        };
        if take {
            out.extend(c.clause.components.iter().map(|d| d.name.name.clone()));
        }
    }
    out
}

fn unit_hint(host: &mut AnalysisHost, file: FileId, decl: Node<'_>, out: &mut Vec<InlayHint>) {
    let Some(name) = decl.child_by_field_name("name") else {
        return;
    };
    let mut resolver = Resolver::new(host);
    let Some((_, Definition::Component { owner, name: comp })) =
        resolver.definition_at(file, name.start_byte())
    else {
        return;
    };
    let Some(class) = owner.class() else { return };
    let Some((element, own)) = resolve::find_component(class, &comp) else {
        return;
    };
    if own
        .modification
        .as_ref()
        .and_then(|m| m.class_modification.as_ref())
        .is_some_and(|m| modifier_string(m, "unit").is_some())
        || matches!(
            element.clause.type_name.to_dotted().as_str(),
            "Real" | "Integer" | "Boolean" | "String"
        )
    {
        return; // The unit is written here, or there is none.
    }
    let Some(mut ty) = resolver.type_of(&owner, &comp) else {
        return;
    };
    // Short classes down to the base: `type Voltage = Real(unit = "V")`.
    for _ in 0..6 {
        let Some(def) = ty.class() else { return };
        let ast::ClassBody::Short(short) = &def.body else {
            return;
        };
        if let Some(unit) = short
            .modification
            .as_ref()
            .and_then(|m| modifier_string(m, "unit"))
        {
            if !unit.is_empty() && unit != "1" {
                out.push(InlayHint {
                    offset: name.end_byte(),
                    label: format!("[{unit}]"),
                    kind: InlayKind::Unit,
                });
            }
            return;
        }
        let base = short.base.clone();
        match resolver.resolve_class_name(&ty, &base) {
            Some(next) => ty = next,
            None => return,
        }
    }
}

fn modifier_string(modification: &ast::ClassModification, name: &str) -> Option<String> {
    modification.arguments.iter().find_map(|argument| {
        let ast::Argument::Modification(m) = argument else {
            return None;
        };
        if m.name.to_dotted() != name {
            return None;
        }
        match &m.modification.as_ref()?.value.as_ref()?.value {
            ast::ModificationExpr::Expr(ast::Expr {
                kind: ast::ExprKind::String(s),
                ..
            }) => Some(s.value()),
            _ => None,
        }
    })
}

/// A class with an `experiment` annotation: where its lenses go.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Simulatable {
    /// The class's qualified name.
    pub model: String,
    /// The class name in its declaration.
    pub name_range: Range<usize>,
}

/// The classes of a file that carry an `experiment` annotation, with the
/// qualified names the `within` clause gives them.
pub fn simulatable_classes(def: &ast::StoredDefinition) -> Vec<Simulatable> {
    fn walk(class: &ast::ClassDef, prefix: &str, out: &mut Vec<Simulatable>) {
        let qualified = if prefix.is_empty() {
            class.name.name.clone()
        } else {
            format!("{prefix}.{}", class.name.name)
        };
        let ast::ClassBody::Long(long) = &class.body else {
            return;
        };
        let has_experiment = long.composition.annotation.as_ref().is_some_and(|a| {
            a.modification.arguments.iter().any(|argument| {
                matches!(argument, ast::Argument::Modification(m) if m.name.to_dotted() == "experiment")
            })
        });
        if has_experiment && !class.partial {
            out.push(Simulatable {
                model: qualified.clone(),
                name_range: class.name.span.range(),
            });
        }
        for inner in resolve::nested_classes(class) {
            walk(inner, &qualified, out);
        }
    }
    let prefix = def.within_name().unwrap_or_default();
    let mut out = Vec::new();
    for stored in &def.classes {
        walk(&stored.class, &prefix, &mut out);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ide::fixture;

    fn apply(text: &str, fix: &Fix) -> String {
        let mut out = text.to_owned();
        let mut edits = fix.edits.clone();
        edits.sort_by_key(|e| std::cmp::Reverse(e.0.start));
        for (range, new) in edits {
            out.replace_range(range, &new);
        }
        out
    }

    #[test]
    fn did_you_mean_replaces_the_misspelled_part() {
        let text = "model M\n  Real speed;\nequation\n  a.sped = 1;\nend M;";
        let at = text.find("a.sped").expect("at");
        let fix = fix_for_diagnostic(
            text,
            at..at + 6,
            "ER001",
            "`P.A` has no element `sped`\nhint: did you mean `speed`?",
        )
        .expect("fix");
        assert_eq!(fix.title, "Change `sped` to `speed`");
        assert!(apply(text, &fix).contains("a.speed = 1;"));
    }

    #[test]
    fn mismatched_end_names_take_the_class_name() {
        let text = "model Motor\nend Motr;";
        let at = text.find("Motr").expect("at");
        let fix = fix_for_diagnostic(text, at..at + 4, "EP003", "`end Motr` closes class `Motor`")
            .expect("fix");
        assert_eq!(apply(text, &fix), "model Motor\nend Motor;");
    }

    #[test]
    fn missing_ends_at_the_end_of_the_file_and_inside() {
        let text = "package P\n  model A\n    Real x;\n  equation\n    x = 1;\n";
        let parse = causa_syntax::parse(FileId(0), text);
        let fixes = missing_end_fixes(&parse, text);
        assert_eq!(fixes.len(), 1, "{fixes:?}");
        assert_eq!(fixes[0].title, "Add missing `end A;` and `end P;`");
        let fixed = apply(text, &fixes[0]);
        assert!(
            causa_syntax::parse(FileId(0), &fixed)
                .diagnostics
                .is_empty(),
            "{fixed}"
        );

        let text =
            "package P\n  model A\n    Real x;\n  type T = Real;\n  model B\n  end B;\nend P;\n";
        let parse = causa_syntax::parse(FileId(0), text);
        let fixes = missing_end_fixes(&parse, text);
        assert_eq!(fixes.len(), 1, "{fixes:?}");
        let fixed = apply(text, &fixes[0]);
        assert!(fixed.contains("  end B;\n  end A;\nend P;"), "{fixed}");
        assert!(
            causa_syntax::parse(FileId(0), &fixed)
                .diagnostics
                .is_empty(),
            "{fixed}"
        );
        let clean = "model M end M;";
        assert!(missing_end_fixes(&causa_syntax::parse(FileId(0), clean), clean).is_empty());
    }

    #[test]
    fn inlay_hints_name_positional_arguments_and_units() {
        let text = "package P\n  function f\n    input Real a;\n    input Real b;\n    output Real y;\n  algorithm\n    y := a + b;\n  end f;\n  type Voltage = Real(unit = \"V\");\n  model M\n    Real b = 2;\n    Real z = f(1, b);\n    Voltage v = 1;\n    Real w(unit = \"A\");\n  end M;\nend P;$0";
        let (mut host, file, end) = fixture::open(text);
        let hints = inlay_hints(&mut host, file, 0..end);
        let labels: Vec<(&str, InlayKind)> =
            hints.iter().map(|h| (h.label.as_str(), h.kind)).collect();
        assert_eq!(
            labels,
            [("a:", InlayKind::Parameter), ("[V]", InlayKind::Unit)],
            "{hints:?}"
        );
        let clean = text.replace("$0", "");
        assert_eq!(&clean[hints[0].offset..hints[0].offset + 4], "1, b");
    }

    #[test]
    fn lenses_go_on_classes_with_an_experiment() {
        let text = "within Lib;\npackage P\n  model M\n  annotation(experiment(StopTime = 1));\n  end M;\n  model N end N;\nend P;";
        let parse = causa_syntax::parse(FileId(0), text);
        let (ast, _) = causa_lower::lower(&parse, text);
        let found = simulatable_classes(&ast);
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].model, "Lib.P.M");
        assert_eq!(&text[found[0].name_range.clone()], "M");
    }
}
