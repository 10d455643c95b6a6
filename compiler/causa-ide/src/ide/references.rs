//! Find references, document highlight and rename over the scope resolver.
//!
//! A reference is an identifier that resolves (through [`Resolver`], with
//! modifiers and named arguments resolved in the modified class) to the
//! same declaration as the name under the cursor: the same
//! [`Definition::key`]. Candidates are found by a text search for the name
//! in each searched file, then confirmed one by one through the syntax tree
//! (so words in comments and strings are never references) and the
//! resolver.
//!
//! Rename refuses what it cannot do correctly: names that resolve to
//! nothing or to a built-in, declarations in a library outside the
//! workspace (the MSL among them), a class stored in a file of its own
//! (the file would have to be renamed too), and invalid new names (MLS 2.3:
//! an `IDENT` or `Q-IDENT` that is not a keyword).

use super::resolve::{Definition, Resolver};
use crate::AnalysisHost;
use causa_base::FileId;
use std::ops::Range;

/// One occurrence of a name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Reference {
    pub file: FileId,
    pub range: Range<usize>,
    /// The name in the declaration itself.
    pub is_declaration: bool,
}

/// Libraries that are never renamed into, wherever they are installed.
const READ_ONLY_LIBRARIES: &[&str] = &[
    "Modelica",
    "ModelicaServices",
    "Complex",
    "ModelicaReference",
    "ModelicaTest",
];

/// Every reference to what the name at `offset` denotes, in the file of
/// its declaration, `file` and `others`; the declaration first when it is
/// among them. `None` when the name resolves to nothing.
pub fn find_references(
    host: &mut AnalysisHost,
    file: FileId,
    offset: usize,
    others: &[FileId],
) -> Option<Vec<Reference>> {
    let (name, definition) = Resolver::new(host).definition_at(file, offset)?;
    let key = definition.key()?;
    let word = name.parts.last()?.clone();
    let mut files = vec![key.0, file];
    for &other in others {
        if !files.contains(&other) {
            files.push(other);
        }
    }
    let mut out = Vec::new();
    for searched in files {
        if out.iter().any(|r: &Reference| r.file == searched) {
            continue;
        }
        references_in(host, searched, &word, &key, &mut out);
    }
    out.sort_by_key(|r| (!r.is_declaration, r.file != key.0, r.file, r.range.start));
    out.dedup();
    Some(out)
}

/// The references in `file` alone (document highlight).
pub fn highlights(host: &mut AnalysisHost, file: FileId, offset: usize) -> Vec<Reference> {
    let Some((name, definition)) = Resolver::new(host).definition_at(file, offset) else {
        return Vec::new();
    };
    let (Some(key), Some(word)) = (definition.key(), name.parts.last()) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    references_in(host, file, &word.clone(), &key, &mut out);
    out
}

fn references_in(
    host: &mut AnalysisHost,
    file: FileId,
    word: &str,
    key: &(FileId, Range<usize>),
    out: &mut Vec<Reference>,
) {
    let text = host.db().text(file).clone();
    let analysis = host.analysis().file(file);
    let root = analysis.parse().root();
    let bytes = text.as_bytes();
    let is_word = |b: u8| b.is_ascii_alphanumeric() || b == b'_';
    let quoted = word.starts_with('\'');
    let mut from = 0;
    while let Some(found) = text[from..].find(word) {
        let start = from + found;
        let end = start + word.len();
        from = end;
        if !quoted
            && (start > 0 && is_word(bytes[start - 1]) || end < bytes.len() && is_word(bytes[end]))
        {
            continue;
        }
        let Some(node) = root.descendant_for_byte_range(start, end) else {
            continue;
        };
        if !matches!(node.kind(), "identifier" | "quoted_identifier")
            || node.byte_range() != (start..end)
        {
            continue;
        }
        let resolved = Resolver::new(host).definition_at(file, start);
        if resolved.and_then(|(_, d)| d.key()).as_ref() == Some(key) {
            out.push(Reference {
                file,
                range: start..end,
                is_declaration: file == key.0 && key.1 == (start..end),
            });
        }
    }
}

/// Why a rename is refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RenameError(pub String);

impl std::fmt::Display for RenameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The identifier that a rename at `offset` would change, or why it
/// cannot. `editable` says whether a file may be edited (workspace files
/// and open buffers outside libraries).
pub fn prepare_rename(
    host: &mut AnalysisHost,
    file: FileId,
    offset: usize,
    editable: &dyn Fn(&AnalysisHost, FileId) -> bool,
) -> Result<(Range<usize>, String), RenameError> {
    let found = Resolver::new(host).definition_at(file, offset);
    let Some((name, definition)) = found else {
        let analysis = host.analysis().file(file);
        let text = host.db().text(file).clone();
        return Err(RenameError(
            match super::resolve::name_at(&analysis, &text, offset) {
                Some(n) => format!(
                    "cannot rename `{}`: it is not declared in the workspace (a built-in or unknown name)",
                    n.parts.join(".")
                ),
                None => "there is no name to rename here".to_owned(),
            },
        ));
    };
    let word = name.parts.last().cloned().unwrap_or_default();
    let target = definition.file();
    let mut resolver = Resolver::new(host);
    if let Definition::Class(class) = &definition {
        let qualified = resolver.qualified_name(class);
        let top = qualified.split('.').next().unwrap_or_default();
        if READ_ONLY_LIBRARIES.contains(&top) {
            return Err(RenameError(format!(
                "cannot rename `{qualified}`: it belongs to the library `{top}`, which is read-only"
            )));
        }
    }
    let host = resolver.host();
    if READ_ONLY_LIBRARIES.iter().any(|lib| {
        host.db()
            .file(target)
            .place()
            .is_some_and(|p| p.class_name().split('.').next() == Some(lib))
    }) || !editable(host, target)
    {
        return Err(RenameError(format!(
            "cannot rename `{word}`: it is declared in a library outside the workspace ({})",
            host.db().path(target).display()
        )));
    }
    if let Definition::Class(class) = &definition
        && class.path.len() == 1
        && host
            .db()
            .file(target)
            .place()
            .is_some_and(|p| p.simple_name() == word)
    {
        return Err(RenameError(format!(
            "cannot rename `{word}`: the class is stored in a file of its own ({}), which would have to be renamed too",
            host.db().path(target).display()
        )));
    }
    Ok((name.span.range(), word))
}

/// Checks that `new_name` is a Modelica identifier that is not a keyword.
pub fn check_new_name(new_name: &str) -> Result<(), RenameError> {
    let valid = if let Some(inner) = new_name
        .strip_prefix('\'')
        .and_then(|s| s.strip_suffix('\''))
    {
        // Q-IDENT: any characters but an unescaped quote or backslash.
        !inner.is_empty() && !inner.contains(['\'', '\\', '\n', '\r'])
    } else {
        let mut chars = new_name.chars();
        chars
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
    };
    if !valid {
        return Err(RenameError(format!(
            "`{new_name}` is not a Modelica identifier (MLS 2.3.1)"
        )));
    }
    if causa_syntax::KEYWORDS.contains(&new_name) {
        return Err(RenameError(format!(
            "`{new_name}` is a Modelica keyword (MLS 2.3.3)"
        )));
    }
    Ok(())
}

/// The edits of a rename: every reference replaced by `new_name`.
pub fn rename(
    host: &mut AnalysisHost,
    file: FileId,
    offset: usize,
    new_name: &str,
    others: &[FileId],
    editable: &dyn Fn(&AnalysisHost, FileId) -> bool,
) -> Result<Vec<Reference>, RenameError> {
    check_new_name(new_name)?;
    prepare_rename(host, file, offset, editable)?;
    let references = find_references(host, file, offset, others).unwrap_or_default();
    if let Some(bad) = references.iter().find(|r| !editable(host, r.file)) {
        return Err(RenameError(format!(
            "cannot rename: a reference is in a file that cannot be edited ({})",
            host.db().path(bad.file).display()
        )));
    }
    Ok(references)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ide::fixture;

    fn marked(text: &str, references: &[Reference], file: FileId) -> String {
        let mut out = text.replacen(fixture::MARKER, "", 1);
        let mut ranges: Vec<_> = references
            .iter()
            .filter(|r| r.file == file)
            .map(|r| r.range.clone())
            .collect();
        ranges.sort_by_key(|r| std::cmp::Reverse(r.start));
        for range in ranges {
            out.insert(range.end, ']');
            out.insert(range.start, '[');
        }
        out
    }

    fn refs(text: &str) -> String {
        let (mut host, file, offset) = fixture::open(text);
        let found = find_references(&mut host, file, offset, &[]).expect("resolves");
        marked(text, &found, file)
    }

    #[test]
    fn components_in_equations_modifiers_and_declarations() {
        assert_eq!(
            refs(
                "model M\n  parameter Real k$0 = 1;\n  Real x(start = k);\nequation\n  der(x) = -k*x; // k\nend M;"
            ),
            "model M\n  parameter Real [k] = 1;\n  Real x(start = [k]);\nequation\n  der(x) = -[k]*x; // k\nend M;"
        );
    }

    #[test]
    fn elements_named_in_modifiers_and_named_arguments() {
        let text = "package P\n  model A\n    parameter Real g$0 = 1;\n  end A;\n  model B\n    A a(g = 2);\n    extends A(g = 3);\n  end B;\n  function f\n    input Real g;\n    output Real y = g;\n  end f;\n  model C\n    Real g = 1;\n    Real z = f(g = g);\n  end C;\nend P;";
        assert_eq!(
            refs(text),
            "package P\n  model A\n    parameter Real [g] = 1;\n  end A;\n  model B\n    A a([g] = 2);\n    extends A([g] = 3);\n  end B;\n  function f\n    input Real g;\n    output Real y = g;\n  end f;\n  model C\n    Real g = 1;\n    Real z = f(g = g);\n  end C;\nend P;"
        );
        // The function's input: the named argument, not the local `g`.
        let text = text
            .replace("g$0 = 1", "g = 1")
            .replace("input Real g;", "input Real g$0;");
        assert!(
            refs(&text).contains("f([g] = g)") && refs(&text).contains("output Real y = [g];"),
            "{}",
            refs(&text)
        );
    }

    #[test]
    fn classes_with_end_names_and_dotted_uses() {
        assert_eq!(
            refs(
                "package P\n  model A$0\n  end A;\n  model B\n    P.A a1;\n    A a2;\n  end B;\nend P;"
            ),
            "package P\n  model [A]\n  end [A];\n  model B\n    P.[A] a1;\n    [A] a2;\n  end B;\nend P;"
        );
    }

    #[test]
    fn highlights_stay_in_the_file() {
        let text = "model M\n  Real x;\nequation\n  x$0 = 1;\nend M;";
        let (mut host, file, offset) = fixture::open(text);
        let found = highlights(&mut host, file, offset);
        assert_eq!(found.len(), 2);
        assert!(found.iter().any(|r| r.is_declaration));
    }

    #[test]
    fn rename_refuses_libraries_builtins_and_bad_names() {
        let editable = |host: &AnalysisHost, f: FileId| host.db().file(f).place().is_none();
        let (mut host, file, offset) = fixture::open("model M\n  MiniLib.Sub.A$0 a;\nend M;");
        let error = prepare_rename(&mut host, file, offset, &editable).expect_err("library");
        assert!(error.0.contains("outside the workspace"), "{error}");
        let (mut host, file, offset) = fixture::open("model M\n  Real$0 a;\nend M;");
        let error = prepare_rename(&mut host, file, offset, &editable).expect_err("builtin");
        assert!(error.0.contains("built-in"), "{error}");
        assert!(check_new_name("equation").is_err());
        assert!(check_new_name("1x").is_err());
        assert!(check_new_name("'a b'").is_ok());
        assert!(check_new_name("x_1").is_ok());

        let (mut host, file, offset) =
            fixture::open("model M\n  Real x$0;\nequation\n  x = 1;\nend M;");
        let (range, word) = prepare_rename(&mut host, file, offset, &editable).expect("ok");
        assert_eq!((range, word.as_str()), (15..16, "x"));
        let edits = rename(&mut host, file, offset, "y", &[], &editable).expect("renamed");
        assert_eq!(edits.len(), 2);
        assert!(rename(&mut host, file, offset, "der", &[], &editable).is_err());
    }
}
