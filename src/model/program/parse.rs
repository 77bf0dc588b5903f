//! The grammar of a scheme's program (docs/schemes.md), on winnow: the text into an untyped
//! tree whose every node keeps its byte span, for `check` to type and to point errors at.

use super::check::Cmp;
use super::ProgramError;
use std::ops::Range;
use winnow::combinator::{alt, cut_err, delimited, opt, preceded, repeat, separated};
use winnow::error::{ContextError, ErrMode, StrContext, StrContextValue};
use winnow::prelude::*;
use winnow::stream::Stateful;
use winnow::token::{one_of, take_till, take_while};

/// Nesting of parentheses, calls and `if`s a program may have.
pub const MAX_DEPTH: u32 = 64;

/// Words a name may not be.
pub const KEYWORDS: [&str; 7] = ["let", "if", "then", "else", "and", "or", "not"];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnOp {
    Neg,
    Not,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Cmp(Cmp),
    And,
    Or,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Ast {
    Num(f64),
    Name(String),
    Call(String, Vec<Expr>),
    Unary(UnOp, Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    If(Box<Expr>, Box<Expr>, Box<Expr>),
}

/// A node and the bytes of the program it was read from.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub ast: Ast,
    pub span: Range<usize>,
}

/// `let name = value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Let {
    pub name: String,
    pub span: Range<usize>,
    pub value: Expr,
}

/// A whole program: its `let`s in order, then the expression it returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Parsed {
    pub lets: Vec<Let>,
    pub body: Expr,
}

/// The parser's state: the program's length (a span is its length less what is left), the
/// nesting so far, and the parentheses open (inside them a new line does not end a line).
#[derive(Clone, Copy, Debug)]
struct State {
    len: usize,
    depth: u32,
    brackets: u32,
}

type In<'a> = Stateful<&'a str, State>;
type Res<T> = ModalResult<T>;

fn at(i: &In) -> usize {
    i.state.len - i.input.len()
}

fn expected(what: &'static str) -> StrContext {
    StrContext::Expected(StrContextValue::Description(what))
}

/// A failure that no other branch may take back, saying what was expected here.
fn fail_at<T>(what: &'static str) -> Res<T> {
    let mut e = ContextError::new();
    e.push(expected(what));
    Err(ErrMode::Cut(e))
}

/// Spaces, tabs, newlines and `#` comments.
fn ws(i: &mut In) -> Res<()> {
    repeat(0.., alt((take_while(1.., [' ', '\t', '\r', '\n']).void(), ('#', take_till(0.., '\n')).void())))
        .parse_next(i)
}

/// The same without newlines: what may stand between a `let` and the newline that ends it.
fn inline_ws(i: &mut In) -> Res<()> {
    repeat(0.., alt((take_while(1.., [' ', '\t', '\r']).void(), ('#', take_till(0.., '\n')).void()))).parse_next(i)
}

fn word<'a>(i: &mut In<'a>) -> Res<&'a str> {
    (
        one_of(|c: char| c.is_ascii_alphabetic() || c == '_'),
        take_while(0.., |c: char| c.is_ascii_alphanumeric() || c == '_'),
    )
        .take()
        .parse_next(i)
}

/// A keyword, after whitespace, as a whole word.
fn kw<'a>(k: &'static str) -> impl Parser<In<'a>, (), ErrMode<ContextError>> {
    move |i: &mut In<'a>| preceded(ws, word.verify(move |w: &str| w == k)).void().parse_next(i)
}

/// A symbol after whitespace.
fn sym<'a>(s: &'static str) -> impl Parser<In<'a>, (), ErrMode<ContextError>> {
    move |i: &mut In<'a>| preceded(ws, s).void().parse_next(i)
}

/// A name (not a keyword) and its span.
fn name(i: &mut In) -> Res<(String, Range<usize>)> {
    ws(i)?;
    let start = at(i);
    let w = word.verify(|w: &str| !KEYWORDS.contains(&w)).parse_next(i)?;
    Ok((w.to_string(), start..at(i)))
}

fn number(i: &mut In) -> Res<Expr> {
    ws(i)?;
    let start = at(i);
    let digits = |i: &mut In| take_while(1.., |c: char| c.is_ascii_digit()).void().parse_next(i);
    let exponent =
        (one_of(['e', 'E']), opt(one_of(['+', '-'])), cut_err(digits).context(expected("digits of the exponent")));
    let text =
        (digits, opt(('.', take_while(0.., |c: char| c.is_ascii_digit()))), opt(exponent)).take().parse_next(i)?;
    // Digits, a point and an exponent are always an f64 (perhaps ±inf: `check` refuses it).
    let x: f64 = text.parse().expect("digits are a number");
    Ok(Expr { ast: Ast::Num(x), span: start..at(i) })
}

/// An expression one level deeper: the nesting limit is checked here.
fn nested(i: &mut In) -> Res<Expr> {
    i.state.depth += 1;
    if i.state.depth > MAX_DEPTH {
        return fail_at("at most 64 levels of nesting (parentheses, calls and ifs)");
    }
    let e = expr(i);
    i.state.depth -= 1;
    e
}

/// An expression in parentheses or a call's arguments: new lines are spaces there.
fn bracketed(i: &mut In) -> Res<Expr> {
    i.state.brackets += 1;
    let e = nested(i);
    i.state.brackets -= 1;
    e
}

/// Whether the next token is on a later line, outside any parentheses: a line (a `let`, the
/// program's value) ends there, so an operator there starts no continuation.
fn line_ends(i: &In) -> Res<bool> {
    if i.state.brackets > 0 {
        return Ok(false);
    }
    let mut probe = *i;
    ws(&mut probe)?;
    Ok(i.input[..i.input.len() - probe.input.len()].contains('\n'))
}

fn if_expr(i: &mut In) -> Res<Expr> {
    ws(i)?;
    let start = at(i);
    kw("if").parse_next(i)?;
    let c = cut_err(nested).context(expected("a condition after `if`")).parse_next(i)?;
    cut_err(kw("then")).context(expected("`then`")).parse_next(i)?;
    let a = cut_err(nested).context(expected("an expression after `then`")).parse_next(i)?;
    cut_err(kw("else")).context(expected("`else` (an `if` has both arms)")).parse_next(i)?;
    let b = cut_err(nested).context(expected("an expression after `else`")).parse_next(i)?;
    Ok(Expr { ast: Ast::If(Box::new(c), Box::new(a), Box::new(b)), span: start..at(i) })
}

/// A name, or a call `name(args)`.
fn name_or_call(i: &mut In) -> Res<Expr> {
    let (n, span) = name(i)?;
    // A call's `(` follows its name directly: `x2\n(x1)` is two expressions.
    let args = opt(preceded(
        "(",
        cut_err((separated(0.., bracketed, sym(",")), sym(")")))
            .context(expected("arguments separated by `,` and a closing `)`")),
    ))
    .parse_next(i)?;
    Ok(match args {
        Some((args, ())) => Expr { ast: Ast::Call(n, args), span: span.start..at(i) },
        None => Expr { ast: Ast::Name(n), span },
    })
}

fn atom(i: &mut In) -> Res<Expr> {
    let paren = delimited(sym("("), cut_err(bracketed), cut_err(sym(")")).context(expected("`)`")));
    alt((number, if_expr, name_or_call, paren)).context(expected("a number, a name, a call, `(` or `if`")).parse_next(i)
}

/// Prefix operators, iteratively (a long run of them cannot exhaust the stack), then `next`.
fn prefixed(i: &mut In, op: UnOp, token: &'static str, next: fn(&mut In) -> Res<Expr>) -> Res<Expr> {
    let mut starts = Vec::new();
    loop {
        ws(i)?;
        let start = at(i);
        let found = match op {
            UnOp::Neg => opt(sym(token)).parse_next(i)?,
            UnOp::Not => opt(kw(token)).parse_next(i)?,
        };
        match found {
            Some(()) => starts.push(start),
            None => break,
        }
    }
    let mut e = next(i)?;
    for start in starts.into_iter().rev() {
        e = Expr { span: start..e.span.end, ast: Ast::Unary(op, Box::new(e)) };
    }
    Ok(e)
}

fn negated(i: &mut In) -> Res<Expr> {
    prefixed(i, UnOp::Neg, "-", atom)
}

/// Left-associative binary operators over `next`.
fn left(i: &mut In, ops: &[(&'static str, BinOp)], next: fn(&mut In) -> Res<Expr>) -> Res<Expr> {
    let mut e = next(i)?;
    loop {
        if line_ends(i)? {
            return Ok(e);
        }
        let mut found = None;
        for &(t, op) in ops {
            if opt(token(t)).parse_next(i)?.is_some() {
                found = Some(op);
                break;
            }
        }
        let Some(op) = found else { return Ok(e) };
        let r = cut_err(next).context(expected("an operand after the operator")).parse_next(i)?;
        e = Expr { span: e.span.start..r.span.end, ast: Ast::Binary(op, Box::new(e), Box::new(r)) };
    }
}

/// An operator: a word operator as a whole word, a symbol not the first half of a longer one.
fn token<'a>(t: &'static str) -> impl Parser<In<'a>, (), ErrMode<ContextError>> {
    move |i: &mut In<'a>| {
        if t.chars().all(|c| c.is_ascii_alphabetic()) {
            kw(t).parse_next(i)
        } else {
            sym(t).parse_next(i)
        }
    }
}

fn product(i: &mut In) -> Res<Expr> {
    left(i, &[("*", BinOp::Mul), ("/", BinOp::Div)], negated)
}

fn sum(i: &mut In) -> Res<Expr> {
    left(i, &[("+", BinOp::Add), ("-", BinOp::Sub)], product)
}

fn comparison(i: &mut In) -> Res<Expr> {
    // Two-character operators first: `<=` is not `<` then `=`.
    let ops = [
        ("<=", BinOp::Cmp(Cmp::Le)),
        (">=", BinOp::Cmp(Cmp::Ge)),
        ("==", BinOp::Cmp(Cmp::Eq)),
        ("!=", BinOp::Cmp(Cmp::Ne)),
        ("<", BinOp::Cmp(Cmp::Lt)),
        (">", BinOp::Cmp(Cmp::Gt)),
    ];
    left(i, &ops, sum)
}

fn negation(i: &mut In) -> Res<Expr> {
    prefixed(i, UnOp::Not, "not", comparison)
}

fn conjunction(i: &mut In) -> Res<Expr> {
    left(i, &[("and", BinOp::And)], negation)
}

fn expr(i: &mut In) -> Res<Expr> {
    left(i, &[("or", BinOp::Or)], conjunction)
}

fn let_line(i: &mut In) -> Res<Let> {
    kw("let").parse_next(i)?;
    let (name, span) = cut_err(name).context(expected("a name after `let`")).parse_next(i)?;
    cut_err(sym("=")).context(expected("`=` after the name")).parse_next(i)?;
    let value = cut_err(expr).context(expected("an expression after `=`")).parse_next(i)?;
    inline_ws(i)?;
    cut_err(alt((";", "\n"))).context(expected("an operator, or `;` or a new line to end the `let`")).parse_next(i)?;
    Ok(Let { name, span, value })
}

fn program(i: &mut In) -> Res<Parsed> {
    let lets: Vec<Let> = repeat(0.., preceded(ws, let_line)).parse_next(i)?;
    let body = cut_err(expr).context(expected("an expression (the program's value)")).parse_next(i)?;
    (ws, opt(";"), ws).parse_next(i)?;
    if !i.input.is_empty() {
        return fail_at("an operator or the end of the program");
    }
    Ok(Parsed { lets, body })
}

/// Parses a whole program.
pub fn parse(src: &str) -> Result<Parsed, ProgramError> {
    let mut i = In { input: src, state: State { len: src.len(), depth: 0, brackets: 0 } };
    program(&mut i).map_err(|e| {
        let offset = at(&i);
        let what: Vec<String> = match e.into_inner() {
            Ok(ctx) => ctx
                .context()
                .filter_map(|c| match c {
                    StrContext::Expected(v) => Some(v.to_string()),
                    _ => None,
                })
                .collect(),
            Err(_) => Vec::new(),
        };
        let what = what.first().cloned().unwrap_or_else(|| "an expression".into());
        let found = match src[offset..].chars().next() {
            None => "the end of the program".to_string(),
            Some('\n') => "a new line".to_string(),
            Some(c) => format!(
                "`{}`",
                src[offset..].split_whitespace().next().map_or(c.to_string(), |w| w.chars().take(12).collect())
            ),
        };
        ProgramError::new(offset..offset + 1, format!("expected {what}, found {found}"))
    })
}
