//! The parsed tree typed and flattened: every name resolved, numbers and conditions kept
//! apart, and the program written as a list of nodes (each reads only earlier ones) that the
//! CPU code (`eval`) and the WGSL (`wgsl`) are both generated from.

use super::parse::{Ast, BinOp, Expr, Parsed, UnOp, KEYWORDS};
use super::ProgramError;
use std::collections::HashMap;
use std::ops::Range;

/// A function of one number.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Un {
    Neg,
    Abs,
    Sqrt,
    Exp,
    Ln,
}

/// A function of two numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bin {
    Add,
    Sub,
    Mul,
    Div,
    Min,
    Max,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

/// One value of the program; operands are indices of earlier nodes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Node {
    Lit(f64),
    /// x0 .. x3: the history's slot.
    Sample(usize),
    Eps,
    Dt,
    Du,
    Un(Un, usize),
    Bin(Bin, usize, usize),
    /// A comparison: a condition.
    Cmp(Cmp, usize, usize),
    And(usize, usize),
    Or(usize, usize),
    Not(usize),
    /// `if c then a else b`: both computed, one kept.
    Select(usize, usize, usize),
}

impl Node {
    /// Whether the node is a condition (else a number).
    pub fn is_condition(&self) -> bool {
        matches!(self, Node::Cmp(..) | Node::And(..) | Node::Or(..) | Node::Not(..))
    }

    /// The nodes it reads.
    pub fn operands(&self) -> Vec<usize> {
        match *self {
            Node::Lit(_) | Node::Sample(_) | Node::Eps | Node::Dt | Node::Du => vec![],
            Node::Un(_, a) | Node::Not(a) => vec![a],
            Node::Bin(_, a, b) | Node::Cmp(_, a, b) | Node::And(a, b) | Node::Or(a, b) => vec![a, b],
            Node::Select(c, a, b) => vec![c, a, b],
        }
    }
}

/// The functions a program may call, with their argument counts.
pub const FUNCTIONS: [(&str, usize); 6] = [("abs", 1), ("sqrt", 1), ("exp", 1), ("ln", 1), ("min", 2), ("max", 2)];

/// The names every program has besides the samples.
pub const CONSTANTS: [&str; 3] = ["eps", "dt", "du"];

/// A typed program: its nodes (only those its value depends on), the last being its value.
#[derive(Clone, Debug, PartialEq)]
pub struct Nodes {
    pub nodes: Vec<Node>,
}

struct Checker {
    needs: usize,
    nodes: Vec<Node>,
    /// Every name in scope: its node and, for a `let`, where it was bound.
    names: HashMap<String, (usize, Option<Range<usize>>)>,
}

fn sample_name(slot: usize) -> String {
    format!("x{slot}")
}

impl Checker {
    fn push(&mut self, n: Node) -> usize {
        self.nodes.push(n);
        self.nodes.len() - 1
    }

    fn names_in_scope(&self) -> String {
        let mut v: Vec<&String> = self.names.keys().collect();
        v.sort_by_key(|n| (self.names[*n].1.is_some(), self.names[*n].0, n.to_string()));
        v.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
    }

    /// A node that must be a number.
    fn number(&mut self, e: &Expr) -> Result<usize, ProgramError> {
        let n = self.value(e)?;
        if self.nodes[n].is_condition() {
            return Err(ProgramError::new(e.span.clone(), "expected a number here, found a condition".into()));
        }
        Ok(n)
    }

    /// A node that must be a condition.
    fn condition(&mut self, e: &Expr) -> Result<usize, ProgramError> {
        let n = self.value(e)?;
        if !self.nodes[n].is_condition() {
            return Err(ProgramError::new(
                e.span.clone(),
                "expected a condition here (a comparison, `and`, `or` or `not`), found a number".into(),
            ));
        }
        Ok(n)
    }

    fn value(&mut self, e: &Expr) -> Result<usize, ProgramError> {
        let node = match &e.ast {
            Ast::Num(x) => {
                if !x.is_finite() {
                    return Err(ProgramError::new(e.span.clone(), "this number is beyond the float range".into()));
                }
                Node::Lit(*x)
            }
            Ast::Name(n) => return self.name(n, e),
            Ast::Call(f, args) => {
                let Some(&(_, count)) = FUNCTIONS.iter().find(|(name, _)| name == f) else {
                    let what = if self.names.contains_key(f) {
                        format!("{f} is a value, not a function")
                    } else {
                        format!("unknown function {f}")
                    };
                    let all: Vec<&str> = FUNCTIONS.iter().map(|f| f.0).collect();
                    return Err(ProgramError::new(e.span.clone(), format!("{what}; functions: {}", all.join(", "))));
                };
                if args.len() != count {
                    let s = if count == 1 { "" } else { "s" };
                    return Err(ProgramError::new(
                        e.span.clone(),
                        format!("{f} takes {count} argument{s}, got {}", args.len()),
                    ));
                }
                let a = self.number(&args[0])?;
                match f.as_str() {
                    "abs" => Node::Un(Un::Abs, a),
                    "sqrt" => Node::Un(Un::Sqrt, a),
                    "exp" => Node::Un(Un::Exp, a),
                    "ln" => Node::Un(Un::Ln, a),
                    "min" => Node::Bin(Bin::Min, a, self.number(&args[1])?),
                    "max" => Node::Bin(Bin::Max, a, self.number(&args[1])?),
                    _ => unreachable!("FUNCTIONS lists {f}"),
                }
            }
            Ast::Unary(UnOp::Neg, a) => Node::Un(Un::Neg, self.number(a)?),
            Ast::Unary(UnOp::Not, a) => Node::Not(self.condition(a)?),
            Ast::Binary(op, a, b) => match op {
                BinOp::And | BinOp::Or => {
                    let (a, b) = (self.condition(a)?, self.condition(b)?);
                    if *op == BinOp::And {
                        Node::And(a, b)
                    } else {
                        Node::Or(a, b)
                    }
                }
                _ => {
                    let (a, b) = (self.number(a)?, self.number(b)?);
                    match op {
                        BinOp::Add => Node::Bin(Bin::Add, a, b),
                        BinOp::Sub => Node::Bin(Bin::Sub, a, b),
                        BinOp::Mul => Node::Bin(Bin::Mul, a, b),
                        BinOp::Div => Node::Bin(Bin::Div, a, b),
                        BinOp::Cmp(f) => Node::Cmp(*f, a, b),
                        BinOp::And | BinOp::Or => unreachable!("conditions above"),
                    }
                }
            },
            Ast::If(c, a, b) => {
                let c = self.condition(c)?;
                Node::Select(c, self.number(a)?, self.number(b)?)
            }
        };
        Ok(self.push(node))
    }

    fn name(&mut self, n: &str, e: &Expr) -> Result<usize, ProgramError> {
        if let Some(&(node, _)) = self.names.get(n) {
            return Ok(node);
        }
        let slot = n.strip_prefix('x').and_then(|d| d.parse::<usize>().ok()).filter(|&s| s < 4 && n.len() == 2);
        let what = match slot {
            Some(s) => format!(
                "{n} is not in memory: with needs = {} a program reads {} (needs = {} reads {n})",
                self.needs,
                (4 - self.needs..4).map(sample_name).collect::<Vec<_>>().join(", "),
                4 - s
            ),
            None if FUNCTIONS.iter().any(|f| f.0 == n) => format!("{n} is a function: call it as {n}(…)"),
            None => format!("unknown name {n}; names here: {}", self.names_in_scope()),
        };
        Err(ProgramError::new(e.span.clone(), what))
    }
}

/// Types a parsed program that reads the newest `needs` samples.
pub fn check(p: &Parsed, needs: usize) -> Result<Nodes, ProgramError> {
    let mut c = Checker { needs, nodes: Vec::new(), names: HashMap::new() };
    for slot in 4 - needs..4 {
        let n = c.push(Node::Sample(slot));
        c.names.insert(sample_name(slot), (n, None));
    }
    for (name, node) in CONSTANTS.iter().zip([Node::Eps, Node::Dt, Node::Du]) {
        let n = c.push(node);
        c.names.insert(name.to_string(), (n, None));
    }
    for l in &p.lets {
        let builtin = (0..4).map(sample_name).any(|s| s == l.name)
            || CONSTANTS.contains(&l.name.as_str())
            || FUNCTIONS.iter().any(|f| f.0 == l.name);
        if builtin {
            return Err(ProgramError::new(
                l.span.clone(),
                format!("{} is a built-in name: a `let` needs another", l.name),
            ));
        }
        debug_assert!(!KEYWORDS.contains(&l.name.as_str()), "the parser refuses keywords");
        if let Some((_, Some(first))) = c.names.get(&l.name) {
            return Err(ProgramError::new(
                l.span.clone(),
                format!("{} is already bound (at byte {}): a program binds each name once", l.name, first.start + 1),
            ));
        }
        let v = c.value(&l.value)?;
        c.names.insert(l.name.clone(), (v, Some(l.span.clone())));
    }
    let body = c.number(&p.body)?;
    Ok(Nodes { nodes: live(&c.nodes, body) })
}

/// The nodes `result` depends on, renumbered in order, `result` last.
fn live(nodes: &[Node], result: usize) -> Vec<Node> {
    let mut used = vec![false; nodes.len()];
    used[result] = true;
    for i in (0..=result).rev() {
        if used[i] {
            for a in nodes[i].operands() {
                used[a] = true;
            }
        }
    }
    let mut index = vec![usize::MAX; nodes.len()];
    let mut out = Vec::new();
    for (i, n) in nodes.iter().enumerate().take(result + 1) {
        if !used[i] {
            continue;
        }
        let r = |a: usize| index[a];
        out.push(match *n {
            Node::Un(f, a) => Node::Un(f, r(a)),
            Node::Not(a) => Node::Not(r(a)),
            Node::Bin(f, a, b) => Node::Bin(f, r(a), r(b)),
            Node::Cmp(f, a, b) => Node::Cmp(f, r(a), r(b)),
            Node::And(a, b) => Node::And(r(a), r(b)),
            Node::Or(a, b) => Node::Or(r(a), r(b)),
            Node::Select(c, a, b) => Node::Select(r(c), r(a), r(b)),
            leaf => leaf,
        });
        index[i] = out.len() - 1;
    }
    out
}
