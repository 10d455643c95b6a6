//! Compiles the committed, generated `src/parser.c`; building needs no
//! tree-sitter CLI.

fn main() {
    let src_dir = std::path::Path::new("src");
    let mut build = cc::Build::new();
    build
        .std("c11")
        .include(src_dir)
        // The parser is on every editor keystroke's path: optimise it even in
        // debug builds of the workspace.
        .opt_level(2)
        .flag_if_supported("-Wno-unused-parameter")
        .flag_if_supported("-Wno-unused-but-set-variable")
        .flag_if_supported("-Wno-trigraphs");
    let parser = src_dir.join("parser.c");
    let dense = std::path::Path::new("bindings/rust/dense.c");
    build.file(&parser).file(dense);
    println!("cargo:rerun-if-changed={}", parser.display());
    println!("cargo:rerun-if-changed={}", dense.display());
    build.compile("tree-sitter-modelica");
}
