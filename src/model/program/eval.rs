//! A typed program as register code for the CPU engines: each node an instruction on a
//! register of numbers or of conditions, registers reused once their value is dead. It runs on
//! any `Num` (the reference engine's float, the SIMD engine's lanes) over a chunk of link
//! memories at once: one pass per instruction over the chunk, so the decoding is paid once per
//! chunk rather than once per link, and nothing is allocated once the registers exist.

use super::check::{Bin, Cmp, Node, Un};
use crate::model::num::Num;
use crate::model::params::Consts;
use crate::model::real::Real;

/// Link memories run together: the registers of a chunk stay in the first-level cache.
pub const CHUNK: usize = 64;

/// One instruction: the node, its operands and its destination being registers (of numbers,
/// or of conditions for a comparison, `and`, `or`, `not` and a select's first operand).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Op {
    dst: usize,
    node: Node,
}

/// A program compiled for the CPU.
#[derive(Clone, Debug, PartialEq)]
pub struct Code {
    ops: Vec<Op>,
    numbers: usize,
    conditions: usize,
    result: usize,
}

/// The registers of a chunk: register r of item v at r·CHUNK + v.
#[derive(Clone)]
pub struct Registers<T, M> {
    numbers: Vec<T>,
    conditions: Vec<M>,
}

impl<T, M> Default for Registers<T, M> {
    fn default() -> Self {
        Registers { numbers: Vec::new(), conditions: Vec::new() }
    }
}

impl Code {
    /// Allocates registers: a value's register is free again after its last reader.
    pub fn new(nodes: &[Node]) -> Code {
        let mut last = vec![0; nodes.len()];
        for (i, n) in nodes.iter().enumerate() {
            for a in n.operands() {
                last[a] = i;
            }
        }
        let mut free: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
        let mut count = [0usize; 2];
        let mut reg = vec![0usize; nodes.len()];
        let mut ops = Vec::with_capacity(nodes.len());
        for (i, n) in nodes.iter().enumerate() {
            // Operands dying here give their registers back first: an instruction reads an
            // item's operands before it writes its result.
            for a in n.operands() {
                if last[a] == i {
                    let file = nodes[a].is_condition() as usize;
                    if !free[file].contains(&reg[a]) {
                        free[file].push(reg[a]);
                    }
                }
            }
            let file = n.is_condition() as usize;
            reg[i] = free[file].pop().unwrap_or_else(|| {
                count[file] += 1;
                count[file] - 1
            });
            let r = |a: usize| reg[a];
            let node = match *n {
                Node::Un(f, a) => Node::Un(f, r(a)),
                Node::Not(a) => Node::Not(r(a)),
                Node::Bin(f, a, b) => Node::Bin(f, r(a), r(b)),
                Node::Cmp(f, a, b) => Node::Cmp(f, r(a), r(b)),
                Node::And(a, b) => Node::And(r(a), r(b)),
                Node::Or(a, b) => Node::Or(r(a), r(b)),
                Node::Select(c, a, b) => Node::Select(r(c), r(a), r(b)),
                leaf => leaf,
            };
            ops.push(Op { dst: reg[i], node });
        }
        let result = *reg.last().expect("a program has a value");
        Code { ops, numbers: count[0], conditions: count[1], result }
    }

    /// The program's value for items 0..n (n ≤ CHUNK), item v's history slot s being
    /// `sample(s, v)`: the first n values of the result register.
    #[inline(always)]
    pub fn run<'r, R: Real, T: Num<R>>(
        &self,
        regs: &'r mut Registers<T, T::Mask>,
        n: usize,
        sample: impl Fn(usize, usize) -> T,
        k: &Consts<R>,
    ) -> &'r [T] {
        debug_assert!(n <= CHUNK);
        let (c, zero) = (CHUNK, T::zero());
        if regs.numbers.len() < self.numbers * c || regs.conditions.len() < self.conditions * c {
            regs.numbers.resize(self.numbers * c, zero);
            regs.conditions.resize(self.conditions * c, T::mask(false));
        }
        let (x, m) = (&mut regs.numbers, &mut regs.conditions);
        for op in &self.ops {
            let d = op.dst * c;
            match op.node {
                Node::Lit(v) => x[d..d + n].fill(T::c(v)),
                Node::Eps => x[d..d + n].fill(T::splat(k.eps)),
                Node::Dt => x[d..d + n].fill(T::splat(k.dt)),
                Node::Du => x[d..d + n].fill(T::splat(k.spacing)),
                Node::Sample(s) => {
                    for v in 0..n {
                        x[d + v] = sample(s, v);
                    }
                }
                Node::Un(f, a) => {
                    let a = a * c;
                    for v in 0..n {
                        let y = x[a + v];
                        x[d + v] = match f {
                            Un::Neg => -y,
                            Un::Abs => y.abs(),
                            Un::Sqrt => y.sqrt(),
                            Un::Exp => y.exp(),
                            Un::Ln => y.ln(),
                        };
                    }
                }
                Node::Bin(f, a, b) => {
                    let (a, b) = (a * c, b * c);
                    match f {
                        Bin::Add => each2(x, d, a, b, n, |p, q| p + q),
                        Bin::Sub => each2(x, d, a, b, n, |p, q| p - q),
                        Bin::Mul => each2(x, d, a, b, n, |p, q| p * q),
                        Bin::Div => each2(x, d, a, b, n, |p, q| p / q),
                        Bin::Min => each2(x, d, a, b, n, |p, q| p.min(q)),
                        Bin::Max => each2(x, d, a, b, n, |p, q| p.max(q)),
                    }
                }
                Node::Cmp(f, a, b) => {
                    let (a, b) = (a * c, b * c);
                    for v in 0..n {
                        let (p, q) = (x[a + v], x[b + v]);
                        m[d + v] = match f {
                            Cmp::Lt => p.lt(q),
                            Cmp::Le => p.le(q),
                            Cmp::Gt => q.lt(p),
                            Cmp::Ge => q.le(p),
                            Cmp::Eq => p.eq(q),
                            Cmp::Ne => !p.eq(q),
                        };
                    }
                }
                Node::And(a, b) => each2(m, d, a * c, b * c, n, |p, q| p & q),
                Node::Or(a, b) => each2(m, d, a * c, b * c, n, |p, q| p | q),
                Node::Not(a) => {
                    for v in 0..n {
                        m[d + v] = !m[a * c + v];
                    }
                }
                Node::Select(w, a, b) => {
                    let (w, a, b) = (w * c, a * c, b * c);
                    for v in 0..n {
                        x[d + v] = T::select(m[w + v], x[a + v], x[b + v]);
                    }
                }
            }
        }
        &regs.numbers[self.result * c..self.result * c + n]
    }
}

/// `r[d + v] = f(r[a + v], r[b + v])` for v < n.
#[inline(always)]
fn each2<T: Copy>(r: &mut [T], d: usize, a: usize, b: usize, n: usize, f: impl Fn(T, T) -> T) {
    for v in 0..n {
        r[d + v] = f(r[a + v], r[b + v]);
    }
}
