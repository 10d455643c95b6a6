//! Printing diagnostics on stderr: rustc-like text through annotate-snippets,
//! or one JSON object per line.
//!
//! Lines and columns are 1-based; columns count Unicode scalar values from
//! the start of the line, in both formats. `end_line`/`end_column` point just
//! past the span's last character.

use annotate_snippets::{AnnotationKind, Group, Level, Renderer, Snippet};
use causa_base::{Diagnostic, Severity, Span};
use causa_ide::{LoadError, SourceDb};
use clap::ValueEnum;
use serde::Serialize;
use std::io::IsTerminal;
use std::ops::Range;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Text like rustc's, with source excerpts.
    Human,
    /// One JSON object per diagnostic per line.
    Json,
}

pub struct Printer<'a> {
    db: &'a SourceDb,
    format: Format,
    renderer: Renderer,
}

impl<'a> Printer<'a> {
    /// Colours are used when stderr is a terminal and `NO_COLOR` is unset.
    pub fn new(db: &'a SourceDb, format: Format) -> Printer<'a> {
        let color = std::io::stderr().is_terminal()
            && std::env::var_os("NO_COLOR").is_none_or(|value| value.is_empty());
        Printer::with_color(db, format, color)
    }

    fn with_color(db: &'a SourceDb, format: Format, color: bool) -> Printer<'a> {
        let renderer = if color {
            Renderer::styled()
        } else {
            Renderer::plain()
        };
        Printer {
            db,
            format,
            renderer,
        }
    }

    pub fn print(&self, diagnostic: &Diagnostic) {
        match self.format {
            Format::Human => eprintln!("{}\n", self.human(diagnostic)),
            Format::Json => eprintln!("{}", self.json(diagnostic, None)),
        }
    }

    /// A file that could not be read has no span; its path goes in `file`.
    pub fn print_load_error(&self, error: &LoadError) {
        match self.format {
            Format::Human => eprintln!("{}\n", self.human(&error.diagnostic)),
            Format::Json => eprintln!(
                "{}",
                self.json(&error.diagnostic, Some(error.path.display().to_string()))
            ),
        }
    }

    fn human(&self, diagnostic: &Diagnostic) -> String {
        let level = match diagnostic.severity {
            Severity::Error => Level::ERROR,
            Severity::Warning => Level::WARNING,
            Severity::Info => Level::INFO,
        };
        let title = level
            .primary_title(diagnostic.message.as_str())
            .id(diagnostic.code.as_str());
        let mut group = Group::with_title(title);

        // One snippet per file: the primary span's file first, then the
        // files of labels elsewhere, in the order they first appear.
        let mut files = Vec::new();
        for span in diagnostic
            .span
            .iter()
            .chain(diagnostic.labels.iter().map(|l| &l.span))
        {
            if !files.contains(&span.file) {
                files.push(span.file);
            }
        }
        for file in files {
            let mut marks: Vec<(AnnotationKind, Span, Option<&str>)> = Vec::new();
            if let Some(span) = diagnostic.span.filter(|s| s.file == file) {
                marks.push((AnnotationKind::Primary, span, None));
            }
            for label in diagnostic.labels.iter().filter(|l| l.span.file == file) {
                marks.push((AnnotationKind::Context, label.span, Some(&label.message)));
            }
            group = group.element(self.snippet(file, &marks));
        }
        for hint in &diagnostic.hints {
            group = group.element(Level::HELP.message(hint.as_str()));
        }
        self.renderer.render(&[group])
    }

    /// The lines of `file` that hold `marks`, with the marks on them.
    fn snippet<'s>(
        &'s self,
        file: causa_base::FileId,
        marks: &[(AnnotationKind, Span, Option<&'s str>)],
    ) -> Snippet<'s, annotate_snippets::Annotation<'s>> {
        let text: &str = self.db.text(file);
        let index = self.db.line_index(file);
        let ranges: Vec<Range<usize>> = marks
            .iter()
            .map(|(_, span, _)| clamp(text, span.range()))
            .collect();
        let first = ranges.iter().map(|r| r.start).min().unwrap_or(0);
        let last = ranges.iter().map(|r| r.end).max().unwrap_or(0);
        let first_line = index.line_col(first).line as usize;
        let last_line = index.line_col(last).line as usize;
        let start = index.line_range(first_line).map_or(0, |r| r.start);
        let end = index.line_range(last_line).map_or(text.len(), |r| r.end);
        let mut snippet = Snippet::source(&text[start..end])
            .line_start(first_line + 1)
            .path(self.db.path(file).display().to_string());
        for ((kind, _, label), range) in marks.iter().zip(ranges) {
            let local = range.start - start..range.end.min(end) - start;
            let annotation = kind.span(local);
            snippet = snippet.annotation(match label {
                Some(label) => annotation.label(*label),
                None => annotation,
            });
        }
        snippet
    }

    fn json(&self, diagnostic: &Diagnostic, path: Option<String>) -> String {
        let at = diagnostic.span.map(|span| self.location(span));
        let line = JsonDiagnostic {
            code: diagnostic.code.as_str(),
            severity: diagnostic.severity,
            message: &diagnostic.message,
            file: at.as_ref().map(|a| a.file.clone()).or(path),
            line: at.as_ref().map(|a| a.line),
            column: at.as_ref().map(|a| a.column),
            end_line: at.as_ref().map(|a| a.end_line),
            end_column: at.as_ref().map(|a| a.end_column),
            labels: diagnostic
                .labels
                .iter()
                .map(|label| JsonLabel {
                    location: self.location(label.span),
                    message: &label.message,
                })
                .collect(),
            hints: &diagnostic.hints,
        };
        serde_json::to_string(&line).unwrap_or_else(|error| {
            // Serialising strings and numbers cannot fail; if it ever does,
            // say so rather than print half a line.
            format!(r#"{{"code":"internal","message":"cannot serialise diagnostic: {error}"}}"#)
        })
    }

    fn location(&self, span: Span) -> JsonLocation {
        let text: &str = self.db.text(span.file);
        let range = clamp(text, span.range());
        let (line, column) = self.line_column(span.file, text, range.start);
        let (end_line, end_column) = self.line_column(span.file, text, range.end);
        JsonLocation {
            file: self.db.path(span.file).display().to_string(),
            line,
            column,
            end_line,
            end_column,
        }
    }

    /// 1-based line and column (in characters) of a byte offset.
    fn line_column(&self, file: causa_base::FileId, text: &str, offset: usize) -> (u32, u32) {
        let index = self.db.line_index(file);
        let lc = index.line_col(offset);
        let line_start = offset - lc.col as usize;
        let column = text[line_start..offset].chars().count() as u32 + 1;
        (lc.line + 1, column)
    }
}

/// A span's range inside `text`, on character boundaries. Spans come from
/// the same text, so this only guards against a phase's off-by-one turning
/// into a panic while printing.
fn clamp(text: &str, range: Range<usize>) -> Range<usize> {
    let start = text.floor_char_boundary(range.start.min(text.len()));
    let end = text.ceil_char_boundary(range.end.clamp(start, text.len()));
    start..end
}

#[derive(Serialize)]
struct JsonDiagnostic<'a> {
    code: &'a str,
    severity: Severity,
    message: &'a str,
    file: Option<String>,
    line: Option<u32>,
    column: Option<u32>,
    end_line: Option<u32>,
    end_column: Option<u32>,
    labels: Vec<JsonLabel<'a>>,
    hints: &'a [String],
}

#[derive(Serialize)]
struct JsonLocation {
    file: String,
    line: u32,
    column: u32,
    end_line: u32,
    end_column: u32,
}

#[derive(Serialize)]
struct JsonLabel<'a> {
    #[serde(flatten)]
    location: JsonLocation,
    message: &'a str,
}

#[cfg(test)]
mod tests {
    use super::*;
    use causa_base::codes;
    use std::path::Path;
    use std::sync::Arc;

    #[test]
    fn labels_and_hints_are_rendered_in_both_formats() {
        let mut db = SourceDb::new();
        let a = db.set_file_text(
            Path::new("a.mo"),
            Arc::from("model A\n  Real x;\n  Real x;\nend A;\n"),
        );
        let b = db.set_file_text(Path::new("lib/b.mo"), Arc::from("model B end B;\n"));
        let diagnostic = Diagnostic::error(codes::EP001, "duplicate `x`", Span::new(a, 25..26))
            .with_label(Span::new(a, 15..16), "first declared here")
            .with_label(Span::new(b, 6..7), "and related to this")
            .with_hint("rename one of them");
        let printer = Printer::with_color(&db, Format::Human, false);
        let text = printer.human(&diagnostic);
        for expected in [
            "error[EP001]: duplicate `x`",
            " --> a.mo:3:8",
            "2 |   Real x;",
            "first declared here",
            "3 |   Real x;",
            "lib/b.mo:1:7",
            "and related to this",
            "= help: rename one of them",
        ] {
            assert!(text.contains(expected), "missing {expected:?} in:\n{text}");
        }

        let json: serde_json::Value =
            serde_json::from_str(&printer.json(&diagnostic, None)).expect("JSON");
        assert_eq!(json["line"], 3);
        assert_eq!(json["column"], 8);
        assert_eq!(json["labels"][0]["message"], "first declared here");
        assert_eq!(json["labels"][0]["line"], 2);
        assert_eq!(json["labels"][1]["file"], "lib/b.mo");
        assert_eq!(json["labels"][1]["column"], 7);
        assert_eq!(json["hints"][0], "rename one of them");
    }

    #[test]
    fn columns_count_characters_and_spans_are_clamped() {
        let mut db = SourceDb::new();
        let file = db.set_file_text(Path::new("u.mo"), Arc::from("// é\nmodel Ä end Ä;"));
        let printer = Printer::with_color(&db, Format::Json, false);
        // `Ä` after `model ` on line 2 (bytes 12..14 in the file).
        let at = printer.location(Span::new(file, 12..14));
        assert_eq!(
            (at.line, at.column, at.end_line, at.end_column),
            (2, 7, 2, 8)
        );
        // Out of range or inside a character: printing must not panic.
        let past = printer.location(Span::new(file, 13..400));
        assert_eq!((past.line, past.column), (2, 7));
        let human = printer.human(&Diagnostic::error(
            codes::EP001,
            "x",
            Span::new(file, 13..400),
        ));
        assert!(human.contains("u.mo:2:7"), "{human}");
    }
}
