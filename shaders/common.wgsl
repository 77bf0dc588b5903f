// The buffers. The generated header before this file (src/engine/gpu/shader.rs) declares
// `struct Params` from the Rust one, the scheme codes and everything derived from the scheme
// registry, and the Philox constants; every float of the model arrives in `P`, computed once
// on the host (src/model/params.rs `Consts`).

// A storage buffer, not a uniform: lavapipe specialises shaders on the values of uniforms used
// in control flow and recompiles them whenever those change (tens of ms per dispatch here).
@group(0) @binding(0) var<storage, read> P: Params;
// Runs of a chunk: run 0 is the ideal twin, run 1 + c the lossy run of cell c. Every buffer
// below puts the trial index t fastest (T = trials in the chunk), so neighboring invocations
// touch neighboring words.
// Per cell: (loss threshold, scheme code, 0, 0).
@group(0) @binding(1) var<storage, read> cells: array<vec4<u32>>;
// Per cell and trial, cell·T + t (MODEL.md §6): (diverge step + 1, or 0 while live; the frozen
// l_α and form_err as bits; packets drawn while live).
@group(0) @binding(2) var<storage, read_write> state: array<vec4<u32>>;
// Positions, double-buffered by step parity: ((b·runs + run)·n + i)·T + t.
@group(0) @binding(3) var<storage, read_write> pos: array<vec2<f32>>;
// Beliefs of robot i: ((run·n + i)·n + j)·T + t.
@group(0) @binding(4) var<storage, read_write> rel: array<vec2<f32>>;
// Link memories of the lossy runs: ((cell·n·n + i·n + j)·2 + c)·link_words + f, times T, + t.
@group(0) @binding(5) var<storage, read_write> links: array<f32>;
// Per cell, step, trial: (l_α, est_err sum, lost count as bits, form_err).
@group(0) @binding(6) var<storage, read_write> series: array<vec4<f32>>;
// Per lossy robot, (cell·n + i)·T + t: its step's est_err sum and lost count (as bits, the top
// bit set when a belief was not finite), written by the step; then its share of the metrics,
// |p_i − p_i^ideal| and the mean |dist − d_u| to its two nearest, written by `robot_metrics`.
@group(0) @binding(7) var<storage, read_write> robot: array<vec4<f32>>;
// Test probes: raw words in and out.
@group(0) @binding(9) var<storage, read> probe_in: array<u32>;
@group(0) @binding(10) var<storage, read_write> probe_out: array<u32>;

// The largest f32: the "nothing found yet" score of the argmin scans (src/model/step.rs uses
// R::max_value() for the same reason).
const BIG: f32 = 3.40282347e38;
