// Test entry points: the generator and the schemes on inputs the host chooses.

// Per case: counter[4], key[2] in; the four words out.
@compute @workgroup_size(64)
fn philox_probe(@builtin(global_invocation_id) gid: vec3<u32>) {
    let k = gid.x;
    if (k >= P.probe_cases) {
        return;
    }
    let a = k * 6u;
    let ctr = vec4<u32>(probe_in[a], probe_in[a + 1u], probe_in[a + 2u], probe_in[a + 3u]);
    let out = philox4x32_10(ctr, vec2<u32>(probe_in[a + 4u], probe_in[a + 5u]));
    for (var q = 0u; q < 4u; q++) {
        probe_out[k * 4u + q] = out[q];
    }
}

// Per case: scheme, sample count m (1..=8), samples[8] as f32 bits in; out, the scheme's next
// value after the samples (conceal::predict_after).
@compute @workgroup_size(64)
fn conceal_probe(@builtin(global_invocation_id) gid: vec3<u32>) {
    let k = gid.x;
    if (k >= P.probe_cases) {
        return;
    }
    let a = k * 10u;
    let scheme = probe_in[a];
    let count = probe_in[a + 1u];
    var m = memory_start(scheme, bitcast<f32>(probe_in[a + 2u]));
    for (var q = 1u; q < count; q++) {
        memory_advance(scheme, &m, true, bitcast<f32>(probe_in[a + 2u + q]), min(q, 4u));
    }
    probe_out[k] = bitcast<u32>(memory_advance(scheme, &m, false, 0.0, min(count, 4u)));
}
