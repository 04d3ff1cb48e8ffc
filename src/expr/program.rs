//! The `f64` program of a [`Tape`](super::Tape): the same operations as the tape, laid out for
//! a fast interpreter. The register file holds the variables in slots `0..n_vars`, the
//! constants after them, then one slot per computed operation in tape order, so that
//!
//! - loading a variable or a constant is not an instruction (the variables are copied in once
//!   per evaluation, the constants with one block copy);
//! - the register file has a fixed size: each result is stored in place, no push;
//! - the frequent functions (`sin`, `cos`, `sqrt`) and the square are their own instructions,
//!   dispatched once instead of twice.
//!
//! Every instruction computes what the tape's operation computes, on the same values, in the
//! same order: the results are bit for bit those of [`Tape::eval_into`](super::Tape::eval_into)
//! over `f64`. The square `x * x` is what `powi(x, 2)` computes (square-and-multiply:
//! `1 * (x * x)`, and `1 * y = y` exactly); a test compares the two bitwise.

use std::collections::HashMap;

use super::tape::Op;
use super::{CmpOp, Func};

#[derive(Clone, Copy, Debug)]
enum Ins {
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    Neg(u32),
    /// `powi(x, 2)`.
    Sq(u32),
    Powi(u32, i32),
    Pow(u32, u32),
    Sin(u32),
    Cos(u32),
    /// `sin` and `cos` of one operand (both used): two results, in this slot and the next.
    SinCos(u32),
    Sqrt(u32),
    Func(Func, u32),
    Atan2(u32, u32),
    Cmp(CmpOp, u32, u32),
    If(u32, u32, u32),
    // Two operations in one instruction (the first result is used only by the second; see
    // `fusion`): the same two roundings, one dispatch, no register traffic between them.
    /// `(a * b) * c`.
    MulMul(u32, u32, u32),
    /// `(a + b) + c`.
    AddAdd(u32, u32, u32),
    /// `(a * b) + c`.
    MulAdd(u32, u32, u32),
    /// `(a * a) + c`.
    SqAdd(u32, u32),
    /// `(a * b) - c`.
    MulSub(u32, u32, u32),
    /// `c - (a * b)`, as `RSubMul(c, a, b)`.
    RSubMul(u32, u32, u32),
    /// `(a * b) / c`.
    MulDiv(u32, u32, u32),
    /// `c / (a * b)`, as `RDivMul(c, a, b)`.
    RDivMul(u32, u32, u32),
    /// `(a - b) * c`.
    SubMul(u32, u32, u32),
}

/// See the module docs.
#[derive(Clone, Debug)]
pub(super) struct Program {
    n_vars: usize,
    consts: Vec<f64>,
    code: Vec<Ins>,
    /// Register slot of each output.
    pub(super) outputs: Vec<u32>,
    /// Number of register slots.
    slots: usize,
}

/// For each `Sin(a)` with a `Cos(a)` of the same operand (or the other way round): the first
/// of the two op indices -> `(index of the sin, index of the cos)`.
fn sin_cos_pairs(ops: &[Op]) -> HashMap<usize, (usize, usize)> {
    let mut sin = HashMap::new();
    let mut cos = HashMap::new();
    for (i, op) in ops.iter().enumerate() {
        match *op {
            Op::Func(Func::Sin, a) => sin.insert(a, i),
            Op::Func(Func::Cos, a) => cos.insert(a, i),
            _ => None,
        };
    }
    sin.iter()
        .filter_map(|(a, &si)| cos.get(a).map(|&ci| (si.min(ci), (si, ci))))
        .collect()
}

fn translate(op: Op, s: impl Fn(u32) -> u32) -> Ins {
    match op {
        Op::Add(a, b) => Ins::Add(s(a), s(b)),
        Op::Sub(a, b) => Ins::Sub(s(a), s(b)),
        Op::Mul(a, b) => Ins::Mul(s(a), s(b)),
        Op::Div(a, b) => Ins::Div(s(a), s(b)),
        Op::Neg(a) => Ins::Neg(s(a)),
        Op::Powi(a, 2) => Ins::Sq(s(a)),
        Op::Powi(a, n) => Ins::Powi(s(a), n),
        Op::Pow(a, b) => Ins::Pow(s(a), s(b)),
        Op::Func(Func::Sin, a) => Ins::Sin(s(a)),
        Op::Func(Func::Cos, a) => Ins::Cos(s(a)),
        Op::Func(Func::Sqrt, a) => Ins::Sqrt(s(a)),
        Op::Func(f, a) => Ins::Func(f, s(a)),
        Op::Atan2(a, b) => Ins::Atan2(s(a), s(b)),
        Op::Cmp(c, a, b) => Ins::Cmp(c, s(a), s(b)),
        Op::If(c, a, b) => Ins::If(s(c), s(a), s(b)),
        Op::Const(_) | Op::Var(_) => unreachable!("loads are not instructions"),
    }
}

/// The operands of a tape operation.
fn operands(op: Op) -> Vec<u32> {
    match op {
        Op::Const(_) | Op::Var(_) => vec![],
        Op::Neg(a) | Op::Powi(a, _) | Op::Func(_, a) => vec![a],
        Op::Add(a, b)
        | Op::Sub(a, b)
        | Op::Mul(a, b)
        | Op::Div(a, b)
        | Op::Pow(a, b)
        | Op::Atan2(a, b)
        | Op::Cmp(_, a, b) => vec![a, b],
        Op::If(c, a, b) => vec![c, a, b],
    }
}

/// The fused instruction computing `op` with its operand `x` (the result of `prod`) computed
/// in place, if the pair has one. Products and sums are commutative in IEEE arithmetic, so
/// `p * (a * b)` and `(a * b) * p` are the same bits.
fn fused(op: Op, x: u32, prod: Op, s: impl Fn(u32) -> u32) -> Option<Ins> {
    let other = |p: u32, q: u32| s(if p == x { q } else { p });
    Some(match (op, prod) {
        (Op::Mul(p, q), Op::Mul(a, b)) => Ins::MulMul(s(a), s(b), other(p, q)),
        (Op::Add(p, q), Op::Add(a, b)) => Ins::AddAdd(s(a), s(b), other(p, q)),
        (Op::Add(p, q), Op::Mul(a, b)) => Ins::MulAdd(s(a), s(b), other(p, q)),
        (Op::Add(p, q), Op::Powi(a, 2)) => Ins::SqAdd(s(a), other(p, q)),
        (Op::Sub(p, q), Op::Mul(a, b)) if p == x => Ins::MulSub(s(a), s(b), s(q)),
        (Op::Sub(p, _), Op::Mul(a, b)) => Ins::RSubMul(s(p), s(a), s(b)),
        (Op::Div(p, q), Op::Mul(a, b)) if p == x => Ins::MulDiv(s(a), s(b), s(q)),
        (Op::Div(p, _), Op::Mul(a, b)) => Ins::RDivMul(s(p), s(a), s(b)),
        (Op::Mul(p, q), Op::Sub(a, b)) => Ins::SubMul(s(a), s(b), other(p, q)),
        _ => return None,
    })
}

/// Which operations absorb an operand: `plan[i] = Some(x)` when op `i` is computed by a fused
/// instruction with op `x` inside it. `x` must be used once (by `i`), not be an output, not
/// absorb an operand itself, and not be part of a sin/cos pair (`paired`).
fn fusion(ops: &[Op], outputs: &[u32], paired: &[bool]) -> Vec<Option<u32>> {
    let mut uses = vec![0usize; ops.len()];
    for &o in outputs {
        uses[o as usize] += 2;
    }
    for op in ops {
        for a in operands(*op) {
            uses[a as usize] += 1;
        }
    }
    let mut plan = vec![None; ops.len()];
    for (i, op) in ops.iter().enumerate() {
        let pick = operands(*op).into_iter().find(|&x| {
            let x = x as usize;
            uses[x] == 1
                && !paired[x]
                && plan[x].is_none()
                && fused(*op, x as u32, ops[x], |a| a).is_some()
        });
        if let Some(x) = pick.filter(|_| !paired[i]) {
            plan[i] = Some(x);
        }
    }
    plan
}

impl Program {
    /// The program of the tape operations `ops` (in tape order: operands before their uses)
    /// with outputs `outputs` (tape indices) over `n_vars` variables.
    pub(super) fn new(ops: &[Op], outputs: &[u32], n_vars: usize) -> Program {
        let mut slot = vec![0u32; ops.len()];
        let mut consts = Vec::new();
        for (i, op) in ops.iter().enumerate() {
            match *op {
                Op::Var(v) => slot[i] = v,
                Op::Const(c) => {
                    slot[i] = (n_vars + consts.len()) as u32;
                    consts.push(c);
                }
                _ => {}
            }
        }
        let pairs = sin_cos_pairs(ops);
        let mut paired = vec![false; ops.len()];
        for &(si, ci) in pairs.values() {
            (paired[si], paired[ci]) = (true, true);
        }
        let plan = fusion(ops, outputs, &paired);
        let mut inside = vec![false; ops.len()];
        for x in plan.iter().flatten() {
            inside[*x as usize] = true;
        }
        let mut next = (n_vars + consts.len()) as u32;
        let mut code = Vec::new();
        let mut done = inside;
        for (i, op) in ops.iter().enumerate() {
            if done[i] || matches!(op, Op::Var(_) | Op::Const(_)) {
                continue;
            }
            if let Some(&(si, ci)) = pairs.get(&i) {
                // both at the first of the two positions (their operand is computed by then)
                let Op::Func(_, a) = *op else { unreachable!() };
                (slot[si], slot[ci]) = (next, next + 1);
                (done[si], done[ci]) = (true, true);
                code.push(Ins::SinCos(slot[a as usize]));
                next += 2;
                continue;
            }
            slot[i] = next;
            next += 1;
            let s = |a: u32| slot[a as usize];
            code.push(match plan[i] {
                Some(x) => fused(*op, x, ops[x as usize], s).expect("planned fusion"),
                None => translate(*op, s),
            });
        }
        Program {
            outputs: outputs.iter().map(|&o| slot[o as usize]).collect(),
            n_vars,
            consts,
            code,
            slots: next as usize,
        }
    }

    /// Fill the variable slots of `regs` from `parts` (concatenated; values beyond the
    /// variables the tape uses are ignored) and the constant slots, and run the instructions.
    /// `regs` grows to a power of two of at least 64 slots, so that the interpreter indexes a
    /// fixed-size array with masked indices (every slot is below the size: no bounds checks
    /// in the loop, and the mask never changes an index).
    pub(super) fn eval(&self, parts: &[&[f64]], regs: &mut Vec<f64>) {
        let size = self.slots.next_power_of_two().max(64);
        if regs.len() < size {
            regs.resize(size, 0.0);
        }
        let mut k = 0;
        for p in parts {
            let take = p.len().min(self.n_vars - k);
            regs[k..k + take].copy_from_slice(&p[..take]);
            k += take;
        }
        regs[self.n_vars..self.n_vars + self.consts.len()].copy_from_slice(&self.consts);
        match size {
            64 => self.run::<64>(regs),
            128 => self.run::<128>(regs),
            256 => self.run::<256>(regs),
            512 => self.run::<512>(regs),
            1024 => self.run::<1024>(regs),
            2048 => self.run::<2048>(regs),
            _ => self.run_slice(regs),
        }
    }

    /// The interpreter on the first `LEN` registers (`LEN` a power of two, at least the
    /// number of slots).
    fn run<const LEN: usize>(&self, regs: &mut [f64]) {
        let regs: &mut [f64; LEN] = (&mut regs[..LEN]).try_into().expect("LEN registers");
        self.run_on(regs);
    }

    /// The interpreter for large programs (checked indexing).
    fn run_slice(&self, regs: &mut [f64]) {
        self.run_on(regs);
    }

    /// Run the instructions: each writes the next slot (a [`Ins::SinCos`] the next two).
    #[inline(always)]
    fn run_on<R: Regs + ?Sized>(&self, regs: &mut R) {
        let mut k = self.n_vars + self.consts.len();
        for ins in &self.code {
            let r = |i: u32| regs.get(i as usize);
            let v = match *ins {
                Ins::Add(a, b) => r(a) + r(b),
                Ins::Sub(a, b) => r(a) - r(b),
                Ins::Mul(a, b) => r(a) * r(b),
                Ins::Div(a, b) => r(a) / r(b),
                Ins::Neg(a) => -r(a),
                Ins::Sq(a) => r(a) * r(a),
                Ins::Powi(a, n) => r(a).powi(n),
                Ins::Pow(a, b) => r(a).powf(r(b)),
                Ins::Sin(a) => r(a).sin(),
                Ins::Cos(a) => r(a).cos(),
                Ins::SinCos(a) => {
                    let (s, c) = r(a).sin_cos();
                    regs.set(k, s);
                    k += 1;
                    c
                }
                Ins::Sqrt(a) => r(a).sqrt(),
                Ins::Func(f, a) => f.apply(&r(a)),
                Ins::Atan2(a, b) => r(a).atan2(r(b)),
                Ins::Cmp(op, a, b) => f64::from(u8::from(op.holds(r(a), r(b)))),
                Ins::If(c, a, b) => select(r(c), r(a), r(b)),
                Ins::MulMul(a, b, c) => (r(a) * r(b)) * r(c),
                Ins::AddAdd(a, b, c) => (r(a) + r(b)) + r(c),
                Ins::MulAdd(a, b, c) => (r(a) * r(b)) + r(c),
                Ins::SqAdd(a, c) => (r(a) * r(a)) + r(c),
                Ins::MulSub(a, b, c) => (r(a) * r(b)) - r(c),
                Ins::RSubMul(c, a, b) => r(c) - (r(a) * r(b)),
                Ins::MulDiv(a, b, c) => (r(a) * r(b)) / r(c),
                Ins::RDivMul(c, a, b) => r(c) / (r(a) * r(b)),
                Ins::SubMul(a, b, c) => (r(a) - r(b)) * r(c),
            };
            regs.set(k, v);
            k += 1;
        }
    }
}

/// A register file: a fixed-size array indexed modulo its (power-of-two) length, which no
/// valid slot reaches, so that no index is bounds-checked; or a checked slice.
trait Regs {
    fn get(&self, i: usize) -> f64;
    fn set(&mut self, i: usize, v: f64);
}

impl<const LEN: usize> Regs for [f64; LEN] {
    #[inline(always)]
    fn get(&self, i: usize) -> f64 {
        self[i & (LEN - 1)]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, v: f64) {
        self[i & (LEN - 1)] = v;
    }
}

impl Regs for [f64] {
    #[inline(always)]
    fn get(&self, i: usize) -> f64 {
        self[i]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, v: f64) {
        self[i] = v;
    }
}

/// `if(c, a, b)` over `f64`: NaN for a NaN condition, as [`crate::scalar::Scalar::select`].
#[inline]
fn select(c: f64, a: f64, b: f64) -> f64 {
    if c.is_nan() {
        f64::NAN
    } else if c != 0.0 {
        a
    } else {
        b
    }
}

#[cfg(test)]
mod tests {
    use std::hint::black_box;

    use crate::expr::{CmpOp, Expr, Func, Tape};

    fn samples(n: usize) -> Vec<f64> {
        let mut s = 0x9e37_79b9_7f4a_7c15_u64;
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                f64::from_bits(s)
            })
            .collect()
    }

    /// A random expression graph over 4 variables (shared sub-expressions, every operation).
    fn random_graph(seed: u64, size: usize) -> Vec<Expr> {
        let mut rng = crate::rng::Rng::new(seed, 0x7461_7065);
        let mut pool: Vec<Expr> = (0..4).map(Expr::var).collect();
        pool.push(Expr::cst(0.5));
        pool.push(Expr::cst(-2.0));
        let f = [
            Func::Sin,
            Func::Cos,
            Func::Sqrt,
            Func::Exp,
            Func::Atan,
            Func::Abs,
        ];
        for _ in 0..size {
            let mut idx = |n: usize| (rng.range(0.0, n as f64) as usize).min(n - 1);
            let (a, b, c) = (
                pool[idx(pool.len())].clone(),
                pool[idx(pool.len())].clone(),
                pool[idx(pool.len())].clone(),
            );
            let (kind, func) = (idx(14), f[idx(f.len())]);
            let e = match kind {
                0 => Expr::add(a, b),
                1 => Expr::sub(a, b),
                2 => Expr::mul(a, b),
                3 => Expr::div(a, b),
                4 => Expr::neg(a),
                5 => Expr::powi(a, 2),
                6 => Expr::powi(a, 3),
                7 => Expr::func(func, a),
                8 => Expr::atan2(a, b),
                9 => Expr::cmp(CmpOp::Gt, a, b),
                10 => Expr::if_(a, b, c),
                11 => Expr::pow(Expr::func(Func::Abs, a), b),
                12 => Expr::sub(Expr::func(Func::Cos, a.clone()), Expr::func(Func::Sin, a)),
                _ => Expr::add(Expr::mul(a.clone(), b), a),
            };
            pool.push(e);
        }
        pool[pool.len() - 8..].to_vec()
    }

    /// The `f64` program gives the bits of the generic evaluation (one register per tape
    /// operation) on random graphs: fusion, sin/cos pairs and the register layout change no
    /// result.
    #[test]
    fn program_matches_generic_tape_bitwise() {
        let mut seen = String::new();
        for seed in 0..200 {
            let tape = Tape::compile(&random_graph(seed, 60));
            seen += &format!("{tape:?}");
            let mut rng = crate::rng::Rng::new(seed, 1);
            let (mut regs, mut out) = (Vec::new(), vec![0.0; tape.n_outputs()]);
            for _ in 0..20 {
                let x: Vec<f64> = (0..4).map(|_| rng.range(-3.0, 3.0)).collect();
                let want = tape.eval::<f64>(&x);
                tape.eval_f64(&x, &mut regs, &mut out);
                for (w, g) in want.iter().zip(&out) {
                    assert!(
                        w.to_bits() == g.to_bits() || (w.is_nan() && g.is_nan()),
                        "seed {seed}: {w:e} vs {g:e}"
                    );
                }
            }
        }
        for ins in [
            "SinCos", "MulMul", "AddAdd", "MulAdd", "SqAdd", "MulSub", "RSubMul", "MulDiv",
            "RDivMul", "SubMul",
        ] {
            assert!(seen.contains(ins), "no {ins} in the random programs");
        }
    }

    /// `sin_cos` (which the compiler may turn into one `sincos` call) gives the bits of `sin`
    /// and `cos` called apart, over every range of arguments.
    #[test]
    fn sin_cos_is_sin_and_cos() {
        let mut v = samples(20_000);
        v.extend(
            samples(20_000)
                .iter()
                .map(|x| (x.to_bits() % 2_000_001) as f64 * 1e-3 - 1e3),
        );
        v.extend([0.0, -0.0, 1e-310, 1e300, f64::INFINITY, f64::NAN]);
        for x in v {
            let (s, c) = black_box(x).sin_cos();
            let (s1, c1) = (black_box(x).sin(), black_box(x).cos());
            let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
            assert!(same(s, s1) && same(c, c1), "{x:e}");
        }
    }

    /// The square instruction gives the bits of `powi(x, 2)` (including signed zeros,
    /// subnormals, infinities, NaN).
    #[test]
    fn square_is_powi_2() {
        let mut v = vec![
            0.0,
            -0.0,
            f64::MIN_POSITIVE,
            5e-324,
            1e154,
            1.5e154,
            -3.0,
            f64::INFINITY,
        ];
        v.extend(samples(10_000));
        for x in v {
            let (a, b) = (x * x, black_box(x).powi(black_box(2)));
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "{x:e}"
            );
        }
    }
}
