//! Straight-line programs compiled from expression graphs, with common-subexpression
//! elimination (structural hash-consing, commutative operands sorted).

use std::collections::HashMap;

use super::program::Program;
use super::{CmpOp, Expr, Func, Node};
use crate::scalar::Scalar;

#[derive(Clone, Copy, Debug)]
pub(super) enum Op {
    Const(f64),
    Var(u32),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    Neg(u32),
    Powi(u32, i32),
    Pow(u32, u32),
    Func(Func, u32),
    Atan2(u32, u32),
    Cmp(CmpOp, u32, u32),
    If(u32, u32, u32),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Key {
    Const(u64),
    Var(u32),
    Bin(u8, u32, u32),
    Neg(u32),
    Powi(u32, i32),
    Func(Func, u32),
    Cmp(CmpOp, u32, u32),
    If(u32, u32, u32),
}

/// A compiled set of expressions (see the module docs of [`crate::expr`]).
#[derive(Clone, Debug)]
pub struct Tape {
    ops: Vec<Op>,
    outputs: Vec<u32>,
    n_vars: usize,
    /// The same operations for the `f64` fast path.
    prog: Program,
}

struct Builder {
    ops: Vec<Op>,
    keys: HashMap<Key, u32>,
    by_ptr: HashMap<usize, u32>,
    n_vars: usize,
}

impl Builder {
    fn push(&mut self, key: Key, op: Op) -> u32 {
        if let Some(&i) = self.keys.get(&key) {
            return i;
        }
        let i = self.ops.len() as u32;
        self.ops.push(op);
        self.keys.insert(key, i);
        i
    }

    fn build(&mut self, e: &Expr) -> u32 {
        let id = e.id();
        if let Some(&i) = self.by_ptr.get(&id) {
            return i;
        }
        let i = match e.node() {
            Node::Const(c) => {
                // canonical zero (no -0.0 distinction in keys)
                let c = if *c == 0.0 { 0.0 } else { *c };
                self.push(Key::Const(c.to_bits()), Op::Const(c))
            }
            Node::Var(v) => {
                self.n_vars = self.n_vars.max(v + 1);
                self.push(Key::Var(*v as u32), Op::Var(*v as u32))
            }
            Node::Add(a, b) => {
                let (x, y) = (self.build(a), self.build(b));
                let (x, y) = (x.min(y), x.max(y));
                self.push(Key::Bin(0, x, y), Op::Add(x, y))
            }
            Node::Mul(a, b) => {
                let (x, y) = (self.build(a), self.build(b));
                let (x, y) = (x.min(y), x.max(y));
                self.push(Key::Bin(1, x, y), Op::Mul(x, y))
            }
            Node::Sub(a, b) => {
                let (x, y) = (self.build(a), self.build(b));
                self.push(Key::Bin(2, x, y), Op::Sub(x, y))
            }
            Node::Div(a, b) => {
                let (x, y) = (self.build(a), self.build(b));
                self.push(Key::Bin(3, x, y), Op::Div(x, y))
            }
            Node::Pow(a, b) => {
                let (x, y) = (self.build(a), self.build(b));
                self.push(Key::Bin(4, x, y), Op::Pow(x, y))
            }
            Node::Atan2(a, b) => {
                let (x, y) = (self.build(a), self.build(b));
                self.push(Key::Bin(5, x, y), Op::Atan2(x, y))
            }
            Node::Cmp(op, a, b) => {
                let (x, y) = (self.build(a), self.build(b));
                self.push(Key::Cmp(*op, x, y), Op::Cmp(*op, x, y))
            }
            Node::If(c, a, b) => {
                let (z, x, y) = (self.build(c), self.build(a), self.build(b));
                self.push(Key::If(z, x, y), Op::If(z, x, y))
            }
            Node::Neg(a) => {
                let x = self.build(a);
                self.push(Key::Neg(x), Op::Neg(x))
            }
            Node::Powi(a, n) => {
                let x = self.build(a);
                self.push(Key::Powi(x, *n), Op::Powi(x, *n))
            }
            Node::Func(f, a) => {
                let x = self.build(a);
                self.push(Key::Func(*f, x), Op::Func(*f, x))
            }
        };
        self.by_ptr.insert(id, i);
        i
    }
}

impl Tape {
    /// Compile `exprs` (outputs in this order).
    pub fn compile(exprs: &[Expr]) -> Tape {
        let mut b = Builder {
            ops: Vec::new(),
            keys: HashMap::new(),
            by_ptr: HashMap::new(),
            n_vars: 0,
        };
        let outputs: Vec<u32> = exprs.iter().map(|e| b.build(e)).collect();
        Tape {
            prog: Program::new(&b.ops, &outputs, b.n_vars),
            ops: b.ops,
            outputs,
            n_vars: b.n_vars,
        }
    }

    /// Number of distinct operations after common-subexpression elimination.
    pub fn len(&self) -> usize {
        self.ops.len()
    }
    pub fn is_empty(&self) -> bool {
        self.ops.is_empty()
    }
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }
    /// One more than the largest variable index used.
    pub fn n_vars(&self) -> usize {
        self.n_vars
    }

    /// Evaluate over any scalar. `vars` must hold at least [`Tape::n_vars`] values.
    pub fn eval<S: Scalar>(&self, vars: &[S]) -> Vec<S> {
        let mut regs = Vec::with_capacity(self.ops.len());
        let mut out = Vec::with_capacity(self.outputs.len());
        self.eval_into(vars, &mut regs, &mut out);
        out
    }

    /// Evaluate with caller-owned buffers (no allocation once they have grown).
    pub fn eval_into<S: Scalar>(&self, vars: &[S], regs: &mut Vec<S>, out: &mut Vec<S>) {
        assert!(
            vars.len() >= self.n_vars,
            "tape needs {} variables, got {}",
            self.n_vars,
            vars.len()
        );
        regs.clear();
        for op in &self.ops {
            let r = |i: &u32| regs[*i as usize].clone();
            let v = match op {
                Op::Const(c) => S::cst(*c),
                Op::Var(i) => vars[*i as usize].clone(),
                Op::Add(a, b) => r(a) + r(b),
                Op::Sub(a, b) => r(a) - r(b),
                Op::Mul(a, b) => r(a) * r(b),
                Op::Div(a, b) => r(a) / r(b),
                Op::Neg(a) => -r(a),
                Op::Powi(a, n) => r(a).powi(*n),
                Op::Pow(a, b) => r(a).pow(&r(b)),
                Op::Func(f, a) => f.apply(&r(a)),
                Op::Atan2(a, b) => r(a).atan2(&r(b)),
                Op::Cmp(op, a, b) => S::compare(*op, &regs[*a as usize], &regs[*b as usize]),
                Op::If(c, a, b) => S::select(&regs[*c as usize], r(a), r(b)),
            };
            regs.push(v);
        }
        out.clear();
        out.extend(self.outputs.iter().map(|&i| regs[i as usize].clone()));
    }

    /// The fast path for `f64`: evaluate into `out` (length [`Tape::n_outputs`]) with a
    /// caller-owned register file (see `program.rs` for how it differs from [`Tape::eval_into`]:
    /// the same operations on the same values, so the same bits).
    #[inline]
    pub fn eval_f64(&self, vars: &[f64], regs: &mut Vec<f64>, out: &mut [f64]) {
        self.eval_f64_parts(&[vars], regs, out);
    }

    /// [`Tape::eval_f64`] with the variables given as consecutive pieces (states, time,
    /// parameters), copied straight into the register file: no variable vector is built.
    #[inline]
    pub fn eval_f64_parts(&self, parts: &[&[f64]], regs: &mut Vec<f64>, out: &mut [f64]) {
        let given: usize = parts.iter().map(|p| p.len()).sum();
        assert!(
            given >= self.n_vars,
            "tape needs {} variables, got {given}",
            self.n_vars
        );
        self.prog.eval(parts, regs);
        for (o, &i) in out.iter_mut().zip(&self.prog.outputs) {
            *o = regs[i as usize];
        }
    }
}
