//! A typed program as register code for the CPU engines: each node an instruction on a
//! register of numbers or of conditions, registers reused once their value is dead. It runs on
//! any `Num` (the reference engine's float, the SIMD engine's lanes) over a chunk of link
//! memories at once: one tight pass per instruction over the chunk, so the decoding is paid
//! once per chunk rather than once per link, and nothing is allocated once the registers
//! exist. A constant operand (a number, `eps`, `dt`, `du`) is folded into its instruction
//! and a `not` into the comparison it negates: the same operations on the same values, fewer
//! passes over the registers.

use super::check::{Bin, Cmp, Node, Un};
use crate::model::num::Num;
use crate::model::params::Consts;
use crate::model::real::Real;

/// Link memories run together (a block of 10 robots: its ~150 lost links in two chunks; a
/// register of 16 lanes of f32 is 8 KiB).
pub const CHUNK: usize = 128;

/// A number an instruction reads: a register, or a constant of the run.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Arg {
    Reg(usize),
    /// |register|: only as a comparison's left operand, a constant on its right.
    Abs(usize),
    Lit(f64),
    Eps,
    Dt,
    Du,
}

impl Arg {
    #[inline(always)]
    fn constant<R: Real, T: Num<R>>(self, k: &Consts<R>) -> Option<T> {
        match self {
            Arg::Reg(_) | Arg::Abs(_) => None,
            Arg::Lit(x) => Some(T::c(x)),
            Arg::Eps => Some(T::splat(k.eps)),
            Arg::Dt => Some(T::splat(k.dt)),
            Arg::Du => Some(T::splat(k.spacing)),
        }
    }
}

/// One instruction; `dst` is a register of numbers, or of conditions for `Cmp`, `And`, `Or`
/// and `Not`. A destination is never one of its instruction's operand registers.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Op {
    /// A number into a register (a constant that is a select's arm or the value).
    Set {
        dst: usize,
        x: Arg,
    },
    Un {
        dst: usize,
        f: Un,
        a: usize,
    },
    Bin {
        dst: usize,
        f: Bin,
        a: Arg,
        b: Arg,
    },
    /// `a f b`, negated where `not`, and-ed with condition register `and`; `f` is `Lt`,
    /// `Le` or `Eq` (`normal`).
    Cmp {
        dst: usize,
        f: Cmp,
        a: Arg,
        b: Arg,
        not: bool,
        and: usize,
    },
    And {
        dst: usize,
        a: usize,
        b: usize,
    },
    Or {
        dst: usize,
        a: usize,
        b: usize,
    },
    Not {
        dst: usize,
        a: usize,
    },
    Select {
        dst: usize,
        m: usize,
        a: usize,
        b: usize,
    },
}

/// A program compiled for the CPU.
#[derive(Clone, Debug, PartialEq)]
pub struct Code {
    /// The samples read, (history slot, register): loaded in one pass before the ops.
    samples: Vec<(usize, usize)>,
    ops: Vec<Op>,
    numbers: usize,
    conditions: usize,
    /// The condition register that holds `true`.
    all: usize,
    result: usize,
}

/// The registers of a chunk: item v of register r at `numbers[r][v]`.
#[derive(Clone)]
pub struct Registers<T, M> {
    numbers: Vec<[T; CHUNK]>,
    conditions: Vec<[M; CHUNK]>,
}

impl<T, M> Default for Registers<T, M> {
    fn default() -> Self {
        Registers { numbers: Vec::new(), conditions: Vec::new() }
    }
}

/// Hands out registers of one file; one is free again after its value's last reader.
#[derive(Default)]
struct File {
    free: Vec<usize>,
    count: usize,
}

impl File {
    fn take(&mut self) -> usize {
        self.free.pop().unwrap_or_else(|| {
            self.count += 1;
            self.count - 1
        })
    }
}

impl Code {
    /// Lowers the nodes: constants folded into their readers, some nodes computed inside
    /// their only reader's instruction (below), registers allocated.
    pub fn new(nodes: &[Node]) -> Code {
        let result = nodes.len() - 1;
        let constant = |i: usize| match nodes[i] {
            Node::Lit(x) => Some(Arg::Lit(x)),
            Node::Eps => Some(Arg::Eps),
            Node::Dt => Some(Arg::Dt),
            Node::Du => Some(Arg::Du),
            _ => None,
        };
        let mut readers = vec![0usize; nodes.len()];
        for n in nodes {
            for a in n.operands() {
                readers[a] += 1;
            }
        }
        // Computed inside its only reader: a comparison read by a `not` (negated there); a
        // comparison, or such a `not`, read by an `and` (and-ed there with the other operand);
        // `abs(x)` compared with a constant on its right (the guard `abs(x) < eps`).
        let mut absorbed = vec![false; nodes.len()];
        for i in 0..nodes.len() {
            match nodes[i] {
                Node::Not(c) if matches!(nodes[c], Node::Cmp(..)) && readers[c] == 1 => absorbed[c] = true,
                Node::And(a, b) => {
                    let cmp_like = |x: usize| {
                        readers[x] == 1
                            && (matches!(nodes[x], Node::Cmp(..)) || matches!(nodes[x], Node::Not(c) if absorbed[c]))
                    };
                    if cmp_like(b) {
                        absorbed[b] = true;
                    } else if cmp_like(a) {
                        absorbed[a] = true;
                    }
                }
                Node::Cmp(f, a, b) => {
                    let (_, l, r, _) = normal(f, a, b);
                    if matches!(nodes[l], Node::Un(Un::Abs, _)) && readers[l] == 1 && constant(r).is_some() {
                        absorbed[l] = true;
                    }
                }
                _ => {}
            }
        }
        // A constant gets a register only where an instruction other than a `Bin` or `Cmp`
        // reads it (a select's arm, `-1`), or it is the value.
        let whole = |i: usize| {
            i == result
                || nodes.iter().any(|m| !matches!(m, Node::Bin(..) | Node::Cmp(..)) && m.operands().contains(&i))
        };
        let owns = |i: usize| if constant(i).is_some() { whole(i) } else { !absorbed[i] };
        let reads: Vec<Vec<usize>> = (0..nodes.len()).map(|i| registers_read(nodes, i, &absorbed, &owns)).collect();
        let mut last = vec![0usize; nodes.len()];
        for i in (0..nodes.len()).filter(|&i| owns(i)) {
            for &a in &reads[i] {
                last[a] = i;
            }
        }
        let mut files = [File::default(), File::default()];
        // Condition register 0 holds `true`: what a comparison that ands nothing ands.
        let all = files[1].take();
        let mut reg = vec![usize::MAX; nodes.len()];
        let (mut samples, mut ops) = (Vec::new(), Vec::with_capacity(nodes.len()));
        for i in (0..nodes.len()).filter(|&i| owns(i)) {
            let dst = files[nodes[i].is_condition() as usize].take();
            reg[i] = dst;
            let arg = |a: usize| constant(a).unwrap_or(Arg::Reg(reg[a]));
            // Comparison c (negated where `not`), and-ed with condition register `and`.
            let cmp = |c: usize, not: bool, and: usize| {
                let Node::Cmp(f, a, b) = nodes[c] else { unreachable!("a comparison") };
                let (f, l, r, flip) = normal(f, a, b);
                let l = match nodes[l] {
                    Node::Un(Un::Abs, x) if absorbed[l] => Arg::Abs(reg[x]),
                    _ => arg(l),
                };
                Op::Cmp { dst, f, a: l, b: arg(r), not: not != flip, and }
            };
            let cmp_like = |x: usize, and: usize| match nodes[x] {
                Node::Not(c) => cmp(c, true, and),
                _ => cmp(x, false, and),
            };
            ops.push(match nodes[i] {
                Node::Lit(_) | Node::Eps | Node::Dt | Node::Du => Op::Set { dst, x: arg(i) },
                Node::Sample(slot) => {
                    // The checker puts the samples first: no register is freed before them.
                    samples.push((slot, dst));
                    continue;
                }
                Node::Un(f, a) => Op::Un { dst, f, a: reg[a] },
                Node::Bin(f, a, b) => Op::Bin { dst, f, a: arg(a), b: arg(b) },
                Node::Cmp(..) => cmp(i, false, all),
                Node::Not(c) if absorbed[c] => cmp(c, true, all),
                Node::Not(c) => Op::Not { dst, a: reg[c] },
                Node::And(a, b) if absorbed[b] => cmp_like(b, reg[a]),
                Node::And(a, b) if absorbed[a] => cmp_like(a, reg[b]),
                Node::And(a, b) => Op::And { dst, a: reg[a], b: reg[b] },
                Node::Or(a, b) => Op::Or { dst, a: reg[a], b: reg[b] },
                Node::Select(m, a, b) => Op::Select { dst, m: reg[m], a: reg[a], b: reg[b] },
            });
            // Operands read for the last time free their registers, after the destination is
            // taken: a destination is never an operand.
            for &a in &reads[i] {
                let file = &mut files[nodes[a].is_condition() as usize];
                if last[a] == i && !file.free.contains(&reg[a]) {
                    file.free.push(reg[a]);
                }
            }
        }
        Code { samples, ops, numbers: files[0].count, conditions: files[1].count, all, result: reg[result] }
    }

    /// The program's value for items 0..n (n ≤ CHUNK), item v's history being `history(v)`:
    /// the first n values of the result register.
    #[inline(always)]
    pub fn run<'r, 'h, R: Real, T: Num<R> + 'h>(
        &self,
        regs: &'r mut Registers<T, T::Mask>,
        n: usize,
        history: impl Fn(usize) -> &'h [T; 4],
        k: &Consts<R>,
    ) -> &'r [T] {
        assert!(n <= CHUNK);
        if regs.numbers.len() < self.numbers || regs.conditions.len() < self.conditions {
            regs.numbers.resize(self.numbers, [T::zero(); CHUNK]);
            regs.conditions.resize(self.conditions, [T::mask(false); CHUNK]);
        }
        let (x, m) = (&mut regs.numbers, &mut regs.conditions);
        m[self.all][..n].fill(T::mask(true));
        // Item by item: each memory is read once for all its samples.
        #[allow(clippy::needless_range_loop)]
        for v in 0..n {
            let h = history(v);
            for &(slot, dst) in &self.samples {
                x[dst][v] = h[slot];
            }
        }
        for op in &self.ops {
            match *op {
                Op::Set { dst, x: c } => x[dst][..n].fill(c.constant(k).expect("a constant")),
                Op::Un { dst, f, a } => {
                    let [o, a] = x.get_disjoint_mut([dst, a]).expect("registers apart");
                    match f {
                        Un::Neg => map1(o, a, n, |y| -y),
                        Un::Abs => map1(o, a, n, |y| y.abs()),
                        Un::Sqrt => map1(o, a, n, |y| y.sqrt()),
                        Un::Exp => map1(o, a, n, |y| y.exp()),
                        Un::Ln => map1(o, a, n, |y| y.ln()),
                    }
                }
                Op::Bin { dst, f, a, b } => match f {
                    Bin::Add => numbers(x, dst, a, b, n, k, |p, q| p + q),
                    Bin::Sub => numbers(x, dst, a, b, n, k, |p, q| p - q),
                    Bin::Mul => numbers(x, dst, a, b, n, k, |p, q| p * q),
                    Bin::Div => numbers(x, dst, a, b, n, k, |p, q| p / q),
                    Bin::Min => numbers(x, dst, a, b, n, k, |p, q| p.min(q)),
                    Bin::Max => numbers(x, dst, a, b, n, k, |p, q| p.max(q)),
                },
                Op::Cmp { dst, f, a, b, not, and } => {
                    let [o, w] = m.get_disjoint_mut([dst, and]).expect("registers apart");
                    let w = &*w;
                    match (f, not) {
                        (Cmp::Lt, false) => compare(o, w, x, a, b, n, k, |p, q| p.lt(q)),
                        (Cmp::Le, false) => compare(o, w, x, a, b, n, k, |p, q| p.le(q)),
                        (Cmp::Eq, false) => compare(o, w, x, a, b, n, k, |p, q| p.eq(q)),
                        (Cmp::Lt, true) => compare(o, w, x, a, b, n, k, |p, q| !p.lt(q)),
                        (Cmp::Le, true) => compare(o, w, x, a, b, n, k, |p, q| !p.le(q)),
                        (Cmp::Eq, true) => compare(o, w, x, a, b, n, k, |p, q| !p.eq(q)),
                        (Cmp::Gt | Cmp::Ge | Cmp::Ne, _) => unreachable!("`normal` rewrites {f:?}"),
                    }
                }
                Op::And { dst, a, b } => map2(m, dst, a, b, n, |p, q| p & q),
                Op::Or { dst, a, b } => map2(m, dst, a, b, n, |p, q| p | q),
                Op::Not { dst, a } => {
                    let [o, a] = m.get_disjoint_mut([dst, a]).expect("registers apart");
                    map1(o, a, n, |p| !p);
                }
                Op::Select { dst, m: w, a, b } => {
                    let w = &m[w];
                    if a == b {
                        let [o, a] = x.get_disjoint_mut([dst, a]).expect("registers apart");
                        o[..n].copy_from_slice(&a[..n]);
                    } else {
                        let [o, a, b] = x.get_disjoint_mut([dst, a, b]).expect("registers apart");
                        for (((o, &w), &a), &b) in o[..n].iter_mut().zip(&w[..n]).zip(&a[..n]).zip(&b[..n]) {
                            *o = T::select(w, a, b);
                        }
                    }
                }
            }
        }
        &regs.numbers[self.result][..n]
    }
}

/// A comparison as `Lt`, `Le` or `Eq` on (perhaps swapped) operands, and whether to negate
/// it: `a > b` is `b < a`, `a != b` is `not (a == b)`, the same bits.
fn normal<A>(f: Cmp, a: A, b: A) -> (Cmp, A, A, bool) {
    match f {
        Cmp::Gt => (Cmp::Lt, b, a, false),
        Cmp::Ge => (Cmp::Le, b, a, false),
        Cmp::Ne => (Cmp::Eq, a, b, true),
        _ => (f, a, b, false),
    }
}

/// The nodes with registers that node i's instruction reads: its operands, through those
/// computed inside it.
fn registers_read(nodes: &[Node], i: usize, absorbed: &[bool], owns: &dyn Fn(usize) -> bool) -> Vec<usize> {
    let mut out = Vec::new();
    for a in nodes[i].operands() {
        if absorbed[a] {
            out.extend(registers_read(nodes, a, absorbed, owns));
        } else if owns(a) {
            out.push(a);
        }
    }
    out
}

#[inline(always)]
fn map1<T: Copy>(o: &mut [T; CHUNK], a: &[T; CHUNK], n: usize, f: impl Fn(T) -> T) {
    for (o, &a) in o[..n].iter_mut().zip(&a[..n]) {
        *o = f(a);
    }
}

/// `o[v] = f(a[v], b[v])` over one file's registers (a and b may be one register).
#[inline(always)]
fn map2<T: Copy>(r: &mut [[T; CHUNK]], dst: usize, a: usize, b: usize, n: usize, f: impl Fn(T, T) -> T) {
    if a == b {
        let [o, a] = r.get_disjoint_mut([dst, a]).expect("registers apart");
        for (o, &a) in o[..n].iter_mut().zip(&a[..n]) {
            *o = f(a, a);
        }
    } else {
        let [o, a, b] = r.get_disjoint_mut([dst, a, b]).expect("registers apart");
        for ((o, &a), &b) in o[..n].iter_mut().zip(&a[..n]).zip(&b[..n]) {
            *o = f(a, b);
        }
    }
}

/// A number instruction: each operand a register or a constant.
#[inline(always)]
fn numbers<R: Real, T: Num<R>>(
    x: &mut [[T; CHUNK]],
    dst: usize,
    a: Arg,
    b: Arg,
    n: usize,
    k: &Consts<R>,
    f: impl Fn(T, T) -> T,
) {
    match (a, b) {
        (Arg::Reg(a), Arg::Reg(b)) => map2(x, dst, a, b, n, f),
        (Arg::Reg(a), c) => {
            let c = c.constant(k).expect("a constant");
            let [o, a] = x.get_disjoint_mut([dst, a]).expect("registers apart");
            map1(o, a, n, |p| f(p, c));
        }
        (c, Arg::Reg(b)) => {
            let c = c.constant(k).expect("a constant");
            let [o, b] = x.get_disjoint_mut([dst, b]).expect("registers apart");
            map1(o, b, n, |q| f(c, q));
        }
        (c, d) => x[dst][..n].fill(f(c.constant(k).expect("a constant"), d.constant(k).expect("a constant"))),
    }
}

/// A comparison into a condition register, and-ed with `w`; each operand a register, a
/// constant, or (left) the absolute value of a register.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn compare<R: Real, T: Num<R>>(
    o: &mut [T::Mask; CHUNK],
    w: &[T::Mask; CHUNK],
    x: &[[T; CHUNK]],
    a: Arg,
    b: Arg,
    n: usize,
    k: &Consts<R>,
    f: impl Fn(T, T) -> T::Mask,
) {
    let out = o[..n].iter_mut().zip(&w[..n]);
    match (a, b) {
        (Arg::Reg(a), Arg::Reg(b)) => {
            for (((o, &w), &p), &q) in out.zip(&x[a][..n]).zip(&x[b][..n]) {
                *o = f(p, q) & w;
            }
        }
        (Arg::Reg(a), c) => {
            let c = c.constant(k).expect("a constant");
            for ((o, &w), &p) in out.zip(&x[a][..n]) {
                *o = f(p, c) & w;
            }
        }
        (Arg::Abs(a), c) => {
            let c = c.constant(k).expect("a constant on the right of an absolute value");
            for ((o, &w), &p) in out.zip(&x[a][..n]) {
                *o = f(p.abs(), c) & w;
            }
        }
        (c, Arg::Reg(b)) => {
            let c = c.constant(k).expect("a constant");
            for ((o, &w), &q) in out.zip(&x[b][..n]) {
                *o = f(c, q) & w;
            }
        }
        (c, d) => {
            let v = f(c.constant(k).expect("a constant"), d.constant(k).expect("a constant"));
            for (o, &w) in out {
                *o = v & w;
            }
        }
    }
}
