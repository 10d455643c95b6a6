//! MAT files read by structural parameters (MLS 4.5, 12.3): a library
//! whose model sizes an array from `ModelicaIO_readMatrixSizes` and binds
//! it to `ModelicaIO_readRealMatrix`, on a MAT file this test writes (v4,
//! v6 and compressed v7), flattened and simulated through the session;
//! a missing matrix is a diagnostic naming the file and the matrix.
#![allow(
    clippy::disallowed_methods,
    reason = "the test writes its library and MAT files to disk"
)]

use causa_extfun::mat::{Matrix, Version, write_matrix};
use causa_ide::simulate::{SimulateOptions, simulate};
use causa_ide::{AnalysisHost, Flattener, FsLoader, LibraryRoots};
use std::path::{Path, PathBuf};
use std::sync::Arc;

const LIB: &str = r#"package MatLib
  impure function readMatrixSize
    input String fileName;
    input String matrixName;
    output Integer dim[2];
  external "C" ModelicaIO_readMatrixSizes(fileName, matrixName, dim);
  end readMatrixSize;
  impure function readRealMatrix
    input String fileName;
    input String matrixName;
    input Integer nrow;
    input Integer ncol;
    input Boolean verboseRead = true;
    output Real matrix[nrow, ncol];
  external "C" ModelicaIO_readRealMatrix(fileName, matrixName, matrix, size(matrix, 1), size(matrix, 2), verboseRead);
  end readRealMatrix;
  model M
    parameter String file = "FILE";
    parameter String name = "A";
    final parameter Integer dim[2] = readMatrixSize(file, name);
    final parameter Real A[:, :] = readRealMatrix(file, name, dim[1], dim[2]);
    Real x(start = 1, fixed = true);
  equation
    der(x) = -A[3, 1] * x;
    annotation(experiment(StopTime = 0.5));
  end M;
  model Missing
    extends M(name = "B");
  end Missing;
  impure function writeRealMatrix
    input String fileName;
    input String matrixName;
    input Real matrix[:, :];
    input Boolean append = false;
    input String format = "4";
    output Boolean success;
  external "C" success = ModelicaIO_writeRealMatrix(fileName, matrixName, matrix, size(matrix, 1), size(matrix, 2), append, format);
  end writeRealMatrix;
  model Write
    parameter Real B[2, 2] = [1, 2; 3, 4];
    output Boolean ok1;
    output Boolean ok2;
  algorithm
    when initial() then
      ok1 := writeRealMatrix("out.mat", "B", B, format = "7");
      ok2 := writeRealMatrix("out.mat", "C", 2 * B, append = true);
    end when;
    annotation(experiment(StopTime = 0.1));
  end Write;
end MatLib;
"#;

fn library(tag: &str, version: Version) -> (PathBuf, PathBuf) {
    let root = std::env::temp_dir().join(format!("causa-mat-{tag}-{}", std::process::id()));
    let dir = root.join("MatLib");
    std::fs::create_dir_all(&dir).unwrap();
    let mat = dir.join("m.mat");
    // [1 2; 3 4; 5 6]
    let m = Matrix {
        rows: 3,
        cols: 2,
        data: vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
    };
    std::fs::write(&mat, write_matrix(None, "A", &m, version).unwrap()).unwrap();
    let text = LIB.replace("FILE", &mat.to_string_lossy());
    std::fs::write(dir.join("package.mo"), text).unwrap();
    (root, mat)
}

fn host(root: &Path) -> AnalysisHost {
    let mut roots = LibraryRoots::new();
    roots.add_dir(&FsLoader, root).unwrap();
    AnalysisHost::new(Arc::new(FsLoader), roots)
}

#[test]
fn a_matrix_read_from_a_mat_file_sizes_and_binds_an_array() {
    for (tag, version) in [
        ("v4", Version::V4),
        ("v6", Version::V6),
        ("v7", Version::V7),
    ] {
        let (root, _) = library(tag, version);
        let mut host = host(&root);
        let mut flattener = Flattener::new();
        let run = simulate(
            &mut host,
            &mut flattener,
            None,
            "MatLib.M",
            &SimulateOptions::default(),
        );
        assert!(run.ok(), "{tag}: {:?}", run.error);
        let r = run.result.as_ref().unwrap();
        let col = |name: &str| {
            r.try_column(name)
                .unwrap_or_else(|| panic!("{tag}: no column {name} in {:?}", r.names))
        };
        assert_eq!(col("dim[1]")[0], 3.0, "{tag}");
        assert_eq!(col("dim[2]")[0], 2.0, "{tag}");
        assert_eq!(col("A[1,2]")[0], 2.0, "{tag}");
        assert_eq!(col("A[3,1]")[0], 5.0, "{tag}");
        // der(x) = -5 x from 1: x(0.5) = exp(-2.5).
        let x = col("x");
        let end = *x.last().unwrap();
        assert!(
            (end - (-2.5f64).exp()).abs() < 1e-4,
            "{tag}: x(0.5) = {end}"
        );
        std::fs::remove_dir_all(&root).ok();
    }
}

#[test]
fn a_missing_matrix_is_a_diagnostic_naming_the_file_and_the_matrix() {
    let (root, mat) = library("missing", Version::V6);
    let mut host = host(&root);
    let mut flattener = Flattener::new();
    let run = simulate(
        &mut host,
        &mut flattener,
        None,
        "MatLib.Missing",
        &SimulateOptions::default(),
    );
    let (phase, d) = run.error.as_ref().expect("an error");
    assert_eq!(*phase, "flatten");
    assert!(
        d.message.contains("`B`") && d.message.contains(&*mat.to_string_lossy()),
        "{}",
        d.message
    );
    assert!(d.span.is_some());
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn a_trusted_run_writes_and_appends_a_mat_file_in_its_write_directory() {
    let (root, _) = library("write", Version::V4);
    let out = root.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let run_with = |write_dir: Option<PathBuf>| {
        let mut host = host(&root);
        let mut flattener = Flattener::new();
        let options = SimulateOptions {
            write_dir,
            ..SimulateOptions::default()
        };
        simulate(&mut host, &mut flattener, None, "MatLib.Write", &options)
    };
    let run = run_with(Some(out.clone()));
    assert!(run.ok(), "{:?}", run.error);
    let r = run.result.as_ref().unwrap();
    assert_eq!(r.try_column("ok1").unwrap()[0], 1.0);
    assert_eq!(r.try_column("ok2").unwrap()[0], 1.0);
    let bytes = std::fs::read(out.join("out.mat")).unwrap();
    // Appended in the file's own (compressed level-5) format.
    assert_eq!(&bytes[126..128], b"IM");
    let b = causa_extfun::mat::read_matrix(&bytes, "B").unwrap();
    assert_eq!(b.data, vec![1.0, 2.0, 3.0, 4.0]);
    let c = causa_extfun::mat::read_matrix(&bytes, "C").unwrap();
    assert_eq!(c.data, vec![2.0, 4.0, 6.0, 8.0]);
    // Without a write directory (an untrusted run) nothing is written.
    std::fs::remove_file(out.join("out.mat")).unwrap();
    let run = run_with(None);
    assert!(!run.ok());
    assert!(!out.join("out.mat").exists());
    std::fs::remove_dir_all(&root).ok();
}
