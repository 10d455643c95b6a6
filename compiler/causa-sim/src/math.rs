//! Scalar semantics of the Solver IR operations, shared by the interpreter
//! and (as `extern "C"` symbols) by the JIT, so both backends compute the
//! same bits. MLS 3.7.1 for `abs`, `sign`, `floor`, `ceil`, `div`, `mod`,
//! `rem`, `min`, `max`; MLS 3.7.3 for the elementary functions.

use causa_ir::solve::{BinaryOp, CmpOp, UnaryOp};

pub(crate) fn truthy(a: f64) -> bool {
    a != 0.0
}

pub(crate) fn bool_f(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

pub(crate) fn sign(a: f64) -> f64 {
    if a > 0.0 {
        1.0
    } else if a < 0.0 {
        -1.0
    } else {
        0.0
    }
}

pub(crate) fn unary(op: UnaryOp, a: f64) -> f64 {
    match op {
        UnaryOp::Neg => -a,
        UnaryOp::Not => bool_f(!truthy(a)),
        UnaryOp::Abs => a.abs(),
        UnaryOp::Sign => sign(a),
        UnaryOp::Sqrt => a.sqrt(),
        UnaryOp::Floor => a.floor(),
        UnaryOp::Ceil => a.ceil(),
        UnaryOp::Sin => causa_sin(a),
        UnaryOp::Cos => causa_cos(a),
        UnaryOp::Tan => causa_tan(a),
        UnaryOp::Asin => causa_asin(a),
        UnaryOp::Acos => causa_acos(a),
        UnaryOp::Atan => causa_atan(a),
        UnaryOp::Sinh => causa_sinh(a),
        UnaryOp::Cosh => causa_cosh(a),
        UnaryOp::Tanh => causa_tanh(a),
        UnaryOp::Exp => causa_exp(a),
        UnaryOp::Log => causa_log(a),
        UnaryOp::Log10 => causa_log10(a),
    }
}

pub(crate) fn binary(op: BinaryOp, a: f64, b: f64) -> f64 {
    match op {
        BinaryOp::Add => a + b,
        BinaryOp::Sub => a - b,
        BinaryOp::Mul => a * b,
        BinaryOp::Div => a / b,
        BinaryOp::Pow => causa_pow(a, b),
        BinaryOp::Atan2 => causa_atan2(a, b),
        BinaryOp::Min => {
            if a < b {
                a
            } else {
                b
            }
        }
        BinaryOp::Max => {
            if a > b {
                a
            } else {
                b
            }
        }
        BinaryOp::DivTrunc => (a / b).trunc(),
        BinaryOp::Mod => a - (a / b).floor() * b,
        BinaryOp::Rem => a - (a / b).trunc() * b,
        BinaryOp::And => bool_f(truthy(a) && truthy(b)),
        BinaryOp::Or => bool_f(truthy(a) || truthy(b)),
    }
}

pub(crate) fn compare(op: CmpOp, a: f64, b: f64) -> f64 {
    bool_f(match op {
        CmpOp::Lt => a < b,
        CmpOp::Le => a <= b,
        CmpOp::Gt => a > b,
        CmpOp::Ge => a >= b,
        CmpOp::Eq => a == b,
        CmpOp::Ne => a != b,
    })
}

macro_rules! libm1 {
    ($($name:ident => $method:ident),* $(,)?) => {
        $(pub(crate) extern "C" fn $name(a: f64) -> f64 { a.$method() })*
    };
}

libm1! {
    causa_sin => sin, causa_cos => cos, causa_tan => tan, causa_asin => asin,
    causa_acos => acos, causa_atan => atan, causa_sinh => sinh, causa_cosh => cosh,
    causa_tanh => tanh, causa_exp => exp, causa_log => ln, causa_log10 => log10,
}

pub(crate) extern "C" fn causa_pow(a: f64, b: f64) -> f64 {
    a.powf(b)
}

pub(crate) extern "C" fn causa_atan2(a: f64, b: f64) -> f64 {
    a.atan2(b)
}

pub(crate) extern "C" fn causa_powi(a: f64, n: i32) -> f64 {
    a.powi(n)
}

/// The `extern "C"` symbol a backend calls for a unary operation, or `None`
/// when the operation is done inline.
pub(crate) fn unary_symbol(op: UnaryOp) -> Option<(&'static str, extern "C" fn(f64) -> f64)> {
    Some(match op {
        UnaryOp::Sin => ("causa_sin", causa_sin),
        UnaryOp::Cos => ("causa_cos", causa_cos),
        UnaryOp::Tan => ("causa_tan", causa_tan),
        UnaryOp::Asin => ("causa_asin", causa_asin),
        UnaryOp::Acos => ("causa_acos", causa_acos),
        UnaryOp::Atan => ("causa_atan", causa_atan),
        UnaryOp::Sinh => ("causa_sinh", causa_sinh),
        UnaryOp::Cosh => ("causa_cosh", causa_cosh),
        UnaryOp::Tanh => ("causa_tanh", causa_tanh),
        UnaryOp::Exp => ("causa_exp", causa_exp),
        UnaryOp::Log => ("causa_log", causa_log),
        UnaryOp::Log10 => ("causa_log10", causa_log10),
        _ => return None,
    })
}
