//! The concealment schemes of MODEL.md §3, declared once. Each entry gives the enum variant and
//! its code (its place in `Scheme::ALL` and the number the shaders know it by), its name, the
//! samples it needs, its style in every figure, and for a history scheme its prediction from
//! h = [x(s−4) .. x(s−1)] in Rust and in WGSL; a filter names its memory type (a `Filter`) and
//! the prefix of its WGSL functions (`PREFIX_first`, `PREFIX_predict`, `PREFIX_update`).
//! Everything else about a scheme is derived here: the enum, the name list, `needs`, the memory
//! words, [`predict_history`] and the filter switches in both languages (the WGSL ones by
//! [`crate::engine::gpu::shader`]), the filters' [`Memory`](crate::model::conceal::Memory), and `with_memory!`, which runs a generic
//! function monomorphised for the scheme's memory.

use crate::model::conceal::{ee, eee, eeef, eef, filter_memory, linear, zoh, LinkMemory};
use crate::model::num::Num;
use crate::model::real::Real;
use std::fmt;
use std::str::FromStr;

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
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        #[repr(u8)]
        pub enum Scheme {
            $( $(#[$hdoc])* $hv = $hc, )*
            $( $(#[$fdoc])* $fv = $fc, )*
        }

        impl Scheme {
            /// Every scheme, in code order.
            pub const ALL: [Scheme; [$($hc,)* $($fc,)*].len()] = [$(Scheme::$hv,)* $(Scheme::$fv,)*];

            pub fn name(self) -> &'static str {
                match self {
                    $(Scheme::$hv => $hname,)*
                    $(Scheme::$fv => $fname,)*
                }
            }

            /// Samples the scheme needs to extrapolate (fewer: hold). A filter starts from one.
            pub fn needs(self) -> usize {
                match self {
                    $(Scheme::$hv => $needs,)*
                    $(Scheme::$fv => 1,)*
                }
            }

            /// Its colour, line pattern and marker in every figure.
            pub fn style(self) -> Style {
                match self {
                    $(Scheme::$hv => $hstyle,)*
                    $(Scheme::$fv => $fstyle,)*
                }
            }

            /// The WGSL expression of a history scheme's prediction from `h` and `eps` (None for
            /// a filter, which keeps its own state).
            pub fn wgsl_prediction(self) -> Option<&'static str> {
                match self {
                    $(Scheme::$hv => Some($wgsl),)*
                    $(Scheme::$fv => None,)*
                }
            }

            /// The prefix of a filter's WGSL functions (None for a history scheme).
            pub fn wgsl_filter(self) -> Option<&'static str> {
                match self {
                    $(Scheme::$hv => None,)*
                    $(Scheme::$fv => Some($fwgsl),)*
                }
            }

            /// Whether the scheme keeps its own state (a Kalman-type filter) rather than a history.
            pub fn is_filter(self) -> bool {
                self.wgsl_filter().is_some()
            }
        }

        $(filter_memory!($filter);)*

        /// The prediction of a history scheme from a full enough h (oldest first).
        #[inline(always)]
        pub fn predict_history<R: Real, T: Num<R>>(scheme: Scheme, h: &[T; 4], eps: T) -> T {
            match scheme {
                $(Scheme::$hv => ($predict)(h, eps),)*
                $(Scheme::$fv => unreachable!("{} keeps its own state", $fname),)*
            }
        }

        /// Calls `$f::<$g.., M>($args)` with M the memory of `$scheme` on numbers `$t` (the
        /// run's float, or a block of them): one monomorphised copy per scheme, so an engine's
        /// inner loop has no dispatch.
        macro_rules! with_memory {
            ($d scheme:expr, $d t:ty, $d f:ident :: < $d ($d g:tt),* > ($d ($d arg:expr),* $d (,)?)) => {{
                use $d crate::model::conceal::{Ekf, History, KfCv};
                use $d crate::model::scheme::Scheme;
                match $d scheme {
                    $(Scheme::$hv => $d f::<$d ($d g,)* History<$d t, { Scheme::$hv as u8 }>>($d ($d arg),*),)*
                    $(Scheme::$fv => $d f::<$d ($d g,)* $filter<$d t>>($d ($d arg),*),)*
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

impl Scheme {
    /// The scheme a code stands for (the const parameter of `History`).
    pub fn from_code(code: u8) -> Scheme {
        Scheme::ALL[code as usize]
    }

    /// The number the shaders know the scheme by.
    pub fn code(self) -> u8 {
        self as u8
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

    pub fn names() -> String {
        Scheme::ALL.map(Scheme::name).join(", ")
    }
}

impl clap::ValueEnum for Scheme {
    fn value_variants<'a>() -> &'a [Self] {
        &Scheme::ALL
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

impl FromStr for Scheme {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Scheme::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| format!("unknown scheme \"{s}\"; allowed: {}", Scheme::names()))
    }
}
