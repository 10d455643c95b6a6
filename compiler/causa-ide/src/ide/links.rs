//! Document links for `modelica://` URIs in strings (MLS 13.5): the host
//! part names a class, the path is relative to the directory of the package
//! that stores it.

use crate::AnalysisHost;
use causa_base::FileId;
use std::ops::Range;
use std::path::PathBuf;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DocumentLink {
    /// The URI's text in the file.
    pub range: Range<usize>,
    pub target: PathBuf,
}

const SCHEME: &str = "modelica://";

/// The file a `modelica://Class.Name/path` URI names, if it exists.
pub fn resolve_modelica_uri(host: &AnalysisHost, uri: &str) -> Option<PathBuf> {
    let rest = uri
        .get(SCHEME.len()..)
        .filter(|_| uri.to_ascii_lowercase().starts_with(SCHEME))?;
    let (class, path) = rest.split_once('/').unwrap_or((rest, ""));
    let source = host.try_locate_class(class)?;
    // Nested classes inside a file resolve against that file's directory.
    let dir = source.file.path.parent()?.to_owned();
    let target = path
        .split('/')
        .filter(|part| !part.is_empty())
        .fold(dir, |dir, part| dir.join(percent_decode(part)));
    host.loader()
        .entry_kind(&target)
        .is_some()
        .then_some(target)
}

fn percent_decode(text: &str) -> String {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && let Some(hex) = text.get(i + 1..i + 3)
            && let Ok(byte) = u8::from_str_radix(hex, 16)
        {
            out.push(byte);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

pub fn document_links(host: &AnalysisHost, file: FileId) -> Vec<DocumentLink> {
    let text = host.db().text(file).clone();
    let lower = text.to_ascii_lowercase();
    let mut links = Vec::new();
    for (start, _) in lower.match_indices(SCHEME) {
        let end = text[start..]
            .find(|c: char| {
                c == '"' || c == '\'' || c == '\\' || c.is_whitespace() || c == ')' || c == '>'
            })
            .map_or(text.len(), |n| start + n);
        if let Some(target) = resolve_modelica_uri(host, &text[start..end]) {
            links.push(DocumentLink {
                range: start..end,
                target,
            });
        }
    }
    links
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ide::fixture;

    #[test]
    fn uris_resolve_against_the_package_directory() {
        let (host, file, _) = fixture::open(
            "model M\n  annotation(Documentation(info = \"<a href=\\\"modelica://MiniLib/Resources/README.txt\\\">r</a> modelica://MiniLib/Absent.txt\"));\nend M;",
        );
        let links = document_links(&host, file);
        assert_eq!(links.len(), 1, "{links:?}");
        let text = host.db().text(file);
        assert_eq!(
            &text[links[0].range.clone()],
            "modelica://MiniLib/Resources/README.txt"
        );
        assert!(links[0].target.ends_with("MiniLib/Resources/README.txt"));
    }
}
