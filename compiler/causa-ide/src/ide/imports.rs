//! "Add import" for a class name that does not resolve (the flattener's
//! `ER001` "unknown class `N`"): the classes named `N` in the libraries
//! and workspace packages on the path, each offered as a single-definition
//! import clause `import A.B.N;` (MLS 13.2.1) at the top of the enclosing
//! class, and as the qualified name in place.
//!
//! Finding them reads no AST it does not need: every library file's text
//! (through the loader, or the editor's buffer) is scanned for a class
//! definition of that name (a class keyword, then the name); only the
//! files that have one are parsed and lowered, and their classes walked
//! for the qualified names (the file's library place, then the nesting).

use super::actions::Fix;
use super::resolve;
use crate::AnalysisHost;
use causa_base::FileId;
use causa_ir::ast;
use std::ops::Range;

/// At most this many classes are offered for one name.
pub const MAX_CANDIDATES: usize = 8;

/// The class keywords a definition's name follows (MLS A.2.2
/// `class-prefixes`: `operator record`, `expandable connector`, ... end in
/// one of these).
const CLASS_KEYWORDS: [&str; 10] = [
    "class",
    "model",
    "record",
    "block",
    "connector",
    "type",
    "package",
    "function",
    "operator",
    "optimization",
];

/// The qualified names of the classes named `simple` in the library roots,
/// library classes before examples, then in root and load order, at most
/// [`MAX_CANDIDATES`].
pub fn classes_named(host: &mut AnalysisHost, simple: &str) -> Vec<String> {
    let mut out = Vec::new();
    if !crate::library::is_ident(simple) {
        return out;
    }
    let packages = host.roots().top_level_packages(host.loader());
    // More than are offered are collected, so ranking can prefer library
    // classes found late over examples found early.
    'packages: for package in packages {
        let listing = host.list_library(&package);
        for file in &listing.files {
            if out.len() >= 4 * MAX_CANDIDATES {
                break 'packages;
            }
            let known = host.db().try_file_id(&file.path);
            let defines = match known {
                Some(id) => defines_class(host.db().text(id), simple),
                None => match host.loader().read(&file.path) {
                    Ok(bytes) => defines_class(&String::from_utf8_lossy(&bytes), simple),
                    Err(_) => false,
                },
            };
            if !defines {
                continue;
            }
            let Ok(id) = host.load_library_file(file) else {
                continue;
            };
            let prefix = file
                .place
                .class_name()
                .rsplit_once('.')
                .map(|(p, _)| p.to_owned())
                .unwrap_or_default();
            let analysis = host.analysis().file(id);
            for stored in &analysis.ast.classes {
                collect(&stored.class, &prefix, simple, &mut out);
            }
        }
    }
    rank(&mut out);
    out.truncate(MAX_CANDIDATES);
    out
}

/// Library classes before examples and test packages (an `Examples.Resistor`
/// model is rarely the `Resistor` meant), otherwise in load order.
fn rank(candidates: &mut [String]) {
    candidates.sort_by_key(|q| {
        q.split('.').any(|part| {
            matches!(
                part,
                "Examples" | "Test" | "Tests" | "Utilities" | "Internal"
            )
        })
    });
}

fn collect(class: &ast::ClassDef, prefix: &str, simple: &str, out: &mut Vec<String>) {
    let name = if prefix.is_empty() {
        class.name.name.clone()
    } else {
        format!("{prefix}.{}", class.name.name)
    };
    if class.name.name == simple && !out.contains(&name) {
        out.push(name.clone());
    }
    for inner in resolve::nested_classes(class) {
        collect(inner, &name, simple, out);
    }
}

/// Whether `text` has a class keyword followed by `simple` (a cheap
/// pre-filter: comments and strings may match too, which only costs a
/// parse).
fn defines_class(text: &str, simple: &str) -> bool {
    let bytes = text.as_bytes();
    let word = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let mut from = 0;
    while let Some(found) = text[from..].find(simple) {
        let at = from + found;
        from = at + simple.len();
        let after_ok = bytes.get(from).is_none_or(|&b| !word(b));
        let before_ok = at == 0 || !word(bytes[at - 1]);
        if !after_ok || !before_ok {
            continue;
        }
        // The word before: skip whitespace, then read an identifier.
        let head = text[..at].trim_end();
        if head.len() == at {
            continue;
        }
        let start = head
            .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .map_or(0, |i| i + 1);
        if CLASS_KEYWORDS.contains(&&head[start..]) {
            return true;
        }
    }
    false
}

/// The fixes for the unknown class name `name` used at `range` of `file`:
/// per candidate, the import clause (preferred when there is one
/// candidate) and the qualified name in place.
pub fn add_import_fixes(
    host: &mut AnalysisHost,
    file: FileId,
    range: Range<usize>,
    name: &str,
) -> Vec<Fix> {
    // `Basic.Resistor` unknown: the first part is what must be imported.
    let first = name.split('.').next().unwrap_or(name);
    let candidates = classes_named(host, first);
    let analysis = host.analysis().file(file);
    let text = host.db().text(file);
    let Some(class) = enclosing_class(&analysis.ast, range.start) else {
        return Vec::new();
    };
    let single = candidates.len() == 1;
    let mut out = Vec::new();
    for qualified in candidates {
        if let Some(edit) = import_edit(text, class, &qualified) {
            out.push(Fix {
                title: format!("Add `import {qualified};`"),
                edits: vec![edit],
                preferred: single,
            });
        }
        let in_place = name.find(first).map(|at| range.start + at);
        if let Some(start) = in_place
            && text.get(start..start + first.len()) == Some(first)
        {
            out.push(Fix {
                title: format!("Change to `{qualified}`"),
                edits: vec![(start..start + first.len(), qualified.clone())],
                preferred: false,
            });
        }
    }
    out
}

/// The innermost long class of `def` whose span holds `offset`.
fn enclosing_class(def: &ast::StoredDefinition, offset: usize) -> Option<&ast::ClassDef> {
    fn inner(class: &ast::ClassDef, offset: usize) -> Option<&ast::ClassDef> {
        let range = class.span.range();
        if !(range.start <= offset && offset <= range.end) {
            return None;
        }
        if !matches!(class.body, ast::ClassBody::Long(_)) {
            return None;
        }
        resolve::nested_classes(class)
            .find_map(|c| inner(c, offset))
            .or(Some(class))
    }
    def.classes.iter().find_map(|c| inner(&c.class, offset))
}

/// Inserts `import qualified;` as the class's first element: after its
/// name and description string, on a line of its own when the header ends
/// its line.
fn import_edit(
    text: &str,
    class: &ast::ClassDef,
    qualified: &str,
) -> Option<(Range<usize>, String)> {
    let ast::ClassBody::Long(long) = &class.body else {
        return None;
    };
    let header_end = long
        .description
        .last()
        .map_or(class.name.span.range().end, |d| d.span.range().end);
    let line_start = text[..class.span.range().start]
        .rfind('\n')
        .map_or(0, |i| i + 1);
    let indent: String = text[line_start..]
        .chars()
        .take_while(|c| *c == ' ' || *c == '\t')
        .collect();
    let line_end = text[header_end..]
        .find('\n')
        .map_or(text.len(), |i| header_end + i);
    let rest = text[header_end..line_end].trim();
    if rest.is_empty() || rest.starts_with("//") {
        Some((
            line_end..line_end,
            format!("\n{indent}  import {qualified};"),
        ))
    } else {
        Some((header_end..header_end, format!(" import {qualified};")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ide::fixture;

    fn apply(text: &str, fix: &Fix) -> String {
        let mut out = text.to_owned();
        for (range, new) in fix.edits.iter().rev() {
            out.replace_range(range.clone(), new);
        }
        out
    }

    #[test]
    fn examples_come_after_library_classes() {
        let mut found = vec![
            "Lib.Examples.R".to_owned(),
            "Lib.Examples.Utilities.R".to_owned(),
            "Lib.Basic.R".to_owned(),
            "Other.R".to_owned(),
        ];
        rank(&mut found);
        assert_eq!(
            found,
            [
                "Lib.Basic.R",
                "Other.R",
                "Lib.Examples.R",
                "Lib.Examples.Utilities.R"
            ]
        );
    }

    #[test]
    fn class_definitions_are_found_by_keyword_and_name() {
        assert!(defines_class("model A end A;", "A"));
        assert!(defines_class("partial  block\n  Ab \"x\"", "Ab"));
        assert!(defines_class("operator record Complex", "Complex"));
        assert!(!defines_class("Real A;", "A"));
        assert!(!defines_class("model AB end AB;", "A"));
        assert!(!defines_class("model XA end XA;", "A"));
    }

    #[test]
    fn an_unknown_class_gets_an_import_of_the_library_class() {
        let text = "model M \"doc\"\n  A a;\nend M;\n";
        let (mut host, file, _) = fixture::open(text);
        assert_eq!(classes_named(&mut host, "A"), ["MiniLib.Sub.A"]);
        let at = text.find("A a").expect("use");
        let fixes = add_import_fixes(&mut host, file, at..at + 1, "A");
        assert_eq!(fixes.len(), 2, "{fixes:?}");
        assert_eq!(fixes[0].title, "Add `import MiniLib.Sub.A;`");
        assert!(fixes[0].preferred);
        assert_eq!(
            apply(text, &fixes[0]),
            "model M \"doc\"\n  import MiniLib.Sub.A;\n  A a;\nend M;\n"
        );
        assert_eq!(
            apply(text, &fixes[1]),
            "model M \"doc\"\n  MiniLib.Sub.A a;\nend M;\n"
        );
    }

    #[test]
    fn nested_classes_and_one_line_classes() {
        // `Part` is nested in the single-file package `Solo`.
        let text = "package P\n  model M Part p; end M;\nend P;\n";
        let (mut host, file, _) = fixture::open(text);
        let at = text.find("Part p").expect("use");
        let fixes = add_import_fixes(&mut host, file, at..at + 4, "Part");
        assert_eq!(fixes[0].title, "Add `import Solo.Part;`");
        // Inside the innermost class, after its name (the line goes on).
        assert_eq!(
            apply(text, &fixes[0]),
            "package P\n  model M import Solo.Part; Part p; end M;\nend P;\n"
        );
        assert!(classes_named(&mut host, "NoSuchClassAnywhere").is_empty());
        assert!(classes_named(&mut host, "not a name").is_empty());
    }
}
