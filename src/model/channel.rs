//! Which packets a link loses (MODEL.md §4, docs/model.md §10): every channel model is a
//! Markov chain per link, given as data, and one [`channel_step`] runs any of them, on one trial
//! (`u32`, the reference engine) or a block of trials in lanes (the SIMD engine). The GPU's
//! `channel_next` is generated from the same data ([`crate::engine::gpu::shader`]), and the
//! link's flags word of the GPU ([`flags`]) is declared here once.
//!
//! A chain's state 0 is "not started": a link that has drawn no packet since it (re)started.
//! Each step a live link draws 24 random bits and moves by the row of its state: to the first
//! cut whose threshold the bits are below, else to the row's `otherwise`; the packet is lost
//! when the new state is one of the chain's losing states. Thresholds are per cell (they depend
//! on α), stored in `Thresholds` slots; slot 0 is always the loss threshold of α, the cell's
//! `threshold`, which is 0 exactly when the cell loses nothing.

use crate::model::rng;
use serde::{Deserialize, Serialize};
use std::ops::{BitAnd, BitOr, Not};

/// A channel model with its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ChannelModel {
    /// Each packet lost independently with probability α.
    Bernoulli,
    /// Bursty loss: per link a two-state chain whose Bad state loses every packet, with mean
    /// loss α and mean burst length `burst` steps.
    GilbertElliott { burst: f64 },
}

/// Per-cell thresholds a chain's cuts name by slot.
pub const THRESHOLD_SLOTS: usize = 3;
pub type Thresholds = [u32; THRESHOLD_SLOTS];

/// One row of a chain: the next state is the `to` of the first cut (slot, to) whose threshold
/// the bits are below, else `otherwise`.
#[derive(Debug)]
pub struct Row {
    pub cuts: &'static [(usize, u32)],
    pub otherwise: u32,
}

/// A channel model's chain: its rows (row s for state s; a chain of one row is memoryless:
/// every state moves by row 0) and the states that lose the packet.
#[derive(Clone, Copy, Debug)]
pub struct Chain {
    pub rows: &'static [Row],
    pub losing: &'static [u32],
    /// A memoryless chain of one cut (slot) that loses exactly below it (Bernoulli): the
    /// engines then compare the bits once.
    below_loses: Option<usize>,
}

const fn contains(set: &[u32], s: u32) -> bool {
    let mut k = 0;
    while k < set.len() {
        if set[k] == s {
            return true;
        }
        k += 1;
    }
    false
}

impl Chain {
    const fn new(rows: &'static [Row], losing: &'static [u32]) -> Chain {
        let below_loses = match rows {
            [Row { cuts: [(slot, to)], otherwise }] if contains(losing, *to) && !contains(losing, *otherwise) => {
                Some(*slot)
            }
            _ => None,
        };
        Chain { rows, losing, below_loses }
    }

    /// Whether the chain keeps a state per link (a chain of one row is memoryless).
    pub fn remembers(&self) -> bool {
        self.rows.len() > 1
    }
}

/// The names experiment files use and the code the GPU knows a model by, in code order.
pub const MODEL_NAMES: [&str; 2] = ["bernoulli", "gilbert-elliott"];

const BERNOULLI: Chain = Chain::new(&[Row { cuts: &[(0, 2)], otherwise: 1 }], &[2]);
/// States: 1 good, 2 bad. A chain starts from its stationary law (bad with probability α).
const GILBERT_ELLIOTT: Chain = Chain::new(
    &[
        Row { cuts: &[(0, 2)], otherwise: 1 },
        Row { cuts: &[(2, 2)], otherwise: 1 },
        Row { cuts: &[(1, 1)], otherwise: 2 },
    ],
    &[2],
);

impl ChannelModel {
    /// Every model's chain, in code order (the GPU's `channel_next` has a case for each).
    pub const CHAINS: [&'static Chain; 2] = [&BERNOULLI, &GILBERT_ELLIOTT];

    pub fn code(self) -> u32 {
        match self {
            ChannelModel::Bernoulli => 0,
            ChannelModel::GilbertElliott { .. } => 1,
        }
    }

    pub fn name(self) -> &'static str {
        MODEL_NAMES[self.code() as usize]
    }

    pub fn chain(self) -> &'static Chain {
        ChannelModel::CHAINS[self.code() as usize]
    }

    /// The model's parameter besides α, where it has one (its key in `[channel]`, its value).
    pub fn parameter(self) -> Option<(&'static str, f64)> {
        match self {
            ChannelModel::Bernoulli => None,
            ChannelModel::GilbertElliott { burst } => Some(("burst", burst)),
        }
    }

    /// The thresholds of a cell at loss α whose loss threshold is `threshold`
    /// (`rng::loss_threshold(α)`). Gilbert–Elliott at mean burst L: recover (Bad → Good) iff the
    /// bits < round(2²⁴/L); fall (Good → Bad) iff < round(2²⁴·α/(L(1 − α))).
    pub fn thresholds(self, alpha: f64, threshold: u32) -> Thresholds {
        match self {
            ChannelModel::Bernoulli => [threshold, 0, 0],
            ChannelModel::GilbertElliott { burst } => {
                let fall = if alpha >= 1.0 { 1.0 } else { (alpha / (burst * (1.0 - alpha))).min(1.0) };
                [threshold, rng::loss_threshold(1.0 / burst), rng::loss_threshold(fall)]
            }
        }
    }
}

/// How packets travel: the loss model and the sensor noise on what arrives. Written to files
/// as `model`, the model's parameter (`burst`) and `noise`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ChannelFields", into = "ChannelFields")]
pub struct Channel {
    pub model: ChannelModel,
    /// Standard deviation of Gaussian noise on each received coordinate, in length units.
    pub noise: f64,
}

impl Default for Channel {
    fn default() -> Self {
        Channel { model: ChannelModel::Bernoulli, noise: 0.0 }
    }
}

/// `Channel` as manifests and checkpoints spell it (the form before the model carried its
/// parameter, so the bytes are unchanged).
#[derive(Serialize, Deserialize)]
struct ChannelFields {
    model: String,
    #[serde(default)]
    burst: Option<f64>,
    #[serde(default)]
    noise: f64,
}

impl From<Channel> for ChannelFields {
    fn from(c: Channel) -> Self {
        ChannelFields { model: c.model.name().into(), burst: c.model.parameter().map(|p| p.1), noise: c.noise }
    }
}

impl TryFrom<ChannelFields> for Channel {
    type Error = String;
    fn try_from(f: ChannelFields) -> Result<Self, String> {
        let model = match (f.model.as_str(), f.burst) {
            ("bernoulli", None) => ChannelModel::Bernoulli,
            ("gilbert-elliott", Some(burst)) => ChannelModel::GilbertElliott { burst },
            (m, b) => return Err(format!("channel model \"{m}\" with burst {b:?}: not a channel")),
        };
        Ok(Channel { model, noise: f.noise })
    }
}

/// A trial's (u32) or a block of trials' (lanes) 24-bit draws and chain states, with the masks
/// `channel_step` needs.
pub trait LinkWords: Copy {
    type Mask: Copy + BitAnd<Output = Self::Mask> + BitOr<Output = Self::Mask> + Not<Output = Self::Mask>;
    fn splat(x: u32) -> Self;
    /// Where self < t; both are below 2³¹ (24-bit draws, thresholds of at most 2²⁴).
    fn below(self, t: u32) -> Self::Mask;
    /// Where self == x.
    fn is(self, x: u32) -> Self::Mask;
    /// `a` where m holds, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

impl LinkWords for u32 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: u32) -> Self {
        x
    }
    #[inline(always)]
    fn below(self, t: u32) -> bool {
        self < t
    }
    #[inline(always)]
    fn is(self, x: u32) -> bool {
        self == x
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
}

/// One draw of a link: where `live` (the link draws this step), moves `state` by the chain on
/// `bits` and returns where the packet is lost; elsewhere the state stays and nothing is lost.
/// A memoryless chain keeps no state.
#[inline(always)]
pub fn channel_step<L: LinkWords>(chain: &Chain, t: &Thresholds, state: &mut L, bits: L, live: L::Mask) -> L::Mask {
    // Plain loops: a closure or an iterator adaptor here is not always inlined into the
    // engines' vectorised steps, and a call per packet cost 5 %.
    #[inline(always)]
    fn row<L: LinkWords>(r: &Row, t: &Thresholds, bits: L) -> L {
        let mut to = L::splat(r.otherwise);
        for &(slot, dest) in r.cuts.iter().rev() {
            to = L::select(bits.below(t[slot]), L::splat(dest), to);
        }
        to
    }
    if let Some(slot) = chain.below_loses {
        return live & bits.below(t[slot]);
    }
    let next = if !chain.remembers() {
        row(&chain.rows[0], t, bits)
    } else {
        let mut next = L::splat(0);
        for (s, r) in chain.rows.iter().enumerate() {
            next = L::select(state.is(s as u32), row(r, t, bits), next);
        }
        *state = L::select(live, next, *state);
        next
    };
    let mut lost = next.is(chain.losing[0]);
    for &s in &chain.losing[1..] {
        lost = lost | next.is(s);
    }
    live & lost
}

/// The GPU's flags word of one link (shaders/swarm.wgsl `flags`): history length (`LEN_MASK`),
/// `FRESH` (out of range since its last packet), the chain state (`STATE_BITS` bits from
/// `STATE_SHIFT`), consecutive losses from `RUN_SHIFT`. Generated into the shader's header.
pub mod flags {
    pub const LEN_MASK: u32 = 7;
    pub const FRESH: u32 = 8;
    pub const STATE_SHIFT: u32 = 4;
    pub const STATE_BITS: u32 = 2;
    pub const RUN_SHIFT: u32 = 8;
    // The fields do not overlap.
    const _: () = assert!(LEN_MASK & FRESH == 0 && FRESH < 1 << STATE_SHIFT && STATE_SHIFT + STATE_BITS <= RUN_SHIFT);
    /// Every constant, for the shader header.
    pub const ALL: [(&str, u32); 5] = [
        ("LEN_MASK", LEN_MASK),
        ("FRESH", FRESH),
        ("STATE_SHIFT", STATE_SHIFT),
        ("STATE_MASK", (1 << STATE_BITS) - 1),
        ("RUN_SHIFT", RUN_SHIFT),
    ];
}

#[cfg(test)]
mod tests {
    use super::*;

    /// States 0 ..= the largest the chain names.
    fn states(c: &Chain) -> u32 {
        let named = c.rows.iter().flat_map(|r| r.cuts.iter().map(|c| c.1).chain([r.otherwise]));
        named.chain(c.losing.iter().copied()).max().unwrap_or(0) + 1
    }

    /// Every chain's states fit the flags' state bits, a chain that remembers has a row per
    /// state, and every cut names a slot.
    #[test]
    fn chains_fit_the_flags_and_the_slots() {
        for c in ChannelModel::CHAINS {
            let states = states(c);
            assert!(states <= 1 << flags::STATE_BITS && c.losing.iter().all(|&s| s < states));
            assert!(!c.remembers() || c.rows.len() as u32 == states, "a row per state");
            for r in c.rows {
                assert!(r.cuts.iter().all(|&(slot, to)| slot < THRESHOLD_SLOTS && to < 1 << flags::STATE_BITS));
            }
        }
    }
}
