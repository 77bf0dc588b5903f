//! The WGSL program: a header generated from the Rust declarations (so no code, constant or
//! struct is written twice), then the files of `shaders/`, one per concern.

use crate::model::channel::{flags, Chain, ChannelModel};
use crate::model::params::{Consts, Frame};
use crate::model::plan::Plan;
use crate::model::program::wgsl::f32_literal;
use crate::model::program::Program;
use crate::model::rng;
use crate::model::scheme::Scheme;
use std::fmt::Write;

/// Declares a struct the host shares with the shaders: the Rust struct (`repr(C)`, `Pod`), its
/// WGSL declaration, and its fields' offsets and sizes for the layout test. Fields are u32,
/// f32 or arrays of them, so the WGSL storage layout is the C layout.
macro_rules! shared_struct {
    ($(#[$m:meta])* pub struct $name:ident { $( $(#[$fm:meta])* $field:ident: $ty:ty, )* }) => {
        $(#[$m])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
        pub struct $name { $( $(#[$fm])* pub $field: $ty, )* }

        impl $name {
            /// The WGSL declaration of the struct.
            pub fn wgsl() -> String {
                let mut s = format!("struct {} {{\n", stringify!($name));
                $( let _ = writeln!(s, "    {}: {},", stringify!($field), wgsl_type(stringify!($ty))); )*
                s + "}\n"
            }

            /// (name, byte offset, byte size) of every field, in declaration order.
            pub fn fields() -> Vec<(&'static str, usize, usize)> {
                vec![$( (stringify!($field), std::mem::offset_of!($name, $field), std::mem::size_of::<$ty>()), )*]
            }
        }
    };
}

/// `u32`, `f32` or `[f32; 3]` as WGSL spells it.
fn wgsl_type(rust: &str) -> String {
    match rust.strip_prefix('[').and_then(|r| r.strip_suffix(']')).and_then(|r| r.split_once(';')) {
        Some((elem, len)) => format!("array<{}, {}>", elem.trim(), len.trim()),
        None => rust.to_string(),
    }
}

shared_struct! {
    /// The run's constants and what one dispatch does, in a storage buffer (`P` in the shaders).
    pub struct Params {
        steps: u32,
        frame: u32,
        /// Trials of the chunk (T) and the global index of its first.
        trials: u32,
        trial_base: u32,
        key0: u32,
        key1: u32,
        /// Workgroups per run (G trials each), workgroups of this dispatch, and the rows a
        /// dispatch beyond 65 535 workgroups is folded into (`swarm`'s first lines).
        groups: u32,
        workgroups: u32,
        dispatch_width: u32,
        /// Run of this dispatch's first workgroup: 0 the ideal twin, 1 + c cell c.
        run_base: u32,
        /// Steps step..step_end of this dispatch (step_end = steps + 1 ends the run).
        step: u32,
        step_end: u32,
        /// Invocations of all runs: the stride of a word in `save`.
        save_stride: u32,
        probe_cases: u32,
        /// Channel and swarm extensions: the channel model's code (`ChannelModel::code`), the
        /// conceal horizon (u32::MAX: none), a finite range (0 or 1).
        channel: u32,
        horizon: u32,
        has_range: u32,
        spacing: f32,
        eps: f32,
        gain_radial: f32,
        gain_tangential: f32,
        apex: f32,
        min_sep_sq: f32,
        init_side: f32,
        diverge_limit: f32,
        range: f32,
        noise: f32,
        ekf_beta0: f32,
        ekf_q: [f32; 3],
        ekf_r: f32,
        ekf_p0: [f32; 3],
        kfcv_q: f32,
        kfcv_r: f32,
        kfcv_p0: [f32; 2],
        /// T, the step (s): a user scheme's `dt`.
        dt: f32,
    }
}

pub fn frame_code(f: Frame) -> u32 {
    match f {
        Frame::Relative => 0,
        Frame::Global => 1,
    }
}

impl Params {
    /// The constants of `plan`, a plan of one point (MODEL.md §1–3, from `Consts`); dispatch
    /// fields are zero.
    pub fn new(plan: &Plan) -> Params {
        let point = &plan.points[0];
        let swarm = &point.swarm;
        let k = Consts::<f32>::new(swarm);
        Params {
            steps: swarm.steps as u32,
            frame: frame_code(swarm.frame),
            key0: plan.key[0],
            key1: plan.key[1],
            channel: point.channel.model.code(),
            horizon: swarm.conceal_horizon.unwrap_or(u32::MAX),
            has_range: k.range.is_some() as u32,
            spacing: k.spacing,
            eps: k.eps,
            gain_radial: k.gain_radial,
            gain_tangential: k.gain_tangential,
            apex: k.apex,
            min_sep_sq: k.min_sep_sq,
            init_side: k.init_side,
            diverge_limit: k.diverge_limit,
            range: k.range.unwrap_or(0.0),
            noise: point.channel.noise as f32,
            ekf_beta0: k.ekf_beta0,
            ekf_q: k.ekf_q,
            ekf_r: k.ekf_r,
            ekf_p0: k.ekf_p0,
            kfcv_q: k.kfcv_q,
            kfcv_r: k.kfcv_r,
            kfcv_p0: k.kfcv_p0,
            dt: k.dt,
            ..Params::default()
        }
    }
}

/// A storage buffer of the shaders: its variable, binding and whether the shader only reads it.
#[derive(Clone, Copy, Debug)]
pub struct Binding {
    pub var: &'static str,
    pub index: u32,
    pub read_only: bool,
}

const fn binding(var: &'static str, index: u32, read_only: bool) -> Binding {
    Binding { var, index, read_only }
}

/// The bindings of the swarm kernel (group 0) and of the probes, declared once: the layout and
/// bind groups (`engine::gpu::run`, `probe`) read them, and tests/shader.rs holds them to
/// naga's reflection of the WGSL.
pub const BINDINGS: [Binding; 9] = [
    binding("P", 0, true),
    binding("cells", 1, true),
    binding("state", 2, false),
    binding("start", 3, true),
    binding("ideal", 4, false),
    binding("series", 5, false),
    binding("save", 6, false),
    binding("probe_in", 9, true),
    binding("probe_out", 10, false),
];

/// The binding of the shaders' variable `var`.
pub fn binding_of(var: &str) -> u32 {
    BINDINGS.iter().find(|b| b.var == var).map(|b| b.index).unwrap_or_else(|| panic!("no binding {var}"))
}

/// What a swarm program is compiled for: N robots, G trials per workgroup, and the scheme of
/// its lossy runs (a constant: every branch on the scheme folds away, which made the kernel
/// 2.2× faster on llvmpipe than reading the scheme per cell).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Shape {
    pub robots: u32,
    pub trials_per_group: u32,
    pub scheme: Scheme,
}

/// Words `save` holds per invocation: position, the pending counts, then per link its flags
/// and both coordinates' memories.
pub fn save_words(robots: u32) -> u32 {
    4 + robots * link_save_words() as u32
}

/// Words `save` holds per link of an invocation: its flags, then coordinate c's memory word f
/// at 1 + c·MEM_WORDS + f.
pub fn link_save_words() -> usize {
    1 + 2 * Scheme::max_memory_words()
}

/// The header: scheme codes and everything derived from the scheme registry, the algorithm's
/// constants, and the `Params` struct.
pub fn header(shape: Shape) -> String {
    let mut h = String::from("// Generated by src/engine/gpu/shader.rs from the Rust declarations.\n");
    let _ = writeln!(h, "const N: u32 = {}u;\nconst G: u32 = {}u;", shape.robots, shape.trials_per_group);
    let _ = writeln!(h, "const SCHEME: u32 = {}u;", shape.scheme.code());
    // The built-ins, and the program's own scheme where it is a user's (`SCHEME_USER`).
    let ident = |s: Scheme| match s {
        Scheme::Builtin(_) => format!("SCHEME_{}", s.name().replace('-', "").to_uppercase()),
        Scheme::User(_) => "SCHEME_USER".to_string(),
    };
    let schemes: Vec<Scheme> = Scheme::ALL.into_iter().chain(shape.scheme.program().map(|_| shape.scheme)).collect();
    for &s in &schemes {
        let _ = writeln!(h, "const {}: u32 = {}u;", ident(s), s.code());
    }
    if let Some(p) = shape.scheme.program() {
        h += &p.wgsl();
    }
    let _ = writeln!(h, "const MEM_WORDS: u32 = {}u;", Scheme::max_memory_words());
    // A function of the scheme code: one case (a statement) per scheme that has an arm, then
    // `default`.
    let switch = |signature: &str, guard: &str, arm: &dyn Fn(Scheme) -> Option<String>, default: &str| {
        let cases = schemes.iter().filter_map(|&s| Some((ident(s), arm(s)?)));
        wgsl_switch(signature, guard, "scheme", cases, default)
    };
    h += &switch("scheme_needs(scheme: u32) -> u32", "", &|s| Some(format!("return {}u;", s.needs())), "return 1u;");
    h += &switch(
        "is_filter(scheme: u32) -> bool",
        "",
        &|s| s.is_filter().then(|| "return true;".to_string()),
        "return false;",
    );
    // model::scheme::predict_history.
    h += &switch(
        "predict_history(scheme: u32, h: array<f32, 4>, len: u32, eps: f32) -> f32",
        "    if (len < scheme_needs(scheme)) {\n        return h[3];\n    }\n",
        &|s| s.wgsl_prediction().map(|p| format!("return {p};")),
        "return h[3];",
    );
    // LinkMemory::start: a filter's `PREFIX_first`, else a history holding x.
    h += &switch(
        "memory_start(scheme: u32, x: f32) -> Mem",
        "",
        &|s| s.wgsl_filter().map(|f| format!("return {f}_first(x);")),
        "var m: Mem;\n            m.w[3] = x;\n            return m;",
    );
    // The steps of conceal::Filter (`filter_advance` in shaders/conceal.wgsl).
    h += &switch(
        "filter_predict(scheme: u32, m: ptr<function, Mem>)",
        "",
        &|s| s.wgsl_filter().map(|f| format!("{f}_predict(m);")),
        "",
    );
    h += &switch(
        "filter_update(scheme: u32, m: ptr<function, Mem>, x: f32)",
        "",
        &|s| s.wgsl_filter().map(|f| format!("{f}_update(m, x);")),
        "",
    );
    let _ = writeln!(h, "const FRAME_RELATIVE: u32 = {}u;", frame_code(Frame::Relative));
    let _ = writeln!(h, "const FRAME_GLOBAL: u32 = {}u;", frame_code(Frame::Global));
    for (name, v) in [
        ("PHILOX_M0", rng::PHILOX_M0),
        ("PHILOX_M1", rng::PHILOX_M1),
        ("PHILOX_W0", rng::PHILOX_W0),
        ("PHILOX_W1", rng::PHILOX_W1),
        ("NOISE_STREAM_C3", rng::NOISE_STREAM_C3),
    ] {
        let _ = writeln!(h, "const {name}: u32 = {v:#010x}u;");
    }
    // The noise's constants and series (model::rng::noise_pair), as exact f32 bits.
    let f = |x: f64| f32_literal(x as f32);
    for (name, v) in [
        ("SQRT_2", std::f64::consts::SQRT_2),
        ("LN_2", std::f64::consts::LN_2),
        ("TURN_STEP", std::f64::consts::TAU / 16_777_216.0),
    ] {
        let _ = writeln!(h, "const {name}: f32 = {};", f(v));
    }
    for (name, c) in [("ln", &rng::LN_SERIES[..]), ("sin", &rng::SIN_SERIES[..]), ("cos", &rng::COS_SERIES[..])] {
        // c₀ + x(c₁ + x(…)), innermost first, as model::rng::horner.
        let (last, rest) = c.split_last().expect("coefficients");
        let body = rest.iter().rev().fold(f(*last), |acc, &k| format!("({acc}) * x + {}", f(k)));
        let _ = writeln!(h, "fn {name}_series(x: f32) -> f32 {{\n    return {body};\n}}");
    }
    h + &channel_code() + &memory_word_code() + &save_code() + &Params::wgsl()
}

/// `fn SIGNATURE { GUARD switch ON { case LABEL: { BODY } … default: { DEFAULT } } }`: the
/// header's functions of a scheme or channel model code.
fn wgsl_switch(
    signature: &str,
    guard: &str,
    on: &str,
    cases: impl IntoIterator<Item = (String, String)>,
    default: &str,
) -> String {
    let mut f = format!("fn {signature} {{\n{guard}    switch {on} {{\n");
    for (label, body) in cases {
        let _ = writeln!(f, "        case {label}: {{ {body} }}");
    }
    f + &format!("        default: {{ {default} }}\n    }}\n}}\n")
}

/// The link flags' layout (`model::channel::flags`) and every channel model's chain
/// (`ChannelModel::CHAINS`) written out: `channel_next`, the state a link moves to from `state`
/// on `bits` (a cell's threshold slot k is `cell.t[k]`), `chain_loses`, whether a state loses
/// the packet, and `chain_remembers`, whether the chain keeps a state at all.
fn channel_code() -> String {
    let mut s = String::new();
    for (name, v) in flags::ALL {
        let _ = writeln!(s, "const {name}: u32 = {v}u;");
    }
    let by_model = |signature: &str, arm: &dyn Fn(&Chain) -> String, default: &str| {
        let cases = ChannelModel::CHAINS.iter().enumerate().map(|(code, c)| (format!("{code}u"), arm(c)));
        wgsl_switch(signature, "", "P.channel", cases, default)
    };
    let next = |c: &Chain| {
        let mut body = String::new();
        for (state, row) in c.rows.iter().enumerate() {
            // A chain of one row moves by it from every state.
            let guard = if c.remembers() { format!("if (state == {state}u) ") } else { String::new() };
            let cuts: String =
                row.cuts.iter().map(|&(slot, to)| format!("if (bits < cell.t[{slot}]) {{ return {to}u; }} ")).collect();
            let _ = write!(body, "{guard}{{ {cuts}return {}u; }} ", row.otherwise);
        }
        body + "return 0u;"
    };
    s += &by_model("channel_next(cell: Cell, state: u32, bits: u32) -> u32", &next, "return 0u;");
    let losing = |c: &Chain| c.losing.iter().map(|s| format!("state == {s}u")).collect::<Vec<_>>().join(" || ");
    s += &by_model("chain_loses(state: u32) -> bool", &|c| format!("return {};", losing(c)), "return false;");
    s += &by_model("chain_remembers() -> bool", &|c| format!("return {};", c.remembers()), "return false;");
    s
}

/// `mem_is_finite`, every word of a memory written out: llvmpipe counts every loop iteration
/// of an invocation against one limit, so the shaders avoid loops over words.
fn memory_word_code() -> String {
    let checks: Vec<String> = (0..Scheme::max_memory_words()).map(|f| format!("is_finite(w[{f}])")).collect();
    format!(
        "fn mem_is_finite(m: ptr<function, Mem>) -> bool {{\n    let w = (*m).w;\n    return {};\n}}\n",
        checks.join(" && ")
    )
}

/// `load_robot` and `save_robot` of shaders/swarm.wgsl, `save_words` words per invocation,
/// word k at k·P.save_stride + g; the words of a link written out (one loop over links).
fn save_code() -> String {
    let words = Scheme::max_memory_words();
    let mut load = String::from(
        "fn load_robot(g: u32, counts: ptr<function, Counts>) -> vec2<f32> {\n    let d = P.save_stride;\n    let me = vec2<f32>(bitcast<f32>(save[g]), bitcast<f32>(save[d + g]));\n    let c = save[3u * d + g];\n    *counts = Counts(bitcast<f32>(save[2u * d + g]), c & 0xffffu, (c >> 16u) & 0x7fffu, (c & NOT_FINITE) == 0u);\n    for (var j = 0u; j < N; j++) {\n        let at = (4u + j * LINK_WORDS) * d + g;\n        flags[j] = save[at];\n",
    );
    let mut store = String::from(
        "fn save_robot(g: u32, me: vec2<f32>, counts: Counts) {\n    let d = P.save_stride;\n    save[g] = bitcast<u32>(me.x);\n    save[d + g] = bitcast<u32>(me.y);\n    save[2u * d + g] = bitcast<u32>(counts.err);\n    save[3u * d + g] = bitcast<u32>(pack_counts(counts));\n    for (var j = 0u; j < N; j++) {\n        let at = (4u + j * LINK_WORDS) * d + g;\n        save[at] = flags[j];\n",
    );
    for c in 0..2 {
        for f in 0..words {
            let k = 1 + c * words + f;
            let _ = writeln!(load, "        mem[2u * j + {c}u].w[{f}] = bitcast<f32>(save[at + {k}u * d]);");
            let _ = writeln!(store, "        save[at + {k}u * d] = bitcast<u32>(mem[2u * j + {c}u].w[{f}]);");
        }
    }
    format!("const LINK_WORDS: u32 = {}u;\n{load}    }}\n    return me;\n}}\n{store}    }}\n}}\n", link_save_words())
}

/// Validates a user program's WGSL function (naga, as wgpu would), before any shader holds
/// it: a program that parses and types here but is not valid WGSL is refused at load.
pub fn validate_user(p: &Program) -> Result<(), String> {
    let text = format!("struct Stub {{ dt: f32, spacing: f32 }}\nvar<private> P: Stub;\n{}", p.wgsl());
    let module = naga::front::wgsl::parse_str(&text).map_err(|e| e.emit_to_string(&text))?;
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::empty())
        .validate(&module)
        .map(|_| ())
        .map_err(|e| format!("{e:?}"))
}

/// The whole WGSL source.
pub fn source(shape: Shape) -> String {
    [
        header(shape).as_str(),
        include_str!("../../../shaders/common.wgsl"),
        include_str!("../../../shaders/rng.wgsl"),
        include_str!("../../../shaders/conceal.wgsl"),
        include_str!("../../../shaders/step.wgsl"),
        include_str!("../../../shaders/swarm.wgsl"),
        include_str!("../../../shaders/probe.wgsl"),
    ]
    .join("\n")
}
