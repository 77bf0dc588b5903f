// The run's constants. The generated header before this file (src/engine/gpu/shader.rs)
// declares `struct Params` from the Rust one, the robots N and trials per workgroup G of the
// program, the scheme codes and everything derived from the scheme registry, and the Philox
// and noise constants; every float of the model arrives in `P`, computed once on the host
// (src/model/params.rs `Consts`).

// A storage buffer, not a uniform: lavapipe specialises shaders on the values of uniforms used
// in control flow and recompiles them whenever those change (tens of ms per dispatch here).
@group(0) @binding(0) var<storage, read> P: Params;
// Test probes: raw words in and out.
@group(0) @binding(9) var<storage, read> probe_in: array<u32>;
@group(0) @binding(10) var<storage, read_write> probe_out: array<u32>;

// The largest f32: the "nothing found yet" score of the argmin scans (src/model/step.rs uses
// R::max_value() for the same reason).
const BIG: f32 = 3.40282347e38;
