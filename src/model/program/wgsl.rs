//! A typed program as a WGSL function, `user_program(h, eps)`, one `let` per node in the
//! nodes' order, an `if` a `select`: the GPU computes what `eval` computes, in the same order.

use super::check::{Bin, Cmp, Node, Un};
use std::fmt::Write;

/// An f32 as WGSL reads it back exactly: a hexadecimal literal, or its bits where it is not
/// normal.
pub fn f32_literal(x: f32) -> String {
    if x.is_normal() {
        let bits = x.to_bits();
        let sign = if x < 0.0 { "-" } else { "" };
        format!("{sign}0x1.{:06x}p{}f", (bits & 0x7f_ffff) << 1, ((bits >> 23) & 0xff) as i32 - 127)
    } else {
        format!("bitcast<f32>({:#010x}u)", x.to_bits())
    }
}

/// The function's text; `P.dt` and `P.spacing` are the run's dt and d_u.
pub fn function(nodes: &[Node]) -> String {
    let mut f = String::from("fn user_program(h: array<f32, 4>, eps: f32) -> f32 {\n");
    for (i, n) in nodes.iter().enumerate() {
        let v = |a: usize| format!("v{a}");
        let e = match *n {
            Node::Lit(x) => f32_literal(x as f32),
            Node::Sample(s) => format!("h[{s}]"),
            Node::Eps => "eps".into(),
            Node::Dt => "P.dt".into(),
            Node::Du => "P.spacing".into(),
            Node::Un(f, a) => match f {
                Un::Neg => format!("-{}", v(a)),
                Un::Abs => format!("abs({})", v(a)),
                Un::Sqrt => format!("sqrt({})", v(a)),
                Un::Exp => format!("exp({})", v(a)),
                Un::Ln => format!("log({})", v(a)),
            },
            Node::Bin(f, a, b) => match f {
                Bin::Add => format!("{} + {}", v(a), v(b)),
                Bin::Sub => format!("{} - {}", v(a), v(b)),
                Bin::Mul => format!("{} * {}", v(a), v(b)),
                Bin::Div => format!("{} / {}", v(a), v(b)),
                Bin::Min => format!("min({}, {})", v(a), v(b)),
                Bin::Max => format!("max({}, {})", v(a), v(b)),
            },
            Node::Cmp(f, a, b) => {
                let op = match f {
                    Cmp::Lt => "<",
                    Cmp::Le => "<=",
                    Cmp::Gt => ">",
                    Cmp::Ge => ">=",
                    Cmp::Eq => "==",
                    Cmp::Ne => "!=",
                };
                format!("{} {op} {}", v(a), v(b))
            }
            Node::And(a, b) => format!("{} & {}", v(a), v(b)),
            Node::Or(a, b) => format!("{} | {}", v(a), v(b)),
            Node::Not(a) => format!("!{}", v(a)),
            Node::Select(c, a, b) => format!("select({}, {}, {})", v(b), v(a), v(c)),
        };
        let _ = writeln!(f, "    let v{i} = {e};");
    }
    let _ = writeln!(f, "    return v{};\n}}", nodes.len() - 1);
    f
}
