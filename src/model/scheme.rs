//! The concealment schemes of MODEL.md §3, declared once. Each entry gives the enum variant and
//! its code (its place in `Scheme::ALL` and the number the shaders know it by), its name, the
//! samples it needs, its style in every figure, and for a history scheme its prediction from
//! h = [x(s−4) .. x(s−1)] in Rust and in WGSL; a filter names its memory type (a `Filter`) and
//! the prefix of its WGSL functions (`PREFIX_first`, `PREFIX_predict`, `PREFIX_update`).
//! Everything else about a scheme is derived here: the enum, the name list, `needs`, the memory
//! words, [`predict_history`] and the filter switches in both languages (the WGSL ones by
//! [`crate::engine::gpu::shader`]), the filters' [`Memory`](crate::model::conceal::Memory), and `with_memory!`, which runs a generic
//! function monomorphised for the scheme's memory.
//!
//! A [`Scheme`] is one of these or a [`UserScheme`], a program of the experiment file's
//! (`crate::model::program`). A user scheme is defined once per process for its name, program
//! and look (`UserScheme::define`) and lives as long as the process, so that a `Scheme` stays
//! a small copyable value everywhere a scheme name goes.

use crate::model::conceal::{ee, eee, eeef, eef, filter_memory, linear, zoh, LinkMemory};
use crate::model::num::Num;
use crate::model::program::Program;
use crate::model::real::Real;
use std::fmt;
use std::str::FromStr;
use std::sync::Mutex;

/// `$d` is a `$` token, so that this macro can define `with_memory!` (stable macro_rules cannot
/// escape `$` otherwise).
macro_rules! schemes {
    (
        $d:tt
        history { $( $(#[$hdoc:meta])* $hv:ident = $hc:literal, $hname:literal, needs $needs:literal,
                     style $hstyle:expr, $predict:expr, wgsl $wgsl:literal; )* }
        filters { $( $(#[$fdoc:meta])* $fv:ident = $fc:literal, $fname:literal, $filter:ident,
                     style $fstyle:expr, wgsl $fwgsl:literal; )* }
    ) => {
        /// The schemes built in.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(u8)]
        pub enum Builtin {
            $( $(#[$hdoc])* $hv = $hc, )*
            $( $(#[$fdoc])* $fv = $fc, )*
        }

        #[allow(non_upper_case_globals)]
        impl Scheme {
            $( $(#[$hdoc])* pub const $hv: Scheme = Scheme::Builtin(Builtin::$hv); )*
            $( $(#[$fdoc])* pub const $fv: Scheme = Scheme::Builtin(Builtin::$fv); )*
        }

        impl Builtin {
            /// Every built-in scheme, in code order.
            pub const ALL: [Builtin; [$($hc,)* $($fc,)*].len()] = [$(Builtin::$hv,)* $(Builtin::$fv,)*];

            pub fn name(self) -> &'static str {
                match self {
                    $(Builtin::$hv => $hname,)*
                    $(Builtin::$fv => $fname,)*
                }
            }

            fn needs(self) -> usize {
                match self {
                    $(Builtin::$hv => $needs,)*
                    $(Builtin::$fv => 1,)*
                }
            }

            fn style(self) -> Style {
                match self {
                    $(Builtin::$hv => $hstyle,)*
                    $(Builtin::$fv => $fstyle,)*
                }
            }

            fn wgsl_prediction(self) -> Option<&'static str> {
                match self {
                    $(Builtin::$hv => Some($wgsl),)*
                    $(Builtin::$fv => None,)*
                }
            }

            fn wgsl_filter(self) -> Option<&'static str> {
                match self {
                    $(Builtin::$hv => None,)*
                    $(Builtin::$fv => Some($fwgsl),)*
                }
            }
        }

        $(filter_memory!($filter);)*

        /// The prediction of a built-in history scheme from a full enough h (oldest first).
        #[inline(always)]
        pub fn predict_history<R: Real, T: Num<R>>(scheme: Builtin, h: &[T; 4], eps: T) -> T {
            match scheme {
                $(Builtin::$hv => ($predict)(h, eps),)*
                $(Builtin::$fv => unreachable!("{} keeps its own state", $fname),)*
            }
        }

        /// Calls `$f::<$g.., M>($args)` with M the memory of `$scheme` on numbers `$t` (the
        /// run's float, or a block of them): one monomorphised copy per scheme, so an engine's
        /// inner loop has no dispatch. With `filters Wrap[A..] U`, a filter's memory is instead
        /// `Wrap<Filter<U>, A..>` (the SIMD engine keeps a block's filters in parts).
        macro_rules! with_memory {
            ($d scheme:expr, $d t:ty, $d f:ident :: < $d ($d g:tt),* > ($d ($d arg:expr),* $d (,)?)) => {{
                use $d crate::model::scheme::Same;
                $d crate::model::scheme::with_memory!($d scheme, $d t, filters Same[] $d t, $d f::<$d ($d g),*>($d ($d arg),*))
            }};
            ($d scheme:expr, $d t:ty, filters $d w:ident [$d ($d wa:tt),*] $d ft:ty, $d f:ident :: < $d ($d g:tt),* > ($d ($d arg:expr),* $d (,)?)) => {{
                use $d crate::model::conceal::{Ekf, History, KfCv, Programmed};
                use $d crate::model::scheme::{Builtin, Scheme};
                match $d scheme {
                    $(Scheme::Builtin(Builtin::$hv) => $d f::<$d ($d g,)* History<$d t, { Builtin::$hv as u8 }>>($d ($d arg),*),)*
                    $(Scheme::Builtin(Builtin::$fv) => $d f::<$d ($d g,)* $d w<$filter<$d ft>, $d ($d wa),*>>($d ($d arg),*),)*
                    Scheme::User(_) => $d f::<$d ($d g,)* Programmed<$d t>>($d ($d arg),*),
                }
            }};
        }
        pub(crate) use with_memory;
    };
}

// Styles: Okabe and Ito's colour-blind-safe palette (yellow darkened to read on white), with a
// line pattern and a marker each, so that schemes differ in greyscale too.
schemes! {
    $
    history {
        /// Zero-order hold: the last value.
        Zoh = 0, "zoh", needs 1, style look([0, 0, 0], Solid, Circle),
            |h: &[T; 4], _eps: T| zoh(h[3]), wgsl "zoh(h[3])";
        /// Linear extrapolation.
        Linear = 1, "linear", needs 2, style look([230, 159, 0], Dashed, Square),
            |h: &[T; 4], _eps: T| linear(h[2], h[3]), wgsl "linear(h[2], h[3])";
        /// Exponential extrapolation (eq. (9) and the corrected (18)).
        Ee = 2, "ee", needs 2, style look([86, 180, 233], Solid, Triangle),
            |h: &[T; 4], eps: T| ee(h[2], h[3], eps), wgsl "ee(h[2], h[3], eps)";
        /// Extended exponential extrapolation: `ee` reflected about the last value.
        Eee = 3, "eee", needs 2, style look([0, 158, 115], Dashed, Diamond),
            |h: &[T; 4], eps: T| eee(h[2], h[3], eps), wgsl "eee(h[2], h[3], eps)";
        /// Exponential plus first-degree polynomial.
        Eef = 4, "eef", needs 4, style look([213, 94, 0], Solid, TriangleDown),
            |h: &[T; 4], eps: T| eef(h[0], h[1], h[2], h[3], eps), wgsl "eef(h[0], h[1], h[2], h[3], eps)";
        /// `eef` reflected about the last value.
        Eeef = 5, "eeef", needs 4, style look([204, 121, 167], Dashed, Cross),
            |h: &[T; 4], eps: T| eeef(h[0], h[1], h[2], h[3], eps), wgsl "eeef(h[0], h[1], h[2], h[3], eps)";
    }
    filters {
        /// Extended Kalman filter on the exponential-convergence model.
        Ekf = 6, "ekf", Ekf, style look([0, 114, 178], Dotted, Plus), wgsl "ekf";
        /// Constant-velocity Kalman predictor.
        KfCv = 7, "kf-cv", KfCv, style look([140, 110, 0], Dotted, Star), wgsl "kfcv";
    }
}

/// Line patterns of figures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    Solid,
    Dashed,
    Dotted,
}

/// Marker shapes, drawn every few points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
    TriangleDown,
    Cross,
    Plus,
    Star,
}

/// A scheme's look in every figure: colour (RGB), line pattern, marker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Style {
    pub rgb: [u8; 3],
    pub dash: Dash,
    pub marker: Marker,
}

const fn look(rgb: [u8; 3], dash: Dash, marker: Marker) -> Style {
    Style { rgb, dash, marker }
}
use Dash::*;
use Marker::*;

/// A type as it is: `with_memory!`'s wrapper of a filter's memory where none is asked for.
pub type Same<T> = T;

/// A concealment scheme: built in, or a program of the experiment's.
#[derive(Clone, Copy)]
pub enum Scheme {
    Builtin(Builtin),
    User(&'static UserScheme),
}

/// A scheme of the experiment file's: `[scheme.NAME]` with `needs` and `predict`.
#[derive(Debug)]
pub struct UserScheme {
    pub name: String,
    pub program: Program,
    /// Its place among the experiment's own schemes: its look in the figures.
    pub look: usize,
    /// The order of definition in this process: what a `Scheme` compares by.
    id: usize,
}

/// The user schemes defined in this process, oldest first.
static DEFINED: Mutex<Vec<&'static UserScheme>> = Mutex::new(Vec::new());

impl UserScheme {
    /// The scheme `name` computing `program` with the look `look`: the one defined before with
    /// all three the same, else a new one (never freed: a process defines a handful).
    pub fn define(name: &str, program: Program, look: usize) -> Scheme {
        let mut all = DEFINED.lock().unwrap_or_else(|e| e.into_inner());
        let same = |u: &&&UserScheme| u.name == name && u.program == program && u.look == look;
        if let Some(u) = all.iter().find(same) {
            return Scheme::User(u);
        }
        let u: &'static UserScheme =
            Box::leak(Box::new(UserScheme { name: name.to_string(), program, look, id: all.len() }));
        all.push(u);
        Scheme::User(u)
    }

    /// The scheme of this name defined last (what a table's scheme column names).
    fn named(name: &str) -> Option<Scheme> {
        let all = DEFINED.lock().unwrap_or_else(|e| e.into_inner());
        all.iter().rev().find(|u| u.name == name).map(|u| Scheme::User(u))
    }
}

// Looks of user schemes, in the order an experiment file defines them: colours the built-ins
// do not use, each with its own line pattern and marker (twelve before one repeats).
const USER_LOOKS: [Style; 12] = [
    look([120, 120, 120], Dashed, Star),
    look([0, 90, 50], Dotted, Circle),
    look([160, 30, 90], Solid, Plus),
    look([60, 60, 160], Dashed, TriangleDown),
    look([150, 80, 20], Dotted, Square),
    look([90, 150, 150], Solid, Cross),
    look([200, 60, 60], Dotted, Diamond),
    look([60, 150, 60], Solid, Triangle),
    look([120, 70, 170], Dotted, Cross),
    look([180, 150, 40], Solid, Circle),
    look([40, 110, 170], Dashed, Plus),
    look([150, 100, 100], Dashed, Square),
];

/// The code every user scheme has in the shaders (one program per scheme: no two meet).
pub const USER_CODE: u8 = Builtin::ALL.len() as u8;

impl Scheme {
    /// Every built-in scheme, in code order.
    pub const ALL: [Scheme; Builtin::ALL.len()] = {
        let mut all = [Scheme::Zoh; Builtin::ALL.len()];
        let mut i = 0;
        while i < all.len() {
            all[i] = Scheme::Builtin(Builtin::ALL[i]);
            i += 1;
        }
        all
    };

    pub fn name(self) -> &'static str {
        match self {
            Scheme::Builtin(b) => b.name(),
            Scheme::User(u) => &u.name,
        }
    }

    /// Samples the scheme needs to extrapolate (fewer: hold). A filter starts from one.
    pub fn needs(self) -> usize {
        match self {
            Scheme::Builtin(b) => b.needs(),
            Scheme::User(u) => u.program.needs,
        }
    }

    /// Its colour, line pattern and marker in every figure.
    pub fn style(self) -> Style {
        match self {
            Scheme::Builtin(b) => b.style(),
            Scheme::User(u) => USER_LOOKS[u.look % USER_LOOKS.len()],
        }
    }

    /// The WGSL expression of a history scheme's prediction from `h` and `eps` (None for a
    /// filter, which keeps its own state); a user scheme's calls the header's `user_program`.
    pub fn wgsl_prediction(self) -> Option<&'static str> {
        match self {
            Scheme::Builtin(b) => b.wgsl_prediction(),
            Scheme::User(_) => Some("finite_or_hold(user_program(h, eps), h[3])"),
        }
    }

    /// The prefix of a filter's WGSL functions (None for a history scheme).
    pub fn wgsl_filter(self) -> Option<&'static str> {
        match self {
            Scheme::Builtin(b) => b.wgsl_filter(),
            Scheme::User(_) => None,
        }
    }

    /// Whether the scheme keeps its own state (a Kalman-type filter) rather than a history.
    pub fn is_filter(self) -> bool {
        self.wgsl_filter().is_some()
    }

    /// The program of a user scheme.
    pub fn program(self) -> Option<&'static Program> {
        match self {
            Scheme::Builtin(_) => None,
            Scheme::User(u) => Some(&u.program),
        }
    }

    /// The built-in scheme a code stands for (the const parameter of `History`).
    pub fn from_code(code: u8) -> Builtin {
        Builtin::ALL[code as usize]
    }

    /// The number the shaders know the scheme by.
    pub fn code(self) -> u8 {
        match self {
            Scheme::Builtin(b) => b as u8,
            Scheme::User(_) => USER_CODE,
        }
    }

    /// Floats of one link coordinate's memory (`LinkMemory::WORDS` of its type).
    pub fn memory_words(self) -> usize {
        fn words<R: Real, M: LinkMemory<R>>() -> usize {
            M::WORDS
        }
        with_memory!(self, f32, words::<f32>())
    }

    /// The largest memory of any scheme, in floats.
    pub fn max_memory_words() -> usize {
        Scheme::ALL.iter().map(|s| s.memory_words()).max().unwrap_or(0)
    }

    /// The built-in schemes' names.
    pub fn names() -> String {
        Scheme::ALL.map(Scheme::name).join(", ")
    }

    /// What tells schemes apart: a built-in's code, or a user scheme's definition.
    fn identity(self) -> (usize, usize) {
        match self {
            Scheme::Builtin(b) => (b as usize, 0),
            Scheme::User(u) => (USER_CODE as usize, u.id),
        }
    }
}

impl PartialEq for Scheme {
    fn eq(&self, o: &Self) -> bool {
        self.identity() == o.identity()
    }
}

impl Eq for Scheme {}

impl std::hash::Hash for Scheme {
    fn hash<H: std::hash::Hasher>(&self, h: &mut H) {
        self.identity().hash(h)
    }
}

impl PartialOrd for Scheme {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}

/// Built-ins in code order, then user schemes by name (then definition).
impl Ord for Scheme {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        let key = |s: &Scheme| (s.identity().0, matches!(s, Scheme::User(_)).then(|| s.name()), s.identity().1);
        key(self).cmp(&key(o))
    }
}

impl fmt::Debug for Scheme {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Scheme::Builtin(b) => write!(f, "{b:?}"),
            Scheme::User(u) => write!(f, "User({:?})", u.name),
        }
    }
}

impl clap::ValueEnum for Builtin {
    fn value_variants<'a>() -> &'a [Self] {
        &Builtin::ALL
    }
    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(clap::builder::PossibleValue::new(self.name()))
    }
}

impl fmt::Display for Scheme {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A built-in scheme's name, or the name of the user scheme defined last under it.
impl FromStr for Scheme {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Scheme::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .or_else(|| UserScheme::named(s))
            .ok_or_else(|| format!("unknown scheme \"{s}\"; allowed: {}", Scheme::names()))
    }
}
