//! Built-in types, functions and operators with one-line documentation
//! (MLS 3.7, 4.9, 8.3, 10.3, 16), and the keywords (MLS 2.3.3).

/// `(name, signature, documentation)`.
pub const FUNCTIONS: &[(&str, &str, &str)] = &[
    ("abs", "abs(v)", "Absolute value of `v` (MLS 3.7.1)."),
    (
        "sign",
        "sign(v)",
        "-1, 0 or 1 depending on the sign of `v` (MLS 3.7.1).",
    ),
    (
        "sqrt",
        "sqrt(v)",
        "Square root of `v`, `v >= 0` (MLS 3.7.1).",
    ),
    (
        "div",
        "div(x, y)",
        "Algebraic quotient with fractional part discarded; triggers events (MLS 3.7.2).",
    ),
    (
        "mod",
        "mod(x, y)",
        "Integer modulus `x - floor(x/y)*y`; triggers events (MLS 3.7.2).",
    ),
    (
        "rem",
        "rem(x, y)",
        "Remainder `x - div(x, y)*y`; triggers events (MLS 3.7.2).",
    ),
    (
        "ceil",
        "ceil(x)",
        "Smallest integer not less than `x`, as Real (MLS 3.7.2).",
    ),
    (
        "floor",
        "floor(x)",
        "Largest integer not greater than `x`, as Real (MLS 3.7.2).",
    ),
    (
        "integer",
        "integer(x)",
        "Largest integer not greater than `x`, as Integer (MLS 3.7.2).",
    ),
    ("sin", "sin(u)", "Sine (MLS 3.7.3)."),
    ("cos", "cos(u)", "Cosine (MLS 3.7.3)."),
    ("tan", "tan(u)", "Tangent (MLS 3.7.3)."),
    ("asin", "asin(u)", "Inverse sine (MLS 3.7.3)."),
    ("acos", "acos(u)", "Inverse cosine (MLS 3.7.3)."),
    ("atan", "atan(u)", "Inverse tangent (MLS 3.7.3)."),
    (
        "atan2",
        "atan2(u1, u2)",
        "Four-quadrant inverse tangent of `u1/u2` (MLS 3.7.3).",
    ),
    ("sinh", "sinh(u)", "Hyperbolic sine (MLS 3.7.3)."),
    ("cosh", "cosh(u)", "Hyperbolic cosine (MLS 3.7.3)."),
    ("tanh", "tanh(u)", "Hyperbolic tangent (MLS 3.7.3)."),
    ("exp", "exp(u)", "Exponential, base e (MLS 3.7.3)."),
    ("log", "log(u)", "Natural logarithm, `u > 0` (MLS 3.7.3)."),
    (
        "log10",
        "log10(u)",
        "Base-10 logarithm, `u > 0` (MLS 3.7.3).",
    ),
    ("der", "der(expr)", "Time derivative of `expr` (MLS 3.7.4)."),
    (
        "delay",
        "delay(expr, delayTime, delayMax)",
        "`expr` delayed by `delayTime` (MLS 3.7.4).",
    ),
    (
        "cardinality",
        "cardinality(c)",
        "Number of connections of connector `c` (deprecated, MLS 3.7.4).",
    ),
    (
        "homotopy",
        "homotopy(actual=actual, simplified=simplified)",
        "Blend of the actual and a simplified expression for initialization (MLS 3.7.4).",
    ),
    (
        "semiLinear",
        "semiLinear(x, k_pos, k_neg)",
        "`if x >= 0 then k_pos*x else k_neg*x` (MLS 3.7.4).",
    ),
    (
        "inStream",
        "inStream(v)",
        "Mixing value of stream variable `v` for inflow (MLS 15.2).",
    ),
    (
        "actualStream",
        "actualStream(v)",
        "Actual value of stream variable `v` (MLS 15.3).",
    ),
    (
        "spatialDistribution",
        "spatialDistribution(in0, in1, x, positiveVelocity, initialPoints, initialValues)",
        "Variable-speed transport (MLS 3.7.4).",
    ),
    (
        "getInstanceName",
        "getInstanceName()",
        "The full name of the instance where it is called (MLS 3.7.4).",
    ),
    (
        "initial",
        "initial()",
        "True during initialization (MLS 3.7.5).",
    ),
    (
        "terminal",
        "terminal()",
        "True at the end of a successful simulation (MLS 3.7.5).",
    ),
    (
        "noEvent",
        "noEvent(expr)",
        "Evaluate `expr` literally, without generating events (MLS 3.7.5).",
    ),
    (
        "smooth",
        "smooth(p, expr)",
        "`expr` is `p` times continuously differentiable (MLS 3.7.5).",
    ),
    (
        "sample",
        "sample(start, interval)",
        "True at `start + i*interval` (MLS 3.7.5).",
    ),
    (
        "pre",
        "pre(y)",
        "Left limit of discrete variable `y` at an event (MLS 3.7.5).",
    ),
    ("edge", "edge(b)", "`b and not pre(b)` (MLS 3.7.5)."),
    ("change", "change(v)", "`v <> pre(v)` (MLS 3.7.5)."),
    (
        "reinit",
        "reinit(x, expr)",
        "Reinitialize state `x` with `expr` at an event (MLS 8.3.6).",
    ),
    (
        "assert",
        "assert(condition, message, level = AssertionLevel.error)",
        "Check `condition`; report `message` if false (MLS 8.3.7).",
    ),
    (
        "terminate",
        "terminate(message)",
        "End the simulation successfully (MLS 8.3.8).",
    ),
    (
        "ndims",
        "ndims(A)",
        "Number of dimensions of `A` (MLS 10.3.1).",
    ),
    (
        "size",
        "size(A, i)",
        "Size of dimension `i` of `A`, or the vector of sizes (MLS 10.3.1).",
    ),
    (
        "scalar",
        "scalar(A)",
        "The single element of an array of size 1 (MLS 10.3.2).",
    ),
    ("vector", "vector(A)", "`A` as a vector (MLS 10.3.2)."),
    ("matrix", "matrix(A)", "`A` as a matrix (MLS 10.3.2)."),
    (
        "identity",
        "identity(n)",
        "The n×n identity matrix (MLS 10.3.3).",
    ),
    (
        "diagonal",
        "diagonal(v)",
        "Square matrix with `v` on the diagonal (MLS 10.3.3).",
    ),
    (
        "zeros",
        "zeros(n1, n2, ...)",
        "Integer array of zeros (MLS 10.3.3).",
    ),
    (
        "ones",
        "ones(n1, n2, ...)",
        "Integer array of ones (MLS 10.3.3).",
    ),
    (
        "fill",
        "fill(s, n1, n2, ...)",
        "Array with all elements equal to `s` (MLS 10.3.3).",
    ),
    (
        "linspace",
        "linspace(x1, x2, n)",
        "Vector of `n` equally spaced values from `x1` to `x2` (MLS 10.3.3).",
    ),
    (
        "min",
        "min(A) / min(x, y)",
        "Smallest element (MLS 10.3.4).",
    ),
    ("max", "max(A) / max(x, y)", "Largest element (MLS 10.3.4)."),
    ("sum", "sum(A)", "Sum of all elements (MLS 10.3.4)."),
    (
        "product",
        "product(A)",
        "Product of all elements (MLS 10.3.4).",
    ),
    (
        "transpose",
        "transpose(A)",
        "Transpose of matrix `A` (MLS 10.3.5).",
    ),
    (
        "outerProduct",
        "outerProduct(x, y)",
        "Outer product of vectors (MLS 10.3.5).",
    ),
    (
        "symmetric",
        "symmetric(A)",
        "Symmetric matrix from the upper triangle of `A` (MLS 10.3.5).",
    ),
    (
        "cross",
        "cross(x, y)",
        "Cross product of 3-vectors (MLS 10.3.5).",
    ),
    (
        "skew",
        "skew(x)",
        "Skew-symmetric matrix of a 3-vector (MLS 10.3.5).",
    ),
    (
        "cat",
        "cat(k, A, B, ...)",
        "Concatenation along dimension `k` (MLS 10.4.2).",
    ),
    (
        "previous",
        "previous(u)",
        "Value of clocked `u` at the previous tick (MLS 16.4).",
    ),
    (
        "hold",
        "hold(u)",
        "Clocked `u` as a piecewise-constant signal (MLS 16.5.2).",
    ),
    (
        "subSample",
        "subSample(u, factor)",
        "Clock slower by `factor` (MLS 16.5.2).",
    ),
    (
        "superSample",
        "superSample(u, factor)",
        "Clock faster by `factor` (MLS 16.5.2).",
    ),
    (
        "interval",
        "interval(u)",
        "Interval between the previous and present tick (MLS 16.4).",
    ),
];

/// Predefined types (MLS 4.9).
pub const TYPES: &[(&str, &str)] = &[
    (
        "Real",
        "Predefined type `Real`: attributes quantity, unit, displayUnit, min, max, start, fixed, nominal, unbounded, stateSelect (MLS 4.9.1).",
    ),
    (
        "Integer",
        "Predefined type `Integer`: attributes quantity, min, max, start, fixed (MLS 4.9.2).",
    ),
    (
        "Boolean",
        "Predefined type `Boolean`: attributes quantity, start, fixed (MLS 4.9.3).",
    ),
    (
        "String",
        "Predefined type `String`: attributes quantity, start, fixed (MLS 4.9.4).",
    ),
    (
        "StateSelect",
        "Enumeration never, avoid, default, prefer, always (MLS 4.9.7.1).",
    ),
    ("AssertionLevel", "Enumeration warning, error (MLS 8.3.7)."),
    ("Clock", "Predefined type `Clock` (MLS 16)."),
    (
        "ExternalObject",
        "Base class of external objects (MLS 12.9.7).",
    ),
];

/// The reserved words (MLS 2.3.3): the grammar's own list.
pub use causa_syntax::KEYWORDS;

pub fn function_doc(name: &str) -> Option<(&'static str, &'static str)> {
    FUNCTIONS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|(_, sig, doc)| (*sig, *doc))
}

pub fn type_doc(name: &str) -> Option<&'static str> {
    TYPES.iter().find(|(n, _)| *n == name).map(|(_, doc)| *doc)
}
