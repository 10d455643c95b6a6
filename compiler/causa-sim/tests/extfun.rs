//! External functions (a CombiTable1D lookup of `causa-extfun`) called from
//! programs: the interpreter and the JIT give the same bits, and the JVP
//! through the function's partial is the table's slope.

use causa_ir::solve::{ExtValue, ExternalObject, Slot};
use causa_sim::ad::{self, Partials};
use causa_sim::build::{ModelBuilder, ProgramBuilder};
use causa_sim::exec::{Backend, Inputs, Interpreter};
use causa_sim::functions::Registry;
use causa_sim::jit::Jit;

/// `y = table(x0)` for the table [0, 0; 1, 2; 3, 3] (linear, last two
/// points), object handle 1.
fn model() -> causa_ir::solve::Model {
    let mut m = ModelBuilder::new("table");
    let f = m.function("ModelicaStandardTables_CombiTable1D_getValue", 3);
    let s = |v: &str| ExtValue::String(v.into());
    m.model.external_objects.push(ExternalObject {
        constructor: "ModelicaStandardTables_CombiTable1D_init3".into(),
        arguments: vec![
            s("NoName"),
            s("NoName"),
            ExtValue::Array {
                dims: vec![3, 2],
                data: vec![0.0, 0.0, 1.0, 2.0, 3.0, 3.0],
            },
            ExtValue::Integer(3),
            ExtValue::Integer(2),
            ExtValue::Array {
                dims: vec![1],
                data: vec![2.0],
            },
            ExtValue::Integer(1),
            ExtValue::Integer(1),
            ExtValue::Integer(2),
            ExtValue::Boolean(false),
            s(","),
            ExtValue::Integer(0),
        ],
        span: None,
    });
    let mut b = ProgramBuilder::new("lookup", 1);
    let (h, icol, x) = (b.c(1.0), b.c(1.0), b.x(0));
    let y = b.call(f, &[h, icol, x]);
    b.store(0, y);
    let mut model = m.finish();
    model.outputs = b.finish();
    model
}

fn run(be: &mut dyn Backend, index: usize, x: f64, dx: f64) -> f64 {
    let mut out = [0.0];
    let inputs = Inputs {
        x: &[x],
        dx: &[dx],
        ..Inputs::default()
    };
    be.eval(index, &inputs, &mut out);
    out[0]
}

#[test]
fn table_lookups_agree_across_backends_and_ad() {
    let model = model();
    let functions = Registry::new().resolve_model(&model).unwrap();
    let program = model.outputs.clone();
    let mut partials = Partials::new(&functions);
    let jvp = ad::jvp(&program, &[Slot::X], &functions, &mut partials).unwrap();
    let table = partials.finish(&functions);
    let programs = [program, jvp];
    let mut interp = Interpreter::new(&programs, table.clone()).unwrap();
    let mut jit = Jit::new(&programs, table).unwrap();
    // (x, value, slope): inside both segments and extrapolated on each side.
    for (x, v, slope) in [
        (0.5, 1.0, 2.0),
        (2.0, 2.5, 0.5),
        (4.0, 3.5, 0.5),
        (-1.0, -2.0, 2.0),
    ] {
        for be in [&mut interp as &mut dyn Backend, &mut jit] {
            assert_eq!(run(be, 0, x, 0.0), v, "value at {x}");
            assert_eq!(run(be, 1, x, 1.0), slope, "slope at {x}");
        }
    }
}

#[test]
fn an_unknown_external_function_is_an_error() {
    let mut model = model();
    model.functions[0].name = "ModelicaStandardTables_CombiTable1D_nothing".into();
    let e = Registry::new()
        .resolve_model(&model)
        .err()
        .expect("an error");
    assert!(e.to_string().contains("unknown function"), "{e}");
    let mut model = self::model();
    model.external_objects[0].arguments[5] = ExtValue::Array {
        dims: vec![1],
        data: vec![7.0],
    };
    let e = Registry::new()
        .resolve_model(&model)
        .err()
        .expect("an error");
    assert!(e.to_string().contains("column 7"), "{e}");
}
