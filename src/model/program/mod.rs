//! A scheme of the user's own: its prediction written as a small program in the experiment
//! file (docs/schemes.md). `parse` reads the text, `check` types it into a list of nodes,
//! `eval` compiles those into register code for the CPU engines and `wgsl` into a WGSL
//! function for the GPU's. Evaluated as written: left to right, no reassociation or fused
//! multiply-add, both arms of an `if` computed and one kept; so a program written in a
//! built-in scheme's order of operations gives that scheme's bytes.

pub mod check;
pub mod eval;
pub mod parse;
pub mod wgsl;

use std::ops::Range;

/// The longest program, in bytes.
pub const MAX_BYTES: usize = 4096;

/// What is wrong with a program, and where (a byte range of its text).
#[derive(Clone, Debug, PartialEq)]
pub struct ProgramError {
    pub span: Range<usize>,
    pub message: String,
}

impl ProgramError {
    pub fn new(span: Range<usize>, message: String) -> Self {
        ProgramError { span, message }
    }

    /// "line L, column C: MESSAGE", and the line of `src` with a caret under the place.
    pub fn render(&self, src: &str) -> (String, String) {
        // Spans are bytes; a place inside a character (a limit cut through one) is its start.
        let floor = |mut i: usize| {
            i = i.min(src.len());
            while !src.is_char_boundary(i) {
                i -= 1;
            }
            i
        };
        let start = floor(self.span.start);
        let line_start = src[..start].rfind('\n').map_or(0, |p| p + 1);
        let line_end = src[start..].find('\n').map_or(src.len(), |p| start + p);
        let line = src[..start].matches('\n').count() + 1;
        let column = src[line_start..start].chars().count() + 1;
        let text = &src[line_start..line_end];
        let end = floor(self.span.end.min(line_end)).max(start);
        // At least one caret: under the character the error points at.
        let width = src[start..end].chars().count();
        let caret = format!("{}{}", " ".repeat(column - 1), "^".repeat(width.max(1)));
        (format!("line {line}, column {column}: {}", self.message), format!("    {text}\n    {caret}"))
    }
}

/// A compiled program: its source, the samples it reads, its nodes, and its CPU code.
#[derive(Clone, Debug, PartialEq)]
pub struct Program {
    pub source: String,
    pub needs: usize,
    pub nodes: check::Nodes,
    pub code: eval::Code,
}

impl Program {
    /// Reads, types and compiles a program that reads the newest `needs` (1 to 4) samples.
    pub fn compile(source: &str, needs: usize) -> Result<Program, ProgramError> {
        assert!((1..=4).contains(&needs), "needs is checked before the program");
        if source.len() > MAX_BYTES {
            return Err(ProgramError::new(
                MAX_BYTES..MAX_BYTES + 1,
                format!("the program is {} bytes, over the limit of {MAX_BYTES}", source.len()),
            ));
        }
        let parsed = parse::parse(source)?;
        let nodes = check::check(&parsed, needs)?;
        let code = eval::Code::new(&nodes.nodes);
        Ok(Program { source: source.to_string(), needs, nodes, code })
    }

    /// The WGSL function `user_program(h, eps)`.
    pub fn wgsl(&self) -> String {
        wgsl::function(&self.nodes.nodes)
    }
}
