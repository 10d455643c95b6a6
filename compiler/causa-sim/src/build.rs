//! A small builder for hand-written Solver IR, for tests and benchmarks
//! until the DAE → Solve lowering exists (and usable by it).

use causa_base::Span;
use causa_ir::solve::{
    BinaryOp, CmpOp, DaeForm, FunctionRef, Inst, Model, OdeForm, Op, Program, Reg, Relation, Slot,
    TimeEvent, UnaryOp, Variable,
};

/// Appends instructions to a [`Program`]; each method returns the register
/// it defines.
pub struct ProgramBuilder {
    program: Program,
    span: Option<Span>,
}

impl ProgramBuilder {
    pub fn new(name: &str, n_out: usize) -> ProgramBuilder {
        ProgramBuilder {
            program: Program::new(name, n_out as u32),
            span: None,
        }
    }

    /// The span attached to the instructions pushed from now on.
    pub fn span(&mut self, span: Option<Span>) -> &mut Self {
        self.span = span;
        self
    }

    pub fn push(&mut self, op: Op) -> Reg {
        let r = Reg(self.program.insts.len() as u32);
        self.program.insts.push(Inst {
            op,
            span: self.span,
        });
        r
    }

    pub fn c(&mut self, v: f64) -> Reg {
        self.push(Op::Const(v))
    }
    pub fn load(&mut self, slot: Slot, index: usize) -> Reg {
        self.push(Op::Load {
            slot,
            index: index as u32,
        })
    }
    pub fn t(&mut self) -> Reg {
        self.load(Slot::Time, 0)
    }
    pub fn x(&mut self, i: usize) -> Reg {
        self.load(Slot::X, i)
    }
    pub fn xdot(&mut self, i: usize) -> Reg {
        self.load(Slot::Xdot, i)
    }
    pub fn y(&mut self, i: usize) -> Reg {
        self.load(Slot::Y, i)
    }
    pub fn p(&mut self, i: usize) -> Reg {
        self.load(Slot::P, i)
    }
    pub fn d(&mut self, i: usize) -> Reg {
        self.load(Slot::D, i)
    }
    pub fn store(&mut self, index: usize, src: Reg) {
        self.push(Op::Store {
            index: index as u32,
            src,
        });
    }
    pub fn un(&mut self, op: UnaryOp, a: Reg) -> Reg {
        self.push(Op::Unary(op, a))
    }
    pub fn bin(&mut self, op: BinaryOp, a: Reg, b: Reg) -> Reg {
        self.push(Op::Binary(op, a, b))
    }
    pub fn add(&mut self, a: Reg, b: Reg) -> Reg {
        self.bin(BinaryOp::Add, a, b)
    }
    pub fn sub(&mut self, a: Reg, b: Reg) -> Reg {
        self.bin(BinaryOp::Sub, a, b)
    }
    pub fn mul(&mut self, a: Reg, b: Reg) -> Reg {
        self.bin(BinaryOp::Mul, a, b)
    }
    pub fn div(&mut self, a: Reg, b: Reg) -> Reg {
        self.bin(BinaryOp::Div, a, b)
    }
    pub fn neg(&mut self, a: Reg) -> Reg {
        self.un(UnaryOp::Neg, a)
    }
    pub fn powi(&mut self, a: Reg, n: i32) -> Reg {
        self.push(Op::PowI(a, n))
    }
    pub fn cmp(&mut self, op: CmpOp, a: Reg, b: Reg, relation: Relation) -> Reg {
        self.push(Op::Compare { op, a, b, relation })
    }
    pub fn select(&mut self, cond: Reg, a: Reg, b: Reg) -> Reg {
        self.push(Op::Select { cond, a, b })
    }
    pub fn call(&mut self, function: usize, args: &[Reg]) -> Reg {
        self.push(Op::Call {
            function: function as u32,
            args: args.to_vec(),
        })
    }
    pub fn finish(self) -> Program {
        self.program
    }
}

pub fn var(name: &str, start: f64) -> Variable {
    Variable {
        name: name.to_owned(),
        start,
        nominal: 1.0,
        span: None,
    }
}

/// Builds a [`Model`]; programs default to empty ones of the right size.
pub struct ModelBuilder {
    pub model: Model,
}

impl ModelBuilder {
    pub fn new(name: &str) -> ModelBuilder {
        ModelBuilder {
            model: Model {
                name: name.to_owned(),
                states: Vec::new(),
                algebraics: Vec::new(),
                parameters: Vec::new(),
                discretes: Vec::new(),
                ode: None,
                dae: None,
                zero_crossings: Program::new("zero_crossings", 0),
                zero_crossing_sides: Vec::new(),
                time_events: Vec::new(),
                update: Program::new("update", 0),
                outputs: Program::new("outputs", 0),
                output_names: Vec::new(),
                functions: Vec::new(),
                external_objects: Vec::new(),
                compiled_functions: Vec::new(),
                assertions: Vec::new(),
                assertion_checks: Program::new("assertions", 0),
                jacobian_sparsity: None,
                initial: None,
                initial_discretes: None,
                initial_checks: None,
                discrete_refresh: None,
                delays: None,
                terminal: None,
                span: None,
            },
        }
    }
    pub fn state(&mut self, name: &str, start: f64) -> usize {
        self.model.states.push(var(name, start));
        self.model.states.len() - 1
    }
    pub fn algebraic(&mut self, name: &str, start: f64) -> usize {
        self.model.algebraics.push(var(name, start));
        self.model.algebraics.len() - 1
    }
    pub fn parameter(&mut self, name: &str, value: f64) -> usize {
        self.model.parameters.push(var(name, value));
        self.model.parameters.len() - 1
    }
    pub fn discrete(&mut self, name: &str, start: f64) -> usize {
        self.model.discretes.push(var(name, start));
        self.model.discretes.len() - 1
    }
    pub fn function(&mut self, name: &str, arity: u32) -> usize {
        self.model.functions.push(FunctionRef {
            name: name.to_owned(),
            arity,
            span: None,
        });
        self.model.functions.len() - 1
    }
    pub fn sample(&mut self, start: f64, interval: Option<f64>, indicator: Option<usize>) {
        self.model.time_events.push(TimeEvent {
            start,
            interval,
            indicator: indicator.map(|d| d as u32),
            span: None,
        });
    }
    pub fn ode(&mut self, rhs: Program, algebraics: Program) {
        self.model.ode = Some(OdeForm { rhs, algebraics });
    }
    pub fn dae(&mut self, residual: Program, differential: Vec<bool>) {
        self.model.dae = Some(DaeForm {
            residual,
            differential,
            n_residual_algebraics: None,
            solved_algebraics: None,
            derivative_unknowns: Vec::new(),
        });
    }
    pub fn zero_crossings(&mut self, program: Program) {
        self.model.zero_crossings = program;
    }
    pub fn update(&mut self, program: Program) {
        self.model.update = program;
    }
    pub fn outputs(&mut self, program: Program, names: &[&str]) {
        self.model.outputs = program;
        self.model.output_names = names.iter().map(|s| (*s).to_owned()).collect();
    }
    /// The update program that changes nothing: `x_new = x`, `d_new = d`.
    pub fn identity_update(&self) -> Program {
        let (nx, nd) = (self.model.states.len(), self.model.discretes.len());
        let mut b = ProgramBuilder::new("update", nx + nd);
        for i in 0..nx {
            let v = b.x(i);
            b.store(i, v);
        }
        for j in 0..nd {
            let v = b.d(j);
            b.store(nx + j, v);
        }
        b.finish()
    }
    /// The model; an empty update program becomes [`Self::identity_update`].
    pub fn finish(mut self) -> Model {
        if self.model.update.n_out == 0 && self.model.states.len() + self.model.discretes.len() > 0
        {
            self.model.update = self.identity_update();
        }
        self.model
    }
}
